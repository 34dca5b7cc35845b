"""How smooth a shipped table's choices are in the step size, before and after smoothing.

    python docs/scripts/smoothness.py                      # the default table, --smooth 0.05
    python docs/scripts/smoothness.py --table default-lidar --smooth 0.1

Re-exports the table from its own per-level ``pareto`` lists with its own policy
(:func:`vopf_study.deploy.export.export_table`), once as shipped (the lists are
the Pareto sets it was exported from) and once with the smoothing tolerance, and
prints per robot entry the total variation over the step levels of lambda and
of ln(eta), and the levels with undetermined parameters; then the lambda
sequence of one entry. The shipped files are not changed.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
from typing import Any

from vopf_runtime import dump_table, load_table, shipped_table
from vopf_study.deploy.export import SMOOTH_DEFAULT, export_table


def total_variation(values: list[float]) -> float:
    return sum(abs(b - a) for a, b in itertools.pairwise(values))


def pareto_sets(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """The table's own Pareto sets, in :func:`export_table`'s form."""
    return [
        {
            "robot_diameter": r["robot_diameter"],
            "safety_margin": r["safety_margin"],
            "escape": r.get("escape"),
            "steps": [{"step_size": s["step_size"], "pareto": s["pareto"]} for s in r["steps"]],
        }
        for r in doc["robots"]
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--table", default="default", help="a shipped table (default: default)")
    ap.add_argument("--file", default=None, help="a table file instead of a shipped table")
    ap.add_argument("--smooth", type=float, default=SMOOTH_DEFAULT, help="relative tolerance")
    ap.add_argument("--diameter", type=float, default=0.4, help="entry whose lambdas to list [m]")
    args = ap.parse_args()
    table = load_table(args.file) if args.file else shipped_table(args.table)
    shipped = json.loads(dump_table(table))
    sets, policy, gen = pareto_sets(shipped), shipped["policy"], shipped["generator"]
    before = export_table(sets, policy, gen, created=shipped["created"], smooth=0.0)
    if "smoothing" not in shipped:  # tolerance 0 re-exports an unsmoothed table as it is
        assert before["content_sha256"] == shipped["content_sha256"]
    after = export_table(sets, policy, gen, created=shipped["created"], smooth=args.smooth)
    print(f"table {args.file or args.table!r}, policy {policy}, smooth {args.smooth:g}")
    print("| D [m] | points/level | TV lambda before | after | TV ln eta before | after "
          "| levels with undetermined |")  # fmt: skip
    print("|---:|---:|---:|---:|---:|---:|---:|")
    sums = [0.0, 0.0, 0.0, 0.0]
    for r0, r1 in zip(before["robots"], after["robots"], strict=True):
        figures = [total_variation([s["lambda"] for s in r["steps"]]) for r in (r0, r1)] + [
            total_variation([math.log(s["eta"]) for s in r["steps"]]) for r in (r0, r1)
        ]
        sums = [a + b for a, b in zip(sums, figures, strict=True)]
        n = sum(len(s["pareto"]) for s in r0["steps"]) / len(r0["steps"])
        undetermined = sum(bool(s.get("undetermined")) for s in r1["steps"])
        tv = " | ".join(f"{x:.2f}" for x in figures)
        print(
            f"| {r0['robot_diameter']:g} | {n:.1f} | {tv} | {undetermined} of {len(r1['steps'])} |"
        )
    print(f"| all | | {' | '.join(f'{x:.2f}' for x in sums)} | |")
    for name, doc in (("before", before), ("after", after)):
        entry = next(r for r in doc["robots"] if r["robot_diameter"] == args.diameter)
        lams = ", ".join(f"{s['lambda']:.2f}" for s in entry["steps"])
        print(f"lambda of the {args.diameter:g} m entry, {name}: {lams}")


if __name__ == "__main__":
    main()
