"""The widest path of a scene: the largest clearance any path from start to goal can keep.

For a robot disc of radius R among disc obstacles, the clearance of a position
p is ``min_i (|p - c_i| - r_i) - R`` [m]: the gap between the robot's surface
and the nearest obstacle's. The widest clearance of a scene is the largest c
such that some path from start to goal keeps a clearance of at least c at
every position: the bottleneck of the best path, what no planner can beat. A
planner's least clearance over its path, divided by it, says how much of the
room the world leaves that planner uses.

It is computed on a square grid of side ``resolution`` (at most 1 cm) over the
scene's bounding box (obstacles, start and goal) grown by :data:`PAD`, with
8-connected moves: cells are switched on in decreasing clearance and joined to
their switched-on neighbours (union-find) until the start's cell and the
goal's are joined; the clearance of the cell that joined them is the answer.
A grid path can differ from the best continuous one by at most half a cell's
diagonal, ``resolution / sqrt(2)``. Clearances above :data:`CAP` are counted as
:data:`CAP` (the distance field is only filled that far around each obstacle),
so an answer of :data:`CAP` means "at least :data:`CAP`".

Results are cached per scene, robot radius and resolution in the user's cache
folder (:func:`default_cache`: platformdirs' user cache folder for vopf, or
``VOPF_CACHE_DIR``), one small JSON file each.
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Iterable
from pathlib import Path

import numba
import numpy as np

from vopf_runtime._atomic import atomic_write_text
from vopf_study.engine._cache import user_cache
from vopf_study.scenes.format import Scene

RESOLUTION_DEFAULT = 0.01  # [m] grid cell side: the "at most 1 cm"
PAD = 2.0  # [m] how far around the scene the grid reaches (the field's distance of influence)
CAP = 1.0  # [m] clearances above this count as this (far above any bottleneck in BARN)
MAX_CELLS = 40_000_000  # a scene larger than this at the resolution asked for is refused
_VERSION = 1  # of the algorithm: bump to drop cached answers


@numba.njit(cache=True, parallel=True)
def _distance_field(obs, radius, x0, y0, h, nx, ny, cap):  # type: ignore[no-untyped-def]
    """Clearance of every cell centre [m], capped at ``cap``; row-major (ny, nx)."""
    field = np.full((ny, nx), cap, dtype=np.float64)
    for j in numba.prange(ny):  # rows are independent: one writer per row
        y = y0 + j * h
        for k in range(obs.shape[0]):
            cx, cy, r = obs[k, 0], obs[k, 1], obs[k, 2]
            reach = r + radius + cap
            dy = y - cy
            if abs(dy) > reach:
                continue
            i0 = max(0, int(math.floor((cx - reach - x0) / h)))
            i1 = min(nx - 1, int(math.ceil((cx + reach - x0) / h)))
            for i in range(i0, i1 + 1):
                dx = x0 + i * h - cx
                c = math.sqrt(dx * dx + dy * dy) - r - radius
                if c < field[j, i]:
                    field[j, i] = c
    return field


@numba.njit(cache=True)
def _find(parent, a):  # type: ignore[no-untyped-def]
    root = a
    while parent[root] != root:
        root = parent[root]
    while parent[a] != root:  # path compression
        nxt = parent[a]
        parent[a] = root
        a = nxt
    return root


@numba.njit(cache=True)
def _bottleneck(flat, order, nx, ny, s, g):  # type: ignore[no-untyped-def]
    """Clearance at which cells ``s`` and ``g`` join, switching cells on in ``order``."""
    n = flat.size
    parent = np.full(n, -1, dtype=np.int64)  # -1: off
    for k in range(n):
        c = order[k]
        parent[c] = c
        ci = c % nx
        cj = c // nx
        for dj in (-1, 0, 1):
            for di in (-1, 0, 1):
                if di == 0 and dj == 0:
                    continue
                i = ci + di
                j = cj + dj
                if i < 0 or j < 0 or i >= nx or j >= ny:
                    continue
                m = j * nx + i
                if parent[m] < 0:
                    continue
                a = _find(parent, c)
                b = _find(parent, m)
                if a != b:
                    parent[b] = a
        if parent[s] >= 0 and parent[g] >= 0 and _find(parent, s) == _find(parent, g):
            return flat[c]
    return -math.inf


def widest_clearance(
    scene: Scene, robot_radius: float, *, resolution: float = RESOLUTION_DEFAULT
) -> float:
    """The scene's widest clearance [m] for a robot of ``robot_radius`` [m] (module docstring).

    Negative when even the best path overlaps an obstacle (the start or goal is
    inside one, or every way is narrower than the robot).
    """
    if not (math.isfinite(robot_radius) and robot_radius >= 0.0):
        raise ValueError(
            f"widest_clearance(): `robot_radius` must be a finite number >= 0 [m]; "
            f"got {robot_radius!r}"
        )
    if not (math.isfinite(resolution) and 0.0 < resolution <= RESOLUTION_DEFAULT):
        raise ValueError(
            f"widest_clearance(): `resolution` must be a number in (0, {RESOLUTION_DEFAULT}] "
            f"[m]; got {resolution!r}"
        )
    obs = scene.obstacle_array()
    (sx, sy), (gx, gy) = scene.start, scene.goal
    xs = np.concatenate([obs[:, 0] - obs[:, 2], obs[:, 0] + obs[:, 2], [sx, gx]])
    ys = np.concatenate([obs[:, 1] - obs[:, 2], obs[:, 1] + obs[:, 2], [sy, gy]])
    x0, y0 = float(xs.min()) - PAD, float(ys.min()) - PAD
    nx = int(math.ceil((float(xs.max()) + PAD - x0) / resolution)) + 1
    ny = int(math.ceil((float(ys.max()) + PAD - y0) / resolution)) + 1
    if nx * ny > MAX_CELLS:
        raise ValueError(
            f"widest_clearance(): scene {scene.name!r} needs {nx * ny:,} grid cells at "
            f"{resolution} m; expected at most {MAX_CELLS:,} (a coarser resolution)"
        )
    field = _distance_field(obs, float(robot_radius), x0, y0, resolution, nx, ny, CAP)
    flat = field.ravel()
    order = np.argsort(-flat.astype(np.float32), kind="stable")  # float32: twice as fast

    def cell(px: float, py: float) -> int:
        i = min(nx - 1, max(0, round((px - x0) / resolution)))
        j = min(ny - 1, max(0, round((py - y0) / resolution)))
        return int(j * nx + i)

    return float(_bottleneck(flat, order, nx, ny, cell(sx, sy), cell(gx, gy)))


def default_cache() -> Path:
    """``widest`` in vopf's per-user cache folder (:func:`vopf_study.engine._cache.user_cache`)."""
    return user_cache() / "widest"


