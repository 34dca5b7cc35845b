"""Convert vopf-scenes/1 scenes (BARN's, for example) into ir-sim world files.

Each scene becomes one YAML world: its disc obstacles as static ir-sim circles
(grouped by radius), one omnidirectional robot at the scene's start with the
scene's goal, driven by the ``vopf`` behaviour of
``vopf_runtime.integrations.irsim`` and sensing with a 2-D lidar like the one
``vopf validate --sensor lidar`` simulates (360 beams 1 degree apart, 12 m).
The robot's top speed times the step time is the step size the behaviour runs
at (0.5 m/s x 0.1 s = 0.05 m, ``vopf validate``'s default step).

    python studies/irsim/convert_barn.py --scenes barn \
        --every 20 --out studies/irsim/barn

writes ``barn-000.yaml``, ``barn-020.yaml``, ... (every 20th scene of the file).
"""

from __future__ import annotations

import argparse
import math
import sys
from collections import defaultdict
from pathlib import Path
from typing import Any

LIDAR_BEAMS = 360  # a full circle, 1 degree apart
# [m] The controller uses the hits within its reach (max(rho0, R) = 2 m) only, as the study's
# lidar casts no farther than that; a longer range costs ir-sim ray casting and changes nothing.
LIDAR_RANGE = 2.5


def _fmt(x: float) -> str:
    return repr(round(float(x), 6))


def world_yaml(
    scene: Any,
    *,
    robot_diameter: float = 0.4,
    speed: float = 0.5,
    step_time: float = 0.1,
    beams: int = LIDAR_BEAMS,
    lidar_range: float = LIDAR_RANGE,
) -> str:
    """The ir-sim world file of one scene, as YAML text.

    The lidar covers the full circle with ``beams`` beams ``360 / beams``
    degrees apart (ir-sim spaces them ``angle_range / (number - 1)`` apart).
    """
    angle_range = 2.0 * math.pi * (beams - 1) / beams
    xs = [scene.start[0], scene.goal[0]] + [o[0] for o in scene.obstacles]
    ys = [scene.start[1], scene.goal[1]] + [o[1] for o in scene.obstacles]
    pad = 1.0
    x0, y0 = math.floor(min(xs) - pad), math.floor(min(ys) - pad)
    width = math.ceil(max(xs) + pad) - x0
    height = math.ceil(max(ys) + pad) - y0
    heading = math.atan2(scene.goal[1] - scene.start[1], scene.goal[0] - scene.start[0])
    lines = [
        f"# {scene.name}: converted from a vopf-scenes/1 file by studies/irsim/convert_barn.py",
        "world:",
        f"  width: {width}",
        f"  height: {height}",
        f"  offset: [{x0}, {y0}]",
        f"  step_time: {step_time}",
        f"  sample_time: {5 * step_time}  # rendering (--gif) only: one frame every 5 steps",
        "  collision_mode: stop",
        "  control_mode: auto",
        "",
        "robot:",
        "  - kinematics: {name: omni}",
        f"    shape: {{name: circle, radius: {_fmt(robot_diameter / 2.0)}}}",
        f"    state: [{_fmt(scene.start[0])}, {_fmt(scene.start[1])}, {_fmt(heading)}]",
        f"    goal: [{_fmt(scene.goal[0])}, {_fmt(scene.goal[1])}, 0]",
        f"    vel_max: [{speed}, {speed}]",
        "    behavior: {name: vopf}",
        "    sensors:",
        "      - name: lidar2d",
        "        range_min: 0",
        f"        range_max: {lidar_range}",
        f"        angle_range: {_fmt(angle_range)}",
        f"        number: {beams}",
        "        alpha: 0.1",
        "    plot: {show_trajectory: true, traj_width: 0.06, show_goal: true}",
    ]
    groups: dict[float, list[tuple[float, float]]] = defaultdict(list)
    for x, y, r in scene.obstacles:
        groups[float(r)].append((x, y))
    if groups:
        lines += ["", "obstacle:"]
    for r, centres in sorted(groups.items()):
        lines += [
            f"  - number: {len(centres)}",
            "    distribution: {name: manual}",
            f"    shape: {{name: circle, radius: {_fmt(r)}}}",
            "    state:",
        ]
        lines += [f"      - [{_fmt(x)}, {_fmt(y)}, 0]" for x, y in centres]
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--scenes", required=True, help="a bundled scene set (barn) or a vopf-scenes/1 file"
    )
    which = p.add_mutually_exclusive_group()
    which.add_argument("--every", type=int, default=20, help="every Nth scene of the file (20)")
    which.add_argument("--names", nargs="+", help="these scenes by name")
    p.add_argument("--robot-diameter", type=float, default=0.4, help="robot diameter [m] (0.4)")
    p.add_argument("--speed", type=float, default=0.5, help="robot top speed [m/s] (0.5)")
    p.add_argument("--step-time", type=float, default=0.1, help="ir-sim step time [s] (0.1)")
    p.add_argument("--lidar-beams", type=int, default=LIDAR_BEAMS, help="lidar beams (360)")
    p.add_argument("--lidar-range", type=float, default=LIDAR_RANGE, help="lidar range [m] (2.5)")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    args = p.parse_args(argv)
    from vopf_study.scenes.bundled import load_scene_ref

    try:
        scenes = load_scene_ref(args.scenes)
        if args.names:
            by_name = {s.name: s for s in scenes}
            missing = [n for n in args.names if n not in by_name]
            if missing:
                raise ValueError(f"{args.scenes}: expected scenes {missing}; found no such names")
            chosen = [by_name[n] for n in args.names]
        else:
            if args.every < 1:
                raise ValueError(f"--every: expected an integer >= 1; found {args.every}")
            chosen = scenes[:: args.every]
    except (ValueError, OSError) as exc:
        print(f"convert_barn: error: {exc}", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    for scene in chosen:
        text = world_yaml(
            scene,
            robot_diameter=args.robot_diameter,
            speed=args.speed,
            step_time=args.step_time,
            beams=args.lidar_beams,
            lidar_range=args.lidar_range,
        )
        (args.out / f"{scene.name}.yaml").write_text(text)
    print(f"wrote {len(chosen)} worlds to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
