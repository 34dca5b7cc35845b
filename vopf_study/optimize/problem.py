"""The section 3.4 optimisation as a vectorised pymoo :class:`~pymoo.core.problem.Problem`.

Decision variables, one row per candidate:

* ``x[0] = lam`` in ``lambda_bounds`` (the paper: (0, 1)),
* ``x[1] = eta`` in ``eta_bounds`` (3.3: (1, 6); 3.4: (0, 6)),
* ``x[2] = k``, the index of the step level, an integer 0 .. L-1; the step size
  is ``step_sizes[k]`` (the paper: ten levels 0.1 R .. 1.0 R).

With a single step level the problem has the two variables (lam, eta) alone: the
plain per-level alternative to the paper's Algorithm 1.

The step index is carried as a float that :class:`StepIndexRepair` rounds after
sampling, crossover and mutation. That keeps the whole population one float
array, so pymoo's vectorised operators (SBX, PM, non-dominated sorting) apply
unchanged; pymoo's ``MixedVariableGA`` would handle each individual as a Python
dict, an order of magnitude slower per generation, and defaults to
single-objective survival.

Objectives ``F = (d, alphapath)`` (eqs. 6 and 7 or 11), averaged over the
scenes when there are several. A candidate whose rollout collides, stalls or
runs out of moves on any scene is infeasible by pymoo's convention: ``G > 0``
(the fraction of scenes it fails on). Its objectives stay the finite values of
its partial path; they are never NaN.

With ``Setting(racing=True)`` (a study's ``[rollout] race = true``), a population
on several scenes is *raced* (:meth:`Setting.race`): it runs in
rounds of about :data:`RACE_SCENES` scenes, the scenes failed on most so far first, and
a candidate that is infeasible for certain after a round (more failures than the
tolerance allows on all the scenes, or a collision) runs on no further scene, if the
optimiser's survival says it is *moot if infeasible*: an infeasible child that enough
feasible parents outrank, whatever its values (:class:`VOPFProblem`). Its G is then the
same formula over the scenes it ran on, still > 0; every other candidate runs on every
scene and scores exactly as without racing, so a raced optimisation ends with the
unraced one's fronts, bit for bit (docs/studies.md).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, fields
from itertools import pairwise
from typing import Any

import numba
import numpy as np
from pymoo.core.problem import Problem
from pymoo.core.repair import Repair
from pymoo.core.sampling import Sampling

from vopf_runtime import _checks
from vopf_runtime.dwa import DwaGains
from vopf_runtime.escape import Escape
from vopf_runtime.kinematics import Unicycle
from vopf_runtime.memory import Memory
from vopf_runtime.noise import Noise
from vopf_runtime.sensing import Sensor
from vopf_study.engine.kernel import COLLISION
from vopf_study.engine.objectives import SEC_3_4, ObjectiveSpec
from vopf_study.engine.rollout import MAX_STEPS_DEFAULT, BatchResult, PackedScenes, evaluate_batch
from vopf_study.optimize.distributed import active
from vopf_study.scenes.format import Scene

SERIAL_BELOW = 2048  # rollouts: smaller batches run on one numba thread
BIG = 1e12  # stands in for a non-finite objective of a failed rollout (never NaN)
RACE_SCENES = 16  # scenes per round of a race (Setting.race)
SUBSETS_KEPT = 32  # packed scene subsets a Setting keeps (Setting.subset)


def step_levels(robot_radius: float, n_levels: int = 10) -> np.ndarray:
    """The paper's discrete step sizes: ``n_levels`` from ``R / n_levels`` to ``R`` [m]."""
    if isinstance(n_levels, bool) or not isinstance(n_levels, int) or n_levels < 1:
        raise ValueError(f"step_levels(): `n_levels` must be an integer >= 1; got {n_levels!r}")
    r = _checks.positive("step_levels()", "robot_radius", robot_radius)
    return np.round(r * np.arange(1, n_levels + 1) / n_levels, 12)


