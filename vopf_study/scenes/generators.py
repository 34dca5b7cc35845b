"""Seeded procedural scenes in the ``vopf-scenes/1`` format (issue 5, item 3).

Five families, each a function ``family(n, ..., seed=0) -> list[Scene]``:

* :func:`disc_field` - random non-overlapping discs covering a given fraction
  of a rectangular field between the start and the goal;
* :func:`u_trap` - a U of overlapping small discs, closed toward the goal and
  open away from it, with the robot inside facing the goal;
* :func:`narrow_gap` - a wall of discs across the way with one gap of a given
  clear width;
* :func:`gnron` - the goal next to an obstacle (Goals Non-Reachable with
  Obstacles Nearby);
* :func:`corridor` - a sealed corridor with turns, its walls made of discs.

Guarantees, checked for every scene (a candidate that fails is drawn again
from the scene's own random stream):

* **clearance** - start and goal lie outside every disc with surface distance
  >= ``robot_diameter / 2 + clearance`` [m];
* **a path exists** for a disc robot of diameter ``robot_diameter`` inside the
  scene's planner box (``meta["planner_bounds"]``): 8-connected A* on an
  occupancy grid of ``resolution`` [m] whose discs are inflated by the robot
  radius plus half a cell diagonal (so that the segment between two free
  neighbouring cell centres is free in the continuous plane), then shortened by
  line of sight (string pulling) against the exact inflated discs; every
  segment of the final polyline is checked exactly;
* ``reference_path_length`` is the length of that polyline [m]: a feasible
  path for the stated diameter, so an upper bound of the shortest one (within
  a few per cent of it; a smooth or smaller robot can be shorter: ratio < 1).

Randomness: scene ``i`` of seed ``S`` is drawn from
``numpy.random.default_rng(numpy.random.SeedSequence(S, spawn_key=(i,)))``, so
it depends on ``(S, i)`` alone; ``meta`` records the generator, its
parameters, ``seed``, ``index`` and the values drawn for the scene.
"""

from __future__ import annotations

import heapq
import itertools
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from vopf_runtime import _checks
from vopf_study.scenes.format import Scene

ROBOT_DIAMETER_DEFAULT = 0.8  # [m] largest robot of the default tables (0.3 to 0.8 m)
CLEARANCE_DEFAULT = 0.1  # [m] spare distance around that robot at start and goal
RESOLUTION_DEFAULT = 0.05  # [m] planner grid cell
MAX_ATTEMPTS = 200  # candidates drawn per scene before giving up
WALL_RADIUS = 0.1  # [m] radius of the discs that make walls
WALL_SPACING = 0.15  # [m] centre spacing of wall discs: they overlap, no gap at all
CORRIDOR_BEYOND = 1.0  # [m] how far a corridor's walls run on past the goal
_DECIMALS = 4  # coordinates rounded to 0.1 mm before any check

REFERENCE_METHOD = (
    "8-connected A* on a {res:g} m occupancy grid, discs inflated by the robot radius "
    "{rad:g} m plus half a cell diagonal, shortened by line of sight against the exact "
    "inflated discs; a feasible path for a {dia:g} m robot, an upper bound of the shortest"
)


class GenerationError(ValueError):
    """No scene meeting the guarantees was found in :data:`MAX_ATTEMPTS` draws."""


# --- geometry and the grid planner -------------------------------------------


def surface_distance(point: tuple[float, float], obstacles: np.ndarray) -> float:
    """Smallest distance from ``point`` to a disc surface [m] (inf without discs)."""
    if obstacles.shape[0] == 0:
        return math.inf
    d = np.hypot(obstacles[:, 0] - point[0], obstacles[:, 1] - point[1]) - obstacles[:, 2]
    return float(d.min())


def _segment_clear(a: np.ndarray, b: np.ndarray, obstacles: np.ndarray, inflate: float) -> bool:
    """True if every point of segment a-b is at least ``inflate`` from every disc surface."""
    if obstacles.shape[0] == 0:
        return True
    c = obstacles[:, :2]
    ab = b - a
    L2 = float(ab @ ab)
    if L2 == 0.0:
        t = np.zeros(c.shape[0])
    else:
        t = np.clip(((c - a) @ ab) / L2, 0.0, 1.0)
    p = a + t[:, None] * ab
    d = np.hypot(p[:, 0] - c[:, 0], p[:, 1] - c[:, 1]) - obstacles[:, 2]
    return bool(np.all(d >= inflate))


