"""A Pareto study's robots in worker processes (``vopf run --workers``): the serial results.

Each robot depends only on the study and its own seed, so robots computed in worker
processes give the serial loop's fronts bit for bit; a worker takes what the study's
checkpoint already holds of its robot (a run interrupted serially and resumed with
workers carries on); the workers' checkpoint folders are gone once the study holds
their robots. The interrupted and killed runs are tests/test_resume.py's.
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _study_files import PARETO

from vopf_study.cli.main import main
from vopf_study.optimize.checkpoint import Checkpoint
from vopf_study.studies.compute import ParetoStudyResult, run_pareto_study
from vopf_study.studies.config import Study, parse_study
from vopf_study.studies.parallel import cores

TWO_ROBOTS = (
    PARETO
    + """
[[robot]]
label = "d050"
robot_diameter = 0.5
margin_factor = 0.75
per_level = true
"""
)


def study() -> Study:
    return parse_study(tomllib.loads(TWO_ROBOTS), where="two-robots")


def fronts(result: ParetoStudyResult) -> list[Any]:
    """Every front of every robot and method, as arrays."""
    out = []
    for r in result.robots:
        for run in (r.algorithm1, r.per_level, r.grid):
            if run is None:
                out.append(None)
                continue
            out.append((run.evaluations, run.generations))
            for f in run.fronts:
                out.append((f.step_size, f.lam, f.eta, f.d, f.alphapath, f.min_safe))
    return out


def assert_same(a: ParetoStudyResult, b: ParetoStudyResult) -> None:
    fa, fb = fronts(a), fronts(b)
    assert len(fa) == len(fb)
    for x, y in zip(fa, fb, strict=True):
        if x is None or y is None or isinstance(x[0], int):
            assert x == y
        else:
            assert x[0] == y[0]
            for u, v in zip(x[1:], y[1:], strict=True):
                assert np.array_equal(u, v)
    assert [r.seed for r in a.robots] == [r.seed for r in b.robots]


def stopped_after(s: Study, part: str, folder: Path, monkeypatch: pytest.MonkeyPatch) -> Checkpoint:
    """``s`` run serially into a checkpoint in ``folder``, stopped (as by Ctrl-C) once
    part ``part`` is finished; that checkpoint, opened again."""
    identity = {"test": part}
    real_part = Checkpoint.part

    def stop(self: Checkpoint, key: str, compute: Any) -> Any:
        value = real_part(self, key, compute)
        if key == part:
            raise KeyboardInterrupt
        return value

    with monkeypatch.context() as m:
        m.setattr(Checkpoint, "part", stop)
        with pytest.raises(KeyboardInterrupt):
            run_pareto_study(s, 5, checkpoint=Checkpoint.open(folder, identity))
    return Checkpoint.open(folder, identity)


@pytest.fixture(scope="module")
def serial() -> ParetoStudyResult:
    return run_pareto_study(study(), 5, workers=1)


def test_robots_in_worker_processes_give_the_serial_fronts(serial: ParetoStudyResult) -> None:
    s = study()
    assert len(s.robots) == 2 and s.robots[1].per_level
    parallel = run_pareto_study(s, 5, workers=2)
    assert_same(parallel, serial)
    assert [r.robot.label for r in parallel.robots] == ["r035", "d050"]
    assert set(parallel.timings) == set(serial.timings)


def test_a_worker_carries_on_from_the_study_checkpoint(
    serial: ParetoStudyResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Stopped serially once robot 1's Algorithm 1 is done (robot 0 finished), then
    resumed with two workers: robot 0 is taken as it is, robot 1's worker takes its
    finished Algorithm 1 from the study's checkpoint, and the fronts are the serial ones."""
    s = study()
    ck = stopped_after(s, "robot 1 d050/algorithm-1", tmp_path / "checkpoint", monkeypatch)
    assert sorted(ck.parts) == ["robot 0 r035", "robot 1 d050/algorithm-1"]
    kept = ck.parts["robot 1 d050/algorithm-1"].seconds
    # only robot 1 is left: one robot runs in this process, whatever `workers` says
    resumed = run_pareto_study(s, 5, checkpoint=ck, workers=2)
    assert resumed.robots[1].algorithm1.seconds == kept  # taken, not computed again
    assert_same(resumed, serial)


def test_robots_left_to_two_workers_resume_from_the_study_checkpoint(
    serial: ParetoStudyResult, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Stopped serially inside robot 0 (its Algorithm 1 done), then resumed with two
    workers: both robots run in workers, robot 0's taking its finished Algorithm 1 from
    the study's checkpoint; the workers' folders are removed once the study holds them."""
    s = study()
    ck = stopped_after(s, "robot 0 r035/algorithm-1", tmp_path / "checkpoint", monkeypatch)
    kept = ck.parts["robot 0 r035/algorithm-1"].seconds
    resumed = run_pareto_study(s, 5, checkpoint=ck, workers=2)
    assert resumed.robots[0].algorithm1.seconds == kept
    assert_same(resumed, serial)
    assert sorted(ck.parts) == ["robot 0 r035", "robot 1 d050"]
    assert sorted(p.name for p in (tmp_path / "checkpoint").iterdir()) == ["state.pkl"]


def test_workers_must_be_a_positive_integer(capsys: pytest.CaptureFixture[str]) -> None:
    for bad in ("0", "-2", "two"):
        with pytest.raises(SystemExit) as exc:
            main(["run", "studies/smoke.toml", "--workers", bad])
        assert exc.value.code == 2
        err = capsys.readouterr().err.strip().splitlines()[-1]
        assert err.endswith(f"argument --workers: expected an integer >= 1; got {bad!r}")
    assert cores() >= 1
