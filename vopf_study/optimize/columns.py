"""NSGA-II's generation loop on arrays: pymoo 0.6.2's algorithm without its objects.

pymoo keeps a population as one ``Individual`` object per member and moves
members between its operators as ``Population`` objects; at the sizes of the
paper's studies (ten per-level runs of 80 members, 145 generations each) that
bookkeeping costs about ten times the rollouts themselves (``py-spy``,
docs/performance.md). Here the population is a set of columns (X, F, G, the
constraint violation, the rank and crowding that the tournament reads), and one
:meth:`ColumnNSGA2.next` does what pymoo's ``NSGA2.next`` does, in its order,
on the same random draws:

1. the first generation: the sampling's ``_do``, the repair, duplicate
   elimination within the sample, the evaluation, and the survival of all of it
   (pymoo's ``advance_after_initial_infill``);
2. every later one: pymoo's infill loop (``InfillCriterion.do``): binary
   tournaments on random permutations, SBX's and polynomial mutation's own
   ``_do`` (pymoo's operators do the arithmetic), the repair, duplicate
   elimination against the batch, the population and the children so far,
   until ``pop_size`` children are found or 100 rounds have passed; then the
   evaluation of the children and the survival of parents and children.

The survivals are :class:`~vopf_study.optimize.algorithms.StepNichedSurvival`'s
and pymoo's rank and crowding, as functions of the columns. The results are
pymoo's bit for bit: ``tests/test_columns.py`` runs both on the same problems
and seeds and compares the final populations, and the studies' fronts are the
same bytes. pymoo is pinned (``pymoo==0.6.2``) because this follows its code.

A :class:`ColumnNSGA2` answers what vopf's callers read of a pymoo algorithm
(``setup``, ``has_next``, ``next``, ``n_gen``, ``pop.get``,
``evaluator.n_eval``, ``termination.n_max_gen``), so that
:class:`~vopf_study.optimize.checkpoint.Checkpoint` drives and pickles either.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
from pymoo.core.variable import get
from pymoo.operators.survival.rank_and_crowding.metrics import get_crowding_function
from pymoo.util.misc import cdist
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

RANK_UNSET = np.iinfo(np.int64).max // 2  # the rank of a member no survival ranked
Repair = Callable[[Any, np.ndarray], np.ndarray]  # (problem, X) -> X

# --- plain functions on the columns ---------------------------------------------------


def violation(G: np.ndarray) -> np.ndarray:
    """pymoo's constraint violation of inequality constraints ``G`` (n, k): shape (n,).

    The sum of ``max(0, g)`` (pymoo's default constraint configuration, which vopf
    never changes); zero without constraints.
    """
    G = np.asarray(G, dtype=np.float64)
    if G.ndim != 2 or G.shape[1] == 0:
        return np.zeros(len(G))
    return np.maximum(0.0, G - 0.0).sum(axis=1) + 0.0  # pymoo's constr_to_cv, calc_cv


def near_pairs(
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


def duplicates(X: np.ndarray, Y: np.ndarray | None, epsilon: float) -> np.ndarray:
    """pymoo's default duplicate test: row i of ``X`` within ``epsilon`` (Euclidean) of an
    earlier row of ``X`` (``Y`` None) or of any row of ``Y``; a boolean per row.

    pymoo computes the whole distance matrix; only pairs whose every coordinate
    differs by at most 2 ``epsilon`` (a necessary condition) get a distance here,
    through pymoo's own ``cdist``, so every decision is pymoo's. NaN is never a
    duplicate.
    """
    X = np.asarray(X, dtype=float)
    Z = X if Y is None else np.asarray(Y, dtype=float)
    out = np.zeros(len(X), dtype=bool)
    if len(X) == 0 or len(Z) == 0:
        return out
    rows, cols = near_pairs(X, Z, 2.0 * epsilon, triangle=Y is None)
    if rows.size == 0:
        return out
    starts = np.flatnonzero(np.r_[True, rows[1:] != rows[:-1]])
    for a, b in zip(starts, [*starts[1:], rows.size], strict=True):  # rows ascend
        i = rows[a]
        if np.any(cdist(X[i : i + 1], Z[cols[a:b]]) <= epsilon):
            out[i] = True
    return out


def tournament(
    P: np.ndarray, cv: np.ndarray, rank: np.ndarray, crowd: np.ndarray, rng: Any
) -> np.ndarray:
    """Winners of the binary tournaments ``P`` (pairs of member indices), one per row.

    pymoo's NSGA-II rules: if either is infeasible, the smaller constraint
    violation wins; else the smaller rank, then the larger crowding distance; a
    tie is a coin toss (one draw per pair, always drawn).
    """
    a, b = P[:, 0], P[:, 1]
    winner = np.where(rng.random(len(a)) < 0.5, a, b)
    feasible = (cv[a] <= 0.0) & (cv[b] <= 0.0)
    by = feasible & (crowd[a] != crowd[b])
    winner = np.where(by, np.where(crowd[a] > crowd[b], a, b), winner)
    by = feasible & (rank[a] != rank[b])
    winner = np.where(by, np.where(rank[a] < rank[b], a, b), winner)
    by = ~feasible & (cv[a] != cv[b])
    winner = np.where(by, np.where(cv[a] < cv[b], a, b), winner)
    return winner


def select_parents(n_matings: int, cv: np.ndarray, rank: np.ndarray, crowd: np.ndarray,
                   rng: Any) -> np.ndarray:  # fmt: skip
    """pymoo's ``TournamentSelection`` (pressure 2) for ``n_matings`` pairs of parents:
    random permutations of the members cut into tournaments; shape (n_matings, 2)."""
    n = len(cv)
    n_random = n_matings * 2 * 2
    n_perms = math.ceil(n_random / n)
    P = np.concatenate([rng.permutation(n) for _ in range(n_perms)])[:n_random]
    P = np.reshape(P, (n_matings * 2, 2))
    return np.reshape(tournament(P, cv, rank, crowd, rng), (n_matings, 2))


def crossover(sbx: Any, problem: Any, X: np.ndarray, rng: Any) -> np.ndarray:
    """pymoo's ``Crossover.do`` for parents ``X`` (2, n_matings, n_var): the children's rows.

    Each mating crosses with the operator's probability (one draw per mating);
    the others copy their parents. The arithmetic is the operator's own ``_do``.
    """
    n_parents, n_offsprings = sbx.n_parents, sbx.n_offsprings
    n_matings, n_var = X.shape[1], X.shape[2]
    if sbx.vtype is not None:
        X = X.astype(sbx.vtype)
    Xp = np.empty(shape=(n_offsprings, n_matings, n_var), dtype=X.dtype)
    cross = rng.random(n_matings) < get(sbx.prob, size=n_matings)
    if np.any(cross):
        Q = sbx._do(problem, X, random_state=rng)
        Xp[:, cross] = Q[:, cross]
    for k in np.flatnonzero(~cross):
        if n_offsprings < n_parents:
            s: Any = rng.choice(np.arange(n_parents), size=n_offsprings, replace=False)
        elif n_offsprings == n_parents:
            s = np.arange(n_parents)
        else:
            s = []
            while len(s) < n_offsprings:
                s.extend(rng.permutation(n_parents))
            s = s[:n_offsprings]
        Xp[:, k] = np.copy(X[s, k])
    return Xp.reshape(-1, X.shape[-1])


def mutation(pm: Any, problem: Any, X: np.ndarray, rng: Any) -> np.ndarray:
    """pymoo's ``Mutation.do``: the operator's ``_do``, kept per row with its probability."""
    Xp = pm._do(problem, X, random_state=rng)
    mut = rng.random(size=len(X)) <= get(pm.prob, size=len(X))
    X = X.copy()
    X[mut] = Xp[mut]
    return X


def rank_and_crowding(
    F: np.ndarray, cv: np.ndarray | None, n_survive: int, rng: Any, nds: Any, crowding: Any
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """pymoo's NSGA-II survival: (survivors in order, rank, crowding) of every member.

    ``cv`` None: an unconstrained problem, every member ranked. Otherwise the
    feasible members by rank and crowding (the last front cut by crowding,
    randomised ties), then the least infeasible. A member no front reached keeps
    :data:`RANK_UNSET` and crowding 0.
    """
    n = len(F)
    n_survive = min(int(n_survive), n)
    rank = np.full(n, RANK_UNSET, dtype=np.int64)
    crowd = np.zeros(n)

    def ranked(idx: np.ndarray, q: int) -> list[int]:
        Fi = F[idx].astype(float, copy=False)
        out: list[int] = []
        for k, front in enumerate(nds.do(Fi, n_stop_if_ranked=q)):
            keep = np.arange(len(front))
            if len(out) + len(keep) > q:
                n_remove = len(out) + len(front) - q
                cd = crowding.do(Fi[front, :], n_remove=n_remove)
                keep = _randomized_argsort(cd, rng)[:-n_remove]
            else:
                cd = crowding.do(Fi[front, :], n_remove=0)
            rank[idx[front]] = k
            crowd[idx[front]] = cd
            out.extend(idx[front[keep]].tolist())
        return out

    if cv is None:
        return np.asarray(ranked(np.arange(n), n_survive), dtype=np.int64), rank, crowd
    feasible = cv <= 0.0
    feas = np.where(feasible)[0]
    infeas = np.where(~feasible)[0]
    infeas = infeas[np.argsort(cv[infeas])]
    survivors = [] if len(feas) == 0 else ranked(feas, min(len(feas), n_survive))
    if n_survive - len(survivors) > 0:
        survivors.extend(infeas[: n_survive - len(survivors)].tolist())
    return np.asarray(survivors, dtype=np.int64), rank, crowd


@dataclass(frozen=True, eq=False)
class RankAndCrowdingSurvival:
    """pymoo's ``RankAndCrowding`` survival (NSGA-II's) as a :class:`Survival`."""

    nds: Any = field(default_factory=NonDominatedSorting)
    crowding: Any = field(default_factory=lambda: get_crowding_function("cd"))

    def select(
        self, X: np.ndarray, F: np.ndarray, cv: np.ndarray | None, n_survive: int, rng: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return rank_and_crowding(F, cv, n_survive, rng, self.nds, self.crowding)

    def moot(
        self, X: np.ndarray, cv: np.ndarray, children: np.ndarray, n_survive: int
    ) -> np.ndarray:
        """Every child at once: the parents (``X``, violations ``cv``) hold ``n_survive``
        feasible members, so the survival of parents and children takes no infeasible
        one (see :meth:`Survival.moot`)."""
        return np.full(len(children), int(np.sum(np.asarray(cv) <= 0.0)) >= n_survive)


def _randomized_argsort(A: np.ndarray, rng: Any) -> np.ndarray:
    """pymoo's ``randomized_argsort(A, order="descending", method="numpy")``."""
    P = rng.permutation(len(A))
    return np.flip(P[np.argsort(A[P], kind="quicksort")], axis=0)


