"""pymoo 0.6.2's NSGA-II operators with their per-generation overhead taken out.

pymoo reads and writes a population through ``Population.get`` and
``Population.set``, which call ``Individual.get`` / ``Individual.set`` per key
and individual; these test ``hasattr`` first, which for ``CV`` and ``FEAS``
evaluates the property twice. In the paper's section 3.4 study (per robot,
Algorithm 1 at population 800 and ten per-level runs of 80, 145 generations
each) that bookkeeping took over half the run and the rollouts under a tenth
(``py-spy`` of ``vopf run studies/paper_3_4.toml``, docs/performance.md).

Each class here is the pymoo class of the same role with the same arithmetic, in
the same order, on the same random draws; only the reads and writes go straight
to the individuals' attributes. The fronts are therefore the same bit for bit
(``tests/test_lean.py`` runs both on the same problem and seed). pymoo is pinned
(``pymoo==0.6.2`` in pyproject.toml) because these follow its code.
"""

from __future__ import annotations

import copy
from typing import Any

import numpy as np
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.duplicate import DefaultDuplicateElimination
from pymoo.core.evaluator import Evaluator
from pymoo.core.individual import Individual
from pymoo.core.population import Population
from pymoo.core.repair import Repair
from pymoo.core.variable import get
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.survival.rank_and_crowding import RankAndCrowding
from pymoo.util import default_random_state
from pymoo.util.misc import cdist
from pymoo.util.randomized_argsort import randomized_argsort

# --- plain functions: a population's columns, read and written directly ---------------


def x_of(pop: Any) -> np.ndarray:
    """The decision variables of ``pop``, one row per individual (``pop.get("X")``)."""
    return np.array([ind.X for ind in pop])


def cv_of(pop: Any) -> np.ndarray:
    """pymoo's constraint violation, shape (n, 1), for the whole population at once.

    ``pop.get("CV")`` under pymoo's default constraint configuration (which vopf
    never changes): the sum of ``max(0, g)`` over the inequality constraints,
    plus nothing for the (absent) equality constraints. pymoo computes it per
    individual with half a dozen numpy calls, the cost of a whole rollout batch
    at the sizes of the paper's studies. With equality constraints, or constraint
    rows of unequal length, each individual's own ``CV`` is read instead.
    """
    if len(pop) == 0:
        return np.zeros((0, 1))
    G = [ind.G for ind in pop]
    if any(len(ind.H) for ind in pop) or len({len(g) for g in G}) != 1:
        return np.array([ind.CV for ind in pop])
    G = np.asarray(G, dtype=np.float64)
    if G.shape[1] == 0:
        return np.zeros((len(pop), 1))
    return (np.maximum(0.0, G - 0.0).sum(axis=1) + 0.0)[:, None]  # constr_to_cv, calc_cv


def split_by_feasibility(pop: Any) -> tuple[np.ndarray, np.ndarray]:
    """Indices of the feasible members and of the infeasible ones, least violation first.

    ``pymoo.core.survival.split_by_feasibility(pop, sort_infeas_by_cv=True)``.
    """
    cv = cv_of(pop)
    feasible = cv <= 0.0
    feas = np.where(feasible)[0]
    infeas = np.where(~feasible)[0]
    return feas, infeas[np.argsort(cv[infeas, 0])]


def set_x(individuals: Any, X: np.ndarray) -> None:
    """Each individual's ``X`` to its own copy of a row of ``X`` (``pop.set("X", X)``)."""
    for ind, x in zip(individuals, X, strict=True):
        ind.X = x.copy() if isinstance(x, np.ndarray) and not x.flags["OWNDATA"] else x


def set_column(pop: Any, key: str, values: Any) -> None:
    """Each individual's ``key`` to its own row of ``values`` (``pop.set(key, values)``)."""
    if not (hasattr(values, "__len__") and not isinstance(values, str)):
        for ind in pop:
            ind.set(key, values)
        return
    if len(values) != len(pop):
        raise ValueError(
            f"set_column: {len(values)} values of {key!r} for a population of {len(pop)}"
        )
    if isinstance(values, np.ndarray) and values.ndim >= 2 and key in _ARRAYS:
        if len(values) and values[0].size == 0:  # no such constraints: one empty row
            empty = values[0].copy()
            for ind in pop:
                setattr(ind, key, empty)
            return
        for ind, row in zip(pop, values, strict=True):  # a row of a 2-d array is a view
            setattr(ind, key, row.copy())
        return
    for ind, v in zip(pop, values, strict=True):
        ind.set(key, v.copy() if isinstance(v, np.ndarray) and not v.flags["OWNDATA"] else v)


_ARRAYS = frozenset({"X", "F", "G", "H"})  # Individual's properties (Individual.set: setattr)
_TEMPLATE = Individual()


