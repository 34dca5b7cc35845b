"""The runtime controller as a behaviour of the ir-sim simulator (extra ``irsim``).

Importing this module registers the behaviour ``vopf`` in ir-sim's own
behaviour registry (``irsim.lib.behavior.behavior_registry``) for
omnidirectional (``omni``) and differential-drive (``diff``) robots. Import it
before ``irsim.make(...)``; then a robot of a world file drives itself with::

    behavior: {name: vopf}                       # the shipped lidar table, its escape
    behavior: {name: vopf, table: paper}         # another table: default|paper|PATH
    behavior: {name: vopf, params: [0.6, 5.15]}  # fixed lam and eta, no table
    behavior: {name: vopf, escape: false}        # escape forced off (true: on)

Each simulator step the behaviour reads the robot's 2-D lidar scan
(``robot.get_lidar_scan()``), turns its valid returns into world-frame points
with :func:`vopf_runtime.scan_to_points`, asks
:meth:`vopf_runtime.Controller.step` for the next position and returns the
velocity that reaches it within the robot's limits:

* **Step from speed.** The step size is ``speed * step_time`` [m]: ``speed``
  is the behaviour option (m/s), by default the robot's top speed (the smaller
  of ``vel_max``'s two components for ``omni``, ``vel_max[0]`` for ``diff``);
  the table's ``(lam, eta)`` are those of that step size.
* **omni.** The velocity is ``(next - here) / step_time``, turned into the
  robot's body frame (ir-sim's omni command is forward and lateral speed) and
  scaled down as a whole (its direction kept) until both components lie within
  ``vel_max``.
* **diff.** Turn toward the step direction, move only when roughly aligned:
  with ``e`` the heading error to the step direction (wrapped to (-pi, pi]),
  ``omega = clip(turn_gain * e, +-vel_max[1])`` and
  ``v = clip(|step| / step_time * cos(e), 0, vel_max[0])`` when ``|e| <=
  align`` (default 0.5 rad), else ``v = 0`` (turn on the spot). ``turn_gain``
  defaults to ``1 / step_time`` (the whole error in one step, as far as the
  limit allows). The robot never reverses.

* **unicycle.** With ``kinematics: unicycle`` (or a table entry trained for a
  unicycle, on a ``diff`` robot) the controller is a unicycle one
  (``Controller(..., kinematics=Unicycle(...))``, the limits the robot's:
  ``vel_max [v_max, omega_max]``, ``acce [a_max, alpha_max]``, the step time)
  and the behaviour returns :meth:`vopf_runtime.Controller.command`'s
  ``(v, omega)`` from the robot's pose, as the kernel's unicycle does. Without a
  ``table`` option it drives :func:`unicycle_table`.

ir-sim clips the command to its acceleration window afterwards, as it does for
every behaviour. A robot without a lidar, or a scan ir-sim hands over malformed
(wrong lengths, negative or non-numeric ranges), raises :class:`ScanError` (a
``ValueError``) naming the robot and the defect, out of ``env.step()``.

:func:`run_world` drives a world file to the goal, a collision or a step
limit, headless or into a GIF; ``vopf irsim`` is its command line
(docs/irsim.md). :func:`scene_world` builds the world of a disc scene in
memory and :func:`run_scene` drives it (``vopf irsim --scenes``).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import os
import shutil
import tempfile
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np

import vopf_runtime
from vopf_runtime._atomic import atomic_write_text
from vopf_runtime.codec import SHIPPED_TABLES
from vopf_runtime.controller import Controller, StepResult
from vopf_runtime.errors import TableError
from vopf_runtime.escape import Escape
from vopf_runtime.integrations._drive import ALIGN_DEFAULT, diff_command, omni_command
from vopf_runtime.kinematics import Unicycle
from vopf_runtime.policy import StepPolicy
from vopf_runtime.table import ParameterTable

with contextlib.redirect_stdout(io.StringIO()):  # ir-sim prints its GUI-backend attempts
    import irsim
    from irsim.lib.behavior.behavior_registry import (
        behaviors_class_map,
        register_behavior_class,
    )

__all__ = [
    "BEHAVIOR",
    "KINEMATICS",
    "LIDAR_BEAMS",
    "LIDAR_RANGE",
    "UNICYCLE_FALLBACK",
    "UNICYCLE_TABLE",
    "RunResult",
    "ScanError",
    "VopfBehavior",
    "behavior_of",
    "fixed_table",
    "make_env",
    "resolve_table",
    "run_scene",
    "run_world",
    "scan_points",
    "scene_world",
    "unicycle_table",
]

BEHAVIOR = "vopf"
"""The behaviour's name in a world file: ``behavior: {name: vopf}``."""
KINEMATICS = ("omni", "diff")