def occupancy(
    obstacles: np.ndarray, bounds: tuple[float, float, float, float], resolution: float,
    inflate: float,
) -> tuple[np.ndarray, float, float]:  # fmt: skip
    """Boolean grid (ny, nx), True where a cell centre is within ``inflate`` of a disc.

    Cell ``(j, i)`` has its centre at ``(x0 + i * res, y0 + j * res)``; returns
    ``(grid, x0, y0)``.
    """
    xmin, ymin, xmax, ymax = bounds
    nx = math.floor((xmax - xmin) / resolution) + 1
    ny = math.floor((ymax - ymin) / resolution) + 1
    x0 = xmin + 0.5 * ((xmax - xmin) - (nx - 1) * resolution)
    y0 = ymin + 0.5 * ((ymax - ymin) - (ny - 1) * resolution)
    grid = np.zeros((ny, nx), dtype=bool)
    xs = x0 + resolution * np.arange(nx)
    ys = y0 + resolution * np.arange(ny)
    for ox, oy, r in obstacles:
        reach = r + inflate
        i0 = max(0, math.floor((ox - reach - x0) / resolution))
        i1 = min(nx - 1, math.ceil((ox + reach - x0) / resolution))
        j0 = max(0, math.floor((oy - reach - y0) / resolution))
        j1 = min(ny - 1, math.ceil((oy + reach - y0) / resolution))
        if i0 > i1 or j0 > j1:
            continue
        dx = xs[i0 : i1 + 1] - ox
        dy = ys[j0 : j1 + 1] - oy
        grid[j0 : j1 + 1, i0 : i1 + 1] |= (dy[:, None] ** 2 + dx[None, :] ** 2) < reach * reach
    return grid, x0, y0


def _astar(grid: np.ndarray, s: tuple[int, int], g: tuple[int, int]) -> list[tuple[int, int]]:
    """8-connected A* with octile costs over free cells; [] if none. Cells are (j, i)."""
    ny, nx = grid.shape
    blocked = grid.ravel()
    start = s[0] * nx + s[1]
    goal = g[0] * nx + g[1]
    gj, gi = g
    sq2 = math.sqrt(2.0)
    moves = [(-1, -1, sq2), (-1, 0, 1.0), (-1, 1, sq2), (0, -1, 1.0),
             (0, 1, 1.0), (1, -1, sq2), (1, 0, 1.0), (1, 1, sq2)]  # fmt: skip
    cost = {start: 0.0}
    parent = {start: -1}
    closed = np.zeros(ny * nx, dtype=bool)
    heap = [(0.0, 0.0, start)]
    while heap:
        _, c, u = heapq.heappop(heap)
        if closed[u]:
            continue
        if u == goal:
            out = []
            while u != -1:
                out.append(divmod(u, nx))
                u = parent[u]
            return out[::-1]
        closed[u] = True
        uj, ui = divmod(u, nx)
        for dj, di, w in moves:
            vj = uj + dj
            vi = ui + di
            if vj < 0 or vj >= ny or vi < 0 or vi >= nx:
                continue
            v = vj * nx + vi
            if blocked[v] or closed[v]:
                continue
            if dj and di and (blocked[uj * nx + vi] or blocked[vj * nx + ui]):
                continue  # no corner cutting
            nc = c + w
            if nc < cost.get(v, math.inf):
                cost[v] = nc
                parent[v] = u
                ax = abs(gi - vi)
                ay = abs(gj - vj)
                h = max(ax, ay) + (sq2 - 1.0) * min(ax, ay)
                heapq.heappush(heap, (nc + h, nc, v))
    return []


@dataclass(frozen=True)
class PlannedPath:
    """A polyline (n, 2) [m] free for the inflated discs, and its length [m]."""

    points: np.ndarray
    length: float


