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
    "ARC_ROOM",
    "ARC_SPARE",
    "BISECTIONS",
    "CLEAR_TURN",
    "CREEP",
    "DEPTH",
    "HEADING_GAIN",
    "HOLONOMIC",
    "HOLONOMIC_ROW",
    "KINEMATICS_NAMES",
    "LEASH",
    "LEASH_TIME",
    "STEP_FLOOR",
    "UNICYCLE",
    "Unicycle",
    "cruise",
    "headway",
    "integrate",
    "leash",
    "pace",
    "stopping_distance",
    "stopping_speed",
    "track",
    "turn_rate",
    "wrap",
]

HOLONOMIC, UNICYCLE = 0, 1
KINEMATICS_NAMES = ("holonomic", "unicycle")
HEADING_GAIN = 0.3  # share of the heading error the turn rate asks to remove in one period
STEP_FLOOR = 0.01  # [m] the smallest step size without a table's levels (see :func:`pace`)
LEASH = 0.1  # [m] the leader moves on while the robot is this close to it, at least ...
LEASH_TIME = 0.4  # [s] ... or as close as it runs in this time (see :func:`leash`)
CREEP = 0.1  # [m] how far, at most, a robot creeps toward its target where it has no room
ARC_SPARE = 0.02  # [m] the braking rule sweeps a disc this much larger than the robot
DEPTH = 0.02  # [m] how much deeper a disc may run into what it overlaps already
ARC_ROOM = 0.6  # [m] the most room along its arc the braking rule counts
BISECTIONS = 6  # halvings of the interval the braking rule's speed is searched in
CLEAR_TURN = 0.05  # [rad] how far past abeam a robot at rest turns from a surface (_away)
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


def pace(v: float, speed: float, a_max: float, dt: float, floor: float) -> float:
    """The step size [m] the field is looked up at, and moves the target by: the travel
    of one period ``dt`` [s] at the speed the robot can reach in it, ``min(v + a_max dt,
    speed)`` from its speed ``v`` [m/s] toward the commanded ``speed`` [m/s], at least
    ``floor`` [m] (the table's smallest step level, or :data:`STEP_FLOOR`)."""
    reach = v + a_max * dt
    if reach > speed:
        reach = speed
    s = reach * dt
    return s if s > floor else floor


def leash(step: float, v: float) -> float:
    """How close [m] the robot must be to its leader for the leader to move on: the
    largest of the step ``step`` [m], :data:`LEASH` and the run of :data:`LEASH_TIME`
    at the speed ``v`` [m/s] (a look-ahead that grows with the speed, as pure
    pursuit's does)."""
    out = v * LEASH_TIME
    if out < LEASH:
        out = LEASH
    return step if step > out else out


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
    frame, ``s`` its length. An obstacle the disc overlaps already (noise moved it
    there) counts as a disc :data:`DEPTH` smaller; one the disc overlaps deeper than
    that counts as 0 ahead if the heading points toward its centre, and not at all if
    it points away.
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
        if d2 <= reach * reach:  # overlapping already: only DEPTH deeper blocks the arc
            reach -= DEPTH
            if not reach > 0.0 or d2 <= reach * reach:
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


def _room(
    qx: float,
    qy: float,
    theta: float,
    v: float,
    w: float,
    gap: float,
    creep: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    radius: float,
    a_max: float,
    dt: float,
    spare: float,
) -> float:
    """The room [m] of the command ``(v, w)``, ``v > 0``, to stop in: its whole
    :func:`stopping_distance` if the gap ``gap`` [m] holds it (any path this short stays
    clear), else the most of the gap, the room along its arc (curvature ``w / v``,
    :func:`headway`) of a disc ``spare`` [m] larger than ``radius`` [m] up to
    :data:`ARC_ROOM`, and that of the disc of ``radius`` up to ``creep`` [m]."""
    need = stopping_distance(v, a_max, dt)
    if need <= gap:
        return need
    kappa = w / v
    reach = need if need < ARC_ROOM else ARC_ROOM
    room = headway(qx, qy, theta, kappa, obstacles, n_obstacles, radius + spare, reach)
    if room < gap:
        room = gap
    if room < creep and room < need:
        crawl = headway(qx, qy, theta, kappa, obstacles, n_obstacles, radius,
                        creep if creep < need else need)  # fmt: skip
        if crawl > room:
            room = crawl
    return room


