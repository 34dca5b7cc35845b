"""The paper's studies as computations: sweeps (3.2, 3.3) and Pareto sets (3.4).

:func:`run_sweep_study`, :func:`run_pareto_study` and :func:`run_dwa_study` (the DWA
peer's gains) take a parsed
:class:`~vopf_study.studies.config.Study` and return plain results; they write no file
(that is :mod:`vopf_study.runs.write`) and draw nothing (:mod:`vopf_study.figures.study`);
the rollouts that the figures draw are computed here, with the rest.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vopf_runtime.dwa import DwaGains
from vopf_runtime.escape import Escape
from vopf_runtime.noise import Noise
from vopf_runtime.sensing import Sensor
from vopf_study.engine.objectives import SEC_3_2, SEC_3_4, ObjectiveSpec
from vopf_study.engine.rollout import Rollout, simulate
from vopf_study.optimize.algorithms import (
    NSGASettings,
    ParetoRun,
    run_algorithm1,
    run_per_level,
    sub_seed,
)
from vopf_study.optimize.checkpoint import Checkpoint
from vopf_study.optimize.distributed import active
from vopf_study.optimize.dwa import DwaRun, run_dwa
from vopf_study.optimize.grid import LevelScore, axis, compare_to_grid, grid_fronts
from vopf_study.optimize.problem import Setting, step_levels
from vopf_study.optimize.sweeps import lambda_grid
from vopf_study.scenes.bundled import bundled_path
from vopf_study.scenes.format import Scene, load_scenes, paper_figure1, paper_figure2
from vopf_study.studies import parallel
from vopf_study.studies.config import Case, Robot, Study, StudyError, Variant

Phase = Callable[[str], None]
Progress = Callable[[Any], None]


# --- shared ------------------------------------------------------------------


def scene_file(study: Study) -> Path | None:
    """The scene file of a study: its bundled set's, or its ``file`` (relative to the study)."""
    cfg = study.scene
    if cfg.bundled is not None:
        return bundled_path(cfg.bundled)
    if cfg.file is None:
        return None
    path = Path(cfg.file)
    return path if path.is_absolute() else Path(study.base_dir) / path


def scenes_of(
    study: Study, *, offset: float | None = None, goal: tuple[float, float] | None = None
) -> list[Scene]:
    """The study's test case(s), with optional figure 2 ``offset`` and ``goal`` overrides."""
    cfg = study.scene
    path = scene_file(study)
    if path is not None:
        scenes = load_scenes(path)
        if cfg.names:
            by_name = {s.name: s for s in scenes}
            missing = [n for n in cfg.names if n not in by_name]
            if missing:
                raise StudyError(
                    f"{study.source}: `scene.names` names {missing[0]!r}, "
                    f"which is not a scene of {path}"
                )
            scenes = [by_name[n] for n in cfg.names]
    elif cfg.builtin == "paper-figure-1":
        scenes = [paper_figure1()]
    else:
        scenes = [paper_figure2(cfg.offset if offset is None else offset)]
    if cfg.every > 1:
        scenes = [s for i, s in enumerate(scenes) if i % cfg.every < cfg.keep]
    start = cfg.start
    goal = cfg.goal if goal is None else goal
    if start is not None or goal is not None:
        scenes = [
            dataclasses.replace(s, start=start or s.start, goal=goal or s.goal) for s in scenes
        ]
    return scenes


def spec_of(study: Study, *, window: str | None = None) -> ObjectiveSpec:
    """The study's :class:`ObjectiveSpec`: its preset with the file's overrides."""
    cfg = study.objectives
    base = SEC_3_2 if cfg.preset == "sec_3_2" else SEC_3_4
    changes = {
        k: getattr(cfg, k)
        for k in ("window", "penalty", "scale", "sharp_factor", "inside_tolerance", "w1", "w2")
        if getattr(cfg, k) is not None
    }
    if window is not None:
        changes["window"] = window
    return dataclasses.replace(base, **changes)


def _noop(_: Any) -> None:
    return None


# --- sweeps (sections 3.2 and 3.3) ------------------------------------------


