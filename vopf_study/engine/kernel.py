"""Private jitted kernels: the rollout, the paper's objectives, the batch.

The kernels validate nothing and allocate only scratch space; the public,
validating wrappers are in :mod:`vopf_study.engine.rollout` and
:mod:`vopf_study.engine.objectives`. Status codes are :data:`STATUS_NAMES` indices.

The rollout senses, computes the field, optionally steers out of a local
minimum, and moves (docs/model.md, docs/validation.md). With a spatial index
(:mod:`vopf_study.engine.index`) it visits only the obstacles near the robot, in their
original order, so that its path is bit-for-bit the path of the plain loop.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from vopf_runtime.dwa import GOAL_TOLERANCE, STALL_TIME
from vopf_runtime.escape import EVENTS, MODE, NORMAL, STATE_SIZE
from vopf_runtime.kinematics import STEP_FLOOR, UNICYCLE
from vopf_runtime.law import ARRIVED, LOOSE, MOVED
from vopf_runtime.law import STALLED as STALLED_MOVE
from vopf_runtime.memory import CAPACITY as TRACKS
from vopf_runtime.memory import TRACK_SIZE, scratch_size
from vopf_runtime.noise import CENTRE_X, CENTRE_Y, RANGE
from vopf_runtime.policy import CLEARANCE
from vopf_runtime.sensing import DISC, FULL, LIDAR
from vopf_study.engine._borrow import borrowed, hold
from vopf_study.engine._cache import invalidate_stale_kernels
from vopf_study.engine._cells import (
    CELL,
    GRID_META,
    NX,
    NY,
    PER_BUCKET,
    R_MAX,
    SLACK,
    X0,
    Y0,
    fill_cell,
    near_cell,
)
from vopf_study.engine._simd import LANES, PACKED, compress8, kept8
from vopf_study.engine.law import (
    advance,
    beam_directions,
    beam_dropped,
    clearance_step,
    compose,
    cruise,
    disc_missed,
    dwa_command,
    escape_credit,
    escape_reset,
    field,
    integrate,
    interpolate,
    land,
    leash,
    lidar_ranges,
    memory_believe,
    memory_update,
    monitor_start,
    monitor_watch,
    noise_gaussian,
    noisy_centre,
    noisy_hit,
    noisy_pose,
    noisy_range,
    pace,
    repulsion,
    repulsion_at,
    scan_start,
    steer,
    surface_distance,
    track,
)

invalidate_stale_kernels()

SCRATCH = scratch_size(TRACKS)

REACHED, COLLISION, STALLED, MAX_STEPS, STUCK = 0, 1, 2, 3, 4
STATUS_NAMES = ("reached", "collision", "stalled", "max_steps", "stuck")

# Windows of d (eq. 6): which path positions it sums over.
WINDOW_INFLUENCE, WINDOW_A_TO_B, WINDOW_PATH = 0, 1, 2
# Turn terms: eq. 7 (squared) or eqs. 9-11 (penalised, section 3.4).
TURN_SQUARED, TURN_PENALISED = 0, 1


@njit(cache=True, error_model="numpy")
def out_of_range(obstacles, largest):
    """``(bad, r_min)``: whether some value of the (n, 3) obstacles is not a number of
    magnitude at most ``largest`` (NaN and infinities included), and the smallest radius
    [m] (inf without obstacles). One pass, for a caller's validation."""
    bad = False
    r_min = math.inf
    for i in range(obstacles.shape[0]):
        for c in range(3):
            bad |= not abs(obstacles[i, c]) <= largest
        r_min = min(r_min, obstacles[i, 2])
    return bad, r_min


@njit(cache=True, error_model="numpy")
def nearest_surface(qx, qy, obstacles):
    """Smallest surface distance from ``(qx, qy)`` to any obstacle [m]; inf if none.

    The same arithmetic as :func:`vopf_runtime.law.repulsion`, so the value is
    bit-for-bit the one the plain loop finds.
    """
    return first_nearest(qx, qy, obstacles)[1]


@njit(cache=True, error_model="numpy", inline="always")
def first_nearest(qx, qy, obstacles):
    """``(i, rho)``: the first obstacle at the least surface distance from ``(qx, qy)``
    [m] (:func:`nearest_surface`'s value; ``(-1, inf)`` without obstacles). A square
    root only for an obstacle that may come nearer than the best so far."""
    best = math.inf
    first = -1
    for i in range(obstacles.shape[0]):
        dx = qx - obstacles[i, 0]
        dy = qy - obstacles[i, 1]
        r = obstacles[i, 2]
        c2 = dx * dx + dy * dy
        if best < math.inf:
            reach = best + r
            if reach >= 0.0 and c2 > reach * reach * LOOSE:
                continue  # farther than the best so far: no square root
        rho = math.sqrt(c2) - r
        if rho < best:
            best = rho
            first = i
    return first, best


@njit(cache=True, error_model="numpy")
def _cell_of(qx, qy, grid_meta):
    """Cell holding ``(qx, qy)``, clamped to the grid, and whether it lies inside."""
    x0 = grid_meta[0]
    y0 = grid_meta[1]
    h = grid_meta[2]
    nx = int(grid_meta[3])
    ny = int(grid_meta[4])
    fx = (qx - x0) / h
    fy = (qy - y0) / h
    inside = fx >= 0.0 and fy >= 0.0 and fx < nx and fy < ny
    ix = 0 if not fx > 0.0 else (nx - 1 if fx >= nx - 1 else int(fx))
    iy = 0 if not fy > 0.0 else (ny - 1 if fy >= ny - 1 else int(fy))
    return iy * nx + ix, inside


@njit(cache=True, error_model="numpy", inline="always")
def _listing(qx, qy, lazy, grid_meta, nb_start, nb_items, large, reach, obstacles, slot, items,
             xs, ys, rs):  # fmt: skip
    """``(lo, n, cell, inside)``: the list of the cell holding ``(qx, qy)``, ``lo`` ..
    ``lo + n`` of the index's arrays, or, with a lazy index, ``0 .. n`` of ``items``,
    ``xs``, ``ys``, ``rs``, which hold the list of cell ``slot[0]`` (``slot[1]`` long,
    ``slot[2]`` whether covered) and are filled here when the point has left that cell
    (:func:`vopf_study.engine._cells.fill_cell`)."""
    here, inside = _cell_of(qx, qy, grid_meta)
    if not lazy:
        lo = nb_start[here]
        return lo, nb_start[here + 1] - lo, here, inside
    if here != slot[0]:  # first visit (or a return): filled here
        k, covered = fill_cell(obstacles, here, grid_meta, nb_start, nb_items, large, reach,
                               items, xs, ys, rs)  # fmt: skip
        slot[0] = here
        slot[1] = k
        slot[2] = covered
        slot[3] = -1  # its nearest candidates not made yet
    return 0, slot[1], here, inside


