"""The paper's figures, drawn from results alone.

The paths they show come with the results (:func:`vopf_study.studies.compute.figure_paths`).

Matplotlib's object API on the Agg canvas (no pyplot, no global state); every
figure is rendered to PNG bytes in memory and written with
:func:`vopf_runtime._atomic.atomic_write_bytes` (temporary file, fsync, rename),
so a figure appears whole or not at all.
"""

from __future__ import annotations

import math
import os
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Circle

from vopf_study.engine.rollout import Rollout
from vopf_study.figures.png import save_png
from vopf_study.optimize.algorithms import non_dominated
from vopf_study.scenes.format import Scene
from vopf_study.studies.compute import (
    FIGURE_LAMBDAS,
    CaseResult,
    DwaRobotResult,
    Figure8Data,
    RobotResult,
)

DPI = 100


def save(fig: Figure, path: str | os.PathLike[str]) -> Path:
    """Render ``fig`` as PNG and write it atomically."""
    return save_png(fig, path, dpi=DPI, close=False)


@dataclass(frozen=True)
class PathPanel:
    """One rollout to draw: its scene, robot radius and margin [m]."""

    title: str
    scene: Scene
    rollout: Rollout
    robot_radius: float
    margin: float


def _draw_scene(ax, scene: Scene, robot_radius: float, margin: float) -> None:  # type: ignore[no-untyped-def]
    for x, y, r in scene.obstacles:
        ax.add_patch(Circle((x, y), max(r, 0.01), color="black", zorder=3))
        ax.add_patch(
            Circle((x, y), r + robot_radius, fill=False, ls="-", lw=0.8, color="tab:red", zorder=2)
        )
        ax.add_patch(
            Circle(
                (x, y),
                r + robot_radius + margin,
                fill=False,
                ls="--",
                lw=0.8,
                color="tab:orange",
                zorder=2,
            )
        )
    ax.plot(*scene.start, "o", color="tab:green", ms=6, zorder=4)
    ax.plot(*scene.goal, "*", color="tab:purple", ms=11, zorder=4)
    ax.set_aspect("equal")
    ax.grid(True, lw=0.3)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def _draw_path(
    ax,
    ro: Rollout,
    robot_radius: float,
    *,
    label: str,
    color: str,  # type: ignore[no-untyped-def]
    discs: bool = False,
) -> None:
    ax.plot(ro.path[:, 0], ro.path[:, 1], ".-", ms=3, lw=1, color=color, label=label, zorder=5)
    if discs:
        for x, y in ro.path:
            ax.add_patch(Circle((x, y), robot_radius, fill=False, lw=0.3, color=color, alpha=0.5))


def path_figure(panels: Sequence[PathPanel], suptitle: str) -> Figure:
    """One panel per rollout: obstacle, robot-radius and safety-margin circles, the path."""
    fig = Figure(figsize=(5.0 * len(panels), 4.2), layout="constrained")
    for k, p in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1)
        _draw_scene(ax, p.scene, p.robot_radius, p.margin)
        ro = p.rollout
        _draw_path(ax, ro, p.robot_radius, label=f"{ro.status}", color="tab:blue", discs=True)
        ax.set_title(p.title, fontsize=9)
        ax.legend(loc="lower left", fontsize=7)
    fig.suptitle(suptitle, fontsize=10)
    return fig


def figure_5(results: Sequence[CaseResult], scene: Scene) -> Figure:
    """Figure 5: d and alphapath (top), F (middle) against lam, and paths (bottom), per robot."""
    fig = Figure(figsize=(5.5 * len(results), 10.5), layout="constrained")
    n = len(results)
    for k, cr in enumerate(results):
        s, c = cr.lambda_only, cr.case
        ok = s.reached
        top = fig.add_subplot(3, n, k + 1)
        top.plot(s.lam[ok], s.d[ok], ".-", label="d (eq 6)")
        top.plot(s.lam[ok], s.alphapath[ok], ".-", label="alphapath (eq 7)")
        top.set_yscale("log")
        top.set_xlabel("lambda")
        top.set_title(f"robot diameter {c.robot_diameter:g} m, step {c.step_size:g} m", fontsize=9)
        top.legend(fontsize=7)
        top.grid(True, lw=0.3)
        mid = fig.add_subplot(3, n, n + k + 1)
        mid.plot(s.lam[ok], s.F[ok], ".-", color="tab:green", label="F = alphapath + d (eq 8)")
        b = s.best
        if b is not None:
            mid.axvline(s.lam[b], color="tab:blue", lw=1, label=f"ours lambda* = {s.lam[b]:.2f}")
        if c.paper_lambda is not None:
            mid.axvline(
                c.paper_lambda,
                color="tab:red",
                ls="--",
                lw=1,
                label=f"paper lambda* = {c.paper_lambda:g}",
            )
        mid.set_yscale("log")
        mid.set_xlabel("lambda")
        mid.legend(fontsize=7)
        mid.grid(True, lw=0.3)
        bot = fig.add_subplot(3, n, 2 * n + k + 1)
        _draw_scene(bot, scene, c.robot_radius, c.safety_margin)
        lams = [*FIGURE_LAMBDAS, *([float(s.lam[b])] if b is not None else [])]
        colors = ["tab:gray", "tab:olive", "tab:blue"]
        for lam, color in zip(lams, colors, strict=False):
            ro = cr.path(lam, c.eta)
            _draw_path(
                bot, ro, c.robot_radius, label=f"lambda {lam:.2f} ({ro.status})", color=color
            )
        bot.legend(fontsize=7, loc="lower left")
    fig.suptitle("Figure 5: objectives, fitness and test-case paths against lambda", fontsize=10)
    return fig


