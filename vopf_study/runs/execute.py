"""Running a study into a run directory: parse, compute, write, in that order.

:func:`run_study` sets up the directory (:mod:`vopf_study.runs.directory`),
computes the study in memory (:mod:`vopf_study.studies.compute`, with a
checkpoint after generations and finished parts), then writes every output
(:mod:`vopf_study.runs.write`) and marks the run complete. :func:`resume_study`
carries on an interrupted run from its checkpoint. The layout is in
:mod:`vopf_study.runs.directory` and docs/studies.md.
"""

from __future__ import annotations

import dataclasses
import json
import os
import shutil
import sys
import time
import tomllib
from pathlib import Path
from typing import Any

import numpy
import pymoo

from vopf_runtime import __version__
from vopf_runtime._atomic import atomic_write_text
from vopf_study.optimize.checkpoint import Checkpoint
from vopf_study.runs.directory import (
    COMPLETE,
    MARKER,
    RunDirError,
    RunInfo,
    environment,
    lock_run,
    now,
    prepare_dir,
    read_run,
    tidy,
    write_json,
)
from vopf_study.runs.progress import Progress
from vopf_study.runs.write import StudyResult, write_figures, write_results
from vopf_study.studies.compute import (
    run_dwa_study,
    run_pareto_study,
    run_sweep_study,
    scenes_of,
)
from vopf_study.studies.config import Study, parse_study

CHECKPOINT_EVERY = 10.0  # [s] default least time between generation checkpoints


def run_study(
    study: Study,
    out: str | os.PathLike[str],
    *,
    seed: int | None = None,
    force: bool = False,
    study_text: str | None = None,
    progress: Progress | None = None,
    command: list[str] | None = None,
    checkpoint: bool = True,
    checkpoint_every: float = CHECKPOINT_EVERY,
    workers: int = 1,
) -> RunInfo:
    """Run ``study`` into the run directory ``out`` (see the module docstring).

    The directory is set up first (marker, study file, configuration, ``run.json``
    with ``"completed": false``); then the study runs, saving a checkpoint after
    every generation in ``out/checkpoint/`` unless ``checkpoint`` is False, so
    that :func:`resume_study` can carry on after a kill or Ctrl-C: after the
    first generation that ends ``checkpoint_every`` seconds or more after the
    last checkpoint (0: after every generation), and after every finished part.
    ``workers`` > 1 computes a Pareto study's robots in that many processes at once
    (:mod:`vopf_study.studies.parallel`; the same results).
    """
    progress = progress or Progress()
    seed = study.study.seed if seed is None else int(seed)
    if seed < 0:
        raise ValueError(f"run: `seed` must be an integer >= 0; got {seed}")
    scenes_of(study)  # a bad scene file is refused before the run directory is made
    path = prepare_dir(out, force=force)
    started = now()
    atomic_write_text(path / "study.toml", study_text if study_text is not None else "")
    write_json(path / "config.json", {"sha256": study.sha256(), "config": study.to_json()})
    (path / "csv").mkdir()
    (path / "figures").mkdir()
    run = {
        "study": study.name,
        "study_file": study.source,
        "study_dir": str(Path(study.base_dir).resolve()),
        "config_sha256": study.sha256(),
        "seed": seed,
        "completed": False,
        "checkpointed": bool(checkpoint),
        **environment(),
        "command": command if command is not None else list(sys.argv),
        "started": started,
        "resumed": [],
    }
    write_json(path / "run.json", run)  # last: from here on the directory can be resumed
    return _execute(
        study, path, seed, run, progress, checkpoint=checkpoint, every=checkpoint_every,
        workers=workers,
    )  # fmt: skip


