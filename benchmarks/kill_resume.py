"""Kill-and-resume trials: SIGKILL a real `vopf run` at random moments, resume, compare.

Each trial runs studies/smoke.toml (or --study) into a fresh directory, kills
the process with SIGKILL ``--kills`` times -- ``--mode saves``: a quarter of the
kills at a random moment of start-up, the rest after a random number of
checkpoints plus a random fraction of a generation; ``--mode time``: at a
moment uniform over an uninterrupted run's wall time -- resuming with ``vopf run --resume DIR``
after each, then lets the last session finish. Every file of the finished
directory but run.json (times), ``complete`` (its time) and results.json's
``seconds`` must be byte-identical to an uninterrupted run's, and so must
table.json (``SOURCE_DATE_EPOCH`` fixes its ``created`` for both).

    PYTHONPATH=. python benchmarks/kill_resume.py --trials 10 --kills 6 --seed 1
    PYTHONPATH=. python benchmarks/kill_resume.py --checkpoint-every 1 --mode time

prints one line per trial and a JSON summary; exits 1 unless every trial is
identical.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

from vopf_study.runs.directory import reproducible_content

REPO = Path(__file__).resolve().parent.parent


def vopf(*args: str) -> list[str]:
    return [sys.executable, "-m", "vopf_study.cli.main", *args]


def wait_for_saves(proc: subprocess.Popen[bytes], state: Path, n: int) -> bool:
    """Wait until ``state`` has been replaced ``n`` times; False if the process ended."""
    seen = None
    count = 0
    deadline = time.monotonic() + 300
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


def trial(
    study: Path,
    out: Path,
    rng: random.Random,
    kills_wanted: int,
    env: dict[str, str],
    every: tuple[str, ...] = (),
    wall: float | None = None,
) -> dict[str, Any]:
    state = out / "checkpoint" / "state.pkl"
    start = vopf("run", str(study), "--out", str(out), *every)
    cmd = start
    kills = mid_run = restarts = 0
    finished = False
    while kills < kills_wanted:
        proc = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
        if wall is not None:  # time mode: a moment uniform over an uninterrupted run's wall time
            time.sleep(rng.uniform(0.0, wall))
            alive = proc.poll() is None
        elif rng.random() < 0.25:
            time.sleep(rng.uniform(0.0, 2.0))
            alive = proc.poll() is None
        else:
            alive = wait_for_saves(proc, state, rng.randint(0, 60))
            time.sleep(rng.uniform(0.0, 0.01))
            alive = alive and proc.poll() is None
        if not alive:
            _, err = proc.communicate()
            if proc.returncode != 0:
                raise RuntimeError(err.decode())
            finished = True
            break
        proc.send_signal(signal.SIGKILL)
        proc.communicate()
        kills += 1
        if (out / "complete").exists():  # killed after it finished, before it exited
            finished = True
            break
        mid_run += state.exists()
        if (out / "run.json").exists():
            cmd = vopf("run", "--resume", str(out), *every)
        else:  # killed before the directory was set up
            cmd = [*start, "--force"]
            restarts += 1
    if not finished:
        done = subprocess.run(cmd, env=env, capture_output=True, timeout=600)
        if done.returncode != 0:
            raise RuntimeError(done.stderr.decode())
    if (out / "complete").exists() and (out / "checkpoint").exists():
        # killed between `complete` and removing the checkpoint: --resume tidies it up
        tidy = subprocess.run(vopf("run", "--resume", str(out)), env=env, capture_output=True)
        assert b"the run is complete" in tidy.stderr
    return {"kills": kills, "mid_run": mid_run, "restarts": restarts}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--study", type=Path, default=REPO / "studies" / "smoke.toml")
    ap.add_argument("--trials", type=int, default=10)
    ap.add_argument("--kills", type=int, default=6)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--mode", choices=["saves", "time"], default="saves",
                    help="saves: after a random number of checkpoints (a quarter at start-up); "
                         "time: at a random moment of a whole run's wall time")  # fmt: skip
    ap.add_argument("--checkpoint-every", default="0",
                    help="passed to vopf run (0: a checkpoint after every generation)")  # fmt: skip
    args = ap.parse_args(argv)
    env = {**os.environ, "PYTHONPATH": str(REPO), "SOURCE_DATE_EPOCH": "1800000000"}
    tmp = Path(tempfile.mkdtemp(prefix="vopf-kill-"))
    rng = random.Random(args.seed)
    t0 = time.perf_counter()
    try:
        ref = tmp / "reference"
        t = time.monotonic()
        subprocess.run(vopf("run", str(args.study), "--out", str(ref)), env=env, check=True,
                       capture_output=True)  # fmt: skip
        wall = time.monotonic() - t if args.mode == "time" else None
        want = reproducible_content(ref)
        rows = []
        for i in range(args.trials):
            out = tmp / f"trial-{i}"
            every = ("--checkpoint-every", args.checkpoint_every)
            row = trial(args.study, out, rng, args.kills, env, every, wall)
            got = reproducible_content(out)
            row["identical"] = got == want
            row["differing"] = sorted(k for k in set(got) | set(want) if got.get(k) != want.get(k))
            rows.append(row)
            print(f"trial {i}: {json.dumps(row)}", flush=True)
            shutil.rmtree(out)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    summary = {
        "study": str(
            args.study.relative_to(REPO) if args.study.is_relative_to(REPO) else args.study
        ),
        "seed": args.seed,
        "checkpoint_every": args.checkpoint_every,
        "mode": args.mode,
        "trials": len(rows),
        "identical": sum(r["identical"] for r in rows),
        "kills": sum(r["kills"] for r in rows),
        "kills_mid_run": sum(r["mid_run"] for r in rows),
        "restarts_before_set_up": sum(r["restarts"] for r in rows),
        "seconds": round(time.perf_counter() - t0, 1),
    }
    print(json.dumps(summary, indent=1))
    return 0 if summary["identical"] == summary["trials"] else 1


if __name__ == "__main__":
    sys.exit(main())
