"""``vopf irsim``: drive a robot of an ir-sim world with the runtime controller.

The parser imports nothing heavy; ir-sim (the extra ``irsim``) loads when the
command runs. See docs/irsim.md.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from vopf_study.cli.argtypes import int_at_least, positive_float
from vopf_study.cli.validate import _params

_int_positive = int_at_least(1)
_positive = positive_float
_seed = int_at_least(0)


def register(sub: Any) -> None:
    """Add ``irsim`` to the subparsers ``sub`` of ``vopf``."""
    p = sub.add_parser(
        "irsim",
        help="drive the robot of an ir-sim world with the controller, from its lidar",
        description="Run an ir-sim world whose robot has `behavior: {name: vopf}` until the "
        "robot reaches its goal, collides, or --max-steps pass; print one line: "
        "reached|collision|timeout steps=N min_clearance=X m. Needs the extra irsim.",
    )
    p.add_argument("world", type=Path, metavar="WORLD.yaml", help="an ir-sim world file")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--table", default=None,
                       help="'default' (shipped, BARN-trained with lidar sensing), 'paper' "
                            "(shipped, the paper's test case) or a table file (default: the "
                            "world file's, else default)")  # fmt: skip
    which.add_argument("--params", type=_params, metavar="LAM,ETA",
                       help="fixed lam and eta, not a table (the paper's: 0.6,5.15)")  # fmt: skip
    esc = p.add_mutually_exclusive_group()
    esc.add_argument("--escape", dest="escape", action="store_true", default=None,
                     help="switch the local-minimum escape on "
                          "(default: as the table says)")  # fmt: skip
    esc.add_argument("--no-escape", dest="escape", action="store_false",
                     help="switch the escape off")  # fmt: skip
    p.add_argument("--speed", type=_positive, default=None,
                   help="commanded speed [m/s]; the step is speed x step time "
                        "(default: the robot's vel_max)")  # fmt: skip
    p.add_argument("--max-steps", type=_int_positive, default=4000,
                   help="simulator steps before a timeout (4000)")  # fmt: skip
    p.add_argument("--headless", action="store_true", help="draw nothing (no window)")
    p.add_argument("--gif", type=Path, metavar="OUT.gif", default=None,
                   help="save an animation through ir-sim's rendering "
                        "(implies no window)")  # fmt: skip
    p.add_argument("--seed", type=_seed, default=0,
                   help="seed of ir-sim's random obstacles (0)")  # fmt: skip
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:  # ir-sim (an optional extra, with matplotlib and shapely) loads only here
        from vopf_runtime.integrations import irsim
    except ImportError as exc:
        raise ValueError(
            f"vopf irsim: expected ir-sim to be installed (pip install 'vopf[irsim]'); found: {exc}"
        ) from None
    if args.gif is not None and args.gif.suffix.lower() != ".gif":
        raise ValueError(f"--gif {args.gif}: expected a file name ending in .gif")
    result = irsim.run_world(
        args.world,
        table=args.table,
        params=args.params,
        escape=args.escape,
        speed=args.speed,
        max_steps=args.max_steps,
        headless=args.headless or args.gif is not None,
        gif=args.gif,
        seed=args.seed,
    )
    print(result.line())
    return 0