@dataclass(frozen=True, eq=False)
class Sweep:
    """Every candidate of one exhaustive sweep with its objectives; ``best`` the least F."""

    lam: np.ndarray
    eta: np.ndarray
    step: float
    d: np.ndarray
    alphapath: np.ndarray
    F: np.ndarray  # eq. 8; inf where the goal was not reached
    min_safe: np.ndarray
    reached: np.ndarray

    @property
    def best(self) -> int | None:
        return int(np.argmin(self.F)) if self.reached.any() else None

    def optimum(self, *, with_eta: bool) -> dict[str, Any]:
        """The optimum as JSON data: lambda_opt[, eta_opt], F_opt, min_safe, d, alphapath, at_edge.

        ``at_edge`` names the searched variables whose optimum lies on the
        boundary of the searched range (the true optimum may lie beyond it).
        """
        b = self.best
        keys = [
            "lambda_opt",
            *(["eta_opt"] if with_eta else []),
            "F_opt",
            "min_safe",
            "d",
            "alphapath",
        ]
        if b is None:
            return {**dict.fromkeys(keys), "at_edge": []}
        out: dict[str, Any] = {"lambda_opt": round(float(self.lam[b]), 10)}
        if with_eta:
            out["eta_opt"] = round(float(self.eta[b]), 10)
        out.update(
            F_opt=float(self.F[b]),
            min_safe=float(self.min_safe[b]),
            d=float(self.d[b]),
            alphapath=float(self.alphapath[b]),
        )
        # the variables whose optimum sits on the boundary of the searched range
        out["at_edge"] = [
            name
            for name, arr in (("lambda", self.lam), ("eta", self.eta))
            if arr.min() < arr.max() and arr[b] in (arr.min(), arr.max())
        ]
        return out


def sweep(setting: Setting, lam: np.ndarray, eta: np.ndarray, step: float) -> Sweep:
    """Candidates ``(lam[i], eta[i])`` at one step size, in one batch call."""
    lam = np.asarray(lam, dtype=np.float64).ravel()
    eta = np.asarray(eta, dtype=np.float64).ravel()
    s = setting.score(setting.evaluate(np.column_stack([lam, eta, np.full(lam.size, step)])))
    spec = setting.spec
    F = np.where(s.feasible, spec.w1 * s.alphapath + spec.w2 * s.d, np.inf)
    return Sweep(lam, eta, float(step), s.d, s.alphapath, F, s.min_safe, s.feasible)


FIGURE_LAMBDAS = (0.3, 0.5)  # figure 5's paths beside the optimum: values of lambda


@dataclass(frozen=True, eq=False)
class CaseResult:
    """A case's sweeps and, if it has figures, the rollouts they draw, keyed by (lam, eta)."""

    case: Case
    lambda_only: Sweep
    lambda_eta: Sweep | None
    paths: dict[tuple[float, float], Rollout] = field(default_factory=dict)

    def path(self, lam: float, eta: float) -> Rollout:
        return self.paths[(float(lam), float(eta))]


def optima(case: Case, alone: Sweep, both: Sweep | None) -> list[tuple[float, float]]:
    """(lam, eta) of the lambda-only optimum and of the lambda x eta optimum, where found."""
    out = []
    if alone.best is not None:
        out.append((float(alone.lam[alone.best]), float(case.eta)))
    if both is not None and both.best is not None:
        out.append((float(both.lam[both.best]), float(both.eta[both.best])))
    return out


def figure_paths(
    case: Case, scene: Scene, alone: Sweep, both: Sweep | None
) -> dict[tuple[float, float], Rollout]:
    """The rollouts a case's figures draw: its optima and figure 5's values of lambda."""
    if not case.figures:
        return {}
    wanted = [(lam, float(case.eta)) for lam in FIGURE_LAMBDAS] + optima(case, alone, both)
    return {
        (lam, eta): simulate(
            scene.start, scene.goal, scene.obstacles, lam, eta, case.step_size,
            robot_radius=case.robot_radius,
        )
        for lam, eta in wanted
    }  # fmt: skip


@dataclass(frozen=True, eq=False)
class VariantResult:
    variant: Variant
    lambda_only: Sweep
    lambda_eta: Sweep | None


@dataclass(frozen=True, eq=False)
class SweepStudyResult:
    study: Study
    cases: tuple[CaseResult, ...]
    variants: tuple[VariantResult, ...]
    timings: dict[str, float] = field(default_factory=dict)