# --- the members and the algorithm ------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Members:
    """A population as columns: decision variables, objectives, constraints, violation,
    and the rank and crowding of the last survival (what the tournament reads)."""

    X: np.ndarray  # (n, n_var)
    F: np.ndarray  # (n, n_obj)
    G: np.ndarray  # (n, n_ieq)
    cv: np.ndarray  # (n,)
    rank: np.ndarray  # (n,) int; RANK_UNSET where no survival ranked the member
    crowd: np.ndarray  # (n,)

    def __len__(self) -> int:
        return int(self.X.shape[0])

    def take(self, idx: np.ndarray) -> Members:
        return Members(*(a[idx] for a in (self.X, self.F, self.G, self.cv, self.rank, self.crowd)))

    def get(self, *keys: str) -> Any:
        """Columns by pymoo's names (``Population.get``): X, F, G; CV and FEAS as (n, 1);
        rank and crowding (None for a member never ranked, as pymoo's ``data``)."""
        values = [self._column(k) for k in keys]
        return values[0] if len(values) == 1 else tuple(values)

    def _column(self, key: str) -> Any:
        if key in ("X", "F", "G"):
            return getattr(self, key)
        if key == "CV":
            return self.cv[:, None]
        if key == "FEAS":
            return self.cv[:, None] <= 0.0
        if key == "rank":
            return np.array([None if r == RANK_UNSET else int(r) for r in self.rank])
        if key == "crowding":
            pairs = zip(self.rank, self.crowd, strict=True)
            return np.array([None if r == RANK_UNSET else c for r, c in pairs])
        raise KeyError(
            f"Members.get: no column {key!r}; columns: X, F, G, CV, FEAS, rank, crowding"
        )


