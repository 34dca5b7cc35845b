"""``vopf validate``: drive a scene file with the controller under test and the baselines.

The parser imports nothing heavy; the computation loads when the command runs.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import io
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import vopf_runtime
from vopf_runtime._atomic import atomic_write_text
from vopf_runtime.dwa import load_dwa_table, shipped_dwa_table
from vopf_runtime.escape import Escape
from vopf_runtime.kinematics import Unicycle
from vopf_runtime.memory import (
    DEPTH_DEFAULT,
    FORGET_DEFAULT,
    GATE_DEFAULT,
    Memory,
    choose,
)
from vopf_runtime.noise import Noise
from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import Sensor
from vopf_study.cli.argtypes import (
    int_at_least,
    non_negative_float,
    positive_float,
    probability,
)


def _params(text: str) -> tuple[float, float]:
    parts = text.split(",")
    try:
        lam, eta = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected LAM,ETA (two numbers, lam in (0, 1], eta > 0); got {text!r}"
        ) from None
    if not (0 < lam <= 1) or not (eta > 0 and math.isfinite(eta)):
        raise argparse.ArgumentTypeError(
            f"expected LAM,ETA with lam in (0, 1] and eta > 0; got {text!r}"
        )
    return lam, eta


def _step_policy(text: str) -> tuple[str, tuple[float, ...]]:
    """``clearance:SLOWEST,FASTEST[,WITHIN]`` [m]."""
    kind, _, rest = text.partition(":")
    if kind != "clearance" or not rest:
        raise argparse.ArgumentTypeError(
            f"expected clearance:SLOWEST,FASTEST[,WITHIN] in metres; got {text!r}"
        )
    try:
        values = tuple(float(p) for p in rest.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"expected clearance:SLOWEST,FASTEST[,WITHIN] in metres; got {text!r}"
        ) from None
    if len(values) not in (2, 3) or not all(v > 0 and math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(
            f"expected clearance:SLOWEST,FASTEST[,WITHIN], positive metres; got {text!r}"
        )
    if values[0] > values[1]:
        raise argparse.ArgumentTypeError(f"SLOWEST must be <= FASTEST; got {text!r}")
    return kind, values


def _baselines(text: str | None) -> tuple[str, ...]:
    """``--baselines`` NAMES: comma-separated names among the baselines, or 'none'."""
    # the names' parser of `vopf irsim --baselines`; numpy loads with it, when the command runs
    from vopf_study.validation.irsim_baselines import parse_baselines

    known = ("classical", "paper-fixed", "dwa")
    if text is None:
        return known[:2]
    if text.strip() == "none":
        return ()
    return tuple(parse_baselines(text, known))


def _dwa(args: argparse.Namespace, primary: Any, kinematics: Unicycle | None) -> list[Any]:
    """The ``dwa`` baseline of ``--baselines``, or nothing."""
    # numpy and numba load when the command runs, not for `vopf --help`
    from vopf_study.validation.validate import dwa_planner

    if "dwa" not in _baselines(args.baselines):
        if args.dwa_table is not None:
            raise ValueError(
                f"--dwa-table {args.dwa_table}: expected with --baselines naming dwa; found "
                f"--baselines {','.join(_baselines(args.baselines)) or 'none'}"
            )
        return []
    if kinematics is None:
        raise ValueError(
            "--baselines dwa: the dynamic window approach drives a differential-drive robot; "
            "expected --kinematics unicycle (or a unicycle table); found a holonomic robot"
        )
    table = shipped_dwa_table() if args.dwa_table is None else load_dwa_table(args.dwa_table)
    label = "the shipped DWA table" if args.dwa_table is None else str(args.dwa_table)
    try:
        entry = table.entry(args.robot_diameter, kinematics.v_max)
    except ValueError as exc:
        raise ValueError(f"--dwa-table {args.dwa_table or '(shipped)'}: {exc}") from None
    return [dwa_planner(entry, label, primary)]


def _metres(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f} m"


def register(sub: Any) -> None:
    """Add ``validate`` to the subparsers ``sub`` of ``vopf``."""
    p = sub.add_parser(
        "validate",
        help="drive every scene of a scene file with a controller and the baselines",
        description="Drive every scene of a vopf-scenes/1 file with the controller under test "
        "(primary) and the baselines (--baselines: classical and paper-fixed, and with "
        "--kinematics unicycle the DWA); write metrics.json, "
        "scenes.csv and figures into --out. Kinematic: no robot dynamics (a --kinematics "
        "unicycle robot has its speed and turn limits, not its masses).",
    )
    p.add_argument("--scenes", required=True, metavar="NAME|FILE",
                   help="a bundled scene set (barn: the 200 BARN worlds) or a "
                        "vopf-scenes/1 file")  # fmt: skip
    which = p.add_mutually_exclusive_group()
    which.add_argument("--table", default="default",
                       help="a table file, or 'default' (shipped, BARN-trained; with "
                            "--sensor lidar its lidar twin, with --kinematics unicycle as well "
                            "the unicycle table) or 'paper' (shipped, the paper's test case) "
                            "(default: default)")  # fmt: skip
    which.add_argument("--params", type=_params, metavar="LAM,ETA",
                       help="fixed lam and eta instead of a table")  # fmt: skip
    p.add_argument("--robot-diameter", required=True, type=positive_float, metavar="D",
                   help="robot diameter [m]")  # fmt: skip
    step = p.add_mutually_exclusive_group()
    step.add_argument(
        "--step",
        type=positive_float,
        help="constant step size [m] (default 0.05); a unicycle cruises at this step per "
        "control period (default: --max-speed for one --control-period)",
    )
    step.add_argument("--step-policy", type=_step_policy, metavar="clearance:SLOW,FAST[,WITHIN]",
                      help="step from SLOW at contact to FAST at a gap of WITHIN m "
                           "(1) or more")  # fmt: skip
    p.add_argument("--sensor", choices=["disc", "lidar"], default="disc",
                   help="what the robot senses (disc)")  # fmt: skip
    p.add_argument("--sensing-range", type=positive_float, default=None,
                   help="disc sensing range, or lidar range [m] (disc 2, lidar 12)")  # fmt: skip
    p.add_argument("--lidar-beams", type=int_at_least(1), default=360, help="lidar beams (360)")
    p.add_argument("--lidar-resolution", type=positive_float, default=1.0,
                   help="lidar angular resolution [deg] (1)")  # fmt: skip
    esc = p.add_mutually_exclusive_group()
    esc.add_argument("--escape", dest="escape", action="store_true", default=None,
                     help="switch the local-minimum escape on "
                          "(default: as the table says)")  # fmt: skip
    esc.add_argument("--no-escape", dest="escape", action="store_false",
                     help="switch the escape off")  # fmt: skip
    p.add_argument("--margin", type=non_negative_float, default=0.10, metavar="M",
                   help="surface clearance [m] a success keeps at every position; a run that "
                        "reaches the goal closer is `unsafe` (0.10; 0: any collision-free "
                        "arrival)")  # fmt: skip
    p.add_argument("--keep", type=non_negative_float, default=None, metavar="K",
                   help="clearance [m] the primary keeps: it plans with every sensed obstacle "
                        "grown by K (default: the table entry's; 0 with --params)")  # fmt: skip
    mem = p.add_mutually_exclusive_group()
    mem.add_argument("--memory", dest="memory", action="store_true", default=None,
                     help="disc sensing: the primary plans among the discs it remembers, "
                          "each centre averaged over the steps it was seen (docs/model.md, "
                          "\"Remembering discs: memory\"): the table entry's memory, or the "
                          "defaults; the options below change it (default: as the table "
                          "says)")  # fmt: skip
    mem.add_argument("--no-memory", dest="memory", action="store_false",
                     help="plan among each step's sensed discs, whatever the table "
                          "says")  # fmt: skip
    p.add_argument("--memory-depth", type=int_at_least(1), default=None, metavar="N",
                   help=f"with --memory: sightings a disc's centre averages, at most "
                        f"({DEPTH_DEFAULT})")  # fmt: skip
    p.add_argument("--memory-gate", type=positive_float, default=None, metavar="G",
                   help=f"with --memory: largest distance [m] between a sensed centre and the "
                        f"remembered disc it is taken for ({GATE_DEFAULT})")  # fmt: skip
    p.add_argument("--memory-forget", type=int_at_least(0), default=None, metavar="N",
                   help=f"with --memory: steps a remembered disc may go unseen before it is "
                        f"forgotten ({FORGET_DEFAULT})")  # fmt: skip
    p.add_argument("--memory-pose-gain", type=positive_float, default=None, metavar="G",
                   help="with --memory: weight in (0, 1] of the localisation's pose against "
                        "the one the last move predicts; below 1 the pose the discs are seen "
                        "from is smoothed (1: not)")  # fmt: skip
    p.add_argument("--range-noise", type=non_negative_float, default=0.0, metavar="SIGMA",
                   help="Gaussian noise [m] on each lidar range, or on each sensed disc's "
                        "centre (0)")  # fmt: skip
    p.add_argument("--dropout", type=probability, default=0.0, metavar="P",
                   help="probability that a lidar beam returns nothing, or that a sensed disc "
                        "is missed, at a step (0)")  # fmt: skip
    p.add_argument("--pose-noise", type=non_negative_float, default=0.0, metavar="SIGMA",
                   help="Gaussian noise [m] on each coordinate of the position the controller "
                        "believes it is at (0)")  # fmt: skip
    p.add_argument("--seed", type=int_at_least(0), default=0,
                   help="seed of the noise (0); the same seed, the same runs")  # fmt: skip
    p.add_argument("--control-period", type=positive_float, default=0.1, metavar="SECONDS",
                   help="time per move [s], for the BARN navigation metric (0.1: 0.05 m moves "
                        "are 0.5 m/s); the unicycle's control period")  # fmt: skip
    p.add_argument("--kinematics", choices=["holonomic", "unicycle"], default=None,
                   help="the robot model: holonomic (moves onto each target) or unicycle "
                        "(tracks it with a command within the limits below, one per control "
                        "period) (default: the entry's; holonomic with --params)")  # fmt: skip
    p.add_argument("--max-speed", type=positive_float, default=2.0, metavar="V",
                   help="unicycle: largest speed [m/s] (2)")  # fmt: skip
    p.add_argument("--max-turn-rate", type=positive_float, default=3.0, metavar="OMEGA",
                   help="unicycle: largest turn rate [rad/s] (3)")  # fmt: skip
    p.add_argument("--max-accel", type=positive_float, default=2.0, metavar="A",
                   help="unicycle: largest acceleration [m/s^2] (2)")  # fmt: skip
    p.add_argument("--max-turn-accel", type=positive_float, default=6.0, metavar="ALPHA",
                   help="unicycle: largest turn acceleration [rad/s^2] (6)")  # fmt: skip
    p.add_argument("--no-widest", dest="widest", action="store_false",
                   help="skip the scenes' widest clearances (computed once per scene and "
                        "robot, then cached)")  # fmt: skip
    p.add_argument("--baselines", default=None, metavar="NAMES",
                   help="comma-separated baselines among classical, paper-fixed and dwa (the "
                        "dynamic window approach, with --kinematics unicycle: docs/peers.md); "
                        "'none' for none (classical,paper-fixed)")  # fmt: skip
    p.add_argument("--dwa-table", default=None, metavar="FILE",
                   help="the dwa baseline's gains: a vopf-dwa-table/1 file (the shipped one, "
                        "tuned on BARN's training worlds)")  # fmt: skip
    p.add_argument("--max-steps", type=int_at_least(1), default=4000, help="moves per scene (4000)")
    p.add_argument("--overlays", type=int, default=6, help="scenes in the path figure (6)")
    p.add_argument("--out", required=True, type=Path, help="output directory")
    p.add_argument("--force", action="store_true", help="replace an existing output directory")
    p.set_defaults(func=run)


def _memory(args: argparse.Namespace, trained: Memory | None = None) -> Memory | None:
    """The disc memory: the table entry's (``trained``) unless ``--memory`` or
    ``--no-memory`` says otherwise, changed by the ``--memory-*`` options; or ``None``."""
    given = {"depth": args.memory_depth, "gate": args.memory_gate, "forget": args.memory_forget,
             "pose_gain": args.memory_pose_gain}  # fmt: skip
    base = choose(args.memory, trained)
    if base is None:
        for name, value in given.items():
            if value is not None:
                flag = "--memory-" + name.replace("_", "-")
                found = "--no-memory" if args.memory is False else "no memory"
                raise ValueError(f"{flag} {value}: expected with --memory or a table entry "
                                 f"that has a memory; found {found}")  # fmt: skip
        return None
    if args.sensor != "disc":
        flag = "--memory" if args.memory else "the table entry's memory"
        raise ValueError(
            f"{flag}: the disc memory remembers sensed discs; expected --sensor disc "
            f"(or --no-memory); found --sensor {args.sensor}"
        )
    gain = args.memory_pose_gain
    if gain is not None and gain > 1.0:  # the argument type saw to > 0
        raise ValueError(f"--memory-pose-gain {gain}: expected a number in (0, 1]; found {gain}")
    return dataclasses.replace(base, **{k: v for k, v in given.items() if v is not None})


def _primary(args: argparse.Namespace) -> tuple[Any, dict[str, Any], Unicycle | None]:
    # numpy and numba load when the command runs, not for `vopf --help`
    from vopf_study.validation.validate import Planner, entry_planner, fixed_levels

    if args.params is not None:
        memory = _memory(args)
        lam, eta = args.params
        escape = Escape() if args.escape else None
        planner = Planner("primary", fixed_levels(lam, eta), escape=escape,
                          description=f"fixed lam = {lam}, eta = {eta}",
                          keep=0.0 if args.keep is None else args.keep,
                          memory=memory)  # fmt: skip
        return planner, {"params": [lam, eta]}, None
    table, label = load_named_table(args.table, sensor=args.sensor, kinematics=args.kinematics)
    entry = table.robot(args.robot_diameter)
    memory = _memory(args, entry.memory)
    planner = entry_planner(entry, label, escape=args.escape, keep=args.keep, memory=memory)
    return planner, {"table": label, "table_sha256": table.content_sha256,
                     "table_entry_diameter": entry.robot_diameter}, entry.kinematics  # fmt: skip


def _kinematics(args: argparse.Namespace, trained: Unicycle | None) -> Unicycle | None:
    """The robot model of ``--kinematics`` and its limits; without it, the entry's."""
    if args.kinematics == "unicycle":
        return Unicycle(args.max_speed, args.max_turn_rate, args.max_accel,
                        args.max_turn_accel, args.control_period)  # fmt: skip
    if args.kinematics == "holonomic":
        return None
    return trained