# Keys of a behaviour's dictionary that ir-sim itself reads or passes through.
_IRSIM_KEYS = frozenset(
    {"name", "target_roles", "wander", "loop", "range_low", "range_high", "ego_object",
     "external_objects"}
)  # fmt: skip
_OPTIONS = frozenset(
    {"table", "params", "escape", "speed", "turn_gain", "align", "zeta", "rho0", "kinematics",
     "accept_kinematics"}
)  # fmt: skip
UNICYCLE_TABLE = "default-unicycle"
"""The shipped table a unicycle drives by default, once the package ships it."""
UNICYCLE_FALLBACK = "default-lidar"
"""Until :data:`UNICYCLE_TABLE` ships: the lidar table, driven as a unicycle
(``accept_kinematics=True``: its gains were tuned for the holonomic robot)."""


class ScanError(ValueError):
    """The robot's lidar scan is missing or malformed."""


def _robot_name(ego: Any) -> str:
    return str(getattr(ego, "name", "robot"))


def resolve_table(name: str | os.PathLike[str] | ParameterTable) -> ParameterTable:
    """A table by name or path: ``default`` is the lidar-trained ``default-lidar`` table.

    The behaviour senses with a lidar, so ``default`` means the shipped table
    trained with lidar sensing in the loop; the name of any other shipped table
    (``default-lidar``, ``paper``, ...) is that table, anything else a table file.
    """
    if isinstance(name, ParameterTable):
        return name
    text = os.fspath(name)
    if text == "default":
        return vopf_runtime.shipped_table("default-lidar")
    if text in SHIPPED_TABLES:
        return vopf_runtime.shipped_table(text)
    return vopf_runtime.load_table(Path(text))


def unicycle_table() -> tuple[ParameterTable, str, bool]:
    """The default table of a unicycle: ``(table, name, accept_kinematics)``.

    The shipped :data:`UNICYCLE_TABLE` when the package has it (trained for a
    unicycle: ``accept_kinematics`` False); until then :data:`UNICYCLE_FALLBACK`,
    the holonomic lidar table, which a unicycle drives only with
    ``accept_kinematics=True``. Switching is adding the table to the package.
    """
    if UNICYCLE_TABLE in SHIPPED_TABLES:
        return vopf_runtime.shipped_table(UNICYCLE_TABLE), UNICYCLE_TABLE, False
    return vopf_runtime.shipped_table(UNICYCLE_FALLBACK), UNICYCLE_FALLBACK, True


def fixed_table(lam: float, eta: float, robot_diameter: float) -> ParameterTable:
    """A one-level table: the same ``(lam, eta)`` at every step size, for one diameter [m]."""
    point = {"lambda": float(lam), "eta": float(eta), "d": 0.0, "alphapath": 0.0}
    doc = {
        "schema_version": "1.1.0",
        "generator": {
            "package": "vopf",
            "version": vopf_runtime.__version__,
            "config_sha256": "0" * 64,
            "seed": None,
            "description": f"fixed lam = {lam}, eta = {eta} (vopf_runtime.integrations.irsim)",
        },
        "created": "2026-01-01T00:00:00Z",
        "policy": "min-F",
        "robots": [
            {
                "robot_diameter": float(robot_diameter),
                "safety_margin": float(robot_diameter) / 2.0,
                "steps": [{"step_size": 1.0, **point, "pareto": [point]}],
            }
        ],
    }
    return vopf_runtime.parse_table(_json_dumps(vopf_runtime.seal_table(doc)))


def _json_dumps(doc: Mapping[str, Any]) -> str:
    return json.dumps(doc)


def _number(where: str, key: str, value: Any, *, positive: bool = True) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ValueError(f"{where}: `{key}` must be a number; got {value!r}")
    x = float(value)
    if not math.isfinite(x) or (positive and not x > 0.0) or x < 0.0:
        bound = "> 0" if positive else ">= 0"
        raise ValueError(f"{where}: `{key}` must be a finite number {bound}; got {value!r}")
    return x