def blank_individuals(n: int) -> Population:
    """``Population.empty(n)``: ``n`` new individuals as ``Individual()`` makes them.

    Each gets the attributes of one template individual, with its own ``data``
    dict and ``evaluated`` set; the empty arrays and the default constraint
    configuration (which nothing changes) are shared. ``Individual()`` builds
    both afresh for every individual, several microseconds each.
    """
    state = _TEMPLATE.__dict__
    individuals = []
    for _ in range(int(n)):
        ind = object.__new__(Individual)
        ind.__dict__.update(state)
        ind.data = {}
        ind.evaluated = set()
        individuals.append(ind)
    return Population.__new__(Population, individuals)


# --- the operators -------------------------------------------------------------------


class LeanDuplicateElimination(DefaultDuplicateElimination):
    """pymoo's default duplicate elimination: a row within ``epsilon`` of an earlier row
    of the same population, or of any row of another, is a duplicate.

    pymoo computes the whole distance matrix (1,001 by 1,801 at population 800).
    Here only the pairs that can lie within ``epsilon`` get a distance: pairs
    whose every coordinate differs by at most 2 ``epsilon`` (a necessary condition,
    found by a binary search on the first coordinate, sorted), through pymoo's own
    ``cdist``, so that every decision is pymoo's.
    """

    def __init__(self, epsilon: float = 1e-16) -> None:
        super().__init__(epsilon=epsilon, func=x_of)

    def _do(self, pop: Any, other: Any, is_duplicate: np.ndarray) -> np.ndarray:
        X = x_of(pop).astype(float)
        Y = X if other is None else x_of(other).astype(float)
        if X.ndim != 2 or Y.ndim != 2 or len(X) == 0 or len(Y) == 0:
            return super()._do(pop, other, is_duplicate)  # type: ignore[no-any-return]
        rows, cols = _near_pairs(X, Y, 2.0 * self.epsilon, triangle=other is None)
        if rows.size == 0:
            return is_duplicate
        starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
        for a, b in zip(starts, [*starts[1:], rows.size], strict=True):  # rows ascend
            i = rows[a]
            if np.any(cdist(X[i : i + 1], Y[cols[a:b]]) <= self.epsilon):  # NaN: never
                is_duplicate[i] = True
        return is_duplicate


def _near_pairs(
    X: np.ndarray, Y: np.ndarray, w: float, *, triangle: bool
) -> tuple[np.ndarray, np.ndarray]:
    """Index pairs (i, j), i ascending, with |X[i, k] - Y[j, k]| <= w for every k (and
    j < i if ``triangle``)."""
    order = np.argsort(Y[:, 0], kind="stable")
    y0 = Y[order, 0]
    lo = np.searchsorted(y0, X[:, 0] - w, side="left")
    hi = np.searchsorted(y0, X[:, 0] + w, side="right")
    count = np.maximum(hi - lo, 0)
    rows = np.repeat(np.arange(len(X)), count)
    cols = order[np.repeat(lo - (np.cumsum(count) - count), count) + np.arange(int(count.sum()))]
    near = np.all(np.abs(X[rows] - Y[cols]) <= w, axis=1)
    if triangle:
        near &= cols < rows
    return rows[near], cols[near]


class LeanRankAndCrowding(RankAndCrowding):
    """NSGA-II's survival: feasible members by rank and crowding, then the least infeasible.

    pymoo's ``Survival.do`` splits by feasibility before ``RankAndCrowding._do``;
    here ``_do`` does both, reading the columns once.
    """

    def __init__(self) -> None:
        super().__init__()
        self.filter_infeasible = False  # done in _do

    def _do(  # type: ignore[override]
        self,
        problem: Any,
        pop: Any,
        *args: Any,
        random_state: Any = None,
        n_survive: int | None = None,
        **kwargs: Any,
    ) -> Population:
        n = len(pop) if n_survive is None else int(n_survive)
        if not problem.has_constraints():
            return self._rank_and_crowd(pop, n, random_state)
        feas, infeas = split_by_feasibility(pop)
        if len(feas) == 0:
            survivors = Population()
        else:
            survivors = self._rank_and_crowd(pop[feas], min(len(feas), n), random_state)
        if n - len(survivors) > 0:
            survivors = Population.merge(survivors, pop[infeas[: n - len(survivors)]])
        return survivors

    def _rank_and_crowd(self, pop: Any, n_survive: int, random_state: Any) -> Population:
        F = np.array([ind.F for ind in pop]).astype(float, copy=False)
        survivors: list[int] = []
        fronts = self.nds.do(F, n_stop_if_ranked=n_survive)
        for k, front in enumerate(fronts):
            keep = np.arange(len(front))
            if len(survivors) + len(keep) > n_survive:
                n_remove = len(survivors) + len(front) - n_survive
                crowding = self.crowding_func.do(F[front, :], n_remove=n_remove)
                keep = randomized_argsort(
                    crowding, order="descending", method="numpy", random_state=random_state
                )[:-n_remove]
            else:
                crowding = self.crowding_func.do(F[front, :], n_remove=0)
            for j, i in enumerate(front):
                pop[i].data["rank"] = k
                pop[i].data["crowding"] = crowding[j]
            survivors.extend(front[keep])
        return pop[survivors]  # type: ignore[no-any-return]


