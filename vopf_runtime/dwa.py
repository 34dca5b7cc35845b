"""The dynamic window approach (DWA), a peer planner to compare the field with.

Fox, Burgard and Thrun, "The dynamic window approach to collision avoidance",
IEEE Robotics & Automation Magazine 4(1), 1997; the local planner of ROS's
``move_base`` (``dwa_local_planner``) and PythonRobotics' ``dynamic_window_approach``
follow it. Each control period ``dt`` [s] the unicycle (:mod:`vopf_runtime.kinematics`)
with speed ``v`` and turn rate ``omega``:

1. **Window** (:func:`window`): the commands it can reach within one period,
   ``v +- a_max dt`` within ``[0, v_max]`` (and no faster than it can stop at the
   goal, ``sqrt(2 a_max d_goal)``), ``omega +- alpha_max dt`` within
   ``[-omega_max, omega_max]``; sampled on a grid of ``v_samples`` x ``w_samples``.
2. **Trajectories** (:func:`arc_clearance`): each sample held for ``horizon`` [s],
   integrated exactly along its arc (:func:`vopf_runtime.kinematics.integrate`) at
   every period; its clearance is the least surface distance minus the robot's
   ``radius`` over those poses, against the sensed obstacles (discs, or lidar hits
   with the kept clearance as radius, as the field sees them).
3. **Admissible** (Fox et al., eq. 14): a sample whose arc touches an obstacle
   (comes closer than ``min(0, the clearance now)``) is admissible only if the robot
   stops before the touch: :func:`vopf_runtime.kinematics.stopping_distance` at its
   speed is at most the arc length run before it.
4. **Cost**, least wins (:func:`command`): ``heading + clearance_gain * (1 -
   min(clear, CLEARANCE_CAP) / CLEARANCE_CAP) + speed_gain * (1 - v / v_max)``;
   ``heading`` is the angle between the arc's last heading and the direction from
   its last pose to the goal, over pi (PythonRobotics' ``calc_to_goal_cost``), or 0
   for an arc that reaches the goal (it ends there). Ties
   go to the straighter arc, then to the slower speed.

With no admissible sample the robot brakes as hard as it can (``v - a_max dt``)
on the clearest arc of that speed. A robot that stands still and chooses to
stand turns right in place as fast as it may (PythonRobotics' "robot stuck" rule;
``move_base`` would call its rotate-in-place recovery): a disc turning in place
touches nothing, and the turn opens arcs the window did not hold. A run that comes
no closer to the goal for :data:`STALL_TIME` ends ``stuck``. The gains are parameters
(:class:`DwaGains`): tuned by NSGA-II on the training worlds, as the field's are
(docs/peers.md). Scalar Python using :mod:`math` alone; :mod:`vopf_study` compiles
the same functions with numba. Units: metres, radians, seconds.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from . import _checks
from .kinematics import integrate, stopping_distance, wrap

__all__ = [
    "CLEARANCE_CAP",
    "FIELDS",
    "GAIN_NAMES",
    "GOAL_TOLERANCE",
    "STALL_TIME",
    "STILL",
    "TABLE_FORMAT",
    "DwaEntry",
    "DwaGains",
    "DwaTable",
    "arc_clearance",
    "command",
    "load_dwa_table",
    "shipped_dwa_table",
    "window",
]

CLEARANCE_CAP = 1.0  # [m] a trajectory this clear of everything counts as in the open
GOAL_TOLERANCE = 0.1  # [m] the robot has arrived this close to the goal (ir-sim's threshold)
STILL = 1e-3  # [m/s] slower than this, the robot stands still (PythonRobotics' stuck flag)
STALL_TIME = 20.0  # [s] a run that comes no closer to the goal for this long is stuck
GAIN_NAMES = ("clearance_gain", "speed_gain", "horizon")
"""The gains NSGA-II tunes, in the order of :meth:`DwaGains.array`'s first three."""


