"""Faster paths through ir-sim 2.12 for worlds of static obstacles (extra ``irsim``).

A BARN world is one robot among a few hundred static cylinders. ir-sim spends
most of a step on those cylinders, none of which moves: its lidar intersects
every beam with every boundary segment of every obstacle near the robot, and
every step it steps, senses, status-checks and collision-tests every object
against every other. Two replacements take a BARN step from 40-90 ms to about
5 (``tests/test_irsim.py`` checks both):

* :func:`lean` makes one environment skip its static objects' bookkeeping:
  their step (a static object's is a no-op that zeroes a zero velocity), their
  sensors (they have none), their arrival and collision checks (flags nothing
  reads), and the collision query of each against all the others (only the
  moving objects are queried, against everything, as ir-sim queries them). The
  moving objects step, sense and are checked by ir-sim's own code: the run is
  the same, bit for bit.
* :func:`cast_rays`, in place of ``irsim.world.sensors.lidar2d.cast_rays``
  (:func:`install`, :func:`uninstall`), returns ir-sim's scan: the same segments
  (each obstacle's boundary, as ir-sim's
  :func:`irsim.lib.algorithm.ray_casting_2d.boundary_segments` gives it, cached
  per static obstacle), the same intersection formula and validity tests
  (ir-sim's ``_nonparallel_hit_distances``), and the nearest valid hit per beam
  with the first segment winning a tie, as ir-sim's ``argmin``. It solves only
  the pairs that can meet: for each segment, the beams whose direction lies
  within the angle the segment subtends at the sensor (widened by 1e-9 rad), a
  couple of beams a segment at BARN's density instead of all 360. A scan it
  cannot do so (a map obstacle, a moving one, or a segment whose line passes
  through the sensor, where ir-sim's collinear case applies) goes to ir-sim's
  own caster. The ranges agree with ir-sim's to about 1e-15 m, not bit for
  bit: ir-sim computes the beam-segment denominators as a matrix product, which
  BLAS may fuse into multiply-adds (OpenBLAS does on this project's machines),
  and this caster as plain products. A run then agrees with ir-sim's to the last
  digits (1e-15 to 1e-12 m), except where a long stretch of escape manoeuvres
  amplifies them into another path (as ir-sim's own runs can part between two CPUs).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import shapely
from irsim.lib.algorithm import ray_casting_2d as _rc
from irsim.world.sensors import lidar2d as _lidar2d

__all__ = ["cast_rays", "install", "installed", "lean", "uninstall"]

_ORIGINAL = _lidar2d.cast_rays
_PAD = 1e-9  # [rad] each segment's angular window is widened by this on both sides
_TWO_PI = 2.0 * math.pi
# id(obstacle) -> (its geometry, segment starts, segment ends): static obstacles keep theirs
_SEGMENTS: dict[int, tuple[Any, np.ndarray, np.ndarray]] = {}


def _original(
    lidar_geometry: Any, detected_objects: Any, max_range: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """ir-sim's own caster."""
    ranges, hits, origin, directions = _ORIGINAL(lidar_geometry, detected_objects, max_range)
    return ranges, hits, origin, directions


def _segments(obj: Any) -> tuple[np.ndarray, np.ndarray]:
    geometry = obj._geometry
    hit = _SEGMENTS.get(id(obj))
    if hit is not None and hit[0] is geometry:
        return hit[1], hit[2]
    start, end = _rc.boundary_segments([geometry])
    if len(_SEGMENTS) > 100_000:  # environments come and go in a long batch
        _SEGMENTS.clear()
    _SEGMENTS[id(obj)] = (geometry, start, end)
    return start, end


# The last scan's obstacles, held (so that no id is reused while held), and their edges.
_LAST: list[Any] = [(), None]