def plan_path(
    start: tuple[float, float],
    goal: tuple[float, float],
    obstacles: np.ndarray,
    bounds: tuple[float, float, float, float],
    *,
    robot_radius: float,
    resolution: float = RESOLUTION_DEFAULT,
) -> PlannedPath | None:
    """A collision-free polyline for a disc robot of ``robot_radius`` [m] in ``bounds``.

    ``None`` when the grid planner finds none. The returned polyline is checked
    exactly: every segment keeps at least ``robot_radius`` from every disc.
    """
    obstacles = np.asarray(obstacles, dtype=np.float64).reshape(-1, 3)
    inflate = robot_radius + resolution * math.sqrt(0.5)
    grid, x0, y0 = occupancy(obstacles, bounds, resolution, inflate)
    ny, nx = grid.shape

    def cell(p: tuple[float, float]) -> tuple[int, int]:
        i = min(nx - 1, max(0, round((p[0] - x0) / resolution)))
        j = min(ny - 1, max(0, round((p[1] - y0) / resolution)))
        return int(j), int(i)

    s, g = cell(start), cell(goal)
    if grid[s] or grid[g]:
        return None
    cells = _astar(grid, s, g)
    if not cells:
        return None
    pts = np.array([(x0 + i * resolution, y0 + j * resolution) for j, i in cells])
    pts = np.vstack([np.asarray(start), pts, np.asarray(goal)])
    # string pulling: from each kept point, jump to the farthest point in sight
    kept = [0]
    k = 0
    last = len(pts) - 1
    while k < last:
        j = k + 1
        for m in range(last, k + 1, -1):
            if _segment_clear(pts[k], pts[m], obstacles, robot_radius):
                j = m
                break
        kept.append(j)
        k = j
    poly = pts[kept]
    for a, b in itertools.pairwise(poly):
        if not _segment_clear(a, b, obstacles, robot_radius):
            return None  # only the start/goal stubs can fail; the scene is redrawn
    length = float(np.hypot(*np.diff(poly, axis=0).T).sum())
    return PlannedPath(poly, length)


def _padded_bounds(
    start: tuple[float, float], goal: tuple[float, float], obstacles: np.ndarray, pad: float
) -> tuple[float, float, float, float]:
    xs = [start[0], goal[0]]
    ys = [start[1], goal[1]]
    if obstacles.shape[0]:
        xs += [float((obstacles[:, 0] - obstacles[:, 2]).min()),
               float((obstacles[:, 0] + obstacles[:, 2]).max())]  # fmt: skip
        ys += [float((obstacles[:, 1] - obstacles[:, 2]).min()),
               float((obstacles[:, 1] + obstacles[:, 2]).max())]  # fmt: skip
    return (min(xs) - pad, min(ys) - pad, max(xs) + pad, max(ys) + pad)


def _wall(ax: float, ay: float, bx: float, by: float) -> list[tuple[float, float, float]]:
    """Overlapping discs of :data:`WALL_RADIUS` from (ax, ay) to (bx, by), both ends included."""
    length = math.hypot(bx - ax, by - ay)
    k = max(1, math.ceil(length / WALL_SPACING))
    return [(ax + (bx - ax) * t / k, ay + (by - ay) * t / k, WALL_RADIUS) for t in range(k + 1)]


def _rotate(points: np.ndarray, angle: float, about: tuple[float, float]) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    p = np.asarray(points, dtype=np.float64).reshape(-1, 2) - about
    return np.column_stack([c * p[:, 0] - s * p[:, 1], s * p[:, 0] + c * p[:, 1]]) + about


# --- the common driver ----------------------------------------------------------


@dataclass(frozen=True)
class _Candidate:
    start: tuple[float, float]
    goal: tuple[float, float]
    obstacles: np.ndarray
    bounds: tuple[float, float, float, float] | None  # None: padded bounding box
    drawn: dict[str, Any]


def _round(x: float) -> float:
    return float(round(float(x), _DECIMALS))