@dataclass(frozen=True)
class DwaGains:
    """The DWA's parameters: the weights of its cost (the heading term's weight is 1),
    the prediction ``horizon`` [s] and the sampling of the window.

    The samples are those of ``dwa_local_planner`` (``vx_samples`` 3, ``vth_samples``
    20) in between; the shipped gains are NSGA-II's (docs/peers.md). A bad value raises
    ``ValueError`` naming it.
    """

    clearance_gain: float = 1.0
    speed_gain: float = 1.0
    horizon: float = 1.5  # [s]
    v_samples: int = 5
    w_samples: int = 15

    def __post_init__(self) -> None:
        for name in ("clearance_gain", "speed_gain"):
            object.__setattr__(
                self, name, _checks.non_negative("DwaGains", name, getattr(self, name))
            )
        object.__setattr__(self, "horizon", _checks.positive("DwaGains", "horizon", self.horizon))
        for name in ("v_samples", "w_samples"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"DwaGains: `{name}` must be an integer >= 1; got {value!r}")

    def array(self) -> tuple[float, float, float, float, float]:
        """(clearance_gain, speed_gain, horizon, v_samples, w_samples): the kernel's row."""
        return (self.clearance_gain, self.speed_gain, self.horizon,
                float(self.v_samples), float(self.w_samples))  # fmt: skip

    def to_json(self) -> dict[str, Any]:
        return {
            "clearance_gain": self.clearance_gain,
            "speed_gain": self.speed_gain,
            "horizon": self.horizon,
            "v_samples": self.v_samples,
            "w_samples": self.w_samples,
        }

    @classmethod
    def from_json(cls, doc: Any, where: str = "dwa gains") -> DwaGains:
        if not isinstance(doc, dict):
            raise ValueError(f"{where}: expected an object of gains; found {type(doc).__name__}")
        known = set(FIELDS)
        unknown = sorted(set(doc) - known)
        if unknown:
            raise ValueError(
                f"{where}: unknown key {unknown[0]!r}; expected some of {', '.join(sorted(known))}"
            )
        try:
            return cls(**doc)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"{where}: {exc}") from None


FIELDS = tuple(f.name for f in dataclasses.fields(DwaGains))
"""The names of :class:`DwaGains`' fields: a gains object's keys."""


def window(
    v: float, omega: float, goal_distance: float,
    v_max: float, omega_max: float, a_max: float, alpha_max: float, dt: float,
) -> tuple[float, float, float, float]:  # fmt: skip
    """The dynamic window ``(v_lo, v_hi, w_lo, w_hi)``: the speeds [m/s] and turn rates
    [rad/s] reachable within one period ``dt`` [s] from ``(v, omega)``, within the
    limits, no faster than the robot can stop in ``goal_distance`` [m]."""
    v_lo = v - a_max * dt
    v_lo = v_lo if v_lo > 0.0 else 0.0
    v_hi = v + a_max * dt
    v_hi = v_hi if v_hi < v_max else v_max
    stop = math.sqrt(2.0 * a_max * goal_distance)
    if stop < v_hi:
        v_hi = stop if stop > v_lo else v_lo
    if v_lo > v_hi:
        v_lo = v_hi
    w_lo = omega - alpha_max * dt
    w_lo = w_lo if w_lo > -omega_max else -omega_max
    w_hi = omega + alpha_max * dt
    w_hi = w_hi if w_hi < omega_max else omega_max
    if w_lo > w_hi:
        w_lo = w_hi
    return v_lo, v_hi, w_lo, w_hi


def _near_segment(gx: float, gy: float, ax: float, ay: float, bx: float, by: float) -> float:
    """Distance [m] from ``(gx, gy)`` to the segment from ``(ax, ay)`` to ``(bx, by)``."""
    dx = bx - ax
    dy = by - ay
    n2 = dx * dx + dy * dy
    t = 0.0 if n2 == 0.0 else ((gx - ax) * dx + (gy - ay) * dy) / n2
    t = 0.0 if t < 0.0 else (1.0 if t > 1.0 else t)
    return math.hypot(gx - ax - t * dx, gy - ay - t * dy)


