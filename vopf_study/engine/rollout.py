"""Public, validating wrappers around the jitted rollout and batch kernels.

:func:`simulate` runs one rollout and returns its path; :func:`evaluate_batch`
rolls out many parameter sets over one or several scenes in one parallel call
and returns per-candidate objectives and statuses as arrays.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from vopf_runtime import _checks, monitor
from vopf_runtime.dwa import DwaGains
from vopf_runtime.escape import GIVE_UP, PROGRESS, WINDOW, Escape
from vopf_runtime.kinematics import HOLONOMIC_ROW, Unicycle
from vopf_runtime.law import RHO0_DEFAULT, ZETA_DEFAULT
from vopf_runtime.memory import Memory
from vopf_runtime.noise import Noise, scene_seed
from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import Sensor
from vopf_study.engine import kernel
from vopf_study.engine.index import GridIndex, cached_index, scene_index
from vopf_study.engine.index import plain as plain_index
from vopf_study.engine.objectives import (
    SEC_3_2,
    ObjectiveSpec,
    PathObjectives,
    check_margin,
    path_objectives,
)
from vopf_study.scenes.format import Scene

STATUS_NAMES = kernel.STATUS_NAMES
MAX_STEPS_DEFAULT = 2000
# obstacles: scenes of at least this many go through the spatial index unless `index=`
# says otherwise (measured by benchmarks/bench_index.py --part threshold; docs/performance.md)
INDEX_FROM = 25
# The sensing draws of a noisy batch (:meth:`PackedScenes.draws`): drawn once per scene and
# move for every candidate when a call has at least DRAWS_FROM candidates (or the table is
# already built), for the first moves that fit in DRAWS_BYTES; the later moves draw their
# own. The same numbers either way (docs/performance.md, "Drawing the noise once").
DRAWS_FROM = 16
DRAWS_BYTES = 512 << 20
_NO_DRAWS = np.zeros(1)
_DRAWS: dict[tuple[Any, ...], tuple[np.ndarray, np.ndarray, int]] = {}
_DRAWS_LOCK = threading.Lock()


@dataclass(frozen=True, eq=False)
class Rollout:
    """One rollout: ``path`` (n, 2) [m], the start first; ``status``; ``clearance``.

    ``clearance[k]`` is the smallest surface distance from ``path[k]`` to an
    obstacle [m] (``inf`` without obstacles).
    """

    path: np.ndarray
    clearance: np.ndarray
    status: str
    escapes: int = 0  # stuck events that started the escape

    @property
    def n_moves(self) -> int:
        return int(self.path.shape[0] - 1)

    @property
    def length(self) -> float:
        """Path length [m]."""
        return float(np.hypot(*np.diff(self.path, axis=0).T).sum())

    @property
    def reached(self) -> bool:
        return self.status == "reached"

    def objectives(
        self,
        *,
        robot_radius: float,
        margin: float,
        spec: ObjectiveSpec = SEC_3_2,
        rho0: float = RHO0_DEFAULT,
    ) -> PathObjectives:
        """The paper's objectives of this path (see :func:`path_objectives`)."""
        return path_objectives(
            self.path,
            self.clearance,
            robot_radius=robot_radius,
            margin=margin,
            spec=spec,
            rho0=rho0,
        )


def obstacle_array(where: str, obstacles: Any) -> np.ndarray:
    """Validate ``(x, y, radius)`` triples or an (n, 3) array into a C-contiguous array."""
    if isinstance(obstacles, np.ndarray):
        arr = np.asarray(obstacles, dtype=np.float64)
        if arr.size == 0:
            return np.zeros((0, 3))
        if arr.ndim != 2 or arr.shape[1] != 3:
            raise ValueError(
                f"{where}: `obstacles` must be an (n, 3) array of (x, y, radius); "
                f"got shape {arr.shape}"
            )
        arr = _writeable(arr)
        # one compiled pass on the common path; where it fails, the first offending
        # entry is named
        out, r_min = kernel.out_of_range(arr, _checks.COORD_MAX)
        if out:
            bad = np.argwhere(~np.isfinite(arr))
            if bad.size:
                i, c = bad[0]
                raise ValueError(
                    f"{where}: `obstacles[{i}][{c}]` must be a finite number; "
                    f"got {float(arr[i, c])!r}"
                )
            i, c = np.argwhere(np.abs(arr) > _checks.COORD_MAX)[0]
            _checks.coordinate(where, f"obstacles[{i}][{c}]", float(arr[i, c]))
        if not r_min >= 0.0:
            i = int(np.flatnonzero(arr[:, 2] < 0)[0])
            raise ValueError(
                f"{where}: `obstacles[{i}]` radius must be >= 0; got {float(arr[i, 2])!r}"
            )
        return arr
    return np.array(_checks.discs(where, "obstacles", obstacles), dtype=np.float64).reshape(-1, 3)


