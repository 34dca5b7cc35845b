"""Figure for docs/scenes.md: one scene of each procedural family.

Each panel shows the discs, the start (with the 0.8 m robot the path is
guaranteed for), the goal, the reference path (the grid planner's, shortened by
line of sight) and the classical APF rollout (lam 0.6, eta 1, step 0.05 m,
0.4 m robot, no virtual obstacle), its end marked with a cross.

Run: python docs/scripts/figure_scene_families.py [--out docs/figures/scene-families.png]
"""

from __future__ import annotations

import argparse
import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.collections import PatchCollection
from matplotlib.patches import Circle, Rectangle

from vopf_runtime._atomic import atomic_write_bytes
from vopf_study.engine.rollout import simulate
from vopf_study.scenes.generators import GENERATORS, plan_path

SEED = 1
PANELS = (
    ("disc-field", {}, "disc-field, density 0.1"),
    ("u-trap", {}, "u-trap"),
    ("narrow-gap", {}, "narrow-gap, width 1 m"),
    ("gnron", {}, "gnron"),
    ("corridor", {"turns": 3}, "corridor, 3 turns"),
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures/scene-families.png"))
    args = parser.parse_args()
    fig, axes = plt.subplots(1, len(PANELS), figsize=(17, 5.6))
    for ax, (kind, kw, title) in zip(axes, PANELS, strict=True):
        scene = GENERATORS[kind](1, seed=SEED, **kw)[0]
        obs = np.array(scene.obstacles)
        ax.add_collection(
            PatchCollection([Circle((x, y), r) for x, y, r in obs], fc="0.35", ec="0.1", lw=0.3)
        )
        x0, y0, x1, y1 = scene.meta["planner_bounds"]
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, ls=":", ec="0.6", lw=0.8))
        radius = scene.meta["robot_diameter"] / 2
        ref = plan_path(scene.start, scene.goal, obs, (x0, y0, x1, y1), robot_radius=radius)
        ax.plot(*ref.points.T, "--", color="tab:blue", lw=1.4,
                label="reference path (0.8 m robot)")  # fmt: skip
        run = simulate(scene.start, scene.goal, obs, 0.6, 1.0, 0.05, robot_radius=0.2,
                       virtual=False)  # fmt: skip
        ax.plot(*run.path.T, "-", color="tab:orange", lw=1.6,
                label="classical APF rollout (0.4 m robot)")  # fmt: skip
        ax.plot(*run.path[-1], "x", color="tab:red", ms=10, mew=2.5,
                label="where the rollout ended")  # fmt: skip
        ax.add_patch(Circle(scene.start, radius, fill=False, ec="tab:green", ls="--", lw=1))
        ax.plot(*scene.start, "o", color="tab:green", ms=7, label="start; dashed: the 0.8 m robot")
        ax.plot(*scene.goal, "*", color="tab:red", ms=14, label="goal")
        ax.set_title(f"{title}\n{scene.name}, {len(obs)} discs\nreference "
                     f"{scene.reference_path_length:.2f} m; classical: {run.status}",
                     fontsize=9)  # fmt: skip
        ax.set_aspect("equal")
        ax.set_xlim(x0 - 0.3, x1 + 0.3)
        ax.set_ylim(y0 - 0.3, y1 + 0.3)
        ax.set_xlabel("x [m]")
        ax.grid(alpha=0.25)
    axes[0].set_ylabel("y [m]")
    fig.suptitle(
        f"Procedural scene families, seed {SEED}. Classical APF: λ 0.6, η 1, step 0.05 m, "
        "0.4 m robot, no virtual obstacle; kinematic, no robot dynamics",
        fontsize=10,
    )
    handles, labels = axes[0].get_legend_handles_labels()
    handles.append(Rectangle((0, 0), 1, 1, fill=False, ls=":", ec="0.6"))
    labels.append("planner box")
    fig.legend(handles, labels, loc="lower center", ncol=len(labels), fontsize=9)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(args.out, buf.getvalue())
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
