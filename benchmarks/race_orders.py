"""What a race's drop rule and scene order would save: one full run, replayed offline.

Runs the study of ``--study`` (default: benchmarks/barn_train_size.toml) fully
evaluated (``race = false``) in this process and records, for every generation, each
candidate's status and moves on every scene, and each survival's parents and
violations. It then replays racing rules on those records, without simulating again:

* which candidates may be dropped: ``all`` (every candidate infeasible for certain, the
  race before session 26) or ``moot`` (only those the survival says cannot matter if
  infeasible, :meth:`StepNichedSurvival.moot`);
* the scene order of the rounds: ``spread`` (round r holds the scenes j = r modulo the
  number of rounds) or ``failures`` (the scenes failed on most in the earlier
  generations first, as :meth:`Setting.scene_order`);
* the number of rounds.

A candidate is dropped after the first round at which its failures exceed the study's
allowance (collisions are not counted here, so the replay saves a little less than the
race). It prints the moves each rule would simulate, against the full run's.

Run: PYTHONPATH=. python benchmarks/race_orders.py [--study FILE] [--rounds 5 9 20]
"""

from __future__ import annotations

import argparse
import dataclasses
import tempfile
from itertools import pairwise
from pathlib import Path

import numpy as np

from vopf_study.optimize import columns
from vopf_study.optimize import problem as problem_mod
from vopf_study.optimize.algorithms import StepNichedSurvival
from vopf_study.runs.execute import run_study
from vopf_study.studies.config import load_study

REPO = Path(__file__).resolve().parents[1]
STUDY = REPO / "benchmarks" / "barn_train_size.toml"


def record(study) -> tuple[list, list, int]:  # type: ignore[no-untyped-def]
    """Every generation's (moves, failed) per candidate and scene, and every survival's
    (parents' X and violations, children's X, places); the allowed failures."""
    evaluations: list = []
    survivals: list = []
    allowed = [0]
    real_race = problem_mod.Setting.race
    real_moot = columns.ColumnNSGA2._moot

    def race(self, params, moot=None):  # type: ignore[no-untyped-def]
        res = self.evaluate(params)
        evaluations.append((res.moves.copy(), ~self.successes(res)))
        allowed[0] = self.allowed_failures()
        return self.score(res)

    def moot(self, children):  # type: ignore[no-untyped-def]
        n = min(self.pop_size, len(self.pop) + len(children))
        survivals.append((self.pop.X.copy(), self.pop.cv.copy(), children.copy(), n))
        return None

    problem_mod.Setting.race = race  # type: ignore[method-assign]
    columns.ColumnNSGA2._moot = moot  # type: ignore[method-assign]
    try:
        with tempfile.TemporaryDirectory() as tmp:
            run_study(study, Path(tmp) / "run", seed=study.study.seed, force=True,
                      checkpoint=False)  # fmt: skip
    finally:
        problem_mod.Setting.race = real_race  # type: ignore[method-assign]
        columns.ColumnNSGA2._moot = real_moot  # type: ignore[method-assign]
    return evaluations, survivals, allowed[0]


def replay(evaluations, survivals, allowed, who, order, n_rounds):  # type: ignore[no-untyped-def]
    survival = StepNichedSurvival()
    k = evaluations[0][0].shape[1]
    seen = np.zeros(k, dtype=np.int64)
    spread = np.concatenate([np.arange(r, k, n_rounds) for r in range(n_rounds)])
    bounds = np.linspace(0, k, n_rounds + 1).round().astype(np.int64)
    total = 0
    for g, (moves, failed) in enumerate(evaluations):
        m = moves.shape[0]
        if g == 0:
            droppable = np.zeros(m, dtype=bool)  # the first population: no parents
        elif who == "all":
            droppable = np.ones(m, dtype=bool)
        else:
            X, cv, children, n = survivals[g - 1]
            droppable = survival.moot(X, cv, children, n)
        scenes = spread if order == "spread" else spread[np.argsort(-seen[spread], kind="stable")]
        for i in range(m):
            mv, f = moves[i, scenes], failed[i, scenes]
            if not droppable[i]:
                total += int(mv.sum())
                continue
            count = 0
            for a, b in pairwise(bounds):
                total += int(mv[a:b].sum())
                count += int(f[a:b].sum())
                if count > allowed:
                    break
        seen += failed.sum(axis=0)
    return total


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", type=Path, default=STUDY)
    parser.add_argument("--rounds", type=int, nargs="+", default=[5, 9, 20])
    args = parser.parse_args()
    study = load_study(args.study)
    study = dataclasses.replace(study, rollout=dataclasses.replace(study.rollout, race=False))
    evaluations, survivals, allowed = record(study)
    full = sum(int(m.sum()) for m, _ in evaluations)
    print(f"{study.study.name}: {len(evaluations)} generations, {allowed} failures allowed, "
          f"{full:,} moves fully evaluated (the optimiser's populations)\n")  # fmt: skip
    print("| dropped | scene order | rounds | moves | of the full run's |")
    print("|---|---|---:|---:|---:|")
    for who in ("all", "moot"):
        for order in ("spread", "failures"):
            for n_rounds in args.rounds:
                total = replay(evaluations, survivals, allowed, who, order, n_rounds)
                print(f"| {who} | {order} | {n_rounds} | {total:,} | {100 * total / full:.1f} % |")


if __name__ == "__main__":
    main()