def _members(X: np.ndarray, F: np.ndarray, G: np.ndarray) -> Members:
    n = len(X)
    return Members(X, F, G, violation(G), np.full(n, RANK_UNSET, dtype=np.int64), np.zeros(n))


class Survival(Protocol):
    """A survival as a function of the columns: (survivors in order, rank, crowding).

    A survival may also say, before the children are evaluated, which of them are
    *moot if infeasible*: ``moot(X, cv, children, n_survive)`` (the parents' variables
    and violations, the children's variables) is True for a child that, if it turns out
    infeasible, cannot survive whatever its objectives and violation, because enough
    feasible parents outrank it. Only its feasibility then matters, and a race may stop
    evaluating it once that is settled (:meth:`vopf_study.optimize.problem.Setting.race`).
    """

    def select(
        self, X: np.ndarray, F: np.ndarray, cv: np.ndarray | None, n_survive: int, rng: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]: ...


@dataclass
class Evaluations:
    """The evaluation count, where pymoo's callers read it (``algorithm.evaluator.n_eval``)."""

    n_eval: int = 0


@dataclass
class Generations:
    """The generation budget, where pymoo's callers read it (``termination.n_max_gen``)."""

    n_max_gen: int


class ColumnNSGA2:
    """NSGA-II on columns; pymoo's ``NSGA2`` with the same operators, bit for bit.

    sampling: a pymoo ``Sampling`` (its ``_do`` draws the first population).
    crossover, mutation: pymoo's ``SBX`` and ``PM`` (their ``_do`` do the arithmetic).
    survival: a :class:`Survival`.
    repair: (problem, X) -> X, applied to the sample and to every batch of children.
    oversample: each round of the infill loop asks for ``ceil(oversample * missing) + 1``
        children (:class:`~vopf_study.optimize.algorithms.OversamplingMating`).
    """

    def __init__(
        self,
        pop_size: int,
        sampling: Any,
        crossover: Any,
        mutation: Any,
        survival: Survival,
        *,
        repair: Repair | None = None,
        oversample: float = 1.25,
        epsilon: float = 1e-16,
        n_max_iterations: int = 100,
    ) -> None:
        for name, op in (("crossover", crossover), ("mutation", mutation)):
            if getattr(op, "vtype", None) is not None or getattr(op, "repair", None) is not None:
                raise ValueError(f"ColumnNSGA2: `{name}` with its own vtype or repair: unsupported")
        self.pop_size = int(pop_size)
        self.sampling = sampling
        self.crossover = crossover
        self.mutation = mutation
        self.survival = survival
        self.repair = repair
        self.oversample = float(oversample)
        self.epsilon = float(epsilon)
        self.n_max_iterations = int(n_max_iterations)
        self.problem: Any = None
        self.pop: Members | None = None
        self.n_gen: int | None = None
        self.evaluator = Evaluations()
        self.termination = Generations(0)
        self.random_state: np.random.Generator | None = None
        self._done = False

    def setup(self, problem: Any, *, termination: tuple[str, int], seed: int,
              verbose: bool = False) -> ColumnNSGA2:  # fmt: skip
        """pymoo's ``Algorithm.setup`` with ``termination=("n_gen", n)`` and a seed."""
        kind, n_gen = termination
        if kind != "n_gen":
            raise ValueError(f"ColumnNSGA2.setup: termination must be ('n_gen', n); got {kind!r}")
        if problem.n_eq_constr:
            raise ValueError("ColumnNSGA2.setup: equality constraints are not supported")
        self.problem = problem
        self.termination = Generations(int(n_gen))
        self.random_state = np.random.default_rng(seed)
        self.pop, self.n_gen, self.evaluator, self._done = None, None, Evaluations(), False
        return self

    def has_next(self) -> bool:
        return not self._done

    def next(self) -> None:
        """One generation (the first: the initial population)."""
        if self.problem is None or self.random_state is None:
            raise RuntimeError("ColumnNSGA2: call `setup(problem, ...)` before `next()`")
        rng = self.random_state
        if self.pop is None:
            self.n_gen = 1
            X = np.asarray(
                self.sampling._do(self.problem, self.pop_size, random_state=rng), dtype=float
            )
            X = self._repaired(X)
            X = X[~duplicates(X, None, self.epsilon)]
            merged = self._evaluated(X)
            n_survive = len(merged)
        else:
            children = self._children()
            if len(children) == 0:  # pymoo: no new child, terminate after this survival
                self._done = True
                merged = self.pop
            else:
                merged = _concat(self.pop, self._evaluated(children, self._moot(children)))
            n_survive = self.pop_size
        self.pop = self._survive(merged, n_survive)
        assert self.n_gen is not None
        if self.n_gen / self.termination.n_max_gen >= 1.0:
            self._done = True
        self.n_gen += 1

    # --- one generation's parts ----------------------------------------------------

    def _repaired(self, X: np.ndarray) -> np.ndarray:
        return X if self.repair is None else self.repair(self.problem, X)

    def _moot(self, children: np.ndarray) -> np.ndarray | None:
        """Which children are moot if infeasible (:class:`Survival`), None if the survival
        does not say or the problem has no constraints."""
        moot = getattr(self.survival, "moot", None)
        if moot is None or self.pop is None or not self.problem.has_constraints():
            return None
        n_survive = min(self.pop_size, len(self.pop) + len(children))  # as _survive's
        return np.asarray(moot(self.pop.X, self.pop.cv, children, n_survive), dtype=bool)

    def _evaluated(self, X: np.ndarray, moot: np.ndarray | None = None) -> Members:
        extra = {} if moot is None else {"moot": moot}  # to the problem's _evaluate
        out = self.problem.evaluate(
            X, return_values_of=["F", "G", "H"], return_as_dictionary=True, algorithm=self,
            **extra,
        )  # fmt: skip
        self.evaluator.n_eval += len(X)
        G = out.get("G")
        if G is None:
            G = np.zeros((len(X), 0))
        return _members(X, np.asarray(out["F"]), np.asarray(G))

    def _survive(self, merged: Members, n_survive: int) -> Members:
        if len(merged) == 0:
            return merged
        cv = merged.cv if self.problem.has_constraints() else None
        survivors, rank, crowd = self.survival.select(
            merged.X, merged.F, cv, min(n_survive, len(merged)), self.random_state
        )
        kept = merged.take(survivors)
        return Members(kept.X, kept.F, kept.G, kept.cv, rank[survivors], crowd[survivors])

    def _children(self) -> np.ndarray:
        """pymoo's infill loop: ``pop_size`` new, distinct children (fewer after 100 rounds)."""
        assert self.pop is not None
        pop, rng, problem = self.pop, self.random_state, self.problem
        n_var = pop.X.shape[1]
        off = np.zeros((0, n_var))
        for _ in range(self.n_max_iterations):
            if len(off) >= self.pop_size:
                break
            n_ask = math.ceil((self.pop_size - len(off)) * self.oversample) + 1
            n_matings = math.ceil(n_ask / self.crossover.n_offsprings)
            S = select_parents(n_matings, pop.cv, pop.rank, pop.crowd, rng)
            parents = np.swapaxes(pop.X[S], 0, 1)
            X = crossover(self.crossover, problem, parents, rng)
            X = mutation(self.mutation, problem, X, rng)
            X = self._repaired(X)
            X = X[~duplicates(X, None, self.epsilon)]
            if len(X):
                X = X[~duplicates(X, pop.X, self.epsilon)]
            if len(off) and len(X):
                X = X[~duplicates(X, off, self.epsilon)]
            X = X[: self.pop_size - len(off)]
            off = np.concatenate([off, X])
        return off


def _concat(a: Members, b: Members) -> Members:
    return Members(*(np.concatenate([p, q]) for p, q in zip(
        (a.X, a.F, a.G, a.cv, a.rank, a.crowd), (b.X, b.F, b.G, b.cv, b.rank, b.crowd), strict=True
    )))  # fmt: skip


__all__ = [
    "RANK_UNSET",
    "ColumnNSGA2",
    "Members",
    "RankAndCrowdingSurvival",
    "crossover",
    "duplicates",
    "mutation",
    "near_pairs",
    "rank_and_crowding",
    "select_parents",
    "tournament",
    "violation",
]
