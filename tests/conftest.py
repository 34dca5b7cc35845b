"""Shared fixtures. The BARN worlds ship with the package (vopf_study/scenes/data/)."""

from __future__ import annotations

from pathlib import Path

import pytest

from vopf_study.scenes.bundled import bundled_path

REPO = Path(__file__).resolve().parents[1]
BARN = bundled_path("barn")


@pytest.fixture(scope="session")
def barn_path() -> Path:
    if not BARN.is_file():
        pytest.fail(f"the bundled BARN scenes are missing: expected the file {BARN}")
    return BARN
