"""Validation in unknown environments: drive every scene of a file with each planner.

The controller under test (``primary``) runs beside two baselines (unless
``validate(..., baselines=False)``): ``classical`` (the field without the
virtual obstacle, with the primary's eta and no escape) and ``paper-fixed``
(the paper's lam = 0.6, eta = 5.15 of section 3.3, no escape). Each planner is
one jitted, parallel batch over the scenes, with the robot sensing only what its
sensor sees (docs/validation.md).
The figures are kinematic: no robot dynamics.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vopf_runtime import _checks
from vopf_runtime.dwa import DwaEntry, DwaGains
from vopf_runtime.escape import ESCAPE_KIND as ESCAPE_KIND  # re-exported: the runtime's name
from vopf_runtime.escape import Escape, EscapeSpec
from vopf_runtime.kinematics import Unicycle
from vopf_runtime.memory import Memory
from vopf_runtime.noise import Noise, scene_seed
from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import Sensor
from vopf_study.engine.rollout import (
    STATUS_NAMES,
    BatchResult,
    PackedScenes,
    evaluate_batch,
    simulate,
)
from vopf_study.scenes.format import Scene

PAPER_FIXED = (0.6, 5.15)  # section 3.3's optimum for the 0.7 m robot


MARGIN_DEFAULT = 0.10  # [m] surface clearance a successful run keeps at every position
CONTROL_PERIOD_DEFAULT = 0.1  # [s] time per move: 0.05 m moves are 0.5 m/s
BARN_SPEED = 2.0  # [m/s] the BARN challenge's optimal time is the reference path at this speed
BARN_TIME_LIMIT = 100.0  # [s] the challenge counts a run this long as a failure


def nav_metric(success: bool, reference_length: float, actual_time: float) -> float:
    """The BARN challenge's navigation metric of one run (its ``run.py``).

    ``success * OT / clip(AT, 2 OT, 8 OT)`` with the optimal time OT =
    ``reference_length`` [m] / 2 m/s and AT = ``actual_time`` [s]: 0 for a
    failure or a run of :data:`BARN_TIME_LIMIT` s or more, at most 0.5 (a run at
    least twice as fast as the reference path at 2 m/s does not score more).
    """
    if not success or not actual_time < BARN_TIME_LIMIT:
        return 0.0
    optimal = reference_length / BARN_SPEED
    return optimal / min(max(actual_time, 2.0 * optimal), 8.0 * optimal)


@dataclass(frozen=True)
class Planner:
    """A planner to validate: a table of (step, lam, eta) levels, the virtual obstacle, escape."""

    name: str
    levels: np.ndarray  # (L, 3): step [m], lam, eta
    virtual: bool = True
    escape: Escape | None = None
    description: str = ""
    keep: float = 0.0  # [m] clearance kept: sensed obstacles grown by it (docs/model.md)
    dwa: DwaGains | None = None  # the dynamic window approach drives instead (docs/peers.md)
    memory: Memory | None = None  # disc sensing: the disc memory (vopf_runtime.memory)

    def describe(self) -> dict[str, Any]:
        if self.dwa is not None:
            return {"dwa": self.dwa.to_json(), "keep": self.keep, "description": self.description}
        out = {
            "levels": self.levels.tolist(),
            "virtual": self.virtual,
            "escape": None if self.escape is None else escape_to_json(self.escape),
            "keep": self.keep,
            "description": self.description,
        }
        if self.memory is not None:  # absent without one: earlier metrics files unchanged
            out["memory"] = dataclasses.asdict(self.memory)
        return out


def escape_to_json(escape: Escape) -> dict[str, Any]:
    """The table's ``escape`` object of ``escape`` (:meth:`Escape.to_spec`)."""
    return escape.to_spec().to_json()


def escape_from_options(kind: str, options: Mapping[str, Any]) -> Escape:
    """The :class:`Escape` a table's ``escape`` object describes (:meth:`Escape.from_spec`).

    Raises :class:`vopf_runtime.TableError` (a ``ValueError``) for another kind
    or a bad option.
    """
    return Escape.from_spec(EscapeSpec(kind, tuple(sorted(options.items()))))


def fixed_levels(lam: float, eta: float) -> np.ndarray:
    """One level: the same (lam, eta) at every step size."""
    return np.array([[1.0, float(lam), float(eta)]])


def entry_planner(
    entry: Any,
    label: str,
    *,
    escape: bool | None = None,
    keep: float | None = None,
    memory: Memory | None = None,
) -> Planner:
    """The primary planner of a table entry (:class:`vopf_runtime.RobotEntry`): its step
    levels, its escape (``escape`` True or False forces one on or off; True keeps the
    entry's own, or the defaults), its kept clearance (``keep`` [m] replaces it) and,
    with disc sensing, the disc memory ``memory`` (``None``: none)."""
    levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
    chosen = None
    if entry.escape is not None:
        chosen = escape_from_options(entry.escape.kind, dict(entry.escape.options))
    if escape is True and chosen is None:
        chosen = Escape()
    if escape is False:
        chosen = None
    return Planner("primary", levels, escape=chosen,
                   description=f"table {label}, entry for {entry.robot_diameter} m",
                   keep=entry.keep if keep is None else keep, memory=memory)  # fmt: skip


