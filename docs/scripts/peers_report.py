"""The table of docs/peers.md: every planner, ours and its peers, on the same worlds.

For each top speed (--speeds, 0.5 and 2 m/s) and each set of worlds (the 60
held-out BARN worlds, and --n seeded scenes of each procedural family, in one
file), it runs

* `vopf validate --kinematics unicycle --baselines classical,dwa` (the kernel:
  ours with the shipped `default-unicycle` table, the field without the virtual
  obstacle, and the DWA with its shipped, NSGA-II-tuned gains), and
* `vopf irsim --scenes ... --baselines rvo,sfm,dash,dwa` (ir-sim: ours as the
  `vopf` behaviour, ir-sim's own rvo, sfm and dash, and the DWA as a behaviour),

all for the 0.4 m differential-drive robot (2 m/s top speed unless slower,
3 rad/s, 2 m/s^2, 6 rad/s^2, 0.1 s), margin 0.10 m, lidar range noise sigma
0.02 m (the kernel also: 2 % dropout and pose noise sigma 0.01 m; ir-sim's
lidar has range noise alone; rvo, sfm and dash read ir-sim's true obstacles),
100 s per world. It prints the markdown table (success = reached with the
margin kept all the way; the navigation metric is BARN's) and draws
docs/figures/peers-failures.png: where each peer fails and ours does not.
Each run's directory is kept under --out.

Run: python docs/scripts/peers_report.py [--out runs/peers] [--n 4] [--speeds 0.5,2]
"""

from __future__ import annotations

import argparse
import csv
import math
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
FAMILIES = ("disc-field", "u-trap", "narrow-gap", "gnron", "corridor")
DIAMETER = 0.4  # [m]
NOISE = ("--range-noise", "0.02", "--dropout", "0.02", "--pose-noise", "0.01")
KERNEL = {"primary": "vopf", "classical": "classical APF", "dwa": "DWA"}
IRSIM = {"irsim": "vopf", "dwa": "DWA", "rvo": "rvo", "sfm": "sfm", "dash": "dash"}
TIMEOUTS = ("max_steps", "stuck", "timeout", "stalled")
HELD = "BARN held-out"


def vopf(*args: str) -> None:
    cmd = [sys.executable, "-m", "vopf_study.cli.main", "--quiet", *args]
    print("$ vopf " + " ".join(args), file=sys.stderr, flush=True)
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def scene_files(out: Path, n: int, first: int | None = None) -> dict[str, Path]:
    """The held-out BARN worlds and the procedural families (n of each), as scene files."""
    from vopf_study.scenes.bundled import load_barn
    from vopf_study.scenes.format import load_scenes, save_scenes

    folder = out / "scenes"
    folder.mkdir(parents=True, exist_ok=True)
    held = folder / "barn-held-out.json"
    save_scenes(held, [s for i, s in enumerate(load_barn()) if i % 10 >= 7][:first],
                source="BARN worlds held out of the training studies",
                note="index % 10 >= 7 of barn-200.json")  # fmt: skip
    scenes = []
    for kind in FAMILIES:
        path = folder / f"{kind}.json"
        vopf("scenes", "generate", kind, "--n", str(n), "--seed", "1", "--out", str(path),
             "--force", "--robot-diameter", str(DIAMETER))  # fmt: skip
        scenes += load_scenes(path)
    families = folder / "families.json"
    save_scenes(families, scenes, source=f"{n} seeded scenes (seed 1) of each of {FAMILIES}")
    return {HELD: held, f"families ({len(scenes)})": families}


def rows_of(path: Path) -> list[dict[str, str]]:
    with open(path, newline="", encoding="utf-8") as f:
        return list(csv.DictReader(f))


def outcomes(run: Path, kind: str) -> dict[str, list[tuple[str, str, float, float]]]:
    """Per planner label: (scene, status, nav metric, least clearance [m]) of each world."""
    out: dict[str, list[tuple[str, str, float, float]]] = {}

    def num(x: str) -> float:
        return float(x) if x not in ("", None) else math.nan

    for row in rows_of(run / "scenes.csv"):
        if kind == "kernel":
            name = KERNEL[row["planner"]]
            out.setdefault(f"{name} (kernel)", []).append(
                (row["scene"], row["status"], num(row["nav_metric"]), num(row["min_clearance_m"]))
            )
            continue
        for key, name in IRSIM.items():
            out.setdefault(f"{name} (ir-sim)", []).append(
                (row["scene"], row[f"{key}_status"], num(row[f"{key}_nav_metric"]),
                 num(row[f"{key}_min_clearance_m"]))
            )  # fmt: skip
    return out


