"""Figures of a validation run (matplotlib, Agg), apart from the computation."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from vopf_study.engine.rollout import STATUS_NAMES, Rollout
from vopf_study.figures.png import pyplot, save_png
from vopf_study.validation.validate import Validation

COLOURS = {"primary": "tab:blue", "classical": "tab:red", "paper-fixed": "tab:orange"}
OUTCOME_COLOURS = {
    "reached": "tab:green",
    "collision": "tab:red",
    "stalled": "tab:purple",
    "max_steps": "tab:gray",
}
END_MARKERS = {"collision": "X", "stalled": "s", "max_steps": "o", "reached": "*"}


def _plt():
    return pyplot()


def _save(fig, path: Path) -> Path:
    return save_png(fig, path, dpi=110)


def success_by_planner(v: Validation, path: Path) -> Path:
    plt = _plt()
    names = [r.planner.name for r in v.runs]
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    left = np.zeros(len(names))
    for code, outcome in enumerate(STATUS_NAMES):
        share = np.array([np.mean(r.result.status[0] == code) for r in v.runs]) * 100
        ax.barh(names, share, left=left, color=OUTCOME_COLOURS[outcome], label=outcome)
        for y, (x0, w) in enumerate(zip(left, share, strict=True)):
            if w >= 6:
                ax.text(x0 + w / 2, y, f"{w:.1f}", ha="center", va="center", fontsize=8)
        left += share
    ax.set_xlim(0, 100)
    ax.set_xlabel(f"% of {len(v.scenes)} scenes")
    ax.invert_yaxis()
    ax.legend(fontsize=7, ncol=4, loc="lower center", bbox_to_anchor=(0.5, 1.0))
    fig.tight_layout()
    return _save(fig, path)


def path_overlays(
    v: Validation, path: Path, indices: Sequence[int], rollouts: Mapping[str, Sequence[Rollout]]
) -> Path:
    """Each planner's path through the scenes ``indices``; ``rollouts[name][k]`` is scene k's."""
    plt = _plt()
    n = len(indices)
    cols = min(3, max(1, n))
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 4.6 * rows), squeeze=False)
    for ax, (slot, j) in zip(axes.ravel(), enumerate(indices), strict=False):
        s = v.scenes[j]
        for x, y, r in s.obstacles:
            ax.add_patch(plt.Circle((x, y), max(r, 0.02), color="0.35", lw=0))
        for name, ros in rollouts.items():
            ro = ros[slot]
            ax.plot(*ro.path.T, lw=1.1, color=COLOURS.get(name, "k"), label=name)
            ax.plot(*ro.path[-1], END_MARKERS[ro.status], color=COLOURS.get(name, "k"), ms=8,
                    mec="k")  # fmt: skip
        ax.plot(*s.start, "go", ms=6)
        ax.plot(*s.goal, "r*", ms=11)
        ax.set_aspect("equal")
        ax.set_title(s.name, fontsize=9)
        ax.tick_params(labelsize=7)
    for ax in axes.ravel()[n:]:
        ax.axis("off")
    handles, labels = axes.ravel()[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=8)
    fig.text(0.5, 0.005, "path ends: * reached, X collision, o max_steps, ■ stalled",
             ha="center", fontsize=8)  # fmt: skip
    fig.tight_layout(rect=(0, 0.02, 1, 0.96))
    return _save(fig, path)


def clearance_histogram(v: Validation, path: Path) -> Path:
    plt = _plt()
    radius = v.robot_diameter / 2.0
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    data = [r.result.min_safe[0] + radius for r in v.runs]
    hi = max(0.05, float(np.nanmax([np.max(d[np.isfinite(d)], initial=0.0) for d in data])))
    bins = np.linspace(min(0.0, float(np.min([d.min() for d in data]))), hi, 30)
    for r, d in zip(v.runs, data, strict=True):
        ax.hist(d[np.isfinite(d)], bins=bins, histtype="step", lw=1.4,
                color=COLOURS.get(r.planner.name, "k"), label=r.planner.name)  # fmt: skip
    ax.axvline(0.0, color="k", lw=0.8, ls=":")
    ax.set_xlabel("smallest clearance along the path, surface to robot disc [m]")
    ax.set_ylabel("scenes")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)