BASELINES = ("classical", "paper-fixed", "dwa")
"""The baselines ``vopf validate --baselines`` knows; ``dwa`` needs a unicycle."""


def dwa_planner(entry: DwaEntry, label: str, primary: Planner) -> Planner:
    """The ``dwa`` baseline: the dynamic window approach with a DWA table's entry
    (:class:`vopf_runtime.dwa.DwaEntry`), keeping the entry's clearance."""
    return Planner("dwa", primary.levels, escape=None, keep=entry.keep, dwa=entry.gains,
                   description=f"DWA (Fox et al. 1997), {label}, entry for "
                               f"{entry.robot_diameter} m at {entry.max_speed} m/s")  # fmt: skip


def baseline_planners(primary: Planner) -> list[Planner]:
    """``classical`` (no virtual obstacle, the primary's eta, no escape) and ``paper-fixed``."""
    classical = primary.levels.copy()
    return [
        Planner(
            "classical", classical, virtual=False, description="APF without the virtual obstacle"
        ),
        Planner(
            "paper-fixed",
            fixed_levels(*PAPER_FIXED),
            description="the paper's lam = 0.6, eta = 5.15 (section 3.3)",
        ),
    ]


@dataclass(frozen=True, eq=False)
class PlannerRun:
    planner: Planner
    result: BatchResult  # (1, k)


@dataclass(frozen=True, eq=False)
class Validation:
    """Every planner's batch over the scenes, and the settings that made them."""

    scenes: Sequence[Scene]
    runs: Sequence[PlannerRun]
    robot_diameter: float
    sensor: Sensor
    policy: StepPolicy
    max_steps: int
    settings: dict[str, Any] = field(default_factory=dict)
    margin: float = MARGIN_DEFAULT  # [m] clearance a success keeps at every position
    widest: np.ndarray | None = None  # [m] per scene: the best path's clearance, if known
    control_period: float = CONTROL_PERIOD_DEFAULT  # [s] time per move
    noise: Noise | None = None  # sensing and pose noise; scene j's seed is scene_seed(seed, j)
    kinematics: Unicycle | None = None  # the robot model of every planner; None: holonomic

    def run(self, name: str) -> PlannerRun:
        return next(r for r in self.runs if r.planner.name == name)


def validate(
    scenes: Sequence[Scene],
    primary: Planner,
    *,
    robot_diameter: float,
    sensor: Sensor,
    policy: StepPolicy,
    max_steps: int = 4000,
    margin: float = MARGIN_DEFAULT,
    widest: np.ndarray | None = None,
    control_period: float = CONTROL_PERIOD_DEFAULT,
    noise: Noise | None = None,
    progress: Callable[[Sequence[Planner]], Iterable[Planner]] | None = None,
    kinematics: Unicycle | None = None,
    baselines: bool = True,
    peers: Sequence[Planner] = (),
) -> Validation:
    """Drive every scene with the primary planner and (``baselines``, the default) the
    baselines.

    ``margin`` [m] is the surface clearance a run must keep at every position to
    count as a success (a run that reaches the goal closer than that is
    ``unsafe``); ``widest`` [m], per scene, the clearance of the best path
    (:mod:`vopf_study.validation.widest`), reported beside each run's.
    ``control_period`` [s] is the time each move takes, for the BARN challenge's
    navigation metric (:func:`nav_metric`). ``noise`` (:class:`vopf_runtime.noise.Noise`)
    perturbs every planner's sensing and pose alike; clearances and collisions are
    measured against the true world.
    ``progress`` wraps the loop over the planners (e.g. ``Progress.track``); it
    sees each planner's whole batch as one step, never a single rollout.
    ``kinematics`` (:class:`vopf_runtime.kinematics.Unicycle`; ``None``: holonomic) is
    the robot model every planner drives (docs/model.md, "The unicycle"); its control
    period must be ``control_period``, each move being one period. ``peers`` are more
    planners driven after those (e.g. :func:`dwa_planner`, which needs a unicycle).
    """
    margin = _checks.non_negative("validate()", "margin", margin)
    control_period = _checks.positive("validate()", "control_period", control_period)
    if kinematics is not None and kinematics.dt != control_period:
        raise ValueError(
            f"validate(): `kinematics` has the control period {kinematics.dt!r} s, but "
            f"`control_period` is {control_period!r} s: a unicycle's move is one period"
        )
    radius = robot_diameter / 2.0
    packed = PackedScenes.of(scenes)
    runs = []
    planners = [primary, *(baseline_planners(primary) if baselines else []), *peers]
    if kinematics is None and any(p.dwa is not None for p in planners):
        raise ValueError(
            "validate(): the `dwa` planner drives a unicycle; expected `kinematics` (a "
            "Unicycle), found none (holonomic)"
        )
    for planner in progress(planners) if progress is not None else planners:
        result = evaluate_batch(
            np.array([[0.5, 1.0, policy.fastest]]), packed, robot_radius=radius, margin=radius,
            sensor=sensor, escape=planner.escape, index=True, levels=planner.levels,
            policy=policy, virtual=planner.virtual, max_steps=max_steps, noise=noise,
            keep=planner.keep, memory=planner.memory, kinematics=kinematics, dwa=planner.dwa,
        )  # fmt: skip
        runs.append(PlannerRun(planner, result))
    return Validation(
        scenes, runs, robot_diameter, sensor, policy, max_steps, margin=margin, widest=widest,
        control_period=control_period, noise=noise, kinematics=kinematics,
    )  # fmt: skip


