"""NSGA-II on columns (vopf_study.optimize.columns) gives pymoo's results bit for bit."""

from __future__ import annotations

import copy
import pickle

import numpy as np
import pytest
from _study_files import PAPER_BOUNDS, PAPER_R
from pymoo.core.duplicate import DefaultDuplicateElimination
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding

from vopf_study.optimize.algorithms import (
    NSGASettings,
    algorithm1,
    drive,
    plain_nsga2,
    rank_and_crowding_nsga2,
)
from vopf_study.optimize.checkpoint import dump_algorithm, load_algorithm
from vopf_study.optimize.columns import (
    RANK_UNSET,
    ColumnNSGA2,
    RankAndCrowdingSurvival,
    duplicates,
    violation,
)
from vopf_study.optimize.problem import Setting, VOPFProblem, step_levels


def _state(algo) -> tuple[np.ndarray, ...]:  # type: ignore[no-untyped-def]
    X, F, G, CV = algo.pop.get("X", "F", "G", "CV")
    rank, crowd = algo.pop.get("rank", "crowding")
    ranked = np.array([r is not None for r in rank])
    return (X, F, G, CV, ranked, rank[ranked].astype(float), crowd[ranked].astype(float))


def _same(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> None:
    for u, v in zip(a, b, strict=True):
        assert u.shape == v.shape
        np.testing.assert_array_equal(u, v)  # bit for bit, NaN and inf where they are


def test_violation_is_pymoos_cv() -> None:
    G = np.array([[-1.0, 0.0], [0.5, -2.0], [0.25, 0.25], [-0.0, -3.0], [2.0, 1.0]])
    pop = Population.new("X", np.zeros((5, 1)))
    pop.set("F", np.ones((5, 2)), "G", G, "H", np.zeros((5, 0)))
    np.testing.assert_array_equal(violation(G), pop.get("CV")[:, 0])
    assert violation(G).tolist() == [0.0, 0.5, 0.5, 0.0, 3.0]
    assert violation(np.zeros((3, 0))).tolist() == [0.0, 0.0, 0.0]


@pytest.mark.parametrize("n_ieq", [2, 0])
def test_rank_and_crowding_selects_as_pymoos(n_ieq: int) -> None:
    # 40 members, 12 feasible, 25 survive: the feasible ones by rank and crowding (a
    # front split at random), then the 13 least infeasible, in pymoo's order
    rng = np.random.default_rng(7)
    G = rng.uniform(-1.0, 1.0, (40, n_ieq))
    if n_ieq:
        G[:12] = -np.abs(G[:12])
        G[12:, 0] = np.abs(G[12:, 0]) + 1e-3
    X = np.arange(120.0).reshape(40, 3)
    F = np.round(rng.uniform(0.0, 1.0, (40, 2)), 1)  # ties and several fronts
    pop = Population.new("X", X)
    pop.set("F", F, "G", G, "H", np.zeros((40, 0)))
    problem = Problem(n_var=3, n_obj=2, n_ieq_constr=n_ieq)
    stock = RankAndCrowding().do(
        problem, copy.deepcopy(pop), n_survive=25, random_state=np.random.default_rng(3)
    )
    cv = violation(G) if n_ieq else None
    survivors, rank, crowd = RankAndCrowdingSurvival().select(
        X, F, cv, 25, np.random.default_rng(3)
    )
    assert len(survivors) == 25
    np.testing.assert_array_equal(X[survivors], stock.get("X"))
    ranked = rank[survivors] != RANK_UNSET
    stock_rank = stock.get("rank")
    assert ranked.tolist() == [r is not None for r in stock_rank]
    np.testing.assert_array_equal(rank[survivors][ranked], stock_rank[ranked].astype(int))
    np.testing.assert_array_equal(
        crowd[survivors][ranked], stock.get("crowding")[ranked].astype(float)
    )
    if n_ieq:
        assert int((violation(G[survivors]) > 0.0).sum()) == 13
        assert int(ranked.sum()) == 12  # the infeasible members are never ranked


def test_duplicates_are_pymoos() -> None:
    rng = np.random.default_rng(2)
    X = np.round(rng.uniform(0.0, 1.0, (60, 3)), 2)  # shared first coordinates
    X[10] = X[3]  # an exact duplicate of an earlier row
    X[4, 1] = 0.3
    X[11] = X[4]
    X[11, 1] = np.nextafter(0.3, 1.0)  # 5.6e-17 from row 4: within epsilon (1e-16)
    X[12] = X[5] + [0.0, 1e-15, 0.0]  # beyond epsilon
    X[13, 0] = X[14, 0] = np.nan  # never a duplicate, as pymoo's NaN distance
    X[20, 0] = X[21, 0]  # first coordinates equal, the rest not
    other = X[rng.choice(60, 8, replace=False)] + 0.0
    other[0] = X[30]
    other[1] = [np.nan, 0.5, 0.5]
    stock = DefaultDuplicateElimination()
    pop, off = Population.new("X", X), Population.new("X", other)
    within = stock._do(pop, None, np.full(60, False))
    against = stock._do(pop, off, np.full(60, False))
    np.testing.assert_array_equal(duplicates(X, None, 1e-16), within)
    np.testing.assert_array_equal(duplicates(X, other, 1e-16), against)
    dropped = set(np.flatnonzero(within))
    assert {10, 11}.issubset(dropped) and not {12, 13, 14, 20, 21} & dropped
    assert against[30]
    assert duplicates(X[:0], None, 1e-16).shape == (0,)
    assert not duplicates(X, X[:0], 1e-16).any()


def test_algorithm1_is_pymoo_bit_for_bit(paper_setting: Setting) -> None:
    problem = VOPFProblem(paper_setting, step_levels(PAPER_R, 3), **PAPER_BOUNDS)
    settings = NSGASettings(pop_size=30, n_gen=8)
    ours = drive(algorithm1(settings), problem, settings.n_gen, seed=5)
    stock = drive(algorithm1(settings, stock=True), problem, settings.n_gen, seed=5)
    assert isinstance(ours, ColumnNSGA2)
    assert ours.evaluator.n_eval == stock.evaluator.n_eval == 30 * 8
    assert ours.n_gen == stock.n_gen == 9
    _same(_state(ours), _state(stock))


def test_plain_nsga2_is_pymoo_bit_for_bit(paper_setting: Setting) -> None:
    problem = VOPFProblem(paper_setting, [PAPER_R], **PAPER_BOUNDS)
    settings = NSGASettings(pop_size=24, n_gen=10)
    # the first population holds members that break the margin: the survival's split
    # into feasible and infeasible members is exercised
    first = drive(plain_nsga2(settings, 24), problem, 1, seed=3)
    assert 0 < int((first.pop.get("CV") > 0.0).sum()) < 24
    ours = drive(plain_nsga2(settings, 24), problem, settings.n_gen, seed=3)
    stock = drive(plain_nsga2(settings, 24, stock=True), problem, settings.n_gen, seed=3)
    assert ours.evaluator.n_eval == stock.evaluator.n_eval
    _same(_state(ours), _state(stock))


@pytest.mark.parametrize("name", ["zdt1", "tnk", "bnh"])
def test_nsga2_on_pymoos_test_problems(name: str) -> None:
    # pymoo's own problems (the tnk and bnh constraints leave part of each population
    # infeasible; zdt1 has none, and 30 variables)
    from pymoo.operators.sampling.rnd import FloatRandomSampling
    from pymoo.problems import get_problem

    problem = get_problem(name)
    settings = NSGASettings(pop_size=40)
    ours = drive(rank_and_crowding_nsga2(settings, 40, FloatRandomSampling()), problem, 25, 4)
    stock = drive(
        rank_and_crowding_nsga2(settings, 40, FloatRandomSampling(), stock=True), problem, 25, 4
    )
    assert ours.evaluator.n_eval == stock.evaluator.n_eval
    _same(_state(ours), _state(stock))


def test_a_pickled_run_carries_on_as_the_uninterrupted_one(paper_setting: Setting) -> None:
    problem = VOPFProblem(paper_setting, step_levels(PAPER_R, 3), **PAPER_BOUNDS)
    settings = NSGASettings(pop_size=30, n_gen=8)
    whole = drive(algorithm1(settings), problem, 8, seed=2)
    half = algorithm1(settings).setup(problem, termination=("n_gen", 8), seed=2)
    for _ in range(4):
        half.next()
    data = dump_algorithm(half)
    assert b"PackedScenes" not in data  # the problem travels as a reference
    resumed = load_algorithm(data, problem)
    while resumed.has_next():
        resumed.next()
    _same(_state(resumed), _state(whole))
    assert pickle.loads(pickle.dumps(whole.pop)).X.tolist() == whole.pop.X.tolist()


def test_bad_setup_is_refused(paper_setting: Setting) -> None:
    algo = algorithm1(NSGASettings(pop_size=10, n_gen=2))
    with pytest.raises(RuntimeError, match=r"call `setup\(problem, \.\.\.\)` before `next\(\)`"):
        algo.next()
    problem = VOPFProblem(paper_setting, [PAPER_R], **PAPER_BOUNDS)
    with pytest.raises(ValueError, match=r"termination must be \('n_gen', n\); got 'time'"):
        algo.setup(problem, termination=("time", 2), seed=1)
    with pytest.raises(KeyError, match=r"no column 'Z'"):
        drive(algo, problem, 1, seed=1).pop.get("Z")
