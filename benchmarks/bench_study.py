"""Benchmarks of the studies (issue 3); figures go to docs/performance.md.

    PYTHONPATH=. python benchmarks/bench_study.py            # all three parts
    PYTHONPATH=. python benchmarks/bench_study.py --part generation
    PYTHONPATH=. python benchmarks/bench_study.py --part reproduce --repeat 3
    PYTHONPATH=. python benchmarks/bench_study.py --part reproduce --baseline REV --repeat 3
    PYTHONPATH=. python benchmarks/bench_study.py --part seeds --seeds 1 2 3 4 5 [--study F]
    PYTHONPATH=. python benchmarks/bench_study.py --part columns --repeat 3

(a) ``reproduce``: wall time of ``vopf reproduce`` in a fresh process, with numba's
    cache warm (one untimed run first), with ``--workers 1`` and with the default (the
    section 3.4 robots in a process per core), interleaved: their ratio; or, with
    ``--baseline REV``, that revision against this tree.
(b) ``generation``: seconds per NSGA-II generation at population 100: pymoo's
    stock NSGA-II on ZDT1 (a trivial vectorised problem) beside Algorithm 1 (the
    step-niched survival, the rounding repair, the stratified sampling) on the
    same ZDT1 with a step-level variable added, and Algorithm 1 on the real
    section 3.4 problem (100 rollouts per generation); ratios to pymoo's.
(d) ``columns``: the section 3.4 study's NSGA-II runs (studies/paper_3_4.toml, the
    0.7 m robot) with pymoo's own classes and with vopf's NSGA-II on arrays
    (vopf_study/optimize/columns.py), interleaved in one process: Algorithm 1 at
    population 800 and one per-level NSGA-II at population 80, the study's
    generations; seconds per generation, their ratio, whether the final
    populations are the same bit for bit, and what a checkpoint of each costs.
(c) ``seeds``: Algorithm 1 and per-level NSGA-II against the grid of
    studies/paper_3_4.toml for several seeds: the least hypervolume ratio per step level.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent


def bench_reproduce(repeat: int, baseline: str | None = None) -> None:
    """``vopf reproduce`` with the robots one after the other (``--workers 1``) and with
    the default (a process per core), interleaved in one run: their times and ratio.
    With ``baseline`` (a git revision, checked out into a temporary worktree): that
    revision against this tree, both with the default workers, and whether the
    section 3.4 fronts are the same bytes."""
    with tempfile.TemporaryDirectory() as tmp:
        if baseline is None:
            modes = {"--workers 1": (ROOT, ["--workers", "1"]), "default workers": (ROOT, [])}
        else:
            base = Path(tmp) / "baseline"
            subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", str(base),
                            baseline], check=True, capture_output=True)  # fmt: skip
            modes = {f"at {baseline}": (base, []), "this tree": (ROOT, [])}
        try:
            times = _reproduce_times(modes, repeat, Path(tmp))
        finally:
            if baseline is not None:
                subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force",
                                str(base)], check=True, capture_output=True)  # fmt: skip
    for name, ts in times.items():
        print(f"(a) vopf reproduce {name}, warm numba cache, {repeat} runs: "
              f"median {statistics.median(ts):.1f} s, min {min(ts):.1f} s, "
              f"max {max(ts):.1f} s")  # fmt: skip
    a, b = times.values()
    ratios = [x / y for x, y in zip(a, b, strict=True)]
    first, second = times
    print(f"    {first} / {second}, run by run: {', '.join(f'{r:.2f}x' for r in ratios)}; "
          f"cores: {len(os.sched_getaffinity(0))}")  # fmt: skip


def _reproduce_times(
    modes: dict[str, tuple[Path, list[str]]], repeat: int, tmp: Path
) -> dict[str, list[float]]:
    fronts: dict[str, bytes] = {}
    times: dict[str, list[float]] = {name: [] for name in modes}
    for i in range(repeat + 1):  # the first round untimed: numba's cache warm for each tree
        for k, (name, (tree, extra)) in enumerate(modes.items()):
            out = tmp / f"rep-{k}-{i}"
            cmd = [sys.executable, "-m", "vopf_study.cli.main", "reproduce", "--out", str(out),
                   *extra]  # fmt: skip
            t = time.perf_counter()
            subprocess.run(cmd, env=dict(os.environ, PYTHONPATH=str(tree)), cwd=tree,
                           check=True, capture_output=True)  # fmt: skip
            if i:
                times[name].append(time.perf_counter() - t)
            fronts[name] = (out / "runs" / "paper_3_4" / "pareto.json").read_bytes()
            shutil.rmtree(out)
    same = len(set(fronts.values())) == 1
    print(f"    section 3.4 fronts (pareto.json) the same bytes in every mode: {same}")
    return times


def _per_generation(make_algo, problem, n_gen: int, seed: int) -> float:  # type: ignore[no-untyped-def]
    from vopf_study.optimize.algorithms import drive

    algo = make_algo()
    t = time.perf_counter()
    drive(algo, problem, n_gen, seed)
    return (time.perf_counter() - t) / n_gen


def bench_generation(n_gen: int, repeat: int) -> None:
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.core.problem import Problem
    from pymoo.problems import get_problem

    from vopf_study import SEC_3_4, paper_figure2
    from vopf_study.optimize.algorithms import NSGASettings, algorithm1
    from vopf_study.optimize.problem import Setting, VOPFProblem, step_levels

    zdt1 = get_problem("zdt1", n_var=30)

    class ZDT1Levels(Problem):
        """ZDT1 over x[0], x[1] and 28 more variables, plus a step level in column 2."""

        def __init__(self) -> None:
            xl = np.zeros(31)
            xu = np.ones(31)
            xu[2] = 9.0
            super().__init__(n_var=31, n_obj=2, n_ieq_constr=1, xl=xl, xu=xu)

        def _evaluate(self, X, out, *args, **kwargs):  # type: ignore[no-untyped-def]
            Z = np.delete(X, 2, axis=1)
            out["F"] = zdt1.evaluate(Z)
            out["G"] = np.zeros((X.shape[0], 1))

    settings = NSGASettings(pop_size=100, n_gen=n_gen)
    R = 0.35
    vopf = VOPFProblem(Setting([paper_figure2()], R, 0.75 * R, SEC_3_4), step_levels(R))
    cases = [
        ("pymoo NSGA-II on ZDT1", lambda: NSGA2(pop_size=100), zdt1),
        ("Algorithm 1 on ZDT1 + step level", lambda: algorithm1(settings), ZDT1Levels()),
        ("Algorithm 1 on the 3.4 problem", lambda: algorithm1(settings), vopf),
    ]
    for _, make, problem in cases:  # warm-up: imports, numba dispatch
        _per_generation(make, problem, 5, 0)
    res = {name: [] for name, _, _ in cases}
    for r in range(repeat):
        for name, make, problem in cases:
            res[name].append(_per_generation(make, problem, n_gen, r))
    # the machine is shared: the least of the interleaved repeats is the least disturbed
    base = min(res[cases[0][0]])
    print(f"(b) seconds per generation at population 100 ({n_gen} generations, least of "
          f"{repeat} interleaved runs; median in brackets):")  # fmt: skip
    for name, _, _ in cases:
        m = min(res[name])
        print(f"    {name:34s} {m * 1e3:7.2f} ms ({statistics.median(res[name]) * 1e3:6.2f})"
              f"   ratio to pymoo {m / base:5.2f}")  # fmt: skip


def bench_columns(repeat: int, n_gen: int | None) -> None:
    from vopf_study.cli.run import default_studies_dir
    from vopf_study.optimize.algorithms import algorithm1, drive, plain_nsga2
    from vopf_study.optimize.problem import Setting, VOPFProblem, step_levels
    from vopf_study.studies.compute import nsga_settings, scenes_of, spec_of
    from vopf_study.studies.config import load_study

    study = load_study(default_studies_dir() / "paper_3_4.toml")
    settings = nsga_settings(study)
    gens = settings.n_gen if n_gen is None else n_gen
    robot = study.robots[0]
    setting = Setting(scenes_of(study), robot.robot_radius, robot.safety_margin, spec_of(study))
    steps = step_levels(robot.robot_radius, study.pareto.step_levels)
    bounds = {"lambda_bounds": study.pareto.lambda_bounds, "eta_bounds": study.pareto.eta_bounds}
    per_level = settings.pop_size // len(steps)
    cases = {
        f"Algorithm 1, population {settings.pop_size}": (
            lambda stock: algorithm1(settings, stock=stock), VOPFProblem(setting, steps, **bounds)),
        f"per-level NSGA-II, population {per_level}": (
            lambda stock: plain_nsga2(settings, per_level, stock=stock),
            VOPFProblem(setting, [steps[len(steps) // 2]], **bounds)),
    }  # fmt: skip
    print(f"(d) pymoo's classes against vopf's NSGA-II on arrays, {robot.label}, "
          f"{gens} generations, least of {repeat} interleaved runs "
          f"(median in brackets):")  # fmt: skip
    for name, (make, problem) in cases.items():
        drive(make(False), problem, 3, 0)  # warm-up: imports, numba dispatch
        times: dict[bool, list[float]] = {True: [], False: []}  # stock (pymoo), arrays
        final: dict[bool, np.ndarray] = {}
        for _ in range(repeat):
            for stock in (True, False):
                t = time.perf_counter()
                algo = drive(make(stock), problem, gens, 1)
                times[stock].append((time.perf_counter() - t) / gens)
                final[stock] = np.column_stack([algo.pop.get("X"), algo.pop.get("F")])
        same = final[True].shape == final[False].shape and bool(np.all(final[True] == final[False]))
        dumps = {stock: _dump_seconds(make(stock), problem) for stock in (True, False)}
        a, b = min(times[True]), min(times[False])
        ratios = ", ".join(f"{x / y:.2f}x" for x, y in zip(times[True], times[False], strict=True))
        med = {k: statistics.median(v) * 1e3 for k, v in times.items()}
        print(f"    {name:36s} pymoo {a * 1e3:7.2f} ms ({med[True]:.2f})"
              f"  arrays {b * 1e3:7.2f} ms ({med[False]:.2f})"
              f"  {a / b:.2f}x (run by run {ratios}); same final population: {same}")  # fmt: skip
        (ts, ns), (ta, na) = dumps[True], dumps[False]
        print(f"    {'':36s} a checkpoint of its state: pymoo {ts * 1e3:.1f} ms, "
              f"{ns / 1e3:.0f} kB; arrays {ta * 1e3:.2f} ms, {na / 1e3:.0f} kB "
              f"(least of 5)")  # fmt: skip


def _dump_seconds(algo, problem) -> tuple[float, int]:  # type: ignore[no-untyped-def]
    """The least time of five checkpoints (``dump_algorithm``) of ``algo`` after 3
    generations, and the checkpoint's size [bytes]."""
    from vopf_study.optimize.algorithms import drive
    from vopf_study.optimize.checkpoint import dump_algorithm

    drive(algo, problem, 3, 0)
    best = float("inf")
    for _ in range(5):
        t = time.perf_counter()
        data = dump_algorithm(algo)
        best = min(best, time.perf_counter() - t)
    return best, len(data)


