"""The runtime's errors, and how a found value is described in their messages.

Standard library only.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

__all__ = ["TableError", "describe"]


class TableError(ValueError):
    """A parameter table that cannot be used: malformed, inconsistent, or lacking an entry.

    ``field`` is the path of the offending field (``robots[2].steps[3].lambda``,
    or ``""`` for the document as a whole) and ``source`` where the table came
    from (a file path, ``"<bytes>"``, ``"<mapping>"``).
    """

    def __init__(self, message: str, *, field: str = "", source: str = "") -> None:
        super().__init__(message)
        self.field = field
        self.source = source


def describe(value: Any) -> str:
    """What was found, in JSON's words."""
    if value is None:
        return "null"
    if isinstance(value, bool):
        return f"{'true' if value else 'false'} (a boolean)"
    if isinstance(value, (int, float)):
        return f"{value!r} (a number)"
    if isinstance(value, str):
        text = value if len(value) <= 40 else value[:37] + "..."
        return f"{text!r} (a string)"
    if isinstance(value, Mapping):
        return f"an object with {len(value)} field(s)"
    if isinstance(value, (list, tuple)):
        return f"an array of {len(value)} item(s)"
    return f"a {type(value).__name__}"
