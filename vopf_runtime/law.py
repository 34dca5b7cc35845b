"""The virtual-obstacle potential-field law, written once.

Shehata & Schlattmann, "Potential field multi-objective optimization for robot
path planning using genetic algorithm", section 3.1, equations 1-4.

Every function here is plain scalar Python using :mod:`math` alone, so that the
runtime can call it directly and :mod:`vopf_study` can compile the very same
functions with numba (see ``vopf_study.engine.law``). The rules for the places where
the paper is silent are stated in ``docs/model.md``:

* ``rho_i`` is the distance from the robot's centre to the *surface* of disc
  ``i`` (centre distance minus radius); eq. 2 acts iff ``rho_i <= rho0``, along
  the unit vector from the disc's centre to the robot.
* The virtual obstacle acts only when some obstacle is within ``rho0``; its
  distance is ``rho_vo = (|q_g - q_r| + min_i rho_i) / 2`` (eq. 4); it acts iff
  ``rho_vo <= rho0``, with the force of eq. 3 along the unit vector from the
  robot toward the goal.
* Every distance that divides is clamped at :data:`RHO_FLOOR`, so every force is
  finite; a direction that is undefined (robot on a disc's centre, robot on the
  goal) contributes no force.

Units: positions and distances in metres; forces in the paper's units
(``zeta`` multiplies metres, ``eta`` multiplies metres**-3).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

RHO_FLOOR = 1e-6  # [m] smallest distance that divides; bounds |f| by eta * 1e18
RHO0_DEFAULT = 2.0  # [m] distance of influence rho_o, the paper's assumption 1)
ZETA_DEFAULT = 1.0  # attraction gain zeta of eq. 1
GOAL_TOLERANCE = 1e-9  # relative: |q_g - q_r| <= step * (1 + tol) is within one step
LOOSE = 1.0 + 1e-9  # relative: a squared-distance pre-filter that skips a square root
#   only where c2 > lim**2 * LOOSE keeps every borderline obstacle (exact results)

# Outcomes of :func:`advance`, the step rule.
MOVED, ARRIVED, STALLED = 0, 1, 2


def attraction(qx: float, qy: float, gx: float, gy: float, zeta: float) -> tuple[float, float]:
    """Eq. 1: ``F_att = zeta * (q_g - q_r)``."""
    return zeta * (gx - qx), zeta * (gy - qy)


def repulsion(
    qx: float, qy: float, ox: float, oy: float, radius: float, eta: float, rho0: float
) -> tuple[float, float, float]:
    """Eq. 2 for one disc obstacle of centre ``(ox, oy)`` and ``radius`` [m].

    Returns ``(fx, fy, rho)`` with ``rho`` the unclamped surface distance [m]
    (negative when the robot's centre is inside the disc).
    """
    dx = qx - ox
    dy = qy - oy
    return repulsion_at(dx, dy, math.sqrt(dx * dx + dy * dy), radius, eta, rho0)


def repulsion_at(
    dx: float, dy: float, centre: float, radius: float, eta: float, rho0: float
) -> tuple[float, float, float]:
    """:func:`repulsion` from the offset ``(dx, dy)`` of the robot from the disc's centre
    [m] and its length ``centre`` = sqrt(dx**2 + dy**2) [m], where a caller has it."""
    rho = centre - radius
    r = rho if rho > RHO_FLOOR else RHO_FLOOR
    # computed before the test, and the test a choice of values: compiled, a loop of
    # these has no branch and vectorises (vopf_study.engine.kernel); the values are the same
    magnitude = eta * (1.0 / r - 1.0 / rho0) / (r * r)
    if rho > rho0 or centre < RHO_FLOOR:
        return 0.0, 0.0, rho
    return magnitude * dx / centre, magnitude * dy / centre, rho


def virtual_force(
    qx: float,
    qy: float,
    gx: float,
    gy: float,
    rho_min: float,
    lam: float,
    eta: float,
    rho0: float,
) -> tuple[float, float]:
    """Eqs. 3-4: the virtual obstacle behind the robot, scaled by ``lam``.

    ``rho_min`` is the smallest surface distance to a real obstacle [m]. The
    force points from the robot toward the goal.
    """
    if rho_min > rho0:
        return 0.0, 0.0
    dx = gx - qx
    dy = gy - qy
    to_goal = math.sqrt(dx * dx + dy * dy)
    nearest = rho_min if rho_min > RHO_FLOOR else RHO_FLOOR
    rho_vo = 0.5 * (to_goal + nearest)  # eq. 4
    if rho_vo > rho0 or to_goal < RHO_FLOOR:
        return 0.0, 0.0
    scaled = lam * rho_vo
    magnitude = eta * (1.0 / scaled - 1.0 / rho0) / (scaled * scaled)
    return magnitude * dx / to_goal, magnitude * dy / to_goal


def field(
    qx: float,
    qy: float,
    gx: float,
    gy: float,
    obstacles: Sequence[Sequence[float]],
    lam: float,
    eta: float,
    zeta: float,
    rho0: float,
    virtual: bool,
) -> tuple[float, float, float, float, float]:
    """Eqs. 1-3 at ``(qx, qy)``, unvalidated: the law's one composition.

    Returns ``(fx, fy, rx, ry, rho_min)``: the total force, its repulsive part
    (eq. 2 summed over the obstacles, in their order) and the smallest unclamped
    surface distance [m] (``inf`` with no obstacles). :mod:`vopf_study` compiles
    this same function, with :func:`attraction`, :func:`repulsion` and
    :func:`virtual_force` compiled in turn.
    """
    rx = 0.0
    ry = 0.0
    rho_min = math.inf
    for i in range(len(obstacles)):
        row = obstacles[i]
        ox, oy, rho = repulsion(qx, qy, row[0], row[1], row[2], eta, rho0)
        rx += ox
        ry += oy
        if rho < rho_min:
            rho_min = rho
    return compose(qx, qy, gx, gy, rx, ry, rho_min, lam, eta, zeta, rho0, virtual)


def compose(
    qx: float,
    qy: float,
    gx: float,
    gy: float,
    rx: float,
    ry: float,
    rho_min: float,
    lam: float,
    eta: float,
    zeta: float,
    rho0: float,
    virtual: bool,
) -> tuple[float, float, float, float, float]:
    """:func:`field`'s last step: eq. 1 and eqs. 3-4 added to the summed eq. 2.

    ``(rx, ry)`` is eq. 2 summed over the obstacles in their order, ``rho_min`` their
    smallest surface distance [m]. Returns :func:`field`'s ``(fx, fy, rx, ry, rho_min)``.
    The compiled rollout sums eq. 2 its own (vectorised) way and ends with this.
    """
    ax, ay = attraction(qx, qy, gx, gy, zeta)
    vx = 0.0
    vy = 0.0
    if virtual:
        vx, vy = virtual_force(qx, qy, gx, gy, rho_min, lam, eta, rho0)
    return ax + rx + vx, ay + ry + vy, rx, ry, rho_min


def net_force(
    qx: float,
    qy: float,
    gx: float,
    gy: float,
    obstacles: Sequence[Sequence[float]],
    lam: float,
    eta: float,
    zeta: float,
    rho0: float,
    virtual: bool,
) -> tuple[float, float, float]:
    """:func:`field` without the repulsive part: ``(fx, fy, rho_min)``."""
    fx, fy, _, _, rho_min = field(qx, qy, gx, gy, obstacles, lam, eta, zeta, rho0, virtual)
    return fx, fy, rho_min


def advance(
    qx: float, qy: float, gx: float, gy: float, fx: float, fy: float, step: float
) -> tuple[float, float, int]:
    """The step rule: one move of length ``step`` [m] along F/|F|.

    Returns ``(x, y, outcome)``: onto the goal with :data:`ARRIVED` when it is
    within one step; else, if |F| is 0 or not finite, the same position with
    :data:`STALLED`; else ``q + step * F / |F|`` with :data:`MOVED`.
    """
    dx = gx - qx
    dy = gy - qy
    if math.sqrt(dx * dx + dy * dy) <= step * (1.0 + GOAL_TOLERANCE):
        return gx, gy, ARRIVED
    norm = math.sqrt(fx * fx + fy * fy)
    if not (norm > 0.0 and norm < math.inf):
        return qx, qy, STALLED
    return qx + step * fx / norm, qy + step * fy / norm, MOVED
