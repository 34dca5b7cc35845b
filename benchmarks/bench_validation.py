"""What `vopf validate` costs beside its batch: the widest paths and the noise.

All in one run, as ratios against the same baseline (these machines are shared
and noisy): one planner's batch over the first N bundled BARN worlds (the
shipped lidar table, step 0.05 m) with exact sensing; the same batch with the
noise of the margin-and-noise issue (range sigma 0.02 m, 2 % dropout, pose
sigma 0.01 m); and the widest clearance of each world at 1 cm, uncached (what
the first `vopf validate` of a scene file pays once; later runs read it from
the cache).

Run: python benchmarks/bench_validation.py [--n 20] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from vopf_runtime import shipped_table
from vopf_runtime.noise import Noise
from vopf_runtime.sensing import Sensor
from vopf_study import PackedScenes, evaluate_batch, load_barn
from vopf_study.validation.widest import widest_clearance


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=20, help="BARN worlds (20)")
    parser.add_argument("--repeat", type=int, default=3, help="repeats; medians (3)")
    args = parser.parse_args()
    scenes = load_barn()[: args.n]
    packed = PackedScenes.of(scenes)
    entry = shipped_table("default-lidar").robot(0.4)
    levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
    sensor = Sensor.lidar()
    noise = Noise(range_sigma=0.02, dropout=0.02, pose_sigma=0.01, seed=1)

    def batch(model: Noise | None) -> None:
        evaluate_batch([[0.5, 1.0, 0.05]], packed, robot_radius=0.2, margin=0.2, sensor=sensor,
                       escape=True, index=True, levels=levels, max_steps=4000,
                       noise=model)  # fmt: skip

    def widest() -> None:
        for s in scenes:
            widest_clearance(s, 0.2)

    batch(None), batch(noise), widest_clearance(scenes[0], 0.2)  # compile, warm
    times: dict[str, list[float]] = {"exact": [], "noisy": [], "widest": []}
    for _ in range(args.repeat):  # interleaved: a burst of other work hits all three
        for name, fn in (("exact", lambda: batch(None)), ("noisy", lambda: batch(noise)),
                         ("widest", widest)):  # fmt: skip
            t0 = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t0)
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"{args.n} BARN worlds, lidar, 0.4 m robot, medians of {args.repeat}:")
    base = med["exact"]
    rows = [("batch, exact sensing", base), ("batch, noisy sensing", med["noisy"]),
            ("widest clearances, uncached", med["widest"])]  # fmt: skip
    for label, t in rows:
        print(f"  {label:28s} {t:6.2f} s  ({t / base:.2f}x)")
    print(f"  widest clearance per world: {med['widest'] / args.n:.2f} s")


if __name__ == "__main__":
    main()
