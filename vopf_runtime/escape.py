"""Escape from local minima: a progress monitor and a temporary boundary-following mode.

Off by default, so that the paper's law stays reproducible. The paper's virtual
obstacle (eq. 4) is inactive deep inside a cluttered field: rho_vo exceeds
rho0 until the robot is within about 2 rho0 of the goal. Reactive fields then
fail by getting stuck in a local minimum (a pocket that faces the goal).

The escape stays within the potential-field family. A progress monitor watches
the best distance to the goal reached so far. When it has not improved by
``progress`` [m] for ``window`` [m] of travel, the robot is stuck: it follows
the boundary of the obstacles around it, moving along the tangent of the
repulsive field (eq. 2 summed over the obstacles) on one side, steering toward
or away from the obstacles to hold its clearance at what it was when it got
stuck (at least ``radius + gap``). A robot that keeps a clearance (``hug``:
``keep`` > 0, docs/model.md) holds ``radius + gap`` instead, beyond the grown
obstacles: a hand on the nearest wall, which follows a pocket's wall out of it
where holding the clearance of the pocket's middle orbits inside it. It
leaves the boundary as soon as it is ``leave`` [m] closer to the goal than
where it got stuck (the Bug2 leave rule) and than wherever it left a boundary
before in the rollout (:data:`RECORD`), and the field of eqs. 1-4 takes over
again. Bug2's moves between a leave point and the next hit follow the line to
the goal and only come closer; the field's may lead away, into a pocket farther
than the leave point, so without the record a robot can shuttle between two
pockets for ever. With it the leave points come closer by ``leave`` each time.
A goal within ``reach`` [m] (max(rho0, radius): where the robot senses everything
that can act on it) that a straight segment reaches freely
(:func:`free`) is gone for straight (homing) when the robot gets stuck, at
every move while it follows the boundary, and at a normal move that would bring
it no closer to the goal; it goes on while the segment stays free, and the
field takes over again if it does not. This finishes where the Bug2 rule cannot
fire: a robot held within ``leave`` of the goal by the obstacle beside it, or
orbiting an obstacle whose orbit holds the goal inside. A boundary followed for
more than ``give_up`` [m] without leaving is followed the other way round from
then on. The first stuck event picks its side by the sensed obstacles
(:func:`_open_side`): the side on which a direction free for :data:`OPEN_LENGTH`
[m] lies nearest the goal's direction, the way round the pocket that opens
first; every new stuck event alternates the side. A boundary that leads
away is turned round as well, by doubling (the search of a line for a point
whose side is unknown): the robot follows it the other way once the wall has led
it :data:`TURN_BACK` [m] farther from the goal than where it hit it, then once
it has led it twice that far, four times, and so on within a stuck event (in
BARN, the wall that leads away is the arena's, round the box the robot starts
in). On the wall, within twice the held clearance, the robot follows the nearest
sensed surface (its normal, not the summed repulsion's): the summed field's
contour bridges a gap between two obstacles that the robot fits through, and
the nearest surface's does not. In an inner corner, where :func:`land` would
drop the move along the nearest surface altogether (it runs into another), the
robot follows the surface it runs into (:func:`_blocking_normal`): it turns the
corner instead of standing in it until ``give_up``; a move that is only
shortened still creeps on along the nearest surface, through a gap it fits. In
normal mode, within ``gap`` [m] of contact, the part of the field that points at
the obstacles is dropped (a guard: the robot slides, it does not close in), and
every move is shortened, or dropped, where it would land the robot's disc inside
a sensed obstacle (:func:`land`). A unicycle's leader counts each move as at least the
distance the commanded speed covers in a period (:func:`credit`), so that its
window is a time too.

Like :mod:`vopf_runtime.law`, everything here is scalar Python over ``math``;
:mod:`vopf_study` compiles these very functions with numba. The mutable state
is a list (runtime) or a float64 array (kernel) of :data:`STATE_SIZE` numbers.
"""

from __future__ import annotations

import math
from collections.abc import MutableSequence, Sequence
from dataclasses import dataclass

from . import _checks
from .errors import TableError, describe
from .law import LOOSE
from .sensing import ray_disc

