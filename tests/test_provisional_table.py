"""studies/make_provisional_table.py reruns to the shipped default table."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
from helpers import assert_schema_valid

from vopf_runtime import default_table, load_table

REPO = Path(__file__).resolve().parents[1]
SCRIPT = REPO / "studies" / "make_provisional_table.py"


def test_the_study_script_reproduces_the_shipped_table(tmp_path: Path) -> None:
    shipped = default_table()
    if not shipped.generator.description.startswith("PROVISIONAL"):
        pytest.skip("the shipped table is no longer the provisional one this script makes")
    spec = importlib.util.spec_from_file_location("make_provisional_table", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["make_provisional_table"] = module
    spec.loader.exec_module(module)
    out = tmp_path / "table.json"
    assert module.main(["--out", str(out), "--created", "2026-01-01T00:00:00Z"]) == 0
    assert_schema_valid(out)
    made = load_table(out)
    assert made.content_sha256 == shipped.content_sha256
    assert made.robots == shipped.robots
    assert made.generator.config_sha256 == module.config_sha256(module.CONFIG)
