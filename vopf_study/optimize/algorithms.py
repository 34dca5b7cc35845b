"""NSGA-II as the paper's Algorithm 1, and the plain per-level alternative.

**Algorithm 1** (section 3.4) is one NSGA-II over (lam, eta, step level) whose
survival and crowding are "based on step size and eta density", so that the
final population keeps a Pareto set for every step level. Here that is
:class:`StepNichedSurvival`: the merged population of 2N is split by step
level; each level keeps an equal share of the N survivors (a level with fewer
members than its share keeps them all and the rest is shared among the
others); inside a level, the survivors are chosen by NSGA-II's rank and
crowding, feasible before infeasible (least constraint violation first). The
crowding distance of a front member is computed over (d, alphapath, eta) --
objective-space crowding with eta's density beside it -- or over (d, alphapath)
alone (``crowding="objectives"``). Parents are chosen by binary tournament on
the within-level rank, then crowding (the paper's step 5); SBX and polynomial
mutation act on (lam, eta, level) with the level rounded back to an integer,
so children may move to a neighbouring level and levels share what they learn.

**Per level** is the plain alternative: one two-variable NSGA-II per step
level (pymoo's rank-and-crowding survival; the other operators are Algorithm
1's), with population N / L and the same number of generations, so both use
the same number of evaluations.

Both loops step the algorithm one generation at a time (``setup``/``next``),
so a caller can report progress or checkpoint between generations.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Literal

import numpy as np
from numba import njit
from pymoo.algorithms.moo.nsga2 import NSGA2
from pymoo.core.duplicate import DefaultDuplicateElimination
from pymoo.core.mating import Mating
from pymoo.core.population import Population
from pymoo.core.survival import Survival
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.operators.selection.tournament import TournamentSelection
from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting
from pymoo.util.randomized_argsort import randomized_argsort

from vopf_study.engine import _cache
from vopf_study.optimize.checkpoint import Checkpoint
from vopf_study.optimize.columns import (
    RANK_UNSET,
    ColumnNSGA2,
    RankAndCrowdingSurvival,
    tournament,
    violation,
)
from vopf_study.optimize.problem import (
    Setting,
    StepIndexRepair,
    StratifiedSampling,
    VOPFProblem,
    round_levels,
)

Crowding = Literal["objectives+eta", "objectives"]
Progress = Callable[[Any], None]  # called with the algorithm after each generation

_NDS = NonDominatedSorting()
_cache.configure()  # numba's cache outside the install tree, before the first njit below


@njit(cache=True)
def crowding_distance(F: np.ndarray) -> np.ndarray:
    """NSGA-II crowding distance of the rows of ``F``, as pymoo's ``calc_crowding_distance``.

    Per column: sort (stable), the gap between each point's neighbours over the
    column's range (a column of equal values adds nothing), boundary points
    infinite; the sum over columns divided by their number. Compiled: pymoo's
    numpy version costs ~80 microseconds a call, which adds up to a millisecond
    per generation over the step levels' fronts.
    """
    n, m = F.shape
    cd = np.zeros(n)
    for j in range(m):
        order = np.argsort(F[:, j], kind="mergesort")
        lo = F[order[0], j]
        hi = F[order[n - 1], j]
        span = hi - lo
        for r in range(n):
            i = order[r]
            if span > 0.0:
                prev = F[order[r - 1], j] if r > 0 else -np.inf
                nxt = F[order[r + 1], j] if r < n - 1 else np.inf
                cd[i] += (F[i, j] - prev) / span + (nxt - F[i, j]) / span
    return cd / m


def shares(n_survive: int, counts: Sequence[int]) -> np.ndarray:
    """Split ``n_survive`` places among groups of ``counts`` members as evenly as possible.

    Water-filling: a group smaller than its share keeps all its members and its
    spare places go to the others; remainders go to the lowest group indices.
    """
    counts = np.asarray(counts, dtype=np.int64)
    out = np.zeros_like(counts)
    left = min(int(n_survive), int(counts.sum()))
    open_ = counts > 0
    while left > 0 and open_.any():
        idx = np.flatnonzero(open_)
        base, extra = divmod(left, idx.size)
        give = np.full(idx.size, base)
        give[:extra] += 1
        room = counts[idx] - out[idx]
        give = np.minimum(give, room)
        out[idx] += give
        left -= int(give.sum())
        open_ = out < counts
    return out


class StepNichedSurvival(Survival):
    """Rank-and-crowding survival inside each step level, an equal share per level."""

    def __init__(self, level_column: int = 2, crowding: Crowding = "objectives+eta") -> None:
        super().__init__(filter_infeasible=False)
        if crowding not in ("objectives+eta", "objectives"):
            raise ValueError(
                f"StepNichedSurvival: `crowding` must be 'objectives+eta' or 'objectives'; "
                f"got {crowding!r}"
            )
        self.level_column = level_column
        self.crowding = crowding

    def _do(
        self,
        problem: Any,
        pop: Population,
        *args: Any,
        n_survive: int | None = None,
        random_state: Any = None,
        **kwargs: Any,
    ) -> Population:
        # direct attribute reads: Population.get costs ~1 ms per key at 2N = 200
        X = np.array([ind.X for ind in pop], dtype=np.float64)
        F = np.array([ind.F for ind in pop], dtype=np.float64)
        # pymoo's default CV of inequality constraints: the sum of max(0, G)
        CV = violation(np.array([ind.G for ind in pop], dtype=np.float64))
        n = len(pop) if n_survive is None else n_survive
        survivors, rank, crowd = self.select(X, F, CV, n, random_state)
        for i in survivors:  # what the binary tournament of step 5 reads
            pop[i].data["rank"] = int(rank[i])
            pop[i].data["crowding"] = float(crowd[i])
        return pop[survivors]

    def select(
        self, X: np.ndarray, F: np.ndarray, cv: np.ndarray | None, n_survive: int, rng: Any
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The survivors (indices, in order), and every member's rank and crowding
        (:class:`~vopf_study.optimize.columns.Survival`); ``cv`` None: no constraints."""
        X = np.asarray(X, dtype=np.float64)
        F = np.asarray(F, dtype=np.float64)
        CV = np.zeros(len(X)) if cv is None else np.asarray(cv, dtype=np.float64)
        levels = self._levels(X)
        uniq = np.unique(levels)
        members = [np.flatnonzero(levels == u) for u in uniq]
        quota = shares(n_survive, [m.size for m in members])
        survivors: list[int] = []
        rank = np.full(len(X), RANK_UNSET, dtype=np.int64)
        crowd = np.zeros(len(X))
        for idx, q in zip(members, quota, strict=True):
            if q == 0:
                continue
            feas = idx[CV[idx] <= 0.0]
            infeas = idx[CV[idx] > 0.0]
            chosen = self._rank_and_crowd(X, F, feas, int(q), rank, crowd, rng)
            if len(chosen) < q:  # fill up with the least infeasible of this level
                order = infeas[np.argsort(CV[infeas], kind="stable")]
                chosen.extend(order[: q - len(chosen)].tolist())
            survivors.extend(chosen)
        return np.asarray(survivors, dtype=np.int64), rank, crowd

    def moot(
        self, X: np.ndarray, cv: np.ndarray, children: np.ndarray, n_survive: int
    ) -> np.ndarray:
        """Per child: its level's feasible parents fill the level's share of the
        ``n_survive`` survivors (:func:`shares` of the parents and children per level), so
        :meth:`select` takes no infeasible member of that level: an infeasible child there
        cannot survive, whatever its objectives and violation
        (:class:`~vopf_study.optimize.columns.Survival`)."""
        X = np.asarray(X, dtype=np.float64)
        children = np.asarray(children, dtype=np.float64)
        if children.shape[0] == 0:
            return np.zeros(0, dtype=bool)
        levels = self._levels(np.concatenate([X, children]))
        parents, young = levels[: len(X)], levels[len(X) :]
        uniq = np.unique(levels)
        quota = shares(n_survive, [int(np.sum(levels == u)) for u in uniq])
        feasible = np.asarray(cv, dtype=np.float64) <= 0.0
        full = {
            int(u): int(np.sum(feasible & (parents == u))) >= int(q)
            for u, q in zip(uniq, quota, strict=True)
        }
        return np.array([full[int(u)] for u in young], dtype=bool)

    def _levels(self, X: np.ndarray) -> np.ndarray:
        if X.shape[1] > self.level_column:
            return np.rint(X[:, self.level_column]).astype(np.int64)
        return np.zeros(len(X), dtype=np.int64)  # one step level: (lam, eta) alone

    def _rank_and_crowd(
        self,
        X: np.ndarray,
        F: np.ndarray,
        idx: np.ndarray,
        q: int,
        rank: np.ndarray,
        crowd: np.ndarray,
        rng: Any,
    ) -> list[int]:
        if idx.size == 0:
            return []
        chosen: list[int] = []
        fronts = _NDS.do(F[idx], n_stop_if_ranked=q)
        for k, front in enumerate(fronts):
            members = idx[front]
            cd = self._crowding_of(X, F, members)
            rank[members] = k
            crowd[members] = cd
            if len(chosen) + members.size > q:
                n_remove = len(chosen) + members.size - q
                order = randomized_argsort(cd, order="descending", method="numpy", random_state=rng)
                members = members[order[:-n_remove]]
            chosen.extend(members.tolist())
            if len(chosen) >= q:
                break
        return chosen

    def _crowding_of(self, X: np.ndarray, F: np.ndarray, members: np.ndarray) -> np.ndarray:
        if self.crowding == "objectives+eta":
            space = np.column_stack([F[members], X[members, 1]])
        else:
            space = F[members]
        return crowding_distance(np.ascontiguousarray(space, dtype=np.float64))


