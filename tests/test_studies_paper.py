"""The paper's sections 3.2 and 3.3 as shipped (about a second each): the numbers REPORT.md states."""

from __future__ import annotations

import numpy as np
import pytest

from vopf_study.cli.run import default_studies_dir
from vopf_study.studies.compute import run_sweep_study
from vopf_study.studies.config import load_study
from vopf_study.studies.results import sweep_json

GAP = float(np.hypot(0.5, 0.1))  # goal (2, 1) to the obstacle (1.5, 1.1) [m]


def _run(name: str) -> dict:  # type: ignore[type-arg]
    return sweep_json(run_sweep_study(load_study(default_studies_dir() / f"{name}.toml")))


def test_section_3_2_as_shipped() -> None:
    res = _run("paper_3_2")
    by = {c["robot_diameter"]: c for c in res["cases"]}
    # the 0.4 m robot: the paper's 0.64 within one step of the 0.01 grid
    assert by[0.4]["lambda_opt"] == pytest.approx(0.63)
    assert by[0.4]["min_safe"] == pytest.approx(0.0029, abs=5e-4)  # just outside the margin
    assert by[0.3]["lambda_opt"] == pytest.approx(0.52)


def test_section_3_3_as_shipped() -> None:
    res = _run("paper_3_3")
    d070 = next(c for c in res["cases"] if c["label"] == "d070")
    assert d070["lambda_only"]["lambda_opt"] == pytest.approx(0.86)  # paper 0.8
    assert (d070["lambda_eta"]["lambda_opt"], d070["lambda_eta"]["eta_opt"]) == pytest.approx(
        (0.95, 5.75)
    )  # paper (0.6, 5.15)
    # the goal lies inside radius + margin: min_safe is the goal's, whatever lam and eta
    assert d070["lambda_only"]["min_safe"] == pytest.approx(GAP - 0.7, abs=1e-12)
    assert d070["lambda_eta"]["min_safe"] == pytest.approx(GAP - 0.7, abs=1e-12)
    assert d070["lambda_eta"]["F_opt"] < d070["lambda_only"]["F_opt"]
    v = {s["label"]: s for s in res["sensitivity"]}
    assert v["baseline"]["lambda_opt"] == d070["lambda_opt"]
    # moving the goal out of the margin gives the paper's lambda = 0.8 for lambda alone
    assert v["goal-outside-margin"]["lambda_opt"] == pytest.approx(0.80)
    # every position is within rho0 = 2 m of the obstacle: window "path" = "influence"
    assert v["window-path"]["lambda_eta"] == v["baseline"]["lambda_eta"]
    assert v["window-a-to-b"]["lambda_eta"]["lambda_opt"] == pytest.approx(0.75)
