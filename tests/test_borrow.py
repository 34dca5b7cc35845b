"""The rollout's borrowed arrays: views of the same memory, without a reference count."""

from __future__ import annotations

import numpy as np
from numba import njit

from vopf_study.engine._borrow import borrowed, hold


@njit(cache=False)
def _write_through(n: int) -> tuple[float, float, int, int]:
    owned = np.zeros((n, 3))
    view = borrowed(owned)
    for i in range(n):  # written through the view, read through the owner
        view[i, 1] = 2.0 * i
    row = view[n - 1]  # a row of a view: a view of the same memory
    row[2] = -1.0
    total = owned[:, 1].sum()
    hold(owned)
    return total, owned[n - 1, 2], view.shape[0], view.strides[0]


@njit(cache=False)
def _sliced(a: np.ndarray) -> float:
    view = borrowed(a)[1:4]  # a slice of a borrowed argument
    view[:] = 7.0
    return a.sum()


def test_a_borrowed_view_is_the_same_memory_shape_and_strides() -> None:
    total, corner, rows, stride = _write_through(5)
    assert total == 2.0 * (0 + 1 + 2 + 3 + 4)
    assert corner == -1.0
    assert rows == 5 and stride == 3 * 8


def test_a_borrowed_argument_writes_the_callers_array() -> None:
    a = np.zeros(6)
    assert _sliced(a) == 21.0
    assert np.array_equal(a, [0.0, 7.0, 7.0, 7.0, 0.0, 0.0])
