"""A memory of the discs sensed: each disc's centre averaged over the steps it was seen.

A disc sensor's centres are noisy at every step, independently from one step to
the next, while the world is static. The memory keeps one *track* per disc it
has seen, in the world frame: the running mean of the centres (and radii)
sensed for it, over its last ``depth`` sightings at most, so the noise of a
track seen N times shrinks as 1/sqrt(N). A sensed disc is associated with the
nearest track whose centre lies within ``gate`` [m] of it and that no other
disc of the same step has taken (a detector gives no ids: nothing else
identifies a disc); a disc with none starts a new track. A track not seen for
more than ``forget`` steps, or whose surface lies farther than ``horizon`` [m]
from the robot, is forgotten. The law, the escape and the landing check see
the tracks (a disc missed for a step is still there), not the step's discs.

Tracks are rows ``[x, y, radius, count, seen]`` (:data:`X` .. :data:`SEEN`):
the mean centre and radius [m], the sightings averaged (at most ``depth``) and
the step at which the disc was last seen. The table of tracks is preallocated,
:data:`CAPACITY` rows; when it is full a new disc replaces the track seen
longest ago. Scalar Python over ``math`` on preallocated sequences (a list of
lists in the runtime, float64 arrays in the kernel): :mod:`vopf_study` compiles
these very functions.

Standard library only.
"""

from __future__ import annotations

import math
from collections.abc import MutableSequence, Sequence
from dataclasses import dataclass

from . import _checks

X, Y, RADIUS, COUNT, SEEN = range(5)
TRACK_SIZE = 5
CAPACITY = 1024  # tracks: far more discs than a sensor sees at once in any bundled world
BUCKETS = 256  # the hash grid's buckets (a power of 2)
CELL_SLACK = 1.0 + 1e-9  # the grid's cells are this much wider than the gate: 3 x 3 cover it

DEPTH_DEFAULT = 50  # sightings averaged: the noise of a track falls to 1/sqrt(50) of a sighting's
GATE_DEFAULT = 0.07  # [m] below half the 0.15 m spacing of BARN's cylinders
FORGET_DEFAULT = 5  # steps unseen before a track is dropped
POSE_GAIN_DEFAULT = 1.0  # the localisation's pose alone: no smoothing