@njit(cache=True, error_model="numpy", inline="always")
def _nearest_at(qx, qy, obstacles, lazy, grid_meta, nb_start, nb_items, near_start, near_items,
                here, inside, slot, cand, lows, near):  # fmt: skip
    """:func:`nearest_surface` at ``(qx, qy)`` in cell ``here`` through the index: its
    nearest-candidate list, or, with a lazy index, the candidates of cell ``slot[0]``
    (= ``here``: :func:`_listing` filled it) in ``near[:slot[4]]``, made here at the first
    call in the cell (:func:`vopf_study.engine._cells.near_cell`)."""
    if not lazy:  # the cell is known: nearest_indexed without finding it again
        return nearest_listed(qx, qy, obstacles, inside, near_start[here], near_start[here + 1],
                              near_items)  # fmt: skip
    if slot[3] != here:
        slot[4] = 0
        if slot[2] == 0:  # not covered
            slot[4] = near_cell(
                obstacles, nb_start, nb_items, here, grid_meta[X0], grid_meta[Y0],
                grid_meta[CELL], int(grid_meta[NX]), int(grid_meta[NY]),
                int(grid_meta[PER_BUCKET]), grid_meta[SLACK], grid_meta[R_MAX], cand, lows,
                near, 0,
            )  # fmt: skip
        slot[3] = here
    return nearest_listed(qx, qy, obstacles, inside, 0, slot[4], near)


@njit(cache=True, error_model="numpy")
def nearest_indexed(qx, qy, obstacles, grid_meta, near_start, near_items):
    """:func:`nearest_surface` through the index's nearest-candidate lists.

    Exact: the list of the robot's cell holds every obstacle that can be the
    nearest for a point of the cell; a robot outside the grid, or in a cell
    without a list, scans every obstacle.
    """
    c, inside = _cell_of(qx, qy, grid_meta)
    return nearest_listed(qx, qy, obstacles, inside, near_start[c], near_start[c + 1], near_items)


@njit(cache=True, error_model="numpy")
def nearest_listed(qx, qy, obstacles, inside, lo, hi, near_items):
    """:func:`nearest_surface` over the candidates ``near_items[lo:hi]`` of the cell
    holding ``(qx, qy)``; over every obstacle if the point lies outside the grid
    (``inside`` False) or the cell has no candidates (a covered cell)."""
    if not inside or hi == lo:
        return nearest_surface(qx, qy, obstacles)
    best = math.inf
    for t in range(lo, hi):
        i = near_items[t]
        dx = qx - obstacles[i, 0]
        dy = qy - obstacles[i, 1]
        rho = math.sqrt(dx * dx + dy * dy) - obstacles[i, 2]
        best = rho if rho < best else best  # no branch: the lists are short
    return best


@njit(cache=True, error_model="numpy", inline="always")
def _gather(
    qx, qy, obstacles, use_index, lo, n_list, nb_items, list_x, list_y, list_r, reach,
    rows, out, ids, cent, dist2, flag, at, soa, within,
):  # fmt: skip
    """The obstacles whose surface may lie within ``reach``, in order: their centre
    distances from ``(qx, qy)`` into ``cent`` (``cent[i] - r`` is
    :func:`vopf_runtime.sensing.surface_distance` bit for bit, so a caller reuses them
    instead of taking the square roots again) and, with ``rows``, their rows into
    ``out`` and their indices into ``ids``.

    Returns ``(k, nearest, first, unseen)``: how many, the exact smallest surface
    distance among them (inf if none), the first of them at it (-1 if none) and how
    many of them lie farther than ``within`` [m] (a sensing range). Without the index
    every obstacle is a candidate, and the rows are always written.

    With the index, the cell's list is ``lo`` .. ``lo + n_list`` of ``nb_items`` and of
    ``list_x``, ``list_y``, ``list_r``; two passes over it: the squared distances and the
    test of every listed obstacle, read from the index's structure of arrays
    (``list_x``, ``list_y``, ``list_r``: :attr:`GridIndex.listed`) in one loop
    without a dependence or a branch, which the compiler vectorises; then the kept
    ones, in order. With ``rows``, their positions in those arrays (``at``, unsigned: no
    negative-index fix-up when a caller reads them) and squared distances, written at k
    and kept if near. Without ``rows`` (the exact disc sensor's), their squared
    distances and coordinates, the coordinates into the rows 3-5 of ``soa`` as
    :func:`_field` reads them, packed eight at a time where numba compiles for AVX-512
    (:func:`~vopf_study.engine._simd.compress8`, :data:`~vopf_study.engine._simd.PACKED`).
    ``dist2`` and ``flag`` are scratch at least as long as the longest list.
    """
    k = 0
    nearest = math.inf
    first = -1
    unseen = 0
    if use_index:
        lo = lo if lo > 0 else 0  # known >= 0: the loads below need no negative-index fix-up
        for t in range(n_list):  # vectorised: every listed obstacle, no branch
            dx = qx - list_x[lo + t]
            dy = qy - list_y[lo + t]
            lim = reach + list_r[lo + t]
            c2 = dx * dx + dy * dy
            dist2[t] = c2
            flag[t] = not c2 > lim * lim * LOOSE
        if not rows:  # the exact disc sensor's: the coordinates for _field instead
            sx = soa[3]
            sy = soa[4]
            sr = soa[5]
            t = 0
            while PACKED and t + LANES <= n_list:  # eight at a time (k <= t: in the rows)
                compress8(cent, k, dist2, t, flag, t)
                compress8(sx, k, list_x, lo + t, flag, t)
                compress8(sy, k, list_y, lo + t, flag, t)
                compress8(sr, k, list_r, lo + t, flag, t)
                k += kept8(flag, t)
                t += LANES
            for s in range(t, n_list):  # the rest, in order, without a branch
                cent[k] = dist2[s]
                sx[k] = list_x[lo + s]
                sy[k] = list_y[lo + s]
                sr[k] = list_r[lo + s]
                k += flag[s]
        else:
            for t in range(n_list):
                at[k] = lo + t
                cent[k] = dist2[t]
                k += flag[t]
        for j in range(k):  # the square roots of the kept ones alone, vectorised
            cent[j] = math.sqrt(cent[j])
        if not rows:
            for j in range(k):
                rho = cent[j] - soa[5, j]
                first = j if rho < nearest else first
                nearest = rho if rho < nearest else nearest
                unseen += not rho <= within
            return k, nearest, first, unseen
        for j in range(k):
            u = at[j]
            rho = cent[j] - list_r[u]
            first = j if rho < nearest else first
            nearest = rho if rho < nearest else nearest
            unseen += not rho <= within
            if rows:
                out[j, 0] = list_x[u]
                out[j, 1] = list_y[u]
                out[j, 2] = list_r[u]
                ids[j] = nb_items[u]
        return k, nearest, first, unseen
    for i in range(obstacles.shape[0]):  # without a branch: written at k, kept if near
        ox = obstacles[i, 0]
        oy = obstacles[i, 1]
        r = obstacles[i, 2]
        dx = qx - ox
        dy = qy - oy
        lim = reach + r
        c2 = dx * dx + dy * dy
        out[k, 0] = ox
        out[k, 1] = oy
        out[k, 2] = r
        ids[k] = i
        cent[k] = c2
        k += not c2 > lim * lim * LOOSE
    for j in range(k):  # the square roots of the kept ones alone, vectorised
        cent[j] = math.sqrt(cent[j])
    for j in range(k):
        rho = cent[j] - out[j, 2]
        first = j if rho < nearest else first
        nearest = rho if rho < nearest else nearest
        unseen += not rho <= within
    return k, nearest, first, unseen


@njit(cache=True, error_model="numpy", inline="always")
def _may_touch(x, y, terms, m, radius):
    """False if a disc of ``radius`` [m] at ``(x, y)`` surely overlaps none of the m
    obstacles in ``terms``' rows 3-5: the squared-distance test with which
    :func:`vopf_runtime.escape._clear` skips an obstacle, for all of them at once (an
    or-reduction without a branch, vectorised). True: ask :func:`land`."""
    near = False
    for i in range(m):
        dx = x - terms[3, i]
        dy = y - terms[4, i]
        c2 = dx * dx + dy * dy
        lim = radius + terms[5, i]
        near |= not (lim >= 0.0 and c2 > lim * lim * LOOSE)
    return near