# Indices into the state.
# RECORD: the least goal distance [m] at which the robot hit or left a boundary this rollout
MODE, SIDE, BEST, SINCE, STUCK_DIST, FOLLOWED, TARGET, EVENTS, HIT, TURNED, RECORD = range(11)
STATE_SIZE = 11
# Indices into the parameters.
WINDOW, PROGRESS, LEAVE, GIVE_UP, RADIUS, GAP, HUG = range(7)
PARAM_SIZE = 7

NORMAL, FOLLOWING, HOMING = 0.0, 1.0, 2.0

# Defaults: lengths of travel [m].
WINDOW_DEFAULT = 2.0  # [m] travel without progress before the robot counts as stuck
PROGRESS_DEFAULT = 0.1  # [m] improvement of the best goal distance that counts as progress
LEAVE_DEFAULT = 0.1  # [m] how much closer than the stuck point before leaving the boundary
GIVE_UP_DEFAULT = 30.0  # [m] boundary travel before turning round
GAP_DEFAULT = 0.1  # [m] least surface gap the boundary-following holds beyond the robot radius
TURN_BACK = 1.0  # [m] first turn-round of a boundary that leads away (then 2x, 4x, ...)
SURE = 1e-6  # [m] slack of a clearance bound that spares the landing check, far above rounding
AWAY_BAND = 0.05  # [m] the least clearance error over which the follower turns fully away
OPEN_TURNS = 36  # directions the side choice tries on each side, up to straight away
OPEN_STEP = math.pi / OPEN_TURNS  # [rad] 5 degrees apart
OPEN_LENGTH = 2.0  # [m] how far a direction must be free (or to the goal) to count as open
RAY_SLACK = 1e-6  # relative: room for rounding where _ray_clear skips a disc far along a ray
#   (a hit's distance is rounded far less than this: a few 1e-8 of the distances involved)

ESCAPE_KIND = "boundary-following"
"""The ``kind`` of this escape in a parameter table's ``robots[i].escape`` object."""
ESCAPE_OPTIONS = ("window", "progress", "leave", "give_up", "gap")
"""The options of :data:`ESCAPE_KIND` in a table, each a length of travel > 0 [m]."""


def reset(state: MutableSequence[float], goal_distance: float) -> None:
    """Start a rollout: normal mode, left side first, best distance ``goal_distance`` [m]."""
    state[MODE] = NORMAL
    state[SIDE] = 1.0
    state[BEST] = goal_distance
    state[SINCE] = 0.0
    state[STUCK_DIST] = 0.0
    state[FOLLOWED] = 0.0
    state[TARGET] = 0.0
    state[EVENTS] = 0.0
    state[HIT] = 0.0
    state[TURNED] = 0.0
    state[RECORD] = math.inf


