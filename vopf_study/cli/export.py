"""``vopf export RUN_DIR --policy P --out TABLE.json``: a run's Pareto sets as a parameter table.

A run directory of a Pareto study holds ``pareto.json`` (format ``vopf-pareto/1``:
per robot, per step level, the non-dominated (lambda, eta, d, alphapath)) and
``run.json`` (seed, study configuration hash, version). The table is built by
:func:`vopf_study.deploy.export.export_table` and written atomically.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

PARETO_FORMAT = "vopf-pareto/1"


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
    p.add_argument("--out", required=True, type=Path, metavar="TABLE.json", help="table file")
    p.add_argument("--force", action="store_true", help="replace an existing table file")
    p.set_defaults(func=run)


def read_pareto(run_dir: Path) -> tuple[dict[str, Any], dict[str, Any]]:
    """``pareto.json`` and ``run.json`` of a completed run; ValueError naming what is wrong."""
    if not run_dir.is_dir():
        raise ValueError(f"{run_dir}: not a run directory (no such folder)")
    if not (run_dir / "complete").exists():
        raise ValueError(f"{run_dir}: the run did not complete (no `complete` marker)")
    pareto_path = run_dir / "pareto.json"
    if not pareto_path.exists():
        raise ValueError(f"{run_dir}: holds no pareto.json; only Pareto studies can be exported")
    docs = []
    for path in (pareto_path, run_dir / "run.json"):
        try:
            docs.append(json.loads(path.read_text(encoding="utf-8")))
        except OSError as exc:
            raise ValueError(f"{path}: cannot read: {exc.strerror or exc}") from None
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    pareto, meta = docs
    if not isinstance(pareto, Mapping) or pareto.get("format") != PARETO_FORMAT:
        found = pareto.get("format") if isinstance(pareto, Mapping) else type(pareto).__name__
        raise ValueError(f"{pareto_path}: `format` must be {PARETO_FORMAT!r}; got {found!r}")
    return dict(pareto), dict(meta)


def pareto_sets_of(pareto: Mapping[str, Any]) -> list[dict[str, Any]]:
    """The robots of a ``vopf-pareto/1`` document in :func:`export_table`'s form."""
    out = []
    for robot in pareto.get("robots", []):
        entry: dict[str, Any] = {
            "robot_diameter": robot["robot_diameter"],
            "safety_margin": robot["safety_margin"],
            "steps": [
                {
                    "step_size": level["step_size"],
                    "pareto": [
                        {k: p[k] for k in ("lambda", "eta", "d", "alphapath")}
                        for p in level["points"]
                    ],
                }
                for level in robot["steps"]
            ],
        }
        if robot.get("escape"):
            entry["escape"] = robot["escape"]
        out.append(entry)
    return out


def table_from_run(run_dir: Path, policy: str) -> dict[str, Any]:
    from vopf_study.deploy.export import export_table

    pareto, meta = read_pareto(run_dir)
    info = {
        "config_sha256": meta.get("config_sha256", ""),
        "seed": meta.get("seed"),
        "description": f"vopf export {run_dir.name} --policy {policy}: study "
        f"{pareto.get('study', '?')!r}, NSGA-II Pareto sets per robot and step size",
    }
    return export_table(pareto_sets_of(pareto), policy, info)


def run(args: argparse.Namespace) -> int:
    from vopf_study.deploy.export import write_table

    if args.out.exists() and not args.force:
        raise ValueError(f"--out {args.out}: exists; pass --force to replace it")
    table = table_from_run(args.run_dir, args.policy)
    write_table(args.out, table)
    n_levels = sum(len(r["steps"]) for r in table["robots"])
    print(f"wrote {args.out}: {len(table['robots'])} robots, {n_levels} step levels, "
          f"policy {args.policy}, content_sha256 {table['content_sha256'][:12]}")  # fmt: skip
    return 0
