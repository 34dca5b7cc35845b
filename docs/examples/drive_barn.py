"""Drive a robot through one BARN scene with the runtime Controller and the default table.

The step size changes along the way: slower near obstacles. At every step the
Controller senses the discs within 2 m, picks the step size from the clearance
it sees (a ``vopf_runtime.policy.StepPolicy``) and looks up (lambda, eta) for
that step in the table.
The figure shows the path coloured by the lambda in use.

Run from the repository root (the BARN worlds ship with the package, in
``vopf_study/scenes/data/barn-200.json``)::

    python docs/examples/drive_barn.py
    python docs/examples/drive_barn.py --scene barn-047 --diameter 0.3 --out /tmp/p.png
    python docs/examples/drive_barn.py --scenes path/to/scenes.json --table my-table.json
    python docs/examples/drive_barn.py --all --diameter 0.4   # every scene: outcome counts

Needs matplotlib (the ``study`` extra); the Controller itself needs nothing but
the standard library.
"""

from __future__ import annotations

import argparse
import io
import itertools
import json
import math
import sys
from collections import Counter
from pathlib import Path
from typing import Any

from vopf_runtime import Controller, default_table, load_table
from vopf_runtime._atomic import atomic_write_bytes
from vopf_runtime.policy import StepPolicy


def repo_root() -> Path:
    """The folder holding pyproject.toml, above this file."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        if (parent / "pyproject.toml").is_file():
            return parent
    return here.parents[2]


DEFAULT_SCENES = Path("vopf_study") / "scenes" / "data" / "barn-200.json"  # from the repo root
DEFAULT_OUT = Path("docs") / "figures" / "drive-barn.png"


def step_policy(radius: float) -> StepPolicy:
    """Slower near obstacles: 0.1 R at contact, rising linearly to R at a 1 m gap.

    The gap is the one between the robot's disc and the nearest sensed surface;
    the steps span the table's levels 0.1 R .. 1.0 R. The study's rollouts use
    the same policy (``vopf_study.simulate(..., policy=...)``).
    """
    return StepPolicy.by_clearance(0.1 * radius, radius, slow_within=1.0)


def drive(controller: Controller, scene: dict[str, Any], max_steps: int = 3000) -> dict[str, Any]:
    radius = controller.robot_radius
    policy = step_policy(radius)
    q = (float(scene["start"][0]), float(scene["start"][1]))
    goal = (float(scene["goal"][0]), float(scene["goal"][1]))
    obstacles = [tuple(o) for o in scene["obstacles"]]
    path, lams, steps, clearances = [q], [], [], []
    status = "max_steps"
    for _ in range(max_steps):
        # the controller senses the discs within 2 m and picks the step from the gap
        res = controller.step(q, goal, obstacles, policy)
        if res.clearance < radius:
            status = "collision"
            break
        if res.status == "stalled":
            status = "stalled"
            break
        q = res.position
        path.append(q)
        lams.append(res.lam)
        steps.append(res.step_size)
        clearances.append(res.clearance - radius)
        if res.status == "reached":
            status = "reached"
            break
    length = sum(math.dist(a, b) for a, b in itertools.pairwise(path))
    return {
        "status": status,
        "path": path,
        "lam": lams,
        "step": steps,
        "clearance": clearances,
        "length": length,
    }


def plot(scene: dict[str, Any], run: dict[str, Any], diameter: float, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.collections import LineCollection
    from matplotlib.patches import Circle

    fig, ax = plt.subplots(figsize=(5.2, 7.5), dpi=120)
    for x, y, r in scene["obstacles"]:
        ax.add_patch(Circle((x, y), r, color="0.35", lw=0))
    pts = run["path"]
    segments = [[pts[i], pts[i + 1]] for i in range(len(pts) - 1)]
    lc = LineCollection(segments, cmap="viridis", linewidths=2.2)
    lc.set_array(run["lam"])
    ax.add_collection(lc)
    ax.scatter([p[0] for p in pts], [p[1] for p in pts], s=3, color="black", zorder=3, lw=0)
    fig.colorbar(lc, ax=ax, label="lambda in use", shrink=0.7)
    ax.plot(*scene["start"], "o", color="tab:blue", label="start")
    ax.plot(*scene["goal"], "*", color="tab:red", ms=12, label="goal")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ref = scene.get("reference_path_length")
    ratio = f", path ratio {run['length'] / ref:.2f}" if ref else ""
    ax.set_title(
        f"{scene['name']}: {diameter:g} m robot, {run['status']}\n"
        f"{len(pts) - 1} moves, {run['length']:.2f} m{ratio}; step 0.1R..R by clearance",
        fontsize=9,
    )
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png")
    plt.close(fig)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out, buf.getvalue())


def main(argv: list[str] | None = None) -> int:
    root = repo_root()
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument(
        "--scenes",
        type=Path,
        default=root / DEFAULT_SCENES,
        help=f"a vopf-scenes/1 file (default: {DEFAULT_SCENES} from the repository root)",
    )
    parser.add_argument("--scene", default="barn-047", help="scene name (barn-047)")
    parser.add_argument("--diameter", type=float, default=0.6, help="robot diameter [m] (0.6)")
    parser.add_argument("--table", help="a table file (default: the shipped default table)")
    parser.add_argument(
        "--out", type=Path, default=root / DEFAULT_OUT, help=f"figure (default: {DEFAULT_OUT})"
    )
    parser.add_argument(
        "--all",
        action="store_true",
        help="drive every scene of the file (at most 1500 moves each) and count the outcomes",
    )
    args = parser.parse_args(argv)

    try:
        data = json.loads(args.scenes.read_text("utf-8"))
    except OSError as exc:
        print(f"drive_barn: error: {args.scenes}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    scenes = {s["name"]: s for s in data["scenes"]}
    table = load_table(args.table) if args.table else default_table()
    controller = Controller(table, args.diameter / 2)
    if args.all:
        counts = Counter(drive(controller, s, max_steps=1500)["status"] for s in data["scenes"])
        print(f"{args.diameter:g} m robot, {len(scenes)} scenes: {dict(sorted(counts.items()))}")
        return 0
    if args.scene not in scenes:
        print(f"drive_barn: error: no scene {args.scene!r} in {args.scenes}", file=sys.stderr)
        return 2
    scene = scenes[args.scene]
    run = drive(controller, scene)
    plot(scene, run, args.diameter, args.out)
    lam = run["lam"]
    print(
        f"{scene['name']}: {run['status']} in {len(run['path']) - 1} moves, "
        f"{run['length']:.2f} m (reference {scene.get('reference_path_length')}); "
        f"step {min(run['step']):.3f}..{max(run['step']):.3f} m; "
        f"lambda {min(lam):.3f}..{max(lam):.3f}; "
        f"least clearance {min(run['clearance']):.3f} m; figure {args.out}"
    )
    return 0 if run["status"] == "reached" else 1


if __name__ == "__main__":
    sys.exit(main())
