"""How a study's cost grows with scenes, population and generations (issue 6).

One run, on the BARN worlds with disc sensing, the escape and the index (the
training study's setting), 0.4 m robot at 0.05 m steps:
- the batch time against the number of scenes (one candidate);
- the batch time against the number of candidates (20 scenes);
- the Algorithm 1 time against the number of generations (population 20, 20 scenes).
Writes a three-panel plot.

Run: python benchmarks/bench_scaling.py [--plot docs/figures/cost-scaling.png]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from vopf_runtime.escape import Escape
from vopf_runtime.sensing import Sensor
from vopf_study import load_scenes
from vopf_study.optimize.algorithms import NSGASettings, run_algorithm1
from vopf_study.optimize.problem import Setting, step_levels
from vopf_study.scenes.bundled import bundled_path

BARN = bundled_path("barn")


def timed(fn, repeat: int = 3) -> float:
    fn()
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--plot", type=Path)
    args = parser.parse_args()
    scenes = load_scenes(BARN)
    kw = dict(sensor=Sensor.disc(2.0), escape=Escape(), index=True, max_steps=3000,
              max_travel=30.0)  # fmt: skip
    rng = np.random.default_rng(0)

    def params(m: int) -> np.ndarray:
        return np.column_stack(
            [rng.uniform(0.1, 1, m), rng.uniform(0.05, 0.2, m), np.full(m, 0.05)]
        )

    one = params(1)
    by_scenes = []
    for k in (10, 25, 50, 100, 200):
        s = Setting(scenes[:k], 0.2, 0.2, **kw)
        by_scenes.append((k, timed(lambda s=s: s.evaluate_here(one))))
    s20 = Setting(scenes[:20], 0.2, 0.2, **kw)
    by_pop = []
    for m in (4, 16, 64, 128):
        p = params(m)
        by_pop.append((m, timed(lambda p=p: s20.evaluate_here(p))))
    by_gen = []
    settings = NSGASettings(pop_size=20, n_gen=1)
    for g in (1, 2, 4, 8):
        st = NSGASettings(**{**settings.__dict__, "n_gen": g})
        run = lambda st=st: run_algorithm1(  # noqa: E731
            s20, step_levels(0.2, 4), st, 1, lambda_bounds=(0.01, 0.99), eta_bounds=(0.02, 0.5)
        )
        by_gen.append((g, timed(run, repeat=1)))
    print("| scenes (1 candidate) | s |\n|---:|---:|")
    for k, t in by_scenes:
        print(f"| {k} | {t:.3f} |")
    print("\n| candidates (20 scenes) | s |\n|---:|---:|")
    for m, t in by_pop:
        print(f"| {m} | {t:.3f} |")
    print("\n| generations (population 20, 20 scenes, Algorithm 1) | s |\n|---:|---:|")
    for g, t in by_gen:
        print(f"| {g} | {t:.3f} |")
    if args.plot:
        from vopf_study.figures.png import pyplot, save_png

        plt = pyplot()

        fig, axes = plt.subplots(1, 3, figsize=(11, 3.2))
        for ax, data, label in (
            (axes[0], by_scenes, "scenes (one candidate)"),
            (axes[1], by_pop, "candidates (20 scenes)"),
            (axes[2], by_gen, "generations (population 20)"),
        ):
            x, y = zip(*data, strict=True)
            ax.plot(x, y, "o-")
            ax.set_xlabel(label)
            ax.set_ylabel("s")
            ax.grid(alpha=0.3)
            ax.set_ylim(bottom=0)
        fig.tight_layout()
        save_png(fig, args.plot, dpi=110)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
