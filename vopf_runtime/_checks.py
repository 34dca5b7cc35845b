"""Argument checks shared by both packages: one message style everywhere.

Every message names the parameter, what was expected and what was found, in the
manner of attrs' validators and scikit-learn's parameter validation.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence, Set
from typing import Any

COORD_MAX = 1e150  # [m] largest coordinate magnitude: beyond it a squared distance overflows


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


def coordinate(where: str, name: str, value: Any) -> float:
    """A finite coordinate [m] of magnitude at most :data:`COORD_MAX`."""
    x = finite(where, name, value)
    if not abs(x) <= COORD_MAX:
        raise ValueError(
            f"{where}: `{name}` must be a coordinate within +-{COORD_MAX:g} m (distances "
            f"beyond it overflow); got {x!r}"
        )
    return x


def _pair(where: str, name: str, value: Any, size: int, what: str) -> tuple[Any, ...]:
    """The ``size`` entries of a sequence-like ``value``, or a ValueError naming ``name``."""
    if isinstance(value, (str, bytes, bytearray, Mapping, Set)):
        raise ValueError(f"{where}: `{name}` must be {what}; got {value!r:.80}")
    try:
        n = len(value)
    except TypeError:
        raise ValueError(f"{where}: `{name}` must be {what}; got {value!r:.80}") from None
    if n != size:
        raise ValueError(f"{where}: `{name}` must be {what} of {size} numbers; got {value!r:.80}")
    try:
        return tuple(value[i] for i in range(size))
    except Exception:  # an odd container: indexing fails in its own way
        raise ValueError(f"{where}: `{name}` must be {what}; got {value!r:.80}") from None


def point(where: str, name: str, value: Any) -> tuple[float, float]:
    """A 2-D point ``(x, y)`` of finite coordinates [m], each within :data:`COORD_MAX`."""
    x, y = _pair(where, name, value, 2, "a point (x, y)")
    return coordinate(where, f"{name}[0]", x), coordinate(where, f"{name}[1]", y)


def discs(where: str, name: str, value: Any) -> tuple[tuple[float, float, float], ...]:
    """A sequence of ``(x, y, radius)`` discs, finite, radius >= 0 [m]."""
    if value is None:
        return ()
    if isinstance(value, (str, bytes, bytearray, Mapping)):
        raise ValueError(
            f"{where}: `{name}` must be a sequence of (x, y, radius) discs; got {value!r:.80}"
        )
    try:
        rows: Sequence[Any] = list(value)
    except TypeError:
        raise ValueError(
            f"{where}: `{name}` must be a sequence of (x, y, radius) discs; got {value!r}"
        ) from None
    out = []
    for i, row in enumerate(rows):
        x, y, r = _pair(where, f"{name}[{i}]", row, 3, "a disc (x, y, radius)")
        x = coordinate(where, f"{name}[{i}][0]", x)
        y = coordinate(where, f"{name}[{i}][1]", y)
        r = coordinate(where, f"{name}[{i}][2]", r)
        if r < 0.0:
            raise ValueError(f"{where}: `{name}[{i}]` radius must be >= 0; got {r!r}")
        out.append((x, y, r))
    return tuple(out)
