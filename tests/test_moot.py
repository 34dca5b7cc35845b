"""Which children a survival can say are *moot if infeasible* before they are evaluated:
for those, whatever objectives and violation an infeasible child gets, the survivors are
the same (the property a race's early drop relies on, Setting.race)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from vopf_study.optimize.algorithms import StepNichedSurvival, shares
from vopf_study.optimize.columns import RankAndCrowdingSurvival

SURVIVALS = {
    "step-niched": StepNichedSurvival(),
    "step-niched, objectives": StepNichedSurvival(crowding="objectives"),
    "rank-and-crowding": RankAndCrowdingSurvival(),
}


def _population(seed: int, n_parents: int, n_children: int, n_levels: int, feasible: float):
    rng = np.random.default_rng(seed)
    n = n_parents + n_children
    X = np.column_stack(
        [rng.random(n), rng.random(n) * 0.5, rng.integers(0, n_levels, n).astype(float)]
    )
    F = rng.random((n, 2)) * 10.0
    cv = np.where(rng.random(n) < feasible, 0.0, rng.random(n) + 1e-3)
    return rng, X, F, cv


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**31 - 1),
    n_parents=st.integers(4, 40),
    n_children=st.integers(1, 40),
    n_levels=st.integers(1, 5),
    feasible=st.floats(0.2, 1.0),
    places=st.floats(0.1, 1.0),
    name=st.sampled_from(sorted(SURVIVALS)),
)
def test_an_infeasible_moot_child_cannot_change_the_survivors(
    seed, n_parents, n_children, n_levels, feasible, places, name
):
    survival = SURVIVALS[name]
    rng, X, F, cv = _population(seed, n_parents, n_children, n_levels, feasible)
    n_survive = max(1, round(places * n_parents))
    moot = survival.moot(X[:n_parents], cv[:n_parents], X[n_parents:], n_survive)
    assert moot.shape == (n_children,) and moot.dtype == bool
    survivors, _, _ = survival.select(X, F, cv, n_survive, np.random.default_rng(seed))
    # give every infeasible moot child other objectives and another violation (any > 0)
    changed = np.flatnonzero(moot & (cv[n_parents:] > 0.0)) + n_parents
    F2, cv2 = F.copy(), cv.copy()
    F2[changed] = rng.random((changed.size, 2)) * 0.01  # would dominate everything
    cv2[changed] = rng.random(changed.size) * 1e-6 + 1e-9  # the least violation of all
    again, _, _ = survival.select(X, F2, cv2, n_survive, np.random.default_rng(seed))
    np.testing.assert_array_equal(again, survivors)
    assert not np.isin(changed, survivors).any()


def test_step_niched_moot_is_per_level_against_its_share():
    # parents: level 0 all feasible (4), level 1 one feasible of 4; children: 2 per level
    X = np.column_stack([np.linspace(0.1, 0.9, 12), np.ones(12), np.repeat([0.0, 1.0], 6)])
    X = X[[0, 1, 2, 3, 6, 7, 8, 9, 4, 5, 10, 11]]  # the parents first, then the children
    cv = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.2, 0.1])
    assert shares(8, [6, 6]).tolist() == [4, 4]
    moot = StepNichedSurvival().moot(X[:8], cv, X[8:], 8)
    assert moot.tolist() == [True, True, False, False]
    # with fewer places the single feasible parent of level 1 fills its share too
    assert StepNichedSurvival().moot(X[:8], cv, X[8:], 2).tolist() == [True] * 4
    assert StepNichedSurvival().moot(X[:8], cv, X[:0], 8).shape == (0,)


def test_rank_and_crowding_moot_once_the_feasible_parents_fill_the_places():
    X = np.zeros((6, 2))
    cv = np.array([0.0, 0.0, 0.0, 0.5, 0.0, 0.1])
    assert RankAndCrowdingSurvival().moot(X, cv, np.zeros((3, 2)), 4).tolist() == [True] * 3
    assert RankAndCrowdingSurvival().moot(X, cv, np.zeros((3, 2)), 5).tolist() == [False] * 3
