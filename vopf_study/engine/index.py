"""A uniform-grid spatial index of disc obstacles, built once per scene.

Only obstacles within ``reach`` = max(rho0, robot radius) of the robot act on it
or can collide with it. The index cuts the plane into square cells of side
``reach / SUBDIVISIONS`` over the obstacles' bounding box grown by ``GROW * reach``,
and stores for every cell the list of obstacles whose disc comes within
``reach`` of some point of the cell (tested against the cell's rectangle, with a
small allowance for rounding), in ascending obstacle order. A robot in a cell
visits that one list: no search over neighbouring cells, no duplicates, no
sorting at run time, and the original order, so that the sums of eq. 2 are
bit-for-bit those of the plain loop (obstacles left out would contribute
exactly zero). Beside the lists, the index keeps the listed obstacles' coordinates
in list order, as a structure of arrays (``GridIndex.listed``): the kernel reads a
cell's obstacles from contiguous memory, without an indirect load per obstacle.
A robot outside the grid is farther than ``GROW * reach`` from every obstacle; it is
clamped to the nearest cell, whose list is then a superset of the (empty) set it
needs. The grid reaches past ``reach`` so that a robot approaching a goal beyond
the obstacles (a BARN world's lies 3.5 m past the last one) still finds its nearest
obstacle through the lists below, not by a scan of every obstacle.

Where no obstacle lies within ``reach``, the robot's clearance (recorded for the
objectives) is still the exact nearest surface distance. For every cell where
that can happen, the index keeps a second list: the obstacles that can be the
nearest one for some point of the cell (those whose least distance to the cell
is at most the least, over all obstacles, of their greatest distance to it).
Cells where some listed obstacle is within ``reach`` of every point need none.

The build is compiled and linear in the obstacles and the cells: the lists are
filled by a two-pass counting sort (count per cell, then fill in ascending
obstacle order), and each uncovered cell finds its nearest candidates by a ring
search over buckets of obstacle centres, outward until no farther bucket can
hold a candidate (docs/performance.md). :func:`cached_index` keeps the indexes
of recently seen scenes, so repeated calls on one scene build it once.
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from numba import njit

GROW = 2.0  # the grid covers the obstacles' bounding box grown by GROW * reach
SUBDIVISIONS = 2  # cells per reach: smaller cells hug the disc of influence more tightly,
# at more list items to build (docs/performance.md: 2 against 4, the same cost per step)
MAX_CELLS = 1 << 20  # cap on the grid's size; cells grow instead
_SLACK = 1e-9  # relative allowance for rounding in the cell tests
CACHE_ENTRIES = 512  # scenes whose index cached_index keeps ...
CACHE_BYTES = 256 << 20  # ... within this many bytes of index arrays


@dataclass(frozen=True, eq=False)
class GridIndex:
    """``meta`` = (x0, y0, cell, nx, ny) [m, m, m, -, -]; cell c's list is
    ``items[start[c]:start[c + 1]]``, ascending obstacle indices; ``listed`` holds
    the listed obstacles' x, then y, then r [m], in list order (``listed[t]``,
    ``listed[M + t]``, ``listed[2M + t]`` for ``items[t]``), so that the kernel reads
    a cell's obstacles from contiguous memory."""

    meta: np.ndarray  # (5,) float64
    start: np.ndarray  # (nx * ny + 1,) int64
    items: np.ndarray  # (M,) int64
    listed: np.ndarray  # (3 M,) float64: x, y, r of items, structure of arrays
    near_start: np.ndarray  # (nx * ny + 1,) int64: nearest-obstacle candidates, see below
    near_items: np.ndarray  # (L,) int64

    @property
    def n_cells(self) -> int:
        return int(self.meta[3] * self.meta[4])

    @property
    def mean_list_length(self) -> float:
        return float(self.items.size / max(1, self.n_cells))

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.meta, self.start, self.items, self.listed,
                                      self.near_start, self.near_items))  # fmt: skip