def scan_points(ego: Any, range_cap: float = math.inf) -> list[tuple[float, float]]:
    """The robot's current lidar returns as world-frame points ``(x, y)`` [m].

    Only beams ir-sim marks ``valid`` (a hit within ``[range_min, range_max]``)
    count, and none farther than ``range_cap`` [m]. The pose is the sensor's
    (ir-sim's ``lidar_origin``: the robot's pose with the sensor's offset), as
    of the scan. Raises :class:`ScanError` naming the robot and the defect.
    """
    name = _robot_name(ego)
    lidar = getattr(ego, "lidar", None)
    if lidar is None:
        sensors = [getattr(s, "sensor_type", type(s).__name__) for s in getattr(ego, "sensors", [])]
        raise ScanError(
            f"{name}: the {BEHAVIOR} behaviour needs a 2-D lidar; expected a sensor "
            f"`- name: lidar2d` under the robot's `sensors` in the world file, found "
            f"{sensors or 'no sensors'}"
        )
    try:
        scan = ego.get_lidar_scan()
    except Exception as exc:
        raise ScanError(f"{name}: could not read the lidar scan: {exc}") from exc
    if not isinstance(scan, Mapping):
        raise ScanError(f"{name}: expected the lidar scan as a dict; found {type(scan).__name__}")
    missing = [k for k in ("angle_min", "angle_increment", "ranges", "range_max") if k not in scan]
    if missing:
        raise ScanError(f"{name}: lidar scan: expected the keys {missing}; found {sorted(scan)}")
    try:
        ranges = np.asarray(scan["ranges"], dtype=float).ravel()
    except (TypeError, ValueError):
        raise ScanError(
            f"{name}: lidar scan: `ranges` must be numbers [m]; found {scan['ranges']!r:.80}"
        ) from None
    expected = getattr(lidar, "number", None)
    if expected is not None and ranges.size != int(expected):
        raise ScanError(
            f"{name}: lidar scan: expected {int(expected)} ranges (the sensor's `number`); "
            f"found {ranges.size}"
        )
    negative = np.flatnonzero(ranges < 0.0)
    if negative.size:
        i = int(negative[0])
        raise ScanError(
            f"{name}: malformed lidar scan: `ranges[{i}]` must be >= 0 [m] (NaN or inf for no "
            f"return); got {float(ranges[i])!r} ({negative.size} negative ranges)"
        )
    valid = scan.get("valid")
    if valid is not None:
        mask = np.asarray(valid, dtype=bool).ravel()
        if mask.size != ranges.size:
            raise ScanError(
                f"{name}: lidar scan: expected {ranges.size} `valid` flags (one per range); "
                f"found {mask.size}"
            )
        ranges = np.where(mask, ranges, math.inf)  # a miss reads range_max: no return
    origin = getattr(lidar, "lidar_origin", None)
    if origin is None:
        origin = ego.state
    pose = np.asarray(origin, dtype=float).ravel()
    try:
        range_max = float(scan["range_max"])
        return vopf_runtime.scan_to_points(
            float(pose[0]),
            float(pose[1]),
            float(pose[2]),
            float(scan["angle_min"]),
            float(scan["angle_increment"]),
            ranges.tolist(),
            min(range_max, range_cap) if range_max > 0 else range_max,
            range_min=float(scan.get("range_min", 0.0) or 0.0),
        )
    except (TypeError, ValueError) as exc:
        raise ScanError(f"{name}: malformed lidar scan: {exc}") from None


