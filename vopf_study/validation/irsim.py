"""ir-sim at scale: every scene in the ir-sim simulator beside the kernel (``vopf irsim --scenes``).

The same scenes, robot, table, sensing and limits run twice: in ir-sim
(:mod:`vopf_study.validation.irsim_pool`: ir-sim's lidar, its kinematics and its
collision checks, the runtime controller as its ``vopf`` behaviour) and in the
kernel (:func:`vopf_study.validation.validate.validate` without the baselines:
the jitted rollouts). Both become planners of one
:class:`~vopf_study.validation.validate.Validation`, ``kernel`` and ``irsim``, so
that ``vopf validate``'s metrics, rows and figures apply to both unchanged. Baselines
(ir-sim's own behaviours, :mod:`vopf_study.validation.irsim_baselines`) run in the same
pool through the same loop and become further planners, each named as its baseline.

An ir-sim run is ``reached`` when ir-sim says the robot arrived (within its goal
threshold, 0.1 m) and its least clearance kept the margin (else ``unsafe``),
``collision`` when ir-sim reports one, ``stalled`` when the controller found no
force, ``timeout`` after the step limit; in the validation's status codes a
timeout is ``max_steps``.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vopf_runtime.kinematics import Unicycle
from vopf_runtime.noise import Noise
from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import Sensor
from vopf_study.engine.rollout import STATUS_NAMES, BatchResult, Rollout
from vopf_study.scenes.format import Scene
from vopf_study.validation.irsim_pool import IrsimSettings, SceneRun, run_planners
from vopf_study.validation.validate import (
    Planner,
    PlannerRun,
    Validation,
    outcomes,
    per_scene_rows,
    sample_scenes,
    validate,
)

__all__ = [
    "IRSIM",
    "KERNEL",
    "Comparison",
    "agreement",
    "compare",
    "irsim_outcomes",
    "irsim_rollouts",
    "scene_rows",
    "shown_scenes",
]

KERNEL = "kernel"
IRSIM = "irsim"
_CODE = {"reached": 0, "collision": 1, "stalled": 2, "timeout": 3}  # STATUS_NAMES' indices
# the kernel's ends of a run that ir-sim calls a timeout (the kernel's stuck rule ends a
# hopeless run early; ir-sim's runs go on to the step limit)
_AS_IRSIM = {"max_steps": "timeout", "stuck": "timeout"}


@dataclass(frozen=True, eq=False)
class Comparison:
    """The kernel's and ir-sim's runs of the same scenes: ``validation`` holds both as
    planners (``kernel`` first, ``irsim``, then the baselines), ``runs`` ir-sim's per scene
    (paths, wall times), ``baselines`` each baseline's; ``irsim_seconds`` the wall time of
    all the ir-sim runs (one pool)."""

    validation: Validation
    runs: Sequence[SceneRun]
    kernel_seconds: float
    irsim_seconds: float
    baselines: Mapping[str, Sequence[SceneRun]] = field(default_factory=dict)


def _batch(runs: Sequence[SceneRun], robot_radius: float) -> BatchResult:
    """ir-sim's runs as a kernel batch of shape (1, k) (``d`` and ``alphapath`` NaN)."""

    def row(values: Sequence[float], dtype: Any = float) -> np.ndarray:
        return np.array([values], dtype=dtype)

    nan = [math.nan] * len(runs)
    return BatchResult(
        d=row(nan),
        alphapath=row(nan),
        # the batch's min_safe is the least clearance minus the radius (validate's margin = R)
        min_safe=row([r.min_clearance - robot_radius for r in runs]),
        status=row([_CODE[r.outcome] for r in runs], np.int64),
        moves=row([r.steps for r in runs], np.int64),
        length=row([r.path_length for r in runs]),
        escapes=row([r.escapes for r in runs], np.int64),
        turn=row([r.turn for r in runs]),
    )


def _peer_planner(name: str, b: IrsimSettings) -> Planner:
    """A baseline as a planner: no levels, no virtual obstacle, no escape."""
    description = f"ir-sim's {b.behavior_name} behaviour, options {dict(b.behavior)}"
    return Planner(name, np.empty((0, 3)), virtual=False, description=description)


