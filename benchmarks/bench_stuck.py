"""What the stuck rule saves: simulated moves and time, with and without it, in one run.

The shipped tables (0.4 m robot, step 0.05 m, at most 4000 moves) over the 200
bundled BARN worlds, with disc and with lidar sensing, the escape on (the
primary) and off (as the classical baseline runs); the same batches with
``stop_stuck=False``. Runs that reach the goal are identical either way
(tests/test_stuck.py); the failures stop after 182 m without progress instead
of 4000 moves.

Run: python benchmarks/bench_stuck.py [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from vopf_runtime import shipped_table
from vopf_runtime.escape import Escape
from vopf_runtime.sensing import Sensor
from vopf_study import PackedScenes, evaluate_batch, load_barn


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=3)
    args = parser.parse_args()
    packed = PackedScenes.of(load_barn())
    print("| sensing | escape | moves with / without the rule | time with / without |")
    print("|---|---|---:|---:|")
    for sensor, table in ((Sensor.disc(2.0), "default"), (Sensor.lidar(), "default-lidar")):
        entry = shipped_table(table).robot(0.4)
        levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
        for escape in (True, False):
            # the entry as a robot runs it (its escape and kept clearance), or no escape
            kw = {"robot_radius": 0.2, "margin": 0.2, "sensor": sensor, "index": True,
                  "levels": levels, "max_steps": 4000,
                  "escape": Escape.from_spec(entry.escape) if escape else None,
                  "keep": entry.keep if escape else 0.0}  # fmt: skip
            times: dict[bool, list[float]] = {True: [], False: []}
            moves = {}
            for _ in range(args.repeat + 1):  # the first round compiles and warms
                for stop in (True, False):
                    t0 = time.perf_counter()
                    r = evaluate_batch([[0.5, 1.0, 0.05]], packed, stop_stuck=stop, **kw)
                    times[stop].append(time.perf_counter() - t0)
                    moves[stop] = int(r.moves.sum())
            t = {k: statistics.median(v[1:]) for k, v in times.items()}
            print(f"| {sensor.kind} | {'on' if escape else 'off'} | "
                  f"{moves[True]:,} / {moves[False]:,} ({moves[True] / moves[False]:.2f}x) | "
                  f"{t[True]:.2f} s / {t[False]:.2f} s ({t[True] / t[False]:.2f}x) |")  # fmt: skip


if __name__ == "__main__":
    main()