def build_index(
    obstacles: np.ndarray, reach: float, *, subdivisions: int | None = None
) -> GridIndex:
    """The index of ``obstacles`` ((n, 3) array of x, y, radius [m]) for ``reach`` [m] > 0.

    Cells of side ``reach / subdivisions`` (default :data:`SUBDIVISIONS`), grown
    while the grid would exceed :data:`MAX_CELLS`.
    """
    obs = _writeable(obstacles)
    n = obs.shape[0]
    if n == 0:
        return plain()
    reach = float(reach)
    x, y, r = obs[:, 0], obs[:, 1], obs[:, 2]
    lo_x = float(np.min(x - r)) - GROW * reach
    lo_y = float(np.min(y - r)) - GROW * reach
    hi_x = float(np.max(x + r)) + GROW * reach
    hi_y = float(np.max(y + r)) + GROW * reach
    cell = reach / (subdivisions or SUBDIVISIONS)
    while True:
        nx = int(np.floor((hi_x - lo_x) / cell)) + 1
        ny = int(np.floor((hi_y - lo_y) / cell)) + 1
        if nx * ny <= MAX_CELLS:
            break
        cell *= 2.0
    scale = max(1.0, abs(lo_x), abs(lo_y), abs(hi_x), abs(hi_y))
    slack = _SLACK * scale + _SLACK * reach
    per_bucket = max(1, round(reach / cell))  # buckets of centres about reach wide
    b_start, b_items = _buckets(obs, lo_x, lo_y, cell * per_bucket, nx, ny, per_bucket)
    start, items, covered = _cell_lists(obs, b_items, lo_x, lo_y, cell, nx, ny, reach, slack)
    near_start, near_items = _nearest_lists(
        obs, b_start, b_items, covered, lo_x, lo_y, cell, nx, ny, per_bucket, slack
    )
    meta = np.array([lo_x, lo_y, cell, float(nx), float(ny)])
    listed = _listed(obs, items)
    return GridIndex(meta, start, items, listed, near_start, near_items)


def _writeable(obstacles: np.ndarray) -> np.ndarray:
    """(n, 3) float64, C-contiguous and writeable: numba types a read-only array apart."""
    obs = np.ascontiguousarray(obstacles, dtype=np.float64).reshape(-1, 3)
    return obs if obs.flags.writeable else obs.copy()


@njit(cache=True)
def _listed(obs, items):
    """x, then y, then r of ``obs[items]``, in one pass: :attr:`GridIndex.listed`."""
    m = items.shape[0]
    out = np.empty(3 * m)
    for t in range(m):
        i = items[t]
        out[t] = obs[i, 0]
        out[m + t] = obs[i, 1]
        out[2 * m + t] = obs[i, 2]
    return out


@njit(cache=True)
def _span(v, lim, lo, cell, n):
    """First and last cell index (clamped to 0 .. n-1) of the interval v -+ lim."""
    a = math.floor((v - lim - lo) / cell)
    b = math.floor((v + lim - lo) / cell)
    a = 0 if a < 0 else (n - 1 if a > n - 1 else a)
    b = 0 if b < 0 else (n - 1 if b > n - 1 else b)
    return int(a), int(b)


@njit(cache=True)
def _buckets(obs, lo_x, lo_y, bw, nx, ny, per_bucket):
    """Obstacles by the bucket (``per_bucket`` cells a side, row-major) of their centre:
    bucket b holds ``b_items[b_start[b]:b_start[b + 1]]``, ascending. A counting sort."""
    n = obs.shape[0]
    bx = (nx + per_bucket - 1) // per_bucket
    by = (ny + per_bucket - 1) // per_bucket
    b_start = np.zeros(bx * by + 1, dtype=np.int64)
    b_of = np.empty(n, dtype=np.int64)
    for i in range(n):
        jx = int(min(max(math.floor((obs[i, 0] - lo_x) / bw), 0), bx - 1))
        jy = int(min(max(math.floor((obs[i, 1] - lo_y) / bw), 0), by - 1))
        b_of[i] = jy * bx + jx
        b_start[b_of[i] + 1] += 1
    for b in range(bx * by):
        b_start[b + 1] += b_start[b]
    b_items = np.empty(n, dtype=np.int64)
    fill = b_start[:-1].copy()
    for i in range(n):
        b_items[fill[b_of[i]]] = i
        fill[b_of[i]] += 1
    return b_start, b_items


