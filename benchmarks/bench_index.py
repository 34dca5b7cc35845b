"""Cost that follows the obstacles in range: the spatial index against the plain loop.

All in one run, as ratios: per-step cost of one rollout through random fields of
the same density (one obstacle per 2 m^2) from 100 to 10,000 obstacles, plain
loop and indexed; the batch on one thread and two; one parameter set over all
200 BARN scenes. Optionally writes a plot of cost against obstacles.

Run: python benchmarks/bench_index.py [--plot docs/figures/cost-vs-obstacles.png]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numba
import numpy as np

from vopf_study import PackedScenes, evaluate_batch, load_scenes
from vopf_study.engine.index import build_index
from vopf_study.engine.kernel import rollout
from vopf_study.scenes.bundled import bundled_path

REPO = Path(__file__).resolve().parents[1]
BARN = bundled_path("barn")
DENSITY = 0.5  # obstacles per m^2
STEPS = 2000
STEP = 0.05  # [m]


def field(n: int, seed: int = 0) -> tuple[np.ndarray, tuple[float, float], tuple[float, float]]:
    """n small discs at DENSITY in a square, with a free lane along y = 0 for the robot.

    The goal lies far beyond the square; the rollout is cut while the robot is
    still inside it (:func:`moves_inside`).
    """
    rng = np.random.default_rng(seed)
    side = np.sqrt(n / DENSITY)
    x = rng.uniform(0, side, n)
    y = rng.uniform(-side / 2, side / 2, n)
    y = np.where(np.abs(y) < 0.6, np.sign(y + 1e-12) * (0.6 + np.abs(y)), y)
    obs = np.column_stack([x, y, np.full(n, 0.05)])
    return np.ascontiguousarray(obs), (0.0, 0.0), (1e4, 0.0)


def moves_inside(n: int) -> int:
    return min(STEPS, int(0.9 * np.sqrt(n / DENSITY) / STEP))


def per_step(obs, start, goal, index: bool, repeat: int) -> tuple[float, int]:
    reach = 2.0
    g = build_index(obs, reach)
    steps = moves_inside(obs.shape[0])
    path = np.empty((steps + 1, 2))
    clear = np.empty(steps + 1)
    esc = np.zeros(6)
    levels = np.zeros((0, 3))
    policy = np.array([0.0, STEP, STEP, 1.0])  # constant step
    args = (*start, *goal, obs, 0.6, 0.05, STEP, 0.1, 1.0, 2.0, True, steps,
            0, 2.0, 1, 0.1, False, esc, levels, 0, policy, index, g.meta, g.start, g.items,
            g.near_start, g.near_items, np.zeros(4), np.array([0.1, np.inf]), path,
            clear)  # fmt: skip
    n, _, _ = rollout(*args)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        rollout(*args)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) / (n - 1), n - 1


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--plot", type=Path)
    args = parser.parse_args()
    print(f"random fields at {DENSITY} obstacles/m^2, moves of {STEP} m across 90 % of the "
          f"field (at most {STEPS}), medians of {args.repeat}\n")  # fmt: skip
    print("| obstacles | in range (mean) | plain ns/step | indexed ns/step | plain / indexed "
          "| indexed ns per in-range obstacle-step |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|---:|")
    rows = []
    for n in (100, 300, 1000, 3000, 10000):
        obs, start, goal = field(n)
        tp, _ = per_step(obs, start, goal, False, args.repeat)
        ti, _ = per_step(obs, start, goal, True, args.repeat)
        g = build_index(obs, 2.0)
        in_range = DENSITY * np.pi * (2.0 + 0.05) ** 2  # expected discs within rho0
        rows.append((n, tp, ti, g.mean_list_length))
        print(f"| {n} | {in_range:.1f} | {tp * 1e9:.0f} | {ti * 1e9:.0f} | {tp / ti:.1f} "
              f"| {ti / in_range * 1e9:.2f} |")  # fmt: skip
    ratio = rows[-1][2] / rows[0][2]
    print(f"\nindexed cost per step, 10,000 / 100 obstacles: {ratio:.2f}x (target <= 2x)")

    scenes = load_scenes(BARN)
    packed = PackedScenes.of(scenes)
    params = np.array([[0.6, 0.1, 0.05]])
    kw = dict(robot_radius=0.2, margin=0.2, max_steps=4000)
    out = {}
    for index in (False, True):
        evaluate_batch(params, packed, **kw, index=index)  # warm
        t = []
        for _ in range(args.repeat):
            t0 = time.perf_counter()
            res = evaluate_batch(params, packed, **kw, index=index)
            t.append(time.perf_counter() - t0)
        out[index] = statistics.median(t)
    print(f"\nBARN, one parameter set over {len(scenes)} scenes "
          f"({int(res.moves.sum())} moves): plain {out[False]:.3f} s, indexed {out[True]:.3f} s "
          f"(target <= 0.5 s), plain / indexed {out[False] / out[True]:.1f}")  # fmt: skip

    if numba.config.NUMBA_NUM_THREADS >= 2:
        rng = np.random.default_rng(2)
        cand = np.column_stack(
            [rng.uniform(0.2, 1, 64), rng.uniform(0.05, 0.5, 64), np.full(64, 0.05)]
        )
        times = {}
        for threads in (1, 2):
            numba.set_num_threads(threads)
            evaluate_batch(cand[:2], packed, **kw, index=True)
            t = []
            for _ in range(max(3, args.repeat // 2)):
                t0 = time.perf_counter()
                evaluate_batch(cand, packed, **kw, index=True)
                t.append(time.perf_counter() - t0)
            times[threads] = statistics.median(t)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)
        print(f"batch of 64 candidates x 200 BARN scenes, indexed: 1 thread {times[1]:.2f} s, "
              f"2 threads {times[2]:.2f} s, speed-up {times[1] / times[2]:.2f}x "
              f"(target >= 1.8x)")  # fmt: skip

    if args.plot:
        from vopf_study.figures.png import pyplot, save_png

        plt = pyplot()

        n = [r[0] for r in rows]
        fig, ax = plt.subplots(figsize=(5, 3.4))
        ax.loglog(n, [r[1] * 1e9 for r in rows], "o-", label="plain loop")
        ax.loglog(n, [r[2] * 1e9 for r in rows], "s-", label="spatial index")
        ax.set_xlabel("obstacles in the scene (same density)")
        ax.set_ylabel("ns per step")
        ax.grid(alpha=0.3, which="both")
        ax.legend()
        fig.tight_layout()
        save_png(fig, args.plot, dpi=120)
        print(f"wrote {args.plot}")


if __name__ == "__main__":
    main()
