"""The seeded noise: one generator, the same bits in the runtime and under numba."""

from __future__ import annotations

import math
import statistics

import pytest

from vopf_runtime import noise
from vopf_runtime.noise import Noise
from vopf_study.engine import law as jit

N = 40_000


def test_draws_are_pure_functions_of_their_counters() -> None:
    a = [noise.uniform(7, noise.RANGE, 3, b) for b in range(100)]
    assert a == [noise.uniform(7, noise.RANGE, 3, b) for b in reversed(range(100))][::-1]
    assert a != [noise.uniform(8, noise.RANGE, 3, b) for b in range(100)]  # another seed
    assert a != [noise.uniform(7, noise.DROPOUT, 3, b) for b in range(100)]  # another stream
    assert a != [noise.uniform(7, noise.RANGE, 4, b) for b in range(100)]  # another step
    assert len(set(a)) == 100 and all(0.0 <= u < 1.0 for u in a)


def test_uniform_and_gaussian_have_the_right_moments() -> None:
    u = [noise.uniform(1, noise.RANGE, k // 200, k % 200) for k in range(N)]
    assert statistics.fmean(u) == pytest.approx(0.5, abs=0.006)  # 4 standard errors
    assert statistics.pvariance(u) == pytest.approx(1 / 12, abs=0.002)
    g = [noise.gaussian(1, noise.POSE_X, k, 0) for k in range(N)]
    assert statistics.fmean(g) == pytest.approx(0.0, abs=0.02)
    assert statistics.pstdev(g) == pytest.approx(1.0, abs=0.015)
    within = sum(abs(x) < 1.0 for x in g) / N
    assert within == pytest.approx(math.erf(1 / math.sqrt(2)), abs=0.01)  # 68.3 %


def test_numba_draws_the_same_bits_as_python() -> None:
    for k in range(2000):
        seed, step, index = (k * 7919) % (1 << 32), k // 13, k % 360
        assert jit.noise_uniform(seed, noise.RANGE, step, index) == noise.uniform(
            seed, noise.RANGE, step, index
        )
        assert jit.noise_gaussian(seed, noise.CENTRE_X, step, index) == noise.gaussian(
            seed, noise.CENTRE_X, step, index
        )
        args = (3.0 + index / 100, 12.0, 0.02, 0.02, seed, step, index)
        assert jit.noisy_range(*args) == noise.noisy_range(*args)
        assert jit.noisy_pose(1.0, 2.0, 0.01, seed, step) == noise.noisy_pose(
            1.0, 2.0, 0.01, seed, step
        )


def test_numba_drops_and_clips_beams_as_python() -> None:
    for k in range(2000):
        seed, step, beam = (k * 7919) % (1 << 32), k // 13, k % 360
        for dropout in (0.0, 0.02, 0.5):
            assert jit.beam_dropped(dropout, seed, step, beam) is noise.beam_dropped(
                dropout, seed, step, beam
            )
    for r in (0.0, 0.001, 3.0, 11.99, 12.0):
        for offset in (-0.5, -0.001, 0.0, 0.001, 0.02, 0.5):
            assert jit.noisy_hit(r, offset, 12.0) == noise.noisy_hit(r, offset, 12.0)


def _composed(
    r: float, max_range: float, sigma: float, dropout: float, seed: int, step: int, beam: int
) -> float:
    """noisy_range from beam_dropped and noisy_hit, the way the kernel's draws table uses them."""
    if noise.beam_dropped(dropout, seed, step, beam):
        return math.inf
    if r > max_range or not sigma > 0.0:
        return r
    return noise.noisy_hit(r, sigma * noise.gaussian(seed, noise.RANGE, step, beam), max_range)


def test_noisy_range_is_beam_dropped_then_noisy_hit() -> None:
    for k in range(2000):
        seed, step, beam = (k * 7919) % (1 << 32), k // 13, k % 360
        r = (k % 140) / 10.0  # 0 .. 13.9 m: hits, hits near 0 and near 12, misses
        for sigma, dropout in ((0.0, 0.0), (0.0, 0.02), (0.02, 0.0), (0.02, 0.02), (0.5, 0.3)):
            args = (r, 12.0, sigma, dropout, seed, step, beam)
            want = _composed(*args)
            assert noise.noisy_range(*args) == want
            assert jit.noisy_range(*args) == want


def _mul32_narrow(x: int, c: int) -> int:
    """(x * c) mod 2**32 with no product above 2**48: the form the draws were defined by."""
    return ((x * (c & 0xFFFF)) + (((x * (c >> 16)) & 0xFFFF) << 16)) & 0xFFFFFFFF


def test_the_wrapping_product_gives_the_draws_of_the_narrow_one() -> None:
    # the compiled int64 product wraps past 2**63; its low 32 bits must not change a draw
    words = [0, 1, 2**16 - 1, 2**16, 2**31 - 1, 2**31, 2**32 - 1]
    words += [(k * 2654435761) % 2**32 for k in range(3000)]
    for c in (0x7FEB352D, 0x846CA68B, 2**32 - 1):
        for x in words:
            want = _mul32_narrow(x, c)
            assert noise._mul32(x, c) == want
            assert jit._noise_mul32(x, c) == want
    for x in words:
        assert jit._noise_hash32(x) == noise.hash32(x)


def test_a_noisy_lidar_drops_its_share_of_beams_and_keeps_ranges_in_bounds() -> None:
    out = [noise.noisy_range(5.0, 12.0, 0.02, 0.02, 3, k // 360, k % 360) for k in range(N)]
    dropped = sum(math.isinf(r) for r in out) / N
    assert dropped == pytest.approx(0.02, abs=0.003)
    hits = [r for r in out if math.isfinite(r)]
    assert statistics.pstdev(hits) == pytest.approx(0.02, rel=0.03)
    assert noise.noisy_range(13.0, 12.0, 0.5, 0.0, 3, 0, 0) == 13.0  # a miss stays a miss
    assert noise.noisy_range(0.001, 12.0, 0.5, 0.0, 3, 0, 0) >= 0.0


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [({"range_sigma": -0.1}, "Noise: `range_sigma` must be"),
     ({"pose_sigma": math.nan}, "Noise: `pose_sigma` must be"),
     ({"dropout": 1.0}, "Noise: `dropout` must be a probability in [0, 1); got 1.0"),
     ({"dropout": -0.01}, "Noise: `dropout` must be a probability in [0, 1); got -0.01"),
     ({"seed": -1}, "Noise: `seed` must be an integer in [0, 2**32); got -1"),
     ({"seed": 1.5}, "Noise: `seed` must be an integer in [0, 2**32); got 1.5")],
)  # fmt: skip
def test_bad_noise_is_named(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(ValueError) as err:
        Noise(**kwargs)  # type: ignore[arg-type]
    assert str(err.value).startswith(message)


def test_silent_noise_is_silent() -> None:
    assert Noise().silent and not Noise(dropout=0.02).silent
