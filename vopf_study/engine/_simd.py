"""Eight lanes at once where the compiler will not: a compaction by AVX-512's compress.

:func:`compress8` packs the flagged lanes of eight doubles through LLVM's generic
``llvm.experimental.vector.compress``: one ``vcompresspd`` (its register form) where the
code is compiled for AVX-512, a sequence of shuffles and stores elsewhere, which is
slower than a scalar loop (0.71x per training move, compiled for ``haswell``:
docs/performance.md). :data:`PACKED` says whether numba compiles for AVX-512 with an
LLVM that has the intrinsic (19 or later); the kernel packs only then.
"""

from __future__ import annotations

from typing import Any

import llvmlite.binding as ll
from llvmlite import ir
from numba import types
from numba.core import cgutils, config
from numba.extending import intrinsic

# llvm.experimental.vector.compress came with LLVM 19; before it, compress8 is eight
# stores (correct, not faster than the kernel's scalar loop, so PACKED is then off)
NATIVE_COMPRESS = ll.llvm_version_info >= (19,)


def compiles_for_avx512() -> bool:
    """Whether numba compiles for a CPU with AVX-512F: the host's features, or with
    ``NUMBA_CPU_NAME`` set, those ``NUMBA_CPU_FEATURES`` lists."""
    if config.CPU_NAME is None:
        return bool(ll.get_host_cpu_features().get("avx512f", False))
    return "+avx512f" in (config.CPU_FEATURES or "").split(",")


PACKED = NATIVE_COMPRESS and compiles_for_avx512()  # frozen in; numba's cache is per CPU
LANES = 8
_F64 = ir.VectorType(ir.DoubleType(), LANES)
_I8 = ir.VectorType(ir.IntType(8), LANES)
_MASK = ir.VectorType(ir.IntType(1), LANES)


def _contiguous(a: Any, dtype: Any) -> bool:
    return isinstance(a, types.Array) and a.ndim == 1 and a.layout == "C" and a.dtype == dtype


def _lane_pointer(context: Any, builder: Any, aryty: Any, value: Any, index: Any) -> Any:
    ary = context.make_array(aryty)(context, builder, value=value)
    return builder.gep(ary.data, [index])


def _mask(context: Any, builder: Any, aryty: Any, value: Any, index: Any) -> Any:
    ptr = _lane_pointer(context, builder, aryty, value, index)
    lanes = builder.load(builder.bitcast(ptr, _I8.as_pointer()), align=1, typ=_I8)
    return builder.icmp_unsigned("!=", lanes, ir.Constant(_I8, None))


@intrinsic
def kept8(typingctx: Any, flags: Any, j: Any) -> Any:
    """How many of ``flags[j:j + 8]`` (booleans) are set."""
    if not _contiguous(flags, types.boolean) or not isinstance(j, types.Integer):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        mask = _mask(context, builder, flags, args[0], args[1])
        bits = builder.bitcast(mask, ir.IntType(LANES))
        count = builder.ctpop(bits)
        return builder.zext(count, context.get_value_type(types.intp))

    return types.intp(flags, j), codegen


@intrinsic
def compress8(typingctx: Any, dst: Any, k: Any, src: Any, i: Any, flags: Any, j: Any) -> Any:
    """Write the lanes of ``src[i:i + 8]`` whose ``flags[j:j + 8]`` are set, in order, to
    ``dst[k:]``; ``dst[k:k + 8]`` must lie in ``dst`` (the lanes past the kept ones are
    written too, with values of no meaning)."""
    if not (_contiguous(dst, types.float64) and _contiguous(src, types.float64)):
        return None
    if not _contiguous(flags, types.boolean):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        dst_v, k_v, src_v, i_v, flags_v, j_v = args
        source = _lane_pointer(context, builder, src, src_v, i_v)
        lanes = builder.load(builder.bitcast(source, _F64.as_pointer()), align=8, typ=_F64)
        mask = _mask(context, builder, flags, flags_v, j_v)
        target = _lane_pointer(context, builder, dst, dst_v, k_v)
        if not NATIVE_COMPRESS:  # lane l at the count of set lanes before it
            at = ir.Constant(ir.IntType(64), 0)
            for lane in range(LANES):
                value = builder.extract_element(lanes, ir.Constant(ir.IntType(32), lane))
                builder.store(value, builder.gep(target, [at]))
                kept = builder.extract_element(mask, ir.Constant(ir.IntType(32), lane))
                at = builder.add(at, builder.zext(kept, ir.IntType(64)))
            return context.get_dummy_value()
        fn = cgutils.get_or_insert_function(
            builder.module,
            ir.FunctionType(_F64, [_F64, _MASK, _F64]),
            "llvm.experimental.vector.compress.v8f64",
        )
        packed = builder.call(fn, [lanes, mask, ir.Constant(_F64, ir.Undefined)])
        builder.store(packed, builder.bitcast(target, _F64.as_pointer()), align=8)
        return context.get_dummy_value()

    return types.none(dst, k, src, i, flags, j), codegen
