"""``vopf irsim``: drive robots of ir-sim worlds with the runtime controller.

Two forms. ``vopf irsim WORLD.yaml`` runs one world file whose robot has the
``vopf`` behaviour and prints one line. ``vopf irsim --scenes FILE`` builds an
ir-sim world in memory for every scene of a scene file, runs them over worker
processes, runs the kernel on the same scenes with the same settings and writes
``vopf validate``'s outputs for both (docs/irsim.md, "At scale").

The parser imports nothing heavy; ir-sim (the extra ``irsim``) loads when the
command runs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from typing import Any

from vopf_study.cli.argtypes import int_at_least, non_negative_float, positive_float
from vopf_study.cli.validate import _params, csv_text

_int_positive = int_at_least(1)
_positive = positive_float
_seed = int_at_least(0)

MAX_STEPS_WORLD = 4000  # as `vopf validate`
MAX_STEPS_SCENES = 1000  # 100 s at the 0.1 s period: BARN's time limit
# the options of one form only, with the value that means "not given"
_SCENES_ONLY = ("robot_diameter", "kinematics", "max_speed", "max_turn_rate", "max_accel",
                "max_turn_accel", "control_period", "range_noise", "margin", "workers", "out",
                "overlays", "baselines", "baseline_option")  # fmt: skip
_WORLD_ONLY = ("speed", "gif")


def register(sub: Any) -> None:
    """Add ``irsim`` to the subparsers ``sub`` of ``vopf``."""
    p = sub.add_parser(
        "irsim",
        help="drive ir-sim robots with the controller, from their lidar: one world file, or "
        "every scene of a scene file beside the kernel",
        description="WORLD.yaml: run an ir-sim world whose robot has `behavior: {name: vopf}` "
        "until the robot reaches its goal, collides, or --max-steps pass; print one line: "
        "reached|collision|timeout steps=N min_clearance=X m. --scenes FILE: build an ir-sim "
        "world for every scene (disc obstacles as circles, a 360-beam lidar of 2.5 m), run "
        "them in parallel, run the kernel on the same scenes and settings, and write "
        "metrics.json, scenes.csv and figures into --out. Needs the extra irsim.",
    )
    p.add_argument("world", type=Path, metavar="WORLD.yaml", nargs="?", default=None,
                   help="an ir-sim world file (or give --scenes)")  # fmt: skip
    p.add_argument("--scenes", metavar="NAME|FILE", default=None,
                   help="a bundled scene set (barn: the 200 BARN worlds) or a vopf-scenes/1 "
                        "file: each scene in ir-sim and in the kernel (instead of "
                        "WORLD.yaml)")  # fmt: skip
    which = p.add_mutually_exclusive_group()
    which.add_argument("--table", default=None,
                       help="'default' (shipped, BARN-trained with lidar sensing; for a "
                            "unicycle the shipped unicycle table), 'paper' (shipped, the "
                            "paper's test case) or a table file (default: the world file's, "
                            "else default)")  # fmt: skip
    which.add_argument("--params", type=_params, metavar="LAM,ETA",
                       help="fixed lam and eta, not a table (the paper's: 0.6,5.15)")  # fmt: skip
    esc = p.add_mutually_exclusive_group()
    esc.add_argument("--escape", dest="escape", action="store_true", default=None,
                     help="switch the local-minimum escape on "
                          "(default: as the table says)")  # fmt: skip
    esc.add_argument("--no-escape", dest="escape", action="store_false",
                     help="switch the escape off")  # fmt: skip
    p.add_argument("--max-steps", type=_int_positive, default=None,
                   help=f"simulator steps before a timeout ({MAX_STEPS_WORLD}; with --scenes "
                        f"{MAX_STEPS_SCENES}, 100 s at 0.1 s)")  # fmt: skip
    p.add_argument("--seed", type=_seed, default=0,
                   help="seed of ir-sim's random numbers (random obstacles, lidar noise) and of "
                        "the kernel's noise (0)")  # fmt: skip
    world = p.add_argument_group("one world file")
    world.add_argument("--speed", type=_positive, default=None,
                       help="commanded speed [m/s]; the step is speed x step time "
                            "(default: the robot's vel_max)")  # fmt: skip
    world.add_argument("--headless", action="store_true", help="draw nothing (no window)")
    world.add_argument("--gif", type=Path, metavar="OUT.gif", default=None,
                       help="save an animation through ir-sim's rendering "
                            "(implies no window)")  # fmt: skip
    many = p.add_argument_group("--scenes")
    many.add_argument("--robot-diameter", type=_positive, default=None, metavar="D",
                      help="robot diameter [m] (required)")  # fmt: skip
    many.add_argument("--kinematics", choices=["holonomic", "unicycle"], default=None,
                      help="holonomic (ir-sim's omni robot at --max-speed) or unicycle "
                           "(ir-sim's diff robot with the limits below) (default: the table "
                           "entry's)")  # fmt: skip
    many.add_argument("--max-speed", type=_positive, default=None, metavar="V",
                      help="largest speed [m/s] (2)")  # fmt: skip
    many.add_argument("--max-turn-rate", type=_positive, default=None, metavar="OMEGA",
                      help="unicycle: largest turn rate [rad/s] (3)")  # fmt: skip
    many.add_argument("--max-accel", type=_positive, default=None, metavar="A",
                      help="unicycle: largest acceleration [m/s^2] (2)")  # fmt: skip
    many.add_argument("--max-turn-accel", type=_positive, default=None, metavar="ALPHA",
                      help="unicycle: largest turn acceleration [rad/s^2] (6)")  # fmt: skip
    many.add_argument("--control-period", type=_positive, default=None, metavar="DT",
                      help="ir-sim's step time and the kernel's period [s] (0.1)")  # fmt: skip
    many.add_argument("--range-noise", type=non_negative_float, default=None, metavar="SIGMA",
                      help="Gaussian noise [m] on each lidar range, ir-sim's own and the "
                           "kernel's (0)")  # fmt: skip
    many.add_argument("--margin", type=non_negative_float, default=None, metavar="M",
                      help="surface clearance [m] a success keeps all the way; closer arrivals "
                           "are `unsafe` (0.10)")  # fmt: skip
    many.add_argument("--workers", type=_int_positive, default=None, metavar="K",
                      help="worker processes for the ir-sim runs (the number of CPUs)")  # fmt: skip
    many.add_argument("--overlays", type=_int_positive, default=None,
                      help="scenes in the path figure (6)")  # fmt: skip
    many.add_argument("--exact-irsim", action="store_true",
                      help="run ir-sim's own lidar ray casting and per-step bookkeeping of the "
                           "static obstacles, not the faster paths (10 to 30 times slower; "
                           "docs/irsim.md)")  # fmt: skip
    many.add_argument("--baselines", default=None, metavar="NAME,...",
                      help="also drive the robot with ir-sim's own behaviours, in the same "
                           "worlds and pool: rvo (velocity obstacles), sfm (social force "
                           "model), dash (straight at the goal); they see ir-sim's objects, "
                           "not a lidar (docs/irsim.md)")  # fmt: skip
    many.add_argument("--baseline-option", action="append", default=None,
                      metavar="NAME.key=value",
                      help="an option of a baseline's behaviour, e.g. sfm.vmax=1.5 (a JSON "
                           "number or boolean, else a string; repeatable)")  # fmt: skip
    many.add_argument("--out", type=Path, default=None, help="output directory (required)")
    many.add_argument("--force", action="store_true", help="replace an existing output directory")
    p.set_defaults(func=run)


def _are(options: list[str]) -> str:
    return "is" if len(options) == 1 else "are"


def _flag(name: str) -> str:
    return "--" + name.replace("_", "-")


def run(args: argparse.Namespace) -> int:
    if args.world is None and args.scenes is None:
        raise ValueError(
            "vopf irsim: expected an ir-sim world file (vopf irsim WORLD.yaml) or a scene file "
            "(vopf irsim --scenes NAME|FILE); found neither"
        )
    if args.world is not None and args.scenes is not None:
        raise ValueError(
            f"vopf irsim: expected a world file or --scenes, not both; found {args.world} and "
            f"--scenes {args.scenes}"
        )
    if args.scenes is not None:
        given = [_flag(k) for k in _WORLD_ONLY if getattr(args, k) is not None]
        given += ["--headless"] if args.headless else []
        if given:
            raise ValueError(
                f"vopf irsim --scenes: {', '.join(given)} {_are(given)} for one world file only "
                f"(vopf irsim WORLD.yaml); expected none of them with --scenes"
            )
        return run_scenes(args)
    given = [_flag(k) for k in _SCENES_ONLY if getattr(args, k) is not None]
    given += [f for f, on in (("--force", args.force), ("--exact-irsim", args.exact_irsim)) if on]
    if given:
        raise ValueError(
            f"vopf irsim {args.world}: {', '.join(given)} {_are(given)} for --scenes only; "
            f"expected none of them with a world file"
        )
    return run_one_world(args)


def _integration() -> Any:
    try:  # ir-sim (an optional extra, with matplotlib and shapely) loads only here
        from vopf_runtime.integrations import irsim
    except ImportError as exc:
        raise ValueError(
            f"vopf irsim: expected ir-sim to be installed (pip install 'vopf[irsim]'); found: {exc}"
        ) from None
    return irsim


def run_one_world(args: argparse.Namespace) -> int:
    irsim = _integration()
    if args.gif is not None and args.gif.suffix.lower() != ".gif":
        raise ValueError(f"--gif {args.gif}: expected a file name ending in .gif")
    result = irsim.run_world(
        args.world,
        table=args.table,
        params=args.params,
        escape=args.escape,
        speed=args.speed,
        max_steps=args.max_steps or MAX_STEPS_WORLD,
        headless=args.headless or args.gif is not None,
        gif=args.gif,
        seed=args.seed,
    )
    print(result.line())
    return 0


def _tables(args: argparse.Namespace, irsim: Any) -> tuple[Any, dict[str, Any], Any, Any]:
    """The kernel's planner, the behaviour's options, the robot model and the source record.

    Returns ``(planner, behavior, kinematics, source)``; ``kinematics`` is a
    ``Unicycle`` or ``None`` (holonomic).
    """
    # numpy and numba load when the command runs, not for `vopf --help`
    import vopf_runtime
    from vopf_runtime.codec import SHIPPED_TABLES
    from vopf_runtime.escape import Escape
    from vopf_runtime.kinematics import Unicycle
    from vopf_study.validation.validate import Planner, entry_planner, fixed_levels

    limits = Unicycle(
        args.max_speed or 2.0, args.max_turn_rate or 3.0, args.max_accel or 2.0,
        args.max_turn_accel or 6.0, args.control_period or 0.1,
    )  # fmt: skip
    behavior: dict[str, Any] = {"accept_kinematics": True}  # the model is the command line's
    if args.escape is not None:
        behavior["escape"] = args.escape
    if args.params is not None:
        lam, eta = args.params
        behavior["params"] = [lam, eta]
        kinematics = limits if args.kinematics == "unicycle" else None
        planner = Planner("primary", fixed_levels(lam, eta),
                          escape=Escape() if args.escape else None,
                          description=f"fixed lam = {lam}, eta = {eta}")  # fmt: skip
        return planner, behavior, kinematics, {"params": [lam, eta]}
    name = args.table or "default"
    if name == "default" and args.kinematics == "unicycle":
        table, label, _ = irsim.unicycle_table()  # default-unicycle, or until it ships the
        # lidar table driven as a unicycle (accept_kinematics, as above)
    elif name == "default":
        table, label = vopf_runtime.shipped_table("default-lidar"), "default-lidar"
    elif name in SHIPPED_TABLES:
        table, label = vopf_runtime.shipped_table(name), name
    else:
        path = Path(name)
        if not path.is_file():
            raise ValueError(
                f"--table {name}: expected 'default', 'paper', a shipped table name or a table "
                f"file; found no such file"
            )
        table, label = vopf_runtime.load_table(path), str(path)
        name = str(path.resolve())
    behavior["table"] = label if label in SHIPPED_TABLES else name
    try:
        entry = table.robot(args.robot_diameter)
    except ValueError as exc:
        raise ValueError(f"--table {label}: {exc}") from None
    if args.kinematics == "unicycle":
        kinematics = limits
    elif args.kinematics == "holonomic":
        kinematics = None
    else:
        kinematics = entry.kinematics  # the entry's model, as `vopf validate`
    planner = entry_planner(entry, label, escape=args.escape)
    source = {"table": label, "table_sha256": table.content_sha256,
              "table_entry_diameter": entry.robot_diameter}  # fmt: skip
    return planner, behavior, kinematics, source


def run_scenes(args: argparse.Namespace) -> int:
    if args.robot_diameter is None:
        raise ValueError("vopf irsim --scenes: expected --robot-diameter D [m]; found none")
    if args.out is None:
        raise ValueError("vopf irsim --scenes: expected --out DIR (output directory); found none")
    if args.seed >= 2**32:
        raise ValueError(f"--seed {args.seed}: expected an integer in [0, 2**32)")
    if args.kinematics == "holonomic":
        given = [_flag(k) for k in ("max_turn_rate", "max_accel", "max_turn_accel")
                 if getattr(args, k) is not None]  # fmt: skip
        if given:
            raise ValueError(
                f"vopf irsim --scenes: {', '.join(given)} {_are(given)} for --kinematics "
                f"unicycle only; found {'it' if len(given) == 1 else 'them'} with --kinematics "
                f"holonomic"
            )
    # the baselines' registry (with numpy) loads when the command runs, not for `vopf --help`
    from vopf_study.validation import irsim_baselines as peers

    names = peers.parse_baselines(args.baselines) if args.baselines is not None else []
    options = peers.parse_options(args.baseline_option or [], names)
    irsim = _integration()
    # numba and matplotlib load when the command runs, not for `vopf --help`
    from vopf_runtime._atomic import atomic_write_text
    from vopf_study.figures import validation as figs
    from vopf_study.runs.directory import prepare_dir
    from vopf_study.runs.progress import Progress
    from vopf_study.scenes.bundled import file_sha256, resolve_scenes
    from vopf_study.scenes.format import load_scenes
    from vopf_study.validation import irsim as cmp
    from vopf_study.validation.irsim_pool import IrsimSettings
    from vopf_study.validation.validate import metrics, paths_for

    scenes_path, _ = resolve_scenes(args.scenes)
    scenes = load_scenes(scenes_path)
    planner, behavior, kinematics, source = _tables(args, irsim)
    period = kinematics.dt if kinematics is not None else (args.control_period or 0.1)
    settings = IrsimSettings(
        robot_diameter=args.robot_diameter,
        unicycle=kinematics,
        speed=args.max_speed or 2.0,
        control_period=period,
        range_noise=args.range_noise or 0.0,
        seed=args.seed,
        max_steps=args.max_steps or MAX_STEPS_SCENES,
        behavior=behavior,
        fast=not args.exact_irsim,
    )
    peers.check_registered(names, "diff" if kinematics is not None else "omni")
    baselines = peers.baseline_settings(names, options, settings)
    margin = 0.10 if args.margin is None else args.margin
    workers = args.workers or os.cpu_count() or 1
    prepare_dir(args.out, force=args.force, kind="irsim")
    t0 = time.perf_counter()
    with Progress(quiet=bool(getattr(args, "quiet", False))) as progress:
        bars: list[Any] = []

        def bar(label: str, total: int) -> Any:  # a bar per phase: the kernel, then ir-sim
            for b in bars:
                b.close()
            bars[:] = [progress.bar(total, label, "scene" if total > 1 else "batch")]
            return lambda: bars[0].update(1)

        c = cmp.compare(scenes, planner, settings, margin=margin, workers=workers, progress=bar,
                        baselines=baselines)  # fmt: skip
    elapsed = time.perf_counter() - t0
    v = c.validation
    v.settings.update(source)
    v.settings["scenes_sha256"] = file_sha256(scenes_path)
    v.settings["seconds"] = round(elapsed, 3)
    doc = metrics(v, scenes_file=str(args.scenes), primary=cmp.KERNEL)
    doc["irsim"] = {
        "version": _irsim_version(),
        "robot": "diff (unicycle)" if kinematics is not None else "omni (holonomic)",
        "speed": settings.speed if kinematics is None else kinematics.v_max,
        "step_time": period,
        "lidar": {"beams": 360, "range": 2.5, "angle_range": 2 * math.pi * 359 / 360,
                  "range_noise_std": settings.range_noise},
        "fast_paths": settings.fast,
        "goal_threshold": 0.1,
        "max_steps": settings.max_steps,
        "seed": settings.seed,
        "behavior": dict(behavior),
        "workers": workers,
        "seconds": round(c.irsim_seconds, 3),
        "seconds_per_scene_mean": round(sum(r.seconds for r in c.runs) / len(c.runs), 3),
        "steps": int(sum(r.steps for r in c.runs)),
        "kernel_seconds": round(c.kernel_seconds, 3),
        "baselines": {
            name: {"behavior": b.behavior_name, "options": dict(b.behavior),
                   "module": b.behavior_module, "sensing": "ir-sim's objects (true shapes)",
                   "seconds": round(sum(r.seconds for r in c.baselines[name]), 3),
                   "steps": int(sum(r.steps for r in c.baselines[name]))}
            for name, b in baselines.items()
        },
    }  # fmt: skip
    doc["agreement"] = cmp.agreement(c)
    atomic_write_text(args.out / "metrics.json", json.dumps(doc, indent=2, allow_nan=False) + "\n")
    atomic_write_text(args.out / "scenes.csv", csv_text(cmp.scene_rows(c)))
    figs.success_by_planner(v, args.out / "success.png")
    shown = cmp.shown_scenes(c, args.overlays or 6)
    rollouts = {cmp.KERNEL: paths_for(v, v.runs[0], shown), cmp.IRSIM: cmp.irsim_rollouts(c, shown)}
    rollouts.update({name: cmp.irsim_rollouts(c, shown, name) for name in baselines})
    figs.path_overlays(v, args.out / "paths.png", shown, rollouts)
    figs.clearance_histogram(v, args.out / "clearance.png")
    for name, m in doc["planners"].items():
        print(f"{name:8s} success {m['success_rate']:6.1%}  unsafe {m['unsafe_rate']:6.1%}  "
              f"collisions {m['collision_rate']:6.1%}  stalled {m['stalled_rate']:6.1%}  "
              f"timeouts {m['max_steps_rate'] + m['stuck_rate']:6.1%}  "
              f"min clearance {_metres(m['min_clearance'])}")  # fmt: skip
    a = doc["agreement"]
    print(f"same outcome {a['same_outcome']}/{a['n_scenes']}; both reached {a['both_reached']}, "
          f"path length ir-sim - kernel: median {_metres(a['path_length_diff_m']['median'])}, "
          f"largest {_metres(a['path_length_diff_m']['max_abs'])}")  # fmt: skip
    print(f"{len(scenes)} scenes in {elapsed:.1f} s (kernel {c.kernel_seconds:.1f} s, ir-sim "
          f"{c.irsim_seconds:.1f} s on {workers} workers); wrote {args.out}/metrics.json",
          file=sys.stderr)  # fmt: skip
    return 0


def _metres(x: float | None) -> str:
    return "-" if x is None else f"{x:.3f} m"


def _irsim_version() -> str:
    from importlib import metadata  # only to record the simulator's version

    try:
        return metadata.version("ir-sim")
    except metadata.PackageNotFoundError:
        return "unknown"
