"""Checkpoint and resume: SIGKILL at random moments, then ``vopf run --resume``, loses nothing.

A real ``vopf run`` of studies/smoke.toml is killed with SIGKILL at seeded random
moments and resumed until it completes; every file it writes (but run.json's
times and the timings in results.json) is byte-identical to an uninterrupted
run's. ``SOURCE_DATE_EPOCH`` fixes table.json's ``created`` for both runs.
"""

from __future__ import annotations

import json
import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest

from vopf_study.runs.directory import reproducible_content

REPO = Path(__file__).resolve().parent.parent
SMOKE = REPO / "studies" / "smoke.toml"
ENV = {**os.environ, "PYTHONPATH": str(REPO), "SOURCE_DATE_EPOCH": "1800000000"}


def vopf(*args: str) -> list[str]:
    return [sys.executable, "-m", "vopf_study.cli.main", *args]


def assert_identical(got: Path, want: Path) -> None:
    a, b = reproducible_content(got), reproducible_content(want)
    assert sorted(a) == sorted(b)
    for name in a:
        assert a[name] == b[name], f"{name} differs after interruption"
    assert (got / "complete").is_file()
    assert json.loads((got / "run.json").read_text())["completed"] is True
    assert not (got / "checkpoint").exists()


@pytest.fixture(scope="module")
def reference(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, float]:
    """The uninterrupted run, its two robots one after the other (``--workers 1``): the
    interrupted runs below, serial or with a process per robot, must match it."""
    out = tmp_path_factory.mktemp("reference") / "run"
    t0 = time.monotonic()
    subprocess.run(vopf("run", str(SMOKE), "--out", str(out), "--workers", "1"), env=ENV,
                   check=True, capture_output=True, timeout=300)  # fmt: skip
    return out, time.monotonic() - t0


# serial: the study's own checkpoint; two workers: robot 0's worker's checkpoint
WORKERS = {"1": Path("state.pkl"), "2": Path("robot-0") / "state.pkl"}


def _wait_for_saves(proc: subprocess.Popen[bytes], state: Path, n: int) -> bool:
    """Wait until ``state`` has been replaced ``n`` times (or the process ended)."""
    seen = None
    count = 0
    deadline = time.monotonic() + 120
    while proc.poll() is None and time.monotonic() < deadline:
        try:
            ino = state.stat().st_ino
        except FileNotFoundError:
            ino = None
        if ino is not None and ino != seen:
            seen = ino
            count += 1
            if count > n:
                return True
        time.sleep(0.0005)
    return False


