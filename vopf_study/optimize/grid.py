"""The exhaustive reference: a dense (lam, eta) grid per step level, its front, hypervolume.

Hypervolume reference point (documented in docs/studies.md): for each step
level, from the grid's own front, ``r = nadir + 0.1 * (nadir - ideal)`` in
(d, alphapath), with a floor of 1e-9 on the range so a one-point front still
has a box. The same point serves every method at that level, so the ratio
``HV(method) / HV(grid)`` compares like with like; points beyond ``r`` add
nothing. A ratio above 1 means the method found points between the grid's
nodes that dominate the grid's front.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from pymoo.indicators.hv import HV

from vopf_study.optimize.algorithms import LevelFront, ParetoRun, non_dominated
from vopf_study.optimize.problem import Setting

REFERENCE_OFFSET = 0.1  # r = nadir + 0.1 (nadir - ideal)


def axis(bounds: tuple[float, float], count: int) -> np.ndarray:
    """``count`` evenly spaced values from ``bounds[0]`` to ``bounds[1]`` inclusive."""
    if count < 1:
        raise ValueError(f"grid: a grid axis needs at least 1 value; got {count}")
    return np.linspace(float(bounds[0]), float(bounds[1]), int(count))


def grid_fronts(
    setting: Setting, step_sizes: Sequence[float], lam: np.ndarray, eta: np.ndarray
) -> ParetoRun:
    """Every (lam, eta) of the grid at every step level, in one batch; the front per level."""
    t0 = time.perf_counter()
    L, E = np.meshgrid(np.asarray(lam, float), np.asarray(eta, float), indexing="ij")
    lam_, eta_ = L.ravel(), E.ravel()
    steps = np.asarray(step_sizes, dtype=np.float64)
    m = lam_.size
    params = np.column_stack(
        [np.tile(lam_, steps.size), np.tile(eta_, steps.size), np.repeat(steps, m)]
    )
    s = setting.score(setting.evaluate(params))
    fronts = []
    for k, step in enumerate(steps):
        sl = slice(k * m, (k + 1) * m)
        ok = np.flatnonzero(s.feasible[sl])
        d, a, ms = s.d[sl], s.alphapath[sl], s.min_safe[sl]
        keep = ok[non_dominated(np.column_stack([d[ok], a[ok]]))]
        keep = keep[np.lexsort((a[keep], d[keep]))]
        fronts.append(LevelFront(float(step), lam_[keep], eta_[keep], d[keep], a[keep], ms[keep]))
    return ParetoRun("grid", tuple(fronts), int(params.shape[0]), 1, time.perf_counter() - t0)


def reference_point(front: LevelFront) -> np.ndarray | None:
    """``nadir + 0.1 (nadir - ideal)`` of ``front`` in (d, alphapath); None if empty."""
    if len(front) == 0:
        return None
    F = front.F
    ideal, nadir = F.min(axis=0), F.max(axis=0)
    return nadir + REFERENCE_OFFSET * np.maximum(nadir - ideal, 1e-9)


def hypervolume(front: LevelFront, ref: np.ndarray | None) -> float:
    """Hypervolume of ``front`` against ``ref`` (pymoo's ``HV``); 0 if empty or no ref."""
    if ref is None or len(front) == 0:
        return 0.0
    return float(HV(ref_point=ref)(front.F))


@dataclass(frozen=True)
class LevelScore:
    """One method's hypervolume at one step level, beside the grid's."""

    step_size: float
    hypervolume: float
    grid_hypervolume: float
    points: int

    @property
    def ratio(self) -> float | None:
        return self.hypervolume / self.grid_hypervolume if self.grid_hypervolume > 0 else None


def compare_to_grid(run: ParetoRun, grid: ParetoRun) -> list[LevelScore]:
    """Hypervolume ratio to the grid at each step level (the reference point of the grid)."""
    out = []
    for mine, ref_front in zip(run.fronts, grid.fronts, strict=True):
        ref = reference_point(ref_front)
        out.append(
            LevelScore(
                mine.step_size, hypervolume(mine, ref), hypervolume(ref_front, ref), len(mine)
            )
        )
    return out
