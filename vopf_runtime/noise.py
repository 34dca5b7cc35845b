"""Seeded noise for sensing and pose, drawn the same in the runtime and the jitted rollout.

A counter-based generator: every draw is a pure function of ``(seed, stream,
step, index)``, so a controller that knows the seed and counts its steps draws
exactly the numbers the study's rollout drew, with no generator state to keep
in step, and the order in which draws are made does not matter. The hash is
Wellons' ``lowbias32`` (two xor-shift-multiply rounds on 32-bit words), whose
products modulo 2**32 plain Python and numba's wrapping int64 give alike;
:mod:`vopf_study` compiles these very functions.

Streams keep the kinds of draw apart: a beam's range noise never shares a
number with its dropout or with the pose.

Standard library only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from . import _checks

_M32 = 0xFFFFFFFF
SEED_LIMIT = 1 << 32  # seeds are integers in [0, 2**32)

# streams: one per kind of draw
RANGE, DROPOUT, CENTRE_X, CENTRE_Y, MISS, POSE_X, POSE_Y = range(1, 8)


def _mul32(x: int, c: int) -> int:
    """``(x * c) mod 2**32`` for ``x, c`` in [0, 2**32).

    Exact in plain Python; compiled, the int64 product wraps modulo 2**64 (LLVM's
    ``mul``, no overflow flag), whose low 32 bits are the same
    (``tests/test_noise.py`` holds the two equal).
    """
    return (x * c) & _M32


def hash32(x: int) -> int:
    """Wellons' lowbias32 of the 32-bit word ``x``: a 32-bit word."""
    x = x & _M32
    x = x ^ (x >> 16)
    x = _mul32(x, 0x7FEB352D)
    x = x ^ (x >> 15)
    x = _mul32(x, 0x846CA68B)
    x = x ^ (x >> 16)
    return x


def uniform(seed: int, stream: int, step: int, index: int) -> float:
    """A number in [0, 1), 53 random bits, from ``(seed, stream, step, index)``."""
    k = hash32(index & _M32)
    k = hash32(k ^ (step & _M32))
    k = hash32(k ^ (stream & _M32))
    k = hash32(k ^ (seed & _M32))
    hi = hash32(k ^ 0x68E31DA4)
    lo = hash32(k ^ 0xB5297A4D)
    return (hi * 2097152 + (lo >> 11)) * 1.1102230246251565e-16  # (hi * 2**21 + lo') / 2**53


def gaussian(seed: int, stream: int, step: int, index: int) -> float:
    """A standard normal number (Box-Muller) from ``(seed, stream, step, index)``."""
    u1 = uniform(seed, stream, step, 2 * index)
    u2 = uniform(seed, stream, step, 2 * index + 1)
    return math.sqrt(-2.0 * math.log(1.0 - u1)) * math.cos(2.0 * math.pi * u2)


@dataclass(frozen=True)
class Noise:
    """What a robot's sensing and localisation get wrong, and the seed of it.

    range_sigma: Gaussian noise on each lidar range [m]; with disc sensing, on
        each sensed disc's centre coordinates [m].
    dropout: the probability that a lidar beam returns nothing, or that a sensed
        disc is missed, at a step; in [0, 1).
    pose_sigma: Gaussian noise on each coordinate of the position the controller
        believes the robot is at [m] (collisions are always checked at the true one).
    seed: an integer in [0, 2**32).
    """

    range_sigma: float = 0.0
    dropout: float = 0.0
    pose_sigma: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        where = "Noise"
        for name in ("range_sigma", "pose_sigma"):
            object.__setattr__(self, name, _checks.non_negative(where, name, getattr(self, name)))
        p = self.dropout
        if isinstance(p, bool) or not isinstance(p, (int, float)) or not 0.0 <= p < 1.0:
            raise ValueError(f"{where}: `dropout` must be a probability in [0, 1); got {p!r}")
        object.__setattr__(self, "dropout", float(p))
        s = self.seed
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s < SEED_LIMIT:
            raise ValueError(f"{where}: `seed` must be an integer in [0, 2**32); got {s!r}")

    @property
    def silent(self) -> bool:
        """True when nothing is perturbed: the rollout is the noiseless one, bit for bit."""
        return self.range_sigma == 0.0 and self.dropout == 0.0 and self.pose_sigma == 0.0


def noisy_range(
    r: float, max_range: float, sigma: float, dropout: float, seed: int, step: int, beam: int
) -> float:
    """Beam ``beam``'s range ``r`` [m] at ``step`` as a noisy lidar returns it.

    A dropped beam, or a miss (``r`` > ``max_range``), returns ``math.inf``; a hit
    gets Gaussian noise of ``sigma`` [m], clipped to [0, ``max_range``].
    """
    if beam_dropped(dropout, seed, step, beam):
        return math.inf
    if r > max_range:
        return r
    if sigma > 0.0:
        r = noisy_hit(r, sigma * gaussian(seed, RANGE, step, beam), max_range)
    return r


def beam_dropped(dropout: float, seed: int, step: int, beam: int) -> bool:
    """Whether lidar beam ``beam`` returns nothing at ``step`` (probability ``dropout``)."""
    return dropout > 0.0 and uniform(seed, DROPOUT, step, beam) < dropout


def noisy_hit(r: float, offset: float, max_range: float) -> float:
    """A hit's range ``r`` [m] with its noise ``offset`` [m], clipped to [0, ``max_range``] [m]."""
    return min(max(r + offset, 0.0), max_range)


def disc_missed(dropout: float, seed: int, step: int, disc: int) -> bool:
    """Whether sensed disc ``disc`` is missed at ``step`` (probability ``dropout``)."""
    return dropout > 0.0 and uniform(seed, MISS, step, disc) < dropout


def noisy_centre(
    x: float, y: float, sigma: float, seed: int, step: int, disc: int
) -> tuple[float, float]:
    """Disc ``disc``'s centre [m] at ``step`` as a noisy disc sensor reports it."""
    if sigma == 0.0:
        return x, y
    return (
        x + sigma * gaussian(seed, CENTRE_X, step, disc),
        y + sigma * gaussian(seed, CENTRE_Y, step, disc),
    )


def noisy_pose(x: float, y: float, sigma: float, seed: int, step: int) -> tuple[float, float]:
    """The position [m] the controller believes it is at, at ``step``."""
    if sigma == 0.0:
        return x, y
    return x + sigma * gaussian(seed, POSE_X, step, 0), y + sigma * gaussian(seed, POSE_Y, step, 0)


def scene_seed(seed: int, scene: int) -> int:
    """The seed of scene ``scene`` in a batch over many scenes seeded by ``seed``."""
    return hash32((seed & _M32) ^ hash32(scene & _M32))
