"""The pymoo Problem, the step-level repair and sampling, and Algorithm 1's survival."""

from __future__ import annotations

import numpy as np
import pytest
from pymoo.core.population import Population

from vopf_study import SEC_3_4, paper_figure2
from vopf_study.engine import rollout as rollout_mod
from vopf_study.optimize.algorithms import StepNichedSurvival, non_dominated, shares
from vopf_study.optimize.problem import (
    Setting,
    StepIndexRepair,
    StratifiedSampling,
    VOPFProblem,
    step_levels,
)

R = 0.35


@pytest.fixture(scope="module")
def setting() -> Setting:
    return Setting([paper_figure2()], R, 0.75 * R, SEC_3_4)


def test_step_levels_are_the_papers_ten() -> None:
    np.testing.assert_allclose(step_levels(0.35), 0.035 * np.arange(1, 11), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="n_levels"):
        step_levels(0.35, 0)


def test_failing_rollouts_are_infeasible_with_finite_objectives(setting: Setting) -> None:
    problem = VOPFProblem(setting, step_levels(R))
    # lam = 0.05 pushes the robot into the obstacle; lam = 0.9, eta = 5 reaches the goal.
    X = np.array([[0.05, 1.0, 3.0], [0.9, 5.0, 3.0], [0.5, 0.0, 0.0], [0.95, 5.7, 9.0]])
    out = problem.evaluate(X, return_as_dictionary=True)
    status = setting.evaluate(problem.params(X)).status[:, 0]
    assert list(status) == [1, 0, 1, 0]  # collision, reached, collision, reached
    assert np.all(np.isfinite(out["F"]))
    assert out["F"].shape == (4, 2)
    np.testing.assert_array_equal(out["G"][:, 0] > 0, [True, False, True, False])
    assert out["G"][0, 0] == 1.0


def test_objectives_match_the_batch_kernel(setting: Setting) -> None:
    problem = VOPFProblem(setting, step_levels(R))
    X = np.array([[0.9, 5.0, 6.0], [0.95, 5.7, 2.0]])
    out = problem.evaluate(X, return_as_dictionary=True)
    ref = setting.evaluate(np.array([[0.9, 5.0, 0.245], [0.95, 5.7, 0.105]]))
    np.testing.assert_allclose(out["F"][:, 0], ref.d[:, 0], rtol=1e-15)
    np.testing.assert_allclose(out["F"][:, 1], ref.alphapath[:, 0], rtol=1e-15)


def test_one_batch_call_per_population(setting: Setting, monkeypatch: pytest.MonkeyPatch) -> None:
    calls = []
    real = rollout_mod.kernel.evaluate_batch

    def counting(params, *args):  # type: ignore[no-untyped-def]
        calls.append(params.shape[0])
        return real(params, *args)

    monkeypatch.setattr(rollout_mod.kernel, "evaluate_batch", counting)
    problem = VOPFProblem(setting, step_levels(R))
    X = StratifiedSampling().do(problem, 50, random_state=np.random.default_rng(0)).get("X")
    problem.evaluate(X)
    assert calls == [50]


def test_two_variable_problem_for_one_step_level(setting: Setting) -> None:
    problem = VOPFProblem(setting, [0.245])
    assert problem.n_var == 2
    out = problem.evaluate(np.array([[0.9, 5.0]]), return_as_dictionary=True)
    full = VOPFProblem(setting, step_levels(R)).evaluate(
        np.array([[0.9, 5.0, 6.0]]), return_as_dictionary=True
    )
    np.testing.assert_array_equal(out["F"], full["F"])


def test_bounds_are_checked(setting: Setting) -> None:
    with pytest.raises(ValueError, match="lambda_bounds"):
        VOPFProblem(setting, [0.1], lambda_bounds=(0.0, 1.0))
    with pytest.raises(ValueError, match="eta_bounds"):
        VOPFProblem(setting, [0.1], eta_bounds=(3.0, 1.0))
    with pytest.raises(ValueError, match=r"step_sizes\[1\]"):
        VOPFProblem(setting, [0.1, -0.2])


def test_repair_rounds_only_the_step_level(setting: Setting) -> None:
    problem = VOPFProblem(setting, step_levels(R))
    X = np.array([[0.123, 4.56, 2.4], [0.5, 1.5, 8.7], [0.5, 1.5, 9.6]])
    Y = StepIndexRepair()._do(problem, X)
    np.testing.assert_array_equal(Y[:, :2], X[:, :2])
    np.testing.assert_array_equal(Y[:, 2], [2.0, 9.0, 9.0])


def test_sampling_deals_every_level_evenly(setting: Setting) -> None:
    problem = VOPFProblem(setting, step_levels(R), eta_bounds=(0.0, 6.0))
    X = StratifiedSampling().do(problem, 100, random_state=np.random.default_rng(1)).get("X")
    assert np.bincount(X[:, 2].astype(int), minlength=10).tolist() == [10] * 10
    assert X[:, 0].min() >= 0.01 and X[:, 0].max() <= 0.99
    assert X[:, 1].min() >= 0.0 and X[:, 1].max() <= 6.0


