"""The reference grid, hypervolume against it, and NSGA-II on a tiny case."""

from __future__ import annotations

import numpy as np
import pytest
from _study_files import PAPER_BOUNDS, PAPER_R

from vopf_study.optimize.algorithms import (
    LevelFront,
    NSGASettings,
    non_dominated,
    run_algorithm1,
    run_per_level,
)
from vopf_study.optimize.grid import (
    axis,
    compare_to_grid,
    grid_fronts,
    hypervolume,
    reference_point,
)
from vopf_study.optimize.problem import Setting, score, step_levels


def _front(F: list[list[float]]) -> LevelFront:
    F_ = np.array(F, dtype=float)
    z = np.zeros(len(F_))
    return LevelFront(0.1, z, z, F_[:, 0], F_[:, 1], z)


def test_hypervolume_of_a_known_front() -> None:
    f = _front([[1.0, 2.0], [2.0, 1.0]])
    ref = reference_point(f)
    np.testing.assert_allclose(ref, [2.1, 2.1])
    # two boxes 1.1 x 0.1 overlapping in 0.1 x 0.1
    assert hypervolume(f, ref) == pytest.approx(0.21)
    assert hypervolume(_front([[1.0, 2.0]]), ref) == pytest.approx(1.1 * 0.1)
    assert hypervolume(_front([[3.0, 3.0]]), ref) == 0.0  # beyond the reference point
    assert reference_point(LevelFront(0.1, *(np.zeros(0),) * 5)) is None


def test_grid_front_is_the_non_dominated_feasible_set(paper_setting: Setting) -> None:
    lam, eta = axis((0.01, 0.99), 15), axis((0.0, 6.0), 13)
    steps = step_levels(PAPER_R, 2)
    g = grid_fronts(paper_setting, steps, lam, eta)
    assert g.evaluations == 2 * 15 * 13
    L, E = np.meshgrid(lam, eta, indexing="ij")
    for k, step in enumerate(steps):
        s = score(
            paper_setting.evaluate(np.column_stack([L.ravel(), E.ravel(), np.full(L.size, step)]))
        )
        ok = np.flatnonzero(s.feasible)
        F = np.column_stack([s.d[ok], s.alphapath[ok]])
        # brute force: a feasible point is on the front iff no feasible point dominates it
        dominated = [
            np.any(np.all(F <= F[i], axis=1) & np.any(F < F[i], axis=1)) for i in range(len(F))
        ]
        expect = {tuple(F[i]) for i in range(len(F)) if not dominated[i]}
        assert set(map(tuple, g.fronts[k].F)) == expect
        assert np.all(np.diff(g.fronts[k].d) >= 0)
    assert [s.ratio for s in compare_to_grid(g, g)] == [1.0, 1.0]


def test_nsga2_front_against_the_grid_on_a_tiny_case(paper_setting: Setting) -> None:
    steps = step_levels(PAPER_R, 3)
    g = grid_fronts(paper_setting, steps, axis((0.01, 0.99), 50), axis((0.0, 6.0), 50))
    settings = NSGASettings(pop_size=60, n_gen=40)
    a1 = run_algorithm1(paper_setting, steps, settings, seed=11, **PAPER_BOUNDS)
    assert a1.evaluations <= g.evaluations / 3
    scores = compare_to_grid(a1, g)
    ratios = [s.ratio for s in scores]
    assert all(len(f) >= 5 for f in a1.fronts)  # a Pareto set at every step level
    assert min(ratios) >= 0.95, ratios
    # every front point is feasible and non-dominated within its level
    for f in a1.fronts:
        assert non_dominated(f.F).size == len(f)
    pl = run_per_level(paper_setting, steps, settings, seed=11, **PAPER_BOUNDS)
    assert pl.evaluations == pytest.approx(a1.evaluations, rel=0.05)  # equal budgets
    assert min(s.ratio for s in compare_to_grid(pl, g)) >= 0.95


def test_algorithm1_with_one_step_level(paper_setting: Setting) -> None:
    a1 = run_algorithm1(
        paper_setting, [0.245], NSGASettings(pop_size=20, n_gen=5), seed=1, **PAPER_BOUNDS
    )
    assert len(a1.fronts) == 1 and len(a1.fronts[0]) >= 1