def steer(
    state: MutableSequence[float],
    params: Sequence[float],
    qx: float,
    qy: float,
    gx: float,
    gy: float,
    fx: float,
    fy: float,
    rx: float,
    ry: float,
    clearance: float,
    step: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    reach: float,
    nearest: int = -1,
) -> tuple[float, float]:
    """The direction to move in, given the field ``(fx, fy)`` of eqs. 1-4 at ``(qx, qy)``.

    ``(rx, ry)`` is the repulsive part of the field (eq. 2 summed over the sensed
    obstacles ``obstacles[:n_obstacles]``) and ``clearance`` the nearest sensed
    surface distance [m]; ``reach`` [m] is how near the goal must be for homing
    (``max(rho0, robot radius)``, the distance within which the robot senses). In
    normal mode this returns ``(fx, fy)`` (less its inward part near contact);
    when following, a unit vector along the boundary; when homing, the vector to
    the goal. Updates ``state`` for one move of length ``step`` [m].

    ``nearest``: the index of the first of the obstacles nearest ``(qx, qy)`` (least
    eq. 2's rho), where the caller has found it already (the kernel does, as it
    senses); -1: found here. The result is the same either way.
    """
    dx = gx - qx
    dy = gy - qy
    dist = math.sqrt(dx * dx + dy * dy)
    rnorm = math.sqrt(rx * rx + ry * ry)
    least = params[RADIUS] + params[GAP]
    if state[MODE] == HOMING:
        if dist <= reach and free(qx, qy, gx, gy, obstacles, n_obstacles, params[RADIUS], least):
            return dx, dy
        state[MODE] = NORMAL  # the segment is blocked after all: the field again
        state[BEST] = dist
        state[SINCE] = 0.0
        return _guard(fx, fy, rx, ry, rnorm, clearance, least)
    if state[MODE] == FOLLOWING:
        state[FOLLOWED] += step
        if state[HIT] == 0.0 and clearance <= state[TARGET] + params[LEAVE]:
            state[HIT] = 1.0  # on the wall: Bug2's hit point, what leaving is measured from
            state[STUCK_DIST] = dist
            if dist < state[RECORD]:
                state[RECORD] = dist
        on_wall = state[HIT] != 0.0
        if (on_wall and dist < state[RECORD] - params[LEAVE]) or not rnorm > 0.0:
            state[MODE] = NORMAL  # closer than it ever hit or left a wall, or nothing to follow
            state[RECORD] = dist
            state[BEST] = dist
            state[SINCE] = 0.0
            return fx, fy
        if dist <= reach and free(qx, qy, gx, gy, obstacles, n_obstacles, params[RADIUS], least):
            state[MODE] = HOMING  # the goal is within reach: go for it
            return dx, dy
        if state[FOLLOWED] > params[GIVE_UP]:
            state[SIDE] = -state[SIDE]
            state[FOLLOWED] = 0.0
        elif on_wall and dist > state[STUCK_DIST] + TURN_BACK * 2.0 ** state[TURNED]:
            state[SIDE] = -state[SIDE]  # led away: the other way, twice as far next time
            state[FOLLOWED] = 0.0
            state[TURNED] += 1.0
        nx = rx / rnorm
        ny = ry / rnorm
        if not clearance < 2.0 * state[TARGET]:
            return _along_boundary(state[SIDE], nx, ny, clearance, state[TARGET], params[RADIUS])
        # on the wall: the nearest surface's tangent; in an inner corner, where the landing
        # check would drop the move along it, the tangent of the wall it runs into
        nx, ny, least = _nearest_normal(qx, qy, obstacles, n_obstacles, nx, ny, nearest)
        tx, ty = _along_boundary(state[SIDE], nx, ny, clearance, state[TARGET], params[RADIUS])
        ax = qx + step * tx
        ay = qy + step * ty
        mx = ax - qx
        my = ay - qy
        room = least - params[RADIUS] - SURE  # [m] a shorter move surely lands clear
        if (mx != 0.0 or my != 0.0) and math.sqrt(mx * mx + my * my) < room:
            return tx, ty  # what land would let be, without its test of every obstacle
        lx, ly = land(qx, qy, ax, ay, obstacles, n_obstacles, params[RADIUS])
        if lx != qx or ly != qy:
            return tx, ty
        nx, ny, near = _blocking_normal(qx, qy, ax, ay, obstacles, n_obstacles, nx, ny)
        return _along_boundary(state[SIDE], nx, ny, near, state[TARGET], params[RADIUS])
    if dist <= reach:
        # a move along the field would bring the robot no closer to a goal within reach
        # (|q + step F/|F| - g| >= |q - g|): go straight for it if the way is free
        fnorm = math.sqrt(fx * fx + fy * fy)
        if fnorm < math.inf and not fx * dx + fy * dy > 0.5 * step * fnorm:
            if free(qx, qy, gx, gy, obstacles, n_obstacles, params[RADIUS], least):
                state[MODE] = HOMING
                return dx, dy
    if dist < state[BEST] - params[PROGRESS]:
        state[BEST] = dist
        state[SINCE] = 0.0
        return _guard(fx, fy, rx, ry, rnorm, clearance, least)
    state[SINCE] += step
    if state[SINCE] < params[WINDOW] or not rnorm > 0.0 or not math.isfinite(rnorm):
        return _guard(fx, fy, rx, ry, rnorm, clearance, least)
    # stuck: go for a goal within reach, else follow the boundary, alternating the side
    state[EVENTS] += 1.0
    state[STUCK_DIST] = dist
    if dist <= reach and free(qx, qy, gx, gy, obstacles, n_obstacles, params[RADIUS], least):
        state[MODE] = HOMING
        return dx, dy
    state[MODE] = FOLLOWING
    state[TURNED] = 0.0
    if state[EVENTS] > 1.0:
        state[SIDE] = -state[SIDE]
    else:  # the first: the side that opens nearest the goal's direction
        state[SIDE] = _open_side(qx, qy, gx, gy, obstacles, n_obstacles, least, state[SIDE])
    state[FOLLOWED] = 0.0
    # a robot that keeps a clearance puts a hand on the nearest wall; else it holds the
    # clearance it got stuck at
    state[TARGET] = least if params[HUG] > 0.0 or not clearance > least else clearance
    # with a hand on the wall, it leaves only once it has reached the wall (the hit point)
    state[HIT] = 0.0 if params[HUG] > 0.0 else 1.0
    if state[HIT] != 0.0 and dist < state[RECORD]:
        state[RECORD] = dist
    return _along_boundary(
        state[SIDE], rx / rnorm, ry / rnorm, clearance, state[TARGET], params[RADIUS]
    )