def resume_study(
    out: str | os.PathLike[str],
    *,
    progress: Progress | None = None,
    command: list[str] | None = None,
    checkpoint_every: float = CHECKPOINT_EVERY,
    workers: int = 1,
) -> RunInfo:
    """Carry on the interrupted run in ``out``: its study file and seed, from its checkpoint.

    A run that is already complete is left as it is: its record is returned, with
    ``already_complete`` set.
    """
    path, run = read_run(out)
    progress = progress or Progress()
    where = path / "study.toml"
    try:
        data = tomllib.loads(where.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise RunDirError(f"{where}: unreadable study file ({exc})") from None
    study = parse_study(data, where=str(where), base_dir=str(run.get("study_dir") or path))
    if study.sha256() != run["config_sha256"]:
        raise RunDirError(
            f"{where}: its configuration hash {study.sha256()[:12]}... does not match "
            f"run.json's config_sha256 {str(run['config_sha256'])[:12]}...; refusing to resume"
        )
    study = dataclasses.replace(study, source=str(run.get("study_file") or where))
    if run["completed"]:
        return _complete_info(path, study, run)
    run = {**run, "resumed": [*run.get("resumed", []), now()]}
    run["resume_command"] = command if command is not None else list(sys.argv)
    return _execute(
        study, path, int(run["seed"]), run, progress,
        checkpoint=bool(run.get("checkpointed", True)), every=checkpoint_every, workers=workers,
    )  # fmt: skip


def _complete_info(path: Path, study: Study, run: dict[str, Any]) -> RunInfo:
    """The record of the complete run in ``path`` (nothing is computed or written)."""
    try:
        results = json.loads((path / "results.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunDirError(f"{path / 'results.json'}: unreadable ({exc})") from None
    figures = tuple(sorted((path / "figures").glob("*.png")))
    timings = {k: float(v) for k, v in (run.get("timings") or {}).items()}
    return RunInfo(path, study, int(run["seed"]), results, figures, timings, already_complete=True)


def _execute(
    study: Study,
    path: Path,
    seed: int,
    run: dict[str, Any],
    progress: Progress,
    *,
    checkpoint: bool,
    every: float = CHECKPOINT_EVERY,
    workers: int = 1,
) -> RunInfo:
    """Compute the study in the prepared directory ``path``, write its files, mark it complete."""
    t0 = time.perf_counter()
    ckdir = path / "checkpoint"
    lock = lock_run(path, ckdir) if checkpoint else None
    tidy(path)  # a resumed run: what a kill left half-written (never a target file)
    try:
        return _compute_and_write(study, path, seed, run, progress, checkpoint, every, t0, workers)
    except OSError as exc:  # a full disk: say so, and how to carry on once there is room
        progress.done()
        if not checkpoint:
            raise
        raise type(exc)(
            exc.errno,
            f"{exc.strerror or exc}; once that is fixed, resume with `vopf run --resume {path}`",
            exc.filename,
        ) from None
    except KeyboardInterrupt:
        progress.done()
        if not checkpoint:
            raise
        raise KeyboardInterrupt(
            f"checkpoint saved in {ckdir}; resume with `vopf run --resume {path}`"
        ) from None
    finally:
        if lock is not None:
            os.close(lock)


def _compute_and_write(
    study: Study,
    path: Path,
    seed: int,
    run: dict[str, Any],
    progress: Progress,
    checkpoint: bool,
    every: float,
    t0: float,
    workers: int = 1,
) -> RunInfo:
    timings: dict[str, float] = {}
    # a checkpoint is resumed only by the same study, seed and libraries (pickles of
    # pymoo's objects need not carry over between versions, nor give the same stream)
    identity = {"config_sha256": study.sha256(), "seed": seed, "package_version": __version__,
                "pymoo": pymoo.__version__, "numpy": numpy.__version__}  # fmt: skip
    ckdir = path / "checkpoint"  # its lock is held by _execute
    ck = Checkpoint.open(ckdir, identity, every=every) if checkpoint else Checkpoint(None)
    if ck.restored:
        progress.phase(f"{study.name}: resuming at {ck.restored}")
    with ck.interruptible():
        t = time.perf_counter()
        result: StudyResult
        if study.kind == "sweep":
            result = run_sweep_study(study, phase=progress.phase, checkpoint=ck)
        elif study.kind == "dwa":
            result = run_dwa_study(
                study, seed, phase=progress.phase, progress=progress.generations, checkpoint=ck
            )
            progress.done()
        else:
            result = run_pareto_study(
                study, seed, phase=progress.phase, progress=progress.generations, checkpoint=ck,
                workers=workers,
            )  # fmt: skip
            progress.done()
        timings.update({f"compute/{k}": v for k, v in result.timings.items()})
    timings["compute"] = time.perf_counter() - t

    t = time.perf_counter()
    results = write_results(path, study, seed, result, started=run["started"])
    timings["write"] = time.perf_counter() - t

    t = time.perf_counter()
    progress.phase(f"{study.name}: figures")
    scene = scenes_of(study)[0]
    figures = write_figures(path / "figures", study, result, scene)

    timings["figures"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0

    finished = now()
    run = {
        **run,
        "completed": True,
        "finished": finished,
        "timings": {k: round(v, 4) for k, v in timings.items()},
    }
    if run["resumed"]:
        run["timings_note"] = "timings of the last session only (the run was resumed)"
    write_json(path / "run.json", run)
    files = sorted(
        str(p.relative_to(path))
        for p in path.rglob("*")
        if p.is_file() and p.name != MARKER and "checkpoint" not in p.relative_to(path).parts
    )
    write_json(path / COMPLETE, {"finished": finished, "files": files})
    shutil.rmtree(ckdir, ignore_errors=True)  # the run is complete: nothing left to resume
    return RunInfo(path, study, seed, results, tuple(figures), timings)
