"""Table for docs/scenes.md: classical APF and the paper's fixed law on each family.

For each family, N scenes of seed S at the generators' defaults (corridor: 2
turns); every scene rolled out with the classical field (lam 0.6, eta 1, no
virtual obstacle) and the paper's law (lam 0.6, eta 5.15, virtual obstacle), step
0.05 m, a 0.4 m robot, 2000 moves at most, full knowledge of the discs.

Run: python docs/scripts/measure_scene_families.py [--n 40] [--seed 0]
"""

from __future__ import annotations

import argparse
from collections import Counter

from vopf_study.engine.rollout import simulate
from vopf_study.scenes.generators import GENERATORS

PLANNERS = (("classical", 1.0, False), ("paper-fixed", 5.15, True))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    print(f"n = {args.n} scenes per family, seed {args.seed}\n")
    print("| family | planner | reached | collision | max_steps | stalled |")
    print("|---|---|---|---|---|---|")
    for kind, make in GENERATORS.items():
        scenes = make(args.n, seed=args.seed)
        for name, eta, virtual in PLANNERS:
            c = Counter(
                simulate(s.start, s.goal, s.obstacles, 0.6, eta, 0.05, robot_radius=0.2,
                         virtual=virtual).status
                for s in scenes
            )  # fmt: skip
            print(f"| {kind} | {name} | {c['reached']} | {c['collision']} | "
                  f"{c['max_steps']} | {c['stalled']} |")  # fmt: skip


if __name__ == "__main__":
    main()