def credit(state: MutableSequence[float], step: float, cruise: float) -> None:
    """Count a unicycle's leader move of ``step`` [m] as ``cruise`` [m] toward the window.

    Call before :func:`steer`. ``cruise`` is the distance the robot's commanded speed
    covers in one control period. The leader moves ``step``, the distance the robot
    covers at its current speed; behind a leader that dithers at a local minimum the
    robot crawls and turns, and ``window`` [m] of such steps takes ten seconds and
    more. With the credit a robot commanded to cruise at u [m/s] is stuck after
    ``window / u`` seconds without progress (1 s at 2 m/s and the default window) as
    well as after ``window`` [m] of travel. Only in normal mode; the boundary's
    ``give_up`` still counts the travel.
    """
    if state[MODE] == NORMAL and cruise > step:
        state[SINCE] += cruise - step


def land(
    qx: float,
    qy: float,
    x: float,
    y: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    radius: float,
    back_out: bool = False,
    slide: bool = False,
) -> tuple[float, float]:
    """Where a move from ``(qx, qy)`` to ``(x, y)`` may land [m], given the sensed discs.

    The move as it is if the robot's disc of ``radius`` [m] overlaps none of
    ``obstacles[:n_obstacles]`` there; else the first of its half, quarter and
    eighth that is clear; else no move. With the escape on, a robot does not
    step into what it senses, whatever the step size.

    ``back_out`` (a unicycle's leader, docs/model.md): a move is also clear if it
    overlaps no obstacle deeper than ``(qx, qy)`` does already, so that a leader
    that finds itself inside a grown obstacle (noise moved what it senses) is not
    pinned there, and the robot behind it not stopped; from a clear position
    nothing changes.

    ``slide`` (a holonomic robot, docs/model.md): where the move and all its
    fractions are refused, the robot slides along what it runs into, or steps out
    of what it overlaps, instead of standing still (:func:`_slide`).
    """
    if _clear(qx, qy, x, y, obstacles, n_obstacles, radius, back_out):
        return x, y
    found, tx, ty = _shortened(
        qx, qy, x - qx, y - qy, 0.5, 3, obstacles, n_obstacles, radius, back_out
    )
    if found or not slide:
        return tx, ty
    return _slide(qx, qy, x, y, obstacles, n_obstacles, radius)


def _shortened(
    qx: float,
    qy: float,
    dx: float,
    dy: float,
    fraction: float,
    tries: int,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    radius: float,
    back_out: bool,
) -> tuple[bool, float, float]:
    """The first clear landing (:func:`_clear`) of the move ``(dx, dy)`` [m] from ``(qx, qy)``
    scaled by ``fraction``, its half, and so on, ``tries`` of them: ``(True, x, y)``, or
    ``(False, qx, qy)`` if none is clear."""
    for _ in range(tries):
        tx = qx + fraction * dx
        ty = qy + fraction * dy
        if _clear(qx, qy, tx, ty, obstacles, n_obstacles, radius, back_out):
            return True, tx, ty
        fraction *= 0.5
    return False, qx, qy


