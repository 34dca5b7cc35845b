"""Shared fixtures. The BARN worlds ship with the package (vopf_study/scenes/data/)."""

from __future__ import annotations

from pathlib import Path

import pytest
from _study_files import PAPER_R

from vopf_study import SEC_3_4, paper_figure2
from vopf_study.optimize.problem import Setting
from vopf_study.scenes.bundled import bundled_path

REPO = Path(__file__).resolve().parents[1]
BARN = bundled_path("barn")


@pytest.fixture(scope="session")
def barn_path() -> Path:
    if not BARN.is_file():
        pytest.fail(f"the bundled BARN scenes are missing: expected the file {BARN}")
    return BARN


@pytest.fixture(scope="module")
def paper_setting() -> Setting:
    """Section 3.4's rollout setting: the paper's figure 2 scene, radius 0.35 m, margin 0.75 R."""
    return Setting([paper_figure2()], PAPER_R, 0.75 * PAPER_R, SEC_3_4)
