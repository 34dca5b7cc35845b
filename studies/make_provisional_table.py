"""Make the provisional default table shipped as vopf_runtime/data/default-table.json.

PROVISIONAL: an exhaustive (lambda, eta) grid on the paper's figure 2 test case,
one grid per robot diameter and step level, until the NSGA-II table study
(issue 3) replaces it. For each robot diameter D in 0.3, 0.4, ..., 0.8 m
(radius R = D/2, safety margin = R) and each of ten step sizes 0.1 R, 0.2 R,
..., 1.0 R, every (lambda, eta) of the grid below is rolled out with
``vopf_study.sweeps.sweep`` under the section 3.2 objectives (w = 20, eq. 7,
d over the positions within rho0); the non-dominated candidates that reach the
goal form the step level's Pareto set and ``min-F`` (eq. 8, w1 = w2 = 1) picks
the chosen point. Rerun with::

    python studies/make_provisional_table.py            # writes the package's table
    python studies/make_provisional_table.py --out T.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
import time
from pathlib import Path

import numpy as np

from vopf_study.export import export_table, write_table
from vopf_study.objectives import SEC_3_2
from vopf_study.scenes import paper_figure2
from vopf_study.sweeps import sweep

REPO = Path(__file__).resolve().parents[1]
DEFAULT_OUT = REPO / "vopf_runtime" / "data" / "default-table.json"

CONFIG = {
    "study": "provisional-grid",
    "scene": "paper-figure-2 (robot (0.5, 1), point obstacle (1.5, 1.1), goal (2, 1))",
    "robot_diameters": [0.3, 0.4, 0.5, 0.6, 0.7, 0.8],
    "step_factors": [0.1, 0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0],  # x radius
    "margin_factor": 1.0,  # x radius
    "lambda_grid": [round(0.02 * k, 10) for k in range(1, 51)],  # 0.02 ... 1.0
    "eta_grid": [round(0.25 * k, 10) for k in range(1, 25)],  # 0.25 ... 6.0
    "objectives": "section 3.2: w = 20, S = 2, eq. 7, d window 'influence'",
    "rho0": 2.0,
    "zeta": 1.0,
    "max_steps": 2000,
    "policy": "min-F",
}

DESCRIPTION = (
    "PROVISIONAL default table, to be replaced by the NSGA-II table study. Made by "
    "studies/make_provisional_table.py: an exhaustive grid of lambda 0.02..1.0 by 0.02 x "
    "eta 0.25..6.0 by 0.25 rolled out with vopf_study.sweeps.sweep on the paper's figure 2 "
    "test case (robot (0.5, 1), point obstacle (1.5, 1.1), goal (2, 1) m), per robot diameter "
    "0.3..0.8 m by 0.1 (margin = radius) and step size 0.1 R..1.0 R; objectives of section "
    "3.2 (w = 20, eq. 7); Pareto set = the non-dominated candidates that reach the goal; "
    "chosen by min-F (eq. 8, w1 = w2 = 1). Trained on one scene: not validated elsewhere."
)


def config_sha256(config: dict[str, object]) -> str:
    text = json.dumps(config, sort_keys=True, separators=(",", ":"), allow_nan=False)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def pareto_sets(config: dict[str, object]) -> list[dict[str, object]]:
    scene = paper_figure2()
    lam_axis = np.array(config["lambda_grid"], dtype=np.float64)
    eta_axis = np.array(config["eta_grid"], dtype=np.float64)
    lam, eta = (a.ravel() for a in np.meshgrid(lam_axis, eta_axis, indexing="ij"))
    robots = []
    for diameter in config["robot_diameters"]:  # type: ignore[attr-defined]
        radius = diameter / 2.0
        steps = []
        for factor in config["step_factors"]:  # type: ignore[attr-defined]
            step = round(factor * radius, 10)
            res = sweep(
                scene, lam, eta, step=step, robot_radius=radius,
                margin=config["margin_factor"] * radius, spec=SEC_3_2,  # type: ignore[operator]
                rho0=config["rho0"], max_steps=config["max_steps"],  # type: ignore[arg-type]
            )  # fmt: skip
            ok = np.flatnonzero(res.reached)
            points = [
                {
                    "lambda": float(res.lam[i]),
                    "eta": float(res.eta[i]),
                    "d": float(res.d[i]),
                    "alphapath": float(res.alphapath[i]),
                }
                for i in ok
            ]
            print(
                f"  D {diameter:.1f} m  step {step:.3f} m: {ok.size}/{lam.size} reach the goal",
                file=sys.stderr,
            )
            steps.append({"step_size": step, "pareto": points})
        robots.append({"robot_diameter": diameter, "safety_margin": radius, "steps": steps})
    return robots


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="table file to write")
    parser.add_argument("--created", help="ISO 8601 time to record (default: now, UTC)")
    args = parser.parse_args(argv)
    t0 = time.perf_counter()
    sets = pareto_sets(CONFIG)
    generator = {"config_sha256": config_sha256(CONFIG), "seed": None, "description": DESCRIPTION}
    table = export_table(sets, "min-F", generator, created=args.created)
    write_table(args.out, table)
    print(
        f"wrote {args.out} ({table['content_sha256'][:12]}) in {time.perf_counter() - t0:.1f} s",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main())