def arc_clearance(
    x: float, y: float, theta: float, v: float, omega: float, dt: float, periods: int,
    obstacles: Sequence[Sequence[float]], n_obstacles: int, radius: float, floor: float,
    gx: float, gy: float,
) -> tuple[float, float, float, float, float, bool]:  # fmt: skip
    """The arc of ``(v, omega)`` held for ``periods`` periods of ``dt`` [s] from ``(x, y,
    theta)``, up to the goal ``(gx, gy)``: ``(clear, free, ex, ey, etheta, home)``, the least
    clearance [m] (surface distance minus ``radius``, capped at :data:`CLEARANCE_CAP`) over
    its poses, the arc length [m] run before the first pose closer than ``floor`` [m]
    (``inf`` if none), its last pose, and whether its chord of that period passes within
    half :data:`GOAL_TOLERANCE` of the goal (the arc ends there; half, so that a
    simulator's own integration of the arc, ir-sim's Euler step, still arrives)."""
    clear = CLEARANCE_CAP
    free = math.inf
    px = x
    py = y
    pt = theta
    run = v * dt
    for k in range(periods):
        qx = px
        qy = py
        px, py, pt = integrate(px, py, pt, v, omega, dt)
        home = _near_segment(gx, gy, qx, qy, px, py) <= 0.5 * GOAL_TOLERANCE
        for i in range(n_obstacles):
            row = obstacles[i]
            dx = px - row[0]
            dy = py - row[1]
            lim = clear + radius + row[2]
            c2 = dx * dx + dy * dy
            if c2 >= lim * lim:
                continue  # no nearer than the least so far: no square root
            c = math.sqrt(c2) - row[2] - radius
            if c < clear:
                clear = c
        if clear < floor and free == math.inf:
            free = k * run  # the pose before was the last one clear
            return clear, free, px, py, pt, False  # a touch: the rest of the arc is not needed
        if home:
            return clear, free, px, py, pt, True
    return clear, free, px, py, pt, False


def command(
    x: float, y: float, theta: float, v: float, omega: float, gx: float, gy: float,
    obstacles: Sequence[Sequence[float]], n_obstacles: int, radius: float, clearance: float,
    v_max: float, omega_max: float, a_max: float, alpha_max: float, dt: float,
    clearance_gain: float, speed_gain: float, horizon: float, v_samples: int, w_samples: int,
) -> tuple[float, float]:  # fmt: skip
    """The DWA's command ``(v, omega)`` for the next period (module docstring).

    ``(x, y, theta)`` the pose the robot believes, ``(v, omega)`` its current command,
    ``(gx, gy)`` the goal [m]; ``obstacles[:n_obstacles]`` rows ``(x, y, r)`` as sensed;
    ``clearance`` [m] the surface distance to the nearest of them now.
    """
    d_goal = math.hypot(gx - x, gy - y)
    v_lo, v_hi, w_lo, w_hi = window(v, omega, d_goal, v_max, omega_max, a_max, alpha_max, dt)
    periods = int(math.ceil(horizon / dt - 1e-9))
    if periods < 1:
        periods = 1
    now = clearance - radius
    floor = now if now < 0.0 else 0.0  # deeper than now, or touching, is a contact
    open_space = now - v_hi * dt * periods >= CLEARANCE_CAP  # nothing near any arc
    best = math.inf
    best_v = v_lo
    best_w = 0.0 if w_lo <= 0.0 <= w_hi else (w_lo if w_lo > 0.0 else w_hi)
    widest = -math.inf
    brake_w = best_w
    for a in range(v_samples):
        vs = v_lo if v_samples == 1 else v_lo + (v_hi - v_lo) * a / (v_samples - 1)
        need = stopping_distance(vs, a_max, dt) if vs > 0.0 else 0.0
        for b in range(w_samples):
            ws = (
                0.5 * (w_lo + w_hi)
                if w_samples == 1
                else w_lo + (w_hi - w_lo) * b / (w_samples - 1)
            )
            clear, free, ex, ey, et, home = arc_clearance(
                x, y, theta, vs, ws, dt, periods, obstacles, 0 if open_space else n_obstacles,
                radius, floor, gx, gy,
            )  # fmt: skip
            if a == 0 and clear > widest:  # the hardest braking: keep the clearest arc
                widest = clear
                brake_w = ws
            if free < math.inf:
                if need > free:
                    continue  # cannot stop before the touch: not admissible
            heading = 0.0 if home else abs(wrap(math.atan2(gy - ey, gx - ex) - et)) / math.pi
            cost = (heading + clearance_gain * (1.0 - clear / CLEARANCE_CAP)
                    + speed_gain * (1.0 - vs / v_max))  # fmt: skip
            if cost < best or (cost == best and abs(ws) < abs(best_w)):
                best = cost
                best_v = vs
                best_w = ws
    if best == math.inf:  # nothing admissible: brake, on the clearest arc
        return v_lo, brake_w
    if best_v < STILL and v < STILL:  # standing, and choosing to stand: turn away (right)
        w = omega - alpha_max * dt
        return best_v, (w if w > -omega_max else -omega_max)
    return best_v, best_w


# --- the DWA's table: its tuned gains per robot and speed ----------------------

