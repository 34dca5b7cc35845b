"""Arrays without a reference count, for the rollout's loop.

numba counts a reference up and down, each an atomic operation, wherever its
reference-count pruning gives up: around calls that are not inlined (the escape's
steer, the landing check, the schedule), and at the array variables of functions
that are inlined into the rollout. An atomic operation waits for every store before
it, so the out-of-order core stops overlapping the moves' loops: ``perf`` of the
training rollout put 41 % of its samples on the two instructions after the
``lock`` of ``NRT_incref`` and ``NRT_decref`` (docs/performance.md).

:func:`borrowed` gives a view of an array without its memory's handle (numba's
``meminfo``, and the owning Python object): the counting functions skip a null
handle, with a test and no atomic operation. The view does not keep the memory
alive: its owner must outlive it. The rollout borrows the arrays it was given,
which its caller holds for the call, and the scratch it allocates, which it holds
in a tuple until it returns (:func:`hold`).
"""

from __future__ import annotations

from typing import Any

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def borrowed(typingctx: Any, array: Any) -> Any:
    """A view of ``array`` (the same data, shape and strides) without a handle."""
    if not isinstance(array, types.Array):
        return None

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        source = context.make_array(array)(context, builder, value=args[0])
        view = context.make_array(array)(context, builder)
        for name in ("nitems", "itemsize", "data", "shape", "strides"):
            setattr(view, name, getattr(source, name))
        view.meminfo = cgutils.get_null_value(view.meminfo.type)
        view.parent = cgutils.get_null_value(view.parent.type)
        return view._getvalue()

    return array(array), codegen


@intrinsic
def hold(typingctx: Any, owned: Any) -> Any:
    """Nothing, but a use of ``owned``: what is used here is alive until here."""

    def codegen(context: Any, builder: Any, signature: Any, args: Any) -> Any:
        return context.get_dummy_value()

    return types.none(owned), codegen
