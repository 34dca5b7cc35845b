"""The paper's objectives: safe (eq. 5), d (eq. 6), alphapath (eqs. 7, 9-11), F (eq. 8).

:class:`ObjectiveSpec` holds every weight as a parameter; :data:`SEC_3_2` and
:data:`SEC_3_4` are the paper's two settings. The arithmetic is the jitted
:func:`vopf_study.engine.kernel.objectives`, shared by single rollouts and the batch.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from vopf_runtime import _checks
from vopf_study.engine import kernel

Window = Literal["influence", "a-to-b", "path"]
Turn = Literal["squared", "penalised"]

_WINDOWS = {
    "influence": kernel.WINDOW_INFLUENCE,
    "a-to-b": kernel.WINDOW_A_TO_B,
    "path": kernel.WINDOW_PATH,
}
_TURNS = {"squared": kernel.TURN_SQUARED, "penalised": kernel.TURN_PENALISED}


@dataclass(frozen=True)
class ObjectiveSpec:
    """Weights and readings of the objectives d and alphapath.

    penalty: w, the factor on safe < 0 in d (eq. 6): 20 in 3.2, 3 in 3.4.
    scale: S, the normaliser of d [m] (the paper's S = 2 = rho0).
    window: the positions d sums over: ``"influence"`` (nearest surface within
        rho0, the default), ``"a-to-b"`` (the paper's A to B, see docs/model.md)
        or ``"path"`` (every position).
    turn: ``"squared"`` (eq. 7) or ``"penalised"`` (eqs. 9-11, section 3.4).
    sharp_factor: factor on turns above pi/2 (eq. 9).
    inside_tolerance: depth inside the margin before eq. 10 applies [m].
    inside_gain: the 100 pi of eq. 10 [rad].
    w1, w2: weights of alphapath and d in F (eq. 8).
    """

    penalty: float = 20.0
    scale: float = 2.0
    window: Window = "influence"
    turn: Turn = "squared"
    sharp_factor: float = 5.0
    inside_tolerance: float = 0.04
    inside_gain: float = 100.0 * math.pi
    w1: float = 1.0
    w2: float = 1.0

    def __post_init__(self) -> None:
        where = "ObjectiveSpec"
        _checks.non_negative(where, "penalty", self.penalty)
        _checks.positive(where, "scale", self.scale)
        _checks.non_negative(where, "sharp_factor", self.sharp_factor)
        _checks.non_negative(where, "inside_tolerance", self.inside_tolerance)
        _checks.non_negative(where, "inside_gain", self.inside_gain)
        _checks.non_negative(where, "w1", self.w1)
        _checks.non_negative(where, "w2", self.w2)
        if self.window not in _WINDOWS:
            raise ValueError(
                f"{where}: `window` must be one of {sorted(_WINDOWS)}; got {self.window!r}"
            )
        if self.turn not in _TURNS:
            raise ValueError(f"{where}: `turn` must be one of {sorted(_TURNS)}; got {self.turn!r}")

    def kernel_args(self) -> tuple[float, float, int, int, float, float, float]:
        """The scalars :func:`vopf_study.engine.kernel.objectives` takes after ``rho0``."""
        return (
            float(self.penalty),
            float(self.scale),
            _WINDOWS[self.window],
            _TURNS[self.turn],
            float(self.sharp_factor),
            float(self.inside_tolerance),
            float(self.inside_gain),
        )

    def fitness(self, d: float, alphapath: float) -> float:
        """F = w1 * alphapath + w2 * d (eq. 8)."""
        return self.w1 * alphapath + self.w2 * d


SEC_3_2 = ObjectiveSpec()
"""Sections 3.2 and 3.3: w = 20, eq. 7, w1 = w2 = 1."""

SEC_3_4 = ObjectiveSpec(penalty=3.0, turn="penalised")
"""Section 3.4: w = 3, eqs. 9-11."""


@dataclass(frozen=True)
class PathObjectives:
    """Objectives of one path: d, alphapath, F (eq. 8) and min_safe [m]."""

    d: float
    alphapath: float
    F: float
    min_safe: float


def path_objectives(
    path: np.ndarray,
    clearance: np.ndarray,
    *,
    robot_radius: float,
    margin: float,
    spec: ObjectiveSpec = SEC_3_2,
    rho0: float = 2.0,
) -> PathObjectives:
    """Objectives of a path given the nearest-surface distance at each position.

    ``clearance[k]`` is rho_min at ``path[k]`` [m], as in :class:`Rollout`.
    ``margin`` is the safety margin of eq. 5 [m]; the section 3.4 turn form
    divides by it, so it must then be > 0.
    """
    where = "path_objectives()"
    path = np.ascontiguousarray(path, dtype=np.float64)
    clearance = np.ascontiguousarray(clearance, dtype=np.float64)
    if path.ndim != 2 or path.shape[1] != 2:
        raise ValueError(f"{where}: `path` must be an (n, 2) array; got shape {path.shape}")
    if clearance.shape != (path.shape[0],):
        raise ValueError(
            f"{where}: `clearance` must have shape ({path.shape[0]},) like `path`; "
            f"got {clearance.shape}"
        )
    robot_radius = _checks.non_negative(where, "robot_radius", robot_radius)
    margin = check_margin(where, margin, spec)
    rho0 = _checks.positive(where, "rho0", rho0)
    d, alpha, min_safe, _ = kernel.objectives(
        path, clearance, path.shape[0], robot_radius, margin, rho0, *spec.kernel_args()
    )
    return PathObjectives(float(d), float(alpha), float(spec.fitness(d, alpha)), float(min_safe))


def check_margin(where: str, margin: float, spec: ObjectiveSpec) -> float:
    """The safety margin [m]: >= 0, and > 0 where eq. 10 divides by it."""
    if spec.turn == "penalised":
        return _checks.positive(where, "margin", margin)
    return _checks.non_negative(where, "margin", margin)
