"""Figures of a validation run (matplotlib, Agg), apart from the computation."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

from vopf_study.engine.rollout import Rollout
from vopf_study.figures.png import pyplot, save_png
from vopf_study.validation.validate import Validation, least_clearance, outcomes

COLOURS = {"primary": "tab:blue", "classical": "tab:red", "paper-fixed": "tab:orange",
           "kernel": "tab:blue", "irsim": "tab:purple", "rvo": "tab:olive", "sfm": "tab:cyan",
           "dash": "tab:brown"}  # fmt: skip
OUTCOME_COLOURS = {
    "reached": "tab:green",
    "unsafe": "gold",
    "collision": "tab:red",
    "stalled": "tab:purple",
    "max_steps": "tab:gray",
    "stuck": "tab:brown",
}
END_MARKERS = {"collision": "X", "stalled": "s", "max_steps": "o", "stuck": "v", "reached": "*"}


def _plt():
    return pyplot()


def _save(fig, path: Path) -> Path:
    return save_png(fig, path, dpi=110)


def success_by_planner(v: Validation, path: Path) -> Path:
    plt = _plt()
    names = [r.planner.name for r in v.runs]
    fig, ax = plt.subplots(figsize=(5.5, 3.2))
    left = np.zeros(len(names))
    each = [np.array(outcomes(v, r)) for r in v.runs]
    for outcome in OUTCOME_COLOURS:
        share = np.array([np.mean(o == outcome) for o in each]) * 100
        ax.barh(names, share, left=left, color=OUTCOME_COLOURS[outcome], label=outcome)
        for y, (x0, w) in enumerate(zip(left, share, strict=True)):
            if w >= 6:
                ax.text(x0 + w / 2, y, f"{w:.1f}", ha="center", va="center", fontsize=8)
        left += share
    ax.set_xlim(0, 100)
    ax.set_xlabel(f"% of {len(v.scenes)} scenes (unsafe: reached closer than {v.margin:g} m)")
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
    fig.text(0.5, 0.005, "path ends: * reached, X collision, o max_steps, v stuck, ■ stalled",
             ha="center", fontsize=8)  # fmt: skip
    fig.tight_layout(rect=(0, 0.02, 1, 0.96))
    return _save(fig, path)


def clearance_histogram(v: Validation, path: Path) -> Path:
    """The distribution (CDF) of each planner's least clearance per run, with the margin and,
    if known, the distribution of the scenes' widest clearances (the best paths')."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6.0, 3.6))
    data = [least_clearance(v, r) for r in v.runs]
    for r, d in zip(v.runs, data, strict=True):
        d = np.sort(d[np.isfinite(d)])
        if d.size:
            ax.step(d, np.arange(1, d.size + 1) / d.size, where="post", lw=1.4,
                    color=COLOURS.get(r.planner.name, "k"), label=r.planner.name)  # fmt: skip
    if v.widest is not None:
        w = np.sort(v.widest[np.isfinite(v.widest)])
        ax.step(w, np.arange(1, w.size + 1) / w.size, where="post", lw=1.2, ls="--",
                color="k", label="widest path (best possible)")  # fmt: skip
    ax.axvline(0.0, color="tab:red", lw=0.8, ls=":")
    ax.axvline(v.margin, color="gold", lw=1.2, label=f"margin {v.margin:g} m")
    ax.set_xlabel("least clearance along the path, surface to robot disc [m]")
    ax.set_ylabel("share of runs at or below")
    ax.set_ylim(0, 1.02)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=7, loc="lower right")
    fig.tight_layout()
    return _save(fig, path)