class VopfBehavior:
    """ir-sim's class-based behaviour ``vopf``: one instance, one controller, per robot.

    ir-sim builds it once per robot from the world file's ``behavior`` dict and
    calls it every step. Construction only records the options (ir-sim
    swallows errors raised there); they are checked at the first step, where a
    bad option raises ``ValueError`` naming the robot and the option.
    ``overrides`` (see :meth:`configure`) take precedence over the world file.
    """

    def __init__(self, object_info: Any = None, **options: Any) -> None:
        self.object_info = object_info
        self.options: dict[str, Any] = {k: v for k, v in options.items() if k not in _IRSIM_KEYS}
        self.controller: Controller | None = None
        self.step_size = math.nan
        self.last: StepResult | None = None
        self.command: tuple[float, float] | None = None  # a unicycle's last (v, omega)
        self.unicycle: Unicycle | None = None
        self.steps = 0

    def configure(self, **overrides: Any) -> None:
        """Override options of the world file (before the first step; ``None`` = keep)."""
        if self.controller is not None:
            raise RuntimeError(f"{BEHAVIOR} behaviour: configure() after the first step")
        for key, value in overrides.items():
            if value is not None:
                self.options[key] = value
        if "table" in overrides and overrides["table"] is not None:
            self.options.pop("params", None)
        if "params" in overrides and overrides["params"] is not None:
            self.options.pop("table", None)

    # --- set-up, at the first step --------------------------------------------------

    def _build(self, ego: Any) -> Controller:
        name = _robot_name(ego)
        where = f"{name}: behaviour {BEHAVIOR}"
        unknown = sorted(set(self.options) - _OPTIONS)
        if unknown:
            raise ValueError(
                f"{where}: unknown option(s) {unknown}; expected some of {sorted(_OPTIONS)}"
            )
        kinematics = getattr(ego, "kinematics", None)
        if kinematics not in KINEMATICS:
            raise ValueError(
                f"{where}: expected kinematics one of {list(KINEMATICS)}; found {kinematics!r}"
            )
        model = self.options.get("kinematics")
        if model not in (None, "holonomic", "unicycle"):
            raise ValueError(
                f"{where}: `kinematics` must be holonomic, unicycle or null (as the table's "
                f"entry says); got {model!r}"
            )
        if model == "unicycle" and kinematics != "diff":
            raise ValueError(
                f"{where}: `kinematics: unicycle` needs a differential-drive robot "
                f"(`kinematics: {{name: diff}}`); found {kinematics!r}"
            )
        accept = self.options.get("accept_kinematics", False)
        if not isinstance(accept, bool):
            raise ValueError(f"{where}: `accept_kinematics` must be true or false; got {accept!r}")
        radius = float(ego.radius)
        escape_opt = self.options.get("escape")
        if escape_opt is not None and not isinstance(escape_opt, bool):
            raise ValueError(f"{where}: `escape` must be true, false or null; got {escape_opt!r}")
        escape: Escape | bool | None = escape_opt
        if "params" in self.options:
            params = self.options["params"]
            if not isinstance(params, Sequence) or isinstance(params, str) or len(params) != 2:
                raise ValueError(f"{where}: `params` must be [lam, eta]; got {params!r}")
            lam = _number(where, "params[0]", params[0])
            eta = _number(where, "params[1]", params[1])
            if lam > 1.0:
                raise ValueError(f"{where}: `params[0]` (lam) must be in (0, 1]; got {lam!r}")
            table = fixed_table(lam, eta, 2.0 * radius)
        elif "table" not in self.options and model == "unicycle":
            table, _, fallback = unicycle_table()
            accept = accept or fallback
        else:
            try:
                table = resolve_table(self.options.get("table", "default"))
            except (TableError, OSError) as exc:
                raise ValueError(f"{where}: `table`: {exc}") from None
        kw: dict[str, Any] = {}  # zeta, rho0
        for key in ("zeta", "rho0"):
            if key in self.options:
                kw[key] = _number(where, key, self.options[key], positive=key == "rho0")
        dt = float(ego._world_param.step_time)
        vmax = np.asarray(ego.vel_max, dtype=float).ravel()
        try:
            trained = table.robot(2.0 * radius).kinematics
        except TableError as exc:
            raise ValueError(f"{where}: {exc}") from None
        unicycle: Unicycle | None = None
        if model == "unicycle" or (model is None and trained is not None and kinematics == "diff"):
            unicycle = _unicycle_of(where, ego, vmax, dt, trained)
        try:
            controller = Controller(
                table, radius, sensing_range=math.inf, escape=escape,
                kinematics="holonomic" if unicycle is None else unicycle,
                accept_kinematics=accept or (unicycle is None and model is None),
                memory=False,  # it senses with a lidar: the disc memory remembers discs
                **kw,
            )  # fmt: skip
        except TableError as exc:
            raise ValueError(f"{where}: {exc}") from None
        top = float(min(vmax[0], vmax[1])) if kinematics == "omni" else float(vmax[0])
        speed = _number(where, "speed", self.options.get("speed", top))
        self.speed = speed
        self.dt = dt
        self.step_size = speed * dt
        self.kinematics = kinematics
        self.unicycle = unicycle
        # a unicycle cruises at `speed` (the study's constant step policy of speed x dt)
        self.policy = None if unicycle is None else StepPolicy.constant(speed * dt)
        self.vmax = vmax
        self.turn_gain = _number(where, "turn_gain", self.options.get("turn_gain", 1.0 / dt))
        self.align = _number(where, "align", self.options.get("align", ALIGN_DEFAULT))
        return controller

    # --- every step -------------------------------------------------------------------

    def __call__(self, ego_object: Any, external_objects: Any = None, **_: Any) -> Any:
        ego = ego_object
        controller = self.controller
        if controller is None:
            controller = self.controller = self._build(ego)
        shape = (2, 1)
        goal = getattr(ego, "goal", None)
        if goal is None or getattr(ego, "arrive", False):
            return np.zeros(shape)
        points = scan_points(ego, controller.reach)
        state = np.asarray(ego.state, dtype=float).ravel()
        here = (float(state[0]), float(state[1]))
        g = np.asarray(goal, dtype=float).ravel()
        target = (float(g[0]), float(g[1]))
        if self.unicycle is not None:
            pose = (here[0], here[1], float(state[2]))
            command = controller.command(pose, target, points, speed=self.policy)
            self.last = command.result
            self.command = (command.v, command.omega)
            self.steps += 1
            return np.array([[command.v], [command.omega]])
        result = controller.step(here, target, points, self.step_size)
        self.last = result
        self.steps += 1
        if result.status == "stalled":
            return np.zeros(shape)
        dx = result.position[0] - here[0]
        dy = result.position[1] - here[1]
        if self.kinematics == "omni":
            return _omni_velocity(dx, dy, float(state[2]), self.dt, self.vmax)
        return _diff_velocity(
            dx, dy, float(state[2]), self.dt, self.vmax, self.turn_gain, self.align
        )


