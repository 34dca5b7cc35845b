"""``vopf export RUN_DIR --policy P [--smooth TOL] --out TABLE.json``: Pareto sets as a table.

The table is built by :func:`vopf_study.deploy.export.table_from_run` and
written atomically.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from vopf_study.deploy.export import SMOOTH_DEFAULT, table_from_run, write_table


def _tolerance(text: str) -> float:
    try:
        x = float(text)
    except ValueError:
        x = -1.0
    if not 0.0 <= x < float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0; got {text!r}")
    return x


def _smooth_of(args: argparse.Namespace) -> float:
    return float(getattr(args, "smooth", SMOOTH_DEFAULT))  # a Namespace made without --smooth


def register(sub: Any) -> None:
    p = sub.add_parser(
        "export",
        help="export a run's Pareto sets as a parameter table (JSON)",
        description="Build a parameter table from the Pareto sets of a run directory: for each "
        "robot and step size, the (lambda, eta) that POLICY picks, with its whole Pareto set.",
    )
    p.add_argument("run_dir", metavar="RUN_DIR", type=Path, help="a completed Pareto study run")
    p.add_argument("--policy", choices=["min-F", "knee", "safest"], default="min-F",
                   help="how one point is chosen per step level (min-F: eq. 8)")  # fmt: skip
    p.add_argument("--smooth", type=_tolerance, default=SMOOTH_DEFAULT, metavar="TOL",
                   help="relative tolerance on the policy's criterion within which a level's "
                   "point is chosen closest to its neighbouring levels "
                   f"(default {SMOOTH_DEFAULT}; 0: the policy's own choice)")  # fmt: skip
    p.add_argument("--out", required=True, type=Path, metavar="TABLE.json", help="table file")
    p.add_argument("--force", action="store_true", help="replace an existing table file")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.out.exists() and not args.force:
        raise ValueError(f"--out {args.out}: exists; pass --force to replace it")
    table = table_from_run(args.run_dir, args.policy, smooth=_smooth_of(args))
    write_table(args.out, table)
    n_levels = sum(len(r["steps"]) for r in table["robots"])
    print(f"wrote {args.out}: {len(table['robots'])} robots, {n_levels} step levels, "
          f"policy {args.policy}, smooth {_smooth_of(args):g}, "
          f"content_sha256 {table['content_sha256'][:12]}")  # fmt: skip
    return 0