@njit(cache=True, error_model="numpy", inline="always")
def _field(qx, qy, gx, gy, src, m, terms, lam, eta, zeta, rho0, virtual, cent, known):
    """:func:`vopf_runtime.law.field` of ``src[:m]``, bit for bit, in three passes.

    The obstacles are copied into the rows 3-5 of ``terms`` (structure of arrays);
    eq. 2 (:func:`vopf_runtime.law.repulsion`) fills rows 0-2 for every obstacle at
    once, a loop without a dependence or a branch that the compiler vectorises; the
    terms are then summed in the obstacles' order, as ``field`` sums them, and
    :func:`vopf_runtime.law.compose` adds eqs. 1, 3 and 4. With ``known``, the rows 3-5
    hold ``src[:m]`` already (:func:`_gather` wrote them) and ``cent[:m]`` their centre
    distances from ``(qx, qy)``, the very square roots eq. 2 takes
    (:func:`vopf_runtime.law.repulsion_at`): neither is made again.
    """
    if known:
        for i in range(m):
            terms[0, i], terms[1, i], terms[2, i] = repulsion_at(
                qx - terms[3, i], qy - terms[4, i], cent[i], terms[5, i], eta, rho0
            )
    else:
        for i in range(m):
            terms[3, i] = src[i, 0]
            terms[4, i] = src[i, 1]
            terms[5, i] = src[i, 2]
        for i in range(m):
            terms[0, i], terms[1, i], terms[2, i] = repulsion(
                qx, qy, terms[3, i], terms[4, i], terms[5, i], eta, rho0
            )
    rx = 0.0
    ry = 0.0
    rho_min = math.inf
    for i in range(m):
        rx += terms[0, i]
        ry += terms[1, i]
        if terms[2, i] < rho_min:
            rho_min = terms[2, i]
    return compose(qx, qy, gx, gy, rx, ry, rho_min, lam, eta, zeta, rho0, virtual)


@njit(cache=True, error_model="numpy", inline="always")
def _near_leader(
    cx, cy, obstacles, use_index, lazy, grid_meta, nb_start, nb_items, near_start, near_items,
    reach, keep, slot, items, xs, ys, rs, cand, lows, near_list, out, ids, cent, dist2, flag,
    at, soa,
):  # fmt: skip
    """``(m, clear)``: with full sensing, the obstacles near the unicycle's leader at
    ``(cx, cy)`` into ``out[:m]`` (grown by ``keep``), as :func:`_gather` finds them
    (the index: the leader's own cell), and the least surface distance from the leader to
    every obstacle [m], less ``keep``: what the plain loop's law, over every obstacle,
    sees there."""
    lo = 0
    n_list = 0
    here = 0
    inside = False
    if use_index:
        lo, n_list, here, inside = _listing(
            cx, cy, lazy, grid_meta, nb_start, nb_items, near_start, reach, obstacles, slot,
            items, xs, ys, rs,
        )  # fmt: skip
    m, clear, _, _ = _gather(
        cx, cy, obstacles, use_index, lo, n_list, items, xs, ys, rs, reach, True, out, ids,
        cent, dist2, flag, at, soa, math.inf,
    )  # fmt: skip
    if not clear <= reach and obstacles.shape[0] > 0:
        if use_index:
            clear = _nearest_at(
                cx, cy, obstacles, lazy, grid_meta, nb_start, nb_items, near_start, near_items,
                here, inside, slot, cand, lows, near_list,
            )  # fmt: skip
        else:
            clear = nearest_surface(cx, cy, obstacles)
    for i in range(m):
        out[i, 2] += keep
    return m, clear - keep


