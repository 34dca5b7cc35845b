"""Shared fixtures. The BARN data lives beside the checkout, in ../shared/."""

from __future__ import annotations

from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
BARN = REPO.parent / "shared" / "data" / "barn" / "barn-200.json"


@pytest.fixture(scope="session")
def barn_path() -> Path:
    if not BARN.exists():
        pytest.fail(f"the BARN scenes are expected at {BARN} (../shared/ beside the checkout)")
    return BARN