def _unicycle_of(
    where: str, ego: Any, vmax: np.ndarray, dt: float, trained: Unicycle | None
) -> Unicycle:
    """The unicycle of a diff robot: ``vel_max`` [v, omega], ``acce`` [a, alpha], the step
    time; an infinite ``acce`` (ir-sim's default) takes the table entry's limit."""
    acce = np.asarray(getattr(ego.info, "acce", [math.inf, math.inf]), dtype=float).ravel()
    limits = []
    for i, (key, entry_value) in enumerate(
        (("acce[0]", None if trained is None else trained.a_max),
         ("acce[1]", None if trained is None else trained.alpha_max))
    ):  # fmt: skip
        value = float(acce[i]) if acce.size > i else math.inf
        if not math.isfinite(value):
            if entry_value is None:
                raise ValueError(
                    f"{where}: a unicycle needs finite acceleration limits; expected the robot's "
                    f"`acce: [a_max, alpha_max]` in the world file, found `{key}` {value!r} and "
                    f"a table entry without kinematics"
                )
            value = entry_value
        limits.append(value)
    try:
        return Unicycle(float(vmax[0]), float(vmax[1]), limits[0], limits[1], dt)
    except ValueError as exc:
        raise ValueError(f"{where}: the robot's limits: {exc}") from None


def _omni_velocity(dx: float, dy: float, heading: float, dt: float, vmax: np.ndarray) -> Any:
    vx, vy = omni_command(dx, dy, heading, dt, float(vmax[0]), float(vmax[1]))
    return np.array([[vx], [vy]])


def _diff_velocity(
    dx: float, dy: float, heading: float, dt: float, vmax: np.ndarray, gain: float, align: float
) -> Any:
    v, omega = diff_command(dx, dy, heading, dt, float(vmax[0]), float(vmax[1]), gain, align)
    return np.array([[v], [omega]])


def _register() -> None:
    for kinematics in KINEMATICS:
        key = (kinematics, BEHAVIOR)
        if behaviors_class_map.get(key) is VopfBehavior:
            continue
        behaviors_class_map.pop(key, None)  # a reloaded module replaces its own class
        register_behavior_class(kinematics, BEHAVIOR)(VopfBehavior)


_register()


def behavior_of(robot: Any) -> VopfBehavior:
    """The :class:`VopfBehavior` driving ``robot`` (ValueError if it has another behaviour)."""
    handler = getattr(getattr(robot, "obj_behavior", None), "_invoke_func", None)
    if not isinstance(handler, VopfBehavior):
        config = getattr(robot, "beh_config", None)
        raise ValueError(
            f"{_robot_name(robot)}: expected `behavior: {{name: {BEHAVIOR}}}` in the world file "
            f"(kinematics omni or diff); found behavior {config!r}"
        )
    return handler


# --- running a world ----------------------------------------------------------------------

Outcome = Literal["reached", "collision", "timeout", "stalled"]


@dataclass(frozen=True)
class RunResult:
    """The outcome of :func:`run_world` or :func:`run_scene`: ``reached``, ``collision``,
    ``timeout`` or (:func:`run_scene`, which stops there) ``stalled``.

    ``steps``: simulator steps taken; ``time``: simulated time [s];
    ``min_clearance``: the smallest distance between the robot's shape and an
    obstacle's over the run [m] (ir-sim's geometries; ``inf`` without
    obstacles); ``path_length`` [m]; ``escapes``: the escape's stuck events
    (the most the controller counted over the run); ``stalled``: the controller
    found no force to follow (the robot stands); ``turn``: the total absolute
    turn between successive moves of the path [rad] (as the kernel's); ``path``:
    the robot's positions, one row ``(x, y)`` [m] per step, the start first
    (not compared).
    """

    outcome: Outcome
    steps: int
    time: float
    min_clearance: float
    path_length: float
    escapes: int
    stalled: bool
    world: str
    turn: float = 0.0
    path: Any = field(default=None, compare=False, repr=False)

    def line(self) -> str:
        """The one-line summary ``vopf irsim`` prints."""
        return f"{self.outcome} steps={self.steps} min_clearance={self.min_clearance:.3f} m"


