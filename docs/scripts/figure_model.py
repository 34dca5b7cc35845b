"""Figure for docs/model.md: the paper's Figure 1 scene, lam = 0.3 and lam = 0.5.

Left: the scene exactly as the paper states it (robot, obstacle and goal collinear):
the field is symmetric about the line, so the robot can never leave it. Right: the
same scene with the obstacle offset by 0.1 m (the paper's Figure 2 test case),
where the larger lam takes the longer detour and the smaller the close pass.

Run: python docs/scripts/figure_model.py [--out docs/figures/model-figure1.png]
"""

from __future__ import annotations

import argparse
import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from vopf_runtime._atomic import atomic_write_bytes
from vopf_study import paper_figure1, paper_figure2, simulate

STEP = 0.05  # [m]
ETA = 1.0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures/model-figure1.png"))
    args = parser.parse_args()
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharey=True)
    for ax, scene, title in (
        (axes[0], paper_figure1(), "Figure 1 scene, exactly collinear"),
        (axes[1], paper_figure2(), "obstacle offset by 0.1 m (Figure 2 test case)"),
    ):
        for lam, colour in ((0.3, "tab:red"), (0.5, "tab:blue")):
            r = simulate(scene.start, scene.goal, scene.obstacles, lam, ETA, STEP, max_steps=400)
            ax.plot(*r.path.T, ".-", ms=3, lw=1, color=colour,
                    label=f"λ = {lam}: {r.status}, {r.n_moves} moves, "
                          f"closest {r.clearance.min():.2f} m")  # fmt: skip
        ((ox, oy, _),) = scene.obstacles
        ax.plot(ox, oy, "ks", ms=7, label="obstacle")
        ax.plot(*scene.start, "go", label="start")
        ax.plot(*scene.goal, "r*", ms=12, label="goal")
        ax.set_title(title, fontsize=10)
        ax.set_xlabel("x [m]")
        ax.set_aspect("equal")
        ax.legend(fontsize=7, loc="upper left")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("y [m]")
    axes[0].set_ylim(0.7, 1.5)
    fig.suptitle(f"Point robot, η = {ETA}, step {STEP} m, ρ0 = 2 m", fontsize=10)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=130)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(args.out, buf.getvalue())
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