def least_clearance(v: Validation, run: PlannerRun) -> np.ndarray:
    """Per scene, the least surface clearance over the run's path [m]; < 0: overlap."""
    # the batch's min_safe is min(rho - R) - margin with the objectives' margin = R
    return run.result.min_safe[0] + v.robot_diameter / 2.0


def successes(v: Validation, run: PlannerRun) -> np.ndarray:
    """Per scene, whether the run succeeded: reached, and never closer than the margin."""
    return (run.result.status[0] == 0) & (least_clearance(v, run) >= v.margin)


def nav_metrics(v: Validation, run: PlannerRun) -> np.ndarray:
    """Per scene, the BARN navigation metric (:func:`nav_metric`); NaN without a reference."""
    ok = successes(v, run)
    out = np.full(ok.size, math.nan)
    for j, s in enumerate(v.scenes):
        if s.reference_path_length:
            at = float(run.result.moves[0, j]) * v.control_period
            out[j] = nav_metric(bool(ok[j]), s.reference_path_length, at)
    return out


def outcomes(v: Validation, run: PlannerRun) -> list[str]:
    """Per scene: ``reached`` (safe), ``unsafe`` (reached, closer than the margin), or
    the kernel's ``collision``, ``stalled``, ``max_steps``."""
    ok = successes(v, run)
    return [
        ("reached" if ok[j] else "unsafe") if code == 0 else STATUS_NAMES[code]
        for j, code in enumerate(int(c) for c in run.result.status[0])
    ]


def planner_metrics(v: Validation, run: PlannerRun) -> dict[str, float | None]:
    """The metrics of one planner over every scene (see :func:`metrics`)."""
    r = run.result
    status = r.status[0]
    n = status.size
    clearance = least_clearance(v, run)
    reached = status == 0
    ok = successes(v, run)
    finite = clearance[np.isfinite(clearance)]  # inf: no obstacle in the scene
    refs = np.array([s.reference_path_length or math.nan for s in v.scenes])
    length = r.length[0]
    has_ref = ok & np.isfinite(refs)
    succeeded = ok & (length > 0)

    def rate(code: int) -> float:
        return float(np.count_nonzero(status == code) / n)

    out: dict[str, float | None] = {
        "success_rate": float(np.count_nonzero(ok) / n),
        "reached_rate": float(np.count_nonzero(reached) / n),
        "unsafe_rate": float(np.count_nonzero(reached & ~ok) / n),
        "collision_rate": rate(1),
        "max_steps_rate": rate(3),
        "stuck_rate": rate(4),
        "stalled_rate": rate(2),
        "min_clearance": (
            float(np.min(clearance)) if n and np.isfinite(np.min(clearance)) else None
        ),  # None: no obstacle in any scene
        **{
            f"clearance_p{q}": float(np.percentile(finite, q)) if finite.size else None
            for q in (1, 10, 50)
        },
        "mean_path_ratio": float(np.mean(length[has_ref] / refs[has_ref]))
        if has_ref.any()
        else None,
        "mean_turn_per_metre": (
            float(np.mean(r.turn[0][succeeded] / length[succeeded])) if succeeded.any() else None
        ),
        "mean_escapes": float(np.mean(r.escapes[0])),
    }
    nav = nav_metrics(v, run)
    out["mean_nav_metric"] = (
        float(np.mean(nav[np.isfinite(nav)])) if np.isfinite(nav).any() else None
    )
    if v.widest is not None:  # success over the scenes where a safe path exists at all
        room = v.widest >= v.margin
        out["n_scenes_with_room"] = float(np.count_nonzero(room))
        out["success_rate_with_room"] = (
            float(np.count_nonzero(ok & room) / np.count_nonzero(room)) if room.any() else None
        )
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = clearance / v.widest
        use = ok & np.isfinite(ratio) & (v.widest > 0)
        out["mean_clearance_ratio"] = float(np.mean(ratio[use])) if use.any() else None
    return out


