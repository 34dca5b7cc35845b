"""What the unicycle costs: the kernel's time per control period against the holonomic
robot's time per move, in one run (issue 13's target: at most 1.5x).

The 200 bundled BARN worlds, the shipped lidar entries for a 0.4 m robot with their
escape and kept clearance, lidar sensing (360 beams, 12 m), range noise sigma 0.02 m,
2 % dropout, pose noise sigma 0.01 m, at most 1000 periods (moves). The holonomic
robot runs the `default-lidar` entry at 0.05 m moves; the unicycle (2 m/s, 3 rad/s,
2 m/s^2, 6 rad/s^2, 0.1 s) runs the `default-unicycle` entry, cruising at 2 m/s. Each
batch is timed --repeat times after a warm-up round that compiles; the table gives
the medians, the moves (periods) each batch simulated, and the ratio of the times
per move. The two robots drive different paths (the unicycle's are longer in moves
where it slows, shorter where it speeds), so the ratio is taken per move.
The third robot is the unicycle driven by the DWA peer (docs/peers.md) with the
shipped gains for 0.4 m at 2 m/s and the same sensing, noise and kept clearance.

Run: python benchmarks/bench_unicycle.py [--repeat 5] [--threads N]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numba
import numpy as np

from vopf_runtime import Unicycle, shipped_table
from vopf_runtime.dwa import shipped_dwa_table
from vopf_runtime.escape import Escape
from vopf_runtime.noise import Noise
from vopf_runtime.sensing import Sensor
from vopf_study import PackedScenes, evaluate_batch, load_barn


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--threads", type=int, default=numba.get_num_threads())
    args = parser.parse_args()
    numba.set_num_threads(args.threads)
    packed = PackedScenes.of(load_barn())
    noise = Noise(range_sigma=0.02, dropout=0.02, pose_sigma=0.01, seed=1)
    runs = {}
    for label, table, step, kinematics in (
        ("holonomic", "default-lidar", 0.05, None),
        ("unicycle", "default-unicycle", 0.2, Unicycle()),
        ("dwa", "default-unicycle", 0.2, Unicycle()),
    ):
        entry = shipped_table(table).robot(0.4)
        levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
        kw = {"robot_radius": 0.2, "margin": 0.2, "sensor": Sensor.lidar(), "index": True,
              "levels": levels, "max_steps": 1000, "noise": noise,
              "escape": Escape.from_spec(entry.escape), "keep": entry.keep,
              "kinematics": kinematics}  # fmt: skip
        if label == "dwa":  # the DWA drives instead of the field; no escape
            kw.update(escape=None, dwa=shipped_dwa_table().entry(0.4, 2.0).gains)
        times = []
        for _ in range(args.repeat + 1):  # the first round compiles and warms
            t0 = time.perf_counter()
            r = evaluate_batch([[0.5, 1.0, step]], packed, **kw)
            times.append(time.perf_counter() - t0)
        runs[label] = (statistics.median(times[1:]), int(r.moves.sum()))
    print(f"numba threads: {args.threads}; repeats: {args.repeat}")
    print("| robot | time per batch | moves (periods) | time per move |")
    print("|---|---:|---:|---:|")
    for label, (t, moves) in runs.items():
        print(f"| {label} | {t:.3f} s | {moves:,} | {1e6 * t / moves:.2f} us |")
    (th, mh), (tu, mu) = runs["holonomic"], runs["unicycle"]
    print(f"\nunicycle / holonomic, per move: {(tu / mu) / (th / mh):.2f}x")
    td, md = runs["dwa"]
    print(f"dwa / unicycle (the field), per period: {(td / md) / (tu / mu):.2f}x")


if __name__ == "__main__":
    main()
