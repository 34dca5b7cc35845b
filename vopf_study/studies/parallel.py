"""A Pareto study's robots computed in worker processes at once (``vopf run --workers``).

Each robot's runs (Algorithm 1, the per-level runs, the grid) depend only on the study
and the robot's own seed, ``sub_seed(seed, i)``, so computing them in separate
processes gives the results of the serial loop bit for bit. pymoo's generations are
mostly Python, and batches of fewer than ``SERIAL_BELOW`` rollouts run on one numba
thread: a single run keeps one core busy, and two robots fill two (on this project's
2-core machine `vopf reproduce` took 1.1-2.1x less wall time, docs/performance.md).

Workers are started with ``spawn`` (a fresh interpreter each: numba's thread pool
does not survive ``fork``), load the compiled kernels from numba's cache, and get
``cores // workers`` numba threads each. Each keeps its own checkpoint in
``checkpoint/robot-<i>/`` of the run directory, seeded with what the study's own
checkpoint holds of that robot, so ``vopf run --resume`` carries on either way; once
the robots are back, the study's checkpoint takes them as finished parts and the
workers' folders are removed. Ctrl-C or SIGTERM stops the workers after their next
checkpoint, as it stops a serial run.
"""

from __future__ import annotations

import multiprocessing
import os
import shutil
import signal
from collections.abc import Callable
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vopf_study.optimize.checkpoint import Checkpoint

if TYPE_CHECKING:
    from vopf_study.studies.config import Study

# what a worker computes: a robot's result (compute.RobotResult, not imported here: the
# study computations import this module)
RobotResult = Any
Work = Callable[["Study", int, int, Checkpoint], RobotResult]


def cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


def _folder(ck: Checkpoint, i: int) -> Path | None:
    return None if ck.directory is None else ck.directory / f"robot-{i}"


def _worker_checkpoint(ck: Checkpoint, key: str, i: int) -> dict[str, Any]:
    """What a worker needs to open its checkpoint: its folder, the study's identity, and
    the study checkpoint's parts and running algorithm of robot ``key``."""
    current = ck.current
    if current is not None and not current[0].startswith(key + "/"):
        current = None
    return {
        "folder": _folder(ck, i),
        "identity": ck.identity,
        "every": ck.every,
        "parts": {k: v for k, v in ck.parts.items() if k.startswith(key + "/")},
        "current": current,
    }


def _orphan_guard(parent: int) -> None:
    """In a worker: SIGTERM when the study's process dies, however it dies (Linux's
    ``PR_SET_PDEATHSIG``; elsewhere nothing): a killed run leaves no worker behind, and
    the signal stops the worker after its next checkpoint."""
    try:
        import ctypes  # in the worker only

        ctypes.CDLL(None, use_errno=True).prctl(1, int(signal.SIGTERM))  # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass
    if os.getppid() != parent:  # the study's process died before the guard was set
        os.kill(os.getpid(), signal.SIGTERM)


def _robot(
    work: Work, study: Study, i: int, seed: int, spec: dict[str, Any], threads: int
) -> RobotResult:
    """In a worker: ``work(study, i, seed, checkpoint)``, with the robot's own checkpoint."""
    import numba  # in the worker only

    numba.set_num_threads(max(1, min(threads, numba.config.NUMBA_NUM_THREADS)))
    folder = spec["folder"]
    if folder is None:
        ck = Checkpoint(None)
    else:
        ck = Checkpoint.open(folder, spec["identity"], every=spec["every"])
        if not ck.parts and ck.current is None:  # a fresh worker: what the study had of it
            ck.parts = dict(spec["parts"])
            ck.current = spec["current"]
    try:
        with ck.interruptible():
            return work(study, i, seed, ck)
    except KeyboardInterrupt:
        # stopped by a signal, its checkpoint saved: end the process itself, for a worker
        # left waiting for its next task could outlive a killed study's process
        os._exit(130)


def robots(
    study: Study,
    todo: list[int],
    seed: int,
    ck: Checkpoint,
    workers: int,
    work: Work,
    key: Callable[[Study, int], str],
) -> dict[int, RobotResult]:
    """Robots ``todo`` of ``study`` (indices), computed in ``workers`` processes at most:
    ``work(study, i, seed, checkpoint)`` (a module-level function, sent by reference),
    robot ``i``'s part of the study's checkpoint named ``key(study, i)``."""
    n = min(workers, len(todo))
    threads = max(1, cores() // n)
    for i in todo:
        folder = _folder(ck, i)
        if folder is not None:
            folder.mkdir(parents=True, exist_ok=True)
    context = multiprocessing.get_context("spawn")
    pool = ProcessPoolExecutor(
        max_workers=n, mp_context=context, initializer=_orphan_guard, initargs=(os.getpid(),)
    )
    try:
        futures: dict[int, Future[RobotResult]] = {
            i: pool.submit(
                _robot, work, study, i, seed, _worker_checkpoint(ck, key(study, i), i), threads
            )
            for i in todo
        }
        try:
            out = {i: f.result() for i, f in futures.items()}
        except BrokenProcessPool:
            # a worker ended without its result: a signal to it alone (a whole Ctrl-C or
            # SIGTERM reaches this process too), or a crash; the checkpoints stand
            raise KeyboardInterrupt("a worker process stopped") from None
    except BaseException:
        # stop the workers as a signal would (each after its next checkpoint), not wait
        # for them to finish: the executor keeps its processes in a private mapping
        for process in list(getattr(pool, "_processes", {}).values()):
            if process.is_alive():
                process.terminate()
        pool.shutdown(wait=True, cancel_futures=True)
        raise
    pool.shutdown(wait=True)
    return out


def tidy(ck: Checkpoint, done: dict[int, Any]) -> None:
    """The workers' checkpoint folders, once the study's checkpoint holds their robots."""
    for i in done:
        folder = _folder(ck, i)
        if folder is not None:
            shutil.rmtree(folder, ignore_errors=True)
