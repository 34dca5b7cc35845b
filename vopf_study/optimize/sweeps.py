"""Exhaustive sweeps over lam (section 3.2) and over a (lam, eta) grid (section 3.3).

Every candidate is one row of one :func:`vopf_study.evaluate_batch` call; the
optimum minimises F (eq. 8) over the rollouts that reach the goal without
collision.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from vopf_runtime import _checks
from vopf_study.engine.objectives import SEC_3_2, ObjectiveSpec
from vopf_study.engine.rollout import MAX_STEPS_DEFAULT, evaluate_batch
from vopf_study.scenes.format import Scene


@dataclass(frozen=True, eq=False)
class SweepResult:
    """Objectives of each candidate (lam, eta) at one step size on one scene.

    Arrays have one entry per candidate; ``F`` is ``inf`` where the rollout did
    not reach the goal (``reached`` False). ``best`` indexes the least F, or is
    None when no candidate reached the goal.
    """

    lam: np.ndarray
    eta: np.ndarray
    step: float
    d: np.ndarray
    alphapath: np.ndarray
    F: np.ndarray
    min_safe: np.ndarray
    reached: np.ndarray
    status: np.ndarray

    @property
    def best(self) -> int | None:
        if not self.reached.any():
            return None
        return int(np.argmin(self.F))


def sweep(
    scene: Scene,
    lam: np.ndarray,
    eta: np.ndarray,
    *,
    step: float,
    robot_radius: float,
    margin: float,
    spec: ObjectiveSpec = SEC_3_2,
    virtual: bool = True,
    rho0: float = 2.0,
    max_steps: int = MAX_STEPS_DEFAULT,
) -> SweepResult:
    """Evaluate candidates ``(lam[i], eta[i])`` at one ``step`` [m] on ``scene``."""
    lam = np.asarray(lam, dtype=np.float64).ravel()
    eta = np.asarray(eta, dtype=np.float64).ravel()
    if lam.shape != eta.shape:
        raise ValueError(
            f"sweep(): `lam` and `eta` must have the same length; got {lam.size} and {eta.size}"
        )
    step = _checks.positive("sweep()", "step", step)
    params = np.column_stack([lam, eta, np.full_like(lam, step)])
    res = evaluate_batch(
        params, scene, robot_radius=robot_radius, margin=margin, spec=spec, virtual=virtual,
        rho0=rho0, max_steps=max_steps,
    )  # fmt: skip
    reached = res.reached[:, 0]
    d = res.d[:, 0]
    alpha = res.alphapath[:, 0]
    F = np.where(reached, spec.w1 * alpha + spec.w2 * d, np.inf)
    return SweepResult(lam, eta, step, d, alpha, F, res.min_safe[:, 0], reached, res.status[:, 0])


def lambda_grid(n: int = 99) -> np.ndarray:
    """``n`` values of lam evenly inside the open interval (0, 1): 0.01 ... 0.99 for n = 99."""
    if n < 1:
        raise ValueError(f"lambda_grid(): `n` must be >= 1; got {n}")
    return np.arange(1, n + 1) / (n + 1)


def lambda_sweep(
    scene: Scene,
    *,
    step: float,
    robot_radius: float,
    margin: float,
    eta: float = 1.0,
    lam: np.ndarray | None = None,
    spec: ObjectiveSpec = SEC_3_2,
    **kwargs: float,
) -> SweepResult:
    """Section 3.2: sweep lam in (0, 1) at fixed ``eta``."""
    lam = lambda_grid() if lam is None else np.asarray(lam, dtype=np.float64)
    return sweep(
        scene, lam, np.full_like(lam, eta), step=step, robot_radius=robot_radius, margin=margin,
        spec=spec, **kwargs,  # type: ignore[arg-type]
    )  # fmt: skip