@dataclass(frozen=True)
class Memory:
    """The disc memory's parameters (docs/model.md, "Remembering discs: memory").

    ``depth``: the sightings a track averages, at most (an integer >= 1; 1
    remembers only the last sighting); ``gate`` [m] > 0: the largest distance
    between a sensed centre and the track it is taken for; ``forget``: steps a
    track may go unseen before it is dropped (an integer >= 0).

    ``pose_gain`` in (0, 1]: the weight of the pose the robot's localisation gives
    against the pose its last move predicts (:func:`believe`). The tracks are in the
    world frame, so once their noise is averaged away what remains is the noise of
    the pose they are seen from; a gain below 1 smooths it, trusting the move the
    controller commanded (odometry) between fixes. 1 (the default) takes the
    localisation's pose as it is.
    """

    depth: int = DEPTH_DEFAULT
    gate: float = GATE_DEFAULT
    forget: int = FORGET_DEFAULT
    pose_gain: float = POSE_GAIN_DEFAULT

    def __post_init__(self) -> None:
        where = "Memory"
        for name, low in (("depth", 1), ("forget", 0)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or v < low:
                raise ValueError(f"{where}: `{name}` must be an integer >= {low}; got {v!r}")
        object.__setattr__(self, "gate", _checks.positive(where, "gate", self.gate))
        gain = _checks.positive(where, "pose_gain", self.pose_gain)
        if gain > 1.0:
            raise ValueError(f"{where}: `pose_gain` must be a number in (0, 1]; got {gain!r}")
        object.__setattr__(self, "pose_gain", gain)

    @property
    def smoothing(self) -> bool:
        """True when the pose is smoothed (``pose_gain`` < 1)."""
        return self.pose_gain < 1.0

    def params(self) -> tuple[float, float, float, float]:
        """``(depth, gate, forget, pose_gain)``: the numbers :func:`update` and
        :func:`believe` take (the kernel's ``memory`` row)."""
        return float(self.depth), self.gate, float(self.forget), self.pose_gain


def choose(choice: Memory | bool | None, trained: Memory | None) -> Memory | None:
    """The memory a controller plans with: ``trained`` (a table entry's) for ``None``,
    ``trained`` or else the defaults for ``True``, none for ``False``, else ``choice``."""
    if choice is None or choice is True:
        return trained if trained is not None else (Memory() if choice else None)
    if choice is False:
        return None
    return choice


def scratch_size(capacity: int) -> int:
    """The scratch space :func:`update` takes for a table of ``capacity`` tracks."""
    return 2 * capacity + BUCKETS


def _bucket(cx: int, cy: int) -> int:
    """The hash grid's bucket of cell ``(cx, cy)``."""
    return (cx * 7919 + cy) & (BUCKETS - 1)


def believe(
    x: float, y: float, predicted_x: float, predicted_y: float, gain: float
) -> tuple[float, float]:
    """The position [m] the robot believes it is at: the one its last move predicts
    blended with ``(x, y)``, its localisation's, by ``gain``."""
    return predicted_x + gain * (x - predicted_x), predicted_y + gain * (y - predicted_y)


def update(
    tracks: Sequence[MutableSequence[float]],
    n: int,
    sensed: Sequence[Sequence[float]],
    m: int,
    qx: float,
    qy: float,
    step: int,
    depth: float,
    gate: float,
    forget: float,
    horizon: float,
    scratch: MutableSequence[float],
) -> int:
    """Fold the discs ``sensed[:m]`` (rows ``(x, y, radius)`` [m], world frame) seen at
    ``step`` from ``(qx, qy)`` into ``tracks[:n]``; return how many tracks remain.

    Each disc, in order, updates the nearest track within ``gate`` [m] not yet taken
    at this step (the first of them on a tie; the running mean over at most ``depth``
    sightings), or starts a track. Then the tracks not seen for more than ``forget``
    steps, or whose surface lies farther than ``horizon`` [m] from ``(qx, qy)``, are
    dropped; the others keep their order (new ones last). ``scratch`` is scratch
    space of :func:`scratch_size` numbers: the step's taken marks and a hash grid of
    the tracks (cells a little wider than the gate), so that a disc is compared with
    the tracks of the nine cells around it rather than with every track.
    """
    capacity = len(tracks)
    heads = 2 * capacity  # scratch: taken[capacity], next[capacity], head[BUCKETS]
    for b in range(BUCKETS):
        scratch[heads + b] = -1.0
    cell = gate * CELL_SLACK
    for i in range(n):
        scratch[i] = 0.0  # not taken
        t = tracks[i]
        b = _bucket(math.floor(t[X] / cell), math.floor(t[Y] / cell))
        scratch[capacity + i] = scratch[heads + b]
        scratch[heads + b] = i
    g2 = gate * gate
    for j in range(m):
        row = sensed[j]
        sx = row[0]
        sy = row[1]
        best = -1
        best_d2 = math.inf
        cx = math.floor(sx / cell)
        cy = math.floor(sy / cell)
        for ox in range(-1, 2):
            for oy in range(-1, 2):
                i = int(scratch[heads + _bucket(cx + ox, cy + oy)])
                while i >= 0:
                    t = tracks[i]
                    dx = sx - t[X]
                    dy = sy - t[Y]
                    if dx <= gate and dx >= -gate and dy <= gate and dy >= -gate:
                        d2 = dx * dx + dy * dy
                        if d2 <= g2 and scratch[i] == 0.0:
                            if d2 < best_d2 or (d2 == best_d2 and i < best):
                                best = i
                                best_d2 = d2
                    i = int(scratch[capacity + i])
        best, n = fold(tracks, n, best, sx, sy, row[2], step, depth)
        scratch[best] = 1.0  # taken: a track moved or made this step is out of the grid's reach
    return prune(tracks, n, qx, qy, step, forget, horizon)


def fold(
    tracks: Sequence[MutableSequence[float]],
    n: int,
    best: int,
    sx: float,
    sy: float,
    radius: float,
    step: int,
    depth: float,
) -> tuple[int, int]:
    """Fold one sighting ``(sx, sy, radius)`` [m] at ``step`` into track ``best`` (its
    running mean over at most ``depth`` sightings), or, with ``best`` < 0, start a track
    (in place of the one seen longest ago when ``tracks`` is full); return the track it
    went to and how many tracks there are now."""
    if best < 0:  # a disc not seen before, or one the gate lost: a new track
        if n < len(tracks):
            best = n
            n += 1
        else:  # full: the track seen longest ago (the first of them) makes room
            best = 0
            for i in range(1, n):
                if tracks[i][SEEN] < tracks[best][SEEN]:
                    best = i
        t = tracks[best]
        t[X] = sx
        t[Y] = sy
        t[RADIUS] = radius
        t[COUNT] = 1.0
    else:
        t = tracks[best]
        c = t[COUNT] + 1.0
        if c > depth:
            c = depth
        t[X] += (sx - t[X]) / c
        t[Y] += (sy - t[Y]) / c
        t[RADIUS] += (radius - t[RADIUS]) / c
        t[COUNT] = c
    t[SEEN] = step
    return best, n


def prune(
    tracks: Sequence[MutableSequence[float]],
    n: int,
    qx: float,
    qy: float,
    step: int,
    forget: float,
    horizon: float,
) -> int:
    """Drop the tracks of ``tracks[:n]`` not seen for more than ``forget`` steps, or whose
    surface lies farther than ``horizon`` [m] from ``(qx, qy)``; the others keep their
    order. Return how many remain."""
    k = 0
    for i in range(n):
        t = tracks[i]
        if step - t[SEEN] > forget:
            continue
        dx = qx - t[X]
        dy = qy - t[Y]
        if math.sqrt(dx * dx + dy * dy) - t[RADIUS] > horizon:
            continue
        if k != i:
            u = tracks[k]
            for col in range(TRACK_SIZE):
                u[col] = t[col]
        k += 1
    return k
