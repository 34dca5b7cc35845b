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

ir-sim clips the command to its acceleration window afterwards, as it does for
every behaviour. A robot without a lidar, or a scan ir-sim hands over malformed
(wrong lengths, negative or non-numeric ranges), raises :class:`ScanError` (a
``ValueError``) naming the robot and the defect, out of ``env.step()``.

:func:`run_world` drives a world file to the goal, a collision or a step
limit, headless or into a GIF; ``vopf irsim`` is its command line
(docs/irsim.md).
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

import vopf_runtime
from vopf_runtime.controller import Controller, StepResult
from vopf_runtime.errors import TableError
from vopf_runtime.escape import Escape
from vopf_runtime.integrations._drive import ALIGN_DEFAULT, diff_command, omni_command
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
    "RunResult",
    "ScanError",
    "VopfBehavior",
    "behavior_of",
    "fixed_table",
    "resolve_table",
    "run_world",
    "scan_points",
]

BEHAVIOR = "vopf"
"""The behaviour's name in a world file: ``behavior: {name: vopf}``."""
KINEMATICS = ("omni", "diff")

# Keys of a behaviour's dictionary that ir-sim itself reads or passes through.
_IRSIM_KEYS = frozenset(
    {"name", "target_roles", "wander", "loop", "range_low", "range_high", "ego_object",
     "external_objects"}
)  # fmt: skip
_OPTIONS = frozenset({"table", "params", "escape", "speed", "turn_gain", "align", "zeta", "rho0"})


class ScanError(ValueError):
    """The robot's lidar scan is missing or malformed."""


def _robot_name(ego: Any) -> str:
    return str(getattr(ego, "name", "robot"))


def resolve_table(name: str | os.PathLike[str] | ParameterTable) -> ParameterTable:
    """A table by name or path: ``default`` is the lidar-trained ``default-lidar`` table.

    The behaviour senses with a lidar, so ``default`` means the shipped table
    trained with lidar sensing in the loop; ``default-lidar`` and ``paper`` are
    the shipped tables of those names, anything else a table file.
    """
    if isinstance(name, ParameterTable):
        return name
    text = os.fspath(name)
    if text in ("default", "default-lidar"):
        return vopf_runtime.shipped_table("default-lidar")
    if text == "paper":
        return vopf_runtime.shipped_table("paper")
    return vopf_runtime.load_table(Path(text))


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
        else:
            try:
                table = resolve_table(self.options.get("table", "default"))
            except (TableError, OSError) as exc:
                raise ValueError(f"{where}: `table`: {exc}") from None
        kw: dict[str, Any] = {}  # zeta, rho0
        for key in ("zeta", "rho0"):
            if key in self.options:
                kw[key] = _number(where, key, self.options[key], positive=key == "rho0")
        try:
            controller = Controller(table, radius, sensing_range=math.inf, escape=escape, **kw)
        except TableError as exc:
            raise ValueError(f"{where}: {exc}") from None
        dt = float(ego._world_param.step_time)
        vmax = np.asarray(ego.vel_max, dtype=float).ravel()
        top = float(min(vmax[0], vmax[1])) if kinematics == "omni" else float(vmax[0])
        speed = _number(where, "speed", self.options.get("speed", top))
        self.speed = speed
        self.dt = dt
        self.step_size = speed * dt
        self.kinematics = kinematics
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
        result = controller.step(here, (float(g[0]), float(g[1])), points, self.step_size)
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

Outcome = Literal["reached", "collision", "timeout"]


@dataclass(frozen=True)
class RunResult:
    """The outcome of :func:`run_world`: ``reached``, ``collision`` or ``timeout``.

    ``steps``: simulator steps taken; ``time``: simulated time [s];
    ``min_clearance``: the smallest distance between the robot's shape and an
    obstacle's over the run [m] (ir-sim's geometries; ``inf`` without
    obstacles); ``path_length`` [m]; ``escapes``: the escape's stuck events;
    ``stalled``: the controller found no force to follow (the robot stands).
    """

    outcome: Outcome
    steps: int
    time: float
    min_clearance: float
    path_length: float
    escapes: int
    stalled: bool
    world: str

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
        try:
            return _drive(env, path, table, params, escape, speed, max_steps, tmp, gif)
        finally:
            with contextlib.suppress(Exception):
                if gif is None:
                    env.end(ending_time=0.1)
    finally:
        if tmp is not None:
            shutil.rmtree(tmp, ignore_errors=True)


def _drive(
    env: Any,
    path: Path,
    table: str | os.PathLike[str] | ParameterTable | None,
    params: tuple[float, float] | None,
    escape: bool | None,
    speed: float | None,
    max_steps: int,
    tmp: str | None,
    gif: str | os.PathLike[str] | None,
) -> RunResult:
    import shapely  # comes with ir-sim; loaded with the simulation, not with the behaviour

    robots = env.robot_list
    if not robots:
        raise ValueError(f"{path}: expected a robot in the world file; found none")
    robot = robots[0]
    behavior = behavior_of(robot)
    behavior.configure(
        table=table, params=None if params is None else list(params), escape=escape, speed=speed
    )
    obstacles = [o for o in env.obstacle_list if not getattr(o, "unobstructed", False)]
    shapes = np.array([o.geometry for o in obstacles], dtype=object)

    def clearance() -> float:
        if shapes.size == 0:
            return math.inf
        return float(np.min(shapely.distance(robot.geometry, shapes)))

    draw = tmp is not None or not env.headless
    if tmp is not None:
        pm = env._path_manager
        pm.ani_buffer_path = os.path.join(tmp, "buffer")
        pm.ani_path = os.path.join(tmp, "animation")
    if draw:
        env.render()
    least = clearance()
    length = 0.0
    outcome: Outcome = "timeout"
    steps = 0
    last = np.asarray(robot.state, dtype=float).ravel()[:2]
    while steps < max_steps:
        env.step()
        steps += 1
        if draw:
            env.render()
        now = np.asarray(robot.state, dtype=float).ravel()[:2]
        length += float(np.hypot(*(now - last)))
        last = now
        least = min(least, clearance())
        if robot.collision:
            outcome = "collision"
            break
        if robot.arrive:
            outcome = "reached"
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
    last_step = behavior.last
    return RunResult(
        outcome=outcome,
        steps=steps,
        time=steps * float(env.step_time),
        min_clearance=least,
        path_length=length,
        escapes=0 if last_step is None else last_step.escapes,
        stalled=last_step is not None and last_step.status == "stalled",
        world=str(path),
    )
