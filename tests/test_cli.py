"""The command line: the main job's output and clean errors."""

from __future__ import annotations

import subprocess
import sys

from vopf_study.cli.main import main


def test_sweep_prints_lambda_star(capsys):
    assert main(["sweep", "--diameter", "0.4"]) == 0
    out = capsys.readouterr().out
    row = next(line.split() for line in out.splitlines() if line.strip().startswith("0.4"))
    assert abs(float(row[1]) - 0.64) <= 0.03  # lambda*
    assert float(row[2]) > 0  # F*


def test_bad_argument_is_one_line_without_traceback():
    proc = subprocess.run(
        [sys.executable, "-m", "vopf_study.cli.main", "sweep", "--step", "-1"],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2
    assert "argument --step: expected a finite number > 0; got '-1'" in proc.stderr
    assert "Traceback" not in proc.stderr
