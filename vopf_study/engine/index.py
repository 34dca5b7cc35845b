"""A uniform-grid spatial index of disc obstacles, built once per scene.

Only obstacles within ``reach`` = max(rho0, robot radius) of the robot act on it
or can collide with it. The index cuts the plane into square cells of side
``reach / SUBDIVISIONS`` over the obstacles' bounding box grown by ``reach``,
and stores for every cell the list of obstacles whose disc comes within
``reach`` of some point of the cell (tested against the cell's rectangle, with a
small allowance for rounding), in ascending obstacle order. A robot in a cell
visits that one list: no search over neighbouring cells, no duplicates, no
sorting at run time, and the original order, so that the sums of eq. 2 are
bit-for-bit those of the plain loop (obstacles left out would contribute
exactly zero). A robot outside the grid is farther than ``reach`` from every
obstacle; it is clamped to the nearest cell, whose list is then a superset of
the (empty) set it needs.

Where no obstacle lies within ``reach``, the robot's clearance (recorded for the
objectives) is still the exact nearest surface distance. For every cell where
that can happen, the index keeps a second list: the obstacles that can be the
nearest one for some point of the cell (those whose least distance to the cell
is at most the least, over all obstacles, of their greatest distance to it).
Cells where some listed obstacle is within ``reach`` of every point need none.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

SUBDIVISIONS = 4  # cells per reach: smaller cells hug the disc of influence more tightly
MAX_CELLS = 1 << 20  # cap on the grid's size; cells grow instead
_SLACK = 1e-9  # relative allowance for rounding in the cell tests


@dataclass(frozen=True, eq=False)
class GridIndex:
    """``meta`` = (x0, y0, cell, nx, ny) [m, m, m, -, -]; cell c's list is
    ``items[start[c]:start[c + 1]]``, ascending obstacle indices."""

    meta: np.ndarray  # (5,) float64
    start: np.ndarray  # (nx * ny + 1,) int64
    items: np.ndarray  # (M,) int64
    near_start: np.ndarray  # (nx * ny + 1,) int64: nearest-obstacle candidates, see below
    near_items: np.ndarray  # (L,) int64

    @property
    def n_cells(self) -> int:
        return int(self.meta[3] * self.meta[4])

    @property
    def mean_list_length(self) -> float:
        return float(self.items.size / max(1, self.n_cells))


def build_index(obstacles: np.ndarray, reach: float) -> GridIndex:
    """The index of ``obstacles`` ((n, 3) array of x, y, radius [m]) for ``reach`` [m] > 0."""
    obs = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
    n = obs.shape[0]
    if n == 0:
        return plain()
    x, y, r = obs[:, 0], obs[:, 1], obs[:, 2]
    lo_x = float(np.min(x - r)) - reach
    lo_y = float(np.min(y - r)) - reach
    hi_x = float(np.max(x + r)) + reach
    hi_y = float(np.max(y + r)) + reach
    cell = reach / SUBDIVISIONS
    while True:
        nx = int(np.floor((hi_x - lo_x) / cell)) + 1
        ny = int(np.floor((hi_y - lo_y) / cell)) + 1
        if nx * ny <= MAX_CELLS:
            break
        cell *= 2.0
    scale = max(1.0, abs(lo_x), abs(lo_y), abs(hi_x), abs(hi_y))
    slack = _SLACK * scale + _SLACK * reach
    limit = reach + r + slack  # a disc within reach of a cell comes this close to its rectangle
    # the cells each obstacle may reach: its bounding box grown by `limit`
    ix0 = np.clip(np.floor((x - limit - lo_x) / cell).astype(np.int64), 0, nx - 1)
    ix1 = np.clip(np.floor((x + limit - lo_x) / cell).astype(np.int64), 0, nx - 1)
    iy0 = np.clip(np.floor((y - limit - lo_y) / cell).astype(np.int64), 0, ny - 1)
    iy1 = np.clip(np.floor((y + limit - lo_y) / cell).astype(np.int64), 0, ny - 1)
    span_x = ix1 - ix0 + 1
    span_y = iy1 - iy0 + 1
    counts = span_x * span_y
    owner = np.repeat(np.arange(n, dtype=np.int64), counts)
    local = np.arange(int(counts.sum()), dtype=np.int64) - np.repeat(
        np.cumsum(counts) - counts, counts
    )
    cx = ix0[owner] + local % span_x[owner]
    cy = iy0[owner] + local // span_x[owner]
    # distance from each obstacle's centre to its candidate cell's rectangle
    rx0 = lo_x + cx * cell
    ry0 = lo_y + cy * cell
    gap_x = np.maximum(np.maximum(rx0 - x[owner], x[owner] - (rx0 + cell)), 0.0)
    gap_y = np.maximum(np.maximum(ry0 - y[owner], y[owner] - (ry0 + cell)), 0.0)
    keep = gap_x * gap_x + gap_y * gap_y <= limit[owner] ** 2
    owner, cid = owner[keep], (cy * nx + cx)[keep]
    order = np.lexsort((owner, cid))  # by cell, then ascending obstacle index
    owner, cid = owner[order], cid[order]
    start = np.zeros(nx * ny + 1, dtype=np.int64)
    np.add.at(start, cid + 1, 1)
    np.cumsum(start, out=start)
    meta = np.array([lo_x, lo_y, cell, float(nx), float(ny)])
    near_start, near_items = _nearest_lists(obs, start, owner, lo_x, lo_y, cell, nx, ny, reach)
    return GridIndex(meta, start, np.ascontiguousarray(owner), near_start, near_items)


def _rect_distances(x, y, rx0, ry0, cell):
    """Least and greatest distance from points (x, y) to the cell rectangles at (rx0, ry0)."""
    gx = np.maximum(np.maximum(rx0 - x, x - (rx0 + cell)), 0.0)
    gy = np.maximum(np.maximum(ry0 - y, y - (ry0 + cell)), 0.0)
    fx = np.maximum(np.abs(x - rx0), np.abs(x - (rx0 + cell)))
    fy = np.maximum(np.abs(y - ry0), np.abs(y - (ry0 + cell)))
    return np.hypot(gx, gy), np.hypot(fx, fy)


def _nearest_lists(obs, start, items, lo_x, lo_y, cell, nx, ny, reach):
    n_cells = nx * ny
    x, y, r = obs[:, 0], obs[:, 1], obs[:, 2]
    cid = np.repeat(np.arange(n_cells), np.diff(start))
    rx0 = lo_x + (cid % nx) * cell
    ry0 = lo_y + (cid // nx) * cell
    _, far = _rect_distances(x[items], y[items], rx0, ry0, cell)
    covered = np.zeros(n_cells, dtype=bool)
    covered[cid[far - r[items] <= reach * (1.0 - _SLACK)]] = True
    lists = []
    counts = np.zeros(n_cells, dtype=np.int64)
    for c in np.flatnonzero(~covered):
        cx0 = lo_x + (c % nx) * cell
        cy0 = lo_y + (c // nx) * cell
        least, most = _rect_distances(x, y, cx0, cy0, cell)
        bound = np.min(most - r)
        pick = np.flatnonzero(least - r <= bound + _SLACK * (1.0 + abs(bound)))
        lists.append(pick)
        counts[c] = pick.size
    near_start = np.zeros(n_cells + 1, dtype=np.int64)
    np.cumsum(counts, out=near_start[1:])
    near_items = np.concatenate(lists) if lists else np.zeros(0, np.int64)
    return near_start, np.ascontiguousarray(near_items.astype(np.int64))


def plain() -> GridIndex:
    """An empty index, and the placeholder the kernels ignore with ``use_index=False``."""
    z = np.zeros(2, np.int64)
    e = np.zeros(0, np.int64)
    return GridIndex(np.array([0.0, 0.0, 1.0, 1.0, 1.0]), z, e, z.copy(), e.copy())