def _writeable(arr: np.ndarray) -> np.ndarray:
    """C-contiguous and writeable: numba types a read-only array apart (a second compile)."""
    arr = np.ascontiguousarray(arr)
    return arr if arr.flags.writeable else arr.copy()


def use_index(where: str, index: bool | None, n_obstacles: int) -> bool:
    """Whether to visit obstacles through the spatial index: ``index`` if given, else
    whether the (largest) scene holds at least :data:`INDEX_FROM` obstacles."""
    if index is None:
        return n_obstacles >= INDEX_FROM
    if not isinstance(index, (bool, np.bool_)):
        raise ValueError(
            f"{where}: `index` must be True, False or None (by the scene's size); got {index!r}"
        )
    return bool(index)


def _common(
    where: str, robot_radius: float, zeta: float, rho0: float, max_steps: int
) -> tuple[float, float, float, int]:
    if isinstance(max_steps, bool) or not isinstance(max_steps, (int, np.integer)):
        raise ValueError(f"{where}: `max_steps` must be an integer >= 1; got {max_steps!r}")
    if max_steps < 1:
        raise ValueError(f"{where}: `max_steps` must be an integer >= 1; got {max_steps!r}")
    return (
        _checks.non_negative(where, "robot_radius", robot_radius),
        _checks.non_negative(where, "zeta", zeta),
        _checks.positive(where, "rho0", rho0),
        int(max_steps),
    )


_FULL = Sensor.full()


def _options(
    where: str,
    sensor: Sensor | None,
    escape: Escape | bool | None,
    robot_radius: float,
    keep: float = 0.0,
) -> tuple[Any, ...]:
    """Kernel arguments of the sensor and the escape.

    Returns (sensor code, range, beams, resolution, escape on, escape parameters).
    """
    if sensor is None:
        sensor = _FULL
    if not isinstance(sensor, Sensor):
        raise ValueError(f"{where}: `sensor` must be a vopf_runtime.sensing.Sensor; got {sensor!r}")
    if escape is True:
        escape = Escape()
    if escape is False:
        escape = None
    if escape is not None and not isinstance(escape, Escape):
        raise ValueError(
            f"{where}: `escape` must be a vopf_runtime.escape.Escape, True or None; got {escape!r}"
        )
    params = np.array((escape or Escape()).params(robot_radius, keep > 0.0), dtype=np.float64)
    return (
        sensor.code,
        float(sensor.range),
        int(sensor.beams) if sensor.kind == "lidar" else 1,
        float(sensor.resolution),
        escape is not None,
        params,
    )


