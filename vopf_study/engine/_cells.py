"""The spatial index's cells, one at a time: which obstacles a cell lists.

Written once, for two callers. :func:`vopf_study.engine.index.build_index` fills
every cell's lists ahead of the rollouts (a scene evaluated many times); the
rollout of a scene's first :func:`~vopf_study.engine.rollout.simulate` call
fills only the cells it visits, on its first visit of each, from the obstacles
bucketed by centre (:class:`~vopf_study.engine.index.LazyIndex`). Both put an
obstacle in a cell's list by the same tests (:func:`span`, :func:`reaches`), so a
cell's list is the same, in the same ascending order, whichever filled it, and the
paths are bit for bit the same (docs/performance.md, "The lazy index").

A cell is ``cell`` [m] square, cell ``c`` = ``cy * nx + cx`` spanning
``[x0 + cx * cell, x0 + (cx + 1) * cell]`` and likewise in y. Buckets are
``per_bucket`` cells a side, row-major, ``b_items[b_start[b]:b_start[b + 1]]``
the obstacles whose centre lies in bucket ``b``, ascending.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from vopf_study.engine import _cache

_cache.configure()  # numba's cache outside the install tree, before the first njit below

_SLACK = 1e-9  # relative allowance for rounding in the cell tests

# a lazy index's meta (LazyIndex.meta): the grid of GridIndex.meta, then the buckets
X0, Y0, CELL, NX, NY, SLACK, BUCKET, BX, BY, PER_BUCKET, R_SMALL, R_MAX = range(12)
LAZY_META = 12
GRID_META = 5  # a full index's meta: x0, y0, cell, nx, ny
# a cell where more than max(NEAR_CAP, n / 2) of the n obstacles can be the nearest keeps
# no nearest list and scans every obstacle instead, at about the list's cost: n coincident
# discs would otherwise list all n in every cell (a BARN world's keep theirs)
NEAR_CAP = 64
BUCKETS_PER_OBSTACLE = 4  # the buckets grow (in whole cells) until at most this many a disc


@njit(cache=True)
def span(v, lim, lo, cell, n):
    """First and last cell index (clamped to 0 .. n-1) of the interval v -+ lim."""
    a = math.floor((v - lim - lo) / cell)
    b = math.floor((v + lim - lo) / cell)
    a = 0 if a < 0 else (n - 1 if a > n - 1 else a)
    b = 0 if b < 0 else (n - 1 if b > n - 1 else b)
    return int(a), int(b)


@njit(cache=True, inline="always")
def reaches(x, y, lim, rx0, ry0, cell):
    """Whether the centre ``(x, y)`` lies within ``lim`` [m] of the cell at ``(rx0, ry0)``."""
    gx = max(max(rx0 - x, x - (rx0 + cell)), 0.0)
    gy = max(max(ry0 - y, y - (ry0 + cell)), 0.0)
    return not gx * gx + gy * gy > lim * lim


@njit(cache=True, inline="always")
def covers(x, y, r, rx0, ry0, cell, inner):
    """Whether the disc ``(x, y, r)`` lies within ``inner`` [m] of every point of the cell."""
    fx = max(abs(x - rx0), abs(x - (rx0 + cell)))
    fy = max(abs(y - ry0), abs(y - (ry0 + cell)))
    return math.sqrt(fx * fx + fy * fy) - r <= inner


@njit(cache=True, inline="always")
def inner_reach(reach):
    """The reach a covering disc must come within: ``reach`` less a rounding allowance."""
    return reach * (1.0 - 1e-9)


@njit(cache=True)
def sort_run(a, lo, hi):
    """Sort ``a[lo:hi]`` in place, ascending (an insertion sort: the runs are short)."""
    for t in range(lo + 1, hi):
        v = a[t]
        u = t - 1
        while u >= lo and a[u] > v:
            a[u + 1] = a[u]
            u -= 1
        a[u + 1] = v


@njit(cache=True, inline="always")
def bucket_of(v, lo, inv, n):
    """The bucket column (or row) of coordinate ``v`` [m], clamped to 0 .. n-1, for
    buckets ``1 / inv`` wide from ``lo``: monotone in ``v``, the one formula of the
    centres' bucketing and of the cells' bucket ranges."""
    return int(min(max(math.floor((v - lo) * inv), 0), n - 1))


@njit(cache=True)
def fill_cell(obs, c, meta, b_start, b_items, large, reach, ids, xs, ys, rs):
    """Cell ``c``'s list, as :func:`~vopf_study.engine.index.build_index` makes it:
    the obstacles' indices into ``ids[:k]``, ascending, their x, y and radius into
    ``xs``, ``ys``, ``rs``; returns ``(k, covered)``, ``covered`` whether some listed
    obstacle lies within reach of every point of the cell.

    ``meta`` is a :class:`~vopf_study.engine.index.LazyIndex`'s. The candidates are the
    obstacles of radius at most ``meta[R_SMALL]`` whose centre lies in the buckets
    within ``reach + meta[R_SMALL]`` of the cell (a rounding allowance more), and every
    obstacle of ``large``; each is listed if the cell lies in its span and within its
    reach (the build's own tests).
    """
    lo_x = meta[X0]
    lo_y = meta[Y0]
    cell = meta[CELL]
    nx = int(meta[NX])
    ny = int(meta[NY])
    slack = meta[SLACK]
    bw = meta[BUCKET]
    bx = int(meta[BX])
    by = int(meta[BY])
    r_small = meta[R_SMALL]
    cx = c % nx
    cy = c // nx
    rx0 = lo_x + cx * cell
    ry0 = lo_y + cy * cell
    pad = reach + r_small + 2.0 * slack
    inv = 1.0 / bw
    jx0 = bucket_of(rx0 - pad, lo_x, inv, bx)
    jx1 = bucket_of(rx0 + cell + pad, lo_x, inv, bx)
    jy0 = bucket_of(ry0 - pad, lo_y, inv, by)
    jy1 = bucket_of(ry0 + cell + pad, lo_y, inv, by)
    k = 0
    for jy in range(jy0, jy1 + 1):  # a row's buckets jx0 .. jx1 are one run of b_items
        for t in range(b_start[jy * bx + jx0], b_start[jy * bx + jx1 + 1]):
            i = b_items[t]
            r = obs[i, 2]
            if r > r_small:
                continue  # a large obstacle: tested below
            if _listed(obs[i, 0], obs[i, 1], r, cx, cy, rx0, ry0, lo_x, lo_y, cell, nx, ny,
                       reach, slack):  # fmt: skip
                ids[k] = i
                k += 1
    for t in range(large.shape[0]):
        i = large[t]
        if _listed(obs[i, 0], obs[i, 1], obs[i, 2], cx, cy, rx0, ry0, lo_x, lo_y, cell, nx,
                   ny, reach, slack):  # fmt: skip
            ids[k] = i
            k += 1
    sort_run(ids, 0, k)
    inner = inner_reach(reach)
    covered = False
    for t in range(k):
        i = ids[t]
        x = obs[i, 0]
        y = obs[i, 1]
        r = obs[i, 2]
        xs[t] = x
        ys[t] = y
        rs[t] = r
        if not covered:
            covered = covers(x, y, r, rx0, ry0, cell, inner)
    return k, covered


@njit(cache=True, inline="always")
def _listed(x, y, r, cx, cy, rx0, ry0, lo_x, lo_y, cell, nx, ny, reach, slack):
    """Whether the build lists disc ``(x, y, r)`` in cell ``(cx, cy)``: the cell lies in
    the disc's span and within its reach (:func:`span`, :func:`reaches`)."""
    lim = reach + r + slack
    if not reaches(x, y, lim, rx0, ry0, cell):  # the cheap test first: most fail it
        return False
    ix0, ix1 = span(x, lim, lo_x, cell, nx)
    if cx < ix0 or cx > ix1:
        return False
    iy0, iy1 = span(y, lim, lo_y, cell, ny)
    return iy0 <= cy <= iy1


@njit(cache=True)
def _rect_span(x, y, r, rx0, ry0, cell):
    """Least and greatest surface distance from disc (x, y, r) to the cell at (rx0, ry0)."""
    gx = max(max(rx0 - x, x - (rx0 + cell)), 0.0)
    gy = max(max(ry0 - y, y - (ry0 + cell)), 0.0)
    fx = max(abs(x - rx0), abs(x - (rx0 + cell)))
    fy = max(abs(y - ry0), abs(y - (ry0 + cell)))
    return math.sqrt(gx * gx + gy * gy) - r, math.sqrt(fx * fx + fy * fy) - r


@njit(cache=True, inline="always")
def _candidate(obs, i, rx0, ry0, cell, bound, cand, lows, m):
    """Obstacle i as the m-th candidate, its least distance to the cell into ``lows``;
    returns the bound lowered to its greatest distance, and m + 1."""
    least, most = _rect_span(obs[i, 0], obs[i, 1], obs[i, 2], rx0, ry0, cell)
    cand[m] = i
    lows[m] = least
    return (most if most < bound else bound), m + 1


@njit(cache=True)
def near_cell(obs, b_start, b_items, c, lo_x, lo_y, cell, nx, ny, per_bucket, slack, r_max,
              cand, lows, out, begin):  # fmt: skip
    """The obstacles that can be nearest to some point of cell ``c``, ascending, into
    ``out[begin:end]``; returns ``end`` (``begin``, no list, where more than
    max(:data:`NEAR_CAP`, n / 2) obstacles can: a cell far from a tight cluster, say). ``out`` has
    room for every obstacle past ``begin``; ``cand`` and ``lows`` are scratch as long as
    the obstacles; ``r_max`` is the largest radius.

    Exactly those whose least surface distance to the cell is at most the least,
    over all obstacles, of their greatest surface distance to it (with an allowance
    for rounding). Found by a ring search over buckets of obstacle centres: ring k
    around the cell's bucket holds only centres at least (k - 1) buckets away, so
    the search stops once that, less the largest radius, exceeds the bound found.
    """
    n = obs.shape[0]
    bw = cell * per_bucket
    bx = (nx + per_bucket - 1) // per_bucket
    by = (ny + per_bucket - 1) // per_bucket
    lo = min(lo_x, lo_y)
    tol = slack + 1e-9 * (abs(lo) + bw)  # rounding in the bucket of a centre
    cx = c % nx
    cy = c // nx
    rx0 = lo_x + cx * cell
    ry0 = lo_y + cy * cell
    jx = cx // per_bucket
    jy = cy // per_bucket
    bound = math.inf
    m = 0
    k = 0
    seen = 0
    while True:
        # ring k: buckets at Chebyshev distance k from (jx, jy)
        for qy in range(max(jy - k, 0), min(jy + k, by - 1) + 1):
            edge = qy == jy - k or qy == jy + k
            step = 1 if edge else 2 * k
            qx = jx - k
            while qx <= jx + k:
                if 0 <= qx < bx:
                    b = qy * bx + qx
                    for t in range(b_start[b], b_start[b + 1]):
                        bound, m = _candidate(obs, b_items[t], rx0, ry0, cell, bound, cand, lows,
                                              m)  # fmt: skip
                    seen += 1
                if k == 0:
                    break
                qx += step
        # the cell lies in bucket (jx, jy): a centre in ring k + 1 or beyond is at
        # least k buckets from it
        if k >= bx and k >= by:
            break
        if k * bw - r_max - tol > bound + _SLACK * (1.0 + abs(bound)):
            break
        k += 1
        if seen + 8 * k > 2 * n + 64:  # sparse: scanning every obstacle is cheaper
            m = 0
            bound = math.inf
            for i in range(n):
                bound, m = _candidate(obs, i, rx0, ry0, cell, bound, cand, lows, m)
            break
    lim = bound + _SLACK * (1.0 + abs(bound))
    end = begin
    for t in range(m):
        if lows[t] <= lim:
            out[end] = cand[t]
            end += 1
    if end - begin > max(NEAR_CAP, n // 2):
        return begin  # no list: the cell scans every obstacle (exact, and no dearer)
    sort_run(out, begin, end)
    return end


@njit(cache=True)
def bounds(obs):
    """(min x - r, min y - r, max x + r, max y + r, max r) of the obstacles [m], one pass."""
    lo_x = lo_y = math.inf
    hi_x = hi_y = -math.inf
    r_max = 0.0
    for i in range(obs.shape[0]):
        x = obs[i, 0]
        y = obs[i, 1]
        r = obs[i, 2]
        lo_x = min(lo_x, x - r)
        lo_y = min(lo_y, y - r)
        hi_x = max(hi_x, x + r)
        hi_y = max(hi_y, y + r)
        r_max = max(r_max, r)
    return lo_x, lo_y, hi_x, hi_y, r_max


@njit(cache=True)
def small_and_large(obs, cut):
    """The largest radius at most ``cut`` [m] (0 if none), and the obstacles of radius
    above it, ascending."""
    n_large = 0
    r_small = 0.0
    for i in range(obs.shape[0]):
        r = obs[i, 2]
        if r > cut:
            n_large += 1
        elif r > r_small:
            r_small = r
    large = np.empty(n_large, dtype=np.int64)
    k = 0
    for i in range(obs.shape[0]):
        if obs[i, 2] > cut:
            large[k] = i
            k += 1
    return r_small, large
