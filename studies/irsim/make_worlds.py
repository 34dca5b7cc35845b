"""Write the walled ir-sim worlds (a U-shaped trap, a corridor with a turn) and their twins.

Each world's walls are ir-sim ``rectangle`` obstacles 0.1 m thick. The twin in
``walls-scenes.json`` (format vopf-scenes/1, for ``vopf validate``) lays the
same walls as discs of radius 0.05 m every 0.05 m along each wall's centre
line, so that both simulators see one wall:

    python studies/irsim/make_worlds.py        # from the repository root

writes ``studies/irsim/u_trap.yaml``, ``u_trap_diff.yaml`` (the same trap, a
differential-drive robot), ``corridor.yaml`` and ``walls-scenes.json``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

HERE = Path(__file__).resolve().parent
THICK = 0.1  # [m] wall thickness

# name: (start, goal, walls as segments ((x0, y0), (x1, y1)) [m], world size [m])
WORLDS = {
    "u_trap": (
        (1.0, 5.0),
        (9.0, 5.0),
        [((4.0, 3.5), (6.0, 3.5)), ((6.0, 3.5), (6.0, 6.5)), ((6.0, 6.5), (4.0, 6.5))],
        (10, 10),
    ),
    "corridor": (
        (0.8, 1.5),
        (7.0, 8.5),
        [
            ((0.0, 0.9), (7.6, 0.9)),
            ((7.6, 0.9), (7.6, 9.5)),
            ((0.0, 2.1), (6.4, 2.1)),
            ((6.4, 2.1), (6.4, 9.5)),
            ((0.0, 0.9), (0.0, 2.1)),
        ],
        (10, 10),
    ),
}

ROBOT = {
    "omni": "    kinematics: {name: omni}\n    vel_max: [0.5, 0.5]\n",
    "diff": "    kinematics: {name: diff}\n    vel_max: [0.5, 1.5]\n",
}

LIDAR = """    sensors:
      - name: lidar2d
        range_min: 0
        range_max: 2.5
        angle_range: 6.265732
        number: 360
        alpha: 0.1
"""


def _r(x: float) -> float:
    return round(x, 6)


def world_yaml(name: str, kinematics: str) -> str:
    start, goal, walls, (w, h) = WORLDS[name]
    heading = math.atan2(goal[1] - start[1], goal[0] - start[0])
    out = [
        f"# {name}: written by studies/irsim/make_worlds.py; its twin in walls-scenes.json",
        "world:",
        f"  width: {w}",
        f"  height: {h}",
        "  step_time: 0.1",
        "  sample_time: 0.5  # rendering (--gif) only: one frame every 5 steps",
        "  collision_mode: stop",
        "",
        "robot:",
        f"  - shape: {{name: circle, radius: 0.2}}\n{ROBOT[kinematics]}"
        f"    state: [{start[0]}, {start[1]}, {_r(heading)}]\n"
        f"    goal: [{goal[0]}, {goal[1]}, 0]\n"
        "    behavior: {name: vopf}\n"
        + LIDAR
        + "    plot: {show_trajectory: true, traj_width: 0.06, show_goal: true}",
        "",
        "obstacle:",
    ]
    for (x0, y0), (x1, y1) in walls:
        length = math.hypot(x1 - x0, y1 - y0) + THICK
        angle = math.atan2(y1 - y0, x1 - x0)
        out += [
            f"  - shape: {{name: rectangle, length: {_r(length)}, width: {THICK}}}",
            f"    state: [{_r((x0 + x1) / 2)}, {_r((y0 + y1) / 2)}, {_r(angle)}]",
        ]
    return "\n".join(out) + "\n"


def twin_scene(name: str) -> dict[str, object]:
    start, goal, walls, _ = WORLDS[name]
    discs: list[list[float]] = []
    r = THICK / 2.0
    for (x0, y0), (x1, y1) in walls:
        n = max(1, round(math.hypot(x1 - x0, y1 - y0) / r))
        for k in range(n + 1):
            t = k / n
            discs.append([_r(x0 + t * (x1 - x0)), _r(y0 + t * (y1 - y0)), r])
    return {"name": name, "start": list(start), "goal": list(goal), "obstacles": discs}


def main() -> None:
    for name in WORLDS:
        (HERE / f"{name}.yaml").write_text(world_yaml(name, "omni"))
    (HERE / "u_trap_diff.yaml").write_text(world_yaml("u_trap", "diff"))
    doc = {
        "format": "vopf-scenes/1",
        "source": "studies/irsim/make_worlds.py",
        "note": "the walls of studies/irsim/u_trap.yaml and corridor.yaml as discs "
        "(radius 0.05 m, 0.05 m apart along each wall's centre line)",
        "units": "metres; obstacles are [x, y, radius] discs",
        "scenes": [twin_scene(name) for name in WORLDS],
    }
    (HERE / "walls-scenes.json").write_text(json.dumps(doc, indent=1) + "\n")
    print(f"wrote {', '.join(WORLDS)}, u_trap_diff and walls-scenes.json in {HERE}")


if __name__ == "__main__":
    main()
