"""The tables of docs/validation.md: every planner on BARN and on each procedural family.

Runs `vopf validate` (the same code, through its functions) on the BARN worlds
with disc and with lidar sensing, and on seeded scene files of each procedural
family at each of --seeds, with disc and with lidar sensing, and prints the
markdown tables. Each run's directory (metrics.json, scenes.csv, figures) is kept
under --out.

The first table holds the shipped tables to the margin-and-noise issue's
setting, for every robot size: margin 0.10 m (0.05 m from 0.6 m up), lidar range
noise sigma 0.02 m with 2 % dropout (disc sensing: the same on the disc
centres), pose noise sigma 0.01 m, on the held-out BARN worlds (`--part margin`
runs it alone). The others count success as any collision-free arrival
(`--margin 0`) without noise.

The unicycle's table (`--part unicycle` runs it alone) drives the shipped
`default-unicycle` entries (0.4 and 0.5 m) on the held-out worlds, and the holonomic
`default-lidar` entry as a unicycle on the held-out and on all 200 worlds, with the
same noise and margin 0.10 m, at 2 m/s.

The disc memory's figures (`--part memory` runs them alone; docs/model.md,
"Remembering discs"): disc sensing with the same noise at 0.3 to 0.6 m, on the
training worlds and on the held-out worlds, the shipped `default` entries as they are
(they plan with the memory, pose gain 0.1), the same entries with `--no-memory`, and
without any noise or memory at keep = margin.

The seeds' table (`--part seeds` runs it alone): the rows the issue sets targets for
(disc sensing at 0.3 to 0.6 m, the lidar at 0.4 m), at each noise seed of --seeds.

`--part plain` runs the noiseless tables alone: BARN with either sensor, escape on
and off, and the procedural families (success counts any collision-free arrival).

Run: python docs/scripts/validation_report.py [--out runs/validation] [--n 40]
     [--seeds 1,2,3] [--part all|margin|unicycle|memory|seeds|plain]
"""

from __future__ import annotations

import argparse
import csv
import math
import subprocess
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FAMILIES = ("disc-field", "u-trap", "narrow-gap", "gnron", "corridor")
PLANNERS = ("primary", "classical", "paper-fixed")