@njit(cache=True, error_model="numpy")
def rollout(
    sx, sy, gx, gy, obstacles, lam, eta, step, robot_radius, zeta, rho0, virtual, max_steps,
    sensor, sensor_range, beams, resolution, escape, escape_params, levels, n_levels, policy,
    use_index, grid_meta, nb_start, nb_items, nb_listed, near_start, near_items, noise, draws,
    draw_rows, keep, memory, watch, kinematics, dwa, path, clearance,
):  # fmt: skip
    """Fill ``path[:n]`` and ``clearance[:n]``; return ``(n, status, escapes)``.

    With ``n_levels`` > 0, (lam, eta) at each move come from ``levels[:n_levels]``
    (rows step, lam, eta) at that move's step size (:func:`vopf_runtime.policy.interpolate`);
    ``policy`` = (kind, slowest, fastest, slow_within) chooses the step size:
    ``step`` throughout (CONSTANT) or by the sensed clearance (CLEARANCE).

    ``clearance[k]`` is the true smallest surface distance at position k [m]
    (``inf`` without obstacles), whatever the robot senses. ``sensor`` is FULL,
    DISC or LIDAR (:mod:`vopf_runtime.sensing`); ``escape`` switches on the
    boundary-following escape of :mod:`vopf_runtime.escape`.

    ``noise`` = (range_sigma, dropout, pose_sigma, seed) (:mod:`vopf_runtime.noise`,
    drawn by the move counter): the robot believes it is at a noisy pose, and
    senses (from its true pose) noisy ranges or disc centres, placed in the world
    from the pose it believes; it moves by the displacement it computes there.
    ``path`` and ``clearance`` are the true ones. All zero: the exact rollout.
    ``draws`` holds this scene's sensing draws for the moves below ``draw_rows``, as
    :func:`disc_draws` or :func:`beam_draws` fill them (the same numbers, drawn once
    for every candidate); later moves draw their own (``draw_rows`` 0: every move).

    With ``use_index``, ``grid_meta``, ``nb_start``, ``nb_items`` and ``nb_listed`` are
    the scene's :class:`~vopf_study.engine.index.GridIndex` (``meta``, ``start``,
    ``items``, ``listed``), ``near_start`` and ``near_items`` its nearest-candidate lists;
    or, where ``grid_meta`` is a :class:`~vopf_study.engine.index.LazyIndex`'s (longer
    than ``GRID_META``), ``nb_start`` and ``nb_items`` are its buckets and ``near_start``
    its large obstacles (``LazyIndex.kernel_args``), and the rollout fills each cell's
    lists on its first visit, as the full build makes them (the same path).

    ``keep`` [m] >= 0: the clearance the controller keeps (docs/model.md):
    every sensed obstacle is grown by it before the law, the escape and the landing
    check see it (the robot plans in a world whose obstacles are ``keep`` larger),
    and the landing check also refuses the grown obstacles sensed at the move
    before (a disc or beam lost for one step is not walked into); 0 is the plain
    law. ``clearance`` stays the true surface distance.

    ``memory`` = (depth, gate, forget, pose_gain) (:mod:`vopf_runtime.memory`): with disc
    sensing and depth > 0, the discs sensed at each move are folded into a memory of
    tracks (centres averaged over the moves each was seen, associated by nearest centre
    within ``gate`` [m], never by obstacle index), and the law, the escape and the
    landing check see the remembered discs within ``reach``; depth 0: the move's own.
    With ``pose_gain`` < 1 (not with the DWA) the pose the robot believes is the one its
    last move predicts (the target, or the unicycle's commanded arc) blended with the
    noisy one by ``pose_gain``, and the discs are placed from it.

    ``watch`` = (progress, limit) [m]: the rollout ends ``STUCK`` once the robot has
    travelled ``limit`` without coming ``progress`` closer to the goal than its best
    (:mod:`vopf_runtime.monitor`; an infinite limit never stops it).

    ``kinematics`` = (kind, v_max, omega_max, a_max, alpha_max, dt)
    (:mod:`vopf_runtime.kinematics`): HOLONOMIC moves the robot onto each target, the
    loop above; UNICYCLE tracks the target with a command (v, omega) and moves the
    true pose along its arc (docs/model.md, "The unicycle"): the step size is the
    travel of one period at the current speed (at least the table's smallest level),
    the commanded speed ``step`` (a constant policy) or the policy's step per period, at
    most ``v_max``.

    ``dwa`` = (on, clearance_gain, speed_gain, horizon, v_samples, w_samples): with
    ``on`` > 0 (and a unicycle) the dynamic window approach
    (:func:`vopf_runtime.dwa.command`) drives the robot instead of the field, from the
    same sensing, noise and kept clearance; it arrives within
    :data:`vopf_runtime.dwa.GOAL_TOLERANCE` of the goal, and is ``STUCK`` (unless
    ``watch``'s limit is infinite) once it has come no closer to the goal than its best
    for :data:`vopf_runtime.dwa.STALL_TIME` [s]. The field's arguments are unused.
    """
    n_obs = obstacles.shape[0]
    use_dwa = dwa[0] > 0.0 and kinematics[0] == UNICYCLE
    sigma = noise[0]
    dropout = noise[1]
    pose_sigma = noise[2]
    seed = int(noise[3])
    noisy = sigma > 0.0 or dropout > 0.0 or pose_sigma > 0.0
    # nothing farther acts (on the grown obstacles) or collides
    reach = (rho0 if rho0 > robot_radius else robot_radius) + keep
    plain = sensor == FULL and not use_index and keep == 0.0
    cap = n_obs if n_obs > beams else beams
    remembering = sensor == DISC and memory[0] > 0.0  # the disc memory (vopf_runtime.memory)
    pose_gain = memory[3]
    smoothing = remembering and pose_gain < 1.0 and not use_dwa  # the pose smoothed too
    pred_x = pred_y = 0.0  # [m] where the last move leaves the robot, as it believes
    if remembering and cap < TRACKS:
        cap = TRACKS  # the law sees up to TRACKS remembered discs
    tracks = np.empty((TRACKS if remembering else 1, TRACK_SIZE))
    taken = np.empty(SCRATCH if remembering else 1)  # memory_update's scratch
    n_tracks = 0
    near = np.empty((n_obs if n_obs > 0 else 1, 3))
    near_ids = np.empty(n_obs if n_obs > 0 else 1, dtype=np.int64)
    near_cent = np.empty(n_obs if n_obs > 0 else 1)  # their centre distances from the robot
    dist2 = np.empty(n_obs if n_obs > 0 else 1)  # _gather's scratch: a list has <= n_obs
    # a lazy index (LazyIndex): the rollout fills the lists of the cell it is in, on its
    # first visit, here (fill_cell, near_cell); nb_start and nb_items are the buckets
    lazy = use_index and grid_meta.shape[0] > GRID_META
    lazy_cap = n_obs if lazy and n_obs > 0 else 1
    # with full sensing the unicycle's leader senses every obstacle near it, as the plain
    # loop's law does: its own cell's list (a lazy index: its own slot)
    unicycle = kinematics[0] == UNICYCLE
    leading = unicycle and sensor == FULL and not plain
    # the scratch of either, allocated only when used (else views of dist2 and near_ids:
    # no allocation at every rollout of a batch)
    if lazy:
        lazy_listed = np.empty(3 * lazy_cap)  # x, y, r of the robot's cell's list
        lazy_items = np.empty(lazy_cap, dtype=np.int64)  # the robot's cell's list
        lazy_near = np.empty(lazy_cap, dtype=np.int64)  # its nearest candidates
        lazy_cand = np.empty(lazy_cap, dtype=np.int64)  # near_cell's scratch
        lazy_lows = np.empty(lazy_cap)
    else:
        lazy_listed = dist2[0:1]
        lazy_items = near_ids[0:1]
        lazy_near = near_ids[0:1]
        lazy_cand = near_ids[0:1]
        lazy_lows = dist2[0:1]
    if leading and lazy:
        lead_listed = np.empty(3 * lazy_cap)
        lead_items = np.empty(lazy_cap, dtype=np.int64)
        lead_near = np.empty(lazy_cap, dtype=np.int64)
    else:
        lead_listed = dist2[0:1]
        lead_items = near_ids[0:1]
        lead_near = near_ids[0:1]
    if lazy:  # the robot's and the leader's cell, length, covered, ... (_listing)
        slots = np.full(10, -1, dtype=np.int64)
    else:
        slots = near_ids[0:1]  # unused without a lazy index
    if lazy:
        n_items = lazy_cap
        listed = lazy_listed
        cell_items = lazy_items
    else:
        n_items = nb_items.shape[0]
        listed = nb_listed  # the index's structure of arrays, GridIndex.listed
        cell_items = nb_items
    list_x = listed[0:n_items]
    list_y = listed[n_items : 2 * n_items]
    list_r = listed[2 * n_items : 3 * n_items]
    if lazy:
        n_lead = lazy_cap if leading else 1
        lead_all = lead_listed
        lead_ids = lead_items
    else:
        n_lead = n_items
        lead_all = listed
        lead_ids = cell_items
    lead_x = lead_all[0:n_lead]
    lead_y = lead_all[n_lead : 2 * n_lead]
    lead_r = lead_all[2 * n_lead : 3 * n_lead]
    flag = np.empty(n_obs if n_obs > 0 else 1, dtype=np.bool_)
    at = np.empty(n_obs if n_obs > 0 else 1, dtype=np.uint64)  # positions in list_x ...
    # the exact disc sensor reads the near discs straight from the index's arrays
    direct = use_index and sensor == DISC and not noisy and not remembering
    sensed = np.empty((cap if cap > 0 else 1, 3))
    terms = np.empty((6, cap if cap > 0 else 1))  # _field's scratch
    remember = escape and keep > 0.0  # the landing check also sees the last move's obstacles
    last = np.empty((cap if remember and cap > 0 else 1, 3))
    m_last = 0
    ranges = np.empty(beams if sensor == LIDAR else 1)
    ux = np.empty(ranges.size)
    uy = np.empty(ranges.size)
    full_scan = beams * resolution >= 2.0 * math.pi * (1.0 - 1e-12)
    if sensor == LIDAR and full_scan:
        beam_directions(0.0, resolution, ux, uy)  # a full circle starts at 0 whatever the heading
    state = np.zeros(STATE_SIZE)
    escape_reset(state, math.hypot(gx - sx, gy - sy))
    progress_state = np.zeros(2)
    monitor_start(progress_state, math.hypot(gx - sx, gy - sy))
    # The loop sees its arrays borrowed (vopf_study.engine._borrow): no atomic reference
    # counts at its calls. The scratch is held in `owned` until the rollout returns; the
    # arguments are the caller's, alive for the call.
    owned = (tracks, taken, near, near_ids, near_cent, dist2, flag, at, sensed, terms, last,
             ranges, ux, uy, state, progress_state, lazy_listed, lazy_items, lazy_near,
             lazy_cand, lazy_lows, lead_listed, lead_items, lead_near, slots)  # fmt: skip
    obstacles = borrowed(obstacles)
    escape_params = borrowed(escape_params)
    levels = borrowed(levels)
    policy = borrowed(policy)
    grid_meta = borrowed(grid_meta)
    nb_start = borrowed(nb_start)
    nb_items = borrowed(nb_items)
    near_start = borrowed(near_start)
    near_items = borrowed(near_items)
    draws = borrowed(draws)
    memory = borrowed(memory)
    watch = borrowed(watch)
    dwa = borrowed(dwa)
    kinematics = borrowed(kinematics)
    noise = borrowed(noise)
    path = borrowed(path)
    clearance = borrowed(clearance)
    list_x = borrowed(list_x)
    list_y = borrowed(list_y)
    list_r = borrowed(list_r)
    cell_items = borrowed(cell_items)
    lazy_near = borrowed(lazy_near)
    lazy_cand = borrowed(lazy_cand)
    lazy_lows = borrowed(lazy_lows)
    lead_x = borrowed(lead_x)
    lead_y = borrowed(lead_y)
    lead_r = borrowed(lead_r)
    lead_ids = borrowed(lead_ids)
    lead_near = borrowed(lead_near)
    robot_slot = borrowed(slots[0:5])
    lead_slot = borrowed(slots[5:10])
    tracks = borrowed(tracks)
    taken = borrowed(taken)
    near = borrowed(near)
    near_ids = borrowed(near_ids)
    near_cent = borrowed(near_cent)
    dist2 = borrowed(dist2)
    flag = borrowed(flag)
    at = borrowed(at)
    sensed = borrowed(sensed)
    terms = borrowed(terms)
    last = borrowed(last)
    ranges = borrowed(ranges)
    ux = borrowed(ux)
    uy = borrowed(uy)
    state = borrowed(state)
    progress_state = borrowed(progress_state)
    hopeless = False
    qx = sx
    qy = sy
    hx = gx - sx  # heading: the last move's direction, at first toward the goal
    hy = gy - sy
    n = 0
    arrived = False
    by_clearance = policy[0] == CLEARANCE
    v_max = kinematics[1]
    w_max = kinematics[2]
    a_max = kinematics[3]
    alpha_max = kinematics[4]
    dt = kinematics[5]
    floor = levels[0, 0] if n_levels > 0 else STEP_FLOOR
    theta = math.atan2(gy - sy, gx - sx)  # the unicycle starts facing the goal, at rest
    v = 0.0
    omega = 0.0
    speed = 0.0
    cx = sx  # the unicycle's leader: the point the field moves, which the robot tracks
    cy = sy  # (set at the first period: where the robot believes it starts)
    home = False  # the leader has reached the goal
    lead = True  # the field moves (the leader, or the holonomic robot) this period
    lead_clear = 0.0
    fx = fy = rx = ry = 0.0
    # what the law, the escape and the landing check see: chosen once, not at every move
    # (an array assigned in the loop costs two atomic reference counts per move)
    if plain:
        src = obstacles
    elif sensor == FULL:
        src = near
    else:
        src = sensed
    # what the escape's steering sees: with full sensing every obstacle (grown by keep), as
    # in the plain loop, whether or not the index or keep narrows the law's list to the
    # near ones (its straight-way test looks at the goal's surroundings, beyond reach)
    grown = obstacles.copy() if sensor == FULL and keep > 0.0 else obstacles[:0].copy()
    if sensor == FULL and keep > 0.0:
        for i in range(n_obs):
            grown[i, 2] += keep
        known = borrowed(grown)
    elif sensor == FULL:
        known = obstacles
    else:
        known = src
    every = sensor == FULL
    # _field leaves src[:m] in terms' rows 3-5 at every move (not the plain loop's scalar
    # field, not the unicycle's leader, which moves only some periods)
    sensed_soa = not plain and not unicycle
    # the progress watch adds each move's step to the travel since the best: where every
    # move at the largest step could not pass its limit, it never ends the rollout and is
    # not asked (a hypot and the watch per move saved; the same path)
    largest = step if not by_clearance else max(policy[1], policy[2])  # [m]
    watching = unicycle or not watch[1] > 2.0 * (max_steps + 1) * largest
    m = n_obs
    for moves in range(max_steps + 1):
        lam_k = lam
        eta_k = eta
        step_k = step
        bx = qx
        by = qy
        nearest = -1  # the first of src[:m] nearest (bx, by), where the sensing finds it
        copied = False  # src[:m] is the gathered list, near_cent its distances from (bx, by)
        if plain:
            if use_dwa:
                sensed_clear = nearest_surface(qx, qy, obstacles)
                true_clear = sensed_clear
            elif unicycle:
                sensed_clear = nearest_surface(qx, qy, obstacles)
                true_clear = sensed_clear
                step_k, lam_k, eta_k, speed = _pace(
                    sensed_clear, robot_radius, lam, eta, step, policy, levels, n_levels, v,
                    floor, kinematics,
                )  # fmt: skip
                if moves == 0:  # the leader starts where the robot is
                    cx = qx
                    cy = qy
                lead = not home and math.hypot(cx - qx, cy - qy) <= leash(step_k, v)
                if lead:
                    # every obstacle, most of them far: the scalar law, which skips them
                    fx, fy, rx, ry, lead_clear = field(
                        cx, cy, gx, gy, obstacles, lam_k, eta_k, zeta, rho0, virtual
                    )
            else:
                if by_clearance or n_levels > 0:
                    true_clear = nearest_surface(qx, qy, obstacles)
                    sensed_clear = true_clear
                    step_k, lam_k, eta_k = _schedule(
                        sensed_clear, robot_radius, step, lam, eta, policy, levels, n_levels
                    )
                # every obstacle, most of them far: the scalar law, which skips them
                fx, fy, rx, ry, rho_min = field(
                    qx, qy, gx, gy, obstacles, lam_k, eta_k, zeta, rho0, virtual
                )
                true_clear = rho_min
                sensed_clear = rho_min
                lead_clear = rho_min
            m = n_obs
        else:
            if pose_sigma > 0.0:  # the pose the robot believes it is at
                bx, by = noisy_pose(qx, qy, pose_sigma, seed, moves)
            lx = bx  # the pose its localisation gives, from which the discs are placed
            ly = by
            if smoothing and moves > 0:  # blended with the pose its last move predicts
                bx, by = memory_believe(bx, by, pred_x, pred_y, pose_gain)
            lo = 0  # the robot's cell's list: lo .. lo + n_list of list_x .., cell_items
            n_list = 0
            here = 0
            inside = False
            if use_index:
                lo, n_list, here, inside = _listing(
                    qx, qy, lazy, grid_meta, nb_start, nb_items, near_start, reach, obstacles,
                    robot_slot, cell_items, list_x, list_y, list_r,
                )  # fmt: skip
            k, true_clear, first, unseen = _gather(
                qx,
                qy,
                obstacles,
                use_index,
                lo,
                n_list,
                cell_items,
                list_x,
                list_y,
                list_r,
                reach,
                not direct,
                near,
                near_ids,
                near_cent,
                dist2,
                flag,
                at,
                terms,
                sensor_range if sensor == DISC else math.inf,
            )
            gathered_clear = true_clear  # [m] the nearest gathered surface (inf if none)
            if not true_clear <= reach and n_obs > 0:
                if use_index:
                    true_clear = _nearest_at(
                        qx, qy, obstacles, lazy, grid_meta, nb_start, nb_items, near_start,
                        near_items, here, inside, robot_slot, lazy_cand, lazy_lows, lazy_near,
                    )  # fmt: skip
                else:
                    true_clear = nearest_surface(qx, qy, obstacles)
            if sensor == FULL:
                m = k
                sensed_clear = true_clear
                if keep > 0.0:  # grown by keep: the nearest surface as the law sees it
                    sensed_clear = math.inf
                    for i in range(k):
                        near[i, 2] += keep
                        c = surface_distance(bx, by, near[i, 0], near[i, 1], near[i, 2])
                        if c < sensed_clear:
                            sensed_clear = c
            elif sensor == DISC and remembering:  # the law sees the memory's discs
                m = _sense_discs(lx, ly, qx, qy, near, near_ids, near_cent, k, sensor_range,
                                 noisy, sigma, dropout, seed, moves, draws, draw_rows, n_obs,
                                 sensed)  # fmt: skip
                if smoothing:  # placed again from the pose the robot believes
                    for i in range(m):
                        sensed[i, 0] = sensed[i, 0] + (bx - lx)
                        sensed[i, 1] = sensed[i, 1] + (by - ly)
                n_tracks = memory_update(tracks, n_tracks, sensed, m, bx, by, moves,
                                         memory[0], memory[1], memory[2], reach, taken)  # fmt: skip
                m = n_tracks
                sensed_clear = math.inf
                for i in range(m):
                    sensed[i, 0] = tracks[i, 0]
                    sensed[i, 1] = tracks[i, 1]
                    sensed[i, 2] = tracks[i, 2] + keep
                    c = surface_distance(bx, by, sensed[i, 0], sensed[i, 1], sensed[i, 2])
                    if c < sensed_clear:
                        sensed_clear = c
                        nearest = i
            elif (
                sensor == DISC and not noisy and direct and unseen == 0
            ):  # every gathered disc in range (the common case): copied, no compaction
                m = k  # the gathered discs, which the gather left in terms' rows 3-5
                if keep == 0.0:  # the surfaces the gather took the least of: its least, its first
                    for i in range(k):
                        sensed[i, 0] = terms[3, i]
                        sensed[i, 1] = terms[4, i]
                        sensed[i, 2] = terms[5, i]
                    sensed_clear = gathered_clear
                    nearest = first
                    copied = True  # exact sensing: the robot believes it is where it is; _field
                    # finds its discs in terms' rows
                else:
                    sensed_clear = math.inf
                    for i in range(k):
                        r = terms[5, i] + keep  # grown by keep
                        sensed[i, 0] = terms[3, i]
                        sensed[i, 1] = terms[4, i]
                        sensed[i, 2] = r
                        c = near_cent[i] - r  # the first of least surface distance, as below
                        nearer = c < sensed_clear
                        sensed_clear = c if nearer else sensed_clear
                        nearest = i if nearer else nearest
            elif sensor == DISC and not noisy:  # the loop below without its branches
                m = 0
                sensed_clear = math.inf
                for i in range(k):
                    if direct:  # the gathered discs, which the gather left in terms' rows 3-5
                        ox = terms[3, i]
                        oy = terms[4, i]
                        r0 = terms[5, i]
                    else:
                        ox = near[i, 0]
                        oy = near[i, 1]
                        r0 = near[i, 2]
                    r = r0 + keep if keep > 0.0 else r0  # grown by keep
                    seen = near_cent[i] - r0 <= sensor_range
                    c = near_cent[i] - r  # surface_distance(qx, qy, *sensed[m])
                    sensed[m, 0] = ox
                    sensed[m, 1] = oy
                    sensed[m, 2] = r
                    nearer = seen and c < sensed_clear
                    sensed_clear = c if nearer else sensed_clear
                    nearest = m if nearer else nearest
                    m += seen
            elif sensor == DISC:  # noisy: a disc may be missed, its centre is off
                m = 0
                sensed_clear = math.inf
                for i in range(k):
                    if not near_cent[i] - near[i, 2] <= sensor_range:  # surface_distance
                        continue
                    missed, ox, oy = _disc_sensed(
                        near[i, 0], near[i, 1], sigma, dropout, seed, moves, near_ids[i], draws,
                        draw_rows, n_obs,
                    )  # fmt: skip
                    if missed:
                        continue
                    # relative to the robot, placed from the pose it believes
                    sensed[m, 0] = ox + (bx - qx)
                    sensed[m, 1] = oy + (by - qy)
                    c = surface_distance(bx, by, sensed[m, 0], sensed[m, 1], near[i, 2])
                    sensed[m, 2] = near[i, 2]
                    if keep > 0.0:  # grown by keep: the surface as the law sees it
                        sensed[m, 2] += keep
                        c = surface_distance(bx, by, sensed[m, 0], sensed[m, 1], sensed[m, 2])
                    m += 1
                    if c < sensed_clear:
                        sensed_clear = c
                        nearest = m - 1
            else:
                start = 0.0
                if not full_scan:
                    start = scan_start(math.atan2(hy, hx), beams, resolution)
                    beam_directions(start, resolution, ux, uy)
                cast = sensor_range if sensor_range < reach else reach
                lidar_ranges(qx, qy, near, k, start, resolution, cast, ux, uy, ranges)
                m = 0
                sensed_clear = math.inf
                for b in range(beams):
                    t = ranges[b]
                    if noisy and moves < draw_rows:  # noisy_range, its draws from the table
                        o = draws[moves * beams + b]
                        if o != o:  # dropped
                            t = math.inf
                        elif not t > cast and sigma > 0.0:
                            t = noisy_hit(t, o, cast)
                    elif noisy:
                        t = noisy_range(t, cast, sigma, dropout, seed, moves, b)
                    if t <= cast:
                        sensed[m, 0] = bx + t * ux[b]
                        sensed[m, 1] = by + t * uy[b]
                        sensed[m, 2] = keep
                        c = surface_distance(bx, by, sensed[m, 0], sensed[m, 1], keep)
                        m += 1
                        if c < sensed_clear:
                            sensed_clear = c
                            nearest = m - 1
            if use_dwa:
                pass  # the window needs the sensing alone
            elif unicycle:
                step_k, lam_k, eta_k, speed = _pace(
                    sensed_clear, robot_radius, lam, eta, step, policy, levels, n_levels, v,
                    floor, kinematics,
                )  # fmt: skip
                if moves == 0:  # the leader starts where the robot believes it is
                    cx = bx
                    cy = by
                lead = not home and math.hypot(cx - bx, cy - by) <= leash(step_k, v)
                if lead and leading:  # full sensing: the obstacles near the leader
                    m, lead_clear = _near_leader(
                        cx, cy, obstacles, use_index, lazy, grid_meta, nb_start, nb_items,
                        near_start, near_items, reach, keep, lead_slot, lead_ids, lead_x,
                        lead_y, lead_r, lazy_cand, lazy_lows, lead_near, near, near_ids,
                        near_cent, dist2, flag, at, terms,
                    )  # fmt: skip
                if lead:
                    fx, fy, rx, ry, field_clear = _field(
                        cx, cy, gx, gy, src, m, terms, lam_k, eta_k, zeta, rho0, virtual,
                        near_cent, False,
                    )  # fmt: skip
                    if not leading or field_clear <= reach:
                        lead_clear = field_clear
            else:
                step_k, lam_k, eta_k = _schedule(
                    sensed_clear, robot_radius, step, lam, eta, policy, levels, n_levels
                )
                fx, fy, rx, ry, _ = _field(
                    bx, by, gx, gy, src, m, terms, lam_k, eta_k, zeta, rho0, virtual,
                    near_cent, copied,
                )  # fmt: skip
                lead_clear = sensed_clear
        path[n, 0] = qx
        path[n, 1] = qy
        clearance[n] = true_clear
        n += 1
        if true_clear < robot_radius:
            return n, COLLISION, int(state[EVENTS])
        if arrived:
            return n, REACHED, int(state[EVENTS])
        if hopeless:
            return n, STUCK, int(state[EVENTS])
        if moves == max_steps:
            return n, MAX_STEPS, int(state[EVENTS])
        if use_dwa:  # the dynamic window's command, from the pose the robot believes
            arrived = math.hypot(gx - bx, gy - by) <= GOAL_TOLERANCE
            if arrived:
                continue  # stops here: the next pass records the end
            v, omega = dwa_command(
                bx, by, theta, v, omega, gx, gy, src, m, robot_radius, sensed_clear, v_max,
                w_max, a_max, alpha_max, dt, dwa[1], dwa[2], dwa[3], int(dwa[4]), int(dwa[5]),
            )  # fmt: skip
            qx, qy, theta = integrate(qx, qy, theta, v, omega, dt)
            hx = math.cos(theta)
            hy = math.sin(theta)
            if watch[1] < math.inf:  # stuck: no progress for STALL_TIME (it may stand still)
                hopeless = monitor_watch(
                    progress_state, math.hypot(gx - qx, gy - qy), dt, watch[0], STALL_TIME
                )
            continue
        px = qx
        py = qy
        ax = cx if unicycle else bx  # where the field moves from: the leader, or the robot
        ay = cy if unicycle else by
        tx = ax
        ty = ay
        outcome = MOVED
        if lead:
            if escape:
                if unicycle:  # its stuck window is a time too
                    escape_credit(state, step_k, speed * dt)
                fx, fy = steer(
                    state, escape_params, ax, ay, gx, gy, fx, fy, rx, ry, lead_clear, step_k,
                    known, n_obs if every else m, reach, -1 if unicycle else nearest,
                )  # fmt: skip
            tx, ty, outcome = advance(ax, ay, gx, gy, fx, fy, step_k)
            if outcome == STALLED_MOVE:
                return n, STALLED, int(state[EVENTS])
            if escape and outcome == MOVED:
                # the landing check's first test, vectorised on the field's copy of src[:m]:
                # with nothing near the target, land would return it as it is
                # a unicycle's leader backs out; a holonomic robot in normal mode slides
                slide = not unicycle and state[MODE] == NORMAL
                if not sensed_soa or _may_touch(tx, ty, terms, m, robot_radius):
                    tx, ty = land(ax, ay, tx, ty, src, m, robot_radius, unicycle, slide)
                if remember and m_last > 0:
                    tx, ty = land(ax, ay, tx, ty, last, m_last, robot_radius, unicycle, slide)
            if remember:
                for i in range(m):
                    last[i, 0] = src[i, 0]
                    last[i, 1] = src[i, 1]
                    last[i, 2] = src[i, 2]
                m_last = m
            if outcome != ARRIVED and watching:
                hopeless = monitor_watch(
                    progress_state, math.hypot(gx - tx, gy - ty), step_k, watch[0], watch[1]
                )
        if unicycle:  # the leader moves; the robot tracks it from the pose it believes
            if lead:
                cx = tx
                cy = ty
                home = outcome == ARRIVED
            arrived = home and math.hypot(gx - bx, gy - by) <= step_k
            v, omega = track(
                bx, by, theta, cx, cy, gx, gy, v, omega, speed, v_max, w_max, a_max, alpha_max,
                dt, sensed_clear, src, m, robot_radius,
            )  # fmt: skip
            if smoothing:  # the arc it commands, from where it believes it is
                pred_x, pred_y, _ = integrate(bx, by, theta, v, omega, dt)
            qx, qy, theta = integrate(qx, qy, theta, v, omega, dt)
            hx = math.cos(theta)  # the lidar's scan is centred on the heading
            hy = math.sin(theta)
            continue
        if pose_sigma > 0.0 or smoothing:  # the move computed where it believes it is,
            qx = qx + (tx - bx)  # made where it is
            qy = qy + (ty - by)
            pred_x = tx
            pred_y = ty
        else:
            qx = tx
            qy = ty
        arrived = outcome == ARRIVED
        if qx != px or qy != py:
            hx = qx - px
            hy = qy - py
    hold(owned)
    hold(grown)
    return n, MAX_STEPS, int(state[EVENTS])  # unreachable: the loop returns at moves == max_steps


