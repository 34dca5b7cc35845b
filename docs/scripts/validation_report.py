"""The tables of docs/validation.md: every planner on BARN and on each procedural family.

Runs `vopf validate` (the same code, through its functions) on the BARN worlds
with disc and with lidar sensing, and on seeded scene files of each procedural
family, and prints the markdown tables. Each run's directory (metrics.json,
scenes.csv, figures) is kept under --out.

Run: python docs/scripts/validation_report.py [--out runs/validation] [--n 40]
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FAMILIES = ("disc-field", "u-trap", "narrow-gap", "gnron", "corridor")


def vopf(*args: str) -> None:
    cmd = [sys.executable, "-m", "vopf_study.cli.main", *args]
    print("$ vopf " + " ".join(args), file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def table(rows: list[tuple[str, str, dict]]) -> str:
    head = (
        "| scenes | planner | success | collisions | stalled | max_steps | min clearance [m] "
        "| path ratio | turn [rad/m] |\n|---|---|---:|---:|---:|---:|---:|---:|---:|"
    )
    lines = [head]
    for label, name, m in rows:

        def pct(key: str, m: dict = m) -> str:
            return f"{100 * m[key]:.1f} %"

        ratio = "-" if m["mean_path_ratio"] is None else f"{m['mean_path_ratio']:.3f}"
        turn = "-" if m["mean_turn_per_metre"] is None else f"{m['mean_turn_per_metre']:.2f}"
        clear = "-" if m["min_clearance"] is None else f"{m['min_clearance']:.3f}"
        lines.append(
            f"| {label} | {name} | {pct('success_rate')} | {pct('collision_rate')} | "
            f"{pct('stalled_rate')} | {pct('max_steps_rate')} | {clear} | "
            f"{ratio} | {turn} |"
        )
    return "\n".join(lines)


def write_held_out(path: Path) -> None:
    """The 60 BARN worlds the training split leaves out (index % 10 >= 7)."""
    from vopf_study.scenes.bundled import load_barn
    from vopf_study.scenes.format import save_scenes

    scenes = [s for i, s in enumerate(load_barn()) if i % 10 >= 7]
    save_scenes(path, scenes, source="BARN worlds held out of studies/barn_train.toml",
                note="index % 10 >= 7 of barn-200.json")  # fmt: skip


def main() -> None:
    import json

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "validation")
    parser.add_argument("--n", type=int, default=40, help="scenes per procedural family (40)")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--diameter", type=float, default=0.4)
    args = parser.parse_args()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    runs: list[tuple[str, Path]] = []
    for sensor in ("disc", "lidar"):
        for escape in ("--escape", "--no-escape"):
            d = out / f"barn-{sensor}{'' if escape == '--escape' else '-no-escape'}"
            vopf("validate", "--scenes", "barn", "--table", "default", "--sensor", sensor,
                 escape, "--robot-diameter", str(args.diameter), "--out", str(d),
                 "--force")  # fmt: skip
            state = "on" if escape == "--escape" else "off"
            runs.append((f"BARN 200, {sensor}, escape {state}", d))
    held = out / "scenes" / "barn-held-out.json"
    held.parent.mkdir(parents=True, exist_ok=True)
    write_held_out(held)
    d = out / "barn-held-out-disc"
    vopf("validate", "--scenes", str(held), "--table", "default", "--sensor", "disc",
         "--robot-diameter", str(args.diameter), "--out", str(d), "--force")  # fmt: skip
    runs.append(("BARN held-out 60, disc", d))
    for kind in FAMILIES:
        scenes = out / "scenes" / f"{kind}.json"
        scenes.parent.mkdir(parents=True, exist_ok=True)
        vopf("scenes", "generate", kind, "--n", str(args.n), "--seed", str(args.seed),
             "--out", str(scenes), "--force")  # fmt: skip
        d = out / kind
        vopf("validate", "--scenes", str(scenes), "--table", "default", "--sensor", "disc",
             "--robot-diameter", str(args.diameter), "--out", str(d), "--force")  # fmt: skip
        runs.append((f"{kind} {args.n}, disc", d))
    rows = []
    for label, d in runs:
        doc = json.loads((d / "metrics.json").read_text())
        for name, m in doc["planners"].items():
            rows.append((label, name, m))
    print(table(rows))


if __name__ == "__main__":
    main()