def run_world(
    world: str | os.PathLike[str],
    *,
    table: str | os.PathLike[str] | ParameterTable | None = None,
    params: tuple[float, float] | None = None,
    escape: bool | None = None,
    speed: float | None = None,
    max_steps: int = 4000,
    headless: bool = True,
    gif: str | os.PathLike[str] | None = None,
    seed: int | None = 0,
) -> RunResult:
    """Drive the first robot of an ir-sim world file with the ``vopf`` behaviour.

    Runs until the robot arrives (ir-sim's ``arrive``), collides (ir-sim's
    ``collision``) or ``max_steps`` steps have passed. ``table``, ``params``,
    ``escape`` and ``speed`` override the world file's behaviour options.
    ``headless`` draws nothing; ``gif`` renders every step with ir-sim's own
    plotting (matplotlib, Agg) and saves ir-sim's animation there. ``seed``
    seeds ir-sim's random number generator (random obstacles), so that a
    world with random obstacles is the same world every run. Raises
    ``ValueError`` for a world ir-sim cannot load or a robot without the
    behaviour, :class:`ScanError` for a missing or malformed scan.
    """
    path = Path(world)
    if not path.is_file():
        raise ValueError(f"{path}: expected an ir-sim world file (YAML); found no such file")
    if max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1; got {max_steps!r}")
    import matplotlib  # ir-sim's renderer; its backend is chosen before ir-sim draws

    if gif is not None or headless:
        matplotlib.use("Agg")
    tmp = tempfile.mkdtemp(prefix="vopf-irsim-") if gif is not None else None
    try:
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                env = irsim.make(
                    str(path),
                    headless=gif is None and headless,
                    display=not headless and gif is None,
                    save_ani=gif is not None,
                    log_level="ERROR",
                    seed=seed,
                )
        except (ValueError, OSError):
            raise
        except Exception as exc:
            raise ValueError(f"{path}: ir-sim could not load the world: {exc}") from None
        overrides = {"table": table, "params": None if params is None else list(params),
                     "escape": escape, "speed": speed}  # fmt: skip
        try:
            return _drive(env, str(path), overrides, max_steps, tmp, gif)
        finally:
            with contextlib.suppress(Exception):
                if gif is None:
                    env.end(ending_time=0.1)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


# --- a scene, built in memory ---------------------------------------------------------------

SENSING = (BEHAVIOR, "dwa")
"""Behaviours that sense with the lidar: ours, and the DWA peer (vopf_study's ``dwa``)."""
LIDAR_BEAMS = 360
"""Beams of :func:`scene_world`'s lidar: the full circle, 1 degree apart."""
LIDAR_RANGE = 2.5
"""[m] :func:`scene_world`'s lidar range: past the controller's reach (2.1 m with the shipped
lidar table), as ``studies/irsim`` and ``vopf ros-sim``; a longer one costs ray casting only."""


def scene_world(
    start: Sequence[float],
    goal: Sequence[float],
    obstacles: Sequence[Sequence[float]],
    *,
    robot_diameter: float,
    unicycle: Unicycle | None = None,
    speed: float = 0.5,
    control_period: float = 0.1,
    beams: int = LIDAR_BEAMS,
    lidar_range: float = LIDAR_RANGE,
    range_noise: float = 0.0,
    behavior: Mapping[str, Any] | None = None,
    behavior_name: str = BEHAVIOR,
) -> dict[str, Any]:
    """The ir-sim world of a disc scene, as the dict a world file's YAML reads into.

    Each obstacle ``(x, y, r)`` [m] is a static ir-sim circle; the robot is a
    circle of ``robot_diameter`` [m] at ``start``, heading for ``goal`` (a
    unicycle starts facing the goal, as the kernel's), driven by the ``vopf``
    behaviour (``behavior``: its options) and sensing with a 2-D lidar of
    ``beams`` beams over the full circle (``angle_range`` 2 pi (beams - 1) /
    beams: ir-sim spaces them ``angle_range / (number - 1)`` apart), range
    ``lidar_range`` [m], and with ``range_noise`` > 0 ir-sim's own Gaussian range
    noise of that standard deviation [m] (its ``noise: true, std: ...``).

    With ``unicycle`` the robot is ir-sim's differential drive (``diff``) with
    ``vel_max [v_max, omega_max]``, ``vel_min [0, -omega_max]`` (no reverse),
    ``acce [a_max, alpha_max]`` and the step time ``unicycle.dt``, its
    behaviour ``kinematics: unicycle``; without, an omnidirectional one (``omni``)
    of top speed ``speed`` [m/s] and step time ``control_period`` [s].

    ``behavior_name`` another ir-sim behaviour than ``vopf`` (``rvo``, ``sfm``, ``dash``, a
    registered one: ``behavior`` its options) drives the same robot from ir-sim's objects,
    not from a lidar: the robot then has no sensor (no ray casting, no noise draws); but
    the behaviours of :data:`SENSING` (the DWA peer) sense with the lidar as ``vopf`` does.
    """
    robot_radius = float(robot_diameter) / 2.0
    sx, sy = float(start[0]), float(start[1])
    gx, gy = float(goal[0]), float(goal[1])
    rows = [(float(o[0]), float(o[1]), float(o[2])) for o in obstacles]
    xs = [sx, gx, *(r[0] for r in rows)]
    ys = [sy, gy, *(r[1] for r in rows)]
    x0, y0 = math.floor(min(xs) - 1.0), math.floor(min(ys) - 1.0)
    dt = float(unicycle.dt if unicycle is not None else control_period)
    options: dict[str, Any] = {"name": behavior_name}
    if unicycle is not None and behavior_name == BEHAVIOR:
        options["kinematics"] = "unicycle"
    options.update(behavior or {})
    lidar: dict[str, Any] = {
        "name": "lidar2d",
        "range_min": 0.0,
        "range_max": float(lidar_range),
        "angle_range": 2.0 * math.pi * (beams - 1) / beams,
        "number": int(beams),
        "alpha": 0.1,
    }
    if range_noise > 0.0:
        lidar.update({"noise": True, "std": float(range_noise), "angle_std": 0.0})
    robot: dict[str, Any] = {
        "shape": {"name": "circle", "radius": robot_radius},
        "state": [sx, sy, math.atan2(gy - sy, gx - sx)],
        "goal": [gx, gy, 0.0],
        "behavior": options,
        "sensors": [lidar] if behavior_name in SENSING else [],
    }
    if unicycle is not None:
        robot["kinematics"] = {"name": "diff"}
        robot["vel_max"] = [unicycle.v_max, unicycle.omega_max]
        robot["vel_min"] = [0.0, -unicycle.omega_max]
        robot["acce"] = [unicycle.a_max, unicycle.alpha_max]
    else:
        robot["kinematics"] = {"name": "omni"}
        robot["vel_max"] = [float(speed), float(speed)]
        robot["vel_min"] = [-float(speed), -float(speed)]
    world: dict[str, Any] = {
        "world": {
            "width": math.ceil(max(xs) + 1.0) - x0,
            "height": math.ceil(max(ys) + 1.0) - y0,
            "offset": [x0, y0],
            "step_time": dt,
            "sample_time": dt,
            "collision_mode": "stop",
            "control_mode": "auto",
        },
        "robot": [robot],
    }
    groups: dict[float, list[list[float]]] = {}
    for x, y, r in rows:
        groups.setdefault(r, []).append([x, y, 0.0])
    if groups:
        world["obstacle"] = [
            {"number": len(states), "distribution": {"name": "manual"},
             "shape": {"name": "circle", "radius": r}, "state": states}
            for r, states in sorted(groups.items())
        ]  # fmt: skip
    return world