def bench_seeds(seeds: list[int], study_file: str | None) -> None:
    from vopf_study.cli.run import default_studies_dir
    from vopf_study.optimize.algorithms import run_algorithm1, run_per_level, sub_seed
    from vopf_study.optimize.grid import axis, compare_to_grid, grid_fronts
    from vopf_study.optimize.problem import Setting, step_levels
    from vopf_study.studies.compute import nsga_settings, scenes_of, spec_of
    from vopf_study.studies.config import load_study

    study = load_study(study_file or default_studies_dir() / "paper_3_4.toml")
    settings = nsga_settings(study)
    bounds = {"lambda_bounds": study.pareto.lambda_bounds, "eta_bounds": study.pareto.eta_bounds}
    for i, robot in enumerate(study.robots):
        setting = Setting(scenes_of(study), robot.robot_radius, robot.safety_margin,
                          spec_of(study))  # fmt: skip
        steps = step_levels(robot.robot_radius, study.pareto.step_levels)
        g = grid_fronts(setting, steps, axis(study.pareto.lambda_bounds, study.grid.lambda_count),
                        axis(study.pareto.eta_bounds, study.grid.eta_count))  # fmt: skip
        a1r, plr = [], []
        for seed in seeds:
            s = sub_seed(seed, i)
            a1 = run_algorithm1(setting, steps, settings, s, **bounds)
            pl = run_per_level(setting, steps, settings, s, **bounds)
            a1r.append([x.ratio for x in compare_to_grid(a1, g)])
            plr.append([x.ratio for x in compare_to_grid(pl, g)])
        a1r_, plr_ = np.array(a1r), np.array(plr)
        print(f"(c) {robot.label}: {a1.evaluations} evaluations per method, grid {g.evaluations} "
              f"({a1.evaluations / g.evaluations:.1%}); seeds {seeds}")  # fmt: skip
        print("    step [m]   A1 min   A1 mean   per-level min   per-level mean")
        for k, step in enumerate(steps):
            print(f"    {step:8.4f}   {a1r_[:, k].min():6.3f}   {a1r_[:, k].mean():7.3f}   "
                  f"{plr_[:, k].min():13.3f}   {plr_[:, k].mean():14.3f}")  # fmt: skip
        print(f"    runs with every level >= 0.98: Algorithm 1 "
              f"{int((a1r_.min(axis=1) >= 0.98).sum())}/{len(seeds)}, per level "
              f"{int((plr_.min(axis=1) >= 0.98).sum())}/{len(seeds)}")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=["reproduce", "generation", "seeds", "columns", "all"],
                    default="all")  # fmt: skip
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--n-gen", type=int, default=None,
                    help="generations (--part generation: 100; columns: the study's)")  # fmt: skip
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2, 3, 4, 5])
    ap.add_argument("--study", help="pareto study file for --part seeds (paper_3_4.toml)")
    ap.add_argument("--baseline", metavar="REV",
                    help="--part reproduce: this git revision against this tree")  # fmt: skip
    args = ap.parse_args()
    if args.part in ("generation", "all"):
        bench_generation(args.n_gen or 100, args.repeat)
    if args.part in ("reproduce", "all"):
        bench_reproduce(args.repeat, args.baseline)
    if args.part in ("columns", "all"):
        bench_columns(args.repeat, args.n_gen)
    if args.part in ("seeds", "all"):
        bench_seeds(args.seeds, args.study)


if __name__ == "__main__":
    main()