def compare(
    scenes: Sequence[Scene],
    primary: Planner,
    settings: IrsimSettings,
    *,
    margin: float,
    workers: int | None = None,
    beams: int = 360,
    lidar_range: float = 2.5,
    progress: Callable[[str, int], Callable[[], None]] | None = None,
    baselines: Mapping[str, IrsimSettings] | None = None,
) -> Comparison:
    """Run ``scenes`` in the kernel (planner ``primary``, renamed ``kernel``) and in ir-sim
    (``settings``), with the same robot, lidar (``beams`` over the full circle,
    ``lidar_range`` [m]), range noise, limits and step limit.

    ``baselines`` (name -> settings, as
    :func:`vopf_study.validation.irsim_baselines.baseline_settings` makes them) run the
    same scenes in ir-sim with other behaviours, in the same pool: planners named as the
    baselines, after ``irsim``.

    ``progress(label, total)`` returns a callable advanced once per finished unit
    (the kernel's batch, then each ir-sim run).
    """
    baselines = dict(baselines or {})
    kinematics = settings.unicycle
    dt = settings.control_period if kinematics is None else kinematics.dt
    step = settings.speed * dt if kinematics is None else kinematics.v_max * kinematics.dt
    noise = Noise(settings.range_noise, 0.0, 0.0, settings.seed)
    kernel_planner = Planner(KERNEL, primary.levels, virtual=primary.virtual, escape=primary.escape,
                             description=primary.description, keep=primary.keep)  # fmt: skip
    sensor = Sensor.lidar(beams=beams, resolution=2.0 * math.pi / beams, range=lidar_range)
    tick = progress("kernel", 1) if progress is not None else None
    t0 = time.perf_counter()
    v = validate(
        scenes, kernel_planner, robot_diameter=settings.robot_diameter, sensor=sensor,
        policy=StepPolicy.constant(step), max_steps=settings.max_steps, margin=margin,
        control_period=dt, noise=None if noise.silent else noise, kinematics=kinematics,
        baselines=False,
    )  # fmt: skip
    kernel_seconds = time.perf_counter() - t0
    if tick is not None:
        tick()
    planners = [settings, *baselines.values()]
    tick = progress("ir-sim", len(scenes) * len(planners)) if progress is not None else None
    t0 = time.perf_counter()
    runs, *others = run_planners(
        scenes, planners, workers=workers, done=None if tick is None else (lambda _: tick())
    )
    irsim_seconds = time.perf_counter() - t0
    irsim_planner = Planner(
        IRSIM, primary.levels, virtual=primary.virtual, escape=primary.escape,
        description=f"ir-sim: {primary.description}", keep=primary.keep,
    )  # fmt: skip
    radius = settings.robot_diameter / 2.0
    peers = [
        PlannerRun(_peer_planner(name, b), _batch(peer_runs, radius))
        for (name, b), peer_runs in zip(baselines.items(), others, strict=True)
    ]
    every = Validation(
        v.scenes, [v.runs[0], PlannerRun(irsim_planner, _batch(runs, radius)), *peers],
        v.robot_diameter, v.sensor, v.policy, v.max_steps, settings=dict(v.settings),
        margin=v.margin, widest=v.widest, control_period=v.control_period, noise=v.noise,
        kinematics=v.kinematics,
    )  # fmt: skip
    return Comparison(every, runs, kernel_seconds, irsim_seconds,
                      dict(zip(baselines, others, strict=True)))  # fmt: skip


def irsim_outcomes(c: Comparison, planner: str = IRSIM) -> list[str]:
    """Per scene, the outcome of an ir-sim planner (``irsim`` or a baseline): ``reached``,
    ``unsafe``, ``collision``, ``stalled`` or ``timeout``."""
    run = c.validation.run(planner)
    return ["timeout" if o == "max_steps" else o for o in outcomes(c.validation, run)]


def _sim_runs(c: Comparison, planner: str) -> Sequence[SceneRun]:
    return c.runs if planner == IRSIM else c.baselines[planner]


def kernel_outcomes(c: Comparison) -> list[str]:
    """Per scene, the kernel's outcome (``vopf validate``'s words)."""
    return outcomes(c.validation, c.validation.runs[0])


def same_outcome(kernel: str, irsim: str) -> bool:
    """Whether the kernel's outcome and ir-sim's are the same (the kernel's ``max_steps``
    and ``stuck`` are ir-sim's ``timeout``)."""
    return _AS_IRSIM.get(kernel, kernel) == irsim