@njit(cache=True)
def _cell_lists(obs, order, lo_x, lo_y, cell, nx, ny, reach, slack):
    """Every cell's list of the obstacles within ``reach`` of it, ascending; which cells
    some listed obstacle covers whole (within reach of every point of the cell).

    Two passes over the obstacles' candidate cells: count, then fill. The obstacles
    go in ``order`` (by bucket), so that consecutive ones fill nearby cells (memory
    stays local); each list is then put in ascending order (short: an insertion sort).
    """
    n = obs.shape[0]
    n_cells = nx * ny
    start = np.zeros(n_cells + 1, dtype=np.int64)
    covered = np.zeros(n_cells, dtype=np.bool_)
    inner = reach * (1.0 - 1e-9)
    for rep in range(2):
        if rep == 1:
            for c in range(n_cells):  # counts to starts
                start[c + 1] += start[c]
            items = np.empty(start[n_cells], dtype=np.int64)
            fill = start[:n_cells].copy()
        else:
            items = np.empty(0, dtype=np.int64)
            fill = np.empty(0, dtype=np.int64)
        for o in range(n):
            i = order[o]
            x = obs[i, 0]
            y = obs[i, 1]
            r = obs[i, 2]
            lim = reach + r + slack  # a disc within reach of a cell comes this close to it
            ix0, ix1 = _span(x, lim, lo_x, cell, nx)
            iy0, iy1 = _span(y, lim, lo_y, cell, ny)
            for cy in range(iy0, iy1 + 1):
                ry0 = lo_y + cy * cell
                gy = max(max(ry0 - y, y - (ry0 + cell)), 0.0)
                for cx in range(ix0, ix1 + 1):
                    rx0 = lo_x + cx * cell
                    gx = max(max(rx0 - x, x - (rx0 + cell)), 0.0)
                    if gx * gx + gy * gy > lim * lim:
                        continue
                    c = cy * nx + cx
                    if rep == 0:
                        start[c + 1] += 1
                    else:
                        items[fill[c]] = i
                        fill[c] += 1
                        if not covered[c]:
                            fx = max(abs(x - rx0), abs(x - (rx0 + cell)))
                            fy = max(abs(y - ry0), abs(y - (ry0 + cell)))
                            if math.sqrt(fx * fx + fy * fy) - r <= inner:
                                covered[c] = True
    for c in range(n_cells):
        _sort_run(items, start[c], start[c + 1])
    return start, items, covered


@njit(cache=True)
def _sort_run(a, lo, hi):
    """Sort ``a[lo:hi]`` in place, ascending (an insertion sort: the runs are short)."""
    for t in range(lo + 1, hi):
        v = a[t]
        u = t - 1
        while u >= lo and a[u] > v:
            a[u + 1] = a[u]
            u -= 1
        a[u + 1] = v


@njit(cache=True)
def _rect_span(x, y, r, rx0, ry0, cell):
    """Least and greatest surface distance from disc (x, y, r) to the cell at (rx0, ry0)."""
    gx = max(max(rx0 - x, x - (rx0 + cell)), 0.0)
    gy = max(max(ry0 - y, y - (ry0 + cell)), 0.0)
    fx = max(abs(x - rx0), abs(x - (rx0 + cell)))
    fy = max(abs(y - ry0), abs(y - (ry0 + cell)))
    return math.sqrt(gx * gx + gy * gy) - r, math.sqrt(fx * fx + fy * fy) - r