@njit(cache=True, error_model="numpy", inline="always")
def _disc_sensed(x, y, sigma, dropout, seed, moves, disc, draws, draw_rows, n_obs):
    """``(missed, x', y')``: :func:`vopf_runtime.noise.disc_missed` and ``noisy_centre`` of
    disc ``disc`` (centre ``(x, y)`` [m]) at move ``moves``, from ``draws`` below ``draw_rows``
    (``x + offset`` is ``x + sigma * gaussian``, the very sum noisy_centre makes)."""
    if moves < draw_rows:
        b = 2 * (moves * n_obs + disc)
        ox = draws[b]
        if ox != ox:  # missed
            return True, x, y
        if sigma == 0.0:
            return False, x, y
        return False, x + ox, y + draws[b + 1]
    if disc_missed(dropout, seed, moves, disc):
        return True, x, y
    ox, oy = noisy_centre(x, y, sigma, seed, moves, disc)
    return False, ox, oy


@njit(cache=True, parallel=True, error_model="numpy")
def disc_draws(seeds, sizes, starts, rows, sigma, dropout, out):
    """Fill ``out`` with every disc's sensing draws for moves 0 .. rows - 1, per scene.

    Scene j (``sizes[j]`` discs, seed ``seeds[j]``) fills ``out[starts[j]:]``: at
    ``2 * (move * sizes[j] + disc)``, NaN twice if the disc is missed at that move
    (:func:`vopf_runtime.noise.disc_missed`), else ``sigma * gaussian`` of its x and y
    (``noisy_centre``'s offsets; 0 with ``sigma`` 0).
    """
    n_scenes = seeds.shape[0]
    for t in prange(n_scenes * rows):
        j = t // rows
        s = t % rows
        n = sizes[j]
        seed = int(seeds[j])
        base = starts[j] + 2 * s * n
        for d in range(n):
            if disc_missed(dropout, seed, s, d):
                out[base + 2 * d] = math.nan
                out[base + 2 * d + 1] = math.nan
            elif sigma == 0.0:
                out[base + 2 * d] = 0.0
                out[base + 2 * d + 1] = 0.0
            else:
                out[base + 2 * d] = sigma * noise_gaussian(seed, CENTRE_X, s, d)
                out[base + 2 * d + 1] = sigma * noise_gaussian(seed, CENTRE_Y, s, d)