def _run_case(
    study: Study, case: Case, *, scenes: list[Scene], spec: ObjectiveSpec, eta: float, margin: float
) -> tuple[Sweep, Sweep | None]:
    setting = Setting(scenes, case.robot_radius, margin, spec)
    lam = lambda_grid(study.sweep.lambda_count)
    alone = sweep(setting, lam, np.full_like(lam, eta), case.step_size)
    both = None
    if case.lambda_eta:
        L, E = np.meshgrid(lam, axis(study.sweep.eta_bounds, study.sweep.eta_count), indexing="ij")
        both = sweep(setting, L.ravel(), E.ravel(), case.step_size)
    return alone, both


def run_sweep_study(
    study: Study, *, phase: Phase = _noop, checkpoint: Checkpoint | None = None
) -> SweepStudyResult:
    """Every case's lambda sweep (and lam x eta grid), then every sensitivity variant.

    With a ``checkpoint``, each case and variant is a part of it (kept once done).
    """
    ck = checkpoint or Checkpoint(None)
    t0 = time.perf_counter()
    scenes = scenes_of(study)
    spec = spec_of(study)
    cases = []
    for case in study.cases:
        phase(f"{study.name}: case {case.label}")
        alone, both = ck.part(
            f"case {case.label}",
            lambda case=case: _run_case(
                study, case, scenes=scenes, spec=spec, eta=case.eta, margin=case.safety_margin
            ),
        )
        cases.append(CaseResult(case, alone, both, figure_paths(case, scenes[0], alone, both)))
    t1 = time.perf_counter()
    by_label = {c.label: c for c in study.cases}
    variants = []
    for v in study.sensitivity:
        phase(f"{study.name}: sensitivity {v.label}")
        case = by_label[v.case]
        alone, both = ck.part(
            f"sensitivity {v.label}",
            lambda case=case, v=v: _run_case(
                study,
                case,
                scenes=scenes_of(study, offset=v.offset, goal=v.goal),
                spec=spec_of(study, window=v.window),
                eta=case.eta if v.eta is None else v.eta,
                margin=case.safety_margin if v.safety_margin is None else v.safety_margin,
            ),
        )
        variants.append(VariantResult(v, alone, both))
    t2 = time.perf_counter()
    return SweepStudyResult(
        study, tuple(cases), tuple(variants), {"cases": t1 - t0, "sensitivity": t2 - t1}
    )


# --- Pareto sets (section 3.4) -----------------------------------------------


@dataclass(frozen=True, eq=False)
class RobotResult:
    robot: Robot
    step_sizes: np.ndarray
    algorithm1: ParetoRun
    per_level: ParetoRun | None
    grid: ParetoRun | None
    algorithm1_scores: list[LevelScore] | None
    per_level_scores: list[LevelScore] | None
    seed: int


@dataclass(frozen=True, eq=False)
class Figure8Data:
    robot: Robot
    step: float
    sweep: Sweep  # lam x eta on the paper's coarse grid
    eta_values: tuple[float, ...]


@dataclass(frozen=True, eq=False)
class ParetoStudyResult:
    study: Study
    robots: tuple[RobotResult, ...]
    figure_8: Figure8Data | None
    timings: dict[str, float] = field(default_factory=dict)


def held_out(study: Study) -> list[Scene]:
    """The scenes a train split leaves out (``scene.every`` > ``scene.keep``), for validation."""
    cfg = study.scene
    path = scene_file(study)
    if path is None or cfg.every == 1:
        return []
    return [s for i, s in enumerate(load_scenes(path)) if i % cfg.every >= cfg.keep]


def sensor_of(study: Study) -> Sensor | None:
    r = study.rollout
    if r.sensor == "full":
        return None
    if r.sensor == "disc":
        return Sensor.disc(r.sensing_range or 2.0)
    return Sensor.lidar(
        beams=r.lidar_beams,
        resolution=math.radians(r.lidar_resolution_deg),
        range=r.sensing_range or 12.0,
    )


def escape_of(study: Study) -> Escape | None:
    """The escape of a Pareto study's rollouts: the defaults but the `[rollout]` gap."""
    return Escape(gap=study.rollout.escape_gap) if study.rollout.escape else None


