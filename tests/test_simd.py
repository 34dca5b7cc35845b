"""The eight-lane compaction (vopf_study.engine._simd) against numpy's boolean indexing."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from numba import njit

from vopf_study.engine._simd import LANES, compress8, kept8


@njit(cache=True)
def _compact(src, start, flags, out):
    """src[start:start + len(flags)] where flags, packed into out: eights, then the rest."""
    n = flags.shape[0]
    k = 0
    t = 0
    while t + LANES <= n:
        compress8(out, k, src, start + t, flags, t)
        k += kept8(flags, t)
        t += LANES
    for s in range(t, n):
        out[k] = src[start + s]
        k += flags[s]
    return k


@settings(max_examples=200, deadline=None)
@given(
    n=st.integers(0, 70),
    start=st.integers(0, 9),
    density=st.floats(0.0, 1.0),
    seed=st.integers(0, 2**32 - 1),
)
def test_compress8_keeps_the_flagged_values_in_order(n, start, density, seed):
    rng = np.random.default_rng(seed)
    src = rng.normal(size=start + n + 3)
    src[rng.random(src.size) < 0.1] = np.inf  # any value, moved bit for bit
    flags = rng.random(n) < density
    out = np.full(n + 1, np.nan)
    k = _compact(src, start, flags, out)
    assert k == int(flags.sum())
    kept = src[start : start + n][flags]
    np.testing.assert_array_equal(out[:k].view(np.uint64), kept.view(np.uint64))


def test_kept8_counts_a_lane_set_whatever_its_byte():
    flags = np.zeros(16, dtype=np.bool_)
    flags[[0, 3, 7, 8, 15]] = True

    @njit
    def both(f):
        return kept8(f, 0), kept8(f, 8), kept8(f, 4)

    assert both(flags) == (3, 2, 2)


def test_the_kernel_packs_only_where_numba_compiles_for_avx512(monkeypatch):
    import llvmlite.binding as ll
    from numba.core import config

    from vopf_study.engine import _simd

    host = bool(ll.get_host_cpu_features().get("avx512f", False))
    monkeypatch.setattr(config, "CPU_NAME", None)
    assert _simd.compiles_for_avx512() is host
    monkeypatch.setattr(config, "CPU_NAME", "haswell")
    monkeypatch.setattr(config, "CPU_FEATURES", "")
    assert _simd.compiles_for_avx512() is False
    monkeypatch.setattr(config, "CPU_FEATURES", "+avx2,+avx512f,+fma")
    assert _simd.compiles_for_avx512() is True


def test_compress8_without_llvms_compress_keeps_the_same_values(monkeypatch):
    """Where LLVM predates llvm.experimental.vector.compress (19), compress8 is eight
    stores; the kernel does not pack then (PACKED), but the code must still compile and
    be right."""
    from vopf_study.engine import _simd

    monkeypatch.setattr(_simd, "NATIVE_COMPRESS", False)

    @njit  # compiled now, with the flag off (no cache)
    def compact(src, flags, out):
        k = 0
        t = 0
        while t + LANES <= flags.shape[0]:
            compress8(out, k, src, t, flags, t)
            k += kept8(flags, t)
            t += LANES
        return k

    rng = np.random.default_rng(3)
    src = rng.normal(size=64)
    flags = rng.random(64) < 0.5
    out = np.full(65, np.nan)
    k = compact(src, flags, out)
    assert k == int(flags.sum())
    np.testing.assert_array_equal(out[:k].view(np.uint64), src[flags].view(np.uint64))
    assert "vcompresspd" not in compact.inspect_asm(compact.signatures[0])
