"""A faster, equivalent ray caster for ir-sim's 2-D lidar (extra ``irsim``).

ir-sim 2.12's lidar (``irsim.world.sensors.lidar2d``) intersects every beam with
every boundary segment of every obstacle its bounding box touches: with 360
beams and BARN's few hundred cylinders (each a 64-gon) that is millions of
beam-segment pairs a step, 40-90 ms, which is most of a BARN run's time.

:func:`cast_rays` returns the same scan: the same segments (each obstacle's
boundary, as ir-sim's :func:`irsim.lib.algorithm.ray_casting_2d.boundary_segments`
gives it, cached per static obstacle), the same intersection formula and
validity tests (ir-sim's ``_nonparallel_hit_distances``, the same arithmetic on
the same operands), and the nearest valid hit per beam with the first segment
winning a tie, as ir-sim's ``argmin``. It solves only the pairs that can meet:
for each segment, the beams whose direction lies within the angle the segment
subtends at the sensor (widened by 1e-9 rad), which at BARN's density is a
couple of beams a segment. A scan it cannot do so (a map obstacle, a moving
one, or a segment whose line passes through the sensor, where ir-sim's collinear
case applies) goes to ir-sim's own caster, unchanged.

:func:`install` puts it in place of ``lidar2d.cast_rays`` (idempotent);
:func:`uninstall` restores ir-sim's. ``tests/test_irsim.py`` checks the two
casters give the same ranges and hits on BARN scans.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from irsim.lib.algorithm import ray_casting_2d as _rc
from irsim.world.sensors import lidar2d as _lidar2d

__all__ = ["cast_rays", "install", "installed", "uninstall"]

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


def cast_rays(
    lidar_geometry: Any, detected_objects: Any, max_range: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """ir-sim's ``cast_rays(lidar_geometry, detected_objects, max_range)``, faster.

    Returns ``(ranges, hit_object_indices, origin, directions)`` as ir-sim's does.
    """
    if any(obj.shape == "map" or not obj.static for obj in detected_objects):
        return _original(lidar_geometry, detected_objects, max_range)
    origin, directions = _rc._ray_parameters(lidar_geometry, max_range)
    n = len(directions)
    starts, ends, owners = [], [], []
    for k, obj in enumerate(detected_objects):
        s, e = _segments(obj)
        if len(s):
            starts.append(s)
            ends.append(e)
            owners.append(np.full(len(s), k))
    ranges, hit_index = _rc._empty_scan(n, max_range)
    object_index = np.full(n, -1, dtype=int)
    if not starts:
        return ranges, object_index, origin, directions
    seg_start = np.concatenate(starts)
    seg_end = np.concatenate(ends)
    owner = np.concatenate(owners)
    vectors = seg_end - seg_start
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