@pytest.mark.parametrize("workers", list(WORKERS))
def test_sigkill_at_random_moments_then_resume_is_identical(
    reference: tuple[Path, float], tmp_path: Path, workers: str
) -> None:
    """Six SIGKILLs: some at a random time during start-up, most after a random number
    of checkpoints plus a random fraction of a generation; then resume to the end. With
    two workers the study's process is killed (its workers stop on their own: a worker
    outlives it by at most a generation) and the resumed run's workers carry on from
    their checkpoints."""
    ref, _ = reference
    out = tmp_path / "killed"
    state = out / "checkpoint" / WORKERS[workers]
    rng = random.Random(20261213)
    # a checkpoint after every generation: the most states
    every = ("--checkpoint-every", "0", "--workers", workers)
    start = vopf("run", str(SMOKE), "--out", str(out), *every)
    cmd = start
    kills = mid_run = 0
    finished = False
    while kills < 6:
        proc = subprocess.Popen(cmd, env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        if rng.random() < 0.25:
            time.sleep(rng.uniform(0.0, 2.0))  # start-up: imports, directory set-up
            alive = proc.poll() is None
        else:
            alive = _wait_for_saves(proc, state, rng.randint(0, 60))
            time.sleep(rng.uniform(0.0, 0.01))
            alive = alive and proc.poll() is None
        if not alive:  # finished before the kill was due
            _, err = proc.communicate()
            assert proc.returncode == 0, err.decode()
            finished = True
            break
        proc.send_signal(signal.SIGKILL)
        proc.communicate()
        kills += 1
        if (out / "complete").exists():  # killed after it finished, before it exited
            finished = True
            break
        mid_run += state.exists()
        # killed before the directory was set up (no run.json): start it again
        cmd = vopf("run", "--resume", str(out), *every) if (out / "run.json").exists() else [
            *start, "--force"]  # fmt: skip
    if not finished:
        done = subprocess.run(cmd, env=ENV, capture_output=True, timeout=300)
        assert done.returncode == 0, done.stderr.decode()
    if (out / "complete").exists() and (out / "checkpoint").exists():
        # killed between `complete` and removing the checkpoint: --resume tidies it up
        tidy = subprocess.run(vopf("run", "--resume", str(out)), env=ENV, capture_output=True)
        assert tidy.returncode == 0 and b"is complete; nothing to resume" in tidy.stdout
        assert not (out / "checkpoint").exists()
    assert kills >= 3 and mid_run >= 2, (kills, mid_run)
    assert_identical(out, ref)


@pytest.mark.parametrize("workers", list(WORKERS))
def test_sigint_stops_after_a_checkpoint_and_resumes(
    reference: tuple[Path, float], tmp_path: Path, workers: str
) -> None:
    ref, _ = reference
    out = tmp_path / "interrupted"
    proc = subprocess.Popen(vopf("run", str(SMOKE), "--out", str(out), "--workers", workers),
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    state = out / "checkpoint" / WORKERS[workers]
    deadline = time.monotonic() + 120
    while not state.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.poll() is None, "the run ended before its first checkpoint"
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    lines = err.decode().strip().splitlines()
    assert proc.returncode == 130
    assert lines == [
        f"vopf: interrupted; checkpoint saved in {out / 'checkpoint'}; resume with "
        f"`vopf run --resume {out}`"
    ]
    run = json.loads((out / "run.json").read_text())
    assert run["completed"] is False and state.exists() and not (out / "complete").exists()
    done = subprocess.run(vopf("run", "--resume", str(out)), env=ENV, capture_output=True,
                          timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr.decode()
    assert_identical(out, ref)
    again = subprocess.run(vopf("run", "--resume", str(out)), env=ENV, capture_output=True,
                           timeout=300)  # fmt: skip
    # a supervisor that restarts a finished job with --resume is told it is done: exit 0
    assert again.returncode == 0, again.stderr.decode()
    assert again.stdout.decode().splitlines() == [
        f"smoke: the run in {out} is complete; nothing to resume (its outputs are in {out})"
    ]
    assert again.stderr == b""
    assert_identical(out, ref)


def test_sweep_study_interrupted_in_process_resumes_identically(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A sweep study (sections 3.2/3.3) stopped after its first case resumes to the same files."""
    from vopf_study.optimize.checkpoint import Checkpoint
    from vopf_study.runs.execute import resume_study, run_study
    from vopf_study.studies.config import load_study

    path = REPO / "studies" / "paper_3_2.toml"
    study, text = load_study(path), path.read_text(encoding="utf-8")
    ref = run_study(study, tmp_path / "ref", study_text=text).path
    real_part = Checkpoint.part

    def stop_after_first_case(self: Checkpoint, key: str, compute: Any) -> Any:
        value = real_part(self, key, compute)
        if key.startswith("case "):
            raise KeyboardInterrupt
        return value

    out = tmp_path / "stopped"
    monkeypatch.setattr(Checkpoint, "part", stop_after_first_case)
    with pytest.raises(KeyboardInterrupt, match="resume with `vopf run --resume"):
        run_study(study, out, study_text=text)
    monkeypatch.undo()
    assert json.loads((out / "run.json").read_text())["completed"] is False
    info = resume_study(out)
    assert info.path == out
    assert_identical(out, ref)  # figures included


def test_a_worker_stopped_alone_stops_the_run_which_then_resumes(
    reference: tuple[Path, float], tmp_path: Path
) -> None:
    """SIGTERM to one worker process only (a scheduler's, say): it stops after its next
    checkpoint; the study's process stops its other worker and exits 130 with the resume
    line; the resumed run is identical to the serial one."""
    ref, _ = reference
    out = tmp_path / "worker-stopped"
    proc = subprocess.Popen(vopf("run", str(SMOKE), "--out", str(out), "--workers", "2"),
                            env=ENV, stdout=subprocess.PIPE, stderr=subprocess.PIPE)  # fmt: skip
    state = out / "checkpoint" / WORKERS["2"]
    deadline = time.monotonic() + 120
    while not state.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.01)
    assert proc.poll() is None, "the run ended before its worker's first checkpoint"
    children = subprocess.run(["pgrep", "-P", str(proc.pid)], capture_output=True, text=True)
    workers = [  # not multiprocessing's resource tracker, the other child
        int(p) for p in children.stdout.split()
        if b"spawn_main" in Path(f"/proc/{p}/cmdline").read_bytes()
    ]  # fmt: skip
    assert workers, "no worker process found"
    os.kill(workers[0], signal.SIGTERM)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert err.decode().strip().splitlines()[-1] == (
        f"vopf: interrupted; checkpoint saved in {out / 'checkpoint'}; resume with "
        f"`vopf run --resume {out}`"
    )
    done = subprocess.run(vopf("run", "--resume", str(out)), env=ENV, capture_output=True,
                          timeout=300)  # fmt: skip
    assert done.returncode == 0, done.stderr.decode()
    assert_identical(out, ref)


def test_the_command_line_default_interval_is_the_librarys() -> None:
    from vopf_study.cli.main import build_parser
    from vopf_study.runs.execute import CHECKPOINT_EVERY

    args = build_parser().parse_args(["run", str(SMOKE), "--out", "x"])
    assert args.checkpoint_every == CHECKPOINT_EVERY == 10.0
