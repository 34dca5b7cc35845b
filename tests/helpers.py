"""Test helpers: the table schema check every written table goes through; scenes."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

import jsonschema

from vopf_runtime import table_schema
from vopf_study import Scene

_VALIDATOR = jsonschema.Draft202012Validator(table_schema())
jsonschema.Draft202012Validator.check_schema(table_schema())


def assert_schema_valid(doc: Any) -> None:
    """Fail with every schema violation of a table document (a dict, text or a file)."""
    if isinstance(doc, os.PathLike):
        doc = json.loads(Path(doc).read_text("utf-8"))
    elif isinstance(doc, (str, bytes)):
        doc = json.loads(doc)
    errors = sorted(_VALIDATOR.iter_errors(doc), key=lambda e: list(e.path))
    assert not errors, "\n".join(f"{list(e.path)}: {e.message}" for e in errors)


def schema_errors(doc: Any) -> list[str]:
    return [e.message for e in _VALIDATOR.iter_errors(doc)]


def ring_with_gap(gap: float, *, ring: float = 2.0, r: float = 0.15) -> Scene:
    """Start at the centre of a closed ring of overlapping discs; one gap of ``gap`` [m]
    between the surfaces of the two discs at angles +-phi; the goal outside, beyond it."""
    phi = math.asin((gap + 2.0 * r) / (2.0 * ring))  # their centres are gap + 2r apart
    n = int((2.0 * math.pi - 2.0 * phi) / 0.1) + 1  # 0.2 m apart on the ring: they overlap
    angles = [phi + k * (2.0 * math.pi - 2.0 * phi) / n for k in range(n + 1)]
    discs = tuple((ring * math.cos(a), ring * math.sin(a), r) for a in angles)
    return Scene("ring-gap", (0.0, 0.0), (ring + 2.0, 0.0), discs)
