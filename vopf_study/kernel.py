"""Private jitted kernels: the rollout, the paper's objectives, the batch.

The kernels validate nothing and allocate only scratch space; the public,
validating wrappers are in :mod:`vopf_study.rollout` and
:mod:`vopf_study.objectives`. Status codes are :data:`STATUS_NAMES` indices.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from vopf_runtime.law import ARRIVED
from vopf_runtime.law import STALLED as STALLED_MOVE

from .law import advance, net_force

REACHED, COLLISION, STALLED, MAX_STEPS = 0, 1, 2, 3
STATUS_NAMES = ("reached", "collision", "stalled", "max_steps")

# Windows of d (eq. 6): which path positions it sums over.
WINDOW_INFLUENCE, WINDOW_A_TO_B, WINDOW_PATH = 0, 1, 2
# Turn terms: eq. 7 (squared) or eqs. 9-11 (penalised, section 3.4).
TURN_SQUARED, TURN_PENALISED = 0, 1


@njit(cache=True)
def rollout(
    sx, sy, gx, gy, obstacles, lam, eta, step, robot_radius, zeta, rho0, virtual, max_steps,
    path, clearance,
):  # fmt: skip
    """Fill ``path[:n]`` and ``clearance[:n]``; return ``(n, status)``.

    ``clearance[k]`` is the smallest surface distance rho_min at position k [m]
    (``inf`` without obstacles). The step rule is in ``docs/model.md``.
    """
    qx = sx
    qy = sy
    n = 0
    arrived = False
    for moves in range(max_steps + 1):
        fx, fy, rho_min = net_force(qx, qy, gx, gy, obstacles, lam, eta, zeta, rho0, virtual)
        path[n, 0] = qx
        path[n, 1] = qy
        clearance[n] = rho_min
        n += 1
        if rho_min < robot_radius:
            return n, COLLISION
        if arrived:
            return n, REACHED
        if moves == max_steps:
            return n, MAX_STEPS
        qx, qy, outcome = advance(qx, qy, gx, gy, fx, fy, step)
        if outcome == STALLED_MOVE:
            return n, STALLED
        arrived = outcome == ARRIVED
    return n, MAX_STEPS  # unreachable: the loop returns at moves == max_steps


@njit(cache=True)
def signed_turn(ax, ay, bx, by):
    """Signed angle from segment a to segment b, in (-pi, pi] [rad]; 0 if either is empty."""
    cross = ax * by - ay * bx
    dot = ax * bx + ay * by
    if cross == 0.0 and dot == 0.0:
        return 0.0
    angle = math.atan2(cross, dot)
    if angle == -math.pi:
        return math.pi
    return angle


@njit(cache=True)
def objectives(
    path, clearance, n, robot_radius, margin, rho0, penalty, scale, window, turn,
    sharp_factor, inside_tolerance, inside_gain,
):  # fmt: skip
    """Return ``(d, alphapath, min_safe)`` of ``path[:n]`` (eqs. 5-7, 9-11).

    safe_k = clearance_k - robot_radius - margin (eq. 5). d sums
    ``(safe'/scale)**2`` over the window, safe' = penalty * safe where safe < 0
    (eq. 6). alphapath sums the turn at every inner vertex: ``(astep/pi)**2``
    (eq. 7) or the section 3.4 form (eqs. 9-11). min_safe is over every position.
    """
    d = 0.0
    min_safe = math.inf
    started = False  # window A-to-B: A reached
    finished = False  # window A-to-B: B passed
    for k in range(n):
        safe = clearance[k] - robot_radius - margin
        if safe < min_safe:
            min_safe = safe
        if window == WINDOW_INFLUENCE:
            inside = clearance[k] <= rho0
        elif window == WINDOW_PATH:
            inside = True
        else:
            if not started and safe <= 0.0:
                started = True
            elif started and not finished and k > 0:
                away = clearance[k] > clearance[k - 1]
                if away and clearance[k] > robot_radius and safe > 0.0:
                    finished = True
            inside = started and not finished
        if inside:
            s = safe * penalty if safe < 0.0 else safe
            d += (s / scale) ** 2
    alpha = 0.0
    for k in range(1, n - 1):
        a = signed_turn(
            path[k, 0] - path[k - 1, 0],
            path[k, 1] - path[k - 1, 1],
            path[k + 1, 0] - path[k, 0],
            path[k + 1, 1] - path[k, 1],
        )
        if turn == TURN_SQUARED:
            alpha += (a / math.pi) ** 2
        else:
            a = abs(a)
            if a > 0.5 * math.pi:
                a = sharp_factor * a  # eq. 9
            safe = clearance[k] - robot_radius - margin
            if safe < -inside_tolerance:
                a = a + inside_gain * (-inside_tolerance - safe) / margin  # eq. 10
            alpha += a / math.pi  # eq. 11
    return d, alpha, min_safe


@njit(cache=True, parallel=True)
def evaluate_batch(
    params, obstacles, offsets, starts, goals, robot_radius, margin, zeta, rho0, virtual,
    max_steps, penalty, scale, window, turn, sharp_factor, inside_tolerance, inside_gain,
    out_d, out_alpha, out_min_safe, out_status, out_moves, out_length,
):  # fmt: skip
    """Roll out every (candidate, scene) pair in parallel; fill the ``out_*`` arrays.

    ``params`` is (m, 3): lam, eta, step. Scene j's obstacles are
    ``obstacles[offsets[j]:offsets[j + 1]]``. Outputs are (m, k).
    """
    m = params.shape[0]
    k = starts.shape[0]
    for t in prange(m * k):
        i = t // k
        j = t % k
        path = np.empty((max_steps + 1, 2))
        clearance = np.empty(max_steps + 1)
        n, status = rollout(
            starts[j, 0], starts[j, 1], goals[j, 0], goals[j, 1],
            obstacles[offsets[j]:offsets[j + 1]], params[i, 0], params[i, 1], params[i, 2],
            robot_radius, zeta, rho0, virtual, max_steps, path, clearance,
        )  # fmt: skip
        d, alpha, min_safe = objectives(
            path, clearance, n, robot_radius, margin, rho0, penalty, scale, window, turn,
            sharp_factor, inside_tolerance, inside_gain,
        )  # fmt: skip
        length = 0.0
        for s in range(1, n):
            length += math.hypot(path[s, 0] - path[s - 1, 0], path[s, 1] - path[s - 1, 1])
        out_d[i, j] = d
        out_alpha[i, j] = alpha
        out_min_safe[i, j] = min_safe
        out_status[i, j] = status
        out_moves[i, j] = n - 1
        out_length[i, j] = length
