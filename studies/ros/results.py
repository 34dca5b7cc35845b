"""The ROS node on the simulated robot against the kernel: outcomes and path agreement.

    python studies/ros/results.py [--drive diff omni] [--only NAME ...] [--out FILE.json]

plays the U-trap and the corridor (``studies/irsim/walls-scenes.json``) and the ten
BARN worlds of ``studies/irsim/barn/*.yaml`` (their discs, start and goal as a
vopf-scenes/1 scene) through roscore, ``vopf_study.ros_sim`` and the node
``vopf_local_planner`` (the shipped lidar table with its escape, 0.4 m robot, 0.5 m/s
at 10 Hz: 0.05 m steps; a 360-beam full-circle lidar), and compares each run with
the kernel (``vopf_study.simulate``, the same table, escape, lidar and step) on the
same scene: the outcome, the steps, the least clearance and the Hausdorff distance
between the two paths (the simulated robot's path ends within its goal tolerance,
0.1 m, and is closed with the goal). docs/ros.md's tables come from here.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

REPO = Path(__file__).resolve().parents[2]
WORLDS = REPO / "studies" / "irsim"
OUTCOME = {"reached": "reached", "collision": "collision", "stalled": "timeout",
           "max_steps": "timeout"}  # fmt: skip


def barn_scenes() -> dict[str, Any]:
    """The ten BARN worlds of studies/irsim/barn/ as a vopf-scenes/1 document."""
    from vopf_study.ros_launch import scenes_from_irsim_worlds

    return scenes_from_irsim_worlds(sorted((WORLDS / "barn").glob("*.yaml")))


def write_scenes(folder: Path) -> Path:
    """One file with the walled worlds' twins and the BARN worlds; its path."""
    walls = json.loads((WORLDS / "walls-scenes.json").read_text())
    doc = barn_scenes()
    doc["scenes"] = walls["scenes"] + doc["scenes"]
    path = folder / "ros-scenes.json"
    path.write_text(json.dumps(doc))
    return path


def kernel(scene: Any, *, max_steps: int, robot_diameter: float = 0.4, step: float = 0.05) -> Any:
    """``vopf_study.simulate`` with the shipped lidar table and its escape, 360 beams."""
    from vopf_runtime import shipped_table
    from vopf_runtime.escape import Escape
    from vopf_runtime.sensing import Sensor
    from vopf_study.rollout import simulate

    entry = shipped_table("default-lidar").robot(robot_diameter)
    levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
    escape = Escape.from_spec(entry.escape) if entry.escape is not None else None
    sensor = Sensor.lidar(beams=360, resolution=2.0 * math.pi / 360)
    return simulate(scene.start, scene.goal, scene.obstacles, 0.5, 0.01, step,
                    robot_radius=robot_diameter / 2.0, sensor=sensor, escape=escape,
                    levels=levels, max_steps=max_steps)  # fmt: skip


def _to_polyline(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance from each point to the polyline ``line`` [m]."""
    a, b = line[:-1], line[1:]
    d = b - a
    length2 = np.maximum((d * d).sum(axis=1), 1e-300)
    out = np.empty(len(points))
    for i, p in enumerate(points):
        t = np.clip(((p - a) * d).sum(axis=1) / length2, 0.0, 1.0)
        q = a + t[:, None] * d
        out[i] = np.min(np.hypot(q[:, 0] - p[0], q[:, 1] - p[1]))
    return out


def hausdorff(p: np.ndarray, q: np.ndarray) -> float:
    """The Hausdorff distance between two polylines (vertices to segments) [m]."""
    return float(max(_to_polyline(p, q).max(), _to_polyline(q, p).max()))


def ros_path(record: dict[str, Any]) -> np.ndarray:
    """The simulated robot's positions, closed with the goal when it reached it."""
    pts = [[r[1], r[2]] for r in record["rows"]] + [record["final"][:2]]
    if record["outcome"] == "reached":
        pts.append(record["goal"])
    return np.array(pts, dtype=float)


def compare(record: dict[str, Any], reference: Any) -> dict[str, Any]:
    path = ros_path(record)
    return {
        "scene": record["scene"],
        "ros": record["outcome"],
        "ros_steps": record["steps"],
        "ros_clearance": round(record["min_clearance"], 4),
        "kernel": OUTCOME[reference.status],
        "kernel_moves": reference.n_moves,
        "kernel_clearance": round(float(reference.clearance.min()) - 0.2, 4),
        "hausdorff": round(hausdorff(path, reference.path), 4),
        "step_deviation": float(f"{step_deviation(record, reference):.3g}"),
    }


def step_deviation(record: dict[str, Any], reference: Any) -> float:
    """The largest distance between the positions after the same number of steps [m]."""
    path = np.array([[r[1], r[2]] for r in record["rows"]], dtype=float)
    n = min(len(path), len(reference.path))
    return float(np.max(np.hypot(*(path[:n] - reference.path[:n]).T)))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--drive", choices=["diff", "omni"], nargs="+", default=["diff"])
    parser.add_argument("--only", nargs="+", metavar="NAME", help="these scenes only")
    parser.add_argument("--max-steps", type=int, default=1200)
    parser.add_argument("--out", type=Path, help="write the rows as JSON here")
    args = parser.parse_args(argv)
    import tempfile

    from vopf_study.ros_launch import RosMaster, run_scene
    from vopf_study.scenes import load_scenes

    rows = []
    with tempfile.TemporaryDirectory() as tmp, RosMaster() as master:
        path = write_scenes(Path(tmp))
        scenes = load_scenes(path)
        for drive in args.drive:
            for s in scenes:
                if args.only and s.name not in args.only:
                    continue
                t0 = time.monotonic()
                sim = {"kinematics": drive, "max_steps": args.max_steps}
                rec = run_scene(master, path, s.name, node={"drive": drive}, sim=sim)
                wall = time.monotonic() - t0
                ref = kernel(s, max_steps=args.max_steps)
                row = {"drive": drive, **compare(rec, ref), "wall_s": round(wall, 1)}
                rows.append(row)
                print(json.dumps(row), flush=True)
    if args.out is not None:
        doc = {"command": "python studies/ros/results.py " + " ".join(argv or sys.argv[1:]),
               "max_steps": args.max_steps, "rows": rows}  # fmt: skip
        args.out.write_text(json.dumps(doc, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
