"""`vopf export`: a Pareto study's run directory becomes a table the runtime loads."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

import vopf_runtime
from vopf_study.cli.main import main


def _pareto_run(tmp_path, complete=True):
    run = tmp_path / "run"
    run.mkdir()
    doc = {
        "format": "vopf-pareto/1",
        "study": "t",
        "objectives": ["d", "alphapath"],
        "robots": [
            {
                "label": "d04",
                "robot_diameter": 0.4,
                "safety_margin": 0.2,
                "steps": [
                    {"step_size": s, "points": [
                        {"lambda": 0.5, "eta": 1.0 + s, "d": 1.0, "alphapath": 2.0},
                        {"lambda": 0.6, "eta": 2.0 + s, "d": 2.0, "alphapath": 0.5},
                        {"lambda": 0.7, "eta": 3.0, "d": 3.0, "alphapath": 3.0},
                    ]}
                    for s in (0.02, 0.1, 0.2)
                ],
            }
        ],
    }  # fmt: skip
    (run / "pareto.json").write_text(json.dumps(doc))
    (run / "run.json").write_text(json.dumps({"config_sha256": "ab" * 32, "seed": 3}))
    if complete:
        (run / "complete").write_text("")
    return run


def test_export_writes_a_table_the_runtime_loads(tmp_path, capsys):
    run = _pareto_run(tmp_path)
    out = tmp_path / "table.json"
    assert main(["export", str(run), "--policy", "min-F", "--out", str(out)]) == 0
    table = vopf_runtime.load_table(out)
    assert table.diameters == (0.4,)
    p = table.lookup(0.1)
    # min-F: F = d + alphapath: 3.0 against 2.5 -> the second point; the dominated third is dropped
    assert (p.lam, p.eta) == (0.6, 2.1)
    assert len(table.robot(0.4).steps[0].pareto) == 2
    assert table.generator.seed == 3
    assert main(["export", str(run), "--policy", "safest", "--out", str(out), "--force"]) == 0
    assert vopf_runtime.load_table(out).lookup(0.1).lam == 0.5


@pytest.mark.parametrize(
    ("setup", "message"),
    [
        (lambda p: _pareto_run(p, complete=False), "the run did not complete"),
        (lambda p: p / "absent", "not a run directory"),
    ],
)
def test_export_refuses_what_it_cannot_use(tmp_path, setup, message):
    run = setup(tmp_path)
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "vopf_study.cli.main",
            "export",
            str(run),
            "--out",
            str(tmp_path / "t.json"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert message in proc.stderr and "Traceback" not in proc.stderr
    assert not (tmp_path / "t.json").exists()


def test_export_refuses_to_overwrite(tmp_path):
    run = _pareto_run(tmp_path)
    out = tmp_path / "t.json"
    out.write_text("keep")
    with pytest.raises(ValueError, match="exists; pass --force"):
        import argparse

        from vopf_study.cli.export import run as export_run

        export_run(argparse.Namespace(run_dir=run, policy="min-F", out=out, force=False))
    assert out.read_text() == "keep"


def test_export_smooth_is_recorded_and_zero_is_the_policys_choice(tmp_path):
    run = _pareto_run(tmp_path)
    out = tmp_path / "table.json"
    assert main(["export", str(run), "--smooth", "0", "--out", str(out)]) == 0
    plain = vopf_runtime.load_table(out)
    assert plain.smoothing is None and plain.schema_version == "1.2.0"
    assert "--smooth 0:" in plain.generator.description
    assert main(["export", str(run), "--smooth", "0.5", "--out", str(out), "--force"]) == 0
    smoothed = vopf_runtime.load_table(out)
    assert smoothed.smoothing is not None and smoothed.smoothing.tolerance == 0.5
    assert smoothed.schema_version == "1.2.0"
    with pytest.raises(SystemExit):
        main(["export", str(run), "--smooth", "-1", "--out", str(out), "--force"])