def make_env(world: Mapping[str, Any], *, seed: int | None = 0) -> Any:
    """A headless ir-sim environment of the world dict ``world`` (:func:`scene_world`).

    ir-sim 2.12 reads worlds from files only (``irsim.make`` takes a path), so the
    dict goes through a YAML file in a temporary directory, removed as soon as
    ir-sim has read it. ``seed`` seeds ir-sim's random number generator (its
    lidar noise). Raises ``ValueError`` if ir-sim cannot build the world.
    """
    import yaml  # comes with ir-sim, which reads its worlds with it

    with tempfile.TemporaryDirectory(prefix="vopf-irsim-") as tmp:
        path = os.path.join(tmp, "world.yaml")
        atomic_write_text(path, yaml.safe_dump(dict(world), sort_keys=False))
        try:
            with contextlib.redirect_stdout(io.StringIO()):
                return irsim.make(path, headless=True, display=False, log_level="ERROR",
                                  seed=seed)  # fmt: skip
        except (ValueError, OSError):
            raise
        except Exception as exc:
            raise ValueError(f"ir-sim could not build the world: {exc}") from None


def run_scene(
    start: Sequence[float],
    goal: Sequence[float],
    obstacles: Sequence[Sequence[float]],
    *,
    robot_diameter: float,
    unicycle: Unicycle | None = None,
    speed: float = 0.5,
    control_period: float = 0.1,
    range_noise: float = 0.0,
    seed: int | None = 0,
    max_steps: int = 1000,
    behavior: Mapping[str, Any] | None = None,
    name: str = "scene",
    fast: bool = True,
    behavior_name: str = BEHAVIOR,
) -> RunResult:
    """Drive the ir-sim world of a disc scene (:func:`scene_world`) with the ``vopf``
    behaviour, headless, until the robot arrives, collides, stalls (the controller
    finds no force: the kernel's rollout ends there too) or ``max_steps`` pass.

    ``behavior_name`` drives it with another registered ir-sim behaviour instead
    (``behavior``: its options; :func:`scene_world`), through the same loop: the same
    arrival (ir-sim's ``arrive``), collision (``collision``), least clearance and path;
    it never stalls (``escapes`` 0).

    ``fast`` takes the faster paths of :mod:`vopf_runtime.integrations._irsim_fast`
    (no per-step bookkeeping of the static obstacles, the same run bit for bit; the
    lidar's rays cast to about 1e-15 m of ir-sim's ranges): 10 to 30 times faster
    on BARN. ``False`` runs ir-sim's own code throughout. Either way ir-sim's ray
    caster is as it was afterwards.
    """
    if max_steps < 1:
        raise ValueError(f"max_steps must be an integer >= 1; got {max_steps!r}")
    from vopf_runtime.integrations import _irsim_fast  # ir-sim's internals: on demand

    world = scene_world(
        start, goal, obstacles, robot_diameter=robot_diameter, unicycle=unicycle, speed=speed,
        control_period=control_period, range_noise=range_noise, behavior=behavior,
        behavior_name=behavior_name,
    )  # fmt: skip
    was = _irsim_fast.installed()
    if fast:
        _irsim_fast.install()
    else:
        _irsim_fast.uninstall()
    try:
        env = make_env(world, seed=seed)
        if fast:
            _irsim_fast.lean(env)
        try:
            return _drive(env, name, {}, max_steps, None, None, stop_on_stall=True,
                          ours=behavior_name == BEHAVIOR)  # fmt: skip
        finally:
            with contextlib.suppress(Exception):
                env.end(ending_time=0.0)
    finally:
        if was:
            _irsim_fast.install()
        else:
            _irsim_fast.uninstall()


