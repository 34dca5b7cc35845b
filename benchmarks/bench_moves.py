"""Cost per simulated move of the training batch: this tree against a git revision.

The work a training study spends its time on: one `Setting.evaluate` of
``--candidates`` random (lambda, eta, step level) rows on the 140 BARN training worlds
of `benchmarks/barn_train_size.toml` (0.4 m robot, disc sensing 2 m, the escape,
the index, a 30 m travel budget), on one numba thread; plain, and with issue 12's
setting (`benchmarks/barn_train_size_noise.toml`: centre noise sigma 0.02 m, 2 %
of discs missed per move, pose noise sigma 0.01 m, ``keep`` 0.13 m); with ``--settings
lidar-noise`` also the lidar with noise (`benchmarks/barn_train_size_lidar_noise.toml`:
the lidar's 360 beams, range sigma 0.02 m, 2 % of the beams dropped, pose sigma 0.01 m).

The CPU time is the least of two evaluations in one process; the last column is the
first of them, which with noise also draws the table of sensing draws that later
evaluations reuse (``PackedScenes.draws``; docs/performance.md, "Drawing the noise
once").

The baseline is ``--baseline`` (a git revision) checked out into a temporary
worktree; each round runs the baseline and this tree in fresh processes, one after
the other, and takes the least CPU time of two evaluations in each (these machines
are shared: compare the ratio within a round, not the seconds across runs). Both
must simulate the same moves (the kernel's changes keep every path bit for bit).
It also counts the obstacles in range per move (surface within 2 m of the robot,
along the rollouts of a sample of candidates) to give the cost per in-range
obstacle-move.

The speed-up is the ratio of the costs per move; with ``--other-paths`` (a baseline
whose rules differ, so that its paths may) the two may simulate different moves.

Run: python benchmarks/bench_moves.py --baseline 2cac89e [--rounds 3] [--candidates 40]
[--other-paths]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
STUDIES = {
    "plain": "barn_train_size.toml",
    "noise": "barn_train_size_noise.toml",
    "lidar-noise": "barn_train_size_lidar_noise.toml",
}

CHILD = r"""
import json, sys, time
import numpy as np, numba
from vopf_study.studies.config import load_study
from vopf_study.studies import compute
study = load_study(sys.argv[1])
scenes = compute.scenes_of(study)
robot = study.robots[0]
setting = compute.setting_of(study, scenes, robot, compute.spec_of(study))
steps = compute.step_levels(robot.robot_radius, study.pareto.step_levels)
m = int(sys.argv[2])
rng = np.random.default_rng(0)
lo, hi = study.pareto.lambda_bounds, study.pareto.eta_bounds
lam = rng.uniform(*lo, m)  # the draws in this order: the candidates of docs/performance.md
eta = rng.uniform(*hi, m)
k = rng.integers(0, steps.size, m)
X = np.column_stack([lam, eta, steps[k]])
numba.set_num_threads(1)
setting.evaluate(X[:1])  # compile or load
times = []
for _ in range(2):
    t = time.process_time()
    res = setting.evaluate(X)
    times.append(time.process_time() - t)
