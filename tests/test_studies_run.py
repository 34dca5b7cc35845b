"""`vopf run` and `vopf reproduce` end to end on small studies; seeds; run directories."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import numpy as np
import pytest
from _study_files import PARETO, SWEEP, write

from vopf_study.cli.main import main
from vopf_study.cli.run import default_studies_dir
from vopf_study.runs.execute import run_study
from vopf_study.studies.config import load_study


def _run(tmp_path: Path, text: str, out: str, *extra: str) -> tuple[int, Path]:
    study = write(tmp_path, f"{out}.toml", text)
    rc = main(["run", str(study), "--out", str(tmp_path / out), *extra])
    return rc, tmp_path / out


def _fronts(run_dir: Path) -> list[tuple[float, ...]]:
    with open(run_dir / "csv" / "r035_algorithm_1.csv", newline="") as fh:
        return [tuple(float(x) for x in row.values()) for row in csv.DictReader(fh)]


def test_sweep_study_end_to_end(tmp_path: Path) -> None:
    rc, d = _run(tmp_path, SWEEP, "sweep")
    assert rc == 0
    for name in ("study.toml", "config.json", "run.json", "results.json", "complete",
                 "csv/d040_lambda.csv", "csv/d040_lambda_eta.csv", "figures/figure_5.png",
                 "figures/figure_3.png", "figures/figure_6.png"):  # fmt: skip
        assert (d / name).is_file(), name
    assert (d / "figures" / "figure_5.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    res = json.loads((d / "results.json").read_text())
    case = res["cases"][0]
    # 19 values of lam: 0.05 ... 0.95; the 0.4 m robot's optimum is at 0.65 (paper 0.64)
    assert case["lambda_opt"] == pytest.approx(0.65)
    assert case["F_opt"] == pytest.approx(case["d"] + case["alphapath"])
    assert case["min_safe"] > -0.05
    assert case["lambda_eta"]["candidates"] == 19 * 11
    assert case["lambda_eta"]["F_opt"] <= case["F_opt"] + 1e-12  # the grid holds eta = 1
    assert res["sensitivity"][0]["changes"] == {"window": "a-to-b"}
    run = json.loads((d / "run.json").read_text())
    assert run["seed"] == 3 and run["package_version"] and "timings" in run
    assert run["config_sha256"] == json.loads((d / "config.json").read_text())["sha256"]
    complete = json.loads((d / "complete").read_text())
    assert "results.json" in complete["files"] and "run.json" in complete["files"]
    rows = list(csv.DictReader(open(d / "csv" / "d040_lambda.csv")))
    assert len(rows) == 19 and float(rows[12]["lambda"]) == pytest.approx(0.65)


def test_pareto_study_end_to_end_and_seeds(tmp_path: Path) -> None:
    rc, a = _run(tmp_path, PARETO, "a")
    assert rc == 0
    res = json.loads((a / "results.json").read_text())
    robot = res["robots"][0]
    assert robot["robot_radius"] == 0.35 and robot["safety_margin"] == 0.2625
    assert robot["grid_evaluations"] == 3 * 25 * 25
    assert robot["evaluations"] <= 30 * 8 and robot["evaluations"] > 30 * 6
    assert robot["per_level"]["evaluations"] <= robot["evaluations"]
    assert [f["step_size"] for f in robot["fronts"]] == pytest.approx([0.35 / 3, 0.7 / 3, 0.35])
    for f in robot["fronts"]:
        assert len(f["points"]) >= 2  # a front at every step level
        # a smoke-sized run (240 evaluations): the hypervolume's quality is tested in
        # test_studies_grid.py at a size where it means something
        assert 0.0 < f["hypervolume_ratio_to_grid"] < 2.0
        d = [p["d"] for p in f["points"]]
        a_ = [p["alphapath"] for p in f["points"]]
        assert d == sorted(d) and a_ == sorted(a_, reverse=True)  # a trade-off, non-dominated
    pareto = json.loads((a / "pareto.json").read_text())
    assert pareto["format"] == "vopf-pareto/1"
    assert len(pareto["robots"][0]["steps"]) == 3
    for name in ("figure_8.png", "figure_9.png", "hypervolume_r035.png"):
        assert (a / "figures" / name).is_file()
    # the same seed gives the same fronts, byte for byte; another seed does not
    rc, b = _run(tmp_path, PARETO, "b")
    assert rc == 0
    assert (a / "csv" / "r035_algorithm_1.csv").read_bytes() == (
        b / "csv" / "r035_algorithm_1.csv"
    ).read_bytes()
    assert (a / "pareto.json").read_bytes() == (b / "pareto.json").read_bytes()
    rc, c = _run(tmp_path, PARETO, "c", "--seed", "6")
    assert rc == 0
    assert _fronts(a) != _fronts(c)
    assert json.loads((c / "run.json").read_text())["seed"] == 6


def test_existing_directory_is_refused_without_force(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    rc, d = _run(tmp_path, SWEEP, "again")
    assert rc == 0
    stamp = (d / "run.json").read_text()
    rc, _ = _run(tmp_path, SWEEP, "again")
    assert rc == 2
    assert "directory exists; use --force" in capsys.readouterr().err
    assert (d / "run.json").read_text() == stamp
    (d / "stale.txt").write_text("old")
    rc, _ = _run(tmp_path, SWEEP, "again", "--force")
    assert rc == 0 and not (d / "stale.txt").exists() and (d / "complete").is_file()
    other = tmp_path / "not_a_run"
    other.mkdir()
    (other / "precious.txt").write_text("keep")
    rc = main(["run", str(tmp_path / "again.toml"), "--out", str(other), "--force"])
    assert rc == 2 and (other / "precious.txt").read_text() == "keep"
    assert "not a vopf output directory" in capsys.readouterr().err
    # an interrupted run (no run.json, no complete) may be replaced with --force
    (d / "run.json").unlink()
    (d / "complete").unlink()
    rc, _ = _run(tmp_path, SWEEP, "again", "--force")
    assert rc == 0 and (d / "complete").is_file()


def test_bad_study_file_is_one_line_exit_2(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    rc, d = _run(tmp_path, PARETO.replace("n_gen = 8", "n_gen = -1"), "bad")
    err = capsys.readouterr().err
    assert rc == 2 and not d.exists()
    assert err.startswith("vopf: error: ") and "`nsga.n_gen` must be an integer >= 1" in err
    assert err.count("\n") == 1


def test_no_progress_lines_when_not_a_terminal(tmp_path: Path, capsys) -> None:  # type: ignore[no-untyped-def]
    rc, _ = _run(tmp_path, PARETO.replace("n_gen = 8", "n_gen = 2"), "quiet")
    assert rc == 0
    assert capsys.readouterr().err == ""


def test_progress_lines_on_a_terminal(tmp_path: Path) -> None:
    import io

    from vopf_study.runs.progress import Progress

    class Tty(io.StringIO):
        def isatty(self) -> bool:
            return True

    stream = Tty()
    study = load_study(write(tmp_path, "p.toml", PARETO.replace("n_gen = 8", "n_gen = 3")))
    run_study(study, tmp_path / "p", progress=Progress(stream))
    text = stream.getvalue()
    assert "tiny_pareto r035 algorithm-1: " in text and "/3 [" in text and "gen/s" in text  # tqdm
    assert "feasible" in text and "min d" in text and "tiny_pareto: figures\n" in text


def test_reproduce_small(tmp_path: Path) -> None:
    """`vopf reproduce` on shrunken copies of the paper studies: the keys other programs read."""
    folder = tmp_path / "studies"
    folder.mkdir()
    src = default_studies_dir()
    shrink = {
        "paper_3_2.toml": [],  # already a second: keep the paper's 0.01 grid of lambda
        "paper_3_3.toml": [("lambda_count = 99", "lambda_count = 19"),
                           ("eta_count = 101", "eta_count = 11")],
        "paper_3_4.toml": [("pop_size = 800", "pop_size = 20"), ("n_gen = 145", "n_gen = 5"),
                           ("step_levels = 10", "step_levels = 2"),
                           ("lambda_count = 197", "lambda_count = 11"),
                           ("eta_count = 241", "eta_count = 11")],
    }  # fmt: skip
    for name, subs in shrink.items():
        text = (src / name).read_text()
        for old, new in subs:
            assert old in text
            text = text.replace(old, new)
        (folder / name).write_text(text)
    out = tmp_path / "rep"
    assert main(["reproduce", "--studies", str(folder), "--out", str(out)]) == 0
    rep = json.loads((out / "reproduction.json").read_text())
    keys32 = {"robot_diameter", "step_size", "safety_margin", "eta", "lambda_opt", "F_opt",
              "min_safe"}  # fmt: skip
    assert [c["robot_diameter"] for c in rep["sec_3_2"]] == [0.3, 0.4]
    assert all(keys32 <= set(c) for c in rep["sec_3_2"])
    # the known answer: 0.63 on the 0.01 grid, the paper's 0.64 within one grid step
    assert rep["sec_3_2"][1]["lambda_opt"] == pytest.approx(0.63, abs=1e-9)
    for c in rep["sec_3_3"]:
        assert {"robot_diameter", "step_size", "safety_margin", "lambda_only", "lambda_eta"} <= set(
            c
        )
        assert set(c["lambda_only"]) >= {"lambda_opt", "F_opt", "min_safe"}
        assert set(c["lambda_eta"]) >= {"lambda_opt", "eta_opt", "F_opt", "min_safe"}
    # the 0.7 m robot's goal lies inside its margin: min_safe is set by the goal
    gap = np.hypot(0.5, 0.1)
    assert rep["sec_3_3"][0]["lambda_only"]["min_safe"] == pytest.approx(gap - 0.7, abs=1e-9)
    for r in rep["sec_3_4"]:
        assert {
            "robot_radius",
            "safety_margin",
            "evaluations",
            "grid_evaluations",
            "fronts",
        } <= set(r)
        for f in r["fronts"]:
            assert {"step_size", "hypervolume_ratio_to_grid", "points"} <= set(f)
            for p in f["points"]:
                assert {"lambda", "eta", "d", "alphapath"} <= set(p)
    f8 = rep["sec_3_4_figure_8"]
    assert f8["candidates"] == 9 * 5 and 0 < f8["reached"] <= 45 and f8["step_size"] == 0.245
    md = (out / "REPORT.md").read_text()
    assert "| 3.2 | 0.4 m robot" in md and "0.64" in md
    assert "## Sensitivity of the 3.3 optimum" in md and "## What did not reproduce" in md
    for name in ("figure_3", "figure_5", "figure_6", "figure_7", "figure_8", "figure_9"):
        assert (out / "figures" / f"{name}.png").is_file(), name
    # a second reproduce into the same folder is refused, --force replaces it
    assert main(["reproduce", "--studies", str(folder), "--out", str(out)]) == 2
    shutil.rmtree(out / "runs")
    assert main(["reproduce", "--studies", str(folder), "--out", str(out), "--force"]) == 0
