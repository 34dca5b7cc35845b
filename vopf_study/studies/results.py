"""Study results as JSON data and CSV text (what a run directory stores).

``results.json`` of a sweep study holds ``cases`` (one entry per robot, with
the keys of reproduction.json's ``sec_3_2`` / ``sec_3_3`` entries) and
``sensitivity``; of a Pareto study, ``robots`` (the keys of ``sec_3_4``). All
numbers are finite or ``null``; nothing is NaN.
"""

from __future__ import annotations

import csv
import io
import math
from typing import Any

from vopf_runtime.dwa import GAIN_NAMES, DwaEntry, DwaTable
from vopf_runtime.noise import Noise
from vopf_runtime.table import memory_to_json, noise_to_json
from vopf_study.optimize.algorithms import LevelFront, ParetoRun
from vopf_study.optimize.grid import LevelScore
from vopf_study.studies.compute import (
    CaseResult,
    DwaStudyResult,
    ParetoStudyResult,
    RobotResult,
    SweepStudyResult,
    VariantResult,
    escape_of,
)
from vopf_study.studies.config import Robot, Study
from vopf_study.studies.formats import PARETO_FORMAT


def _f(x: Any) -> float | None:
    """A finite float, or None."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def _clean(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_clean(v) for v in obj]
    if isinstance(obj, float):
        return _f(obj)
    return obj


def _case_json(cr: CaseResult | VariantResult, case: Any) -> dict[str, Any]:
    alone = cr.lambda_only.optimum(with_eta=False)
    out: dict[str, Any] = {
        "label": case.label,
        "robot_diameter": case.robot_diameter,
        "step_size": case.step_size,
        "safety_margin": case.safety_margin,
        "eta": case.eta,
        "lambda_opt": alone["lambda_opt"],
        "F_opt": alone["F_opt"],
        "min_safe": alone["min_safe"],
        "d": alone["d"],
        "alphapath": alone["alphapath"],
        "at_edge": alone["at_edge"],
        "reached": int(cr.lambda_only.reached.sum()),
        "candidates": int(cr.lambda_only.lam.size),
        "lambda_only": {
            k: alone[k] for k in ("lambda_opt", "F_opt", "min_safe", "d", "alphapath", "at_edge")
        },
    }
    if cr.lambda_eta is not None:
        out["lambda_eta"] = cr.lambda_eta.optimum(with_eta=True)
        out["lambda_eta"]["reached"] = int(cr.lambda_eta.reached.sum())
        out["lambda_eta"]["candidates"] = int(cr.lambda_eta.lam.size)
    return out


def sweep_json(res: SweepStudyResult) -> dict[str, Any]:
    cases = []
    for cr in res.cases:
        entry = _case_json(cr, cr.case)
        entry["paper"] = {
            "lambda_opt": cr.case.paper_lambda,
            "lambda_eta": list(cr.case.paper_lambda_eta) if cr.case.paper_lambda_eta else None,
        }
        entry["figures"] = list(cr.case.figures)
        cases.append(entry)
    by_label = {c.label: c for c in res.study.cases}
    variants = []
    for vr in res.variants:
        v = vr.variant
        case = by_label[v.case]
        entry = _case_json(vr, case)
        entry.update(
            label=v.label,
            case=v.case,
            choice=v.choice,
            changes={
                k: getattr(v, k)
                for k in ("offset", "goal", "window", "eta", "safety_margin")
                if getattr(v, k) is not None
            },
        )
        entry["eta"] = case.eta if v.eta is None else v.eta
        entry["safety_margin"] = case.safety_margin if v.safety_margin is None else v.safety_margin
        variants.append(entry)
    return _clean(
        {
            "study": res.study.name,
            "section": res.study.study.section,
            "kind": "sweep",
            "cases": cases,
            "sensitivity": variants,
        }
    )


def front_points(front: LevelFront) -> list[dict[str, float | None]]:
    return [
        {
            "lambda": _f(front.lam[i]),
            "eta": _f(front.eta[i]),
            "d": _f(front.d[i]),
            "alphapath": _f(front.alphapath[i]),
            "min_safe": _f(front.min_safe[i]),
        }
        for i in range(len(front))
    ]


def _scores(run: ParetoRun, scores: list[LevelScore] | None, *, points: bool) -> dict[str, Any]:
    fronts = []
    for k, f in enumerate(run.fronts):
        s = scores[k] if scores is not None else None
        entry: dict[str, Any] = {
            "step_size": f.step_size,
            "hypervolume_ratio_to_grid": s.ratio if s is not None else None,
            "hypervolume": s.hypervolume if s is not None else None,
            "grid_hypervolume": s.grid_hypervolume if s is not None else None,
            "n_points": len(f),
        }
        if points:
            entry["points"] = front_points(f)
        fronts.append(entry)
    return {
        "method": run.method,
        "evaluations": run.evaluations,
        "generations": run.generations,
        "seconds": run.seconds,
        "fronts": fronts,
    }


def robot_json(rr: RobotResult) -> dict[str, Any]:
    a1 = _scores(rr.algorithm1, rr.algorithm1_scores, points=True)
    out: dict[str, Any] = {
        "label": rr.robot.label,
        "robot_diameter": rr.robot.robot_diameter,
        "robot_radius": rr.robot.robot_radius,
        "safety_margin": rr.robot.safety_margin,
        "seed": rr.seed,
        "evaluations": rr.algorithm1.evaluations,
        "grid_evaluations": rr.grid.evaluations if rr.grid is not None else None,
        "fronts": a1["fronts"],
        "algorithm_1": {k: a1[k] for k in ("method", "evaluations", "generations", "seconds")},
        "per_level": (
            _scores(rr.per_level, rr.per_level_scores, points=False)
            if rr.per_level is not None
            else None
        ),
        "grid": (
            {
                "evaluations": rr.grid.evaluations,
                "seconds": rr.grid.seconds,
                "front_sizes": [len(f) for f in rr.grid.fronts],
                "fronts": [
                    {"step_size": f.step_size, "points": front_points(f)} for f in rr.grid.fronts
                ],
            }
            if rr.grid is not None
            else None
        ),
    }
    return out


def pareto_json(res: ParetoStudyResult) -> dict[str, Any]:
    f8 = None
    if res.figure_8 is not None:
        s = res.figure_8.sweep
        f8 = {
            "robot": res.figure_8.robot.label,
            "step_size": res.figure_8.step,
            "points": [
                {
                    "lambda": _f(s.lam[i]),
                    "eta": _f(s.eta[i]),
                    "d": _f(s.d[i]),
                    "alphapath": _f(s.alphapath[i]),
                    "reached": bool(s.reached[i]),
                }
                for i in range(s.lam.size)
            ],
        }
    return _clean(
        {
            "study": res.study.name,
            "section": res.study.study.section,
            "kind": "pareto",
            "robots": [robot_json(rr) for rr in res.robots],
            "lambda_bounds": list(res.study.pareto.lambda_bounds),
            "eta_bounds": list(res.study.pareto.eta_bounds),
            "figure_8": f8,
        }
    )


def deployed_fields(study: Study, robot: Robot) -> dict[str, Any]:
    """What a robot's table entry carries besides its steps: the escape its rollouts ran
    with, the margin it was trained to keep, the clearance kept, the noise trained under,
    the robot model (a unicycle's limits), the disc memory."""
    out: dict[str, Any] = {}
    escape = escape_of(study)
    if escape is not None:
        out["escape"] = escape.to_spec().to_json()
    if robot.margin or robot.keep:
        out["margin"] = robot.margin
        out["keep"] = robot.keep
    r = study.rollout
    if r.noisy:
        out["noise"] = noise_to_json(Noise(r.range_noise, r.dropout, r.pose_noise, r.noise_seed))
    if r.kinematics is not None:
        out["kinematics"] = r.kinematics.to_json()
    if r.memory is not None:
        out["memory"] = memory_to_json(r.memory)
    return out


def pareto_sets_json(res: ParetoStudyResult) -> dict[str, Any]:
    """``pareto.json``: Algorithm 1's Pareto set per robot and step size (for export)."""
    return _clean(
        {
            "format": PARETO_FORMAT,
            "study": res.study.name,
            "objectives": ["d", "alphapath"],
            "robots": [
                {
                    "label": rr.robot.label,
                    "robot_diameter": rr.robot.robot_diameter,
                    "safety_margin": rr.robot.safety_margin,
                    **deployed_fields(res.study, rr.robot),
                    "steps": [
                        {"step_size": f.step_size, "points": front_points(f)}
                        for f in rr.algorithm1.fronts
                    ],
                }
                for rr in res.robots
            ],
        }
    )


FRONT_COLUMNS = ("step_size", "lambda", "eta", "d", "alphapath", "F", "min_safe")


def fronts_csv(run: ParetoRun) -> str:
    """One row per front point: step_size, lambda, eta, d, alphapath, F (eq 8), min_safe."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(FRONT_COLUMNS)
    for f in run.fronts:
        for i in range(len(f)):
            w.writerow(
                [
                    repr(float(x))
                    for x in (
                        f.step_size,
                        f.lam[i],
                        f.eta[i],
                        f.d[i],
                        f.alphapath[i],
                        f.d[i] + f.alphapath[i],
                        f.min_safe[i],
                    )
                ]
            )
    return buf.getvalue()


def sweep_csv(cr: CaseResult | VariantResult, *, which: str) -> str:
    s = cr.lambda_only if which == "lambda" else cr.lambda_eta
    assert s is not None
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(("lambda", "eta", "step_size", "d", "alphapath", "F", "min_safe", "reached"))
    for i in range(s.lam.size):
        F = repr(float(s.F[i])) if math.isfinite(s.F[i]) else ""
        w.writerow(
            [
                repr(float(s.lam[i])),
                repr(float(s.eta[i])),
                repr(s.step),
                repr(float(s.d[i])),
                repr(float(s.alphapath[i])),
                F,
                repr(float(s.min_safe[i])),
                int(bool(s.reached[i])),
            ]
        )
    return buf.getvalue()


def dwa_json(res: DwaStudyResult) -> dict[str, Any]:
    """``results.json`` of a dwa study: each robot's final population, front and choice."""
    return _clean(
        {
            "study": res.study.name,
            "kind": "dwa",
            "bounds": {
                name: list(b) for name, b in zip(GAIN_NAMES, res.study.dwa.bounds, strict=True)
            },
            "robots": [
                {
                    "label": rr.robot.label,
                    "robot_diameter": rr.robot.robot_diameter,
                    "safety_margin": rr.robot.safety_margin,
                    "seed": rr.seed,
                    **deployed_fields(res.study, rr.robot),
                    **rr.run.to_json(),
                }
                for rr in res.robots
            ],
        }
    )


def dwa_table(res: DwaStudyResult, seed: int, *, created: str) -> DwaTable:
    """``dwa-table.json``: each robot's chosen gains (:class:`vopf_runtime.dwa.DwaTable`)."""
    study = res.study
    kin = study.rollout.kinematics
    assert kin is not None  # a dwa study drives a unicycle (checked when parsed)
    entries = tuple(
        DwaEntry(
            rr.robot.robot_diameter,
            rr.robot.max_speed or kin.v_max,
            rr.robot.margin,
            rr.robot.keep,
            study.rollout.sensor,
            rr.run.chosen,
        )
        for rr in res.robots
    )
    source = {
        "study": study.name,
        "config_sha256": study.sha256(),
        "seed": seed,
        "created": created,
        "policy": study.table.policy or "min-F",
        "kinematics": kin.to_json(),
        "description": f"dwa study {study.name!r}: `vopf run` of its study file",
    }
    return DwaTable(entries, source)
