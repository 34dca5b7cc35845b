"""The ``vopf`` command line.

Each subcommand is a function ``_cmd_NAME(args) -> int`` registered in
:func:`build_parser`. Errors a user can fix (bad files, bad arguments, a full
disk) print one line ``vopf: error: ...`` and exit 2, without a traceback; set
``VOPF_TRACEBACK=1`` to see one.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence

from vopf_runtime import __version__
from vopf_study.cli.argtypes import int_at_least, non_negative_float, positive_float
from vopf_study.cli.export import register as register_export
from vopf_study.cli.irsim import register as register_irsim
from vopf_study.cli.ros import register as register_ros
from vopf_study.cli.scenes import register as register_scenes
from vopf_study.cli.validate import register as register_validate


def _cmd_sweep(args: argparse.Namespace) -> int:
    """Section 3.2: sweep lam on the figure 2 test case; print lam* and F per robot."""
    # numba loads when a command runs, not for `vopf --help`: so in every _cmd_ below
    from vopf_study.engine.objectives import ObjectiveSpec
    from vopf_study.optimize.sweeps import lambda_grid, lambda_sweep
    from vopf_study.scenes.format import paper_figure2

    scene = paper_figure2()
    spec = ObjectiveSpec(window=args.window)
    lam = lambda_grid(args.n_lambda)
    print(f"section 3.2 sweep: figure 2 test case, step {args.step} m, eta {args.eta}, "
          f"{lam.size} values of lam in (0, 1), window of d: {args.window}")  # fmt: skip
    print(f"{'diameter [m]':>12} {'lambda*':>8} {'F*':>8} {'d':>8} {'alphapath':>9} "
          f"{'min_safe [m]':>12} {'reached':>8}")  # fmt: skip
    for diameter in args.diameter:
        radius = diameter / 2.0
        res = lambda_sweep(
            scene, step=args.step, robot_radius=radius, margin=args.margin_factor * radius,
            eta=args.eta, lam=lam, spec=spec,
        )  # fmt: skip
        b = res.best
        if b is None:
            print(f"{diameter:12.3g} {'-':>8} (no value of lam reaches the goal)")
            continue
        print(f"{diameter:12.3g} {res.lam[b]:8.3f} {res.F[b]:8.4f} {res.d[b]:8.4f} "
              f"{res.alphapath[b]:9.4f} {res.min_safe[b]:12.4f} "
              f"{int(res.reached.sum()):>4}/{res.lam.size}")  # fmt: skip
    return 0


def _cmd_run(args: argparse.Namespace) -> int:
    """Run one study file into a run directory."""
    from vopf_study.cli.run import run_command  # numba and pymoo load here, not for --help

    return run_command(args)


def _cmd_reproduce(args: argparse.Namespace) -> int:
    """Run the three paper studies; write reproduction.json, REPORT.md and the figures."""
    from vopf_study.cli.run import reproduce_command  # numba and pymoo load here, not for --help

    return reproduce_command(args)


WORKERS_HELP = (
    "processes that compute a Pareto study's robots at once (default: the cores this "
    "process may use; 1: one after the other); the results are the same either way"
)
QUIET_HELP = (
    "draw no progress bars (the long commands draw them on stderr when it is a terminal: "
    "a bar, the rate and an ETA; never in logs or pipes)"
)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="vopf", description="Tune and deploy virtual-obstacle potential-field planners."
    )
    parser.add_argument("--version", action="version", version=f"vopf {__version__}")
    parser.add_argument("--quiet", action="store_true", help=QUIET_HELP)
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("sweep", help="section 3.2: the lam sweep on the figure 2 test case")
    p.add_argument("--diameter", type=positive_float, action="append",
                   help="robot diameter [m]; repeatable (default: 0.3 and 0.4)")  # fmt: skip
    p.add_argument("--step", type=positive_float, default=0.1, help="step size [m] (0.1)")
    p.add_argument("--eta", type=positive_float, default=1.0, help="repulsion gain (1)")
    p.add_argument("--margin-factor", type=positive_float, default=1.0,
                   help="safety margin as a multiple of the radius (1)")  # fmt: skip
    p.add_argument("--n-lambda", type=int, default=99, help="values of lam in (0, 1) (99)")
    p.add_argument("--window", choices=["influence", "a-to-b", "path"], default="influence",
                   help="positions that d sums over (influence)")  # fmt: skip
    p.set_defaults(func=_cmd_sweep, diameter_default=[0.3, 0.4])

    p = sub.add_parser("run", help="run one study file into a run directory")
    p.add_argument("study", metavar="STUDY.toml", nargs="?", help="the study file")
    p.add_argument("--out", metavar="DIR", help="run directory (default: runs/<study name>)")
    p.add_argument("--seed", type=int_at_least(0), help="random seed (default: the study file's)")
    p.add_argument("--force", action="store_true", help="replace an existing run directory")
    p.add_argument("--dask", metavar="ADDRESS",
                   help="evaluate on a Dask cluster: tcp://HOST:PORT of a scheduler, or local:N "
                        "for N worker processes here (the same results as in-process)")  # fmt: skip
    p.add_argument("--resume", metavar="DIR",
                   help="carry on the interrupted run in DIR (its study and seed)")  # fmt: skip
    # the default is vopf_study.runs.execute.CHECKPOINT_EVERY (not imported here: the
    # command line starts without numba; tests/test_resume.py holds them equal)
    p.add_argument("--checkpoint-every", metavar="SECONDS", type=non_negative_float, default=10.0,
                   help="least time between two generation checkpoints; 0: after every "
                        "generation (10)")  # fmt: skip
    p.add_argument("--workers", metavar="N", type=int_at_least(1), default=None,
                   help=WORKERS_HELP)  # fmt: skip
    p.set_defaults(func=_cmd_run)

    p = sub.add_parser("reproduce", help="run the paper's three studies and write the report")
    p.add_argument(
        "--out", metavar="DIR", default="reproduction", help="output directory (reproduction)"
    )
    p.add_argument(
        "--studies",
        metavar="DIR",
        help="folder holding paper_3_2.toml, paper_3_3.toml, paper_3_4.toml (default: studies/)",
    )
    p.add_argument("--seed", type=int_at_least(0), help="random seed (default: each study file's)")
    p.add_argument("--force", action="store_true", help="replace an existing output directory")
    p.add_argument("--workers", metavar="N", type=int_at_least(1), default=None,
                   help=WORKERS_HELP)  # fmt: skip
    p.set_defaults(func=_cmd_reproduce)

    register_scenes(sub)
    register_validate(sub)
    register_export(sub)
    register_irsim(sub)
    register_ros(sub)
    for command in dict.fromkeys(sub.choices.values()):  # --quiet after the command as well
        command.add_argument("--quiet", action="store_true", default=argparse.SUPPRESS,
                             help=QUIET_HELP)  # fmt: skip
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "diameter", "unset") is None:
        args.diameter = args.diameter_default
    try:
        return int(args.func(args))
    except KeyboardInterrupt as exc:
        detail = str(exc)
        print(f"vopf: interrupted{'; ' + detail if detail else ''}", file=sys.stderr)
        return 130
    except (ValueError, OSError) as exc:
        if os.environ.get("VOPF_TRACEBACK"):
            raise
        print(f"vopf: error: {_describe(exc)}", file=sys.stderr)
        return 2


def _describe(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.filename is not None:
        return f"{exc.filename}: {exc.strerror or exc}"
    return str(exc)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