def _drive(
    env: Any,
    name: str,
    overrides: Mapping[str, Any],
    max_steps: int,
    tmp: str | None,
    gif: str | os.PathLike[str] | None,
    *,
    stop_on_stall: bool = False,
    ours: bool = True,
) -> RunResult:
    import shapely  # comes with ir-sim; loaded with the simulation, not with the behaviour

    robots = env.robot_list
    if not robots:
        raise ValueError(f"{name}: expected a robot in the world file; found none")
    robot = robots[0]
    behavior: VopfBehavior | None = None  # None: another of ir-sim's behaviours drives
    if ours:
        behavior = behavior_of(robot)
        behavior.configure(**overrides)
    obstacles = [o for o in env.obstacle_list if not getattr(o, "unobstructed", False)]
    shapes = np.array([o.geometry for o in obstacles], dtype=object)
    tree = None
    if shapes.size and all(getattr(o, "static", False) for o in obstacles):
        tree = shapely.STRtree(shapes)  # static shapes: the nearest one by the tree

    def clearance() -> float:
        if shapes.size == 0:
            return math.inf
        if tree is not None:
            _, distance = tree.query_nearest(robot.geometry, return_distance=True)
            return float(distance[0])
        return float(np.min(shapely.distance(robot.geometry, shapes)))

    draw = tmp is not None or not env.headless
    if tmp is not None:
        pm = env._path_manager
        pm.ani_buffer_path = os.path.join(tmp, "buffer")
        pm.ani_path = os.path.join(tmp, "animation")
    if draw:
        env.render()
    least = clearance()
    outcome: Outcome = "timeout"
    steps = 0
    escapes = 0
    positions = [np.asarray(robot.state, dtype=float).ravel()[:2].copy()]
    while steps < max_steps:
        env.step()
        steps += 1
        if draw:
            env.render()
        positions.append(np.asarray(robot.state, dtype=float).ravel()[:2].copy())
        least = min(least, clearance())
        last_step = None if behavior is None else behavior.last
        if last_step is not None and last_step.escapes > escapes:
            escapes = last_step.escapes
        if robot.collision:
            outcome = "collision"
            break
        if robot.arrive:
            outcome = "reached"
            break
        if stop_on_stall and last_step is not None and last_step.status == "stalled":
            outcome = "stalled"
            break
    if tmp is not None and gif is not None:
        if hasattr(env, "_world"):  # draw the last step too, whatever ir-sim's sample_time
            env._world.sampling = True
        env.render()
        with warnings.catch_warnings():  # ir-sim's own use of imageio's deprecated imread
            warnings.simplefilter("ignore", DeprecationWarning)
            env.end(ending_time=0.1, ani_name="run")
        made = os.path.join(tmp, "animation", "run.gif")
        if not os.path.isfile(made):
            raise ValueError(f"{gif}: ir-sim saved no animation (looked for {made})")
        out = Path(gif)
        out.parent.mkdir(parents=True, exist_ok=True)
        shutil.move(made, out)
    last_step = None if behavior is None else behavior.last
    path = np.array(positions)
    moves = np.diff(path, axis=0)
    return RunResult(
        outcome=outcome,
        steps=steps,
        time=steps * float(env.step_time),
        min_clearance=least,
        path_length=float(np.hypot(moves[:, 0], moves[:, 1]).sum()),
        escapes=escapes,
        stalled=last_step is not None and last_step.status == "stalled",
        world=name,
        turn=_total_turn(moves),
        path=path,
    )


def _total_turn(moves: np.ndarray) -> float:
    """The sum of ``|signed turn|`` between successive moves [rad], as the kernel's:
    ``atan2(cross, dot)``, 0 where a move is empty, a reversal ``pi``."""
    if len(moves) < 2:
        return 0.0
    a, b = moves[:-1], moves[1:]
    cross = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    dot = a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1]
    return float(np.abs(np.arctan2(cross, dot)).sum())
