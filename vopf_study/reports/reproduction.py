"""``reproduction.json`` and ``REPORT.md`` from the three paper runs.

Works on the runs' ``results.json`` data alone (no arrays), so the report can
be rebuilt from run directories. The keys of reproduction.json that other
programs read are listed in docs/studies.md; extra keys may be added, never
removed.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from vopf_runtime import __version__
from vopf_runtime._atomic import atomic_write_text
from vopf_study.optimize.algorithms import non_dominated
from vopf_study.runs.directory import RunInfo, environment, write_json
from vopf_study.studies.compute import scenes_of

FORMAT = "vopf-reproduction/1"
LAMBDA_TOL = 0.02  # |ours - paper| within the sweep's resolution (0.01) and one more step
ETA_TOL = 0.25  # five steps of the 0.05 eta grid
HV_GOAL = 0.98
EVAL_GOAL = 0.25


def _pick(d: dict[str, Any], keys: Sequence[str]) -> dict[str, Any]:
    return {k: d.get(k) for k in keys}


def reproduction(infos: Sequence[RunInfo], *, seconds: float) -> dict[str, Any]:
    by_section = {i.results.get("section"): i for i in infos}
    out: dict[str, Any] = {"format": FORMAT}
    r32 = by_section.get("3.2")
    out["sec_3_2"] = [
        {
            **_pick(
                c,
                (
                    "robot_diameter",
                    "step_size",
                    "safety_margin",
                    "eta",
                    "lambda_opt",
                    "F_opt",
                    "min_safe",
                ),
            ),
            "label": c["label"],
            "d": c["d"],
            "alphapath": c["alphapath"],
            "paper_lambda_opt": c["paper"]["lambda_opt"],
            "at_edge": c.get("at_edge", []),
        }
        for c in (r32.results["cases"] if r32 else [])
    ]
    r33 = by_section.get("3.3")
    out["sec_3_3"] = [
        {
            **_pick(c, ("robot_diameter", "step_size", "safety_margin")),
            "label": c["label"],
            "eta": c["eta"],
            "lambda_only": _pick(c["lambda_only"], ("lambda_opt", "F_opt", "min_safe", "at_edge")),
            "lambda_eta": _pick(
                c.get("lambda_eta") or {}, ("lambda_opt", "eta_opt", "F_opt", "min_safe", "at_edge")
            ),
            "paper": c["paper"],
        }
        for c in (r33.results["cases"] if r33 else [])
    ]
    out["sec_3_3_sensitivity"] = [
        {
            "label": v["label"],
            "choice": v["choice"],
            "case": v["case"],
            "changes": v["changes"],
            "safety_margin": v["safety_margin"],
            "eta": v["eta"],
            "lambda_only": _pick(v["lambda_only"], ("lambda_opt", "F_opt", "min_safe", "at_edge")),
            "lambda_eta": _pick(
                v.get("lambda_eta") or {}, ("lambda_opt", "eta_opt", "F_opt", "min_safe", "at_edge")
            ),
        }
        for v in (r33.results["sensitivity"] if r33 else [])
    ]
    r34 = by_section.get("3.4")
    out["sec_3_4"] = [
        {
            **_pick(r, ("robot_radius", "safety_margin", "evaluations", "grid_evaluations")),
            "label": r["label"],
            "robot_diameter": r["robot_diameter"],
            "seed": r["seed"],
            "fronts": [
                {
                    "step_size": f["step_size"],
                    "hypervolume_ratio_to_grid": f["hypervolume_ratio_to_grid"],
                    "points": [
                        _pick(p, ("lambda", "eta", "d", "alphapath", "min_safe"))
                        for p in f["points"]
                    ],
                }
                for f in r["fronts"]
            ],
            "lambda_bounds": r34.results.get("lambda_bounds"),
            "eta_bounds": r34.results.get("eta_bounds"),
            "per_level": (
                {
                    "evaluations": r["per_level"]["evaluations"],
                    "fronts": [
                        _pick(f, ("step_size", "hypervolume_ratio_to_grid", "n_points"))
                        for f in r["per_level"]["fronts"]
                    ],
                }
                if r.get("per_level")
                else None
            ),
        }
        for r in (r34.results["robots"] if r34 else [])
    ]
    f8 = r34.results.get("figure_8") if r34 else None
    if f8:
        pts = [p for p in f8["points"] if p["reached"]]
        front = []
        if pts:
            F = np.array([[p["d"], p["alphapath"]] for p in pts])
            front = [pts[i] for i in non_dominated(F)]
            front.sort(key=lambda p: p["alphapath"])
        out["sec_3_4_figure_8"] = {
            "robot": f8["robot"],
            "step_size": f8["step_size"],
            "candidates": len(f8["points"]),
            "reached": len(pts),
            "front": [_pick(p, ("lambda", "eta", "d", "alphapath")) for p in front],
        }
    env = environment()
    out["meta"] = {
        "package_version": __version__,
        "git_commit": env["git_commit"],
        "git_dirty": env["git_dirty"],
        "seconds": round(seconds, 3),
        "runs": {
            i.study.name: {
                "dir": f"runs/{i.study.name}",
                "seed": i.seed,
                "config_sha256": i.study.sha256(),
            }
            for i in infos
        },
    }
    return out


# --- REPORT.md ---------------------------------------------------------------


def _n(x: Any, fmt: str = ".3f") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "-"
    return format(x, fmt)


def _table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    lines = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return [*lines, ""]


def _bound_notes(r: dict[str, Any]) -> list[str]:
    """Step levels whose front touches a bound of the search box (the front may go on)."""
    out = []
    for key, name in (("lambda_bounds", "lambda"), ("eta_bounds", "eta")):
        bounds = r.get(key)
        if not bounds:
            continue
        for side, b in (("lower", bounds[0]), ("upper", bounds[1])):
            steps = [
                f["step_size"]
                for f in r["fronts"]
                if any(abs(p[name] - b) <= 1e-9 for p in f["points"])
            ]
            if steps:
                out.append(
                    f"The front reaches the {side} bound {name} = {b:g} at step "
                    + ", ".join(f"{x:.4g}" for x in steps)
                    + " m: there the trade-off may continue outside the searched box."
                )
    return [*out, ""] if out else []


def _span(points: Sequence[dict[str, Any]], key: str, fmt: str = ".3g") -> str:
    vals = [p[key] for p in points if p.get(key) is not None]
    if not vals:
        return "-"
    return f"{format(min(vals), fmt)} - {format(max(vals), fmt)}"


def _verdict(ours: float | None, paper: float | None, tol: float) -> str:
    if paper is None:
        return "(no number in the paper)"
    if ours is None:
        return "**not reproduced** (no rollout reached the goal)"
    return "reproduced" if abs(ours - paper) <= tol + 1e-12 else "**not reproduced**"


def _goal_note(
    case: dict[str, Any], geometry: dict[str, float], optimum: dict[str, Any] | None = None
) -> str:
    need = case["robot_diameter"] / 2 + case["safety_margin"]
    gap = geometry["goal_to_obstacle"]
    if gap < need:
        note = (
            f"goal {gap:.2f} m from the obstacle, inside radius + margin = {need:.2f} m: "
            f"min_safe = {gap - need:.3f} m at the goal whatever lambda and eta"
        )
    else:
        note = f"goal outside the margin ({gap:.2f} m >= {need:.2f} m)"
    edge = (optimum or case).get("at_edge") or []
    if edge:
        note += f"; **{' and '.join(edge)} at the edge of the searched range**"
    return note


def report_markdown(rep: dict[str, Any], *, geometry: dict[str, float]) -> str:
    L: list[str] = []
    meta = rep["meta"]
    L += ["# Reproduction of Shehata & Schlattmann, sections 3.2-3.4", ""]
    L += [
        f"Made by `vopf reproduce` (vopf {meta['package_version']}, commit "
        f"{meta['git_commit'] or 'none'}{' with local changes' if meta['git_dirty'] else ''}) "
        f"in {meta['seconds']:.1f} s. Run directories: "
        + ", ".join(f"`{v['dir']}` (seed {v['seed']})" for v in meta["runs"].values())
        + ". Figures are in `figures/`.",
        "",
    ]
    L += [
        "Test case: the paper's figure 2 (robot (0.5, 1), point obstacle (1.5, 1.1), goal "
        "(2, 1)); the goal lies "
        f"{geometry['goal_to_obstacle']:.3f} m from the obstacle. Readings of the places where "
        "the paper is silent are in docs/model.md; defaults here: d sums over the positions "
        "within rho0 = 2 m of the obstacle (`window = influence`), eta = 1 where the paper "
        "does not give it, optimum = least F (eq 8) over the rollouts that reach the goal.",
        "",
    ]

    L += ["## Paper against ours", ""]
    rows = []
    for c in rep["sec_3_2"]:
        rows.append(
            [
                "3.2",
                f"{c['robot_diameter']:g} m robot, step {c['step_size']:g} m, margin "
                f"{c['safety_margin']:g} m, eta {c['eta']:g}",
                "lambda*",
                _n(c["paper_lambda_opt"], ".2f"),
                _n(c["lambda_opt"], ".2f"),
                _verdict(c["lambda_opt"], c["paper_lambda_opt"], LAMBDA_TOL),
            ]
        )
    for c in rep["sec_3_3"]:
        paper = c["paper"]
        where = (
            f"{c['robot_diameter']:g} m robot, step {c['step_size']:g} m, margin "
            f"{c['safety_margin']:g} m"
        )
        rows.append(
            [
                "3.3",
                where + ", lambda alone (eta 1)",
                "lambda*",
                _n(paper["lambda_opt"], ".2f"),
                _n(c["lambda_only"]["lambda_opt"], ".2f"),
                _verdict(c["lambda_only"]["lambda_opt"], paper["lambda_opt"], LAMBDA_TOL),
            ]
        )
        pe = paper["lambda_eta"] or [None, None]
        le = c["lambda_eta"]
        rows.append(
            [
                "3.3",
                where + ", lambda x eta, eta in (1, 6)",
                "lambda*",
                _n(pe[0], ".2f"),
                _n(le.get("lambda_opt"), ".2f"),
                _verdict(le.get("lambda_opt"), pe[0], LAMBDA_TOL),
            ]
        )
        rows.append(
            [
                "3.3",
                where + ", lambda x eta, eta in (1, 6)",
                "eta*",
                _n(pe[1], ".2f"),
                _n(le.get("eta_opt"), ".2f"),
                _verdict(le.get("eta_opt"), pe[1], ETA_TOL),
            ]
        )
    for r in rep["sec_3_4"]:
        sizes = [len(f["points"]) for f in r["fronts"]]
        rows.append(
            [
                "3.4",
                f"radius {r['robot_radius']:g} m, margin {r['safety_margin']:g} m",
                "front shape",
                "a Pareto front at each step size (figures 8, 9)",
                f"{sum(1 for s in sizes if s > 1)}/{len(sizes)} step levels with a front "
                f"of 2+ points ({min(sizes)}-{max(sizes)} points)",
                "reproduced" if all(s > 1 for s in sizes) else "**partly**",
            ]
        )
    L += _table(["section", "case", "quantity", "paper", "ours", "verdict"], rows)

    L += ["### The optima in full", ""]
    rows = []
    for c in rep["sec_3_2"]:
        rows.append(
            [
                "3.2",
                f"{c['robot_diameter']:g}",
                "lambda alone",
                _n(c["lambda_opt"], ".2f"),
                _n(c["eta"], ".2f"),
                _n(c["F_opt"], ".4f"),
                _n(c["min_safe"], ".4f"),
                _goal_note(c, geometry),
            ]
        )
    for c in rep["sec_3_3"]:
        for name, o in (("lambda alone", c["lambda_only"]), ("lambda x eta", c["lambda_eta"])):
            rows.append(
                [
                    "3.3",
                    f"{c['robot_diameter']:g}",
                    name,
                    _n(o.get("lambda_opt"), ".2f"),
                    _n(o.get("eta_opt", c["eta"]), ".2f"),
                    _n(o.get("F_opt"), ".4f"),
                    _n(o.get("min_safe"), ".4f"),
                    _goal_note(c, geometry, o),
                ]
            )
    L += _table(
        ["section", "diameter [m]", "search", "lambda*", "eta", "F*", "min_safe [m]", "note"], rows
    )

    if rep["sec_3_3_sensitivity"]:
        L += ["## Sensitivity of the 3.3 optimum to the unstated choices", ""]
        L += [
            "Each row changes one choice for the 0.7 m robot (step 0.35 m) and re-runs both "
            "searches. `geometry`: the obstacle's offset from the start-goal line; `window`: "
            "the positions d sums over; `eta`: eta of the lambda-alone search; `goal` and "
            "`margin`: put the goal outside the safety margin; `combined`: two choices at once.",
            "",
        ]
        rows = []
        for v in rep["sec_3_3_sensitivity"]:
            a, b = v["lambda_only"], v["lambda_eta"]
            ch = ", ".join(f"{k} = {val}" for k, val in v["changes"].items()) or "(none)"
            rows.append(
                [
                    v["label"],
                    v["choice"],
                    ch,
                    _n(a["lambda_opt"], ".2f"),
                    _n(a["min_safe"], ".3f"),
                    _n(b.get("lambda_opt"), ".2f"),
                    _n(b.get("eta_opt"), ".2f"),
                    _n(b.get("min_safe"), ".3f"),
                ]
            )
        L += _table(
            [
                "variant",
                "choice",
                "change",
                "lambda* alone (paper 0.8)",
                "min_safe",
                "lambda* (paper 0.6)",
                "eta* (paper 5.15)",
                "min_safe",
            ],
            rows,
        )
        L += _sensitivity_findings(rep)

    L += ["## Section 3.4: Algorithm 1 against per-level NSGA-II and the grid", ""]
    L += [
        f"Hypervolume per step level as a fraction of an exhaustive (lambda, eta) grid's, "
        f"with reference point nadir + 0.1 (nadir - ideal) of the grid's front at that level "
        f"(docs/studies.md). Goal: at least {HV_GOAL:.0%} on every level with at most "
        f"{EVAL_GOAL:.0%} of the grid's evaluations.",
        "",
    ]
    for r in rep["sec_3_4"]:
        pl = r.get("per_level")
        grid_n = r["grid_evaluations"]
        L += [f"### Robot radius {r['robot_radius']:g} m, margin {r['safety_margin']:g} m", ""]
        L += [
            f"Algorithm 1: {r['evaluations']} evaluations"
            + (f" ({r['evaluations'] / grid_n:.1%} of the grid's {grid_n})" if grid_n else "")
            + (f"; per level: {pl['evaluations']} evaluations" if pl else "")
            + ".",
            "",
        ]
        rows = []
        for k, f in enumerate(r["fronts"]):
            p = pl["fronts"][k] if pl else {}
            rows.append(
                [
                    _n(f["step_size"], ".4g"),
                    _n(f["hypervolume_ratio_to_grid"], ".3f"),
                    len(f["points"]),
                    _span(f["points"], "d"),
                    _span(f["points"], "alphapath"),
                    _span(f["points"], "lambda", ".2f"),
                    _span(f["points"], "eta", ".2f"),
                    _n(p.get("hypervolume_ratio_to_grid"), ".3f"),
                    p.get("n_points", "-"),
                ]
            )
        L += _table(
            [
                "step [m]",
                "Algorithm 1 HV / grid",
                "points",
                "d",
                "alphapath",
                "lambda",
                "eta",
                "per-level HV / grid",
                "points",
            ],
            rows,
        )
        ratios = [f["hypervolume_ratio_to_grid"] for f in r["fronts"]]
        if grid_n and all(x is not None for x in ratios):
            ok = min(ratios) >= HV_GOAL and r["evaluations"] <= EVAL_GOAL * grid_n
            L += [
                f"Goal {'met' if ok else '**not met**'}: least ratio {min(ratios):.3f} "
                f"with {r['evaluations'] / grid_n:.1%} of the grid's evaluations.",
                "",
            ]
        L += _bound_notes(r)
        if pl:
            pr = [f["hypervolume_ratio_to_grid"] for f in pl["fronts"]]
            if all(x is not None for x in pr):
                L += [
                    f"Per-level NSGA-II at equal evaluations: least ratio {min(pr):.3f}, "
                    f"mean {sum(pr) / len(pr):.3f} (Algorithm 1: mean "
                    f"{sum(ratios) / len(ratios):.3f}).",
                    "",
                ]

    f8 = rep.get("sec_3_4_figure_8")
    if f8:
        pts = ", ".join(
            f"(lambda {p['lambda']:g}, eta {p['eta']:g}: d {p['d']:.3f}, alphapath "
            f"{p['alphapath']:.3f})"
            for p in f8["front"]
        )
        L += [
            "### Figure 8",
            "",
            f"On the paper's coarse grid (eta in {{1, 3, 5, 7, 9}}, lambda = 0.1 ... 0.9, step "
            f"{f8['step_size']:g} m, robot `{f8['robot']}`), {f8['reached']} of "
            f"{f8['candidates']} candidates reach the goal; their Pareto front: "
            f"{pts or 'empty'}. The paper shows the same kind of plot and its front without "
            "numbers.",
            "",
        ]
    L += ["## What did not reproduce", ""]
    L += _not_reproduced(rep)
    return "\n".join(L).rstrip() + "\n"


def _sensitivity_findings(rep: dict[str, Any]) -> list[str]:
    variants = rep["sec_3_3_sensitivity"]
    base = next((v for v in variants if v["choice"] == "baseline"), None)
    paper = next(
        (c["paper"] for c in rep["sec_3_3"] if c["label"] == (base or {}).get("case")), None
    )
    out = []
    for v in variants:
        a = v["lambda_only"]["lambda_opt"]
        if paper and paper["lambda_opt"] is not None and a is not None:
            if abs(a - paper["lambda_opt"]) <= LAMBDA_TOL:
                out.append(
                    f"- `{v['label']}` gives the paper's lambda = {paper['lambda_opt']:g} "
                    f"for lambda alone (ours {a:.2f})."
                )
        if base is not None and v is not base and _same(v, base):
            out.append(f"- `{v['label']}` changes neither optimum here.")
    if paper and paper["lambda_eta"]:
        pl, pe = paper["lambda_eta"]

        def dist(v: dict[str, Any]) -> float:
            b = v["lambda_eta"]
            if b.get("lambda_opt") is None:
                return math.inf
            return abs(b["lambda_opt"] - pl) + abs(b["eta_opt"] - pe) / 5.0

        near = min(variants, key=dist) if variants else None
        if near is not None and math.isfinite(dist(near)):
            b = near["lambda_eta"]
            hit = abs(b["lambda_opt"] - pl) <= LAMBDA_TOL and abs(b["eta_opt"] - pe) <= ETA_TOL
            got = f"({b['lambda_opt']:.2f}, {b['eta_opt']:.2f})"
            if hit:
                out.append(
                    f"- `{near['label']}` reproduces the paper's lambda x eta optimum "
                    f"({pl:g}, {pe:g}) with {got}."
                )
            else:
                out.append(
                    f"- The lambda x eta optimum is **not** reproduced by any variant; the "
                    f"nearest to the paper's ({pl:g}, {pe:g}) is `{near['label']}` with {got}. "
                    "It moves by tenths of lambda and whole units of eta with the geometry "
                    "and the window (table above)."
                )
    if base is not None:
        ms = base["lambda_only"]["min_safe"]
        case = next((c for c in rep["sec_3_3"] if c["label"] == base["case"]), None)
        if case is not None and ms is not None:
            out.append(
                f"- At the baseline the smallest `safe` is {ms:.3f} m for both optima. For the "
                f"{case['robot_diameter']:g} m robot the goal lies inside radius + margin, so the "
                "last positions are inside the margin whatever lambda and eta: d (w = 20) is "
                "dominated by the approach to the goal, not by the pass by the obstacle."
            )
    return [*out, ""] if out else []


def _same(a: dict[str, Any], b: dict[str, Any]) -> bool:
    keys = ("lambda_opt", "eta_opt", "F_opt")
    return all(a[s].get(k) == b[s].get(k) for s in ("lambda_only", "lambda_eta") for k in keys)


def _not_reproduced(rep: dict[str, Any]) -> list[str]:
    out = []
    for c in rep["sec_3_2"]:
        p, o = c["paper_lambda_opt"], c["lambda_opt"]
        if p is not None and (o is None or abs(o - p) > LAMBDA_TOL):
            out.append(
                f"- 3.2, {c['robot_diameter']:g} m robot: lambda* {_n(o, '.2f')} against "
                f"the paper's {p:g}."
            )
    for c in rep["sec_3_3"]:
        p = c["paper"]
        o = c["lambda_only"]["lambda_opt"]
        if p["lambda_opt"] is not None and (o is None or abs(o - p["lambda_opt"]) > LAMBDA_TOL):
            out.append(
                f"- 3.3, {c['robot_diameter']:g} m robot, lambda alone: lambda* "
                f"{_n(o, '.2f')} against the paper's {p['lambda_opt']:g}."
            )
        if p["lambda_eta"]:
            le = c["lambda_eta"]
            lo, eo = le.get("lambda_opt"), le.get("eta_opt")
            if (
                lo is None
                or abs(lo - p["lambda_eta"][0]) > LAMBDA_TOL
                or abs(eo - p["lambda_eta"][1]) > ETA_TOL
            ):
                out.append(
                    f"- 3.3, {c['robot_diameter']:g} m robot, lambda x eta: "
                    f"({_n(lo, '.2f')}, {_n(eo, '.2f')}) against the paper's "
                    f"({p['lambda_eta'][0]:g}, {p['lambda_eta'][1]:g})."
                )
    for r in rep["sec_3_4"]:
        bad = [f for f in r["fronts"] if (f["hypervolume_ratio_to_grid"] or 0) < HV_GOAL]
        if r["grid_evaluations"] and bad:
            out.append(
                f"- 3.4, radius {r['robot_radius']:g} m: Algorithm 1 below {HV_GOAL:.0%} "
                "of the grid's hypervolume at step "
                + ", ".join(
                    f"{f['step_size']:.4g} m ({_n(f['hypervolume_ratio_to_grid'])})" for f in bad
                )
                + "."
            )
    out.append(
        "- 3.4 has no numbers in the paper to compare; figures 8 and 9 are compared by "
        "shape only (a trade-off front at every step size)."
    )
    return [*(out or ["- Everything above reproduced."]), ""]


def write_report(out: Path, infos: Sequence[RunInfo], *, seconds: float) -> list[Path]:
    """Write ``reproduction.json`` and ``REPORT.md`` into ``out``; return their paths."""
    rep = reproduction(infos, seconds=seconds)
    scene = scenes_of(infos[0].study)[0]
    ox, oy, orad = scene.obstacles[0]
    gap = math.hypot(scene.goal[0] - ox, scene.goal[1] - oy) - orad
    json_path = write_json(out / "reproduction.json", rep)
    md = report_markdown(rep, geometry={"goal_to_obstacle": gap})
    md_path = atomic_write_text(out / "REPORT.md", md)
    return [json_path, md_path]


def summary(out: Path) -> list[str]:
    """:func:`summary_lines` of ``out/reproduction.json``."""
    return summary_lines(load_reproduction(out / "reproduction.json"))


def summary_lines(rep: dict[str, Any]) -> list[str]:
    """A few lines for the terminal: the paper's numbers beside ours."""
    out = []
    for c in rep["sec_3_2"]:
        paper = c["paper_lambda_opt"]
        out.append(
            f"3.2  {c['robot_diameter']:g} m robot: lambda* {_n(c['lambda_opt'], '.2f')}"
            + (f" (paper {paper:g})" if paper is not None else "")
        )
    for c in rep["sec_3_3"]:
        p = c["paper"]
        a, b = c["lambda_only"], c["lambda_eta"]
        line = (
            f"3.3  {c['robot_diameter']:g} m robot: lambda* {_n(a['lambda_opt'], '.2f')}"
            + (f" (paper {p['lambda_opt']:g})" if p["lambda_opt"] is not None else "")
            + f"; lambda x eta ({_n(b.get('lambda_opt'), '.2f')}, "
            f"{_n(b.get('eta_opt'), '.2f')})"
        )
        if p["lambda_eta"]:
            line += f" (paper ({p['lambda_eta'][0]:g}, {p['lambda_eta'][1]:g}))"
        out.append(line)
    for r in rep["sec_3_4"]:
        ratios = [
            f["hypervolume_ratio_to_grid"]
            for f in r["fronts"]
            if f["hypervolume_ratio_to_grid"] is not None
        ]
        least = f"least hypervolume / grid {min(ratios):.3f} over {len(r['fronts'])} step levels"
        out.append(
            f"3.4  radius {r['robot_radius']:g} m: {r['evaluations']} evaluations, "
            + (least if ratios else "no grid")
        )
    return out


def load_reproduction(path: str | Path) -> dict[str, Any]:
    """Read a reproduction.json (for programs that consume it)."""
    return json.loads(Path(path).read_text(encoding="utf-8"))