TABLE_FORMAT = "vopf-dwa-table/1"
SHIPPED = "dwa-table.json"  # in vopf_runtime/data, written by studies/barn_train_dwa.toml


@dataclass(frozen=True)
class DwaEntry:
    """One robot's tuned gains: its diameter [m], top speed [m/s], the margin [m] and kept
    clearance [m] it was tuned for, its sensor's kind, and the gains."""

    robot_diameter: float
    max_speed: float
    margin: float
    keep: float
    sensor: str
    gains: DwaGains

    def to_json(self) -> dict[str, Any]:
        return {
            "robot_diameter": self.robot_diameter,
            "max_speed": self.max_speed,
            "margin": self.margin,
            "keep": self.keep,
            "sensor": self.sensor,
            "gains": self.gains.to_json(),
        }


@dataclass(frozen=True)
class DwaTable:
    """Entries of tuned DWA gains (:data:`TABLE_FORMAT`), and where they came from."""

    entries: tuple[DwaEntry, ...]
    source: dict[str, Any]

    def entry(self, robot_diameter: float, max_speed: float) -> DwaEntry:
        """The entry for a robot of ``robot_diameter`` [m] at ``max_speed`` [m/s]: of the
        entries of the smallest diameter no smaller than it (0.1 % tolerance), the one of
        the nearest speed. Raises ``ValueError`` naming the diameters when none fits."""
        dia = _checks.positive("DwaTable.entry()", "robot_diameter", robot_diameter)
        speed = _checks.positive("DwaTable.entry()", "max_speed", max_speed)
        fits = [e for e in self.entries if e.robot_diameter * 1.001 >= dia]
        if not fits:
            have = ", ".join(f"{e.robot_diameter:g}" for e in self.entries)
            raise ValueError(
                f"DWA table: no entry for a robot of diameter {dia:g} m; expected one of at "
                f"most the largest entry's; found diameters {have} m"
            )
        smallest = min(e.robot_diameter for e in fits)
        same = [e for e in fits if e.robot_diameter == smallest]
        return min(same, key=lambda e: (abs(e.max_speed - speed), e.max_speed))

    def to_json(self) -> dict[str, Any]:
        return {
            "format": TABLE_FORMAT,
            "source": self.source,
            "entries": [e.to_json() for e in self.entries],
        }

    @classmethod
    def from_json(cls, doc: Any, where: str = "DWA table") -> DwaTable:
        """The table of ``doc``; ``ValueError`` naming ``where`` and the field for a bad one."""
        if not isinstance(doc, dict) or doc.get("format") != TABLE_FORMAT:
            found = doc.get("format") if isinstance(doc, dict) else type(doc).__name__
            raise ValueError(f"{where}: expected format {TABLE_FORMAT!r}; found {found!r}")
        rows = doc.get("entries")
        if not isinstance(rows, list) or not rows:
            raise ValueError(f"{where}: `entries` must be a non-empty list; found {rows!r:.60}")
        entries = []
        for i, row in enumerate(rows):
            at = f"{where}: entries[{i}]"
            if not isinstance(row, dict):
                raise ValueError(f"{at}: expected an object; found {type(row).__name__}")
            try:
                entries.append(
                    DwaEntry(
                        _checks.positive(at, "robot_diameter", row.get("robot_diameter")),
                        _checks.positive(at, "max_speed", row.get("max_speed")),
                        _checks.non_negative(at, "margin", row.get("margin")),
                        _checks.non_negative(at, "keep", row.get("keep")),
                        str(row.get("sensor", "")),
                        DwaGains.from_json(row.get("gains"), f"{at}.gains"),
                    )
                )
            except (TypeError, ValueError) as exc:
                raise ValueError(str(exc) if str(exc).startswith(at) else f"{at}: {exc}") from None
        source = doc.get("source", {})
        return cls(tuple(entries), source if isinstance(source, dict) else {})


def load_dwa_table(path: str | os.PathLike[str]) -> DwaTable:
    """Read a DWA table file; ``ValueError`` naming the file for a bad one."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the DWA table: {exc.strerror or exc}") from None
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{path}: not JSON: {exc}") from None
    return DwaTable.from_json(doc, str(path))


def shipped_dwa_table() -> DwaTable:
    """The DWA gains shipped in the package (tuned on BARN's training worlds)."""
    return load_dwa_table(Path(__file__).parent / "data" / SHIPPED)
