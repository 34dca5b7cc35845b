"""Scenes in the ir-sim simulator, in parallel over processes (extra ``irsim``).

Each scene is one ir-sim world built in memory
(:func:`vopf_runtime.integrations.irsim.scene_world`) and driven by the ``vopf``
behaviour to the goal, a collision, a stall or the step limit
(:func:`vopf_runtime.integrations.irsim.run_scene`). :func:`run_scenes` spreads
the scenes over worker processes (``concurrent.futures`` with the
``forkserver`` start method where the platform has it, else ``spawn``: never a
fork of a parent that may hold threads); each worker imports ir-sim once.

This module imports neither numba nor ir-sim at import time, so a worker loads
only what a scene needs. :mod:`vopf_study.validation.irsim` compares the runs
with the kernel's.
"""

from __future__ import annotations

import importlib
import multiprocessing
import os
import time
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_EXCEPTION, Future, ProcessPoolExecutor, wait
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from vopf_runtime.kinematics import Unicycle
from vopf_runtime.noise import scene_seed

__all__ = ["IrsimSettings", "SceneRun", "run_planners", "run_scene", "run_scenes"]


@dataclass(frozen=True)
class IrsimSettings:
    """How every scene is simulated (picklable: it goes to the workers).

    ``unicycle``: the robot's limits (ir-sim's ``diff``), or ``None`` for an
    omnidirectional robot of top speed ``speed`` [m/s]; ``control_period`` [s] the
    step time; ``range_noise`` [m] ir-sim's lidar range noise; ``seed`` the batch's
    seed (scene ``j`` seeds ir-sim with :func:`vopf_runtime.noise.scene_seed`);
    ``behavior`` the ``vopf`` behaviour's options (table, params, escape, ...);
    ``fast`` the faster paths through ir-sim of
    :func:`vopf_runtime.integrations.irsim.run_scene` (``False``: ir-sim's own code);
    ``behavior_name`` the ir-sim behaviour that drives the robot (``vopf``, or a baseline
    of :mod:`vopf_study.validation.irsim_baselines`, ``behavior`` then its options) and
    ``behavior_module`` a module the worker imports first (one that registers it).
    """

    robot_diameter: float
    unicycle: Unicycle | None = None
    speed: float = 0.5
    control_period: float = 0.1
    range_noise: float = 0.0
    seed: int = 0
    max_steps: int = 1000
    behavior: Mapping[str, Any] = field(default_factory=dict)
    fast: bool = True  # ir-sim's faster paths (vopf_runtime.integrations._irsim_fast)
    behavior_name: str = "vopf"
    behavior_module: str | None = None


@dataclass(frozen=True)
class SceneRun:
    """One scene's ir-sim run: the fields of
    :class:`vopf_runtime.integrations.irsim.RunResult`, the scene's index and name,
    and the wall time [s] it took."""

    index: int
    name: str
    outcome: str
    steps: int
    time: float
    min_clearance: float
    path_length: float
    escapes: int
    turn: float
    path: np.ndarray
    seconds: float


def _init_worker() -> None:
    # ir-sim (with matplotlib and shapely) loads once per worker, headless
    import matplotlib

    matplotlib.use("Agg")
    from vopf_runtime.integrations import irsim  # noqa: F401  (registers the behaviour)


def run_scene(
    index: int,
    name: str,
    start: Sequence[float],
    goal: Sequence[float],
    obstacles: Sequence[Sequence[float]],
    settings: IrsimSettings,
) -> SceneRun:
    """Scene ``index`` (named ``name``) in ir-sim with ``settings``; raises ``ValueError``
    naming the scene for a world ir-sim cannot build or a bad behaviour option."""
    # ir-sim loads here, in the worker, not when the module is imported
    from vopf_runtime.integrations import irsim

    if settings.behavior_module is not None:
        importlib.import_module(settings.behavior_module)  # registers its behaviour
    t0 = time.perf_counter()
    try:
        r = irsim.run_scene(
            start, goal, obstacles, robot_diameter=settings.robot_diameter,
            unicycle=settings.unicycle, speed=settings.speed,
            control_period=settings.control_period, range_noise=settings.range_noise,
            seed=scene_seed(settings.seed, index), max_steps=settings.max_steps,
            behavior=settings.behavior, name=name, fast=settings.fast,
            behavior_name=settings.behavior_name,
        )  # fmt: skip
    except ValueError as exc:
        raise ValueError(f"ir-sim, scene {name}: {exc}") from None
    return SceneRun(
        index, name, r.outcome, r.steps, r.time, r.min_clearance, r.path_length, r.escapes,
        r.turn, np.asarray(r.path, dtype=float), time.perf_counter() - t0,
    )  # fmt: skip


def _context() -> Any:
    methods = multiprocessing.get_all_start_methods()
    return multiprocessing.get_context("forkserver" if "forkserver" in methods else "spawn")


def run_scenes(
    scenes: Sequence[Any],
    settings: IrsimSettings,
    *,
    workers: int | None = None,
    done: Callable[[SceneRun], None] | None = None,
) -> list[SceneRun]:
    """Every scene (``start``, ``goal``, ``obstacles``, ``name``) in ir-sim, in scene order
    (:func:`run_planners` with one planner)."""
    return run_planners(scenes, [settings], workers=workers, done=done)[0]


def _task(k: int, *args: Any) -> tuple[int, SceneRun]:
    return k, run_scene(*args)


def run_planners(
    scenes: Sequence[Any],
    planners: Sequence[IrsimSettings],
    *,
    workers: int | None = None,
    done: Callable[[SceneRun], None] | None = None,
) -> list[list[SceneRun]]:
    """Every scene with each of ``planners`` (settings, one per planner): per planner, its
    runs in scene order. Each (planner, scene) pair is one task of one pool.

    ``workers`` processes (default ``os.cpu_count()``; 1 runs in this process, no
    pool); ``done`` is called with each run as it finishes (a progress bar). The
    first scene that fails stops the batch: its ``ValueError`` is raised, the
    tasks not yet started are cancelled.
    """
    tasks = [
        (k, j, s.name, tuple(s.start), tuple(s.goal), [tuple(o) for o in s.obstacles], settings)
        for k, settings in enumerate(planners)
        for j, s in enumerate(scenes)
    ]
    n_workers = max(1, min(workers or os.cpu_count() or 1, len(tasks)))
    out: list[list[SceneRun | None]] = [[None] * len(scenes) for _ in planners]

    def keep(k: int, run: SceneRun) -> None:
        out[k][run.index] = run
        if done is not None:
            done(run)

    if n_workers == 1:
        _init_worker()
        for task in tasks:
            keep(*_task(*task))
    else:
        with ProcessPoolExecutor(
            n_workers, mp_context=_context(), initializer=_init_worker
        ) as pool:
            pending: set[Future[tuple[int, SceneRun]]] = {
                pool.submit(_task, *task) for task in tasks
            }
            try:
                while pending:
                    finished, pending = wait(pending, return_when=FIRST_EXCEPTION)
                    for f in finished:
                        keep(*f.result())  # a failed scene raises here
            except BaseException:
                for f in pending:
                    f.cancel()
                raise
    return [[r for r in runs if r is not None] for runs in out]
