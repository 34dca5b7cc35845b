"""Reproducibility: the same study file and seed give the same table, whatever the threads.

``vopf run`` in fresh processes with ``NUMBA_NUM_THREADS=1`` and ``=2``: the
table's ``content_sha256`` and the bytes of pareto.json and the CSV files are
equal, and equal to an in-process run. studies/smoke.toml evaluates populations
of 40 rollouts, which run on one thread whatever the setting (batches below
``SERIAL_BELOW`` do); the second study drives 64 BARN worlds per candidate
(2560 rollouts a generation), which runs on the thread pool.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from vopf_study.optimize.problem import SERIAL_BELOW
from vopf_study.runs.execute import run_study
from vopf_study.studies.config import load_study

REPO = Path(__file__).resolve().parent.parent
SMOKE = REPO / "studies" / "smoke.toml"

BARN_STUDY = """\
[study]
kind = "pareto"
name = "barn_threads"
seed = 3

[scene]
file = "{barn}"
every = 3
keep = 1

[objectives]
preset = "sec_3_2"

[pareto]
step_levels = 4
lambda_bounds = [0.01, 0.99]
eta_bounds = [0.02, 0.5]

[nsga]
pop_size = 40
n_gen = 2

[rollout]
sensor = "disc"
sensing_range = 2.0
escape = true
index = true
failure_tolerance = 0.5
max_steps = 600

[table]
policy = "min-F"

[[robot]]
label = "d040"
robot_diameter = 0.4
margin_factor = 1.0
grid = false
per_level = false
"""


def _run(study: Path, out: Path, threads: int) -> None:
    env = {**os.environ, "PYTHONPATH": str(REPO), "NUMBA_NUM_THREADS": str(threads)}
    subprocess.run([sys.executable, "-m", "vopf_study.cli.main", "run", str(study), "--out", str(out)],
                   env=env, check=True, capture_output=True, timeout=600)  # fmt: skip
    assert json.loads((out / "run.json").read_text())["numba_threads"] == threads


def _outputs(run_dir: Path) -> dict[str, bytes]:
    files = {"pareto.json": (run_dir / "pareto.json").read_bytes()}
    files.update({f"csv/{p.name}": p.read_bytes() for p in sorted((run_dir / "csv").iterdir())})
    return files


def _sha(run_dir: Path) -> str:
    return str(json.loads((run_dir / "table.json").read_text())["content_sha256"])


@pytest.mark.parametrize("which", ["smoke", "barn"])
def test_same_content_sha256_with_one_or_two_threads(
    which: str, tmp_path: Path, barn_path: Path
) -> None:
    if which == "smoke":
        study = SMOKE
    else:
        study = tmp_path / "barn_threads.toml"
        study.write_text(BARN_STUDY.format(barn=barn_path), encoding="utf-8")
        s = load_study(study)
        assert s.nsga.pop_size * 67 >= SERIAL_BELOW  # 200 worlds, every third: the pool runs
    one, two = tmp_path / "one", tmp_path / "two"
    _run(study, one, 1)
    _run(study, two, 2)
    assert _sha(one) == _sha(two)
    assert _outputs(one) == _outputs(two)
    here = run_study(load_study(study), tmp_path / "in-process", checkpoint=False)
    assert _sha(here.path) == _sha(one)
    assert _outputs(here.path) == _outputs(one)