@njit(cache=True, parallel=True, error_model="numpy")
def beam_draws(seeds, beams, starts, rows, sigma, dropout, out):
    """Fill ``out`` with every beam's draws for moves 0 .. rows - 1, per scene.

    Scene j fills ``out[starts[j]:]``: at ``move * beams + beam``, NaN if the beam is
    dropped at that move (:func:`vopf_runtime.noise.beam_dropped`), else ``sigma * gaussian``
    (:func:`vopf_runtime.noise.noisy_range`'s draws; 0 with ``sigma`` 0).
    """
    n_scenes = seeds.shape[0]
    for t in prange(n_scenes * rows):
        j = t // rows
        s = t % rows
        seed = int(seeds[j])
        base = starts[j] + s * beams
        for b in range(beams):
            if beam_dropped(dropout, seed, s, b):
                out[base + b] = math.nan
            elif sigma > 0.0:
                out[base + b] = sigma * noise_gaussian(seed, RANGE, s, b)
            else:
                out[base + b] = 0.0


@njit(cache=True, error_model="numpy")
def _sense_discs(bx, by, qx, qy, near, near_ids, near_cent, k, sensor_range, noisy, sigma,
                 dropout, seed, moves, draws, draw_rows, n_obs, sensed):  # fmt: skip
    """Fill ``sensed[:m]`` with the discs of ``near[:k]`` (centre distances ``near_cent``
    from the true position ``(qx, qy)``) the disc sensor reports, placed from the believed
    position ``(bx, by)``, not grown; return m. The disc branch's sensing, for the memory."""
    m = 0
    for i in range(k):
        if not near_cent[i] - near[i, 2] <= sensor_range:  # surface_distance
            continue
        if not noisy:
            sensed[m, 0] = near[i, 0]
            sensed[m, 1] = near[i, 1]
        else:
            missed, ox, oy = _disc_sensed(near[i, 0], near[i, 1], sigma, dropout, seed, moves,
                                          near_ids[i], draws, draw_rows, n_obs)  # fmt: skip
            if missed:
                continue
            sensed[m, 0] = ox + (bx - qx)  # relative to the robot, placed from its belief
            sensed[m, 1] = oy + (by - qy)
        sensed[m, 2] = near[i, 2]
        m += 1
    return m