def _slide(
    qx: float,
    qy: float,
    x: float,
    y: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    radius: float,
) -> tuple[float, float]:
    """A refused move's fallback: slide along what it runs into, or step out of it.

    The move from ``(qx, qy)`` to ``(x, y)`` less its part into the obstacle of
    ``obstacles[:n_obstacles]`` nearest to ``(x, y)`` (eq. 2's rho; its normal taken
    at ``(qx, qy)``), else, if the robot's disc of ``radius`` [m] overlaps the nearest
    obstacle at ``(qx, qy)``, a move of the same length straight out of it: the first
    of the whole, half, quarter and eighth that lands clear; else no move.
    """
    mx = x - qx
    my = y - qy
    nx, ny, _ = _blocking_normal(qx, qy, x, y, obstacles, n_obstacles, 0.0, 0.0)
    inward = mx * nx + my * ny
    if inward < 0.0:
        found, tx, ty = _shortened(
            qx, qy, mx - inward * nx, my - inward * ny, 1.0, 4, obstacles, n_obstacles, radius,
            False,
        )  # fmt: skip
        if found:
            return tx, ty
    pick, rho = _nearest(qx, qy, obstacles, n_obstacles)
    if pick < 0 or not rho < radius:
        return qx, qy
    row = obstacles[pick]
    dx = qx - row[0]
    dy = qy - row[1]
    c = math.sqrt(dx * dx + dy * dy)
    if not c > 0.0:
        return qx, qy
    length = math.sqrt(mx * mx + my * my) / c
    _, tx, ty = _shortened(qx, qy, dx, dy, length, 4, obstacles, n_obstacles, radius, False)
    return tx, ty


def free(
    qx: float,
    qy: float,
    gx: float,
    gy: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    radius: float,
    least: float,
) -> bool:
    """True if the straight segment from ``(qx, qy)`` to the goal ``(gx, gy)`` is free.

    ``obstacles[:n_obstacles]`` are the sensed discs ``(x, y, r)`` (lidar hits have
    r = 0). Free: the goal's nearest surface distance (eq. 2's rho) is at least
    ``radius`` [m], and every obstacle whose nearest point on the segment lies
    inside it (not at the robot: then the robot moves away from it; not at the
    goal) is at least ``least`` [m] (the robot's radius plus its holding gap) from
    it, or at least as far as the goal's nearest surface where that is less. The
    straight path keeps the holding clearance, or comes no closer to anything than
    the goal itself lies. The rest of a free segment is free.
    """
    at_goal = _nearest(gx, gy, obstacles, n_obstacles)[1]
    if at_goal < radius:
        return False
    floor = least if least < at_goal else at_goal
    sx = gx - qx
    sy = gy - qy
    length2 = sx * sx + sy * sy
    if not length2 > 0.0:
        return True
    for i in range(n_obstacles):
        row = obstacles[i]
        cx = row[0] - qx
        cy = row[1] - qy
        t = (cx * sx + cy * sy) / length2
        if t <= 0.0 or t >= 1.0:
            continue  # nearest at the robot (moving away) or at the goal (at_goal covers it)
        px = cx - t * sx
        py = cy - t * sy
        if math.sqrt(px * px + py * py) - row[2] < floor:
            return False
    return True


def _nearest(
    x: float, y: float, obstacles: Sequence[Sequence[float]], n_obstacles: int
) -> tuple[int, float]:
    """The index of the nearest of ``obstacles[:n_obstacles]`` to ``(x, y)`` and its
    surface distance (eq. 2's rho) [m]; ``(-1, inf)`` if there is none."""
    best = math.inf
    pick = -1
    for i in range(n_obstacles):
        row = obstacles[i]
        dx = x - row[0]
        dy = y - row[1]
        rho = math.sqrt(dx * dx + dy * dy) - row[2]
        if rho < best:
            best = rho
            pick = i
    return pick, best


