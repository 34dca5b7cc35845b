"""Argument checks shared by both packages: one message style everywhere.

Every message names the parameter, what was expected and what was found, in the
manner of attrs' validators and scikit-learn's parameter validation.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from typing import Any


def _real(where: str, name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{where}: `{name}` must be a real number; got {value!r}")
    return float(value)


def finite(where: str, name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise naming ``name`` if it is not finite."""
    x = _real(where, name, value)
    if not math.isfinite(x):
        raise ValueError(f"{where}: `{name}` must be a finite number; got {x!r}")
    return x


def positive(where: str, name: str, value: Any) -> float:
    """A finite number > 0."""
    x = finite(where, name, value)
    if not x > 0.0:
        raise ValueError(f"{where}: `{name}` must be a finite number > 0; got {x!r}")
    return x


def non_negative(where: str, name: str, value: Any) -> float:
    """A finite number >= 0."""
    x = finite(where, name, value)
    if not x >= 0.0:
        raise ValueError(f"{where}: `{name}` must be a finite number >= 0; got {x!r}")
    return x


def point(where: str, name: str, value: Any) -> tuple[float, float]:
    """A 2-D point ``(x, y)`` of finite coordinates [m]."""
    try:
        n = len(value)
    except TypeError:
        raise ValueError(f"{where}: `{name}` must be a point (x, y); got {value!r}") from None
    if n != 2:
        raise ValueError(f"{where}: `{name}` must be a point (x, y) of 2 numbers; got {value!r}")
    return finite(where, f"{name}[0]", value[0]), finite(where, f"{name}[1]", value[1])


def discs(where: str, name: str, value: Any) -> tuple[tuple[float, float, float], ...]:
    """A sequence of ``(x, y, radius)`` discs, finite, radius >= 0 [m]."""
    if value is None:
        return ()
    try:
        rows: Sequence[Any] = list(value)
    except TypeError:
        raise ValueError(
            f"{where}: `{name}` must be a sequence of (x, y, radius) discs; got {value!r}"
        ) from None
    out = []
    for i, row in enumerate(rows):
        try:
            n = len(row)
        except TypeError:
            raise ValueError(
                f"{where}: `{name}[{i}]` must be a disc (x, y, radius); got {row!r}"
            ) from None
        if n != 3:
            raise ValueError(
                f"{where}: `{name}[{i}]` must be a disc (x, y, radius) of 3 numbers; got {row!r}"
            )
        x = finite(where, f"{name}[{i}][0]", row[0])
        y = finite(where, f"{name}[{i}][1]", row[1])
        r = finite(where, f"{name}[{i}][2]", row[2])
        if r < 0.0:
            raise ValueError(f"{where}: `{name}[{i}]` radius must be >= 0; got {r!r}")
        out.append((x, y, r))
    return tuple(out)