@dataclass(frozen=True, eq=False)
class Setting:
    """Everything a rollout needs besides (lam, eta, step): robot, margin, scenes, objectives."""

    scenes: Sequence[Scene]
    robot_radius: float  # [m]
    margin: float  # safety margin of eq. 5 [m]
    spec: ObjectiveSpec = SEC_3_4
    virtual: bool = True
    rho0: float = 2.0  # [m]
    max_steps: int = MAX_STEPS_DEFAULT
    sensor: Sensor | None = None  # None: every obstacle known (the paper)
    escape: Escape | None = None  # the local-minimum escape, off by default
    index: bool | None = None  # spatial index: same results; None: by the scenes' size
    failure_tolerance: float = 0.0  # share of scenes a feasible candidate may fail on
    max_travel: float | None = None  # [m] travel budget per rollout (moves <= max_travel / step)
    noise: Noise | None = None  # sensing and pose noise; the same draws for every candidate
    racing: bool = False  # NSGA-II populations: drop candidates infeasible for certain (race)
    keep: float = 0.0  # [m] clearance the controller keeps (sensed obstacles grown by it)
    success_margin: float = 0.0  # [m] a reached run closer than this is a failure (unsafe)
    kinematics: Unicycle | None = None  # the robot model; None: holonomic
    dwa: DwaGains | None = None  # rows are DWA gains (clearance, speed, horizon); its samples
    memory: Memory | None = None  # the disc memory (disc sensing); None: each step's discs
    packed: PackedScenes = field(init=False, repr=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "packed", PackedScenes.of(list(self.scenes)))
        object.__setattr__(self, "_subsets", {})
        # failures seen per scene over this setting's races: a race's scene order, so that
        # its rounds meet a candidate's failures early (the work, never a result, depends on it)
        object.__setattr__(self, "_failures", np.zeros(self.packed.n_scenes, dtype=np.int64))

    def evaluate(
        self, params: np.ndarray, scenes: Sequence[int] | None = None, *, batch: int | None = None
    ) -> BatchResult:
        """:func:`vopf_study.evaluate_batch` of (m, 3) rows (lam, eta, step), one call.

        On every scene, or on the scenes of index ``scenes`` (in that order: the
        result's columns). Batches of fewer than :data:`SERIAL_BELOW` rollouts
        (``batch``, when this call is part of a larger evaluation: that one's
        rollouts) run on one numba thread: a rollout costs about a microsecond,
        and waking the thread pool costs more than that saves (milliseconds when
        the cores are busy). The results do not depend on the number of threads.
        """
        cluster = active()
        if cluster is not None:  # `vopf run --dask`: the same numbers, computed on a cluster
            return cluster.evaluate(self, params, scenes)
        return self.evaluate_here(params, scenes, batch=batch)

    def evaluate_here(
        self, params: np.ndarray, scenes: Sequence[int] | None = None, *, batch: int | None = None
    ) -> BatchResult:
        """:meth:`evaluate` in this process (what a Dask worker runs on its chunk)."""
        params = np.asarray(params, dtype=np.float64)
        packed = self.packed if scenes is None else self.subset(scenes)
        n = params.reshape(-1, 3).shape[0] * packed.n_scenes if batch is None else batch
        if n >= SERIAL_BELOW:
            return self._evaluate(params, packed)
        previous = numba.get_num_threads()
        numba.set_num_threads(1)
        try:
            return self._evaluate(params, packed)
        finally:
            numba.set_num_threads(previous)

    def subset(self, scenes: Sequence[int]) -> PackedScenes:
        """The scenes of index ``scenes``, packed once and kept (the last
        :data:`SUBSETS_KEPT` of them: a race's rounds change as it learns its scenes)."""
        key = tuple(int(j) for j in scenes)
        cache: dict[tuple[int, ...], PackedScenes] = self.__dict__["_subsets"]
        if key in cache:
            cache[key] = cache.pop(key)  # the most recently used last
        else:
            cache[key] = self.packed.subset(key)
            while len(cache) > SUBSETS_KEPT:
                del cache[next(iter(cache))]
        return cache[key]

    def rounds(self) -> list[np.ndarray]:
        """The scene indices of each round of a race, each in ascending order:
        ceil(k / RACE_SCENES) rounds of consecutive scenes in :meth:`scene_order`, round
        r as large as the spread's round r (below)."""
        spread = self._spread()
        order = self._by_failures(np.concatenate(spread))
        bounds = np.cumsum([0] + [r.size for r in spread])
        return [np.sort(order[a:b]) for a, b in pairwise(bounds)]

    def scene_order(self) -> np.ndarray:
        """The scenes, the most failed on in this setting's races so far first; ties (and
        every scene of an unraced setting) in the spread's order: round r of the spread
        holds every scene j with j = r modulo the number of rounds, a spread over the
        file's order, BARN's rough order of difficulty."""
        return self._by_failures(np.concatenate(self._spread()))

    def _by_failures(self, scenes: np.ndarray) -> np.ndarray:
        failures: np.ndarray = self.__dict__["_failures"]
        return scenes[np.argsort(-failures[scenes], kind="stable")]

    def _spread(self) -> list[np.ndarray]:
        k = self.packed.n_scenes
        n_rounds = max(1, -(-k // RACE_SCENES))
        return [np.arange(r, k, n_rounds, dtype=np.int64) for r in range(n_rounds)]

    def allowed_failures(self) -> int:
        """The most scenes a candidate may fail on and stay feasible (:func:`score`'s G)."""
        k = self.packed.n_scenes
        t = self.failure_tolerance if self.failure_tolerance > 0.0 else 0.0
        allowed = 0
        for f in range(k + 1):  # the very arithmetic of score(): 1 - mean(reached) - t
            if (1.0 - (k - f) / k) - t <= 0.0:
                allowed = f
        return allowed

    def race(self, params: np.ndarray, moot: np.ndarray | None = None) -> Scored:
        """The scores of ``params`` on every scene, raced (:attr:`racing`; else one call).

        ``moot`` (m,) bool, from the optimiser's survival
        (:class:`~vopf_study.optimize.columns.Survival`): the candidates whose values, if
        they are infeasible, cannot change the survival; only they may be dropped, and
        the others run on every scene. None: every candidate may be dropped.

        Every candidate runs on the first round of scenes; one that may be dropped and
        has then failed on more scenes than :meth:`allowed_failures`, or (with a
        tolerance > 0) collided on one, is infeasible whatever the other scenes give,
        and runs on no further round. Every other candidate runs on every scene and
        scores bit for bit as :func:`score` of a full evaluation (its columns are
        assembled in scene order). A dropped candidate scores by :func:`score` over the
        scenes it ran on: G = max(failed - t, collided) there, > 0 (its failures exceed
        t of all the scenes, so of fewer) and larger the faster it failed. The rounds
        follow :meth:`scene_order`, which every race updates with the failures it saw.
        """
        params = np.atleast_2d(np.asarray(params, dtype=np.float64))
        m = params.shape[0]
        droppable = np.ones(m, dtype=bool) if moot is None else np.asarray(moot, dtype=bool)
        if droppable.shape != (m,):
            raise ValueError(
                f"Setting.race: `moot` must hold one flag per candidate ({m}); "
                f"got shape {droppable.shape}"
            )
        if not self.racing or m == 0:
            return self.score(self.evaluate(params))
        rounds = self.rounds()
        failures_seen: np.ndarray = self.__dict__["_failures"]
        if len(rounds) < 2 or not droppable.any():  # every scene at once, seen for later
            res = self.evaluate(params)
            failures_seen += (~self.successes(res)).sum(axis=0)
            return self.score(res)
        k = self.packed.n_scenes
        t = self.failure_tolerance
        allowed = self.allowed_failures()
        names = [f.name for f in fields(BatchResult)]
        full: dict[str, np.ndarray] = {}
        alive = np.arange(m)
        failures = np.zeros(m, dtype=np.int64)
        collided = np.zeros(m, dtype=bool)
        dropped = np.full(m, -1, dtype=np.int64)  # the round a candidate was dropped after
        for r, scenes in enumerate(rounds):
            res = self.evaluate(params[alive], scenes, batch=m * k)
            for name in names:
                part = getattr(res, name)
                if name not in full:
                    full[name] = np.zeros((m, k), dtype=part.dtype)
                full[name][np.ix_(alive, scenes)] = part
            failed = ~self.successes(res)
            failures_seen[scenes] += failed.sum(axis=0)
            failures[alive] += failed.sum(axis=1)
            collided[alive] |= (res.status == COLLISION).any(axis=1)
            out = failures[alive] > allowed
            if t > 0.0:
                out |= collided[alive]
            out &= droppable[alive]
            dropped[alive[out]] = r
            alive = alive[~out]
            if alive.size == 0:
                break
        parts = [(alive, np.arange(k))]
        for r in np.unique(dropped[dropped >= 0]):
            parts.append((np.flatnonzero(dropped == r), np.sort(np.concatenate(rounds[: r + 1]))))
        out_scores = {name: np.empty(m) for name in ("d", "alphapath", "min_safe", "failed",
                                                     "violation")}  # fmt: skip
        for rows, cols in parts:
            if rows.size == 0:
                continue
            sub = BatchResult(
                **{n: np.ascontiguousarray(full[n][np.ix_(rows, cols)]) for n in names}
            )
            s = self.score(sub)
            for name, arr in out_scores.items():
                arr[rows] = getattr(s, name)
        return Scored(**out_scores)

    def _evaluate(self, params: np.ndarray, packed: PackedScenes) -> BatchResult:
        dwa = None
        if self.dwa is not None:  # the rows are the DWA's gains; the field's columns unused
            rows = np.atleast_2d(params)
            samples = np.tile([self.dwa.v_samples, self.dwa.w_samples], (rows.shape[0], 1))
            dwa = np.column_stack([rows, samples]).astype(np.float64)
            params = np.tile([0.5, 1.0, 1.0], (rows.shape[0], 1))
        return evaluate_batch(
            params,
            packed,
            robot_radius=self.robot_radius,
            margin=self.margin,
            spec=self.spec,
            virtual=self.virtual,
            rho0=self.rho0,
            max_steps=self.max_steps,
            sensor=self.sensor,
            escape=self.escape,
            index=self.index,
            max_travel=None if dwa is not None else self.max_travel,  # per DWA period: none
            noise=self.noise,
            keep=self.keep,
            kinematics=self.kinematics,
            dwa=dwa,
            memory=self.memory,
        )

    def successes(self, result: BatchResult) -> np.ndarray:
        """Per (candidate, scene): reached, and never closer than :attr:`success_margin`.

        The batch's min_safe is min(rho - R) - margin (eq. 5's margin), so the least
        clearance is min_safe + margin; with a success margin of 0 this is ``reached``.
        """
        reached = result.reached
        if self.success_margin <= 0.0:
            return reached
        return reached & (result.min_safe + self.margin >= self.success_margin)

    def score(self, result: BatchResult) -> Scored:
        return score(
            result, failure_tolerance=self.failure_tolerance, successes=self.successes(result)
        )


@dataclass(frozen=True)
class Scored:
    """Per-candidate objectives aggregated over scenes, all finite."""

    d: np.ndarray
    alphapath: np.ndarray
    min_safe: np.ndarray  # smallest eq. 5 value over scenes [m]
    failed: np.ndarray  # fraction of scenes not reached, in [0, 1]
    violation: np.ndarray  # pymoo's G: <= 0 is feasible

    @property
    def feasible(self) -> np.ndarray:
        return self.violation <= 0.0


def score(
    result: BatchResult, *, failure_tolerance: float = 0.0, successes: np.ndarray | None = None
) -> Scored:
    """Aggregate a :class:`BatchResult` over its scenes: mean d and alphapath, worst min_safe.

    With ``failure_tolerance`` 0 (the paper's single test case) a candidate is
    feasible only if it reaches the goal on every scene, and d and alphapath
    are means over all scenes. With a tolerance t > 0 (many scenes, where no
    candidate solves them all) a candidate is feasible if it fails on at most a
    share t of the scenes and collides on none: G = max(failed - t, collided);
    d and alphapath are then means over the scenes it reached. ``successes``
    (m, k), when given, counts as reached (e.g. reached and safe at a margin,
    :meth:`Setting.successes`); by default it is ``result.reached``.
    """

    def finite(a: np.ndarray) -> np.ndarray:
        return np.nan_to_num(a, nan=BIG, posinf=BIG, neginf=-BIG)

    reached = result.reached if successes is None else successes
    failed = 1.0 - reached.mean(axis=1)
    if failure_tolerance <= 0.0:
        d = result.d.mean(axis=1)
        alpha = result.alphapath.mean(axis=1)
        violation = failed
    else:
        n_ok = reached.sum(axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            d = np.where(n_ok > 0, np.where(reached, result.d, 0.0).sum(axis=1) / n_ok, BIG)
            alpha = np.where(
                n_ok > 0, np.where(reached, result.alphapath, 0.0).sum(axis=1) / n_ok, BIG
            )
        collided = (result.status == 1).mean(axis=1)
        violation = np.maximum(failed - failure_tolerance, collided)
    return Scored(
        d=finite(d),
        alphapath=finite(alpha),
        min_safe=finite(result.min_safe.min(axis=1)),
        failed=failed,
        violation=violation,
    )


class VOPFProblem(Problem):
    """Minimise (d, alphapath) over (lam, eta[, step level]) for one robot and margin.

    ``step_sizes`` are the levels [m]; with one level the variables are (lam, eta).
    Each ``_evaluate`` is one :func:`vopf_study.evaluate_batch` call for the whole
    population, or one per round of its race on several scenes (:meth:`Setting.race`),
    where the optimiser passes ``moot`` (its survival's
    :meth:`~vopf_study.optimize.columns.Survival.moot`, as
    :class:`~vopf_study.optimize.columns.ColumnNSGA2` does): only those candidates may
    be dropped. Without it (pymoo's own algorithms) none is.
    """

    def __init__(
        self,
        setting: Setting,
        step_sizes: Sequence[float],
        *,
        lambda_bounds: tuple[float, float] = (0.01, 0.99),
        eta_bounds: tuple[float, float] = (0.0, 6.0),
    ) -> None:
        where = "VOPFProblem"
        steps = np.asarray(step_sizes, dtype=np.float64).ravel()
        if steps.size == 0:
            raise ValueError(f"{where}: `step_sizes` must hold at least one step size; got none")
        for i, s in enumerate(steps):
            _checks.positive(where, f"step_sizes[{i}]", float(s))
        lo, hi = (_checks.finite(where, "lambda_bounds", float(b)) for b in lambda_bounds)
        if not 0.0 < lo < hi:
            raise ValueError(
                f"{where}: `lambda_bounds` must satisfy 0 < low < high; got {(lo, hi)}"
            )
        elo, ehi = (_checks.finite(where, "eta_bounds", float(b)) for b in eta_bounds)
        if not 0.0 <= elo < ehi:
            raise ValueError(
                f"{where}: `eta_bounds` must satisfy 0 <= low < high; got {(elo, ehi)}"
            )
        self.setting = setting
        self.step_sizes = steps
        self.multi_level = steps.size > 1
        xl = [lo, elo] + ([0.0] if self.multi_level else [])
        xu = [hi, ehi] + ([float(steps.size - 1)] if self.multi_level else [])
        # requires_kwargs: pymoo passes the optimiser's `moot` on to _evaluate
        super().__init__(n_var=len(xl), n_obj=2, n_ieq_constr=1, xl=xl, xu=xu, requires_kwargs=True)

    def params(self, X: np.ndarray) -> np.ndarray:
        """Rows (lam, eta, step [m]) of the decision vectors ``X``."""
        X = np.atleast_2d(np.asarray(X, dtype=np.float64))
        return np.column_stack([X[:, 0], X[:, 1], self.steps_of(X)])

    def levels_of(self, X: np.ndarray) -> np.ndarray:
        """Step-level index of each row of ``X``."""
        X = np.atleast_2d(X)
        if not self.multi_level:
            return np.zeros(X.shape[0], dtype=np.int64)
        return np.clip(np.rint(X[:, 2]), 0, self.step_sizes.size - 1).astype(np.int64)

    def steps_of(self, X: np.ndarray) -> np.ndarray:
        return self.step_sizes[self.levels_of(X)]

    def _evaluate(
        self, X: np.ndarray, out: dict[str, Any], *args: Any, moot: Any = None, **kwargs: Any
    ) -> None:
        """``moot``: from the optimiser, which candidates a race may drop
        (:meth:`Setting.race`); None: none (every candidate on every scene)."""
        if moot is None:
            moot = np.zeros(np.atleast_2d(X).shape[0], dtype=bool)
        s = self.setting.race(self.params(X), moot)
        out["F"] = np.column_stack([s.d, s.alphapath])
        out["G"] = s.violation[:, None]


def round_levels(problem: Any, X: np.ndarray) -> np.ndarray:
    """A copy of ``X`` with the step-level variable (column 2, if any) rounded to its
    integer level within the problem's bounds; lam and eta untouched."""
    X = np.array(X, dtype=np.float64)
    if X.ndim == 2 and X.shape[1] > 2:
        X[:, 2] = np.clip(np.rint(X[:, 2]), problem.xl[2], problem.xu[2])
    return X


class StepIndexRepair(Repair):
    """pymoo's repair of :func:`round_levels`."""

    def _do(self, problem: Any, X: np.ndarray, **kwargs: Any) -> np.ndarray:
        return round_levels(problem, X)


class StratifiedSampling(Sampling):
    """Uniform (lam, eta) in the bounds; step levels dealt out evenly (N/L each), shuffled.

    The paper's step 1: "a random population ... with step size varying
    discretely from 0.1*radius to 1*radius".
    """

    def _do(self, problem: Any, n_samples: int, *args: Any, random_state: Any = None, **kw: Any):
        rng = random_state if random_state is not None else np.random.default_rng()
        xl, xu = np.asarray(problem.xl, dtype=float), np.asarray(problem.xu, dtype=float)
        X = xl + rng.random((n_samples, problem.n_var)) * (xu - xl)
        if problem.n_var > 2:
            n_levels = round(xu[2]) + 1
            X[:, 2] = rng.permutation(np.arange(n_samples) % n_levels)
        return X