def _clear(
    qx: float,
    qy: float,
    x: float,
    y: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    radius: float,
    back_out: bool,
) -> bool:
    """True if a disc of ``radius`` at ``(x, y)`` overlaps none of the obstacles (eq. 2's
    rho); with ``back_out``, none deeper than it does at ``(qx, qy)``."""
    for i in range(n_obstacles):
        row = obstacles[i]
        dx = x - row[0]
        dy = y - row[1]
        c2 = dx * dx + dy * dy
        lim = radius + row[2]
        if lim >= 0.0 and c2 > lim * lim * LOOSE:
            continue  # surely rho >= radius: no square root (the result is the same)
        rho = math.sqrt(c2) - row[2]
        if rho < radius:
            if not back_out:
                return False
            ex = qx - row[0]
            ey = qy - row[1]
            if rho < math.sqrt(ex * ex + ey * ey) - row[2]:
                return False
    return True


def _nearest_normal(
    qx: float,
    qy: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    nx: float,
    ny: float,
    nearest: int = -1,
) -> tuple[float, float, float]:
    """The unit normal at ``(qx, qy)`` of the nearest of ``obstacles[:n_obstacles]``,
    and the least surface distance (eq. 2's rho) of them all [m] (inf if none).

    The normal points from the obstacle's centre to the robot (eq. 2's direction for
    that obstacle alone); ``(nx, ny)`` if no obstacle has a centre apart from the
    robot's. ``nearest``, if >= 0, is the index of the first obstacle of least rho
    (as :func:`steer` takes it): its normal and rho, unless its centre is the
    robot's, without the search, which would find the same.
    """
    if 0 <= nearest < n_obstacles:
        row = obstacles[nearest]
        dx = qx - row[0]
        dy = qy - row[1]
        c = math.sqrt(dx * dx + dy * dy)
        if c > 0.0:
            return dx / c, dy / c, c - row[2]
    best = math.inf
    least = math.inf
    for i in range(n_obstacles):
        row = obstacles[i]
        dx = qx - row[0]
        dy = qy - row[1]
        c = math.sqrt(dx * dx + dy * dy)
        rho = c - row[2]
        least = rho if rho < least else least
        if rho < best and c > 0.0:
            best = rho
            nx = dx / c
            ny = dy / c
    return nx, ny, least


def _blocking_normal(
    qx: float,
    qy: float,
    ax: float,
    ay: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    nx: float,
    ny: float,
) -> tuple[float, float, float]:
    """The wall a move from ``(qx, qy)`` to ``(ax, ay)`` runs into: its unit normal at
    ``(qx, qy)`` and its surface distance from there [m].

    The wall is the one of ``obstacles[:n_obstacles]`` nearest (eq. 2's rho) to
    ``(ax, ay)``; its normal points from its centre to the robot. ``(nx, ny)`` and an
    infinite distance if no obstacle has a centre apart from the robot's.
    """
    pick = _nearest(ax, ay, obstacles, n_obstacles)[0]
    if pick < 0:
        return nx, ny, math.inf
    row = obstacles[pick]
    dx = qx - row[0]
    dy = qy - row[1]
    c = math.sqrt(dx * dx + dy * dy)
    if not c > 0.0:
        return nx, ny, math.inf
    return dx / c, dy / c, c - row[2]


def _ray_clear(
    qx: float,
    qy: float,
    ux: float,
    uy: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    radius: float,
    cap: float,
) -> bool:
    """True if a disc of ``radius`` [m] runs ``cap`` [m] from ``(qx, qy)`` along the unit
    ``(ux, uy)`` without touching one of ``obstacles[:n_obstacles]``; an obstacle whose
    centre lies behind (the ray moves away from it) does not count.

    The first obstacle the disc touches before ``cap`` ends the search. An obstacle whose
    centre lies farther along the ray than ``cap`` plus its reach (radius plus the
    obstacle's) is touched no nearer than ``cap`` (:func:`ray_disc`'s hit lies at least
    that far; :data:`RAY_SLACK` covers the rounding) and is not asked.
    """
    for i in range(n_obstacles):
        row = obstacles[i]
        along = (row[0] - qx) * ux + (row[1] - qy) * uy
        if along <= 0.0:
            continue
        reach = radius + row[2]
        if along - reach > cap + RAY_SLACK * (1.0 + along + reach):
            continue
        if ray_disc(qx, qy, ux, uy, row[0], row[1], reach) < cap:
            return False
    return True


