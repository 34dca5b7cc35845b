"""Step-size policies and the table's interpolation, as scalar functions.

A robot rarely moves at one step size: it slows near obstacles. The study's
rollouts and a controller use these same functions (compiled with numba by
:mod:`vopf_study`), so a step policy and the (lam, eta) it selects mean one
thing everywhere.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from . import _checks

CONSTANT, CLEARANCE = 0, 1
POLICY_NAMES = ("constant", "clearance")


def clearance_step(
    clearance: float, robot_radius: float, slowest: float, fastest: float, slow_within: float
) -> float:
    """Step size [m] that grows with the gap to the nearest sensed surface.

    The gap is ``clearance - robot_radius`` [m]; the step is ``slowest`` at a
    gap of 0 (or less), ``fastest`` at a gap of ``slow_within`` or more, and
    linear between.
    """
    gap = clearance - robot_radius
    if not gap > 0.0:
        return slowest
    if gap >= slow_within:
        return fastest
    return slowest + (fastest - slowest) * (gap / slow_within)


def interpolate(
    levels: Sequence[Sequence[float]], n_levels: int, step: float
) -> tuple[float, float, bool]:
    """(lam, eta) at ``step`` [m] from ``levels[:n_levels]`` rows (step, lam, eta).

    Linear between neighbouring step levels (strictly increasing steps); clamped
    to the end levels outside, with the flag ``extrapolated``. The arithmetic
    is that of :meth:`vopf_runtime.ParameterTable.lookup`.
    """
    lo = 0
    hi = n_levels  # first level with a step > `step`: bisect_right over the steps
    while lo < hi:
        mid = (lo + hi) // 2
        if step < levels[mid][0]:
            hi = mid
        else:
            lo = mid + 1
    i = lo
    if i == 0:
        return levels[0][1], levels[0][2], True
    if i == n_levels:
        return levels[i - 1][1], levels[i - 1][2], step > levels[i - 1][0]
    s0 = levels[i - 1][0]
    t = (step - s0) / (levels[i][0] - s0)
    l0 = levels[i - 1][1]
    e0 = levels[i - 1][2]
    return l0 + t * (levels[i][1] - l0), e0 + t * (levels[i][2] - e0), False


@dataclass(frozen=True)
class StepPolicy:
    """How the step size is chosen at each move.

    ``constant``: always ``fastest`` [m]. ``clearance``: :func:`clearance_step`,
    from ``slowest`` at contact to ``fastest`` at a gap of ``slow_within`` [m].
    """

    kind: str = "constant"
    fastest: float = 0.05
    slowest: float = 0.05
    slow_within: float = 1.0

    def __post_init__(self) -> None:
        where = "StepPolicy"
        if self.kind not in POLICY_NAMES:
            raise ValueError(
                f"{where}: `kind` must be one of {list(POLICY_NAMES)}; got {self.kind!r}"
            )
        fastest = _checks.positive(where, "fastest", self.fastest)
        slowest = _checks.positive(where, "slowest", self.slowest)
        if slowest > fastest:
            raise ValueError(
                f"{where}: `slowest` must be <= `fastest`; got slowest {slowest!r} > "
                f"fastest {fastest!r}"
            )
        object.__setattr__(self, "fastest", fastest)
        object.__setattr__(self, "slowest", slowest)
        object.__setattr__(
            self, "slow_within", _checks.positive(where, "slow_within", self.slow_within)
        )

    @classmethod
    def constant(cls, step: float) -> StepPolicy:
        return cls("constant", fastest=step, slowest=step)

    @classmethod
    def by_clearance(cls, slowest: float, fastest: float, slow_within: float = 1.0) -> StepPolicy:
        return cls("clearance", fastest=fastest, slowest=slowest, slow_within=slow_within)

    @property
    def code(self) -> int:
        return POLICY_NAMES.index(self.kind)

    def step(self, clearance: float, robot_radius: float) -> float:
        """The step size [m] at ``clearance`` [m] for a robot of ``robot_radius`` [m]."""
        if self.kind == "constant":
            return self.fastest
        return clearance_step(clearance, robot_radius, self.slowest, self.fastest, self.slow_within)