@njit(cache=True, error_model="numpy")
def _schedule(sensed_clear, robot_radius, step, lam, eta, policy, levels, n_levels):
    """(step, lam, eta) of one move: the policy's step, and the table's (lam, eta) at it."""
    if policy[0] == CLEARANCE:
        step = clearance_step(sensed_clear, robot_radius, policy[1], policy[2], policy[3])
    if n_levels > 0:
        lam, eta, _ = interpolate(levels, n_levels, step)
    return step, lam, eta


@njit(cache=True, error_model="numpy")
def _pace(
    sensed_clear, robot_radius, lam, eta, step, policy, levels, n_levels, v, floor, kinematics
):
    """(step, lam, eta, speed) of one period of the unicycle: the commanded speed
    (:func:`vopf_runtime.kinematics.cruise`: ``step`` [m] per period, or the clearance
    policy's), the step the robot can cover in the period on the way to it
    (:func:`vopf_runtime.kinematics.pace`), and the table's (lam, eta) there."""
    dt = kinematics[5]
    kind = int(policy[0])
    fastest = policy[2] if kind == CLEARANCE else step  # a constant policy: the move's step
    speed = cruise(
        sensed_clear, robot_radius, kinematics[1], dt, kind, policy[1], fastest, policy[3]
    )
    covered = pace(v, speed, kinematics[3], dt, floor)
    if n_levels > 0:
        lam, eta, _ = interpolate(levels, n_levels, covered)
    return covered, lam, eta, speed