def _key(scene: Scene, robot_radius: float, resolution: float) -> str:
    text = json.dumps(
        [_VERSION, scene.start, scene.goal, scene.obstacles, robot_radius, resolution, PAD, CAP]
    )
    return hashlib.sha256(text.encode()).hexdigest()


def widest_clearances(
    scenes: Iterable[Scene],
    robot_radius: float,
    *,
    resolution: float = RESOLUTION_DEFAULT,
    cache: Path | None = None,
) -> np.ndarray:
    """:func:`widest_clearance` of every scene [m], answered from ``cache`` where it can be.

    ``scenes`` may be any iterable (a progress bar's, say).

    ``cache`` is a folder (made if missing) of one JSON file per answer; None:
    no cache. A damaged cache file is recomputed and rewritten.
    """
    out = []
    for scene in scenes:
        path = None if cache is None else cache / f"{_key(scene, robot_radius, resolution)}.json"
        value = None
        if path is not None:
            try:
                value = float(json.loads(path.read_text(encoding="utf-8"))["widest_clearance"])
            except (OSError, ValueError, KeyError, TypeError):
                value = None
        if value is None:
            value = widest_clearance(scene, robot_radius, resolution=resolution)
            if path is not None:
                try:
                    path.parent.mkdir(parents=True, exist_ok=True)
                    doc = {"scene": scene.name, "robot_radius": robot_radius,
                           "resolution": resolution, "widest_clearance": value}  # fmt: skip
                    atomic_write_text(path, json.dumps(doc) + "\n")
                except OSError:
                    pass  # a read-only cache: the answer stands, uncached
        out.append(value)
    return np.array(out, dtype=np.float64)