def _generate(
    kind: str,
    n: int,
    seed: int,
    params: dict[str, Any],
    draw: Callable[[np.random.Generator], _Candidate | None],
    *,
    robot_diameter: float,
    clearance: float,
    resolution: float,
) -> list[Scene]:
    radius = 0.5 * robot_diameter
    need = radius + clearance
    scenes = []
    for index in range(n):
        rng = np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))
        for attempt in range(1, MAX_ATTEMPTS + 1):
            cand = draw(rng)
            if cand is None:
                continue
            obs = np.round(np.asarray(cand.obstacles, dtype=np.float64).reshape(-1, 3), _DECIMALS)
            start = (_round(cand.start[0]), _round(cand.start[1]))
            goal = (_round(cand.goal[0]), _round(cand.goal[1]))
            if surface_distance(start, obs) < need or surface_distance(goal, obs) < need:
                continue
            bounds = cand.bounds or _padded_bounds(start, goal, obs, 1.0 + robot_diameter)
            bounds = tuple(_round(b) for b in bounds)
            path = plan_path(start, goal, obs, bounds, robot_radius=radius, resolution=resolution)
            if path is None:
                continue
            meta = {
                "generator": kind,
                "seed": seed,
                "index": index,
                "attempt": attempt,
                "params": dict(params),
                "robot_diameter": robot_diameter,
                "clearance": clearance,
                "resolution": resolution,
                "planner_bounds": list(bounds),
                **{k: (_round(v) if isinstance(v, float) else v) for k, v in cand.drawn.items()},
            }
            scenes.append(
                Scene(
                    name=f"{kind}-s{seed}-{index:03d}",
                    start=start,
                    goal=goal,
                    obstacles=tuple(tuple(row) for row in obs.tolist()),
                    reference_path_length=round(path.length, _DECIMALS),
                    meta=meta,
                )
            )
            break
        else:
            raise GenerationError(
                f"{kind}: no scene with start/goal clearance {need:g} m and a path for a "
                f"{robot_diameter:g} m robot in {MAX_ATTEMPTS} draws (seed {seed}, scene "
                f"{index}); parameters {params}: relax them or lower the robot diameter"
            )
    return scenes


def _common_checks(
    where: str, n: Any, seed: Any, robot_diameter: Any, clearance: Any, resolution: Any
) -> tuple[int, int, float, float, float]:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"{where}: `n` must be an integer >= 1; got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ValueError(f"{where}: `seed` must be an integer >= 0; got {seed!r}")
    d = _checks.positive(where, "robot_diameter", robot_diameter)
    c = _checks.non_negative(where, "clearance", clearance)
    res = _checks.positive(where, "resolution", resolution)
    if res > 0.25 * d:
        raise ValueError(
            f"{where}: `resolution` must be <= `robot_diameter` / 4 = {0.25 * d:g} m; got {res!r}"
        )
    return int(n), int(seed), d, c, res


def _in_range(where: str, name: str, value: Any, lo: float, hi: float, *, open_lo: bool = False):
    x = _checks.finite(where, name, value)
    ok = (x > lo if open_lo else x >= lo) and x <= hi
    if not ok:
        lb = "(" if open_lo else "["
        raise ValueError(f"{where}: `{name}` must be in {lb}{lo:g}, {hi:g}]; got {x!r}")
    return x