print(json.dumps({"cpu": min(times), "first": times[0], "moves": int(res.moves.sum())}))
"""


def in_range_per_move(study_file: Path, candidates: int) -> float:
    """Mean number of obstacles whose surface lies within 2 m of the robot, per move,
    over the rollouts of ``candidates`` candidates on every 7th training world."""
    # imported here: the parent process only needs them for this count
    import numpy as np

    from vopf_study import simulate
    from vopf_study.studies import compute
    from vopf_study.studies.config import load_study

    study = load_study(study_file)
    scenes = compute.scenes_of(study)[::7]
    robot = study.robots[0]
    setting = compute.setting_of(study, scenes, robot, compute.spec_of(study))
    steps = compute.step_levels(robot.robot_radius, study.pareto.step_levels)
    rng = np.random.default_rng(0)
    total = count = 0
    for _ in range(candidates):
        lam = rng.uniform(*study.pareto.lambda_bounds)
        eta = rng.uniform(*study.pareto.eta_bounds)
        step = float(steps[rng.integers(0, steps.size)])
        for scene in scenes:
            obs = np.asarray(scene.obstacles, dtype=float)
            r = simulate(scene.start, scene.goal, obs, lam, eta, step,
                         robot_radius=robot.robot_radius, sensor=setting.sensor,
                         escape=setting.escape, keep=setting.keep,
                         max_steps=min(setting.max_steps, int(30.0 / step) + 1))  # fmt: skip
            p = r.path
            d = np.hypot(p[:, None, 0] - obs[None, :, 0], p[:, None, 1] - obs[None, :, 1])
            total += int(((d - obs[None, :, 2]) <= 2.0).sum())
            count += p.shape[0]
    return total / count


def run(tree: Path, study: str, candidates: int) -> dict[str, float]:
    env = dict(os.environ, PYTHONPATH=str(tree), OPENBLAS_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, "-c", CHILD, str(tree / "benchmarks" / study), str(candidates)],
        cwd=tree, env=env, check=True, capture_output=True, text=True,
    ).stdout  # fmt: skip
    return json.loads(out.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--baseline", required=True, help="git revision to compare with")
    parser.add_argument("--rounds", type=int, default=3)
    parser.add_argument("--candidates", type=int, default=40)
    parser.add_argument("--settings", nargs="+", default=["plain", "noise"], choices=list(STUDIES))
    parser.add_argument("--other-paths", action="store_true",
                        help="the baseline's rules differ, so may its paths: compare the cost "
                             "per move (µs/move) instead of refusing")  # fmt: skip
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        base = Path(tmp) / "baseline"
        subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(base),
                        args.baseline], check=True, capture_output=True)  # fmt: skip
        try:
            print(f"baseline {args.baseline}, {args.candidates} candidates x 140 BARN worlds, "
                  f"1 numba thread, least CPU of 2 per process\n")  # fmt: skip
            print("| setting | round | baseline CPU [s] | this tree CPU [s] "
                  "| moves (baseline / this) | baseline µs/move | this tree µs/move "
                  "| baseline / this tree | this tree, first evaluation [s] |")  # fmt: skip
            print("|---|---:|---:|---:|---:|---:|---:|---:|---:|")
            ratios: dict[str, list[float]] = {}
            for setting in args.settings:
                study = STUDIES[setting]
                if not (base / "benchmarks" / study).exists():  # the baseline predates it
                    (base / "benchmarks" / study).write_bytes(
                        (REPO / "benchmarks" / study).read_bytes()
                    )
                for r in range(args.rounds):
                    a = run(base, study, args.candidates)
                    b = run(REPO, study, args.candidates)
                    if a["moves"] != b["moves"] and not args.other_paths:
                        raise SystemExit(f"{setting}: the moves differ ({a['moves']} against "
                                         f"{b['moves']}): not the same paths (--other-paths "
                                         f"compares the cost per move)")  # fmt: skip
                    ratio = (a["cpu"] / a["moves"]) / (b["cpu"] / b["moves"])
                    ratios.setdefault(setting, []).append(ratio)
                    print(f"| {setting} | {r + 1} | {a['cpu']:.2f} | {b['cpu']:.2f} | "
                          f"{a['moves']:,} / {b['moves']:,} | {a['cpu'] / a['moves'] * 1e6:.2f} | "
                          f"{b['cpu'] / b['moves'] * 1e6:.2f} | {ratio:.2f}x | "
                          f"{b['first']:.2f} |")  # fmt: skip
            print()
            for setting, rs in ratios.items():
                print(f"{setting}: median speed-up {statistics.median(rs):.2f}x "
                      f"(rounds: {', '.join(f'{x:.2f}' for x in rs)})")  # fmt: skip
            n = in_range_per_move(REPO / "benchmarks" / STUDIES["plain"], 4)
            print(f"\nobstacles in range (surface within 2 m) per move: {n:.1f} (plain setting, "
                  f"4 candidates x 20 worlds)")  # fmt: skip
        finally:
            subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(base)],
                           check=False, capture_output=True)  # fmt: skip


if __name__ == "__main__":
    main()