def test_shares_water_fill() -> None:
    assert shares(10, [5, 5, 5]).tolist() == [4, 3, 3]
    assert shares(10, [1, 20, 20]).tolist() == [1, 5, 4]
    assert shares(10, [0, 3, 3]).tolist() == [0, 3, 3]
    assert shares(6, [2, 2, 2, 2]).tolist() == [2, 2, 1, 1]


def test_survival_keeps_an_equal_share_of_every_level() -> None:
    rng = np.random.default_rng(2)
    n = 60
    X = np.column_stack([rng.random(n), rng.random(n) * 6, np.repeat([0.0, 1.0, 2.0], 20)])
    # level 0 dominates everything else: a global rank-and-crowding would keep it alone
    F = rng.random((n, 2)) + np.repeat([0.0, 5.0, 10.0], 20)[:, None]
    G = np.zeros((n, 1))
    G[25:30] = 1.0  # five infeasible members of level 1
    pop = Population.new("X", X, "F", F, "G", G, "CV", G.copy())
    surv = StepNichedSurvival().do(None, pop, n_survive=30, random_state=rng)
    lv = surv.get("X")[:, 2].astype(int)
    assert np.bincount(lv).tolist() == [10, 10, 10]
    kept = surv.get("CV")[:, 0]
    assert np.all(kept[lv == 1] == 0.0)  # 15 feasible members of level 1 fill its 10 places
    # within each level the survivors include that level's non-dominated set
    for k in range(3):
        idx = np.flatnonzero((X[:, 2] == k) & (G[:, 0] == 0))
        nd = idx[non_dominated(F[idx])]
        assert set(map(tuple, X[nd])) <= set(map(tuple, surv.get("X")[lv == k]))


def test_survival_fills_a_level_with_its_least_infeasible() -> None:
    X = np.column_stack([np.linspace(0.1, 0.9, 8), np.ones(8), np.repeat([0.0, 1.0], 4)])
    F = np.ones((8, 2))
    G = np.array([[0.0], [0.0], [0.0], [0.0], [0.9], [0.2], [0.5], [0.7]])
    pop = Population.new("X", X, "F", F, "G", G, "CV", G.copy())
    surv = StepNichedSurvival().do(None, pop, n_survive=4, random_state=np.random.default_rng(0))
    lv = surv.get("X")[:, 2]
    assert sorted(surv.get("CV")[lv == 1.0, 0].tolist()) == [0.2, 0.5]


def test_non_dominated_drops_duplicates_and_dominated() -> None:
    F = np.array([[1.0, 3.0], [2.0, 2.0], [1.0, 3.0], [3.0, 3.0], [3.0, 1.0]])
    assert non_dominated(F).tolist() == [0, 1, 4]


def test_crowding_distance_is_pymoos() -> None:
    from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance

    from vopf_study.optimize.algorithms import crowding_distance

    rng = np.random.default_rng(0)
    for _ in range(300):
        n, m = int(rng.integers(1, 30)), int(rng.integers(1, 4))
        F = np.round(rng.random((n, m)) * rng.integers(1, 6), 1)  # ties and equal columns
        np.testing.assert_allclose(crowding_distance(F), calc_crowding_distance(F), rtol=1e-12)


def test_niche_tournament_rules() -> None:
    from vopf_study.optimize.algorithms import niche_tournament

    n = 6
    X = np.zeros((n, 3))
    G = np.array([[0.0], [0.0], [0.0], [0.5], [0.2], [0.0]])
    pop = Population.new("X", X, "F", np.zeros((n, 2)), "G", G, "CV", G.copy())
    for i, (rank, crowd) in enumerate([(0, 1.0), (1, 9.0), (0, 2.0), (0, 9.0), (0, 9.0), (0, 2.0)]):
        pop[i].data["rank"], pop[i].data["crowding"] = rank, crowd
    P = np.array([[0, 1], [1, 0], [0, 2], [3, 4], [4, 0], [2, 5], [2, 5]])
    w = niche_tournament(pop, P, random_state=np.random.default_rng(3))[:, 0]
    assert w[:6].tolist() == [0, 0, 2, 4, 0, w[5]]  # rank, rank, crowding, CV, feasible first
    assert w[5] in (2, 5)  # a full tie: a coin toss


def test_results_do_not_depend_on_numba_threads(setting: Setting) -> None:
    import numba

    from vopf_study.optimize.problem import SERIAL_BELOW

    rng = np.random.default_rng(4)
    for m in (50, SERIAL_BELOW + 10):  # one thread below the threshold, the pool above
        P = np.column_stack([0.01 + 0.98 * rng.random(m), 6 * rng.random(m), np.full(m, 0.245)])
        before = numba.get_num_threads()
        a = setting.evaluate(P)
        assert numba.get_num_threads() == before  # restored
        numba.set_num_threads(1)
        try:
            b = setting.evaluate(P)
        finally:
            numba.set_num_threads(before)
        for name in ("d", "alphapath", "min_safe", "status", "moves"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