def vopf(*args: str) -> None:
    cmd = [sys.executable, "-m", "vopf_study.cli.main", *args]
    print("$ vopf " + " ".join(args), file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def table(rows: list[tuple[str, str, dict]]) -> str:
    head = (
        "| scenes | planner | success | collisions | stalled | max_steps / stuck | "
        "min clearance [m] | path ratio | turn [rad/m] |\n"
        "|---|---|---:|---:|---:|---:|---:|---:|---:|"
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
            f"{pct('stalled_rate')} | {pct('max_steps_rate')} / {pct('stuck_rate')} | {clear} | "
            f"{ratio} | {turn} |"
        )
    return "\n".join(lines)


NOISE = ("--range-noise", "0.02", "--dropout", "0.02", "--pose-noise", "0.01", "--seed", "1")


DIAMETERS = (0.3, 0.4, 0.5, 0.6, 0.7, 0.8)


def margin_of(diameter: float) -> float:
    """The margin each robot is held to: 0.10 m, or 0.05 m from 0.6 m up (issue 12)."""
    return 0.10 if diameter < 0.6 - 1e-9 else 0.05


def safe_table(runs: list[tuple[str, float, Path]]) -> str:
    """The primary at each size's margin: success, unsafe, collisions, clearances, room."""
    import json

    lines = ["| sensor | D [m] | margin / keep [m] | success | unsafe | collisions | "
             "max_steps / stuck | clearance p1 / p10 / p50 [m] | worlds with room | "
             "success with room | path ratio | nav metric |",
             "|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]  # fmt: skip
    for sensor, diameter, d in runs:
        doc = json.loads((d / "metrics.json").read_text())
        m = doc["planners"]["primary"]
        keep = doc["keep"]

        def pct(key: str, m: dict = m) -> str:
            return "-" if m.get(key) is None else f"{100 * m[key]:.1f} %"

        def num(key: str, m: dict = m) -> str:
            return "-" if m.get(key) is None else f"{m[key]:.3f}"

        lines.append(
            f"| {sensor} | {diameter:.1f} | {doc['margin']:.2f} / {keep:.2f} | "
            f"{pct('success_rate')} | {pct('unsafe_rate')} | {pct('collision_rate')} | "
            f"{pct('max_steps_rate')} / {pct('stuck_rate')} | "
            f"{num('clearance_p1')} / {num('clearance_p10')} / {num('clearance_p50')} | "
            f"{int(m['n_scenes_with_room'])} of {doc['n_scenes']} | "
            f"{pct('success_rate_with_room')} | {num('mean_path_ratio')} | "
            f"{num('mean_nav_metric')} |"
        )
    return "\n".join(lines)


def family_table(runs: dict[tuple[str, str, int], Path], seeds: list[int], n: int) -> str:
    """One row per family, sensor and planner: success per seed, then pooled over the seeds.

    Pooled from each run's scenes.csv: success and collisions over all the scenes,
    the least clearance over every position of every scene [m], and the mean path
    ratio and turn per metre over the successes.
    """
    cells = " | ".join(f"seed {s}" for s in seeds)
    head = (
        f"| family | sensor | planner | {cells} | all {n * len(seeds)} | collisions "
        f"| min clearance [m] | path ratio | turn [rad/m] |\n"
        f"|---|---|---|{'---:|' * len(seeds)}---:|---:|---:|---:|---:|"
    )
    lines = [head]
    for kind in FAMILIES:
        for sensor in ("disc", "lidar"):
            for name in PLANNERS:
                per_seed = []
                rows: list[dict[str, str]] = []
                for seed in seeds:
                    with open(runs[(kind, sensor, seed)] / "scenes.csv", newline="") as f:
                        mine = [r for r in csv.DictReader(f) if r["planner"] == name]
                    ok = sum(r["status"] == "reached" for r in mine)
                    per_seed.append(f"{100 * ok / len(mine):.1f} %")
                    rows.extend(mine)
                ok_rows = [r for r in rows if r["status"] == "reached"]
                hits = sum(r["status"] == "collision" for r in rows)
                clear = [float(r["min_clearance_m"]) for r in rows if r["min_clearance_m"]]
                ratios = [float(r["path_ratio"]) for r in ok_rows if r["path_ratio"]]
                turns = [float(r["turn_per_metre"]) for r in ok_rows if r["turn_per_metre"]]

                def mean(xs: list[float], fmt: str) -> str:
                    return "-" if not xs else format(math.fsum(xs) / len(xs), fmt)

                lines.append(
                    f"| {kind} | {sensor} | {name} | {' | '.join(per_seed)} | "
                    f"{100 * len(ok_rows) / len(rows):.1f} % | {100 * hits / len(rows):.1f} % | "
                    f"{'-' if not clear else format(min(clear), '.3f')} | {mean(ratios, '.3f')} | "
                    f"{mean(turns, '.2f')} |"
                )
    return "\n".join(lines)


def write_held_out(path: Path, *, training: bool = False) -> None:
    """The 60 BARN worlds the training split leaves out (index % 10 >= 7); with
    ``training``, the 140 it trains on (index % 10 < 7)."""
    from vopf_study.scenes.bundled import load_barn
    from vopf_study.scenes.format import save_scenes

    if training:
        scenes = [s for i, s in enumerate(load_barn()) if i % 10 < 7]
        save_scenes(path, scenes, source="BARN worlds of studies/barn_train.toml's training",
                    note="index % 10 < 7 of barn-200.json")  # fmt: skip
        return
    scenes = [s for i, s in enumerate(load_barn()) if i % 10 >= 7]
    save_scenes(path, scenes, source="BARN worlds held out of studies/barn_train.toml",
                note="index % 10 >= 7 of barn-200.json")  # fmt: skip


def memory_part(out: Path, held: Path) -> None:
    """The shipped disc table (its entries plan with the disc memory) against the same
    entries without the memory and against the noiseless ceiling, 0.3 to 0.6 m."""
    import json

    train = out / "scenes" / "barn-training.json"
    write_held_out(train, training=True)
    print("| worlds | D [m] | margin / keep [m] | entry without memory | entry (memory) | "
          "no noise, no memory, keep = margin |\n|---|---:|---:|---:|---:|---:|")  # fmt: skip
    for label, scenes in (("training 140", train), ("held-out 60", held)):
        for diameter in (0.3, 0.4, 0.5, 0.6):
            margin = margin_of(diameter)
            cells = []
            keep = None
            for tag, extra in (
                ("plain", [*NOISE, "--no-memory"]),
                ("memory", [*NOISE]),
                ("exact", ["--no-memory", "--keep", str(margin)]),
            ):
                d = out / f"barn-memory-{label.split()[0]}-d{round(100 * diameter):03d}-{tag}"
                vopf("validate", "--scenes", str(scenes), "--table", "default", "--sensor",
                     "disc", "--robot-diameter", str(diameter), "--margin", str(margin),
                     "--baselines", "none", *extra, "--out", str(d), "--force")  # fmt: skip
                doc = json.loads((d / "metrics.json").read_text())
                m = doc["planners"]["primary"]
                keep = doc["keep"] if keep is None else keep
                cells.append(f"{100 * m['success_rate']:.1f} % ({100 * m['unsafe_rate']:.1f} % "
                             f"unsafe, path ratio {m['mean_path_ratio']:.2f})")  # fmt: skip
            print(f"| {label} | {diameter:.1f} | {margin:.2f} / {keep:.2f} | "
                  + " | ".join(cells) + " |")  # fmt: skip


def seeds_part(out: Path, held: Path, seeds: list[int]) -> None:
    """The issue's targeted rows (disc 0.3 to 0.6 m, lidar 0.4 m, margin and noise) at each
    of ``seeds``: how much of a figure is the one draw of the noise."""
    import json

    won = " | ".join(f"success, seed {s}" for s in seeds)
    ratios = " | ".join(f"path ratio, seed {s}" for s in seeds)
    print(f"| sensor | D [m] | {won} | mean | {ratios} | mean |\n"
          f"|---|---:|{'---:|' * (2 * len(seeds) + 2)}")  # fmt: skip
    for sensor, diameter in (("disc", 0.3), ("disc", 0.4), ("disc", 0.5), ("disc", 0.6),
                             ("lidar", 0.4)):  # fmt: skip
        success: list[float] = []
        ratio: list[float] = []
        for seed in seeds:
            d = out / f"barn-seeds-{sensor}-d{round(100 * diameter):03d}-s{seed}"
            noise = [*NOISE[:-1], str(seed)]
            vopf("validate", "--scenes", str(held), "--table", "default", "--sensor", sensor,
                 "--robot-diameter", str(diameter), "--margin", str(margin_of(diameter)),
                 "--baselines", "none", *noise, "--out", str(d), "--force")  # fmt: skip
            m = json.loads((d / "metrics.json").read_text())["planners"]["primary"]
            success.append(100 * m["success_rate"])
            ratio.append(m["mean_path_ratio"])
        print(f"| {sensor} | {diameter:.1f} | "
              + " | ".join(f"{x:.1f} %" for x in success)
              + f" | {math.fsum(success) / len(success):.1f} % | "
              + " | ".join(f"{x:.3f}" for x in ratio)
              + f" | {math.fsum(ratio) / len(ratio):.3f} |")  # fmt: skip


def main() -> None:
    import json

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "validation")
    parser.add_argument("--n", type=int, default=40, help="scenes per procedural family (40)")
    parser.add_argument(
        "--seeds", default="1,2,3", help="procedural families' seeds, comma-separated (1,2,3)"
    )
    parser.add_argument("--diameter", type=float, default=0.4)
    parser.add_argument("--part", default="all",
                        choices=["all", "margin", "unicycle", "memory", "seeds", "plain"],
                        help="every table, the margin-and-noise table alone, the unicycle's, "
                        "the disc memory's, the targeted rows at the noise seeds of --seeds, "
                        "or the noiseless BARN and procedural families' tables")  # fmt: skip
    args = parser.parse_args()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    held = out / "scenes" / "barn-held-out.json"
    held.parent.mkdir(parents=True, exist_ok=True)
    write_held_out(held)
    if args.part in ("all", "seeds"):
        seeds_part(out, held, [int(x) for x in args.seeds.split(",")])
        if args.part == "seeds":
            return
    if args.part in ("all", "memory"):
        memory_part(out, held)
        if args.part == "memory":
            return
    if args.part in ("all", "unicycle"):
        uni: list[tuple[str, float, Path]] = []
        for scenes, label in ((str(held), "held-out"), ("barn", "all 200")):
            for shipped, diameters in (("default", (0.4, 0.5)), ("default-lidar", (0.4,))):
                for diameter in diameters if label == "held-out" else (0.4,):
                    tag = f"{label.replace(' ', '-')}-{shipped}-d{round(100 * diameter):03d}"
                    d = out / f"barn-unicycle-{tag}"
                    vopf("validate", "--scenes", scenes, "--table", shipped, "--kinematics",
                         "unicycle", "--sensor", "lidar", "--robot-diameter", str(diameter),
                         "--margin", "0.1", *NOISE, "--out", str(d), "--force")  # fmt: skip
                    name = "default-unicycle" if shipped == "default" else shipped
                    uni.append((f"{label}, {name}", diameter, d))
        print(safe_table(uni).replace("| sensor |", "| worlds, table |", 1))
        if args.part == "unicycle":
            return
    safe: list[tuple[str, float, Path]] = []
    for sensor in ("lidar", "disc") if args.part in ("all", "margin") else ():
        for diameter in DIAMETERS:
            d = out / f"barn-held-out-{sensor}-d{round(100 * diameter):03d}-margin-noise"
            vopf("validate", "--scenes", str(held), "--table", "default", "--sensor", sensor,
                 "--robot-diameter", str(diameter), "--margin", str(margin_of(diameter)),
                 *NOISE, "--out", str(d), "--force")  # fmt: skip
            safe.append((sensor, diameter, d))
    if args.part == "margin":
        print(safe_table(safe))
        return
    runs: list[tuple[str, Path]] = []
    for sensor in ("disc", "lidar"):
        for escape in ("--escape", "--no-escape"):
            d = out / f"barn-{sensor}{'' if escape == '--escape' else '-no-escape'}"
            vopf("validate", "--scenes", "barn", "--table", "default", "--sensor", sensor,
                 escape, "--robot-diameter", str(args.diameter), "--margin", "0",
                 "--out", str(d), "--force")  # fmt: skip
            state = "on" if escape == "--escape" else "off"
            runs.append((f"BARN 200, {sensor}, escape {state}", d))
    d = out / "barn-held-out-disc"
    vopf("validate", "--scenes", str(held), "--table", "default", "--sensor", "disc",
         "--robot-diameter", str(args.diameter), "--margin", "0", "--out", str(d),
         "--force")  # fmt: skip
    runs.append(("BARN held-out 60, disc", d))
    seeds = [int(s) for s in args.seeds.split(",")]
    families: dict[tuple[str, str, int], Path] = {}
    for kind in FAMILIES:
        for seed in seeds:
            scenes = out / "scenes" / f"{kind}-s{seed}.json"
            vopf("scenes", "generate", kind, "--n", str(args.n), "--seed", str(seed),
                 "--out", str(scenes), "--force")  # fmt: skip
            for sensor in ("disc", "lidar"):
                d = out / f"{kind}-s{seed}-{sensor}"
                vopf("validate", "--scenes", str(scenes), "--table", "default", "--sensor",
                     sensor, "--robot-diameter", str(args.diameter), "--margin", "0",
                     "--out", str(d), "--force")  # fmt: skip
                families[(kind, sensor, seed)] = d
    rows = []
    for label, d in runs:
        doc = json.loads((d / "metrics.json").read_text())
        for name, m in doc["planners"].items():
            if label.endswith("escape off") and name != "primary":
                continue  # the baselines run without the escape: as in the escape-on run
            rows.append((label, name, m))
    print(table(rows))
    print()
    print(family_table(families, seeds, args.n))
    if safe:
        print()
        print(safe_table(safe))


if __name__ == "__main__":
    main()