@njit(cache=True)
def _nearest_lists(obs, b_start, b_items, covered, lo_x, lo_y, cell, nx, ny, per_bucket, slack):
    """For every uncovered cell, the obstacles that can be nearest to some point of it.

    Exactly those whose least surface distance to the cell is at most the least,
    over all obstacles, of their greatest surface distance to it (with an allowance
    for rounding). Found by a ring search over buckets of obstacle centres: ring k
    around the cell's bucket holds only centres at least (k - 1) buckets away, so
    the search stops once that, less the largest radius, exceeds the bound found.
    """
    n = obs.shape[0]
    n_cells = nx * ny
    bw = cell * per_bucket
    bx = (nx + per_bucket - 1) // per_bucket
    by = (ny + per_bucket - 1) // per_bucket
    lo = min(lo_x, lo_y)
    r_max = 0.0
    for i in range(n):
        if obs[i, 2] > r_max:
            r_max = obs[i, 2]
    near_start = np.zeros(n_cells + 1, dtype=np.int64)
    out = np.empty(max(16, n), dtype=np.int64)
    n_out = 0
    cand = np.empty(n, dtype=np.int64)
    lows = np.empty(n, dtype=np.float64)
    tol = slack + 1e-9 * (abs(lo) + bw)  # rounding in the bucket of a centre
    for c in range(n_cells):
        near_start[c + 1] = n_out
        if covered[c]:
            continue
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
                            i = b_items[t]
                            least, most = _rect_span(
                                obs[i, 0], obs[i, 1], obs[i, 2], rx0, ry0, cell
                            )
                            if most < bound:
                                bound = most
                            cand[m] = i
                            lows[m] = least
                            m += 1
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
                    least, most = _rect_span(obs[i, 0], obs[i, 1], obs[i, 2], rx0, ry0, cell)
                    if most < bound:
                        bound = most
                    cand[m] = i
                    lows[m] = least
                    m += 1
                break
        lim = bound + _SLACK * (1.0 + abs(bound))
        begin = n_out
        for t in range(m):
            if lows[t] <= lim:
                if n_out == out.size:
                    bigger = np.empty(2 * out.size, dtype=np.int64)
                    bigger[:n_out] = out[:n_out]
                    out = bigger
                out[n_out] = cand[t]
                n_out += 1
        _sort_run(out, begin, n_out)
        near_start[c + 1] = n_out
    return near_start, out[:n_out].copy()


def cached_index(obstacles: np.ndarray, reach: float) -> GridIndex:
    """:func:`build_index`, kept for the scenes seen last: a scene's index is built once.

    Keyed on the obstacles' values (a digest, then a comparison of every value)
    and ``reach``; at most :data:`CACHE_ENTRIES` indexes within
    :data:`CACHE_BYTES`, the least recently used dropped first. Thread-safe. The
    arrays of a cached index are shared between calls: read them, do not write them.
    """
    obs = _writeable(obstacles)
    if obs.shape[0] == 0:
        return _PLAIN
    key = (obs.shape[0], float(reach), int(_digest(obs.reshape(-1).view(np.uint64))))
    with _LOCK:
        hit = _CACHE.get(key)
        if hit is not None and np.array_equal(hit[0], obs):
            _CACHE.move_to_end(key)
            return hit[1]
    grid = build_index(obs, reach)
    with _LOCK:
        global _CACHED_BYTES
        if key in _CACHE:  # built meanwhile by another thread, or a digest collision
            _CACHED_BYTES -= _CACHE[key][0].nbytes + _CACHE[key][1].nbytes
        _CACHE[key] = (obs.copy(), grid)
        _CACHE.move_to_end(key)
        _CACHED_BYTES += obs.nbytes + grid.nbytes
        while len(_CACHE) > 1 and (len(_CACHE) > CACHE_ENTRIES or _CACHED_BYTES > CACHE_BYTES):
            _, (o, g) = _CACHE.popitem(last=False)
            _CACHED_BYTES -= o.nbytes + g.nbytes
    return grid


def clear_cache() -> None:
    """Forget every cached index."""
    global _CACHED_BYTES
    with _LOCK:
        _CACHE.clear()
        _CACHED_BYTES = 0


@njit(cache=True)
def _digest(words):
    """A 64-bit FNV-1a digest of the obstacles' bit patterns (a cache key, not a proof)."""
    h = np.uint64(14695981039346656037)
    prime = np.uint64(1099511628211)
    for w in words:
        h = (h ^ w) * prime
    return h


def plain() -> GridIndex:
    """An empty index, and the placeholder the kernels ignore with ``use_index=False``."""
    z = np.zeros(2, np.int64)
    e = np.zeros(0, np.int64)
    return GridIndex(np.array([0.0, 0.0, 1.0, 1.0, 1.0]), z, e, np.zeros(0), z.copy(), e.copy())


_PLAIN = plain()
_CACHE: OrderedDict[tuple[int, float, int], tuple[np.ndarray, GridIndex]] = OrderedDict()
_CACHED_BYTES = 0
_LOCK = threading.Lock()
