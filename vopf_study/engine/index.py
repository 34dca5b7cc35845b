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

One path on a scene seen for the first time visits a few hundred of its cells:
:class:`LazyIndex` keeps only the grid and the obstacles bucketed by centre (one
pass over the obstacles), and the rollout fills a cell's lists when it first
enters it, by the same tests (:mod:`vopf_study.engine._cells`). :func:`scene_index`
(``simulate``'s) takes the lazy index for a scene's first call and the cached full
index from its second.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from dataclasses import dataclass

import numpy as np
from numba import njit

from vopf_study.engine import _cache
from vopf_study.engine._cells import (
    _SLACK,
    BUCKETS_PER_OBSTACLE,
    LAZY_META,
    bounds,
    bucket_of,
    covers,
    inner_reach,
    near_cell,
    reaches,
    small_and_large,
    sort_run,
    span,
)

_cache.configure()  # numba's cache outside the install tree, before the first njit below

GROW = 2.0  # the grid covers the obstacles' bounding box grown by GROW * reach
SUBDIVISIONS = 2  # cells per reach: smaller cells hug the disc of influence more tightly,
# at more list items to build (docs/performance.md: 2 against 4, the same cost per step)
MAX_CELLS = 1 << 20  # cap on the grid's size; cells grow instead ...
CELLS_PER_OBSTACLE = 64  # ... and beyond this many cells a disc (a sparse or spread-out
CELLS_FLOOR = 4096  # scene: the build stays linear in the obstacles), past this floor
CACHE_ENTRIES = 512  # scenes whose index cached_index keeps ...
CACHE_BYTES = 256 << 20  # ... within this many bytes of index arrays
SEEN_ENTRIES = 4096  # scenes scene_index remembers having seen (digests only)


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

    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """The six index arguments of :func:`vopf_study.engine.kernel.rollout`."""
        return self.meta, self.start, self.items, self.listed, self.near_start, self.near_items


def build_index(
    obstacles: np.ndarray, reach: float, *, subdivisions: int | None = None
) -> GridIndex:
    """The index of ``obstacles`` ((n, 3) array of x, y, radius [m]) for ``reach`` [m] > 0.

    Cells of side ``reach / subdivisions`` (default :data:`SUBDIVISIONS`), doubled
    while the grid would exceed :data:`MAX_CELLS`, or :data:`CELLS_PER_OBSTACLE` cells a
    disc past :data:`CELLS_FLOOR` (the lists of larger cells are longer, the same paths).
    """
    obs = _writeable(obstacles)
    if obs.shape[0] == 0:
        return plain()
    reach = float(reach)
    lo_x, lo_y, cell, nx, ny, slack, per_bucket, r_max = _grid(obs, reach, subdivisions)
    b_start, b_items = _buckets(obs, lo_x, lo_y, cell * per_bucket, nx, ny, per_bucket)
    start, items, covered = _cell_lists(obs, b_items, lo_x, lo_y, cell, nx, ny, reach, slack)
    near_start, near_items = _nearest_lists(
        obs, b_start, b_items, covered, lo_x, lo_y, cell, nx, ny, per_bucket, slack, r_max
    )
    meta = np.array([lo_x, lo_y, cell, float(nx), float(ny)])
    listed = _listed(obs, items)
    return GridIndex(meta, start, items, listed, near_start, near_items)


@dataclass(frozen=True, eq=False)
class LazyIndex:
    """The grid of :class:`GridIndex` without its lists: the obstacles bucketed by
    centre, from which the rollout fills a cell's lists on its first visit of the cell
    (:func:`vopf_study.engine._cells.fill_cell`, the build's own tests: the same lists,
    the same paths). Built in one pass over the obstacles and one over the buckets.

    ``meta`` holds :attr:`GridIndex.meta`'s five numbers, then the rounding allowance,
    the buckets' width [m], columns and rows, cells per bucket, the largest radius of
    the bucketed obstacles and the largest of all [m] (``vopf_study.engine._cells``:
    ``X0`` .. ``R_MAX``); bucket b holds ``items[start[b]:start[b + 1]]``, ascending;
    ``large`` the obstacles wider than a bucket, which every cell tests.
    """

    meta: np.ndarray  # (LAZY_META,) float64
    start: np.ndarray  # (bx * by + 1,) int64
    items: np.ndarray  # (n,) int64
    large: np.ndarray  # (L,) int64

    @property
    def nbytes(self) -> int:
        return sum(a.nbytes for a in (self.meta, self.start, self.items, self.large))

    def kernel_args(self) -> tuple[np.ndarray, ...]:
        """The six index arguments of :func:`vopf_study.engine.kernel.rollout`."""
        return self.meta, self.start, self.items, _NO_LISTED, self.large, _NO_ITEMS


def lazy_index(
    obstacles: np.ndarray, reach: float, *, subdivisions: int | None = None
) -> LazyIndex | GridIndex:
    """:func:`build_index`'s grid for ``obstacles`` and ``reach`` [m], its lists left for
    the rollout to fill as it goes (:class:`LazyIndex`; an empty index without obstacles)."""
    obs = _writeable(obstacles)
    if obs.shape[0] == 0:
        return plain()
    reach = float(reach)
    lo_x, lo_y, cell, nx, ny, slack, per_bucket, r_max = _grid(obs, reach, subdivisions)
    bw = cell * per_bucket
    b_start, b_items = _buckets(obs, lo_x, lo_y, bw, nx, ny, per_bucket)
    r_small, large = small_and_large(obs, bw)
    bx = (nx + per_bucket - 1) // per_bucket
    by = (ny + per_bucket - 1) // per_bucket
    meta = np.array([lo_x, lo_y, cell, float(nx), float(ny), slack, bw, float(bx), float(by),
                     float(per_bucket), r_small, r_max])  # fmt: skip
    assert meta.size == LAZY_META
    return LazyIndex(meta, b_start, b_items, large)


def _grid(
    obs: np.ndarray, reach: float, subdivisions: int | None
) -> tuple[float, float, float, int, int, float, int, float]:
    """The grid over ``obs`` for ``reach``: (x0, y0, cell, nx, ny, slack, per_bucket,
    r_max), as module docstring and :func:`build_index` say."""
    min_x, min_y, max_x, max_y, r_max = bounds(obs)
    lo_x = min_x - GROW * reach
    lo_y = min_y - GROW * reach
    hi_x = max_x + GROW * reach
    hi_y = max_y + GROW * reach
    cell = reach / (subdivisions or SUBDIVISIONS)
    most = min(MAX_CELLS, CELLS_PER_OBSTACLE * obs.shape[0] + CELLS_FLOOR)
    while True:
        nx = int(np.floor((hi_x - lo_x) / cell)) + 1
        ny = int(np.floor((hi_y - lo_y) / cell)) + 1
        if nx * ny <= most:
            break
        cell *= 2.0
    scale = max(1.0, abs(lo_x), abs(lo_y), abs(hi_x), abs(hi_y))
    slack = _SLACK * scale + _SLACK * reach
    per_bucket = max(1, round(reach / cell))  # buckets of centres about reach wide ...
    limit = BUCKETS_PER_OBSTACLE * obs.shape[0] + 64  # ... fewer where the grid is sparse
    while -(-nx // per_bucket) * -(-ny // per_bucket) > limit:
        per_bucket *= 2
    return lo_x, lo_y, cell, nx, ny, slack, per_bucket, r_max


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
def _buckets(obs, lo_x, lo_y, bw, nx, ny, per_bucket):
    """Obstacles by the bucket (``per_bucket`` cells a side, row-major) of their centre:
    bucket b holds ``b_items[b_start[b]:b_start[b + 1]]``, ascending. A counting sort."""
    n = obs.shape[0]
    bx = (nx + per_bucket - 1) // per_bucket
    by = (ny + per_bucket - 1) // per_bucket
    b_start = np.zeros(bx * by + 1, dtype=np.int64)
    b_of = np.empty(n, dtype=np.int64)
    inv = 1.0 / bw  # a product, not a division, per centre (fill_cell's bucket_of alike)
    for i in range(n):
        b_of[i] = bucket_of(obs[i, 1], lo_y, inv, by) * bx + bucket_of(obs[i, 0], lo_x, inv, bx)
    for i in range(n):
        b_start[b_of[i] + 1] += 1
    total = 0
    for b in range(bx * by):  # counts to starts, the running sum in a register
        total += b_start[b + 1]
        b_start[b + 1] = total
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

    Two passes over the obstacles' candidate cells (:func:`~vopf_study.engine._cells.span`,
    tested by :func:`~vopf_study.engine._cells.reaches`): count, then fill. The
    obstacles go in ``order`` (by bucket), so that consecutive ones fill nearby cells
    (memory stays local); each list is then put in ascending order.
    """
    n = obs.shape[0]
    n_cells = nx * ny
    start = np.zeros(n_cells + 1, dtype=np.int64)
    covered = np.zeros(n_cells, dtype=np.bool_)
    inner = inner_reach(reach)
    for rep in range(2):
        if rep == 1:
            total = 0
            for c in range(n_cells):  # counts to starts, the running sum in a register
                total += start[c + 1]
                start[c + 1] = total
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
            ix0, ix1 = span(x, lim, lo_x, cell, nx)
            iy0, iy1 = span(y, lim, lo_y, cell, ny)
            for cy in range(iy0, iy1 + 1):
                ry0 = lo_y + cy * cell
                for cx in range(ix0, ix1 + 1):
                    rx0 = lo_x + cx * cell
                    if not reaches(x, y, lim, rx0, ry0, cell):
                        continue
                    c = cy * nx + cx
                    if rep == 0:
                        start[c + 1] += 1
                    else:
                        items[fill[c]] = i
                        fill[c] += 1
                        if not covered[c]:
                            covered[c] = covers(x, y, r, rx0, ry0, cell, inner)
    for c in range(n_cells):
        sort_run(items, start[c], start[c + 1])
    return start, items, covered


@njit(cache=True)
def _nearest_lists(obs, b_start, b_items, covered, lo_x, lo_y, cell, nx, ny, per_bucket, slack,
                   r_max):  # fmt: skip
    """For every uncovered cell, the obstacles that can be nearest to some point of it
    (:func:`~vopf_study.engine._cells.near_cell`)."""
    n = obs.shape[0]
    n_cells = nx * ny
    near_start = np.zeros(n_cells + 1, dtype=np.int64)
    out = np.empty(max(16, 2 * n), dtype=np.int64)
    n_out = 0
    cand = np.empty(n, dtype=np.int64)
    lows = np.empty(n, dtype=np.float64)
    for c in range(n_cells):
        near_start[c + 1] = n_out
        if covered[c]:
            continue
        if out.size < n_out + n:  # room for every obstacle past n_out
            bigger = np.empty(2 * out.size, dtype=np.int64)
            bigger[:n_out] = out[:n_out]
            out = bigger
        n_out = near_cell(obs, b_start, b_items, c, lo_x, lo_y, cell, nx, ny, per_bucket, slack,
                          r_max, cand, lows, out, n_out)  # fmt: skip
        near_start[c + 1] = n_out
    return near_start, out[:n_out].copy()


def cached_index(obstacles: np.ndarray, reach: float) -> GridIndex:
    """:func:`build_index`, kept for the scenes seen last: a scene's index is built once.

    Keyed on the obstacles' values (a digest, then a comparison of every value)
    and ``reach``; at most :data:`CACHE_ENTRIES` indexes within
    :data:`CACHE_BYTES`, the least recently used dropped first. Thread-safe. The
    arrays of a cached index are shared between calls: read them, do not write them.
    """
    obs, key, hit = _lookup(obstacles, reach)
    return hit if hit is not None else _built(obs, key, reach)


def _lookup(
    obstacles: np.ndarray, reach: float
) -> tuple[np.ndarray, tuple[int, float, int], GridIndex | None]:
    """``(obs, key, hit)``: the obstacles as the kernels take them, their cache key, and
    their cached index (the empty one without obstacles; None if not cached)."""
    obs = _writeable(obstacles)
    if obs.shape[0] == 0:
        return obs, (0, float(reach), 0), _PLAIN
    key = _key(obs, reach)
    with _LOCK:
        return obs, key, _hit(key, obs)


def _built(obs: np.ndarray, key: tuple[int, float, int], reach: float) -> GridIndex:
    """:func:`build_index` of ``obs``, kept in the cache under ``key``."""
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


def scene_index(obstacles: np.ndarray, reach: float) -> GridIndex | LazyIndex:
    """The index of one rollout on ``obstacles`` for ``reach`` [m] (:func:`simulate`'s):
    the scene's cached full index if it has one (:func:`cached_index`); else, the first
    time the scene is seen, a :class:`LazyIndex`, which fills only the cells the robot
    visits; from the second time on, the full index, built once and cached.

    The same paths either way: a lazy index fills each cell's lists as the full build
    does. Which scenes were seen is kept for the last :data:`SEEN_ENTRIES`, by digest.
    """
    obs, key, hit = _lookup(obstacles, reach)
    if hit is not None:
        return hit
    with _LOCK:
        again = key in _SEEN
        _SEEN[key] = None
        _SEEN.move_to_end(key)
        while len(_SEEN) > SEEN_ENTRIES:
            _SEEN.popitem(last=False)
    return _built(obs, key, reach) if again else lazy_index(obs, reach)


def _key(obs: np.ndarray, reach: float) -> tuple[int, float, int]:
    return (obs.shape[0], float(reach), int(_digest(obs.reshape(-1).view(np.uint64))))


def _hit(key: tuple[int, float, int], obs: np.ndarray) -> GridIndex | None:
    """The cached index under ``key`` if its obstacles are ``obs`` (call under _LOCK)."""
    hit = _CACHE.get(key)
    if hit is None or not np.array_equal(hit[0], obs):
        return None
    _CACHE.move_to_end(key)
    return hit[1]


def clear_cache() -> None:
    """Forget every cached index, and which scenes :func:`scene_index` has seen."""
    global _CACHED_BYTES
    with _LOCK:
        _CACHE.clear()
        _SEEN.clear()
        _CACHED_BYTES = 0


@njit(cache=True)
def _digest(words):
    """A 64-bit digest of the obstacles' bit patterns (a cache key, not a proof): FNV-1a
    over four interleaved lanes (four independent multiplications in flight), folded."""
    prime = np.uint64(1099511628211)
    h0 = np.uint64(14695981039346656037)
    h1 = h0 ^ np.uint64(1)
    h2 = h0 ^ np.uint64(2)
    h3 = h0 ^ np.uint64(3)
    n = words.shape[0]
    t = 0
    while t + 4 <= n:
        h0 = (h0 ^ words[t]) * prime
        h1 = (h1 ^ words[t + 1]) * prime
        h2 = (h2 ^ words[t + 2]) * prime
        h3 = (h3 ^ words[t + 3]) * prime
        t += 4
    while t < n:
        h0 = (h0 ^ words[t]) * prime
        t += 1
    h = h0
    for lane in (h1, h2, h3):
        h = (h ^ lane) * prime
    return h


def plain() -> GridIndex:
    """An empty index, and the placeholder the kernels ignore with ``use_index=False``."""
    z = np.zeros(2, np.int64)
    e = np.zeros(0, np.int64)
    return GridIndex(np.array([0.0, 0.0, 1.0, 1.0, 1.0]), z, e, np.zeros(0), z.copy(), e.copy())


_PLAIN = plain()
_NO_LISTED = np.zeros(0)
_NO_ITEMS = np.zeros(0, np.int64)
_CACHE: OrderedDict[tuple[int, float, int], tuple[np.ndarray, GridIndex]] = OrderedDict()
_SEEN: OrderedDict[tuple[int, float, int], None] = OrderedDict()
_CACHED_BYTES = 0
_LOCK = threading.Lock()
