"""Test helpers: the table schema check every written table goes through."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

import jsonschema

from vopf_runtime import table_schema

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