def _open_side(
    qx: float,
    qy: float,
    gx: float,
    gy: float,
    obstacles: Sequence[Sequence[float]],
    n_obstacles: int,
    radius: float,
    side: float,
) -> float:
    """The side to follow the boundary on at a first stuck event: 1 left, -1 right.

    The directions from ``(qx, qy)`` are tried :data:`OPEN_STEP` apart, turning away
    from the goal's direction to either side alike, up to straight away from it; the
    first along which a disc of ``radius`` [m] runs :data:`OPEN_LENGTH` [m] (or to the
    goal, if nearer) clear of ``obstacles[:n_obstacles]`` names the side: the way round
    the pocket that opens nearest the goal's direction. ``side`` wins a tie, and is
    returned if no direction is open.
    """
    dx = gx - qx
    dy = gy - qy
    dist = math.sqrt(dx * dx + dy * dy)
    if not dist > 0.0:
        return side
    base = math.atan2(dy, dx)
    cap = OPEN_LENGTH if OPEN_LENGTH < dist else dist
    for k in range(1, OPEN_TURNS + 1):
        for s in (side, -side):
            a = base + s * k * OPEN_STEP
            ux = math.cos(a)
            uy = math.sin(a)
            if _ray_clear(qx, qy, ux, uy, obstacles, n_obstacles, radius, cap):
                return s
    return side


def _guard(
    fx: float, fy: float, rx: float, ry: float, rnorm: float, clearance: float, least: float
) -> tuple[float, float]:
    """Within ``least`` [m] of a surface, drop the part of the field that points at the obstacles.

    The field then slides along the repulsion's tangent instead of closing in.
    Farther away, or where the field points away already, it is unchanged.
    """
    if not (clearance < least and rnorm > 0.0 and math.isfinite(rnorm)):
        return fx, fy
    nx = rx / rnorm
    ny = ry / rnorm
    inward = fx * nx + fy * ny
    if not inward < 0.0:
        return fx, fy
    return fx - inward * nx, fy - inward * ny


def _along_boundary(
    side: float, nx: float, ny: float, clearance: float, target: float, radius: float
) -> tuple[float, float]:
    """Unit tangent of the repulsion ``(nx, ny)`` on ``side``, tilted to hold ``target``.

    ``clearance`` and ``target`` are surface distances from the robot's centre
    [m]. Farther than the target, the tangent tilts toward the obstacles, up to
    45 degrees at twice the target; nearer, it tilts away, up to straight away
    (90 degrees) when the robot's disc of ``radius`` [m] touches, or :data:`AWAY_BAND`
    [m] inside the target where the target lies closer to touching than that (a
    hand on the wall holds ``radius + gap``, a few millimetres: a clearance that
    sensing noise moves by more would swing the tangent through 90 degrees and
    back from one move to the next).
    """
    tx = -side * ny
    ty = side * nx
    if clearance >= target:
        err = (clearance - target) / target if target > 0.0 else 0.0
        tilt = 0.25 * math.pi * (err if err < 1.0 else 1.0)
    else:
        room = target - radius
        if room < AWAY_BAND:
            room = AWAY_BAND
        err = (target - clearance) / room if room > 0.0 else 1.0
        tilt = -0.5 * math.pi * (err if err < 1.0 else 1.0)
    c = math.cos(tilt)
    s = math.sin(tilt)  # > 0: toward the obstacles (against the repulsion)
    return c * tx - s * nx, c * ty - s * ny


JSONScalar = str | float | bool | None


@dataclass(frozen=True)
class EscapeSpec:
    """The local-minimum escape a robot entry asks for (``robots[i].escape``).

    ``kind`` is a non-empty string; the other members are JSON scalars kept as
    sorted ``(name, value)`` pairs in ``options``. Schema 1.1 defines the kind
    ``"boundary-following"`` (:data:`ESCAPE_KIND`): its
    options are lengths > 0 [m] among ``window``, ``progress``, ``leave``,
    ``give_up`` and ``gap`` (checked by :func:`vopf_runtime.codec.load_table`), and
    :meth:`Escape.from_spec` turns it into the
    :class:`Escape` a :class:`~vopf_runtime.Controller`
    runs. Other kinds load (a later minor may define them) but a ``Controller``
    refuses them with a :class:`~vopf_runtime.TableError` rather than silently ignoring them.
    """

    kind: str
    options: tuple[tuple[str, JSONScalar], ...] = ()

    def to_json(self) -> dict[str, JSONScalar]:
        out: dict[str, JSONScalar] = {"kind": self.kind}
        out.update(self.options)
        return out


