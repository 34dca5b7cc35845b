"""``vopf scenes generate KIND``: procedural scene files (see docs/scenes.md).

The parser part imports nothing heavy; :mod:`vopf_study.scenes.generators` (numpy) is
imported when the command runs.
"""

from __future__ import annotations

import argparse
import re
from pathlib import Path
from typing import Any

from vopf_runtime import __version__
from vopf_study.cli.argtypes import finite_float, int_at_least

KINDS = ("disc-field", "u-trap", "narrow-gap", "gnron", "corridor")

# Kind options: CLI dest -> (kinds it applies to, help).
KIND_OPTIONS: dict[str, tuple[tuple[str, ...], str]] = {
    "density": (("disc-field",), "disc-field: fraction of the field covered by discs (0.1)"),
    "min_gap": (("disc-field",), "disc-field: smallest surface gap between discs [m] (0)"),
    "width": (
        ("disc-field", "narrow-gap", "corridor"),
        "clear width [m]: of the field (disc-field, 5), the gap (narrow-gap, 1), "
        "the corridor (corridor, 1.5)",
    ),
    "turns": (("corridor",), "corridor: number of turns (2)"),
}


def register(sub: Any) -> None:
    """Add ``scenes generate`` to the subparsers ``sub`` of ``vopf``."""
    scenes = sub.add_parser("scenes", help="procedural scene files (vopf-scenes/1)")
    ssub = scenes.add_subparsers(dest="scenes_command", required=True, metavar="ACTION")
    p = ssub.add_parser(
        "generate",
        help="write N seeded scenes of one family",
        description="Write N seeded procedural scenes of family KIND to a vopf-scenes/1 file. "
        "Start and goal keep robot-diameter/2 + clearance from every disc, and a grid "
        "planner finds a path for a robot of --robot-diameter in each scene.",
    )
    p.add_argument("kind", metavar="KIND", choices=KINDS, help=f"one of {', '.join(KINDS)}")
    p.add_argument("--n", type=int_at_least(1), required=True, help="number of scenes")
    p.add_argument("--seed", type=int_at_least(0), default=0, help="random seed (0)")
    p.add_argument("--out", required=True, help="the scene file to write")
    p.add_argument("--force", action="store_true", help="overwrite --out if it exists")
    p.add_argument("--robot-diameter", type=finite_float, default=None,
                   help="largest robot diameter a path is guaranteed for [m] (0.8)")  # fmt: skip
    p.add_argument("--clearance", type=finite_float, default=None,
                   help="spare distance around that robot at start and goal [m] (0.1)")  # fmt: skip
    p.add_argument("--resolution", type=finite_float, default=None,
                   help="planner grid cell [m] (0.05)")  # fmt: skip
    for dest, (_, text) in KIND_OPTIONS.items():
        kind = int_at_least(0) if dest == "turns" else finite_float
        p.add_argument("--" + dest.replace("_", "-"), dest=dest, type=kind, default=None, help=text)
    p.set_defaults(func=cmd_generate)


def _option(name: str) -> str:
    return "--" + name.replace("_", "-")


def cmd_generate(args: argparse.Namespace) -> int:
    # numpy loads when the command runs, not for `vopf --help`
    from vopf_study.scenes.format import save_scenes
    from vopf_study.scenes.generators import GENERATORS, reference_method

    kind = args.kind
    where = f"scenes generate {kind}"
    kwargs: dict[str, Any] = {}
    for dest, (kinds, _) in KIND_OPTIONS.items():
        value = getattr(args, dest)
        if value is None:
            continue
        if kind not in kinds:
            raise ValueError(
                f"{where}: option {_option(dest)} does not apply to {kind}; "
                f"it applies to {', '.join(kinds)}"
            )
        kwargs[dest] = value
    for dest in ("robot_diameter", "clearance", "resolution"):
        if getattr(args, dest) is not None:
            kwargs[dest] = getattr(args, dest)
    out = Path(args.out)
    if out.exists() and not args.force:
        raise ValueError(f"{out}: exists; pass --force to overwrite it")
    if not out.parent.is_dir():
        raise ValueError(f"{out}: folder {str(out.parent)!r} does not exist")
    try:
        scenes = GENERATORS[kind](args.n, seed=args.seed, **kwargs)
    except ValueError as exc:
        raise ValueError(_cli_message(str(exc), where)) from None
    meta = scenes[0].meta
    words = ["vopf", "scenes", "generate", kind, "--n", str(args.n), "--seed", str(args.seed)]
    for k, v in kwargs.items():
        words += [_option(k), f"{v:g}" if isinstance(v, float) else str(v)]
    command = " ".join(words)
    note = (
        f"{len(scenes)} procedural {kind} scenes (docs/scenes.md); start and goal keep "
        f"{meta['robot_diameter'] / 2 + meta['clearance']:g} m from every disc; "
        f"reference_path_length: {reference_method(meta['robot_diameter'], meta['resolution'])}"
    )
    save_scenes(out, scenes, source=f"{command} (vopf {__version__})", note=note)
    total = sum(len(s.obstacles) for s in scenes)
    print(f"wrote {len(scenes)} {kind} scenes ({total} discs, seed {args.seed}) to {out}")
    return 0


def _cli_message(message: str, where: str) -> str:
    """A generator's message in the command's terms: `min_gap` -> --min-gap."""
    message = re.sub(r"^\w+\(\): ", f"{where}: ", message)
    return re.sub(r"`(\w+)`", lambda m: _option(m.group(1)), message)