@dataclass(frozen=True)
class NSGASettings:
    """Population size N, generations, and the SBX / polynomial-mutation settings."""

    pop_size: int = 200
    n_gen: int = 100
    crossover_prob: float = 0.9
    crossover_eta: float = 15.0
    mutation_eta: float = 20.0
    mutation_prob: float | None = None  # per variable; None: 1 / n_var (pymoo's default)
    crowding: Crowding = "objectives+eta"


class OversamplingMating(Mating):
    """pymoo's mating, asked for ``factor`` times the offspring it still needs.

    With three variables, a child often equals a parent (SBX leaves a variable
    alone with probability 1/2, polynomial mutation touches 1/n_var of them), so
    duplicate elimination rejects some 15 % of each round and pymoo's infill
    loop runs a second and third round for the rest. Asking for a little more
    in the first round fills it at once; the surplus is dropped unevaluated.
    """

    FACTOR = 1.25

    def __init__(self, *args: Any, factor: float = FACTOR, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self.factor = factor

    def _do(self, problem: Any, pop: Any, n_offsprings: int, **kwargs: Any) -> Any:
        return super()._do(problem, pop, math.ceil(n_offsprings * self.factor) + 1, **kwargs)


def niche_tournament(
    pop: Population, P: np.ndarray, *args: Any, random_state: Any = None, **kwargs: Any
) -> np.ndarray:
    """Binary tournament of step 5, vectorised: pymoo's NSGA-II rules, in one pass.

    For each pair: if either is infeasible, the smaller constraint violation
    wins; else the smaller rank (within its step level, from
    :class:`StepNichedSurvival`), then the larger crowding distance; a tie is a
    coin toss from the algorithm's random state. pymoo's ``binary_tournament``
    does the same in a Python loop whose rank comparison builds a fresh,
    unused random generator per pair -- most of a generation's overhead here.
    """
    if P.shape[1] != 2:
        raise ValueError(f"niche_tournament: needs pairs; got {P.shape[1]} per tournament")
    rng = random_state if random_state is not None else np.random.default_rng()
    cv = violation(np.array([ind.G for ind in pop], dtype=np.float64))
    rank = np.array([ind.data.get("rank", RANK_UNSET) for ind in pop], dtype=np.int64)
    crowd = np.array([ind.data.get("crowding", 0.0) for ind in pop], dtype=np.float64)
    winner = tournament(P, cv, rank, crowd, rng)
    return winner[:, None].astype(int, copy=False)


def _mating(settings: NSGASettings, repair: Any) -> Mating:
    """pymoo's mating with Algorithm 1's operators (the baseline of ``stock=True``)."""
    return OversamplingMating(
        TournamentSelection(func_comp=niche_tournament),
        SBX(prob=settings.crossover_prob, eta=settings.crossover_eta),
        PM(prob_var=settings.mutation_prob, eta=settings.mutation_eta),
        repair=repair,
        eliminate_duplicates=DefaultDuplicateElimination(),
        n_max_iterations=100,
    )


def _columns(
    settings: NSGASettings, pop_size: int, sampling: Any, survival: Any, repair: Any = None
) -> ColumnNSGA2:
    return ColumnNSGA2(
        pop_size,
        sampling,
        SBX(prob=settings.crossover_prob, eta=settings.crossover_eta),
        PM(prob_var=settings.mutation_prob, eta=settings.mutation_eta),
        survival,
        repair=repair,
        oversample=OversamplingMating.FACTOR,
        n_max_iterations=100,
    )


Optimiser = NSGA2 | ColumnNSGA2


def algorithm1(settings: NSGASettings, *, stock: bool = False) -> Optimiser:
    """The paper's Algorithm 1: NSGA-II over (lam, eta, level) with :class:`StepNichedSurvival`.

    By default NSGA-II on arrays (:class:`~vopf_study.optimize.columns.ColumnNSGA2`),
    pymoo's results bit for bit in a fraction of the time; ``stock``: pymoo's own
    classes (the baseline of ``benchmarks/bench_study.py --part columns``).
    """
    survival = StepNichedSurvival(crowding=settings.crowding)
    if not stock:
        return _columns(settings, settings.pop_size, StratifiedSampling(), survival,
                        round_levels)  # fmt: skip
    repair = StepIndexRepair()
    algo = NSGA2(
        pop_size=settings.pop_size,
        sampling=StratifiedSampling(),
        mating=_mating(settings, repair),
        survival=survival,
        repair=repair,
        eliminate_duplicates=True,
    )
    algo.tournament_type = "comp_by_rank_and_crowding"  # what niche_tournament does
    return algo


def plain_nsga2(settings: NSGASettings, pop_size: int, *, stock: bool = False) -> Optimiser:
    """Plain NSGA-II over (lam, eta): pymoo's rank-and-crowding survival.

    The sampling, tournament (Deb's crowded comparison: rank, then crowding),
    SBX, mutation and mating are Algorithm 1's, so that the comparison between
    the two is about the survival and the shared population alone. ``stock`` as
    in :func:`algorithm1`.
    """
    return rank_and_crowding_nsga2(settings, pop_size, StratifiedSampling(), stock=stock)


def rank_and_crowding_nsga2(
    settings: NSGASettings, pop_size: int, sampling: Any, *, stock: bool = False
) -> Optimiser:
    """NSGA-II with pymoo's rank-and-crowding survival and duplicate elimination, Deb's
    crowded-comparison tournament and Algorithm 1's SBX and mutation (on arrays, or
    pymoo's own classes with ``stock``)."""
    if not stock:
        return _columns(settings, pop_size, sampling, RankAndCrowdingSurvival())
    algo = NSGA2(
        pop_size=pop_size,
        sampling=sampling,
        mating=_mating(settings, None),
        eliminate_duplicates=True,
    )
    algo.tournament_type = "comp_by_rank_and_crowding"
    return algo


def drive(
    algo: Optimiser,
    problem: VOPFProblem,
    n_gen: int,
    seed: int,
    progress: Progress | None = None,
    *,
    checkpoint: Checkpoint | None = None,
    key: str = "run",
) -> Optimiser:
    """Run ``algo`` on ``problem`` for ``n_gen`` generations, one ``next()`` at a time.

    With a :class:`~vopf_study.optimize.checkpoint.Checkpoint`, the state is saved after
    every generation under ``key``, and a run saved under ``key`` carries on
    from its last generation instead of starting again.
    """
    return (checkpoint or Checkpoint(None)).drive(key, algo, problem, n_gen, seed, progress)


def sub_seed(seed: int, *key: int) -> int:
    """A seed for a sub-run, derived from the study seed (numpy's SeedSequence)."""
    return int(np.random.SeedSequence([int(seed), *map(int, key)]).generate_state(1)[0])


@dataclass(frozen=True, eq=False)
class LevelFront:
    """The feasible non-dominated set at one step level, sorted by d."""

    step_size: float  # [m]
    lam: np.ndarray
    eta: np.ndarray
    d: np.ndarray
    alphapath: np.ndarray
    min_safe: np.ndarray  # [m]

    @property
    def F(self) -> np.ndarray:
        return np.column_stack([self.d, self.alphapath])

    def __len__(self) -> int:
        return int(self.lam.size)


@dataclass(frozen=True, eq=False)
class ParetoRun:
    """Fronts per step level from one method, with its evaluation count and wall time."""

    method: str
    fronts: tuple[LevelFront, ...]
    evaluations: int
    generations: int
    seconds: float


def non_dominated(F: np.ndarray) -> np.ndarray:
    """Indices of the non-dominated rows of ``F`` (minimisation), first of exact duplicates."""
    if F.shape[0] == 0:
        return np.zeros(0, dtype=np.int64)
    _, first = np.unique(F, axis=0, return_index=True)
    first = np.sort(first)
    nd = _NDS.do(F[first], only_non_dominated_front=True)
    return np.sort(first[nd])


def front_of(setting: Setting, step: float, lam: np.ndarray, eta: np.ndarray) -> LevelFront:
    """Re-evaluate candidates at one step level; keep the feasible non-dominated ones."""
    lam = np.asarray(lam, dtype=np.float64)
    eta = np.asarray(eta, dtype=np.float64)
    if lam.size == 0:
        e = np.zeros(0)
        return LevelFront(float(step), e, e, e, e, e)
    s = setting.score(setting.evaluate(np.column_stack([lam, eta, np.full(lam.size, step)])))
    ok = np.flatnonzero(s.feasible)
    if ok.size == 0 and setting.failure_tolerance > 0.0:
        # many scenes and none feasible at this level: keep the least-violating candidate
        ok = np.flatnonzero(s.violation == s.violation.min())
    F = np.column_stack([s.d[ok], s.alphapath[ok]])
    keep = ok[non_dominated(F)]
    keep = keep[np.lexsort((s.alphapath[keep], s.d[keep]))]
    return LevelFront(
        float(step), lam[keep], eta[keep], s.d[keep], s.alphapath[keep], s.min_safe[keep]
    )


def run_algorithm1(
    setting: Setting,
    step_sizes: Sequence[float],
    settings: NSGASettings,
    seed: int,
    *,
    lambda_bounds: tuple[float, float],
    eta_bounds: tuple[float, float],
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
    key: str = "algorithm-1",
) -> ParetoRun:
    """One NSGA-II over (lam, eta, level); the final population's front at every level."""
    t0 = time.perf_counter()
    problem = VOPFProblem(setting, step_sizes, lambda_bounds=lambda_bounds, eta_bounds=eta_bounds)
    algo = drive(
        algorithm1(settings),
        problem,
        settings.n_gen,
        seed,
        progress,
        checkpoint=checkpoint,
        key=key,
    )
    X = algo.pop.get("X")
    levels = problem.levels_of(X) if problem.multi_level else np.zeros(len(X), dtype=int)
    fronts = tuple(
        front_of(setting, float(step), X[levels == k, 0], X[levels == k, 1])
        for k, step in enumerate(problem.step_sizes)
    )
    return ParetoRun(
        "algorithm-1", fronts, int(algo.evaluator.n_eval), int(algo.n_gen), time.perf_counter() - t0
    )


def run_per_level(
    setting: Setting,
    step_sizes: Sequence[float],
    settings: NSGASettings,
    seed: int,
    *,
    lambda_bounds: tuple[float, float],
    eta_bounds: tuple[float, float],
    progress: Progress | None = None,
    checkpoint: Checkpoint | None = None,
    key: str = "per-level",
) -> ParetoRun:
    """One two-variable NSGA-II per level, population N / L, the same generations.

    With a ``checkpoint``, each level is a part ``KEY/K`` of it (kept once done).
    """
    t0 = time.perf_counter()
    ck = checkpoint or Checkpoint(None)
    steps = np.asarray(step_sizes, dtype=np.float64)
    pop = max(4, settings.pop_size // steps.size)
    fronts = []
    n_eval = 0

    def level(k: int, step: float) -> tuple[LevelFront, int]:
        problem = VOPFProblem(setting, [step], lambda_bounds=lambda_bounds, eta_bounds=eta_bounds)
        algo = ck.drive(
            f"{key}/{k}", plain_nsga2(settings, pop), problem, settings.n_gen,
            sub_seed(seed, k), progress,
        )  # fmt: skip
        X = algo.pop.get("X")
        return front_of(setting, float(step), X[:, 0], X[:, 1]), int(algo.evaluator.n_eval)

    for k, step in enumerate(steps):
        front, n = ck.part(f"{key}/{k}", lambda k=k, step=float(step): level(k, step))
        fronts.append(front)
        n_eval += n
    return ParetoRun("per-level", tuple(fronts), n_eval, settings.n_gen, time.perf_counter() - t0)
