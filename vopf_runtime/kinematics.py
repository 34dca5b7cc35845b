"""Robot models: the holonomic point of the paper, or a unicycle that tracks the field.

The field's step rule (:func:`vopf_runtime.law.advance`) moves a holonomic robot
one step along F/|F| each period. A unicycle (a differential-drive robot) has a
heading and cannot move sideways: each control period ``dt`` [s] it takes the
point the holonomic rule would move to (the *target*) and :func:`track` turns
it into a command ``(v, omega)`` within its limits; :func:`integrate` moves the
pose along the exact arc of that command. The rules are stated in
docs/model.md ("The unicycle").

Every function is plain scalar Python using :mod:`math` alone, so the runtime
calls it directly and :mod:`vopf_study` compiles the very same functions with
numba (``vopf_study.engine.law``). Standard library only.

Units: metres, radians, seconds; ``v`` [m/s], ``omega`` [rad/s].
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from . import _checks
from .policy import CLEARANCE, clearance_step

__all__ = [
    "HEADING_GAIN",
    "HOLONOMIC",
    "HOLONOMIC_ROW",
    "KINEMATICS_NAMES",
    "STEP_FLOOR",
    "SWEEP",
    "UNICYCLE",
    "Unicycle",
    "cruise",
    "headway",
    "integrate",
    "pace",
    "stopping_distance",
    "stopping_speed",
    "track",
    "wrap",
]

HOLONOMIC, UNICYCLE = 0, 1
KINEMATICS_NAMES = ("holonomic", "unicycle")
HEADING_GAIN = 0.5  # share of the heading error the turn rate asks to remove in one period
STEP_FLOOR = 0.01  # [m] the smallest step size without a table's levels (see :func:`pace`)
SWEEP = 0.2  # [m] the arc the speed may count on is clear by this much on either side
_SERIES = 1e-4  # [rad] below this half-turn per period, sin(u)/u is its series


def wrap(angle: float) -> float:
    """``angle`` [rad] wrapped into [-pi, pi) (an angle there comes back unchanged)."""
    if -math.pi <= angle < math.pi:
        return angle
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def _clip(x: float, bound: float) -> float:
    """``x`` clipped to [-bound, bound]."""
    if x > bound:
        return bound
    if x < -bound:
        return -bound
    return x


def pace(v: float, dt: float, floor: float) -> float:
    """The step size [m] the field is looked up at: the travel ``v * dt`` of one period
    at the current speed ``v`` [m/s], at least ``floor`` [m] (the table's smallest
    step level, or :data:`STEP_FLOOR`)."""
    s = v * dt
    return s if s > floor else floor


def cruise(
    clearance: float,
    robot_radius: float,
    v_max: float,
    dt: float,
    kind: int,
    slowest: float,
    fastest: float,
    slow_within: float,
) -> float:
    """The commanded speed [m/s]: the step ``fastest`` [m] covered in one period ``dt`` [s]
    (a constant policy), or with a clearance policy the policy's step at ``clearance`` [m]
    (:func:`vopf_runtime.policy.clearance_step`, from ``slowest`` to ``fastest`` [m]) per
    period; at most ``v_max`` [m/s] either way."""
    if kind != CLEARANCE:
        speed = fastest / dt
    else:
        speed = clearance_step(clearance, robot_radius, slowest, fastest, slow_within) / dt
    return speed if speed < v_max else v_max


def headway(
    qx: float,
    qy: float,
    theta: float,
    kappa: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    radius: float,
    horizon: float,
) -> float:
    """The room ahead [m]: the arc length the robot's disc of ``radius`` [m] at
    ``(qx, qy)``, heading ``theta`` [rad], can run along the arc of curvature ``kappa``
    [1/m] (> 0 turning left; 0 straight) before it overlaps one of
    ``obstacles[:n_obstacles]`` (rows ``(x, y, r)``: sensed discs, or lidar hits with
    the kept clearance as radius); ``horizon`` [m] if none within it.

    The arc is ``(sin(kappa s) / kappa, (1 - cos(kappa s)) / kappa)`` in the robot's
    frame, ``s`` its length. An obstacle the disc overlaps already counts as 0 ahead
    if the heading points toward its centre, and not at all if it points away.
    """
    c = math.cos(theta)
    sn = math.sin(theta)
    straight = abs(kappa) < 1e-9
    rho = 0.0 if straight else 1.0 / kappa  # signed radius: the centre at (0, rho)
    big = abs(rho)
    start = -0.5 * math.pi if rho > 0.0 else 0.5 * math.pi  # the pose, seen from the centre
    room = horizon
    for i in range(n_obstacles):
        row = obstacles[i]
        dx = row[0] - qx
        dy = row[1] - qy
        reach = row[2] + radius
        d2 = dx * dx + dy * dy
        if math.sqrt(d2) - reach >= room:  # no arc shorter than the room gets there
            continue
        f = c * dx + sn * dy  # the obstacle in the robot's frame: ahead, to the left
        left = c * dy - sn * dx
        if d2 <= reach * reach:  # overlapping already
            if f > 0.0:
                return 0.0
            continue
        if straight:
            if f <= 0.0:
                continue
            disc = f * f - (d2 - reach * reach)
            if disc < 0.0:
                continue
            t = f - math.sqrt(disc)
        else:
            ly = left - rho
            gap = math.sqrt(f * f + ly * ly)  # centre to centre
            if gap >= big + reach or gap <= big - reach or gap <= reach - big:
                continue  # the arc's circle misses the grown disc
            cosine = (big * big + gap * gap - reach * reach) / (2.0 * big * gap)
            half = math.acos(cosine if cosine < 1.0 else 1.0)
            mid = math.atan2(ly, f)
            t = math.inf
            for a in (mid - half, mid + half):
                turned = (a - start) if kappa > 0.0 else (start - a)
                turned = turned % (2.0 * math.pi)
                if big * turned < t:
                    t = big * turned
        if t < room:
            room = t
    return room


def stopping_distance(v: float, a_max: float, dt: float) -> float:
    """An upper bound [m] on the travel of a robot at ``v`` [m/s] that holds it for one
    period ``dt`` [s] and then brakes by ``a_max dt`` [m/s] each period: ``v dt / 2 +
    v**2 / (2 a_max) + a_max dt**2 / 8`` (the staircase's sum, ``v dt + (v - a_max dt)
    dt + ...``, exceeds the first two terms by at most the third)."""
    return 0.5 * v * dt + v * v / (2.0 * a_max) + 0.125 * a_max * dt * dt


def stopping_speed(room: float, a_max: float, dt: float) -> float:
    """The largest speed [m/s] whose :func:`stopping_distance` is ``room`` [m]: ``(sqrt((a_max
    dt)**2 + 8 a_max r) - a_max dt) / 2`` with ``r = room - a_max dt**2 / 8`` (0 if that is
    not positive; ``inf`` for an infinite room)."""
    if not room < math.inf:
        return math.inf
    h = a_max * dt
    r = room - 0.125 * h * dt
    if not r > 0.0:
        return 0.0
    return 0.5 * (math.sqrt(h * h + 8.0 * a_max * r) - h)


def track(
    qx: float,
    qy: float,
    theta: float,
    tx: float,
    ty: float,
    gx: float,
    gy: float,
    v: float,
    omega: float,
    speed: float,
    v_max: float,
    omega_max: float,
    a_max: float,
    alpha_max: float,
    dt: float,
    clearance: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    radius: float,
) -> tuple[float, float]:
    """The tracking rule: the command ``(v, omega)`` that steers the pose toward the target.

    From the pose ``(qx, qy, theta)``, the current command ``(v, omega)``, the target
    ``(tx, ty)`` [m] and the goal ``(gx, gy)`` [m], with ``speed`` [m/s] the commanded
    speed (:func:`cruise`), the sensed ``obstacles[:n_obstacles]`` (as the field sees
    them, grown by the kept clearance) around the robot's disc of ``radius`` [m] and
    ``clearance`` [m], the distance to the nearest of their surfaces:

    * heading error ``e = wrap(atan2(ty - qy, tx - qx) - theta)`` (0 on the target);
    * desired turn rate ``sign(e) * min(HEADING_GAIN |e| / dt, omega_max,
      sqrt(2 alpha_max |e|))``: half the error per period, no faster than the robot
      can stop turning within ``|e|``;
    * desired speed ``min(speed, v_max, sqrt(2 a_max d_goal)) * max(0, cos e)``,
      ``d_goal`` the distance to the goal: slower as the heading errs, turning in place
      when the target is abeam or behind, and no faster than it can stop at the goal;
    * each changes by at most ``a_max dt`` and ``alpha_max dt`` from the current
      command, then is clipped to ``[0, v_max]`` and ``[-omega_max, omega_max]``;
    * the room caps the speed at :func:`stopping_speed` (no lower than ``v - a_max dt``,
      the most it can brake): the larger of the gap ``clearance - radius`` (a path no
      longer than that cannot touch anything, however it turns) and the room ahead
      along the arc of the command (:func:`headway`, curvature ``omega / v``, with the
      disc widened by :data:`SWEEP` for the turns the arc does not foresee).
    """
    dx = tx - qx
    dy = ty - qy
    e = 0.0
    if dx != 0.0 or dy != 0.0:
        e = wrap(math.atan2(dy, dx) - theta)
    size = abs(e)
    want_w = HEADING_GAIN * size / dt
    if want_w > omega_max:
        want_w = omega_max
    stop = math.sqrt(2.0 * alpha_max * size)
    if want_w > stop:
        want_w = stop
    if e < 0.0:
        want_w = -want_w
    cap = speed if speed < v_max else v_max
    brake = math.sqrt(2.0 * a_max * math.hypot(gx - qx, gy - qy))
    if brake < cap:
        cap = brake
    c = math.cos(e)
    want_v = cap * c if c > 0.0 else 0.0
    if dx == 0.0 and dy == 0.0:
        want_v = 0.0
    v_new = v + _clip(want_v - v, a_max * dt)
    if v_new > v_max:
        v_new = v_max
    if v_new < 0.0:
        v_new = 0.0
    w_new = _clip(omega + _clip(want_w - omega, alpha_max * dt), omega_max)
    if v_new > 0.0 and n_obstacles > 0:
        need = stopping_distance(v_new, a_max, dt)
        room = headway(qx, qy, theta, w_new / v_new, obstacles, n_obstacles, radius + SWEEP, need)
        gap = clearance - radius  # any path this short stays clear, whatever it turns
        if gap > room:
            room = gap
        if room < need:
            safe = stopping_speed(room, a_max, dt)
            least = v - a_max * dt
            v_new = safe if safe > least else least
            if v_new < 0.0:
                v_new = 0.0
    return v_new, w_new


def integrate(
    x: float, y: float, theta: float, v: float, omega: float, dt: float
) -> tuple[float, float, float]:
    """The pose after ``dt`` [s] at constant ``(v, omega)``: the exact arc.

    ``x + v/omega (sin(theta + omega dt) - sin theta)`` and ``y - v/omega (cos(theta +
    omega dt) - cos theta)``, written in the half-angle form ``x + v dt sinc(a) cos(theta
    + a)``, ``y + v dt sinc(a) sin(theta + a)`` with ``a = omega dt / 2`` and ``sinc(a) =
    sin(a) / a`` (its series ``1 - a**2/6 + a**4/120`` below 1e-4 rad): continuous
    in ``omega``, and the straight line ``x + v dt cos theta`` at ``omega == 0``.
    The heading comes back wrapped into [-pi, pi).
    """
    a = 0.5 * omega * dt
    if abs(a) < _SERIES:
        a2 = a * a
        sinc = 1.0 - a2 / 6.0 + a2 * a2 / 120.0
    else:
        sinc = math.sin(a) / a
    run = v * dt * sinc
    mid = theta + a
    return x + run * math.cos(mid), y + run * math.sin(mid), wrap(theta + 2.0 * a)


@dataclass(frozen=True)
class Unicycle:
    """A unicycle's limits: speed ``v`` in [0, ``v_max``] [m/s] (no reverse), turn rate
    ``|omega| <= omega_max`` [rad/s], ``|dv/dt| <= a_max`` [m/s^2], ``|domega/dt| <=
    alpha_max`` [rad/s^2], one command per control period ``dt`` [s].

    The defaults are issue 13's: 2 m/s, 3 rad/s, 2 m/s^2, 6 rad/s^2, 0.1 s. Every
    limit must be a finite number > 0; a bad one raises ``ValueError`` naming it.
    """

    v_max: float = 2.0
    omega_max: float = 3.0
    a_max: float = 2.0
    alpha_max: float = 6.0
    dt: float = 0.1

    def __post_init__(self) -> None:
        for name, unit in (
            ("v_max", "m/s"),
            ("omega_max", "rad/s"),
            ("a_max", "m/s^2"),
            ("alpha_max", "rad/s^2"),
            ("dt", "s"),
        ):
            value = getattr(self, name)
            try:
                x = _checks.finite("Unicycle", name, value)
            except ValueError:
                raise ValueError(
                    f"Unicycle: `{name}` must be a finite number > 0 [{unit}]; got {value!r}"
                ) from None
            if not x > 0.0:
                raise ValueError(
                    f"Unicycle: `{name}` must be a finite number > 0 [{unit}]; got {x!r}"
                )
            object.__setattr__(self, name, x)

    @property
    def kind(self) -> str:
        return "unicycle"

    def array(self) -> tuple[float, float, float, float, float, float]:
        """(kind, v_max, omega_max, a_max, alpha_max, dt): the kernel's ``kinematics`` row."""
        return (float(UNICYCLE), self.v_max, self.omega_max, self.a_max, self.alpha_max, self.dt)

    def to_json(self) -> dict[str, float | str]:
        """A table entry's ``kinematics`` object (schema 1.2)."""
        return {
            "model": "unicycle",
            "max_speed": self.v_max,
            "max_turn_rate": self.omega_max,
            "max_accel": self.a_max,
            "max_turn_accel": self.alpha_max,
            "control_period": self.dt,
        }


HOLONOMIC_ROW = (float(HOLONOMIC), 0.0, 0.0, 0.0, 0.0, 0.0)
"""The kernel's ``kinematics`` row of the holonomic model."""
