"""The results table of docs/irsim.md: every world of studies/irsim/ under four controllers.

For each world (the walled worlds, the random one, the converted BARN scenes
in ``studies/irsim/barn/``) and each controller (the shipped lidar table with
its escape, the same table without it, the paper's fixed lam = 0.6, eta =
5.15, and those with the escape) it runs ``run_world`` (what ``vopf irsim``
runs) and, where the world has a disc twin (``walls-scenes.json``, the BARN
file), ``vopf validate``'s kernel on the twin with the same lidar (360 beams, 1
degree), step (0.05 m) and step limit. From the repository root:

    python studies/irsim/results.py --max-steps 1200 --out /tmp/irsim-results

writes ``results.json`` and ``results.md`` (the table docs/irsim.md shows).
"""

from __future__ import annotations

import argparse
import json
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from vopf_runtime.escape import Escape
from vopf_runtime.integrations import irsim as vi
from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import Sensor
from vopf_study.engine.rollout import STATUS_NAMES
from vopf_study.scenes.bundled import bundled_path
from vopf_study.scenes.format import Scene, load_scenes
from vopf_study.validation.validate import Planner, escape_from_options, fixed_levels, validate

HERE = Path(__file__).resolve().parent
BARN = bundled_path("barn")
PAPER = (0.6, 5.15)
# name: (run_world keywords, escape for the kernel: "table", None or "on")
CONTROLLERS: dict[str, tuple[dict[str, Any], str | None]] = {
    "table + escape": ({}, "table"),
    "table, no escape": ({"escape": False}, None),
    "paper fixed": ({"params": PAPER}, None),
    "paper fixed + escape": ({"params": PAPER, "escape": True}, "on"),
}
OUTCOME = {"reached": "reached", "collision": "collision", "stalled": "timeout",
           "max_steps": "timeout", "stuck": "timeout"}  # fmt: skip


def _planner(name: str, escape: str | None) -> Planner:
    table = vi.resolve_table("default")
    entry = table.robot(0.4)
    if name.startswith("paper"):
        levels = fixed_levels(*PAPER)
    else:
        levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
    esc = None
    if escape == "table" and entry.escape is not None:
        esc = escape_from_options(entry.escape.kind, dict(entry.escape.options))
    elif escape == "on":
        esc = Escape()
    return Planner(name, levels, escape=esc)


def kernel(
    scenes: list[Scene], max_steps: int, names: list[str]
) -> dict[tuple[str, str], dict[str, Any]]:
    """``vopf validate``'s rollouts of the twins, per (scene, controller)."""
    out = {}
    for name in names:
        escape = CONTROLLERS[name][1]
        v = validate(scenes, _planner(name, escape), robot_diameter=0.4,
                     sensor=Sensor.lidar(beams=360, resolution=math.radians(1.0)),
                     policy=StepPolicy.constant(0.05), max_steps=max_steps)  # fmt: skip
        r = v.runs[0].result
        for j, s in enumerate(scenes):
            out[(s.name, name)] = {
                "outcome": OUTCOME[STATUS_NAMES[int(r.status[0, j])]],
                "moves": int(r.moves[0, j]),
                "min_clearance": float(r.min_safe[0, j] + 0.2),
            }
    return out


def main() -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--max-steps", type=int, default=1200)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--only", nargs="+", metavar="WORLD", help="these worlds only (file stems)")
    p.add_argument("--controllers", nargs="+", choices=list(CONTROLLERS), metavar="NAME",
                   help="these controllers only")  # fmt: skip
    p.add_argument("--merge", nargs="+", type=Path, metavar="JSON",
                   help="tabulate these results.json files, run nothing")  # fmt: skip
    args = p.parse_args()
    if args.merge:
        rows = [r for f in args.merge for r in json.loads(f.read_text())]
        args.out.mkdir(parents=True, exist_ok=True)
        (args.out / "results.json").write_text(json.dumps(rows, indent=1) + "\n")
        (args.out / "results.md").write_text(markdown(rows))
        return 0
    args.out.mkdir(parents=True, exist_ok=True)
    worlds = [HERE / f"{n}.yaml" for n in ("u_trap", "u_trap_diff", "corridor", "random")]
    worlds += sorted((HERE / "barn").glob("*.yaml"))
    if args.only:
        worlds = [w for w in worlds if w.stem in args.only]
    twins = {s.name: s for s in load_scenes(HERE / "walls-scenes.json")}
    barn = {s.name: s for s in load_scenes(BARN)}
    scenes = [
        twins.get(w.stem) or barn[w.stem] for w in worlds if w.stem in twins or w.stem in barn
    ]
    chosen = args.controllers or list(CONTROLLERS)
    ref = kernel(scenes, args.max_steps, chosen)
    rows = []
    for w in worlds:
        for name in chosen:
            kw = CONTROLLERS[name][0]
            t0 = time.perf_counter()
            r = vi.run_world(w, max_steps=args.max_steps, **kw)
            row = {
                "world": w.stem,
                "controller": name,
                "outcome": r.outcome,
                "steps": r.steps,
                "time_s": round(r.time, 1),
                "min_clearance": round(r.min_clearance, 4),
                "escapes": r.escapes,
                "wall_s": round(time.perf_counter() - t0, 1),
                "kernel": ref.get((w.stem.removesuffix("_diff"), name)),
            }
            rows.append(row)
            print(json.dumps(row), flush=True)
    (args.out / "results.json").write_text(json.dumps(rows, indent=1) + "\n")
    (args.out / "results.md").write_text(markdown(rows))
    return 0


def markdown(rows: list[dict[str, Any]]) -> str:
    names = list(CONTROLLERS)
    lines = [
        "| world | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    by = {(r["world"], r["controller"]): r for r in rows}
    for world in dict.fromkeys(r["world"] for r in rows):
        cells = []
        for n in names:
            r = by[(world, n)]
            cell = r["outcome"] + (f" {r['time_s']} s" if r["outcome"] == "reached" else "")
            k = r["kernel"]
            if k is not None and k["outcome"] != r["outcome"]:
                cell += f" (kernel: {k['outcome']})"
            cells.append(cell)
        lines.append(f"| {world} | " + " | ".join(cells) + " |")
    lines.append("")
    for n in names:
        rs = [r for r in rows if r["controller"] == n]
        ok = [r for r in rs if r["outcome"] == "reached"]
        col = sum(r["outcome"] == "collision" for r in rs)
        mean = sum(r["time_s"] for r in ok) / len(ok) if ok else math.nan
        agree = sum(1 for r in rs if r["kernel"] and r["kernel"]["outcome"] == r["outcome"])
        twins = sum(1 for r in rs if r["kernel"])
        lines.append(
            f"- {n}: reached {len(ok)}/{len(rs)}, collisions {col}, mean time to goal "
            f"{mean:.1f} s; agrees with the kernel on {agree}/{twins} worlds with a twin"
        )
    return "\n".join(lines) + "\n"


if __name__ == "__main__":
    raise SystemExit(main())