def load_named_table(
    name: str, *, sensor: str = "disc", kinematics: str | None = None
) -> tuple[Any, str]:
    """A table by name (``default``, ``paper``) or path; returns (table, label).

    ``default`` with lidar sensing is the shipped ``default-lidar`` table, trained
    the same way with the lidar in the loop; with ``kinematics="unicycle"`` as well,
    the shipped ``default-unicycle`` table, trained with a differential-drive robot.
    """
    if name == "default":
        shipped = "default-lidar" if sensor == "lidar" else "default"
        if kinematics == "unicycle":
            shipped = "default-unicycle"
        return vopf_runtime.shipped_table(shipped), shipped
    if name in ("paper", "default-lidar", "default-unicycle"):
        return vopf_runtime.shipped_table(name), name
    return vopf_runtime.load_table(Path(name)), str(name)


def csv_text(rows: list[dict[str, Any]]) -> str:
    """``rows`` as CSV text, the first row's keys as the header (scenes.csv)."""
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    return buf.getvalue()


def run(args: argparse.Namespace) -> int:
    # numba and matplotlib load when the command runs, not for `vopf --help`
    from vopf_study.figures import validation as figs
    from vopf_study.runs.directory import prepare_dir
    from vopf_study.runs.progress import Progress
    from vopf_study.scenes.bundled import file_sha256, resolve_scenes
    from vopf_study.scenes.format import load_scenes
    from vopf_study.validation.validate import (
        baseline_planners,
        metrics,
        paths_for,
        per_scene_rows,
        sample_scenes,
        validate,
    )
    from vopf_study.validation.widest import default_cache, widest_clearances

    scenes_path, _ = resolve_scenes(args.scenes)
    scenes = load_scenes(scenes_path)
    primary, source, trained = _primary(args)
    kinematics = _kinematics(args, trained)
    if args.sensor == "disc":
        sensor = Sensor.disc(args.sensing_range or 2.0)
    else:
        sensor = Sensor.lidar(
            beams=args.lidar_beams,
            resolution=math.radians(args.lidar_resolution),
            range=args.sensing_range or 12.0,
        )
    if args.step_policy is not None:
        _, values = args.step_policy
        policy = StepPolicy.by_clearance(*values)
    elif args.step is None and kinematics is not None:
        policy = StepPolicy.constant(kinematics.v_max * kinematics.dt)  # cruising at v_max
    else:
        policy = StepPolicy.constant(args.step or 0.05)
    if args.seed >= 2**32:
        raise ValueError(f"--seed {args.seed}: expected an integer in [0, 2**32)")
    noise: Noise | None = Noise(args.range_noise, args.dropout, args.pose_noise, args.seed)
    if noise is not None and noise.silent:
        noise = None
    names = _baselines(args.baselines)
    # the field's baselines named, in their order, then the DWA
    peers = [p for p in baseline_planners(primary) if p.name in names]
    peers += _dwa(args, primary, kinematics)
    prepare_dir(args.out, force=args.force, kind="validation")
    t0 = time.perf_counter()
    with Progress(quiet=bool(getattr(args, "quiet", False))) as progress:

        def track(planners: Any) -> Any:  # a bar over planners x scenes, a step per batch
            return progress.track(planners, "validate", unit="scene", size=len(scenes))

        widest = None
        if getattr(args, "widest", True):
            widest = widest_clearances(
                progress.track(scenes, "widest paths", unit="scene"),
                args.robot_diameter / 2.0,
                cache=default_cache(),
            )
        v = validate(scenes, primary, robot_diameter=args.robot_diameter, sensor=sensor,
                     policy=policy, max_steps=args.max_steps, margin=args.margin,
                     widest=widest, control_period=args.control_period,
                     noise=noise, progress=track, kinematics=kinematics,
                     baselines=False, peers=peers)  # fmt: skip
    elapsed = time.perf_counter() - t0
    v.settings.update(source)
    v.settings["scenes_sha256"] = file_sha256(scenes_path)
    v.settings["seconds"] = round(elapsed, 3)
    doc = metrics(v, scenes_file=str(args.scenes))
    atomic_write_text(args.out / "metrics.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
    rows = per_scene_rows(v)
    atomic_write_text(args.out / "scenes.csv", csv_text(rows))
    figs.success_by_planner(v, args.out / "success.png")
    shown = sample_scenes(v, max(1, args.overlays))
    rollouts = {r.planner.name: paths_for(v, r, shown) for r in v.runs}
    figs.path_overlays(v, args.out / "paths.png", shown, rollouts)
    figs.clearance_histogram(v, args.out / "clearance.png")
    for name, m in doc["planners"].items():
        print(f"{name:12s} success {m['success_rate']:6.1%}  unsafe {m['unsafe_rate']:6.1%}  "
              f"collisions {m['collision_rate']:6.1%}  stalled {m['stalled_rate']:6.1%}  "
              f"max_steps {m['max_steps_rate']:6.1%}  stuck {m['stuck_rate']:6.1%}  "
              f"min clearance {_metres(m['min_clearance'])}")  # fmt: skip
    print(
        f"{len(scenes)} scenes in {elapsed:.1f} s; wrote {args.out}/metrics.json", file=sys.stderr
    )
    return 0