@dataclass(frozen=True)
class Escape:
    """Parameters of the escape, all lengths of travel [m] (see the module's docstring).

    window: travel without ``progress`` before the robot counts as stuck.
    progress: improvement of the best goal distance that counts as progress.
    leave: how much closer to the goal than the stuck point before leaving the boundary.
    give_up: boundary travel before following it the other way round.
    gap: least surface gap held beyond the robot's radius while following; in normal
        mode, the band beyond the radius in which the guard drops the inward field.
    """

    window: float = WINDOW_DEFAULT
    progress: float = PROGRESS_DEFAULT
    leave: float = LEAVE_DEFAULT
    give_up: float = GIVE_UP_DEFAULT
    gap: float = GAP_DEFAULT

    def __post_init__(self) -> None:
        for name in ESCAPE_OPTIONS:
            object.__setattr__(self, name, _checks.positive("Escape", name, getattr(self, name)))

    def params(
        self, robot_radius: float, hug: bool = False
    ) -> tuple[float, float, float, float, float, float, float]:
        """The parameter vector :func:`steer` reads, for a robot of ``robot_radius`` [m];
        ``hug``: follow boundaries at ``robot_radius + gap`` (a robot that keeps a clearance)."""
        return (
            self.window,
            self.progress,
            self.leave,
            self.give_up,
            robot_radius,
            self.gap,
            1.0 if hug else 0.0,
        )

    def to_spec(self) -> EscapeSpec:
        """This escape as a table's ``escape`` object: :data:`ESCAPE_KIND`, every option."""
        return EscapeSpec(ESCAPE_KIND, tuple(sorted((k, getattr(self, k)) for k in ESCAPE_OPTIONS)))

    @classmethod
    def from_spec(cls, spec: EscapeSpec, *, field: str = "escape", source: str = "") -> Escape:
        """The escape a table's ``escape`` object describes.

        ``spec.kind`` must be :data:`ESCAPE_KIND`; its options are any of
        :data:`ESCAPE_OPTIONS`, each a finite number > 0 [m]; an option left out
        takes its default. Anything else raises :class:`~vopf_runtime.TableError`
        naming ``field`` (the spec's path in its table, e.g.
        ``robots[2].escape``), what was expected and what was found.
        """
        where = f"{source}: " if source else ""
        if not isinstance(spec, EscapeSpec):
            raise TableError(
                f"{where}{field}: expected an EscapeSpec; found {type(spec).__name__}",
                field=field,
                source=source,
            )
        if spec.kind != ESCAPE_KIND:
            raise TableError(
                f"{where}{field}.kind: expected the escape kind {ESCAPE_KIND!r}, the one this "
                f"runtime implements; found {spec.kind!r}",
                field=f"{field}.kind",
                source=source,
            )
        values: dict[str, float] = {}
        for name, value in spec.options:
            problem = option_problem(name, value)
            if problem is not None:
                expected, found = problem
                raise TableError(
                    f"{where}{field}.{name}: expected {expected}; found {found}",
                    field=f"{field}.{name}",
                    source=source,
                )
            if isinstance(value, (int, float)):  # always, once the option_problem is None
                values[name] = float(value)
        return cls(**values)


def option_problem(name: str, value: object) -> tuple[str, str] | None:
    """What is wrong with option ``name`` = ``value`` of :data:`ESCAPE_KIND`, or ``None``.

    Returns ``(expected, found)`` in the words of a :class:`~vopf_runtime.TableError`.
    """
    if name not in ESCAPE_OPTIONS:
        return (
            f"only the options {', '.join(ESCAPE_OPTIONS)} of the escape {ESCAPE_KIND!r}",
            "an unknown option",
        )
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return "a number > 0 [m]", describe(value)
    if not (value > 0.0 and math.isfinite(value)):
        return "a finite number > 0 [m]", describe(value)
    return None