def a_to_b(ro: Rollout, robot_radius: float, margin: float) -> tuple[int | None, int | None]:
    """Indices of the paper's A (first position inside the margin) and B (leaving it)."""
    safe = ro.clearance - robot_radius - margin
    a = next((k for k in range(len(safe)) if safe[k] <= 0.0), None)
    if a is None:
        return None, None
    for k in range(a + 1, len(safe)):
        if ro.clearance[k] > ro.clearance[k - 1] and ro.clearance[k] > robot_radius and safe[k] > 0:
            return a, k
    return a, None


def figure_3(cr: CaseResult, scene: Scene) -> Figure:
    """Figure 3: close-up near the goal of the path at its optimum, with A and B marked."""
    c, s = cr.case, cr.lambda_only
    b = s.best
    fig = Figure(figsize=(6.0, 5.0), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    _draw_scene(ax, scene, c.robot_radius, c.safety_margin)
    if b is None:
        ax.set_title("no value of lambda reaches the goal")
        return fig
    lam = float(s.lam[b])
    ro = cr.path(lam, c.eta)
    _draw_path(ax, ro, c.robot_radius, label=f"lambda* = {lam:.2f}", color="tab:blue", discs=True)
    ia, ib = a_to_b(ro, c.robot_radius, c.safety_margin)
    if ia is None:
        safe = float((ro.clearance - c.robot_radius - c.safety_margin).min())
        ax.text(
            0.02,
            0.97,
            f"the path stays outside the margin (least safe = {safe:+.4f} m):\n"
            "no A and B; the closest approach is marked",
            transform=ax.transAxes,
            fontsize=8,
            va="top",
        )
        k = int(np.argmin(ro.clearance))
        ax.plot(*ro.path[k], "s", color="tab:red", ms=5, zorder=6)
    for idx, name in ((ia, "A"), (ib, "B")):
        if idx is not None:
            x, y = ro.path[idx]
            ax.annotate(
                name,
                (x, y),
                xytext=(6, 6),
                textcoords="offset points",
                fontsize=11,
                color="tab:red",
                weight="bold",
            )
            ax.plot(x, y, "s", color="tab:red", ms=5, zorder=6)
    ox, oy, _ = scene.obstacles[0]
    half = c.robot_radius + c.safety_margin + 0.25
    ax.set_xlim(ox - half, scene.goal[0] + 0.3)
    ax.set_ylim(oy - half, oy + half)
    ax.legend(fontsize=8, loc="lower left")
    ax.set_title(
        f"Figure 3: robot diameter {c.robot_diameter:g} m, step {c.step_size:g} m; "
        "solid: robot radius, dashed: radius + safety margin",
        fontsize=8,
    )
    return fig


def figure_8(data: Figure8Data, robot_result: RobotResult | None = None) -> Figure:
    """Figure 8: d against alphapath for eta in {1, 3, 5, 7, 9} and lam on a 0.1 grid."""
    s = data.sweep
    fig = Figure(figsize=(7.0, 5.5), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    for eta in data.eta_values:
        m = (s.eta == eta) & s.reached
        ax.plot(s.alphapath[m], s.d[m], "o", ms=5, label=f"eta = {eta:g}")
    ok = np.flatnonzero(s.reached)
    if ok.size:
        nd = ok[non_dominated(np.column_stack([s.alphapath[ok], s.d[ok]]))]
        nd = nd[np.argsort(s.alphapath[nd])]
        ax.plot(s.alphapath[nd], s.d[nd], "k-", lw=1.2, label="Pareto front of these points")
    if robot_result is not None:
        k = int(np.argmin(np.abs(robot_result.step_sizes - data.step)))
        f = robot_result.algorithm1.fronts[k]
        if math.isclose(float(robot_result.step_sizes[k]), data.step, rel_tol=1e-9) and len(f):
            ax.plot(
                f.alphapath,
                f.d,
                "x",
                color="tab:red",
                ms=5,
                label="NSGA-II (Algorithm 1) front, eta in (0, 6)",
            )
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("alphapath (eq 11)")
    ax.set_ylabel("d (eq 6, w = 3)")
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=7)
    r = data.robot
    ax.set_title(
        f"Figure 8: robot radius {r.robot_radius:g} m, step {data.step:g} m, "
        f"margin {r.safety_margin:g} m; lambda 0.1 ... 0.9",
        fontsize=9,
    )
    return fig


def figure_9(rr: RobotResult) -> Figure:
    """Figure 9: the Algorithm 1 fronts in (d, alphapath, step size)."""
    fig = Figure(figsize=(7.0, 6.0), layout="constrained")
    ax = fig.add_subplot(1, 1, 1, projection="3d")
    for f in rr.algorithm1.fronts:
        if len(f):
            ax.plot(f.d, f.alphapath, np.full(len(f), f.step_size), "o-", ms=3, lw=0.8)
    ax.set_xlabel("d")
    ax.set_ylabel("alphapath")
    ax.set_zlabel("step size [m]")
    r = rr.robot
    ax.set_title(
        f"Figure 9: Pareto fronts per step size, robot diameter {r.robot_diameter:g} m", fontsize=9
    )
    return fig


def hypervolume_figure(rr: RobotResult) -> Figure:
    """Hypervolume as a fraction of the grid's, per step level, for both methods."""
    fig = Figure(figsize=(7.0, 4.0), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    x = np.arange(rr.step_sizes.size)
    if rr.algorithm1_scores is not None:
        ax.bar(
            x - 0.2,
            [s.ratio or 0 for s in rr.algorithm1_scores],
            0.4,
            label=f"Algorithm 1 ({rr.algorithm1.evaluations} evaluations)",
        )
    if rr.per_level_scores is not None and rr.per_level is not None:
        ax.bar(
            x + 0.2,
            [s.ratio or 0 for s in rr.per_level_scores],
            0.4,
            label=f"NSGA-II per level ({rr.per_level.evaluations} evaluations)",
        )
    ax.axhline(1.0, color="k", lw=0.8)
    ax.axhline(0.98, color="tab:red", ls="--", lw=0.8, label="98 % of the grid")
    ax.set_xticks(x, [f"{s:.3g}" for s in rr.step_sizes])
    ax.set_xlabel("step size [m]")
    ax.set_ylabel("hypervolume / grid hypervolume")
    ratios = [
        s.ratio
        for sc in (rr.algorithm1_scores, rr.per_level_scores)
        if sc
        for s in sc
        if s.ratio is not None
    ]
    low = min([0.9, *(r - 0.05 for r in ratios)])
    ax.set_ylim(max(0.0, low), max(1.15, *(r + 0.03 for r in ratios)))
    grid_n = rr.grid.evaluations if rr.grid is not None else 0
    ax.set_title(f"robot {rr.robot.label}: against a grid of {grid_n} evaluations", fontsize=9)
    ax.legend(fontsize=7, loc="lower right")
    return fig


def dwa_population(rr: DwaRobotResult) -> Figure:
    """The DWA study's final population in (d, alphapath): feasible, infeasible, the choice."""
    fig = Figure(figsize=(6.0, 4.5), layout="constrained")
    ax = fig.add_subplot(1, 1, 1)
    run = rr.run
    ok = run.G <= 0.0
    if (~ok).any():
        ax.scatter(run.F[~ok, 0], run.F[~ok, 1], s=12, c="0.7", label="infeasible")
    if ok.any():
        ax.scatter(run.F[ok, 0], run.F[ok, 1], s=14, c="tab:blue", label="feasible")
    i = run.chosen_index
    ax.scatter([run.F[i, 0]], [run.F[i, 1]], s=80, marker="*", c="tab:red",
               label=f"chosen ({run.policy})")  # fmt: skip
    ax.set_xlabel("d")
    ax.set_ylabel("alphapath")
    g = run.chosen
    ax.set_title(
        f"DWA gains, robot {rr.robot.robot_diameter:g} m: clearance {g.clearance_gain:.2f}, "
        f"speed {g.speed_gain:.2f}, horizon {g.horizon:.2f} s",
        fontsize=9,
    )
    ax.legend(fontsize=8)
    return fig