def turn_rate(error: float, omega_max: float, alpha_max: float, dt: float) -> float:
    """The heading rule's turn rate [rad/s] for a heading error of ``error`` >= 0 [rad]:
    ``min(HEADING_GAIN error / dt, omega_max, sqrt(2 alpha_max error))``, removing
    :data:`HEADING_GAIN` of the error in a period, no faster than the robot can stop
    turning within it."""
    want = HEADING_GAIN * error / dt
    if want > omega_max:
        want = omega_max
    stop = math.sqrt(2.0 * alpha_max * error)
    if want > stop:
        want = stop
    return want


def _away(
    qx: float,
    qy: float,
    theta: float,
    e: float,
    omega: float,
    w_new: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    omega_max: float,
    alpha_max: float,
    dt: float,
) -> float:
    """The turn rate [rad/s] of a robot at rest that has no room ahead.

    ``w_new`` is its turn toward the target (heading error ``e`` [rad]). With the
    target ahead of abeam, the robot turns away from the nearest sensed surface ahead
    of abeam instead, until that surface lies :data:`CLEAR_TURN` behind abeam (by the
    heading rule of :func:`track`, within the limits), unless ``w_new`` turns away
    from it faster. A robot stopped against a wall it cannot run along (the way to the
    target cuts the grown wall) thus turns off it rather than wait: turning in place
    cannot touch anything.
    """
    best = math.inf
    bearing = 0.0
    c = math.cos(theta)
    sn = math.sin(theta)
    for i in range(n_obstacles):
        row = obstacles[i]
        dx = row[0] - qx
        dy = row[1] - qy
        if dx * c + dy * sn <= 0.0:
            continue  # abeam or behind: it does not block the way ahead
        d = math.sqrt(dx * dx + dy * dy) - row[2]
        if d < best:
            best = d
            bearing = wrap(math.atan2(dy, dx) - theta)
    if not best < math.inf or not abs(e) < 0.5 * math.pi:
        return w_new
    want = turn_rate(0.5 * math.pi - abs(bearing) + CLEAR_TURN, omega_max, alpha_max, dt)
    if bearing > 0.0:
        want = -want
    w = _clip(omega + _clip(want - omega, alpha_max * dt), omega_max)
    if (bearing > 0.0 and w_new < w) or (bearing < 0.0 and w_new > w):
        return w_new  # the turn toward the target turns away from the surface more
    return w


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
    * desired speed ``min(speed, v_max, sqrt(2 a_max d_goal), d_target / dt) * max(0,
      cos e)``, ``d_goal`` and ``d_target`` the distances to the goal and the target:
      slower as the heading errs, turning in place when the target is abeam or behind,
      no faster than it can stop at the goal, and never past the target in a period;
      and at most ``omega_max d_target / (2 |sin e|)``, the speed of the arc through
      the target at the largest turn rate (faster, the robot would circle the target);
    * each changes by at most ``a_max dt`` and ``alpha_max dt`` from the current
      command, then is clipped to ``[0, v_max]`` and ``[-omega_max, omega_max]``;
    * then, where the speed asked for could not stop in time, the speed is the largest
      from ``v - a_max dt`` (the most it can brake) up to it whose
      :func:`stopping_distance` fits in its room (:func:`_room`, bisected
      :data:`BISECTIONS` times): the gap ``clearance - radius`` (a path no longer than
      that cannot touch anything, however it turns), or the room along the arc of the
      command (curvature ``omega / v``, :func:`headway`) of a disc :data:`ARC_SPARE`
      larger than the robot, counted up to :data:`ARC_ROOM`, or of its own disc up to
      the target but at most :data:`CREEP`; a robot that cannot brake in time on the arc
      it asks for brakes by ``a_max dt`` on it if its own disc stops in time there, else
      on the arc of its last command where that has more room; one slower than ``a_max
      dt`` starts straight ahead where that has room, else stops and turns in place
      (:func:`_away`).
    """
    dx = tx - qx
    dy = ty - qy
    e = 0.0
    if dx != 0.0 or dy != 0.0:
        e = wrap(math.atan2(dy, dx) - theta)
    want_w = turn_rate(abs(e), omega_max, alpha_max, dt)
    if e < 0.0:
        want_w = -want_w
    cap = speed if speed < v_max else v_max
    hx = gx - qx  # (square roots, not hypot: numba's hypot may differ by an ulp)
    hy = gy - qy
    brake = math.sqrt(2.0 * a_max * math.sqrt(hx * hx + hy * hy))
    if brake < cap:
        cap = brake
    d = math.sqrt(dx * dx + dy * dy)
    ahead = d / dt  # no faster than reaching the target in the period
    if ahead < cap:
        cap = ahead
    c = math.cos(e)
    want_v = cap * c if c > 0.0 else 0.0
    chord = 2.0 * abs(math.sin(e))  # the arc through the target has curvature chord / d
    turn = omega_max * d
    if chord * want_v > turn:
        want_v = turn / chord
    if dx == 0.0 and dy == 0.0:
        want_v = 0.0
    v_new = v + _clip(want_v - v, a_max * dt)
    if v_new > v_max:
        v_new = v_max
    if v_new < 0.0:
        v_new = 0.0
    w_new = _clip(omega + _clip(want_w - omega, alpha_max * dt), omega_max)
    if v_new > 0.0 and n_obstacles > 0:
        gap = clearance - radius  # any path this short stays clear, whatever it turns
        creep = d
        if creep > CREEP:
            creep = CREEP
        args = (gap, creep, obstacles, n_obstacles, radius, a_max, dt)
        if _room(qx, qy, theta, v_new, w_new, *args, ARC_SPARE) >= stopping_distance(
            v_new, a_max, dt
        ):
            return v_new, w_new
        least = v - a_max * dt
        if not least > 0.0:
            # from (nearly) rest: straight ahead if that has room, else turn in place
            if w_new != 0.0 and _room(qx, qy, theta, v_new, 0.0, *args, ARC_SPARE) >= (
                stopping_distance(v_new, a_max, dt)
            ):
                return v_new, 0.0
            return 0.0, _away(qx, qy, theta, e, omega, w_new, obstacles, n_obstacles,
                              omega_max, alpha_max, dt)  # fmt: skip
        need = stopping_distance(least, a_max, dt)
        if _room(qx, qy, theta, least, w_new, *args, ARC_SPARE) < need:
            # cannot brake in time on this arc with the spare: on its own disc, or on the
            # last command's arc (admitted with the spare a period ago) if that has more room
            room = _room(qx, qy, theta, least, w_new, *args, 0.0)
            if room >= need:
                return least, w_new
            w_b = _clip(omega + _clip(omega / v * least - omega, alpha_max * dt), omega_max)
            if _room(qx, qy, theta, least, w_b, *args, 0.0) > room:
                return least, w_b
            return least, w_new
        lo = least  # admitted
        hi = v_new  # not admitted
        for _ in range(BISECTIONS):
            mid = 0.5 * (lo + hi)
            if _room(qx, qy, theta, mid, w_new, *args, ARC_SPARE) >= stopping_distance(
                mid, a_max, dt
            ):
                lo = mid
            else:
                hi = mid
        return lo, w_new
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