@njit(cache=True, error_model="numpy")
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


@njit(cache=True, error_model="numpy")
def objectives(
    path, clearance, n, robot_radius, margin, rho0, penalty, scale, window, turn,
    sharp_factor, inside_tolerance, inside_gain,
):  # fmt: skip
    """Return ``(d, alphapath, min_safe, turning)`` of ``path[:n]`` (eqs. 5-7, 9-11).

    safe_k = clearance_k - robot_radius - margin (eq. 5). d sums
    ``(safe'/scale)**2`` over the window, safe' = penalty * safe where safe < 0
    (eq. 6). alphapath sums the turn at every inner vertex: ``(astep/pi)**2``
    (eq. 7) or the section 3.4 form (eqs. 9-11). min_safe is over every position;
    turning [rad] is the total absolute turn (the same angles, one arctangent each).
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
    turning = 0.0
    for k in range(1, n - 1):
        a = signed_turn(
            path[k, 0] - path[k - 1, 0],
            path[k, 1] - path[k - 1, 1],
            path[k + 1, 0] - path[k, 0],
            path[k + 1, 1] - path[k, 1],
        )
        turning += abs(a)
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
    return d, alpha, min_safe, turning


@njit(cache=True, parallel=True, error_model="numpy")
def evaluate_batch(
    params, obstacles, offsets, starts, goals, robot_radius, margin, zeta, rho0, virtual,
    max_steps, max_travel,
    penalty, scale, window, turn, sharp_factor, inside_tolerance, inside_gain,
    sensor, sensor_range, beams, resolution, escape, escape_params, levels, n_levels, policy,
    use_index, grid_meta, nb_start, start_offsets, nb_items, nb_listed, nb_offsets, near_start,
    near_items, near_offsets, noise, draws, draw_offsets, draw_rows, keep, memory, watch,
    kinematics, dwa, out_d, out_alpha, out_min_safe, out_status, out_moves, out_length,
    out_escapes, out_turn,
):  # fmt: skip
    """Roll out every (candidate, scene) pair in parallel; fill the ``out_*`` arrays.

    A candidate's rollouts stop after ``max_steps`` moves or, when ``max_travel``
    [m] > 0, after ``ceil(max_travel / step)`` moves if fewer (a travel budget).
    ``params`` is (m, 3): lam, eta, step; ``levels`` (m, L, 3) candidate i's table,
    used where ``n_levels`` > 0 (see :func:`rollout`). Scene j's obstacles are
    ``obstacles[offsets[j]:offsets[j + 1]]``; its index (:mod:`vopf_study.engine.index`) is
    ``grid_meta[j]``, ``nb_start[start_offsets[j]:start_offsets[j + 1]]`` and
    ``nb_items[nb_offsets[j]:nb_offsets[j + 1]]``, with its obstacles' coordinates
    ``nb_listed[3 nb_offsets[j]:3 nb_offsets[j + 1]]``; ``noise[j]`` its noise (see
    :func:`rollout`), its sensing draws ``draws[draw_offsets[j]:]`` for the moves below
    ``draw_rows`` (see :func:`rollout`); ``dwa[i]`` candidate i's DWA row (see
    :func:`rollout`; ``on`` 0: the field). Outputs are (m, k).
    """
    m = params.shape[0]
    k = starts.shape[0]
    for t in prange(m * k):
        i = t // k
        j = t % k
        limit = max_steps
        if max_travel > 0.0:
            budget = math.ceil(max_travel / params[i, 2])
            if budget < limit:
                limit = int(budget)
        path = np.empty((limit + 1, 2))
        clearance = np.empty(limit + 1)
        n, status, escapes = rollout(
            starts[j, 0], starts[j, 1], goals[j, 0], goals[j, 1],
            obstacles[offsets[j]:offsets[j + 1]], params[i, 0], params[i, 1], params[i, 2],
            robot_radius, zeta, rho0, virtual, limit,
            sensor, sensor_range, beams, resolution, escape, escape_params, levels[i], n_levels,
            policy, use_index, grid_meta[j], nb_start[start_offsets[j]:start_offsets[j + 1]],
            nb_items[nb_offsets[j]:nb_offsets[j + 1]],
            nb_listed[3 * nb_offsets[j]:3 * nb_offsets[j + 1]],
            near_start[start_offsets[j]:start_offsets[j + 1]],
            near_items[near_offsets[j]:near_offsets[j + 1]], noise[j], draws[draw_offsets[j]:],
            draw_rows, keep, memory, watch,
            kinematics, dwa[i], path, clearance,
        )  # fmt: skip
        d, alpha, min_safe, turning = objectives(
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
        out_escapes[i, j] = escapes
        out_turn[i, j] = turning