def metrics(v: Validation, *, scenes_file: str, primary: str = "primary") -> dict[str, Any]:
    """The ``metrics.json`` document."""
    out: dict[str, Any] = {
        "scenes_file": scenes_file,
        "n_scenes": len(v.scenes),
        "robot_diameter": v.robot_diameter,
        "sensor": v.sensor.kind,
        "primary": primary,
        "margin": v.margin,
        "keep": v.run(primary).planner.keep,
        "control_period": v.control_period,
        "planners": {run.planner.name: planner_metrics(v, run) for run in v.runs},
        "settings": {
            "sensor": {
                "kind": v.sensor.kind,
                "range": v.sensor.range,
                "beams": v.sensor.beams,
                "resolution_deg": math.degrees(v.sensor.resolution),
            },
            "step_policy": {
                "kind": v.policy.kind,
                "slowest": v.policy.slowest,
                "fastest": v.policy.fastest,
                "slow_within": v.policy.slow_within,
            },
            "max_steps": v.max_steps,
            "kinematic": True,
            "noise": {
                "range_sigma": v.noise.range_sigma if v.noise else 0.0,
                "dropout": v.noise.dropout if v.noise else 0.0,
                "pose_sigma": v.noise.pose_sigma if v.noise else 0.0,
                "seed": v.noise.seed if v.noise else None,
            },
            "planners": {run.planner.name: run.planner.describe() for run in v.runs},
            **v.settings,
        },
    }
    if v.kinematics is not None:  # a holonomic run's metrics.json stays as it was
        out["kinematics"] = v.kinematics.to_json()
    return out


def per_scene_rows(v: Validation) -> list[dict[str, Any]]:
    """One row per (scene, planner), for the CSV."""
    rows = []
    for run in v.runs:
        r = run.result
        clearance = least_clearance(v, run)
        status = outcomes(v, run)
        nav = nav_metrics(v, run)
        for j, s in enumerate(v.scenes):
            length = float(r.length[0, j])
            ref = s.reference_path_length
            rows.append(
                {
                    "scene": s.name,
                    "planner": run.planner.name,
                    "status": status[j],
                    "moves": int(r.moves[0, j]),
                    "path_length_m": length,
                    "path_ratio": length / ref if ref else "",
                    "min_clearance_m": _finite_or_blank(float(clearance[j])),
                    **_widest_columns(v, j, float(clearance[j])),
                    "turn_per_metre": float(r.turn[0, j] / length) if length > 0 else "",
                    "escapes": int(r.escapes[0, j]),
                    "nav_metric": _finite_or_blank(float(nav[j])),
                }
            )
    return rows


def _widest_columns(v: Validation, j: int, clearance: float) -> dict[str, float | str]:
    if v.widest is None:
        return {}
    widest = float(v.widest[j])
    ratio = clearance / widest if widest > 0 and math.isfinite(clearance) else ""
    return {"widest_clearance_m": widest, "clearance_ratio": ratio}


def _finite_or_blank(x: float) -> float | str:
    return x if math.isfinite(x) else ""


def paths_for(v: Validation, run: PlannerRun, indices: Sequence[int]) -> list[Any]:
    """The full rollouts of a few scenes, for the overlay figure (same settings as the batch)."""
    out = []
    radius = v.robot_diameter / 2.0
    for j in indices:
        s = v.scenes[j]
        out.append(
            simulate(
                s.start,
                s.goal,
                s.obstacle_array(),
                0.5,
                1.0,
                v.policy.fastest,
                robot_radius=radius,
                sensor=v.sensor,
                escape=run.planner.escape,
                index=True,
                levels=run.planner.levels,
                policy=v.policy,
                virtual=run.planner.virtual,
                max_steps=v.max_steps,
                noise=None
                if v.noise is None
                else dataclasses.replace(v.noise, seed=scene_seed(v.noise.seed, j)),
                keep=run.planner.keep,
                memory=run.planner.memory,
                kinematics=v.kinematics,
                dwa=run.planner.dwa,
            )
        )
    return out


def sample_scenes(v: Validation, k: int = 6, seed: int = 0) -> list[int]:
    """Up to ``k`` scenes: the primary's failures first, then a seeded random sample."""
    primary = v.runs[0].result.status[0]
    failed = [int(j) for j in np.flatnonzero(primary != 0)]
    rng = np.random.default_rng(seed)
    rest = [int(j) for j in rng.permutation(len(v.scenes)) if int(j) not in failed]
    return (failed[: k // 2] + rest)[:k]
