"""The repository stands on its own: no tracked file reads or names data beside the checkout."""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
# a parent folder named shared (../, ../../, ...), its data/ folder, or such a path built
# of the quoted parts shared and data with pathlib; this file spells none of them literally
OUTSIDE = re.compile(r"\.\./+shared\b|\bshared/data\b|[\"']shared[\"']\s*/\s*[\"']data[\"']")


def tracked_files() -> list[Path]:
    if shutil.which("git") is None:
        pytest.fail("git is needed to list the tracked files (git ls-files); it is not on PATH")
    proc = subprocess.run(["git", "ls-files", "-z"], cwd=REPO, capture_output=True, check=False)
    if proc.returncode != 0:
        pytest.fail(
            f"`git ls-files` failed in {REPO} (expected a git checkout): "
            f"{proc.stderr.decode(errors='replace').strip()}"
        )
    return [REPO / name for name in proc.stdout.decode().split("\0") if name]


def test_no_tracked_file_names_data_outside_the_repository():
    files = tracked_files()
    assert len(files) > 100 and REPO / "README.md" in files
    found = []
    for path in files:
        if not path.is_file():
            continue  # deleted in the work tree, not yet committed
        text = path.read_bytes().decode("utf-8", errors="replace")
        for number, line in enumerate(text.splitlines(), 1):
            if OUTSIDE.search(line):
                found.append(f"{path.relative_to(REPO)}:{number}: {line.strip()[:100]}")
    assert not found, "tracked files name data outside the repository:\n" + "\n".join(found)


# the old references, spelt with {S} so that this file does not match itself
@pytest.mark.parametrize(
    "line",
    [
        "vopf validate --scenes ../{S}/data/barn/barn-200.json",
        'file = "../../{S}/data/barn/barn-200.json"',
        'BARN = REPO.parent / "{S}" / "data" / "barn" / "barn-200.json"',
        "the BARN scenes live beside the checkout, in `../{S}/`",
    ],
)
def test_the_pattern_catches_the_old_references(line):
    assert OUTSIDE.search(line.replace("{S}", "sha" + "red"))
    assert not OUTSIDE.search(line.replace("{S}", "vopf_study"))
