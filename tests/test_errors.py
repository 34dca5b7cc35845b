"""One clear error for every bad input: each case of tests/error_cases.py (docs/errors.md).

Every case exits with status 2 and prints exactly one line, ``vopf: error: ...``,
naming what is wrong, where, what was expected and what was found; no traceback.
A bad input leaves no output behind: no run directory (but for a full disk during
a run, which leaves a resumable one), no table, no temporary file.
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from error_cases import CASES, REPO, Case, markdown_rows, run_case

ERRORS_MD = REPO / "docs" / "errors.md"


def _pattern(message: str, d: Path) -> re.Pattern[str]:
    text = re.escape(message.replace("{D}", str(d)).replace("{REPO}", str(REPO)))
    return re.compile(text.replace(re.escape("{*}"), ".*"))


@pytest.mark.parametrize("case", CASES, ids=[c.id for c in CASES])
def test_bad_input_gives_one_clear_line(case: Case, tmp_path: Path) -> None:
    before = {p.name for p in tmp_path.iterdir()}
    code, err = run_case(case, tmp_path)
    lines = err.strip().splitlines()
    assert code == 2, err
    assert len(lines) == 1 and lines[0].startswith("vopf: error: "), err
    assert "Traceback" not in err
    got = lines[0].removeprefix("vopf: error: ")
    assert _pattern(case.message, tmp_path).fullmatch(got), f"\n got: {got}\nwant: {case.message}"
    # nothing half-written: no temporary file anywhere under the scratch folder
    assert not [p for p in tmp_path.rglob("*.tmp")]
    if case.group in ("study file", "scene file", "table file"):
        made = {p.name for p in tmp_path.iterdir()} - before
        assert not made & {"out", "val"}, f"a bad input left an output behind: {made}"
    if case.id == "export-disk-full":
        assert not (tmp_path / "t.json").exists()
    if case.id == "run-disk-full":
        assert (tmp_path / "out" / "run.json").exists()  # resumable once there is room


def test_docs_errors_md_lists_every_case_with_its_message() -> None:
    text = ERRORS_MD.read_text(encoding="utf-8")
    rows = [line for line in text.splitlines() if line.startswith("| `")]
    assert rows == markdown_rows(), "docs/errors.md is stale: python tests/error_cases.py"
