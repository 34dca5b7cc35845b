"""The lean operators (vopf_study.optimize.lean) give pymoo's results bit for bit."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from pymoo.core.duplicate import DefaultDuplicateElimination
from pymoo.core.individual import Individual
from pymoo.core.population import Population
from pymoo.core.problem import Problem
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding

from vopf_study import SEC_3_4, paper_figure2
from vopf_study.optimize.algorithms import NSGASettings, algorithm1, drive, plain_nsga2
from vopf_study.optimize.lean import (
    LeanDuplicateElimination,
    LeanPM,
    LeanRankAndCrowding,
    blank_individuals,
    cv_of,
    set_column,
    split_by_feasibility,
    x_of,
)
from vopf_study.optimize.problem import Setting, VOPFProblem, step_levels

R = 0.35
BOUNDS = {"lambda_bounds": (0.01, 0.99), "eta_bounds": (0.0, 6.0)}


@pytest.fixture(scope="module")
def setting() -> Setting:
    return Setting([paper_figure2()], R, 0.75 * R, SEC_3_4)


def _population(G: np.ndarray) -> Population:
    pop = Population.new("X", np.arange(3.0 * len(G)).reshape(len(G), 3))
    pop.set("F", np.ones((len(G), 2)), "G", G, "H", np.zeros((len(G), 0)))
    return pop


def _state(algo) -> tuple[np.ndarray, ...]:  # type: ignore[no-untyped-def]
    X, F, G = algo.pop.get("X", "F", "G")
    rank, crowd, born = algo.pop.get("rank", "crowding", "n_gen")
    return X, F, G, rank.astype(float), crowd.astype(float), born, algo.opt.get("X")


def _same(a: tuple[np.ndarray, ...], b: tuple[np.ndarray, ...]) -> None:
    for u, v in zip(a, b, strict=True):
        assert u.shape == v.shape
        np.testing.assert_array_equal(u, v)  # bit for bit, NaN and inf where they are


def test_columns_read_as_pymoo_reads_them() -> None:
    G = np.array([[-1.0, 0.0], [0.5, -2.0], [0.25, 0.25], [-0.0, -3.0], [2.0, 1.0]])
    pop = _population(G)
    np.testing.assert_array_equal(x_of(pop), pop.get("X"))
    np.testing.assert_array_equal(cv_of(pop), pop.get("CV"))
    np.testing.assert_array_equal(cv_of(pop) <= 0.0, pop.get("FEAS"))  # cv_eps 0
    assert cv_of(pop)[:, 0].tolist() == [0.0, 0.5, 0.5, 0.0, 3.0]
    feas, infeas = split_by_feasibility(pop)
    assert feas.tolist() == [0, 3]
    assert infeas.tolist() == [1, 2, 4]  # least violation first
    assert cv_of(Population.empty(0)).shape == (0, 1)


def test_cv_with_equality_constraints_is_pymoos_own() -> None:
    pop = _population(np.array([[0.5], [-1.0]]))
    pop.set("H", np.array([[0.3], [0.0]]))
    np.testing.assert_array_equal(cv_of(pop), pop.get("CV"))
    assert cv_of(pop)[:, 0].tolist() == pytest.approx([0.8 - 1e-4, 0.0])  # |h| beyond 1e-4


def test_set_column_gives_each_individual_its_own_row() -> None:
    pop = Population.empty(3)
    F = np.arange(6.0).reshape(3, 2)
    set_column(pop, "F", F)
    set_column(pop, "tag", np.array([7, 8, 9]))
    F[:] = -1.0  # the rows are copies
    assert pop.get("F").tolist() == [[0.0, 1.0], [2.0, 3.0], [4.0, 5.0]]
    assert pop.get("tag").tolist() == [7, 8, 9]
    set_column(pop, "H", np.zeros((3, 0)))
    assert [ind.H.shape for ind in pop] == [(0,)] * 3
    set_column(Population.empty(0), "F", np.zeros((0, 2)))  # nothing to set
    with pytest.raises(ValueError, match=r"set_column: 2 values of 'F' for a population of 3"):
        set_column(pop, "F", np.zeros((2, 2)))


def test_blank_individuals_are_what_individual_makes() -> None:
    a, b = blank_individuals(2)
    ref = Individual()
    assert a.__dict__.keys() == ref.__dict__.keys()
    for key, value in ref.__dict__.items():
        if isinstance(value, np.ndarray):
            assert a.__dict__[key].shape == value.shape
        else:
            assert a.__dict__[key] == value, key
    assert a.data is not b.data and a.evaluated is not b.evaluated
    a.data["rank"] = 0
    assert "rank" not in b.data


@pytest.mark.parametrize("n_ieq", [2, 0])
def test_rank_and_crowding_selects_as_pymoos(n_ieq: int) -> None:
    # 40 members, 12 feasible, 25 survive: the feasible ones by rank and crowding (a
    # front split at random), then the 13 least infeasible, in pymoo's order
    rng = np.random.default_rng(7)
    G = rng.uniform(-1.0, 1.0, (40, n_ieq))
    if n_ieq:
        G[:12] = -np.abs(G[:12])
        G[12:, 0] = np.abs(G[12:, 0]) + 1e-3
    pop = _population(G)
    pop.set("F", np.round(rng.uniform(0.0, 1.0, (40, 2)), 1))  # ties and several fronts
    problem = Problem(n_var=3, n_obj=2, n_ieq_constr=n_ieq)
    lean = LeanRankAndCrowding().do(
        problem, pop, n_survive=25, random_state=np.random.default_rng(3)
    )
    stock_pop = copy.deepcopy(pop)
    stock = RankAndCrowding().do(
        problem, stock_pop, n_survive=25, random_state=np.random.default_rng(3)
    )
    assert len(lean) == 25
    np.testing.assert_array_equal(lean.get("X"), stock.get("X"))
    np.testing.assert_array_equal(lean.get("rank"), stock.get("rank"))
    np.testing.assert_array_equal(lean.get("crowding"), stock.get("crowding"))
    if n_ieq:
        assert int((cv_of(lean) > 0.0).sum()) == 13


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
    pop, off = Population.new("X", X), Population.new("X", other)
    for args in ((), (off,)):
        lean = LeanDuplicateElimination().do(pop, *args, return_indices=True)
        stock = DefaultDuplicateElimination().do(pop, *args, return_indices=True)
        assert lean[1] == stock[1] and lean[2] == stock[2]
    _, _, dropped = LeanDuplicateElimination().do(pop, return_indices=True)
    assert {10, 11}.issubset(dropped) and not {12, 13, 14, 20, 21} & set(dropped)
    assert 30 in LeanDuplicateElimination().do(pop, off, return_indices=True)[2]


def test_lean_mutation_as_pymoos_in_place_or_on_a_copy() -> None:
    from pymoo.operators.mutation.pm import PM

    problem = Problem(n_var=3, n_obj=2, xl=0.0, xu=1.0)
    X = np.random.default_rng(5).uniform(0.0, 1.0, (30, 3))
    for inplace in (True, False):
        pop, ref = Population.new("X", X), Population.new("X", X)
        a = LeanPM(eta=20).do(problem, pop, inplace, random_state=np.random.default_rng(9))
        b = PM(eta=20).do(problem, ref, inplace, random_state=np.random.default_rng(9))
        np.testing.assert_array_equal(a.get("X"), b.get("X"))
        assert (a is pop) is inplace
        assert not np.array_equal(a.get("X"), X)  # some members mutated
        np.testing.assert_array_equal(pop.get("X"), a.get("X") if inplace else X)


def test_algorithm1_lean_is_pymoo_bit_for_bit(setting: Setting) -> None:
    problem = VOPFProblem(setting, step_levels(R, 3), **BOUNDS)
    settings = NSGASettings(pop_size=30, n_gen=8)
    lean = drive(algorithm1(settings), problem, settings.n_gen, seed=5)
    stock = drive(algorithm1(settings, lean=False), problem, settings.n_gen, seed=5)
    assert lean.evaluator.n_eval == stock.evaluator.n_eval
    _same(_state(lean), _state(stock))


def test_plain_nsga2_lean_is_pymoo_bit_for_bit(setting: Setting) -> None:
    problem = VOPFProblem(setting, [R], **BOUNDS)
    settings = NSGASettings(pop_size=24, n_gen=10)
    # the first population holds members that break the margin: the survival's split
    # into feasible and infeasible members is exercised
    first = drive(plain_nsga2(settings, 24), problem, 1, seed=3)
    assert 0 < int((cv_of(first.pop) > 0.0).sum()) < 24
    lean = drive(plain_nsga2(settings, 24), problem, settings.n_gen, seed=3)
    stock = drive(plain_nsga2(settings, 24, lean=False), problem, settings.n_gen, seed=3)
    assert lean.evaluator.n_eval == stock.evaluator.n_eval
    _same(_state(lean), _state(stock))


@pytest.mark.parametrize("name", ["zdt1", "tnk", "bnh"])
def test_lean_nsga2_on_pymoos_test_problems(name: str) -> None:
    # pymoo's own problems, with its default operators (the tnk and bnh constraints
    # leave part of each population infeasible)
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.problems import get_problem

    from vopf_study.optimize.lean import LeanNSGA2, LeanSBX

    problem = get_problem(name)
    lean = LeanNSGA2(
        pop_size=40,
        crossover=LeanSBX(eta=15, prob=0.9),
        mutation=LeanPM(eta=20),
        survival=LeanRankAndCrowding(),
        eliminate_duplicates=LeanDuplicateElimination(),
    )
    stock = NSGA2(pop_size=40)
    a = drive(lean, problem, 25, seed=4)
    b = drive(stock, problem, 25, seed=4)
    assert a.evaluator.n_eval == b.evaluator.n_eval
    _same(_state(a), _state(b))
