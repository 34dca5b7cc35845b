"""What each part of the training rollout costs per move: the batch with parts switched off.

One `Setting.evaluate` of ``--candidates`` random (lambda, eta, step level) rows on the
140 BARN training worlds of `benchmarks/barn_train_size.toml` (0.4 m robot, disc
sensing 2 m, the escape, the index), on one numba thread, as it is and with one part
switched off at a time: the escape (the plain law: other paths, other moves), the
index (the same paths, every obstacle scanned) and the sensor (every obstacle known).
The cost per move (least CPU time of two evaluations over the moves they simulate) is
what to compare: the paths, and so the moves, differ where the escape or the sensing
is off. All rows run in one process, one after the other, so they share the
machine's state.

Run: python benchmarks/bench_parts.py [--candidates 40]
"""

from __future__ import annotations

import argparse
import dataclasses
import time
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]


def cost(setting: Any, X: Any) -> tuple[float, int]:
    """Least CPU time [s] of two evaluations of ``X`` and the moves they simulate."""
    setting.evaluate(X[:1])  # compile or load
    times = []
    moves = 0
    for _ in range(2):
        t = time.process_time()
        res = setting.evaluate(X)
        times.append(time.process_time() - t)
        moves = int(res.moves.sum())
    return min(times), moves


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--candidates", type=int, default=40)
    args = parser.parse_args()
    # numba and the study load when the benchmark runs, not for --help
    import numba
    import numpy as np

    from vopf_study.studies import compute
    from vopf_study.studies.config import load_study

    study = load_study(REPO / "benchmarks" / "barn_train_size.toml")
    scenes = compute.scenes_of(study)
    robot = study.robots[0]
    setting = compute.setting_of(study, scenes, robot, compute.spec_of(study))
    steps = compute.step_levels(robot.robot_radius, study.pareto.step_levels)
    m = args.candidates
    rng = np.random.default_rng(0)  # the candidates of benchmarks/bench_moves.py
    lam = rng.uniform(*study.pareto.lambda_bounds, m)
    eta = rng.uniform(*study.pareto.eta_bounds, m)
    k = rng.integers(0, steps.size, m)
    X = np.column_stack([lam, eta, steps[k]])
    numba.set_num_threads(1)
    print(f"{m} candidates x {len(scenes)} BARN worlds, 1 numba thread, least CPU of 2\n")
    print("| rollout | CPU [s] | moves | µs/move | against as it is |")
    print("|---|---:|---:|---:|---:|")
    base = 0.0
    for label, change in (
        ("as it is", {}),
        ("without the escape", {"escape": None}),
        ("without the index", {"index": False}),
        ("every obstacle known (no sensor)", {"sensor": None}),
    ):
        cpu, moves = cost(dataclasses.replace(setting, **change), X)
        per = cpu / moves * 1e6
        base = base or per
        print(f"| {label} | {cpu:.2f} | {moves:,} | {per:.3f} | {per / base:.2f}x |")


if __name__ == "__main__":
    main()