def agreement(c: Comparison) -> dict[str, Any]:
    """How far ir-sim's runs agree with the kernel's: the share of scenes with the same
    outcome, and over the scenes both reached, the differences of path length [m]
    and of least clearance [m] (ir-sim minus kernel)."""
    k_out, i_out = kernel_outcomes(c), irsim_outcomes(c)
    same = [same_outcome(a, b) for a, b in zip(k_out, i_out, strict=True)]
    kr, ir = c.validation.runs[0].result, c.validation.runs[1].result
    both = np.array([a == b == "reached" for a, b in zip(k_out, i_out, strict=True)])
    dl = (ir.length[0] - kr.length[0])[both]
    dc = (ir.min_safe[0] - kr.min_safe[0])[both]

    def stats(x: np.ndarray) -> dict[str, float | None]:
        if not x.size:
            return {"median": None, "median_abs": None, "max_abs": None}
        return {"median": float(np.median(x)), "median_abs": float(np.median(np.abs(x))),
                "max_abs": float(np.max(np.abs(x)))}  # fmt: skip

    ratio = (ir.length[0][both] / kr.length[0][both]) if both.any() else np.array([])
    return {
        "n_scenes": len(same),
        "same_outcome": int(sum(same)),
        "same_outcome_rate": float(np.mean(same)) if same else None,
        "both_reached": int(both.sum()),
        "path_length_diff_m": stats(dl),
        "path_length_ratio_max_dev": float(np.max(np.abs(ratio - 1.0))) if ratio.size else None,
        "min_clearance_diff_m": stats(dc),
        "disagreements": [
            {"scene": s.name, "kernel": a, "irsim": b}
            for s, a, b, ok in zip(c.validation.scenes, k_out, i_out, same, strict=True)
            if not ok
        ],
    }


def scene_rows(c: Comparison) -> list[dict[str, Any]]:
    """One row per scene: ir-sim's outcome and the kernel's side by side (``vopf validate``'s
    columns, prefixed ``irsim_`` and ``kernel_``), whether they agree, ir-sim's wall time;
    then each baseline's columns and wall time, prefixed with its name (``rvo_status``, ...)."""
    rows = per_scene_rows(c.validation)  # (scene, planner) rows, planner by planner
    k = len(c.validation.scenes)
    names = [r.planner.name for r in c.validation.runs]
    block = {name: rows[i * k : (i + 1) * k] for i, name in enumerate(names)}
    sims = names[1:]  # irsim, then the baselines
    status = {name: irsim_outcomes(c, name) for name in sims}
    out = []
    for j, a in enumerate(block[KERNEL]):
        row: dict[str, Any] = {"scene": a["scene"]}
        row["irsim_status"] = status[IRSIM][j]
        row["kernel_status"] = a["status"]
        row["same_outcome"] = same_outcome(a["status"], status[IRSIM][j])
        _columns(row, IRSIM, block[IRSIM][j])
        _columns(row, KERNEL, a)
        row["irsim_seconds"] = round(c.runs[j].seconds, 3)
        for name in sims[1:]:
            row[f"{name}_status"] = status[name][j]
            _columns(row, name, block[name][j])
            row[f"{name}_seconds"] = round(c.baselines[name][j].seconds, 3)
        out.append(row)
    return out


def _columns(row: dict[str, Any], prefix: str, planner_row: Mapping[str, Any]) -> None:
    """``planner_row``'s columns but the scene, planner and status, prefixed (an ir-sim
    planner's ``moves`` are its ``steps``)."""
    for key, value in planner_row.items():
        if key not in ("scene", "planner", "status"):
            if key == "moves" and prefix != KERNEL:
                key = "steps"
            row[f"{prefix}_{key}"] = value


def shown_scenes(c: Comparison, k: int) -> list[int]:
    """Up to ``k`` scenes for the path figure: disagreements first, then the kernel's
    failures and a seeded sample (:func:`sample_scenes`)."""
    i_out, k_out = irsim_outcomes(c), kernel_outcomes(c)
    pairs = enumerate(zip(k_out, i_out, strict=True))
    differ = [j for j, (a, b) in pairs if not same_outcome(a, b)]
    rest = [j for j in sample_scenes(c.validation, len(c.validation.scenes)) if j not in differ]
    return (differ[: k // 2] + rest)[:k]


def irsim_rollouts(c: Comparison, indices: Sequence[int], planner: str = IRSIM) -> list[Rollout]:
    """The paths of an ir-sim planner (``irsim`` or a baseline) through the scenes
    ``indices``, as rollouts for the path figure."""
    out = []
    runs = _sim_runs(c, planner)
    for j in indices:
        run = runs[j]
        status = STATUS_NAMES[_CODE[run.outcome]]
        out.append(Rollout(run.path, np.full(len(run.path), math.nan), status, run.escapes))
    return out


def unicycle_json(kinematics: Unicycle | None) -> dict[str, Any] | None:
    """The limits, as a table entry's ``kinematics`` object; ``None`` for holonomic."""
    return None if kinematics is None else kinematics.to_json()
