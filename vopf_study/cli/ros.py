"""``vopf ros`` (the ROS node) and ``vopf ros-sim`` (roscore, a simulated robot and the node).

The parser imports nothing heavy; rospy (from the system's apt packages) loads
when a command runs. See docs/ros.md.
"""

from __future__ import annotations

import argparse
import json
import tempfile
from pathlib import Path
from typing import Any

from vopf_runtime._atomic import atomic_write_text
from vopf_runtime.integrations import ros
from vopf_study.cli.argtypes import int_at_least, positive_float
from vopf_study.simulators.ros_launch import RosMaster, run_scene, scenes_from_irsim_worlds


def register(sub: Any) -> None:
    """Add ``ros`` and ``ros-sim`` to the subparsers ``sub`` of ``vopf``."""
    p = sub.add_parser(
        "ros",
        help="run the ROS node vopf_local_planner (scan + odometry in, Twist out)",
        description="Run the ROS 1 node vopf_local_planner against the ROS master of "
        "ROS_MASTER_URI. Parameters come from the parameter server or as ROS arguments, "
        "e.g. `vopf ros _robot_radius:=0.25 _table:=default`; see docs/ros.md. Needs rospy "
        "(Debian: apt-get install ros-core python3-rospy python3-sensor-msgs "
        "python3-nav-msgs python3-geometry-msgs).",
    )
    p.add_argument("ros_args", nargs=argparse.REMAINDER, metavar="ROS-ARG",
                   help="ROS arguments: _param:=value, topic:=remapped, __name:=...")  # fmt: skip
    p.set_defaults(func=_run_node)

    p = sub.add_parser(
        "ros-sim",
        help="start roscore, a simulated robot playing a scene and the node; print the outcome",
        description="Start roscore on loopback (a free port), the simulated robot "
        "(vopf_study.simulators.ros_robot) playing one scene of a vopf-scenes/1 file on "
        "simulated time, "
        "and the node vopf_local_planner; print one line: reached|collision|timeout "
        "steps=N time=T s min_clearance=X m. See docs/ros.md.",
    )
    p.add_argument("scenes", type=Path, metavar="SCENES",
                   help="a vopf-scenes/1 file (.json), or an ir-sim world of circles (.yaml), "
                        "e.g. studies/irsim/barn/barn-036.yaml")  # fmt: skip
    p.add_argument("--scene", default=None, help="the scene's name (default: the file's first)")
    p.add_argument("--drive", choices=["diff", "omni"], default="diff",
                   help="the robot: differential drive (the Jackal; default) or "
                        "omnidirectional")  # fmt: skip
    p.add_argument("--table", default="default",
                   help="'default' (the shipped lidar table), 'paper' or a table file")  # fmt: skip
    esc = p.add_mutually_exclusive_group()
    esc.add_argument("--escape", dest="escape", action="store_true", default=None,
                     help="switch the escape on (default: as the table says)")  # fmt: skip
    esc.add_argument("--no-escape", dest="escape", action="store_false",
                     help="switch the escape off")  # fmt: skip
    p.add_argument("--robot-radius", type=positive_float, default=0.2, help="[m] (0.2)")
    p.add_argument("--max-speed", type=positive_float, default=0.5, help="[m/s] (0.5)")
    p.add_argument("--rate", type=positive_float, default=10.0, help="control rate [Hz] (10)")
    p.add_argument("--max-steps", type=int_at_least(1), default=2000,
                   help="simulator steps before a timeout (2000)")  # fmt: skip
    p.add_argument("--real-time", action="store_true",
                   help="pace the simulation at wall-clock time (for rviz)")  # fmt: skip
    p.add_argument("--record", type=Path, metavar="OUT.json", default=None,
                   help="write the simulator's record (path, commands, statuses) here")  # fmt: skip
    p.set_defaults(func=_run_sim)


def _run_node(args: argparse.Namespace) -> int:
    return ros.main(["vopf ros", *args.ros_args], prog="vopf ros")


def _run_sim(args: argparse.Namespace) -> int:
    if not args.scenes.is_file():
        raise ValueError(f"{args.scenes}: expected a vopf-scenes/1 file or an ir-sim world; "
                         "found no such file")  # fmt: skip
    with tempfile.TemporaryDirectory(prefix="vopf-ros-sim-") as tmp:
        if args.scenes.suffix.lower() in (".yaml", ".yml"):  # an ir-sim world of circles
            doc = scenes_from_irsim_worlds([args.scenes])
            args.scenes = Path(tmp) / "scenes.json"
            atomic_write_text(args.scenes, json.dumps(doc))
        return _play(args)


def _play(args: argparse.Namespace) -> int:
    from vopf_study.scenes.format import load_scenes  # numpy: when the command runs

    names = [s.name for s in load_scenes(args.scenes)]
    if args.scene is not None and args.scene not in names:
        more = ", ..." if len(names) > 5 else ""
        raise ValueError(f"--scene {args.scene!r}: expected one of the file's {len(names)} "
                         f"scenes ({', '.join(names[:5])}{more})")  # fmt: skip
    node = {"table": args.table, "drive": args.drive, "escape": args.escape,
            "robot_radius": args.robot_radius, "max_speed": args.max_speed,
            "rate": args.rate}  # fmt: skip
    sim = {"kinematics": args.drive, "robot_radius": args.robot_radius, "rate": args.rate,
           "max_steps": args.max_steps, "real_time": args.real_time}  # fmt: skip
    with RosMaster() as master:
        try:
            record = run_scene(master, args.scenes, args.scene, node=node, sim=sim)
        except RuntimeError as exc:
            raise ValueError(f"vopf ros-sim: {exc}") from None
    if args.record is not None:
        kept = {k: v for k, v in record.items() if k != "node_log"}
        atomic_write_text(args.record, json.dumps(kept))
    print(f"{record['outcome']} steps={record['steps']} time={record['time']:.1f} s "
          f"min_clearance={record['min_clearance']:.3f} m")  # fmt: skip
    return 0
