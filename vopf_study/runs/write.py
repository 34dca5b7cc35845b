"""Writing a run directory from a study's results: JSON, CSV, the table, the figures.

The writers take results computed by :mod:`vopf_study.studies.compute` and never
call back into the computation; every file is written atomically.
"""

from __future__ import annotations

import dataclasses
import os
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from vopf_runtime._atomic import atomic_write_text
from vopf_study.deploy.export import export_table, pareto_sets_of, write_table
from vopf_study.figures import study as fig
from vopf_study.runs.directory import write_json
from vopf_study.scenes.format import Scene
from vopf_study.studies import results as res_
from vopf_study.studies.compute import (
    CaseResult,
    DwaStudyResult,
    ParetoStudyResult,
    SweepStudyResult,
)
from vopf_study.studies.config import Study

StudyResult = SweepStudyResult | ParetoStudyResult | DwaStudyResult


def results_json(result: StudyResult, seed: int) -> dict[str, Any]:
    """``results.json``: the seed and the study's results."""
    if isinstance(result, SweepStudyResult):
        body = res_.sweep_json(result)
    elif isinstance(result, DwaStudyResult):
        body = res_.dwa_json(result)
    else:
        body = res_.pareto_json(result)
    return {"seed": seed, **body}


def write_results(
    path: Path, study: Study, seed: int, result: StudyResult, *, started: str
) -> dict[str, Any]:
    """``results.json``, the CSV files and, for Pareto studies, ``pareto.json`` and the table."""
    results = results_json(result, seed)
    write_json(path / "results.json", results)
    if isinstance(result, SweepStudyResult):
        for cr in result.cases:
            atomic_write_text(
                path / "csv" / f"{cr.case.label}_lambda.csv", res_.sweep_csv(cr, which="lambda")
            )
            if cr.lambda_eta is not None:
                atomic_write_text(
                    path / "csv" / f"{cr.case.label}_lambda_eta.csv",
                    res_.sweep_csv(cr, which="lambda_eta"),
                )
        return results
    if isinstance(result, DwaStudyResult):
        table = res_.dwa_table(result, seed, created=created_of(started))
        write_json(path / "dwa-table.json", table.to_json())
        return results
    pareto_doc = res_.pareto_sets_json(result)
    write_json(path / "pareto.json", pareto_doc)
    if study.table.policy is not None:
        write_table_of(path, study, seed, pareto_doc, created=created_of(started))
    for rr in result.robots:
        for prun in (rr.algorithm1, rr.per_level, rr.grid):
            if prun is not None:
                name = prun.method.replace("-", "_")
                atomic_write_text(
                    path / "csv" / f"{rr.robot.label}_{name}.csv", res_.fronts_csv(prun)
                )
    return results


def write_table_of(
    path: Path, study: Study, seed: int, pareto_doc: dict[str, Any], *, created: str | None = None
) -> Path:
    """``table.json`` of a table study: its Pareto sets, chosen by ``[table] policy``."""
    sets = pareto_sets_of(pareto_doc)  # with each robot's escape, margin, keep and noise
    policy = str(study.table.policy)
    smooth = study.table.smooth
    how = f"policy {policy}" + (f", smooth {smooth:g}" if smooth > 0.0 else "")
    info = {
        "config_sha256": study.sha256(),
        "seed": seed,
        "description": f"table study {study.name!r} ({study.study.title or study.kind}), "
        f"{how}: `vopf run` of its study file",
    }
    doc = export_table(sets, policy, info, created=created, smooth=smooth)
    return write_table(path / "table.json", doc)


def created_of(started: str) -> str:
    """``created`` of a table: the run's first start as ``...Z``, the same in every session.

    ``SOURCE_DATE_EPOCH`` (seconds since 1970, the reproducible-builds convention)
    overrides it, so that two separate runs write byte-identical tables.
    """
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch:
        try:
            when = datetime.fromtimestamp(int(epoch), UTC)
        except (ValueError, OverflowError, OSError):
            raise ValueError(
                f"SOURCE_DATE_EPOCH must be an integer number of seconds since 1970; got {epoch!r}"
            ) from None
        return when.isoformat(timespec="seconds").replace("+00:00", "Z")
    return started.replace("+00:00", "Z")


def write_figures(fdir: Path, study: Study, result: StudyResult, scene: Scene) -> list[Path]:
    """The study's figures into ``fdir``; ``scene`` is the test case of a sweep study."""
    figures: list[Path] = []
    if isinstance(result, SweepStudyResult):
        cases = result.cases
        f5 = [c for c in cases if "figure_5" in c.case.figures]
        if f5:
            figures.append(fig.save(fig.figure_5(f5, scene), fdir / "figure_5.png"))
        for c in cases:
            if "figure_3" in c.case.figures:
                figures.append(fig.save(fig.figure_3(c, scene), fdir / "figure_3.png"))
        f6 = [c for c in cases if "figure_6" in c.case.figures]
        for c in f6[:1]:
            panels = optimum_panels(c, scene)
            if not panels:  # no rollout reached the goal: nothing to draw
                continue
            title = (
                f"Figure 6: robot diameter {c.case.robot_diameter:g} m, "
                f"safety margin {c.case.safety_margin:g} m"
            )
            figures.append(fig.save(fig.path_figure(panels, title), fdir / "figure_6.png"))
        panels = [
            dataclasses.replace(
                p,
                title=f"{c.case.robot_diameter:g} m robot, step {c.case.step_size:g} m, "
                f"margin {c.case.safety_margin:g} m: " + p.title.split(": ", 1)[1],
            )
            for c in cases
            if "figure_7" in c.case.figures
            for p in optimum_panels(c, scene)[-1:]
        ]
        if panels:
            figures.append(
                fig.save(
                    fig.path_figure(panels, "Figure 7: other robots (lambda x eta optimum)"),
                    fdir / "figure_7.png",
                )
            )
        return figures
    if isinstance(result, DwaStudyResult):
        return [
            fig.save(fig.dwa_population(rr), fdir / f"dwa_{rr.robot.label}.png")
            for rr in result.robots
        ]
    by_label = {rr.robot.label: rr for rr in result.robots}
    if result.figure_8 is not None:
        rr = by_label[result.figure_8.robot.label]
        figures.append(fig.save(fig.figure_8(result.figure_8, rr), fdir / "figure_8.png"))
    if study.figure_9 is not None:
        figures.append(
            fig.save(fig.figure_9(by_label[study.figure_9.robot]), fdir / "figure_9.png")
        )
    for rr in result.robots:
        if rr.grid is not None:
            figures.append(
                fig.save(fig.hypervolume_figure(rr), fdir / f"hypervolume_{rr.robot.label}.png")
            )
    return figures


def optimum_panels(cr: CaseResult, scene: Scene) -> list[fig.PathPanel]:
    """Path panels at the lambda-only optimum and, if any, the lambda x eta optimum."""
    c = cr.case
    found = []
    if cr.lambda_only.best is not None:
        lam = float(cr.lambda_only.lam[cr.lambda_only.best])
        found.append((f"(a) lambda alone: lambda* = {lam:.2f}, eta = {c.eta:g}", lam, c.eta))
    if cr.lambda_eta is not None and cr.lambda_eta.best is not None:
        b = cr.lambda_eta.best
        lam, eta = float(cr.lambda_eta.lam[b]), float(cr.lambda_eta.eta[b])
        found.append((f"(b) lambda x eta: lambda* = {lam:.2f}, eta* = {eta:.2f}", lam, eta))
    return [
        fig.PathPanel(title, scene, cr.path(lam, eta), c.robot_radius, c.safety_margin)
        for title, lam, eta in found
    ]
