"""How far the BARN training study's fronts are from converged, generation by generation.

Would fewer generations give the same table? One NSGA-II run of ``--study`` (default:
benchmarks/barn_train_size.toml: population 100, 50 generations, 140 BARN worlds, one
0.4 m robot) per seed, its population kept after every generation. At each step level,
the feasible non-dominated set of the population is scored by its hypervolume in (d,
alphapath), normalised per level: the ideal is the least of each objective over every
feasible point the run ever held at that level, the nadir the 90th percentile, the
reference point 1.1 in both. The table gives that hypervolume at a few generations as
a share of the last generation's, per level (a level with no feasible point in the
run is left out), and its mean over the levels.

Run: python benchmarks/bench_convergence.py [--seeds 1 2 3] [--at 10 20 25 30 40]
"""

from __future__ import annotations

import argparse
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--study", type=Path, default=REPO / "benchmarks" / "barn_train_size.toml")
    parser.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3])
    parser.add_argument("--at", type=int, nargs="+", default=[10, 20, 25, 30, 40])
    args = parser.parse_args()
    # numba, pymoo and the study load when the benchmark runs, not for --help
    import numpy as np
    from pymoo.indicators.hv import HV

    from vopf_study.optimize import algorithms
    from vopf_study.optimize.problem import VOPFProblem
    from vopf_study.studies import compute
    from vopf_study.studies.config import load_study

    study = load_study(args.study)
    scenes = compute.scenes_of(study)
    robot = study.robots[0]
    setting = compute.setting_of(study, scenes, robot, compute.spec_of(study))
    steps = compute.step_levels(robot.robot_radius, study.pareto.step_levels)
    bounds = {"lambda_bounds": study.pareto.lambda_bounds, "eta_bounds": study.pareto.eta_bounds}
    levels_of = VOPFProblem(setting, steps, **bounds).levels_of
    hv = HV(ref_point=np.array([1.1, 1.1]))
    gens = [g for g in args.at if 1 <= g <= study.nsga.n_gen]
    print(f"{study.study.name}: {len(scenes)} worlds, {study.nsga.n_gen} generations; "
          "hypervolume per level as a share of the last generation's\n")  # fmt: skip
    print("| seed | generation | " + " | ".join(f"{s:.3g} m" for s in steps) + " | mean |")
    print("|---:|---:|" + "---:|" * (len(steps) + 1))
    for seed in args.seeds:
        kept: list[tuple[np.ndarray, np.ndarray]] = []

        def keep(algo, kept=kept):  # type: ignore[no-untyped-def]
            pop = algo.pop
            ok = (pop.get("G") <= 0.0).all(axis=1)
            kept.append((levels_of(pop.get("X"))[ok], pop.get("F")[ok]))

        algorithms.run_algorithm1(
            setting, steps, compute.nsga_settings(study), algorithms.sub_seed(seed, 0),
            progress=keep, **bounds,
        )  # fmt: skip
        share = np.full((len(kept), len(steps)), np.nan)
        for k in range(len(steps)):
            every = np.vstack([F[lv == k] for lv, F in kept])
            if len(every) == 0:
                continue
            ideal = every.min(axis=0)
            span = np.percentile(every, 90, axis=0) - ideal
            span[span <= 0.0] = 1.0
            volume = [hv((F[lv == k] - ideal) / span) if (lv == k).any() else 0.0
                      for lv, F in kept]  # fmt: skip
            if volume[-1] > 0.0:
                share[:, k] = np.asarray(volume) / volume[-1]
        for g in gens:
            row = share[g - 1]
            cells = " | ".join("" if np.isnan(v) else f"{v:.3f}" for v in row)
            print(f"| {seed} | {g} | {cells} | {np.nanmean(row):.3f} |", flush=True)


if __name__ == "__main__":
    main()