def setting_of(study: Study, scenes: list[Scene], robot: Robot, spec: ObjectiveSpec) -> Setting:
    """The rollout setting of one robot of a Pareto study (its `[rollout]` options)."""
    r = study.rollout
    return Setting(
        scenes, robot.robot_radius, robot.safety_margin, spec, max_steps=r.max_steps,
        sensor=sensor_of(study), escape=escape_of(study), index=r.index,
        keep=robot.keep, success_margin=robot.margin,
        failure_tolerance=r.failure_tolerance, max_travel=r.max_travel, racing=r.race,
        noise=Noise(r.range_noise, r.dropout, r.pose_noise, r.noise_seed) if r.noisy else None,
        kinematics=r.kinematics, memory=r.memory,
    )  # fmt: skip


def nsga_settings(study: Study) -> NSGASettings:
    n = study.nsga
    return NSGASettings(
        pop_size=n.pop_size,
        n_gen=n.n_gen,
        crossover_prob=n.crossover_prob,
        crossover_eta=n.crossover_eta,
        mutation_eta=n.mutation_eta,
        crowding=n.crowding,
    )  # type: ignore[arg-type]


def _one_robot(
    study: Study,
    scenes: list[Scene],
    i: int,
    seed: int,
    ck: Checkpoint,
    phase: Phase,
    progress: Callable[[str], Progress] | None,
) -> RobotResult:
    """Robot ``i`` of a Pareto study: Algorithm 1, and the per-level runs and the grid
    where asked for, each a part of ``ck``."""
    robot = study.robots[i]
    spec = spec_of(study)
    settings = nsga_settings(study)
    bounds = {"lambda_bounds": study.pareto.lambda_bounds, "eta_bounds": study.pareto.eta_bounds}
    setting = setting_of(study, scenes, robot, spec)
    steps = step_levels(robot.robot_radius, study.pareto.step_levels)
    rseed = sub_seed(seed, i)
    key = robot_key(study, i)

    def prog(name: str, label: str = robot.label) -> Progress | None:
        return progress(f"{study.name} {label} {name}") if progress else None

    phase(f"{study.name}: {robot.label}: algorithm 1")
    a1 = ck.part(
        f"{key}/algorithm-1",
        lambda: run_algorithm1(
            setting, steps, settings, rseed, progress=prog("algorithm-1"),
            checkpoint=ck, key=f"{key}/algorithm-1", **bounds,
        ),
    )  # fmt: skip
    pl = None
    if robot.per_level:
        phase(f"{study.name}: {robot.label}: per-level NSGA-II")
        pl = ck.part(
            f"{key}/per-level",
            lambda: run_per_level(
                setting, steps, settings, rseed, progress=prog("per-level"),
                checkpoint=ck, key=f"{key}/per-level", **bounds,
            ),
        )  # fmt: skip
    grid = a1_scores = pl_scores = None
    if robot.grid:
        phase(f"{study.name}: {robot.label}: reference grid")
        grid = ck.part(
            f"{key}/grid",
            lambda: grid_fronts(
                setting,
                steps,
                axis(study.pareto.lambda_bounds, study.grid.lambda_count),
                axis(study.pareto.eta_bounds, study.grid.eta_count),
            ),
        )
        a1_scores = compare_to_grid(a1, grid)
        pl_scores = compare_to_grid(pl, grid) if pl is not None else None
    return RobotResult(robot, steps, a1, pl, grid, a1_scores, pl_scores, rseed)


def _robot_in_worker(study: Study, i: int, seed: int, ck: Checkpoint) -> RobotResult:
    """Robot ``i`` of ``study`` in a worker process (:mod:`vopf_study.studies.parallel`)."""
    return _one_robot(study, scenes_of(study), i, seed, ck, _noop, None)


def robot_key(study: Study, i: int) -> str:
    """The checkpoint part of robot ``i`` of a Pareto study."""
    return f"robot {i} {study.robots[i].label}"


