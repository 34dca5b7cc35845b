"""The DWA peer's gains tuned by NSGA-II, on the same objectives as the field's.

Decision variables, one row per candidate: ``clearance_gain``, ``speed_gain`` and
``horizon`` [s] of :class:`vopf_runtime.dwa.DwaGains` (the heading term's weight is
1), within :data:`BOUNDS` or a study's ``[dwa]`` bounds. Each candidate drives
every training scene through the very rollout and scoring of the field's
candidates (:class:`~vopf_study.optimize.problem.Setting` with ``dwa`` set: the same
sensing, noise, kept clearance, unicycle, race and constraint), so that both
planners are tuned alike: ``F = (d, alphapath)`` (eqs. 6 and 7), ``G`` the share of
scenes failed beyond the tolerance, or a collision.

The NSGA-II is pymoo's, with uniform sampling in the bounds and the field's
mating (SBX, polynomial mutation, the vectorised tournament); the gains that
ship are the final front's choice by the study's ``[table] policy``: ``min-F``
(the least d + alphapath, the default) or ``safest`` (the least d), as a field
table's export chooses (:mod:`vopf_study.deploy.export`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from pymoo.core.problem import Problem
from pymoo.operators.sampling.rnd import FloatRandomSampling

from vopf_runtime.dwa import GAIN_NAMES, DwaGains
from vopf_study.optimize.algorithms import (
    NSGASettings,
    Optimiser,
    drive,
    non_dominated,
    rank_and_crowding_nsga2,
)
from vopf_study.optimize.checkpoint import Checkpoint
from vopf_study.optimize.problem import Setting

__all__ = ["BOUNDS", "POLICIES", "DwaProblem", "DwaRun", "dwa_nsga2", "run_dwa"]

POLICIES = ("min-F", "safest")
BOUNDS = ((0.0, 5.0), (0.0, 5.0), (0.5, 3.0))
"""Default bounds of (clearance_gain, speed_gain, horizon [s])."""


class DwaProblem(Problem):
    """Minimise (d, alphapath) over the DWA's (clearance_gain, speed_gain, horizon).

    ``setting.dwa`` gives the window's samples; each ``_evaluate`` is one batch for
    the whole population, or one per round of its race (:meth:`Setting.race`).
    """

    def __init__(self, setting: Setting, bounds: tuple[tuple[float, float], ...] = BOUNDS) -> None:
        if setting.dwa is None:
            raise ValueError("DwaProblem: `setting.dwa` must be a DwaGains (its samples); got None")
        if len(bounds) != len(GAIN_NAMES):
            raise ValueError(
                f"DwaProblem: `bounds` must hold {len(GAIN_NAMES)} (low, high) pairs, for "
                f"{', '.join(GAIN_NAMES)}; got {len(bounds)}"
            )
        for name, (lo, hi) in zip(GAIN_NAMES, bounds, strict=True):
            low_ok = lo > 0.0 if name == "horizon" else lo >= 0.0
            if not (low_ok and lo < hi < float("inf")):
                expected = "0 < low < high" if name == "horizon" else "0 <= low < high"
                raise ValueError(
                    f"DwaProblem: `bounds` of {name} must satisfy {expected}; got {(lo, hi)}"
                )
        self.setting = setting
        super().__init__(
            n_var=3, n_obj=2, n_ieq_constr=1,
            xl=[b[0] for b in bounds], xu=[b[1] for b in bounds],
        )  # fmt: skip

    def _evaluate(self, X: np.ndarray, out: dict[str, Any], *args: Any, **kwargs: Any) -> None:
        s = self.setting.race(np.atleast_2d(X))
        out["F"] = np.column_stack([s.d, s.alphapath])
        out["G"] = s.violation[:, None]


def dwa_nsga2(settings: NSGASettings) -> Optimiser:
    """pymoo's NSGA-II: uniform sampling, the field's mating, rank-and-crowding survival
    (on arrays, :mod:`vopf_study.optimize.columns`: pymoo's results bit for bit)."""
    return rank_and_crowding_nsga2(settings, settings.pop_size, FloatRandomSampling())


@dataclass(frozen=True, eq=False)
class DwaRun:
    """The final population (``X`` gains, ``F`` objectives, ``G`` violations), its feasible
    front's indices (by d), the chosen gains and the wall time [s]."""

    X: np.ndarray
    F: np.ndarray
    G: np.ndarray
    front: np.ndarray
    chosen: DwaGains
    chosen_index: int
    policy: str
    seconds: float
    evaluations: int

    def to_json(self) -> dict[str, Any]:
        def point(i: int) -> dict[str, float]:
            gains = dict(zip(GAIN_NAMES, (float(x) for x in self.X[i]), strict=True))
            return {**gains, "d": float(self.F[i, 0]), "alphapath": float(self.F[i, 1]),
                    "violation": float(self.G[i])}  # fmt: skip

        return {
            "policy": self.policy,
            "chosen": self.chosen.to_json(),
            "chosen_point": point(self.chosen_index),
            "front": [point(int(i)) for i in self.front],
            "population": [point(i) for i in range(self.X.shape[0])],
            "seconds": round(self.seconds, 3),
            "evaluations": self.evaluations,
        }


def run_dwa(
    setting: Setting,
    settings: NSGASettings,
    seed: int,
    *,
    bounds: tuple[tuple[float, float], ...] = BOUNDS,
    policy: str = "min-F",
    progress: Callable[[Any], None] | None = None,
    checkpoint: Checkpoint | None = None,
    key: str = "dwa",
) -> DwaRun:
    """NSGA-II over the DWA's gains for ``setting`` (``setting.dwa`` set); the seed goes to
    pymoo's ``setup``. With no feasible candidate the least infeasible one is chosen."""
    if policy not in POLICIES:
        raise ValueError(
            f"run_dwa(): `policy` must be one of {', '.join(POLICIES)}; got {policy!r}"
        )
    problem = DwaProblem(setting, bounds)
    t0 = time.perf_counter()
    algo = drive(dwa_nsga2(settings), problem, settings.n_gen, seed, progress,
                 checkpoint=checkpoint, key=key)  # fmt: skip
    pop = algo.pop
    X = np.asarray(pop.get("X"), dtype=np.float64)
    F = np.asarray(pop.get("F"), dtype=np.float64)
    G = np.asarray(pop.get("G"), dtype=np.float64)[:, 0]
    feasible = np.flatnonzero(G <= 0.0)
    if feasible.size:
        keep = feasible[non_dominated(F[feasible])]
        front = keep[np.lexsort((F[keep, 1], F[keep, 0]))]
        score = F[front, 0] + F[front, 1] if policy == "min-F" else F[front, 0]
        index = int(front[int(np.argmin(score))])  # the first of equals: fronts sort by d
    else:
        front = np.zeros(0, dtype=np.int64)
        index = int(np.lexsort((F[:, 0], G))[0])
    assert setting.dwa is not None  # DwaProblem checked it
    c, s, h = (float(x) for x in X[index])
    chosen = DwaGains(c, s, h, setting.dwa.v_samples, setting.dwa.w_samples)
    return DwaRun(X, F, G, front, chosen, index, policy, time.perf_counter() - t0,
                  int(algo.evaluator.n_eval))  # fmt: skip
