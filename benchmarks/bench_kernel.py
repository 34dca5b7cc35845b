"""Cost of the jitted rollout per step and per obstacle-step, against pure Python.

Every figure is measured in this one run, so the ratios hold on a noisy, shared
machine: the jitted kernel (`vopf_study.engine.kernel.rollout`) and the same law run
as a plain-Python loop (`vopf_runtime.law.net_force` and `advance`) on the same
scenes; then the parallel batch (`vopf_study.evaluate_batch`) on one thread and
on two.

Run: python benchmarks/bench_kernel.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np

from vopf_runtime import law
from vopf_study import Scene, evaluate_batch
from vopf_study.engine import kernel
from vopf_study.engine.index import plain as plain_index

STEPS = 2000  # moves per rollout: the goal is far, so every rollout runs all of them
STEP = 0.1  # [m]


def scene_with(n: int, seed: int = 0) -> tuple[np.ndarray, tuple[float, float]]:
    """n point obstacles 1-3 m beside a 300 m straight run: always in play, never hit."""
    rng = np.random.default_rng(seed)
    obs = np.column_stack(
        [rng.uniform(0, 200, n), rng.choice([-1, 1], n) * rng.uniform(1.0, 3.0, n), np.zeros(n)]
    )
    return np.ascontiguousarray(obs), (300.0, 0.0)


def time_numba(obs: np.ndarray, goal: tuple[float, float], repeat: int) -> tuple[float, int]:
    path = np.empty((STEPS + 1, 2))
    clearance = np.empty(STEPS + 1)
    g = plain_index()
    args = (
        0.0,
        0.0,
        *goal,
        obs,
        0.6,
        1.0,
        STEP,
        0.0,
        1.0,
        2.0,
        True,
        STEPS,
        0,
        2.0,
        1,
        0.1,
        False,
        np.zeros(6),
        np.zeros((0, 3)),
        0,
        np.array([0.0, STEP, STEP, 1.0]),
        False,
        g.meta,
        g.start,
        g.items,
        g.listed,
        g.near_start,
        g.near_items,
        np.zeros(4),  # no noise
        np.zeros(1),  # no table of draws (the noise's)
        0,
        0.0,  # no keep
        np.array([0.0, 0.0, 0.0, 1.0]),  # no disc memory
        np.array([0.1, np.inf]),  # no stuck rule
        np.zeros(6),  # holonomic
        np.zeros(6),  # the field, not the DWA
        path,
        clearance,
    )  # fmt: skip: the kernel's arguments, plain loop, paper's law
    n, _, _ = kernel.rollout(*args)  # compile / warm
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        kernel.rollout(*args)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), n - 1


def time_python(obs: np.ndarray, goal: tuple[float, float], repeat: int, steps: int) -> float:
    rows = [tuple(o) for o in obs.tolist()]
    gx, gy = goal

    def run() -> None:
        qx, qy = 0.0, 0.0
        for _ in range(steps):
            fx, fy, _ = law.net_force(qx, qy, gx, gy, rows, 0.6, 1.0, 1.0, 2.0, True)
            qx, qy, _ = law.advance(qx, qy, gx, gy, fx, fy, STEP)

    times = []
    for _ in range(max(3, repeat // 2)):
        t0 = time.perf_counter()
        run()
        times.append(time.perf_counter() - t0)
    return statistics.median(times) / steps


def time_batch(n: int, threads: int, repeat: int, m: int = 64) -> float:
    obs, goal = scene_with(n)
    scene = Scene(f"bench-{n}", (0.0, 0.0), goal, obs)
    rng = np.random.default_rng(1)
    params = np.column_stack([rng.uniform(0.3, 0.9, m), rng.uniform(0.5, 2.0, m), np.full(m, STEP)])
    numba.set_num_threads(threads)
    res = evaluate_batch(params, scene, robot_radius=0.0, margin=0.1, max_steps=STEPS)
    total_moves = int(res.moves.sum())
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        evaluate_batch(params, scene, robot_radius=0.0, margin=0.1, max_steps=STEPS)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) / total_moves


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7)
    args = parser.parse_args()
    print(f"numba {numba.__version__}, {numba.config.NUMBA_NUM_THREADS} threads available; "
          f"{STEPS} moves per rollout, medians of {args.repeat} runs\n")  # fmt: skip
    print("| obstacles | numba ns/step | numba ns/obstacle-step | Python ns/step "
          "| Python ns/obstacle-step | Python / numba |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|---:|")
    per_step = {}
    for n in (1, 10, 50):
        obs, goal = scene_with(n)
        t, moves = time_numba(obs, goal, args.repeat)
        assert moves == STEPS, moves
        tn = t / moves
        tp = time_python(obs, goal, args.repeat, steps=400)
        per_step[n] = tn
        print(f"| {n} | {tn * 1e9:.1f} | {tn / n * 1e9:.2f} | {tp * 1e9:.0f} | "
              f"{tp / n * 1e9:.0f} | {tp / tn:.0f} |")  # fmt: skip
    slope = (per_step[50] - per_step[1]) / 49
    print(f"\nfit of the jitted rollout: {per_step[1] * 1e9 - slope * 1e9:.1f} ns per step "
          f"+ {slope * 1e9:.2f} ns per obstacle-step\n")  # fmt: skip
    if numba.config.NUMBA_NUM_THREADS >= 2:
        print("| obstacles | batch 1 thread ns/step | batch 2 threads ns/step | speed-up |")
        print("|---:|---:|---:|---:|")
        for n in (1, 10, 50):
            one = time_batch(n, 1, args.repeat)
            two = time_batch(n, 2, args.repeat)
            print(f"| {n} | {one * 1e9:.1f} | {two * 1e9:.1f} | {one / two:.2f}x |")
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


if __name__ == "__main__":
    main()