def check_levels(where: str, levels: Any) -> np.ndarray:
    """Rows (step, lam, eta) as an (L, 3) array: steps > 0 rising strictly, lam > 0, eta >= 0."""
    if levels is None:
        return np.zeros((0, 3))
    arr = np.ascontiguousarray(levels, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3 or arr.shape[0] == 0:
        raise ValueError(
            f"{where}: `levels` must be an (L, 3) array of (step, lam, eta), L >= 1; "
            f"got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)):
        i, c = np.argwhere(~np.isfinite(arr))[0]
        raise ValueError(f"{where}: `levels[{i}][{c}]` must be finite; got {float(arr[i, c])!r}")
    for c, name, ok in (
        (0, "step", arr[:, 0] > 0),
        (1, "lam", arr[:, 1] > 0),
        (2, "eta", arr[:, 2] >= 0),
    ):
        if not np.all(ok):
            i = int(np.flatnonzero(~ok)[0])
            expected = ">= 0" if name == "eta" else "> 0"
            raise ValueError(
                f"{where}: `levels[{i}]` {name} must be {expected}; got {float(arr[i, c])!r}"
            )
    if np.any(np.diff(arr[:, 0]) <= 0):
        raise ValueError(
            f"{where}: `levels` steps must be strictly increasing; got {arr[:, 0].tolist()}"
        )
    return arr


def watch_array(options: tuple[Any, ...], stop_stuck: bool) -> np.ndarray:
    """(progress, limit) of the stuck rule (:mod:`vopf_runtime.monitor`) for the kernel."""
    params = options[-1]  # the escape's parameters (its defaults with the escape off)
    if not stop_stuck:
        return np.array([params[PROGRESS], math.inf])
    return np.array([params[PROGRESS], monitor.budget(params[WINDOW], params[GIVE_UP])])


def noise_array(where: str, noise: Noise | None, sensor: Sensor | None) -> np.ndarray:
    """(range_sigma, dropout, pose_sigma, seed) for the kernel; None is no noise."""
    if noise is None:
        return np.zeros(4)
    if not isinstance(noise, Noise):
        raise ValueError(f"{where}: `noise` must be a vopf_runtime.noise.Noise; got {noise!r}")
    if not noise.silent and (sensor is None or sensor.kind == "full"):
        raise ValueError(
            f"{where}: `noise` needs disc or lidar sensing (`sensor`); got "
            f"{'no sensor' if sensor is None else 'full knowledge'}, which senses nothing"
        )
    return np.array([noise.range_sigma, noise.dropout, noise.pose_sigma, float(noise.seed)])


def memory_array(where: str, memory: Memory | None, sensor: Sensor | None) -> np.ndarray:
    """(depth, gate, forget, pose_gain) for the kernel; None (depth 0) is no memory."""
    if memory is None:
        return np.array([0.0, 0.0, 0.0, 1.0])
    if not isinstance(memory, Memory):
        raise ValueError(
            f"{where}: `memory` must be a vopf_runtime.memory.Memory or None; got {memory!r:.80}"
        )
    if sensor is None or sensor.kind != "disc":
        raise ValueError(
            f"{where}: `memory` needs disc sensing (`sensor`); got "
            f"{'no sensor' if sensor is None else sensor.kind + ' sensing'}"
        )
    return np.array(memory.params())


def policy_array(where: str, policy: StepPolicy | None, step: float) -> np.ndarray:
    """(kind, slowest, fastest, slow_within) for the kernel; None is a constant ``step``."""
    if policy is None:
        return np.array([0.0, step, step, 1.0])
    if not isinstance(policy, StepPolicy):
        raise ValueError(
            f"{where}: `policy` must be a vopf_runtime.policy.StepPolicy; got {policy!r}"
        )
    return np.array([float(policy.code), policy.slowest, policy.fastest, policy.slow_within])


def kinematics_array(where: str, kinematics: Unicycle | None) -> np.ndarray:
    """(kind, v_max, omega_max, a_max, alpha_max, dt) for the kernel; None is holonomic."""
    if kinematics is None or kinematics == "holonomic":
        return np.array(HOLONOMIC_ROW)
    if not isinstance(kinematics, Unicycle):
        raise ValueError(
            f"{where}: `kinematics` must be a vopf_runtime.kinematics.Unicycle or None "
            f"(holonomic); got {kinematics!r:.80}"
        )
    return np.array(kinematics.array())


def dwa_array(where: str, dwa: Any, m: int, kinematics: Unicycle | None) -> np.ndarray:
    """(on, clearance_gain, speed_gain, horizon, v_samples, w_samples) per candidate, (m, 6),
    for the kernel; ``None`` is the field (``on`` 0).

    ``dwa`` is a :class:`vopf_runtime.dwa.DwaGains` (every candidate) or an (m, 5) array
    of :meth:`~vopf_runtime.dwa.DwaGains.array` rows; the DWA needs a unicycle.
    """
    out = np.zeros((m, 6))
    if dwa is None:
        return out
    if kinematics is None:
        raise ValueError(
            f"{where}: `dwa` drives a unicycle; expected `kinematics` (a "
            f"vopf_runtime.kinematics.Unicycle), found none (holonomic)"
        )
    if isinstance(dwa, DwaGains):
        rows = np.repeat(np.array([dwa.array()]), m, axis=0)
    else:
        rows = np.asarray(dwa, dtype=np.float64)
        if rows.shape != (m, 5):
            raise ValueError(
                f"{where}: `dwa` must be a DwaGains or an ({m}, 5) array of (clearance_gain, "
                f"speed_gain, horizon, v_samples, w_samples); got shape {rows.shape}"
            )
        for i in range(m):  # each row checked as the gains it stands for
            r = rows[i]
            DwaGains(float(r[0]), float(r[1]), float(r[2]), int(r[3]), int(r[4]))
            if r[3] != int(r[3]) or r[4] != int(r[4]):
                raise ValueError(
                    f"{where}: `dwa[{i}]` samples must be whole numbers; got {r[3:].tolist()}"
                )
    out[:, 0] = 1.0
    out[:, 1:] = rows
    return out


def simulate(
    start: Sequence[float],
    goal: Sequence[float],
    obstacles: Any,
    lam: float,
    eta: float,
    step: float,
    *,
    robot_radius: float = 0.0,
    zeta: float = ZETA_DEFAULT,
    rho0: float = RHO0_DEFAULT,
    virtual: bool = True,
    max_steps: int = MAX_STEPS_DEFAULT,
    sensor: Sensor | None = None,
    escape: Escape | bool | None = None,
    index: bool | None = None,
    levels: Any = None,
    policy: StepPolicy | None = None,
    noise: Noise | None = None,
    keep: float = 0.0,
    memory: Memory | None = None,
    stop_stuck: bool = True,
    kinematics: Unicycle | None = None,
    dwa: DwaGains | None = None,
) -> Rollout:
    """Roll the robot from ``start`` toward ``goal`` under the virtual-obstacle field.

    Each move has length ``step`` [m] along F/|F| (eqs. 1-4), but the last,
    which lands on the goal once it is within one step. Ends ``"reached"``,
    ``"collision"`` (the robot disc of ``robot_radius`` [m] overlaps an
    obstacle; that position last), ``"stalled"`` (|F| is 0 or not finite) or
    ``"max_steps"``. Raises ``ValueError`` naming a bad argument, or a start
    that already overlaps an obstacle.

    ``sensor`` (default: every obstacle known, the paper's setting) limits what
    the robot senses each step; ``escape`` switches on the local-minimum escape
    (:class:`vopf_runtime.escape.Escape`; ``True`` for its defaults); ``index``
    visits only nearby obstacles through a spatial index, with a path
    bit-for-bit that of the plain loop: ``True`` or ``False`` forces it either
    way, ``None`` (default) takes it from :data:`INDEX_FROM` obstacles on. A
    scene's first call fills only the cells the robot visits (a lazy index, built in
    one pass over the obstacles); from its second call on, the full index is built once
    and kept (:func:`~vopf_study.engine.index.scene_index`).
    ``policy`` chooses the step size at
    each move (default: ``step`` throughout); ``levels``, rows (step, lam, eta)
    with strictly increasing steps, replace ``lam`` and ``eta`` by the values
    interpolated at each move's step, as a parameter table does. ``noise``
    (:class:`vopf_runtime.noise.Noise`, with disc or lidar sensing) perturbs what
    the robot senses and where it believes it is, seeded by ``noise.seed`` and
    the move counter; the path and its clearances stay the true ones. A run that
    travels :func:`vopf_runtime.monitor.budget` [m] (from ``escape``'s window and
    give_up, or the defaults) without coming ``progress`` closer to the goal than
    its best ends ``"stuck"``, unless ``stop_stuck`` is False. ``keep`` [m] is the
    clearance the controller keeps (docs/model.md): it plans with every
    sensed obstacle grown by ``keep`` (0: the plain law). ``memory``
    (:class:`vopf_runtime.memory.Memory`, with disc sensing) makes the robot plan
    among the discs it remembers, each centre averaged over the steps it was seen
    (docs/model.md, "Remembering discs: memory"); ``None``: the step's discs.

    ``kinematics`` (:class:`vopf_runtime.kinematics.Unicycle`; ``None``: holonomic)
    makes the robot a unicycle that tracks the field's targets within its limits,
    one command per control period (docs/model.md, "The unicycle"): the path is
    its true positions, one per period; the step size is the travel of one period
    at its speed (at least ``levels``' smallest step, or 0.01 m without levels),
    and its commanded speed is ``step`` (or a constant ``policy``'s) per period or, with
    a clearance ``policy``, that policy's step per period, at most ``v_max``. It slows
    further wherever it could not brake before what it senses (docs/model.md).

    ``dwa`` (:class:`vopf_runtime.dwa.DwaGains`, with a unicycle) drives the robot by the
    dynamic window approach instead of the field (``lam``, ``eta``, ``levels`` and
    ``escape`` unused), from the same sensing, noise and kept clearance (docs/peers.md).
    """
    where = "simulate()"
    sx, sy = _checks.point(where, "start", start)
    gx, gy = _checks.point(where, "goal", goal)
    obs = obstacle_array(where, obstacles)
    lam = _checks.positive(where, "lam", lam)
    eta = _checks.non_negative(where, "eta", eta)
    step = _checks.positive(where, "step", step)
    robot_radius, zeta, rho0, max_steps = _common(where, robot_radius, zeta, rho0, max_steps)
    if obs.shape[0]:
        i, rho = kernel.first_nearest(sx, sy, obs)
        if rho < robot_radius:
            raise ValueError(
                f"{where}: `start` {(sx, sy)} overlaps obstacle {i} {tuple(obs[i].tolist())}: "
                f"surface distance {rho:.6g} m < robot_radius {robot_radius:.6g} m"
            )
    keep = _checks.non_negative(where, "keep", keep)
    options = _options(where, sensor, escape, robot_radius, keep)
    table = check_levels(where, levels)
    pol = policy_array(where, policy, step)
    noise_row = noise_array(where, noise, sensor)
    kin = kinematics_array(where, kinematics)
    dwa_row = dwa_array(where, dwa, 1, kinematics)[0]
    index = use_index(where, index, obs.shape[0])
    grid = scene_index(obs, max(rho0, robot_radius) + keep) if index else _PLAIN
    path = np.empty((max_steps + 1, 2))
    clearance = np.empty(max_steps + 1)
    n, status, escapes = kernel.rollout(
        sx, sy, gx, gy, obs, lam, eta, step, robot_radius, zeta, rho0, bool(virtual), max_steps,
        *options, table, table.shape[0], pol, bool(index), *grid.kernel_args(), noise_row,
        _NO_DRAWS, 0, keep, memory_array(where, memory, sensor), watch_array(options, stop_stuck),
        kin, dwa_row, path, clearance,
    )  # fmt: skip
    return Rollout(path[:n].copy(), clearance[:n].copy(), STATUS_NAMES[status], int(escapes))


@dataclass(frozen=True, eq=False)
class BatchResult:
    """Per (candidate, scene) arrays of shape (m, k) from :func:`evaluate_batch`.

    ``status`` holds indices into :data:`STATUS_NAMES`; ``moves`` the number of
    moves; ``length`` the path length [m]; ``min_safe`` the smallest eq. 5 value
    [m]; ``escapes`` the escape's stuck events; ``turn`` the total absolute turn
    along the path [rad].
    """

    d: np.ndarray
    alphapath: np.ndarray
    min_safe: np.ndarray
    status: np.ndarray
    moves: np.ndarray
    length: np.ndarray
    escapes: np.ndarray
    turn: np.ndarray

    @property
    def reached(self) -> np.ndarray:
        return self.status == kernel.REACHED


@dataclass(frozen=True, eq=False)
class PackedScenes:
    """Scenes laid out for the kernel: obstacles concatenated, with offsets."""

    obstacles: np.ndarray  # (N, 3) [m]
    offsets: np.ndarray  # (k + 1,) int64
    starts: np.ndarray  # (k, 2) [m]
    goals: np.ndarray  # (k, 2) [m]
    ids: np.ndarray | None = None  # (k,) each scene's number in the packing it came from
    root: PackedScenes | None = None  # the packing a subset was taken from (it holds the draws)
    root_pos: np.ndarray | None = None  # (k,) each scene's position in ``root``

    def __post_init__(self) -> None:
        if self.ids is None:
            object.__setattr__(self, "ids", np.arange(self.n_scenes, dtype=np.int64))

    @classmethod
    def of(cls, scenes: Scene | Sequence[Scene]) -> PackedScenes:
        if isinstance(scenes, Scene):
            scenes = [scenes]
        if len(scenes) == 0:
            raise ValueError("evaluate_batch(): `scenes` must hold at least one scene; got none")
        arrays = [s.obstacle_array() for s in scenes]
        offsets = np.zeros(len(arrays) + 1, dtype=np.int64)
        offsets[1:] = np.cumsum([a.shape[0] for a in arrays])
        return cls(
            np.ascontiguousarray(np.concatenate(arrays, axis=0).reshape(-1, 3)),
            offsets,
            np.array([s.start for s in scenes], dtype=np.float64),
            np.array([s.goal for s in scenes], dtype=np.float64),
        )

    @property
    def n_scenes(self) -> int:
        return int(self.starts.shape[0])

    def indexes(self, reach: float) -> tuple[np.ndarray, ...]:
        """Every scene's :class:`GridIndex` for ``reach`` [m], flattened for the batch kernel.

        Returns ``(meta (k, 5), start, start_offsets, items, listed, item_offsets,
        near_start, near_items, near_offsets)``; flattened once per reach and kept,
        each scene's index built once (:func:`~vopf_study.engine.index.cached_index`).
        """
        cache = self.__dict__.setdefault("_indexes", {})
        if reach not in cache:
            grids = [
                cached_index(self.obstacles[self.offsets[j] : self.offsets[j + 1]], reach)
                for j in range(self.n_scenes)
            ]
            cache[reach] = _flatten(grids)
        return cache[reach]

    @property
    def largest(self) -> int:
        """The most obstacles in one scene."""
        return int(np.diff(self.offsets).max())

    def subset(self, scenes: Sequence[int]) -> PackedScenes:
        """The scenes ``scenes`` (indices, in that order), packed (their indexes come from
        the per-scene cache)."""
        pick = np.asarray(scenes, dtype=np.int64).ravel()
        if pick.size == 0 or pick.min() < 0 or pick.max() >= self.n_scenes:
            raise ValueError(
                f"PackedScenes.subset(): `scenes` must be indices in 0 .. {self.n_scenes - 1}, "
                f"at least one; got {pick.tolist()}"
            )
        sizes = np.diff(self.offsets)[pick]
        offsets = np.zeros(pick.size + 1, dtype=np.int64)
        offsets[1:] = np.cumsum(sizes)
        parts = [self.obstacles[self.offsets[j] : self.offsets[j + 1]] for j in pick]
        root = self if self.root is None else self.root
        pos = pick if self.root_pos is None else np.asarray(self.root_pos)[pick]
        return PackedScenes(
            np.ascontiguousarray(np.concatenate(parts, axis=0).reshape(-1, 3)),
            offsets,
            np.ascontiguousarray(self.starts[pick]),
            np.ascontiguousarray(self.goals[pick]),
            np.asarray(self.ids)[pick],  # a scene keeps its number: its noise seed
            root,
            pos,
        )

    def draws(
        self, kind: int, beams: int, noise: Noise, max_steps: int, *, build: bool
    ) -> tuple[np.ndarray, np.ndarray, int]:
        """The sensing draws of every scene for its first moves, for the batch kernel.

        ``kind`` is DISC or LIDAR (``beams`` beams); scene j's seed is
        :func:`~vopf_runtime.noise.scene_seed` of ``noise.seed`` and its number
        (:attr:`ids`). Returns ``(draws, starts, rows)``: scene j's draws for moves 0 ..
        rows - 1 begin at ``draws[starts[j]]`` (:func:`~vopf_study.engine.kernel.disc_draws`,
        :func:`~vopf_study.engine.kernel.beam_draws`). The table is drawn for the packing
        a subset came from (:attr:`root`), so a race's rounds read one table, and kept in
        this process, one at a time, keyed by the scenes' numbers and sizes and the noise
        (the draws do not depend on where the discs are): packings of the same scenes share
        it. Drawn only with ``build`` (without, and none kept, ``rows`` is 0), for as many
        moves, up to ``max_steps + 1``, as fit in :data:`DRAWS_BYTES`.
        """
        root = self if self.root is None else self.root
        pos = np.arange(self.n_scenes) if self.root_pos is None else np.asarray(self.root_pos)
        disc = kind == kernel.DISC
        sizes = np.diff(root.offsets) if disc else np.full(root.n_scenes, beams)
        ids = np.asarray(root.ids, dtype=np.int64)
        # the draws depend on the scenes' numbers and sizes, not on where their discs are
        key = (kind, noise.range_sigma, noise.dropout, noise.seed, int(max_steps),
               DRAWS_BYTES, sizes.tobytes(), ids.tobytes())  # fmt: skip
        with _DRAWS_LOCK:
            hit = _DRAWS.get(key)
        if hit is None:
            if not build:
                return _NO_DRAWS, np.zeros(self.n_scenes, dtype=np.int64), 0
            width = 2 * sizes if disc else sizes  # draws per scene and move
            rows = int(min(max_steps + 1, DRAWS_BYTES // max(1, 8 * int(width.sum()))))
            starts = np.zeros(root.n_scenes + 1, dtype=np.int64)
            starts[1:] = np.cumsum(width * rows)
            draws = np.empty(max(1, int(starts[-1])))
            seeds = np.array([scene_seed(noise.seed, int(j)) for j in ids], dtype=np.float64)
            if disc:
                kernel.disc_draws(seeds, sizes.astype(np.int64), starts, rows,
                                  noise.range_sigma, noise.dropout, draws)  # fmt: skip
            else:
                kernel.beam_draws(seeds, int(beams), starts, rows, noise.range_sigma,
                                  noise.dropout, draws)  # fmt: skip
            hit = (draws, starts, rows)
            with _DRAWS_LOCK:
                _DRAWS.clear()  # one table at a time: the noise of the study running
                _DRAWS[key] = hit
        draws, starts, rows = hit
        return draws, starts[pos], rows


def _flatten(grids: Sequence[GridIndex]) -> tuple[np.ndarray, ...]:
    meta = np.stack([g.meta for g in grids])
    start_offsets = np.zeros(len(grids) + 1, dtype=np.int64)
    start_offsets[1:] = np.cumsum([g.start.size for g in grids])
    item_offsets = np.zeros(len(grids) + 1, dtype=np.int64)
    item_offsets[1:] = np.cumsum([g.items.size for g in grids])
    near_offsets = np.zeros(len(grids) + 1, dtype=np.int64)
    near_offsets[1:] = np.cumsum([g.near_items.size for g in grids])
    return (
        meta,
        np.concatenate([g.start for g in grids]),
        start_offsets,
        np.concatenate([g.items for g in grids]),
        np.concatenate([g.listed for g in grids]),
        item_offsets,
        np.concatenate([g.near_start for g in grids]),
        np.concatenate([g.near_items for g in grids]),
        near_offsets,
    )


_PLAIN = plain_index()


def _batch_levels(where: str, levels: Any, m: int) -> np.ndarray:
    if levels is None:
        return np.zeros((m, 0, 3))
    arr = np.asarray(levels, dtype=np.float64)
    if arr.ndim == 2:
        return np.repeat(check_levels(where, arr)[None], m, axis=0)  # writeable: one signature
    if arr.ndim != 3 or arr.shape[0] != m:
        raise ValueError(f"{where}: `levels` must be (L, 3) or ({m}, L, 3); got shape {arr.shape}")
    for i in range(m):
        check_levels(f"{where}: candidate {i}", arr[i])
    return np.array(arr, dtype=np.float64, order="C")  # a writeable copy: one signature


def evaluate_batch(
    params: Any,
    scenes: Scene | Sequence[Scene] | PackedScenes,
    *,
    robot_radius: float,
    margin: float,
    spec: ObjectiveSpec = SEC_3_2,
    zeta: float = ZETA_DEFAULT,
    rho0: float = RHO0_DEFAULT,
    virtual: bool = True,
    max_steps: int = MAX_STEPS_DEFAULT,
    sensor: Sensor | None = None,
    escape: Escape | bool | None = None,
    index: bool | None = None,
    levels: Any = None,
    policy: StepPolicy | None = None,
    max_travel: float | None = None,
    noise: Noise | None = None,
    keep: float = 0.0,
    memory: Memory | None = None,
    stop_stuck: bool = True,
    kinematics: Unicycle | None = None,
    dwa: Any = None,
) -> BatchResult:
    """Roll out every row (lam, eta, step) of ``params`` on every scene, in parallel.

    One jitted, ``prange``-parallel call; no Python object per rollout. A
    candidate with lam <= 0, eta < 0 or step <= 0 raises ``ValueError``.
    ``sensor``, ``escape``, ``index`` and ``policy`` are as in :func:`simulate`
    (a policy's steps replace the ``step`` column; ``index=None`` takes the index
    when the largest scene has :data:`INDEX_FROM` obstacles); ``levels`` is one table
    (L, 3) for every candidate, or one per candidate (m, L, 3). ``max_travel``
    [m] caps each candidate's moves at ``ceil(max_travel / step)`` as well.
    ``noise`` is as in :func:`simulate`, scene j's seed being
    :func:`vopf_runtime.noise.scene_seed` of ``noise.seed`` and j (its number in the
    packing it was taken from, :attr:`PackedScenes.ids`, also in a subset): every
    candidate meets the same noise in a scene (common random numbers); with
    :data:`DRAWS_FROM` candidates or more those numbers are drawn once, for all of
    them (:meth:`PackedScenes.draws`; the same paths bit for bit). ``keep``,
    ``memory`` and ``kinematics`` are as in :func:`simulate` (with a unicycle, ``moves``
    counts control periods and a candidate's step column is its commanded speed, per
    period). ``dwa``
    (a :class:`vopf_runtime.dwa.DwaGains`, or one row of gains per candidate, see
    :func:`dwa_array`) drives every rollout by the dynamic window approach instead.
    """
    where = "evaluate_batch()"
    p = _writeable(np.asarray(params, dtype=np.float64))
    if p.ndim == 1 and p.shape == (3,):
        p = p.reshape(1, 3)
    if p.ndim != 2 or p.shape[1] != 3:
        raise ValueError(
            f"{where}: `params` must be an (m, 3) array of (lam, eta, step); got shape {p.shape}"
        )
    if not np.all(np.isfinite(p)):
        i, c = np.argwhere(~np.isfinite(p))[0]
        raise ValueError(f"{where}: `params[{i}][{c}]` must be finite; got {float(p[i, c])!r}")
    for c, name, ok in (
        (0, "lam", p[:, 0] > 0),
        (1, "eta", p[:, 1] >= 0),
        (2, "step", p[:, 2] > 0),
    ):
        if not np.all(ok):
            i = int(np.flatnonzero(~ok)[0])
            expected = ">= 0" if name == "eta" else "> 0"
            raise ValueError(
                f"{where}: `params[{i}]` {name} must be {expected}; got {float(p[i, c])!r}"
            )
    packed = scenes if isinstance(scenes, PackedScenes) else PackedScenes.of(scenes)
    robot_radius, zeta, rho0, max_steps = _common(where, robot_radius, zeta, rho0, max_steps)
    margin = check_margin(where, margin, spec)
    keep = _checks.non_negative(where, "keep", keep)
    shape = (p.shape[0], packed.n_scenes)
    out_d = np.empty(shape)
    out_alpha = np.empty(shape)
    out_min_safe = np.empty(shape)
    out_status = np.empty(shape, dtype=np.int8)
    out_moves = np.empty(shape, dtype=np.int64)
    out_length = np.empty(shape)
    out_escapes = np.empty(shape, dtype=np.int64)
    out_turn = np.empty(shape)
    options = _options(where, sensor, escape, robot_radius, keep)
    tables = _batch_levels(where, levels, p.shape[0])
    pol = policy_array(where, policy, 0.0)
    travel = 0.0 if max_travel is None else _checks.positive(where, "max_travel", max_travel)
    row = noise_array(where, noise, sensor)
    kin = kinematics_array(where, kinematics)
    dwa_rows = dwa_array(where, dwa, p.shape[0], kinematics)
    noise_rows = np.repeat(row.reshape(1, 4), packed.n_scenes, axis=0)
    if noise is not None:
        ids = np.asarray(packed.ids)
        noise_rows[:, 3] = [scene_seed(noise.seed, int(j)) for j in ids]
    draws, draw_starts, draw_rows = _NO_DRAWS, np.zeros(packed.n_scenes, dtype=np.int64), 0
    if noise is not None and (noise.range_sigma > 0.0 or noise.dropout > 0.0):
        assert sensor is not None  # noise_array saw to a disc or lidar sensor
        draws, draw_starts, draw_rows = packed.draws(
            sensor.code, sensor.beams, noise, max_steps, build=p.shape[0] >= DRAWS_FROM
        )
    index = use_index(where, index, packed.largest)
    if index:
        grids = packed.indexes(max(rho0, robot_radius) + keep)
    else:
        grids = _flatten([_PLAIN] * packed.n_scenes)
    kernel.evaluate_batch(
        p, packed.obstacles, packed.offsets, packed.starts, packed.goals, robot_radius, margin,
        zeta, rho0, bool(virtual), max_steps, travel, *spec.kernel_args(), *options, tables,
        tables.shape[1], pol, bool(index), *grids, noise_rows, draws, draw_starts, draw_rows, keep,
        memory_array(where, memory, sensor), watch_array(options, stop_stuck), kin, dwa_rows,
        out_d, out_alpha, out_min_safe, out_status, out_moves, out_length, out_escapes,
        out_turn,
    )  # fmt: skip
    return BatchResult(
        out_d, out_alpha, out_min_safe, out_status, out_moves, out_length, out_escapes, out_turn
    )