def _edges(detected_objects: Any) -> tuple[np.ndarray, ...] | None:
    """``(starts, ends, vectors, owners)`` of the boundary segments of ``detected_objects``
    (``owners`` their indices there); ``None`` if one is a map or moves."""
    held = tuple((obj, obj._geometry) for obj in detected_objects)
    last = _LAST[0]
    if len(held) == len(last) and all(
        a[0] is b[0] and a[1] is b[1] for a, b in zip(held, last, strict=True)
    ):
        edges: tuple[np.ndarray, ...] | None = _LAST[1]
        return edges
    if any(obj.shape == "map" or not obj.static for obj in detected_objects):
        return None
    starts, ends, owners = [], [], []
    for k, obj in enumerate(detected_objects):
        s, e = _segments(obj)
        if len(s):
            starts.append(s)
            ends.append(e)
            owners.append(np.full(len(s), k))
    if starts:
        seg_start, seg_end = np.concatenate(starts), np.concatenate(ends)
        edges = (seg_start, seg_end, seg_end - seg_start, np.concatenate(owners))
    else:
        empty = np.empty((0, 2))
        edges = (empty, empty, empty, np.empty(0, dtype=int))
    _LAST[:] = [held, edges]
    return edges


def cast_rays(
    lidar_geometry: Any, detected_objects: Any, max_range: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """ir-sim's ``cast_rays(lidar_geometry, detected_objects, max_range)``, faster.

    Returns ``(ranges, hit_object_indices, origin, directions)`` as ir-sim's does.
    """
    edges = _edges(detected_objects)
    if edges is None:
        return _original(lidar_geometry, detected_objects, max_range)
    origin, directions = _rc._ray_parameters(lidar_geometry, max_range)
    n = len(directions)
    ranges, hit_index = _rc._empty_scan(n, max_range)
    object_index = np.full(n, -1, dtype=int)
    seg_start, seg_end, vectors, owner = edges
    if not len(seg_start):
        return ranges, object_index, origin, directions
    to_origin = origin - seg_start
    cross = vectors[:, 0] * to_origin[:, 1] - vectors[:, 1] * to_origin[:, 0]
    if np.any(np.abs(cross) <= _rc.ORIGIN_EPS):  # the sensor on a segment's line
        return _original(lidar_geometry, detected_objects, max_range)
    # Beyond range: the nearest point of the segment farther than max_range from the sensor.
    length2 = np.einsum("ij,ij->i", vectors, vectors)
    with np.errstate(all="ignore"):
        u = np.clip(np.einsum("ij,ij->i", to_origin, vectors) / length2, 0.0, 1.0)
    near = seg_start + u[:, None] * vectors - origin
    keep = np.flatnonzero(np.einsum("ij,ij->i", near, near) <= max_range * max_range * 1.000001)
    if keep.size == 0:
        return ranges, object_index, origin, directions
    # Each segment's window of directions, and the beams within it.
    beam_angle = np.arctan2(directions[:, 1], directions[:, 0])
    order = np.argsort(beam_angle, kind="stable")
    sorted_angle = beam_angle[order]
    a0 = np.arctan2(seg_start[keep, 1] - origin[1], seg_start[keep, 0] - origin[0])
    a1 = np.arctan2(seg_end[keep, 1] - origin[1], seg_end[keep, 0] - origin[0])
    turn = np.remainder(a1 - a0 + math.pi, _TWO_PI) - math.pi  # < pi: the sensor is off the line
    lo = np.minimum(a0, a0 + turn) - _PAD
    width = np.abs(turn) + 2.0 * _PAD
    lo = np.remainder(lo + math.pi, _TWO_PI) - math.pi  # in [-pi, pi)
    hi = lo + width
    first = np.searchsorted(sorted_angle, lo, side="left")
    last = np.searchsorted(sorted_angle, np.minimum(hi, math.pi), side="right")
    wrapped = hi > math.pi  # the window runs past pi: its rest from -pi
    first2 = np.zeros_like(first)
    last2 = np.where(wrapped, np.searchsorted(sorted_angle, hi - _TWO_PI, side="right"), 0)
    counts = (last - first) + (last2 - first2)
    total = int(counts.sum())
    if total == 0:
        return ranges, object_index, origin, directions
    pair_segment = np.repeat(keep, counts)
    # the position of each pair within its segment's run of beams
    offsets = np.arange(total) - np.repeat(np.cumsum(counts) - counts, counts)
    head = np.repeat(last - first, counts)
    tail = np.repeat(first2, counts) + offsets - head  # the window's rest, past pi
    slot = np.where(offsets < head, np.repeat(first, counts) + offsets, tail)
    pair_beam = order[slot]
    # ir-sim's _nonparallel_hit_distances, pair by pair
    d = directions[pair_beam]
    px, py = -d[:, 1], d[:, 0]
    sv = vectors[pair_segment]
    so = to_origin[pair_segment]
    with np.errstate(all="ignore"):
        denominator = sv[:, 0] * px + sv[:, 1] * py
        position = (so[:, 0] * px + so[:, 1] * py) / denominator
        distance = cross[pair_segment] / denominator
    valid = (
        (denominator != 0)
        & (position >= 0)
        & (position <= 1)
        & (distance > _rc.ORIGIN_EPS)
        & (distance <= max_range)
    )
    if not valid.any():
        return ranges, object_index, origin, directions
    beam = pair_beam[valid]
    seg = pair_segment[valid]
    dist = distance[valid]
    pick = np.lexsort((seg, dist, beam))  # by beam, then distance, then the first segment
    beam, seg, dist = beam[pick], seg[pick], dist[pick]
    lead = np.ones(beam.size, dtype=bool)
    lead[1:] = beam[1:] != beam[:-1]
    ranges[beam[lead]] = dist[lead]
    hit_index[beam[lead]] = seg[lead]
    hit = hit_index >= 0
    object_index[hit] = owner[hit_index[hit]]
    return ranges, object_index, origin, directions


def install() -> None:
    """Make ir-sim's 2-D lidar cast its rays with :func:`cast_rays` (idempotent)."""
    _lidar2d.cast_rays = cast_rays


def uninstall() -> None:
    """Give ir-sim's 2-D lidar its own caster back."""
    _lidar2d.cast_rays = _ORIGINAL


def installed() -> bool:
    """Whether :func:`install` is in effect."""
    return _lidar2d.cast_rays is cast_rays


def lean(env: Any) -> bool:
    """Make ``env`` skip its static objects' per-step bookkeeping (see the module's doc).

    Only an environment in ir-sim's internal step mode with the ``stop`` collision
    mode, whose static objects carry no sensor and no behaviour, is changed;
    returns whether it was. The moving objects (the robots) get ir-sim's own
    step, sensing, status and collision checks.
    """
    objects = list(env.objects)
    still = [o for o in objects if o.static]
    movers = [o for o in objects if not o.static]
    if (
        getattr(env, "step_mode", "internal") != "internal"
        or env._world_param.collision_mode != "stop"
        or any(o.sensors or o.beh_config for o in still)
        or any(o.shape == "map" for o in objects)
    ):
        return False
    index = {id(o): i for i, o in enumerate(objects)}
    moving = [index[id(o)] for o in movers]
    unobstructed = np.array([o.unobstructed for o in objects], dtype=bool)

    def objects_step(action: list[Any], sensor_step: bool = True) -> None:
        # ir-sim's EnvBase._objects_step for the moving objects: a static one's step is a no-op
        for i in moving:
            objects[i].step(action[i] if i < len(action) else None, sensor_step)
        env.build_tree()

    def objects_sensor_step() -> None:
        for i in moving:
            objects[i].sensor_step()

    def status_step() -> None:
        # ir-sim's EnvBase._status_step for the moving objects, with its batched query
        tree = env._env_param.GeometryTree
        geoms = np.array([objects[i]._geometry for i in moving], dtype=object)
        query, other = tree.query(geoms)
        whose = np.asarray(moving, dtype=int)[query]
        keep = (whose != other) & ~unobstructed[other]
        whose, other = whose[keep], other[keep]
        every = np.array([o._geometry for o in objects], dtype=object)
        hits = shapely.intersects(every[whose], every[other])
        colliding: dict[int, list[Any]] = {objects[i].id: [] for i in moving}
        for i, j in zip(whose[hits], other[hits], strict=True):
            colliding[objects[i].id].append(objects[j])
        for i in moving:
            objects[i].check_status(colliding[objects[i].id])
        robots = [objects[i] for i in moving if objects[i].role == "robot"]
        if robots and all(r.arrive for r in robots):
            env.set_status("Arrived")
        elif any(r.collision for r in robots):
            env.set_status("Collision")
        else:
            env.set_status("Running")

    env._objects_step = objects_step
    env._objects_sensor_step = objects_sensor_step
    env._status_step = status_step
    return True
