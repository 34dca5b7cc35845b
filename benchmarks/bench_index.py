"""Cost that follows the obstacles in range: the spatial index against the plain loop.

All in one run, as ratios: per-step cost of one rollout through random fields of
the same density (one obstacle per 2 m^2) from 100 to 10,000 obstacles, plain
loop and indexed; the batch on one thread and two; one parameter set over all
200 BARN scenes (part ``scale``). Issue 14's parts: ``build``, the build time against
the obstacles (``--baseline REV`` times the builder of git revision REV beside it);
``moves``, the cost per move of ``simulate()`` with default arguments, build included;
``threshold``, plain against indexed on small scenes (where ``INDEX_FROM`` comes from).
Optionally writes plots of cost against obstacles.

Run: python benchmarks/bench_index.py [--part scale build moves threshold]
     [--plot docs/figures/cost-vs-obstacles.png] [--plot-build docs/figures/index-build.png]
     [--baseline 5bf6d05]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import time
import types
from pathlib import Path

import numba
import numpy as np

from vopf_runtime.sensing import Sensor
from vopf_study import PackedScenes, Scene, evaluate_batch, load_scenes, simulate
from vopf_study.engine.index import build_index, clear_cache, lazy_index
from vopf_study.engine.kernel import rollout
from vopf_study.engine.rollout import INDEX_FROM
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
            g.listed, g.near_start, g.near_items, np.zeros(4), np.zeros(1), 0, 0.0,
            np.array([0.0, 0.0, 0.0, 1.0]),
            np.array([0.1, np.inf]),
            np.zeros(6), np.zeros(6), path, clear)  # fmt: skip
    n, _, _ = rollout(*args)
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        rollout(*args)
        times.append(time.perf_counter() - t0)
    return statistics.median(times) / (n - 1), n - 1


# --- issue 14: the build, the default path end to end, the threshold -----------------

BUILD_DENSITY = 0.25  # obstacles per m^2 (issue 14's figures)


def random_field(n: int, density: float, seed: int = 0) -> np.ndarray:
    """n discs (radius 0.05 m) uniform in a square at ``density``."""
    rng = np.random.default_rng(seed)
    side = np.sqrt(n / density)
    return np.column_stack([rng.uniform(0, side, n), rng.uniform(0, side, n), np.full(n, 0.05)])


def _best(fn, repeat: int) -> tuple[float, float]:  # type: ignore[no-untyped-def]
    """Least wall time and least CPU time of ``repeat`` calls [s]."""
    walls, cpus = [], []
    for _ in range(repeat):
        c0, t0 = time.process_time(), time.perf_counter()
        fn()
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    return min(walls), min(cpus)


def baseline_builder(rev: str):  # type: ignore[no-untyped-def]
    """``build_index`` of ``vopf_study/engine/index.py`` at git revision ``rev``."""
    src = subprocess.run(["git", "-C", str(REPO), "show", f"{rev}:vopf_study/engine/index.py"],
                         check=True, capture_output=True, text=True).stdout  # fmt: skip
    module = types.ModuleType("baseline_index")
    # source without a file: numba cannot cache it (it compiles it afresh, untimed)
    src = src.replace("@njit(cache=True)", "@njit").replace("@njit(cache=True,", "@njit(")
    exec(compile(src, f"{rev}:index.py", "exec"), module.__dict__)
    return module.build_index


def part_build(repeat: int, baseline: str | None) -> list[tuple[int, float, float]]:
    print(f"build_index at {BUILD_DENSITY} obstacles/m^2, reach 2 m, least of {repeat}"
          + (f"; baseline: build_index at {baseline}" if baseline else "") + "\n")  # fmt: skip
    old = baseline_builder(baseline) if baseline else None
    head = "| obstacles | cells | items | build wall [ms] | build CPU [ms] | ns per obstacle |"
    print(head + (" baseline wall [ms] | baseline / new |" if old else ""))
    print("|---:" * (6 + (2 if old else 0)) + "|")
    build_index(random_field(50, BUILD_DENSITY), 2.0)  # compiled (or loaded) before timing
    rows = []
    for n in (100, 300, 1000, 3000, 10000, 30000, 100000):
        obs = random_field(n, BUILD_DENSITY)
        wall, cpu = _best(lambda obs=obs: build_index(obs, 2.0), repeat)
        g = build_index(obs, 2.0)
        line = (f"| {n} | {g.n_cells} | {g.items.size} | {wall * 1e3:.2f} | {cpu * 1e3:.2f} "
                f"| {cpu / n * 1e9:.0f} |")  # fmt: skip
        if old is not None and n <= 10000:
            ow, _ = _best(lambda obs=obs: old(obs, 2.0), 1 if n >= 3000 else repeat)
            line += f" {ow * 1e3:.1f} | {ow / wall:.2f}x |"
        elif old is not None:
            line += " | |"
        print(line, flush=True)
        rows.append((n, wall, cpu))
    return rows


def part_moves(repeat: int) -> list[tuple[int, float, float, float, bool]]:
    """Cost per move through simulate() with default arguments, build included."""
    moves = 2000
    print(f"\nsimulate() with default arguments (index by INDEX_FROM = {INDEX_FROM}), "
          f"{BUILD_DENSITY} obstacles/m^2, a path of {moves} moves across 90 % of the field "
          f"(step 0.9 side / {moves}), least of {repeat}\n")  # fmt: skip
    print("| obstacles | index | first call ns/move (lazy index, build included) | ratio to 100 "
          "| repeated call ns/move (full index, cached) | ratio to 100 | plain loop ns/move "
          "| lazy index build [µs] | full index build [µs] "
          "| one-move first call [µs] |")  # fmt: skip
    print("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|")
    rows = []
    for n in (100, 300, 1000, 3000, 10000, 30000, 100000):
        side = np.sqrt(n / BUILD_DENSITY)
        obs = random_field(n, BUILD_DENSITY, seed=1)
        lane = np.abs(obs[:, 1] - side / 2) > 0.6  # a free lane for the robot
        obs = np.ascontiguousarray(obs[lane])
        args = ((0.0, side / 2), (1e4, side / 2), obs, 0.6, 0.05, 0.9 * side / moves)
        kw = {"robot_radius": 0.1, "max_steps": moves}
        r = simulate(*args, **kw)
        assert r.n_moves == moves, (n, r.status, r.n_moves)

        def cold(args=args, kw=kw) -> None:  # type: ignore[no-untyped-def]
            clear_cache()
            simulate(*args, **kw)

        first, _ = _best(cold, repeat)
        again, _ = _best(lambda args=args, kw=kw: simulate(*args, **kw), repeat)
        plain, _ = _best(lambda args=args, kw=kw: simulate(*args, **kw, index=False), repeat)
        lazy_build, _ = _best(lambda obs=obs: lazy_index(obs, 2.0), repeat)
        full_build, _ = _best(lambda obs=obs: build_index(obs, 2.0), repeat)

        def one_move(args=args, kw=kw) -> None:  # type: ignore[no-untyped-def]
            clear_cache()  # what a call costs besides its moves: validation, build, setup
            simulate(*args, **{**kw, "max_steps": 1})

        fixed, _ = _best(one_move, repeat)
        rows.append((n, first / moves, again / moves, plain / moves, n >= INDEX_FROM))
        f0, a0 = rows[0][1], rows[0][2]
        used = "yes" if obs.shape[0] >= INDEX_FROM else "no"
        print(f"| {obs.shape[0]} | {used} | {first / moves * 1e9:.0f} "
              f"| {first / moves / f0:.2f} | {again / moves * 1e9:.0f} | {again / moves / a0:.2f} "
              f"| {plain / moves * 1e9:.0f} | {lazy_build * 1e6:.0f} | {full_build * 1e6:.0f} "
              f"| {fixed * 1e6:.0f} |", flush=True)  # fmt: skip
    return rows


def part_threshold(repeat: int) -> None:
    """Plain against indexed per move, small scenes: where the index starts to pay.

    Through ``simulate`` (one path of 2000 moves, every obstacle known), and through
    ``evaluate_batch`` (40 candidates on 8 scenes, disc sensing and the escape, as the
    studies run), at a dense (BARN-like) and a sparse density.
    """
    print("\nwhere the index pays: BARN-like density (5 obstacles/m^2) and issue 14's 0.25; "
          f"simulate(): one rollout of 2000 moves; batch: 40 candidates x 8 scenes, disc "
          f"sensing (2 m) and the escape, at most 1500 moves; least of {repeat}\n")  # fmt: skip
    print("| density | obstacles | plain ns/move | indexed, cached ns/move | indexed, first call "
          "ns/move | plain / cached | plain / first call | batch: plain / indexed |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    rng = np.random.default_rng(0)
    params = np.column_stack([rng.uniform(0.2, 1.5, 40), rng.uniform(0.01, 2.0, 40),
                              rng.choice([0.05, 0.1, 0.2], 40)])  # fmt: skip
    for density in (5.0, 0.25):
        for n in (10, 25, 40, 60, 100, 200, 400):
            obs = random_field(n, density, seed=2)
            side = np.sqrt(n / density)
            obs = np.ascontiguousarray(obs[np.abs(obs[:, 1] - side / 2) > 0.3])
            args = ((0.0, side / 2), (1e4, side / 2), obs, 0.6, 0.05, 0.9 * side / 2000)
            kw = {"robot_radius": 0.1, "max_steps": 2000}
            plain, _ = _best(lambda a=args, k=kw: simulate(*a, **k, index=False), repeat)
            cached, _ = _best(lambda a=args, k=kw: simulate(*a, **k, index=True), repeat)

            def cold(a=args, k=kw) -> None:  # type: ignore[no-untyped-def]
                clear_cache()
                simulate(*a, **k, index=True)

            first, _ = _best(cold, repeat)
            m = simulate(*args, **kw).n_moves
            scenes = []
            for seed in range(8):
                o = random_field(n, density, seed=10 + seed)
                o = np.ascontiguousarray(o[np.abs(o[:, 1] - side / 2) > 0.4])
                scenes.append(Scene(f"s{seed}", (0.0, side / 2), (side, side / 2), o))
            packed = PackedScenes.of(scenes)
            bk = {"robot_radius": 0.1, "margin": 0.05, "max_steps": 1500,
                  "sensor": Sensor.disc(2.0), "escape": True}  # fmt: skip
            bp, _ = _best(lambda k=bk, p=packed: evaluate_batch(params, p, index=False, **k),
                          repeat)  # fmt: skip
            bi, _ = _best(lambda k=bk, p=packed: evaluate_batch(params, p, index=True, **k),
                          repeat)  # fmt: skip
            print(f"| {density} | {obs.shape[0]} | {plain / m * 1e9:.0f} | {cached / m * 1e9:.0f} "
                  f"| {first / m * 1e9:.0f} | {plain / cached:.2f} | {plain / first:.2f} "
                  f"| {bp / bi:.2f} |", flush=True)  # fmt: skip


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--part", nargs="+", default=["scale", "build", "moves", "threshold"],
                        choices=["scale", "build", "moves", "threshold"])  # fmt: skip
    parser.add_argument("--plot", type=Path)
    parser.add_argument("--plot-build", type=Path)
    parser.add_argument("--baseline", help="git revision whose build_index to time beside")
    args = parser.parse_args()
    built = moved = None
    if "build" in args.part:
        built = part_build(args.repeat, args.baseline)
    if "moves" in args.part:
        moved = part_moves(args.repeat)
    if "threshold" in args.part:
        part_threshold(args.repeat)
    if args.plot_build and built and moved:
        from vopf_study.figures.png import pyplot, save_png

        plt = pyplot()
        fig, (a, b) = plt.subplots(1, 2, figsize=(9, 3.4))
        a.loglog([r[0] for r in built], [r[1] * 1e3 for r in built], "o-", label="wall")
        a.loglog([r[0] for r in built], [r[2] * 1e3 for r in built], "s--", label="CPU")
        a.set_xlabel(f"obstacles ({BUILD_DENSITY} per m²)")
        a.set_ylabel("build_index [ms]")
        a.legend()
        n = [r[0] for r in moved]
        b.loglog(n, [r[1] * 1e9 for r in moved], "o-", label="first call (lazy, build included)")
        b.loglog(n, [r[2] * 1e9 for r in moved], "s-", label="repeated call (full, cached)")
        b.loglog(n, [r[3] * 1e9 for r in moved], "^:", label="plain loop (index=False)")
        b.set_xlabel("obstacles")
        b.set_ylabel("simulate() ns per move, 2000 moves")
        b.legend(fontsize=8)
        for ax in (a, b):
            ax.grid(alpha=0.3, which="both")
        fig.tight_layout()
        save_png(fig, args.plot_build, dpi=120)
        print(f"wrote {args.plot_build}")
    if "scale" not in args.part:
        return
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