def run_pareto_study(
    study: Study,
    seed: int,
    *,
    phase: Phase = _noop,
    progress: Callable[[str], Progress] | None = None,
    checkpoint: Checkpoint | None = None,
    workers: int = 1,
) -> ParetoStudyResult:
    """Algorithm 1 for every robot; the per-level runs and the grid where asked for.

    With a ``checkpoint``, each robot (and inside it each run) is a part of it,
    and the NSGA-II runs save after every generation: a resumed study carries on
    where it stopped and computes what the uninterrupted one would have.

    ``workers`` > 1 computes the robots still to do in that many processes at once
    (:mod:`vopf_study.studies.parallel`): the same results, bit for bit, since each
    robot's run depends only on the study and its own seed. Each process keeps its
    own checkpoint beside the study's.
    """
    ck = checkpoint or Checkpoint(None)
    scenes = scenes_of(study)
    timings: dict[str, float] = {}
    robots = []
    todo = [i for i in range(len(study.robots)) if robot_key(study, i) not in ck.parts]
    done: dict[int, RobotResult] = {}
    if workers > 1 and len(todo) > 1 and active() is None:
        phase(
            f"{study.name}: robots {', '.join(study.robots[i].label for i in todo)} "
            f"in {min(workers, len(todo))} processes"
        )
        done = parallel.robots(study, todo, seed, ck, workers, _robot_in_worker, robot_key)
    for i in range(len(study.robots)):

        def compute(i: int = i) -> RobotResult:
            if i in done:
                return done[i]
            return _one_robot(study, scenes, i, seed, ck, phase, progress)

        rr = ck.part(robot_key(study, i), compute)
        label = rr.robot.label
        timings[f"{label}/algorithm-1"] = rr.algorithm1.seconds
        if rr.per_level is not None:
            timings[f"{label}/per-level"] = rr.per_level.seconds
        if rr.grid is not None:
            timings[f"{label}/grid"] = rr.grid.seconds
        robots.append(rr)
    if done:
        parallel.tidy(ck, done)
    fig8 = None
    if study.figure_8 is not None:
        f8 = study.figure_8
        robot = next(r for r in study.robots if r.label == f8.robot)
        setting = setting_of(study, scenes, robot, spec_of(study))
        L, E = np.meshgrid(np.array(f8.lambda_values), np.array(f8.eta_values), indexing="ij")
        step = round(f8.step_factor * robot.robot_radius, 12)
        fig8 = Figure8Data(robot, step, sweep(setting, L.ravel(), E.ravel(), step), f8.eta_values)
    return ParetoStudyResult(study, tuple(robots), fig8, timings)


# --- the DWA peer (docs/peers.md) ---------------------------------------------


@dataclass(frozen=True, eq=False)
class DwaRobotResult:
    robot: Robot
    run: DwaRun
    seed: int


@dataclass(frozen=True, eq=False)
class DwaStudyResult:
    study: Study
    robots: tuple[DwaRobotResult, ...]
    timings: dict[str, float] = field(default_factory=dict)


def run_dwa_study(
    study: Study,
    seed: int,
    *,
    phase: Phase = _noop,
    progress: Callable[[str], Progress] | None = None,
    checkpoint: Checkpoint | None = None,
) -> DwaStudyResult:
    """NSGA-II over the DWA's gains for every robot (:func:`vopf_study.optimize.dwa.run_dwa`),
    with each robot's rollout setting of a pareto study (:func:`setting_of`); the escape
    does not apply (the DWA has none)."""
    ck = checkpoint or Checkpoint(None)
    scenes = scenes_of(study)
    spec = spec_of(study)
    settings = nsga_settings(study)
    cfg = study.dwa
    samples = DwaGains(v_samples=cfg.v_samples, w_samples=cfg.w_samples)
    policy = study.table.policy or "min-F"
    robots = []
    timings: dict[str, float] = {}
    for i, robot in enumerate(study.robots):

        def one_robot(i: int = i, robot: Robot = robot) -> DwaRobotResult:
            setting = setting_of(study, scenes, robot, spec)
            kin = setting.kinematics
            if robot.max_speed is not None and kin is not None:  # this robot's own top speed
                kin = dataclasses.replace(kin, v_max=robot.max_speed)
            setting = dataclasses.replace(setting, escape=None, dwa=samples, kinematics=kin)
            rseed = sub_seed(seed, i)
            key = f"robot {i} {robot.label}/dwa"
            phase(f"{study.name}: {robot.label}: NSGA-II over the DWA's gains")
            prog = progress(f"{study.name} {robot.label} dwa") if progress else None
            run = run_dwa(setting, settings, rseed, bounds=cfg.bounds, policy=policy,
                          progress=prog, checkpoint=ck, key=key)  # fmt: skip
            return DwaRobotResult(robot, run, rseed)

        rr = ck.part(f"robot {i} {robot.label}", one_robot)
        timings[f"{robot.label}/dwa"] = rr.run.seconds
        robots.append(rr)
    return DwaStudyResult(study, tuple(robots), timings)