def _int_range(where: str, name: str, value: Any, lo: int, hi: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not lo <= value <= hi:
        raise ValueError(f"{where}: `{name}` must be an integer in [{lo}, {hi}]; got {value!r}")
    return int(value)


# --- the families ----------------------------------------------------------------


def disc_field(
    n: int,
    density: float = 0.1,
    *,
    length: float = 10.0,
    width: float = 5.0,
    radius_min: float = 0.1,
    radius_max: float = 0.3,
    min_gap: float = 0.0,
    block_straight_line: bool = True,
    seed: int = 0,
    robot_diameter: float = ROBOT_DIAMETER_DEFAULT,
    clearance: float = CLEARANCE_DEFAULT,
    resolution: float = RESOLUTION_DEFAULT,
) -> list[Scene]:
    """Random disc fields covering ``density`` of a ``width`` x (``length`` - 4) m field.

    Start (0, 0), goal (0, ``length``); the field spans x in [-width/2, width/2]
    and y in [2, length - 2] [m]. Discs have radii uniform in
    [``radius_min``, ``radius_max``] and keep a surface gap of at least
    ``min_gap`` [m] between them; they do not overlap, so the covered
    fraction is their area sum over the field's area (the last disc may
    overshoot ``density`` by one disc). The planner box is the field's strip
    (|x| <= width/2): the path found may not leave the field by its sides
    (though it may use a free margin inside them).
    With ``block_straight_line`` the straight start-goal segment passes within
    ``robot_diameter / 2`` of some disc, so going straight is a collision.
    """
    where = "disc_field()"
    n, seed, dia, clr, res = _common_checks(where, n, seed, robot_diameter, clearance, resolution)
    density = _in_range(where, "density", density, 0.0, 0.4, open_lo=True)
    length = _in_range(where, "length", length, 5.0, 100.0)
    width = _in_range(where, "width", width, 2.0 * dia, 100.0)
    rmin = _in_range(where, "radius_min", radius_min, 0.0, 2.0, open_lo=True)
    rmax = _in_range(where, "radius_max", radius_max, rmin, 2.0)
    gap = _in_range(where, "min_gap", min_gap, 0.0, 10.0)
    params = {"density": density, "length": length, "width": width, "radius_min": rmin,
              "radius_max": rmax, "min_gap": gap,
              "block_straight_line": bool(block_straight_line)}  # fmt: skip
    start, goal = (0.0, 0.0), (0.0, length)
    y_lo, y_hi = 2.0, length - 2.0
    target = density * width * (y_hi - y_lo)
    half_d = 0.5 * dia

    def draw(rng: np.random.Generator) -> _Candidate | None:
        discs: list[tuple[float, float, float]] = []
        area = 0.0
        misses = 0
        while area < target:
            r = float(rng.uniform(rmin, rmax))
            x = float(rng.uniform(-0.5 * width + r, 0.5 * width - r))
            y = float(rng.uniform(y_lo + r, y_hi - r))
            if discs:
                a = np.array(discs)
                if np.any(np.hypot(a[:, 0] - x, a[:, 1] - y) < a[:, 2] + r + gap):
                    misses += 1
                    if misses > 2000:  # the field is full: draw again
                        return None
                    continue
            discs.append((x, y, r))
            area += math.pi * r * r
        obs = np.array(discs)
        if block_straight_line and _segment_clear(np.array(start), np.array(goal), obs, half_d):
            return None
        bounds = (-0.5 * width, -1.0, 0.5 * width, length + 1.0)
        return _Candidate(start, goal, obs, bounds, {"covered": area / (width * (y_hi - y_lo))})

    return _generate("disc-field", n, seed, params, draw,
                     robot_diameter=dia, clearance=clr, resolution=res)  # fmt: skip


def u_trap(
    n: int,
    *,
    width: tuple[float, float] = (1.6, 3.0),
    depth: tuple[float, float] = (1.0, 2.5),
    front: tuple[float, float] = (0.8, 1.5),
    goal_distance: tuple[float, float] = (3.0, 6.0),
    arms: bool = True,
    rotate: bool = True,
    seed: int = 0,
    robot_diameter: float = ROBOT_DIAMETER_DEFAULT,
    clearance: float = CLEARANCE_DEFAULT,
    resolution: float = RESOLUTION_DEFAULT,
) -> list[Scene]:
    """U-shaped traps of overlapping wall discs, closed toward the goal.

    In the trap's own frame the robot starts at (0, 0) facing +y; the U's base
    is a wall at y = ``front`` spanning its inner ``width``, and its two arms
    run back from the base by ``front`` + ``depth`` (so they reach ``depth``
    behind the robot); the mouth opens to -y, away from the goal, which lies
    ``goal_distance`` beyond the base's outer surface. Each range is sampled
    uniformly per scene; ``arms=False`` leaves the base alone, a flat wall.
    With ``rotate`` the whole scene turns by a uniform angle about the start
    (``meta["angle"]``, radians). Wall discs overlap: no gap at all. The
    planner box is the bounding box padded by 1 m + the diameter, so the path
    found leaves by the mouth and goes round.
    """
    where = "u_trap()"
    n, seed, dia, clr, res = _common_checks(where, n, seed, robot_diameter, clearance, resolution)
    ranges = {}
    for name, value, lo, hi in (("width", width, 2 * dia, 20.0), ("depth", depth, 0.0, 20.0),
                                ("front", front, 0.5 * dia, 20.0),
                                ("goal_distance", goal_distance, 0.5, 50.0)):  # fmt: skip
        ranges[name] = _range_pair(where, name, value, lo, hi)
    params = {**{k: list(v) for k, v in ranges.items()}, "arms": bool(arms),
              "rotate": bool(rotate)}  # fmt: skip

    def draw(rng: np.random.Generator) -> _Candidate | None:
        w = float(rng.uniform(*ranges["width"]))
        d = float(rng.uniform(*ranges["depth"]))
        f = float(rng.uniform(*ranges["front"]))
        gd = float(rng.uniform(*ranges["goal_distance"]))
        angle = float(rng.uniform(0.0, 2.0 * math.pi)) if rotate else 0.0
        xw = 0.5 * w + WALL_RADIUS  # wall centre line: inner surface at +-w/2
        yb = f + WALL_RADIUS
        discs = _wall(-xw, yb, xw, yb)
        if arms:
            discs += _wall(-xw, yb - WALL_SPACING, -xw, -d)
            discs += _wall(xw, yb - WALL_SPACING, xw, -d)
        obs = np.array(discs)
        obs[:, :2] = _rotate(obs[:, :2], angle, (0.0, 0.0))
        goal = tuple(_rotate(np.array([0.0, yb + WALL_RADIUS + gd]), angle, (0.0, 0.0))[0])
        drawn = {"width": w, "depth": d, "front": f, "goal_distance": gd, "angle": angle}
        return _Candidate((0.0, 0.0), goal, obs, None, drawn)

    return _generate("u-trap", n, seed, params, draw,
                     robot_diameter=dia, clearance=clr, resolution=res)  # fmt: skip


def narrow_gap(
    n: int,
    width: float = 1.0,
    *,
    length: float = 8.0,
    half_span: float = 4.0,
    offset: float = 1.0,
    seed: int = 0,
    robot_diameter: float = ROBOT_DIAMETER_DEFAULT,
    clearance: float = CLEARANCE_DEFAULT,
    resolution: float = RESOLUTION_DEFAULT,
) -> list[Scene]:
    """A wall of discs across the way at mid-distance, with one gap of clear ``width`` [m].

    Start (0, 0), goal (0, ``length``); the wall lies along y = length / 2
    from x = -``half_span`` to ``half_span``; the gap's centre is uniform in
    [-``offset``, ``offset``]; ``width`` is the surface-to-surface distance
    between the two discs that flank the gap, and must be at least the robot
    diameter + (1 + sqrt 2) grid cells: the planner inflates by half a cell
    diagonal more than the radius, and a free column must fit. The planner box is the wall's strip
    (|x| <= half_span), so the path found goes through the gap.
    """
    where = "narrow_gap()"
    n, seed, dia, clr, res = _common_checks(where, n, seed, robot_diameter, clearance, resolution)
    width = _checks.positive(where, "width", width)
    need = dia + (1.0 + math.sqrt(2.0)) * res  # a free grid column fits in the gap
    if width < need:
        raise ValueError(
            f"{where}: `width` must be >= `robot_diameter` + (1 + sqrt 2) * `resolution` = "
            f"{need:.4g} m (the gap must pass a {dia:g} m robot on the grid); got {width!r}"
        )
    length = _in_range(where, "length", length, 2.0 * (dia + clr + WALL_RADIUS) + 0.1, 100.0)
    offset = _in_range(where, "offset", offset, 0.0, 50.0)
    half_span = _in_range(where, "half_span", half_span, offset + 0.5 * width + 0.5, 100.0)
    params = {"width": width, "length": length, "half_span": half_span, "offset": offset}
    yw = 0.5 * length

    def draw(rng: np.random.Generator) -> _Candidate | None:
        c = float(rng.uniform(-offset, offset)) if offset > 0 else 0.0
        left = c - 0.5 * width - WALL_RADIUS  # centre of the disc flanking the gap
        right = c + 0.5 * width + WALL_RADIUS
        discs = _wall(left, yw, -half_span, yw) + _wall(right, yw, half_span, yw)
        bounds = (-half_span, -1.0, half_span, length + 1.0)
        return _Candidate((0.0, 0.0), (0.0, length), np.array(discs), bounds, {"gap_centre": c})

    return _generate("narrow-gap", n, seed, params, draw,
                     robot_diameter=dia, clearance=clr, resolution=res)  # fmt: skip


def gnron(
    n: int,
    *,
    obstacle_radius: tuple[float, float] = (0.2, 0.6),
    goal_gap: tuple[float, float] | None = None,
    spread: float = 90.0,
    goal_distance: tuple[float, float] = (4.0, 8.0),
    seed: int = 0,
    robot_diameter: float = ROBOT_DIAMETER_DEFAULT,
    clearance: float = CLEARANCE_DEFAULT,
    resolution: float = RESOLUTION_DEFAULT,
) -> list[Scene]:
    """The goal next to an obstacle: GNRON (Goals Non-Reachable with Obstacles Nearby).

    Start (0, 0), goal (0, L) with L uniform in ``goal_distance``; one disc of
    radius uniform in ``obstacle_radius`` whose surface lies ``goal_gap`` from
    the goal (uniform; default from robot_diameter/2 + clearance to that + 0.4 m,
    well inside the 2 m influence distance), at a bearing from the goal within
    +-``spread`` degrees of the direction back to the start: the obstacle sits
    on the robot's side of the goal. The goal's clearance is the gap itself.
    """
    where = "gnron()"
    n, seed, dia, clr, res = _common_checks(where, n, seed, robot_diameter, clearance, resolution)
    rr = _range_pair(where, "obstacle_radius", obstacle_radius, 0.01, 10.0)
    need = 0.5 * dia + clr
    gg = _range_pair(where, "goal_gap", goal_gap or (need, need + 0.4), need, 10.0)
    spread = _in_range(where, "spread", spread, 0.0, 180.0)
    gd = _range_pair(where, "goal_distance", goal_distance, 2.0 * (dia + clr) + 2 * rr[1], 100.0)
    params = {"obstacle_radius": list(rr), "goal_gap": list(gg), "spread": spread,
              "goal_distance": list(gd)}  # fmt: skip

    def draw(rng: np.random.Generator) -> _Candidate | None:
        L = float(rng.uniform(*gd))
        r = float(rng.uniform(*rr))
        gap = float(rng.uniform(*gg))
        bearing = float(rng.uniform(-spread, spread))
        a = math.radians(-90.0 + bearing)  # -90 deg: from the goal back toward the start
        cx = (r + gap) * math.cos(a)
        cy = L + (r + gap) * math.sin(a)
        drawn = {"goal_distance": L, "obstacle_radius": r, "goal_gap": gap, "bearing": bearing}
        return _Candidate((0.0, 0.0), (0.0, L), np.array([[cx, cy, r]]), None, drawn)

    return _generate("gnron", n, seed, params, draw,
                     robot_diameter=dia, clearance=clr, resolution=res)  # fmt: skip


def corridor(
    n: int,
    turns: int = 2,
    *,
    width: float = 1.5,
    segment: tuple[float, float] | None = None,
    turn_angle: tuple[float, float] = (45.0, 90.0),
    seed: int = 0,
    robot_diameter: float = ROBOT_DIAMETER_DEFAULT,
    clearance: float = CLEARANCE_DEFAULT,
    resolution: float = RESOLUTION_DEFAULT,
) -> list[Scene]:
    """Corridors of clear ``width`` [m] with ``turns`` turns; walls of overlapping discs.

    The centreline starts at (0, 0) heading +y and has ``turns`` + 1 straight
    segments of lengths uniform in ``segment`` (default (max(2, width + 0.2),
    max(4, 2 width)) m); at each turn the heading changes by an angle uniform
    in ``turn_angle`` [deg], of random sign. The walls are the centreline
    offset by width/2 + the wall disc radius on either side (mitred at the
    turns). The start end is sealed by a wall one half-width behind the start;
    the walls run on 1 m past the goal and stay open there (a wall just behind
    the goal would make every corridor a GNRON case too). The start and goal
    are the centreline's ends. A candidate whose walls come closer than width/2
    to the centreline (the corridor touches itself) is redrawn. The planner box
    is the padded bounding box; since the only way out is past the goal, the
    path found runs along the corridor.
    """
    where = "corridor()"
    n, seed, dia, clr, res = _common_checks(where, n, seed, robot_diameter, clearance, resolution)
    turns = _int_range(where, "turns", turns, 0, 20)
    width = _checks.positive(where, "width", width)
    if width < dia + 2 * clr:
        raise ValueError(
            f"{where}: `width` must be >= `robot_diameter` + 2 * `clearance` = "
            f"{dia + 2 * clr:g} m; got {width!r}"
        )
    lo_seg = width + 2 * WALL_RADIUS
    if segment is None:
        segment = (max(2.0, lo_seg), max(4.0, 2.0 * width))
    seg = _range_pair(where, "segment", segment, lo_seg, 100.0)
    ta = _range_pair(where, "turn_angle", turn_angle, 0.0, 120.0)
    params = {"turns": turns, "width": width, "segment": list(seg), "turn_angle": list(ta)}
    off = 0.5 * width + WALL_RADIUS

    def draw(rng: np.random.Generator) -> _Candidate | None:
        heading = 0.5 * math.pi
        pts = [np.zeros(2)]
        headings = []
        angles = []
        for k in range(turns + 1):
            if k:
                t = math.radians(float(rng.uniform(*ta))) * (1 if rng.random() < 0.5 else -1)
                heading += t
                angles.append(math.degrees(t))
            headings.append(heading)
            s = float(rng.uniform(*seg))
            pts.append(pts[-1] + s * np.array([math.cos(heading), math.sin(heading)]))
        centre = np.array(pts)
        # the walls: a half-width behind the start (its cap), 1 m past the goal (open)
        d0 = np.array([math.cos(headings[0]), math.sin(headings[0])])
        d1 = np.array([math.cos(headings[-1]), math.sin(headings[-1])])
        ext = centre.copy()
        ext[0] = centre[0] - (0.5 * width + WALL_RADIUS) * d0
        ext[-1] = centre[-1] + CORRIDOR_BEYOND * d1
        discs: list[tuple[float, float, float]] = []
        for side in (1.0, -1.0):
            line = _offset_polyline(ext, headings, side * off)
            for a, b in itertools.pairwise(line):
                discs += _wall(a[0], a[1], b[0], b[1])[:-1]
            discs.append((line[-1][0], line[-1][1], WALL_RADIUS))
        nrm = np.array([-d0[1], d0[0]])
        a, b = ext[0] + off * nrm, ext[0] - off * nrm
        discs += _wall(a[0], a[1], b[0], b[1])
        obs = np.array(discs)
        # the corridor must not touch itself: every wall disc >= width/2 from the centreline
        for a, b in itertools.pairwise(centre):
            if not _segment_clear(a, b, obs, 0.5 * width - 1e-6):
                return None
        line = [[round(float(x), _DECIMALS) for x in p] for p in centre]
        drawn = {"turn_angles": [round(x, 3) for x in angles], "centreline": line}
        return _Candidate(tuple(centre[0]), tuple(centre[-1]), obs, None, drawn)

    return _generate("corridor", n, seed, params, draw,
                     robot_diameter=dia, clearance=clr, resolution=res)  # fmt: skip


def _offset_polyline(line: np.ndarray, headings: list[float], dist: float) -> list[np.ndarray]:
    """``line`` offset by ``dist`` to its left (mitre joins); segment k has heading k."""
    nrm = [np.array([-math.sin(h), math.cos(h)]) for h in headings]
    out = [line[0] + dist * nrm[0]]
    for k in range(1, len(line) - 1):
        n0, n1 = nrm[k - 1], nrm[k]
        m = n0 + n1
        m = m / (1.0 + float(n0 @ n1))  # mitre: the point at distance dist from both lines
        out.append(line[k] + dist * m)
    out.append(line[-1] + dist * nrm[-1])
    return out


def _range_pair(where: str, name: str, value: Any, lo: float, hi: float) -> tuple[float, float]:
    """A (low, high) range with lo <= low <= high <= hi; a single number means (x, x)."""
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        value = (value, value)
    try:
        a, b = value
    except (TypeError, ValueError):
        raise ValueError(f"{where}: `{name}` must be a range (low, high); got {value!r}") from None
    a = _checks.finite(where, f"{name}[0]", a)
    b = _checks.finite(where, f"{name}[1]", b)
    if not lo <= a <= b <= hi:
        raise ValueError(
            f"{where}: `{name}` must be a range (low, high) with {lo:g} <= low <= high <= {hi:g}; "
            f"got {value!r}"
        )
    return a, b


GENERATORS: Mapping[str, Callable[..., list[Scene]]] = {
    "disc-field": disc_field,
    "u-trap": u_trap,
    "narrow-gap": narrow_gap,
    "gnron": gnron,
    "corridor": corridor,
}


def reference_method(robot_diameter: float, resolution: float) -> str:
    """The sentence that describes ``reference_path_length`` (for a file's ``note``)."""
    return REFERENCE_METHOD.format(res=resolution, rad=0.5 * robot_diameter, dia=robot_diameter)
