"""Figures for docs/validation.md: a unicycle's path through BARN worlds at speed,
coloured by speed, and the BARN navigation metric per held-out world.

The shipped `default-unicycle` entry for a 0.4 m robot (2 m/s, 3 rad/s, 2 m/s^2,
6 rad/s^2, 0.1 s), lidar sensing (360 beams, 12 m) with range noise sigma 0.02 m,
2 % dropout and pose noise sigma 0.01 m, margin 0.10 m: the same runs as
`vopf validate --scenes <held-out> --table default --kinematics unicycle --sensor lidar
--robot-diameter 0.4 --range-noise 0.02 --dropout 0.02 --pose-noise 0.01 --seed 1`.

Left (unicycle-paths.png): three held-out worlds, the path coloured by speed [m/s],
the obstacles grown by nothing (true size). Right (unicycle-nav.png): the metric of
each of the 60 held-out worlds, sorted, with the mean; a failure, and a run of
100 s or more (the challenge's limit), scores 0.

Run: python docs/scripts/figure_unicycle.py [--out docs/figures]
"""

from __future__ import annotations

import argparse
import dataclasses
import math
from pathlib import Path

import numpy as np

from vopf_runtime import Unicycle, shipped_table
from vopf_runtime.escape import Escape
from vopf_runtime.noise import Noise, scene_seed
from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import Sensor
from vopf_study import load_barn, simulate
from vopf_study.figures.png import pyplot, save_png
from vopf_study.validation.validate import Planner, nav_metrics, successes, validate

SHOWN = ("barn-079", "barn-052", "barn-153")  # held-out worlds: metric 0.5, 0.44, 0.15


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/figures"))
    args = parser.parse_args()
    held = [s for i, s in enumerate(load_barn()) if i % 10 >= 7]
    entry = shipped_table("default-unicycle").robot(0.4)
    levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
    escape = Escape.from_spec(entry.escape)
    kin = entry.kinematics or Unicycle()
    sensor = Sensor.lidar(beams=360, resolution=math.radians(1.0), range=12.0)
    noise = Noise(range_sigma=0.02, dropout=0.02, pose_sigma=0.01, seed=1)
    policy = StepPolicy.constant(kin.v_max * kin.dt)
    plt = pyplot()

    fig, axes = plt.subplots(1, len(SHOWN), figsize=(4 * len(SHOWN), 6.2))
    names = [s.name for s in held]
    for ax, name in zip(axes, SHOWN, strict=True):
        j = names.index(name)
        s = held[j]
        r = simulate(s.start, s.goal, s.obstacle_array(), 0.5, 1.0, policy.fastest,
                     robot_radius=0.2, sensor=sensor, escape=escape, index=True,
                     levels=levels, policy=policy, max_steps=4000, keep=entry.keep,
                     noise=dataclasses.replace(noise, seed=scene_seed(noise.seed, j)),
                     kinematics=kin)  # fmt: skip
        speed = np.hypot(*np.diff(r.path, axis=0).T) / kin.dt
        for x, y, rad in s.obstacles:
            ax.add_patch(plt.Circle((x, y), rad, color="0.2"))
        pts = ax.scatter(*r.path[1:].T, c=speed, s=4, cmap="viridis", vmin=0.0, vmax=kin.v_max)
        ax.plot(*s.goal, "r*", ms=12)
        t = r.n_moves * kin.dt
        ax.set_title(f"{name}: {r.status} in {t:.1f} s\nmean {r.length / t:.2f} m/s, "
                     f"least clearance {r.clearance.min() - 0.2:.3f} m", fontsize=8)  # fmt: skip
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
    axes[0].set_ylabel("y [m]")
    fig.colorbar(pts, ax=axes, label="speed [m/s]", shrink=0.8)
    save_png(fig, args.out / "unicycle-paths.png", dpi=90)

    planner = Planner("primary", levels, escape=escape, keep=entry.keep)
    v = validate(held, planner, robot_diameter=0.4, sensor=sensor, policy=policy,
                 max_steps=4000, margin=0.10, control_period=kin.dt, noise=noise,
                 kinematics=kin)  # fmt: skip
    run = v.run("primary")
    nav = np.nan_to_num(nav_metrics(v, run))
    ok = successes(v, run)
    order = np.argsort(nav)
    fig, ax = plt.subplots(figsize=(8, 3.2))
    ax.bar(range(len(nav)), nav[order], color=np.where(ok[order], "tab:blue", "tab:red"))
    ax.axhline(nav.mean(), color="k", lw=1, label=f"mean {nav.mean():.3f}")
    ax.axhline(0.5, color="0.6", lw=0.8, ls="--", label="the metric's ceiling, 0.5")
    ax.set_xlabel("held-out BARN world (sorted)")
    ax.set_ylabel("navigation metric")
    ax.set_title(f"0.4 m unicycle, lidar with noise: {ok.mean():.1%} success "
                 f"(red: failed or unsafe, 0)", fontsize=9)  # fmt: skip
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    save_png(fig, args.out / "unicycle-nav.png", dpi=90)
    print(f"success {ok.mean():.3f}, mean nav metric {nav.mean():.3f}")


if __name__ == "__main__":
    main()
