"""The ROS node on the simulated robot against the kernel: outcomes and path agreement.

    python studies/ros/results.py [--drive diff omni] [--only NAME ...] [--out FILE.json]
    python studies/ros/results.py --replay [--drive ...] [--only NAME ...]

plays the U-trap and the corridor (``studies/irsim/walls-scenes.json``) and the ten
BARN worlds of ``studies/irsim/barn/*.yaml`` (their discs, start and goal as a
vopf-scenes/1 scene) through roscore, ``vopf_study.simulators.ros_robot`` and the node
``vopf_local_planner`` (the shipped lidar table with its escape, 0.4 m robot, 0.5 m/s
at 10 Hz: 0.05 m steps; a 360-beam full-circle lidar), and compares each run with
the kernel (``vopf_study.simulate``, the same table, escape, lidar and step) on the
same scene: the outcome, the steps, the least clearance and the Hausdorff distance
between the two paths (the simulated robot's path ends within its goal tolerance,
0.1 m, and is closed with the goal). docs/ros.md's tables come from here. ``--replay``
runs the simulator and the node's logic in this process, without ROS (:func:`replay`).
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
           "max_steps": "timeout", "stuck": "timeout"}  # fmt: skip


def barn_scenes() -> dict[str, Any]:
    """The ten BARN worlds of studies/irsim/barn/ as a vopf-scenes/1 document."""
    from vopf_study.simulators.ros_launch import scenes_from_irsim_worlds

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
    """``vopf_study.simulate`` with the shipped lidar table, its escape and its kept
    clearance, 360 beams."""
    from vopf_runtime import shipped_table
    from vopf_runtime.escape import Escape
    from vopf_runtime.sensing import Sensor
    from vopf_study import simulate

    entry = shipped_table("default-lidar").robot(robot_diameter)
    levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
    escape = Escape.from_spec(entry.escape) if entry.escape is not None else None
    sensor = Sensor.lidar(beams=360, resolution=2.0 * math.pi / 360)
    return simulate(scene.start, scene.goal, scene.obstacles, 0.5, 0.01, step,
                    robot_radius=robot_diameter / 2.0, sensor=sensor, escape=escape,
                    levels=levels, max_steps=max_steps, keep=entry.keep)  # fmt: skip


def replay(
    scene: Any,
    *,
    drive: str,
    laser_pose: tuple[float, float, float] = (0.0, 0.0, 0.0),
    max_steps: int = 1200,
    bits: int = 32,
) -> np.ndarray:
    """The simulator and the node's logic in this process, without ROS: the path.

    ``vopf_study.simulators.ros_robot.Sim`` and ``vopf_runtime.integrations.ros.LocalPlanner``
    with the defaults of a ``run_scene``, the scan rounded to 32 bits as a
    ``LaserScan`` carries it (``bits=64``: not rounded); the positions at each
    step until the simulator's referee would stop (collision, within 0.1 m of
    the goal, ``max_steps``).
    """
    from types import SimpleNamespace

    from vopf_runtime.integrations import ros
    from vopf_study.simulators.ros_robot import Sim, read_params

    params = {"scenes": "-", "kinematics": drive, "laser_pose": list(laser_pose)}
    sim = Sim(scene, read_params(lambda name, default: params.get(name, default)))
    planner = ros.LocalPlanner(ros.read_settings(lambda n, d: {"drive": drive}.get(n, d)))
    planner.set_goal(*scene.goal)

    def f32(x: float) -> float:
        return float(np.float32(x)) if bits == 32 else float(x)

    path = []
    for k in range(1, max_steps + 1):
        t = 1.0 + 0.1 * k
        scan = SimpleNamespace(
            angle_min=f32(sim.angle_min), angle_max=f32(sim.angle_max),
            angle_increment=f32(sim.increment), range_min=0.0, range_max=f32(2.5),
            ranges=[f32(r) for r in sim.ranges()], intensities=[],
        )  # fmt: skip
        path.append(sim.state[:2])
        c = planner.tick(t, scan, t, laser_pose, (sim.state[0], sim.state[1], sim.state[2]), t)
        sim.integrate(c.vx, c.vy, c.omega, 0.1)
        near = math.hypot(sim.state[0] - scene.goal[0], sim.state[1] - scene.goal[1]) <= 0.1
        if sim.clearance() < 0.0 or near:
            break
    return np.array(path, dtype=float)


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
    parser.add_argument("--replay", action="store_true",
                        help="no ROS: the simulator and the node's logic in this process, "
                             "with 32- and 64-bit scans, against the kernel")  # fmt: skip
    args = parser.parse_args(argv)
    if args.replay:
        return _replay_table(args)
    import tempfile

    from vopf_study import load_scenes
    from vopf_study.simulators.ros_launch import RosMaster, run_scene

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


def _replay_table(args: argparse.Namespace) -> int:
    import tempfile

    from vopf_study import load_scenes

    with tempfile.TemporaryDirectory() as tmp:
        scenes = load_scenes(write_scenes(Path(tmp)))
    for drive in args.drive:
        for s in scenes:
            if args.only and s.name not in args.only:
                continue
            ref = kernel(s, max_steps=args.max_steps).path
            row: dict[str, Any] = {"drive": drive, "scene": s.name}
            for bits in (32, 64):
                path = replay(s, drive=drive, bits=bits, max_steps=args.max_steps)
                n = min(len(path), len(ref))
                row[f"step_deviation_{bits}"] = float(
                    f"{np.max(np.hypot(*(path[:n] - ref[:n]).T)):.3g}"
                )
            print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