def line(worlds: str, speed: float, label: str, runs: list[tuple[str, str, float, float]]) -> str:
    n = len(runs)

    def pct(names: tuple[str, ...]) -> str:
        return f"{100 * sum(r[1] in names for r in runs) / n:.1f} %"

    nav = [r[2] for r in runs if math.isfinite(r[2])]
    clear = sorted(r[3] for r in runs if r[1] == "reached" and math.isfinite(r[3]))
    least = f"{clear[0]:.3f}" if clear else "-"
    return (f"| {worlds} | {speed:g} | {label} | {pct(('reached',))} | {pct(('unsafe',))} | "
            f"{pct(('collision',))} | {pct(TIMEOUTS)} | {least} | "
            f"{sum(nav) / len(nav) if nav else 0.0:.3f} |")  # fmt: skip


def failures_figure(held: Path, run_kernel: Path, run_irsim: Path, path: Path) -> None:
    """Where each peer fails and ours does not (2 m/s, held-out BARN): one world each,
    our path (kernel) beside the peer's (the DWA: kernel; the others: ir-sim)."""
    import matplotlib

    matplotlib.use("Agg")
    from matplotlib.figure import Figure
    from matplotlib.patches import Circle

    import vopf_runtime
    from vopf_runtime.dwa import shipped_dwa_table
    from vopf_runtime.integrations import irsim as ir
    from vopf_runtime.kinematics import Unicycle
    from vopf_runtime.noise import Noise, scene_seed
    from vopf_runtime.policy import StepPolicy
    from vopf_runtime.sensing import Sensor
    from vopf_study.scenes.format import load_scenes
    from vopf_study.simulators import irsim_dwa  # noqa: F401  (registers ir-sim's `dwa`)
    from vopf_study.validation.irsim_baselines import BASELINES
    from vopf_study.validation.irsim_pool import IrsimSettings
    from vopf_study.validation.validate import Validation, dwa_planner, entry_planner, paths_for

    scenes = load_scenes(held)
    index = {s.name: j for j, s in enumerate(scenes)}
    kernel = outcomes(run_kernel, "kernel")
    irsim = outcomes(run_irsim, "irsim")
    ours = {r[0]: r[1] for r in kernel["vopf (kernel)"]}
    picks = []
    for label, runs in (("DWA (kernel)", kernel["DWA (kernel)"]), *((f"{n} (ir-sim)",
                        irsim[f"{n} (ir-sim)"]) for n in ("rvo", "sfm", "dash"))):  # fmt: skip
        failed = [r for r in runs if r[1] != "reached" and ours.get(r[0]) == "reached"]
        if failed:
            picks.append((label, failed[0][0], failed[0][1]))
    if not picks:
        return
    unicycle = Unicycle()
    sensor = Sensor.lidar()
    table = vopf_runtime.shipped_table("default-unicycle")
    primary = entry_planner(table.robot(DIAMETER), "default-unicycle")
    dwa = dwa_planner(shipped_dwa_table().entry(DIAMETER, unicycle.v_max), "shipped", primary)
    picked = [index[p[1]] for p in picks]
    v = Validation([scenes[j] for j in range(len(scenes))], [], DIAMETER, sensor,
                   StepPolicy.constant(unicycle.v_max * unicycle.dt), 1000, margin=0.10,
                   noise=Noise(0.02, 0.02, 0.01, 0), kinematics=unicycle)  # fmt: skip

    class Run:  # paths_for reads .planner
        def __init__(self, planner):  # type: ignore[no-untyped-def]
            self.planner = planner

    ours_paths = paths_for(v, Run(primary), picked)
    dwa_paths = paths_for(v, Run(dwa), picked)
    fig = Figure(figsize=(4.0 * len(picks), 4.4), layout="constrained")
    for k, ((label, name, status), j) in enumerate(zip(picks, picked, strict=True)):
        s = scenes[j]
        ax = fig.add_subplot(1, len(picks), k + 1)
        for x, y, r in s.obstacles:
            ax.add_patch(Circle((x, y), r, color="0.6"))
        ax.plot(*ours_paths[k].path.T, color="tab:blue", lw=1.2, label="vopf (kernel)")
        if label.startswith("DWA"):
            peer = dwa_paths[k].path
        else:
            b = BASELINES[label.split()[0]]
            settings = IrsimSettings(DIAMETER, unicycle=unicycle, range_noise=0.02)
            opts = b.options(settings)
            r = ir.run_scene(s.start, s.goal, s.obstacles, robot_diameter=DIAMETER,
                             unicycle=unicycle, seed=scene_seed(0, j), max_steps=1000,
                             range_noise=0.02,
                             behavior=opts, behavior_name=b.behavior, name=s.name)  # fmt: skip
            peer = r.path
        ax.plot(*peer.T, color="tab:red", lw=1.2, label=f"{label}: {status}")
        ax.plot(*s.start, "ko", ms=4)
        ax.plot(*s.goal, "k*", ms=8)
        ax.set_aspect("equal")
        ax.set_title(f"{name}", fontsize=9)
        ax.legend(fontsize=7, loc="lower left")
    fig.suptitle("Where each peer fails and vopf does not (held-out BARN, 2 m/s, 0.4 m robot)",
                 fontsize=10)  # fmt: skip
    fig.savefig(path, dpi=110)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=REPO / "runs" / "peers")
    parser.add_argument("--n", type=int, default=4, help="scenes per procedural family (4)")
    parser.add_argument("--speeds", default="0.5,2", help="top speeds [m/s] (0.5,2)")
    parser.add_argument("--first", type=int, default=None,
                        help="the first K held-out worlds only (a check; all 60)")  # fmt: skip
    parser.add_argument("--figure", type=Path, default=REPO / "docs" / "figures" /
                        "peers-failures.png")  # fmt: skip
    args = parser.parse_args()
    t0 = time.perf_counter()
    out = args.out
    out.mkdir(parents=True, exist_ok=True)
    files = scene_files(out, args.n, args.first)
    lines = [
        "| worlds | speed [m/s] | planner | success | unsafe | collision | timeout / stuck | "
        "least clearance [m] | nav metric |",
        "|---|---:|---|---:|---:|---:|---:|---:|---:|",
    ]
    made: dict[tuple[str, float], tuple[Path, Path]] = {}
    for worlds, scenes in files.items():
        for speed in (float(x) for x in args.speeds.split(",")):
            tag = f"{scenes.stem}-v{speed:g}"
            k, i = out / f"kernel-{tag}", out / f"irsim-{tag}"
            vopf("validate", "--scenes", str(scenes), "--table", "default", "--kinematics",
                 "unicycle", "--max-speed", f"{speed:g}", "--sensor", "lidar",
                 "--robot-diameter", str(DIAMETER), "--margin", "0.1", *NOISE,
                 "--baselines", "classical,dwa", "--max-steps", "1000", "--no-widest",
                 "--out", str(k), "--force")  # fmt: skip
            vopf("irsim", "--scenes", str(scenes), "--robot-diameter", str(DIAMETER),
                 "--kinematics", "unicycle", "--max-speed", f"{speed:g}", "--range-noise",
                 "0.02", "--margin", "0.1", "--baselines", "rvo,sfm,dash,dwa",
                 "--max-steps", "1000", "--out", str(i), "--force")  # fmt: skip
            made[(worlds, speed)] = (k, i)
            for kind, run in (("kernel", k), ("irsim", i)):
                for label, runs in outcomes(run, kind).items():
                    lines.append(line(worlds, speed, label, runs))
    print("\n".join(lines))
    held = files[HELD]
    top = max(float(x) for x in args.speeds.split(","))
    k, i = made[(HELD, top)]
    failures_figure(held, k, i, args.figure)
    print(f"\n{time.perf_counter() - t0:.0f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
