"""The BARN training study raced and fully evaluated: wall time, simulated moves, and the
held-out success of the table each one exports.

One process runs the study of ``--study`` (default: benchmarks/barn_train_size.toml,
population 100, 50 generations, 140 BARN worlds, one 0.4 m robot) once per mode and
seed, the modes interleaved: ``full`` (``[rollout] race = false``: every candidate on
every world) and ``raced`` (``race = true``: a candidate infeasible for certain stops
where its values cannot matter, see docs/studies.md; the two write the same
``pareto.json``, whose sha256 it prints). It counts the moves of every rollout the study
simulates, and the moves of the rollouts that did not reach the goal, then validates each
run's table (policy min-F) on the worlds the study's split holds out (``vopf validate``,
disc sensing as trained).

The held-out success is `vopf validate`'s default: an arrival counts only with the
robot's 0.10 m margin kept all the way (the study trains without a kept clearance).

Run: PYTHONPATH=. python benchmarks/bench_training.py [--seeds 1 2] [--modes full raced]
     [--scenes FILE] [--n-gen N]  (FILE: the BARN scenes, if not where the study file
     says; N: generations, if not the study file's)
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from vopf_study.engine import kernel
from vopf_study.optimize import problem as problem_mod
from vopf_study.runs.execute import run_study
from vopf_study.scenes.format import save_scenes
from vopf_study.studies.compute import held_out as compute_held_out
from vopf_study.studies.compute import scenes_of
from vopf_study.studies.config import load_study

REPO = Path(__file__).resolve().parents[1]
STUDY = REPO / "benchmarks" / "barn_train_size.toml"


class Counter:
    """Wraps the batch the optimiser calls; sums moves, failed rollouts' moves, rollouts,
    and, on calls over every scene, the moves of the candidates infeasible there (what
    racing could save at most)."""

    def __init__(self, n_scenes: int, tolerance: float) -> None:
        self.real = problem_mod.evaluate_batch
        self.n_scenes = n_scenes
        self.tolerance = tolerance
        self.reset()

    def reset(self) -> None:
        self.moves = self.failed_moves = self.rollouts = self.infeasible_moves = 0

    def __call__(self, *args, **kwargs):  # type: ignore[no-untyped-def]
        res = self.real(*args, **kwargs)
        self.moves += int(res.moves.sum())
        self.failed_moves += int(res.moves[res.status != kernel.REACHED].sum())
        self.rollouts += int(res.moves.size)
        if res.moves.shape[1] == self.n_scenes:
            bad = ~problem_mod.score(res, failure_tolerance=self.tolerance).feasible
            self.infeasible_moves += int(res.moves[bad].sum())
        return res


def held_out(study, path: Path) -> Path:  # type: ignore[no-untyped-def]
    """The scenes of the study's file that its split leaves out, as a scene file."""
    save_scenes(path, compute_held_out(study), source=f"held out of {study.study.name}")
    return path


def success(table: Path, scenes: Path, out: Path, diameter: float) -> float:
    cmd = [sys.executable, "-m", "vopf_study.cli.main", "validate", "--scenes", str(scenes),
           "--table", str(table), "--robot-diameter", str(diameter), "--out", str(out),
           "--force"]  # fmt: skip
    subprocess.run(cmd, check=True, capture_output=True)
    metrics = json.loads((out / "metrics.json").read_text())
    return float(metrics["planners"]["primary"]["success_rate"])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", type=Path, default=STUDY)
    parser.add_argument("--scenes", type=Path, help="the scene file, instead of the study's")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1])
    parser.add_argument("--modes", nargs="+", default=["full", "raced"],
                        choices=["full", "raced"])  # fmt: skip
    parser.add_argument("--n-gen", type=int, help="generations, instead of the study's")
    args = parser.parse_args()
    study = load_study(args.study)
    if args.n_gen is not None:
        study = dataclasses.replace(study, nsga=dataclasses.replace(study.nsga, n_gen=args.n_gen))
    if args.scenes is not None:
        study = dataclasses.replace(
            study,
            scene=dataclasses.replace(study.scene, file=str(args.scenes.resolve()), bundled=None),
        )
    if study.table.policy is None:
        study = dataclasses.replace(study, table=dataclasses.replace(study.table, policy="min-F"))
    counter = Counter(len(scenes_of(study)), study.rollout.failure_tolerance)
    problem_mod.evaluate_batch = counter  # type: ignore[assignment]
    diameter = study.robots[0].robot_diameter
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        held = held_out(study, Path(tmp) / "held-out.json")
        for seed in args.seeds:
            for mode in args.modes:
                s = dataclasses.replace(
                    study, rollout=dataclasses.replace(study.rollout, race=mode == "raced")
                )
                out = Path(tmp) / f"{mode}-{seed}"
                counter.reset()
                c0, t0 = time.process_time(), time.perf_counter()
                run_study(s, out, seed=seed, force=True, checkpoint=False)
                wall, cpu = time.perf_counter() - t0, time.process_time() - c0
                ok = success(out / "table.json", held, Path(tmp) / f"val-{mode}-{seed}", diameter)
                front = hashlib.sha256((out / "pareto.json").read_bytes()).hexdigest()[:12]
                rows.append((seed, mode, wall, cpu, counter.moves, counter.failed_moves,
                             counter.rollouts, ok, front))  # fmt: skip
                print(f"seed {seed} {mode}: {wall:.1f} s wall, {cpu:.1f} s CPU, "
                      f"{counter.moves:,} moves ({counter.failed_moves:,} in failed rollouts; "
                      f"{counter.infeasible_moves:,} of candidates infeasible on a call over "
                      f"every scene), {counter.rollouts:,} rollouts, held-out success "
                      f"{100 * ok:.1f} %, pareto.json sha256 {front}...", flush=True)  # fmt: skip
    print("\n| seed | mode | wall [s] | CPU [s] | moves | of which failed rollouts | rollouts "
          "| held-out success | pareto.json sha256 |")  # fmt: skip
    print("|---:|---|---:|---:|---:|---:|---:|---:|---|")
    for seed, mode, wall, cpu, moves, failed, n, ok, front in rows:
        print(f"| {seed} | {mode} | {wall:.1f} | {cpu:.1f} | {moves:,} | {failed:,} | {n:,} "
              f"| {100 * ok:.1f} % | `{front}...` |")  # fmt: skip
    by = {(r[0], r[1]): r for r in rows}
    for seed in args.seeds:
        if (seed, "full") in by and (seed, "raced") in by:
            f, r = by[(seed, "full")], by[(seed, "raced")]
            print(
                f"seed {seed}: full / raced: wall {f[2] / r[2]:.2f}x, CPU {f[3] / r[3]:.2f}x, "
                f"moves {f[4] / r[4]:.2f}x; held-out success {100 * (r[7] - f[7]):+.1f} points; "
                f"the same fronts: {f[8] == r[8]}"
            )


if __name__ == "__main__":
    main()