class LeanSBX(SBX):
    """Simulated binary crossover (pymoo's ``SBX`` and ``Crossover.do``)."""

    @default_random_state
    def do(
        self,
        problem: Any,
        pop: Any,
        parents: Any = None,
        *args: Any,
        random_state: Any = None,
        **kwargs: Any,
    ) -> Population:
        if parents is not None:
            pop = [pop[mating] for mating in parents]
        n_parents, n_offsprings = self.n_parents, self.n_offsprings
        n_matings, n_var = len(pop), problem.n_var
        X = np.swapaxes(np.array([[parent.X for parent in mating] for mating in pop]), 0, 1)
        if self.vtype is not None:
            X = X.astype(self.vtype)
        Xp = np.empty(shape=(n_offsprings, n_matings, n_var), dtype=X.dtype)
        prob = get(self.prob, size=n_matings)
        cross = random_state.random(n_matings) < prob
        if np.any(cross):
            Q = self._do(problem, X, *args, random_state=random_state, **kwargs)
            Xp[:, cross] = Q[:, cross]
        for k in np.flatnonzero(~cross):
            if n_offsprings < n_parents:
                s: Any = random_state.choice(np.arange(n_parents), size=n_offsprings, replace=False)
            elif n_offsprings == n_parents:
                s = np.arange(n_parents)
            else:
                s = []
                while len(s) < n_offsprings:
                    s.extend(random_state.permutation(n_parents))
                s = s[:n_offsprings]
            Xp[:, k] = np.copy(X[s, k])
        Xp = Xp.reshape(-1, X.shape[-1])
        off = blank_individuals(len(Xp))
        set_x(off, Xp)
        return off


class LeanPM(PM):
    """Polynomial mutation (pymoo's ``PM`` and ``Mutation.do``)."""

    @default_random_state
    def do(
        self,
        problem: Any,
        pop: Any,
        inplace: bool = True,
        *args: Any,
        random_state: Any = None,
        **kwargs: Any,
    ) -> Any:
        if not inplace:
            pop = copy.deepcopy(pop)
        Xp = self._do(problem, x_of(pop), *args, random_state=random_state, **kwargs)
        mut = random_state.random(size=len(pop)) <= get(self.prob, size=len(pop))
        set_x(pop[mut], Xp[mut])
        return pop


class LeanEvaluator(Evaluator):
    """pymoo's evaluator: the problem's outputs written to the individuals directly."""

    def _eval(self, problem: Any, pop: Any, evaluate_values_of: Any, **kwargs: Any) -> None:
        out = problem.evaluate(
            x_of(pop), return_values_of=evaluate_values_of, return_as_dictionary=True, **kwargs
        )
        for key, val in out.items():
            if val is not None:
                set_column(pop, key, val)
        keys = out.keys()
        for ind in pop:
            ind.evaluated.update(keys)


class LeanNoRepair(Repair):
    """No repair: pymoo's ``NoRepair`` writes every member's ``X`` back as a copy of
    itself; this one leaves the population as it is (the same values)."""

    def do(self, problem: Any, pop: Any, **kwargs: Any) -> Any:
        return pop


class LeanRepair(Repair):
    """A repair whose :meth:`_do` maps the matrix of ``X`` (pymoo's ``Repair``), written
    back to the members directly."""

    def do(self, problem: Any, pop: Any, **kwargs: Any) -> Any:
        X = x_of(pop)
        if self.vtype is not None:
            X = X.astype(self.vtype)
        set_x(pop, self._do(problem, X, **kwargs))
        return pop


class LeanNSGA2(NSGA2):
    """pymoo's NSGA-II with :class:`LeanEvaluator`; its optimum (the first front, or the
    least infeasible) read directly."""

    def __init__(self, **kwargs: Any) -> None:
        kwargs.setdefault("evaluator", LeanEvaluator())
        super().__init__(**kwargs)

    def infill(self) -> Population | None:
        """pymoo's ``Algorithm.infill``: the children, each marked with the generation."""
        if self.problem is None:
            raise RuntimeError("LeanNSGA2: call `setup(problem)` before `next()`")
        if not self.is_initialized:
            self._initialize()
            infills = self._initialize_infill()
        else:
            infills = self._infill()
        if infills is not None:
            for ind in infills:  # Individual.set of a key that is no attribute: its data
                ind.data["n_gen"] = self.n_iter
                ind.data["n_iter"] = self.n_iter
        return infills  # type: ignore[no-any-return]

    def _set_optimum(self, **kwargs: Any) -> None:
        cv = cv_of(self.pop)
        if not np.any(cv <= 0.0):
            self.opt = self.pop[[np.argmin(cv)]]
        else:
            rank = np.array([ind.data.get("rank") for ind in self.pop])
            self.opt = self.pop[rank == 0]


__all__ = [
    "LeanDuplicateElimination",
    "LeanEvaluator",
    "LeanNSGA2",
    "LeanNoRepair",
    "LeanPM",
    "LeanRankAndCrowding",
    "LeanRepair",
    "LeanSBX",
    "blank_individuals",
    "cv_of",
    "set_column",
    "set_x",
    "split_by_feasibility",
    "x_of",
]
