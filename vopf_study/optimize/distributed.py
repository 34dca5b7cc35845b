"""Scale-out on Dask: a study's rollouts, in chunks, on a cluster.

``vopf run STUDY.toml --dask tcp://HOST:PORT`` (a running ``dask scheduler``)
or ``--dask local:N`` (a :class:`distributed.LocalCluster` of N worker
processes on this machine) evaluates every population of the study on the
cluster: each :meth:`vopf_study.optimize.problem.Setting.evaluate` call is split into
one chunk per worker, of at most :data:`CHUNK_ROLLOUTS` rollouts; each chunk is
one :func:`vopf_study.evaluate_batch` call on a worker, and the chunks are put
back in order. On multi-scene studies (BARN: 140 worlds, hundreds of moves per
rollout) a task is seconds of work, far above Dask's few milliseconds per task;
on the paper's single test case a population is milliseconds of work, and the
in-process run is faster. The numbers are those of the in-process run with
the same seed: every rollout is a pure function of its candidate and scene,
whatever worker or thread computes it. The setting (scenes, spatial index) is
sent to every worker once. Workers compile or load numba's cache before the
first task (:func:`warm`).

The in-process default needs none of this; ``distributed`` is imported only
when a cluster is asked for (the extra ``vopf[dask]``).
"""

from __future__ import annotations

import contextlib
import contextvars
from collections.abc import Iterator
from dataclasses import fields
from typing import Any

import numpy as np

from vopf_study.engine.rollout import BatchResult, evaluate_batch, simulate
from vopf_study.scenes.format import paper_figure2

CHUNK_ROLLOUTS = 16384  # most rollouts per task: seconds of work on BARN-like scenes

_ACTIVE: contextvars.ContextVar[DaskEvaluator | None] = contextvars.ContextVar(
    "vopf_dask_evaluator", default=None
)


def active() -> DaskEvaluator | None:
    """The evaluator of the enclosing :func:`using` block, or None (in-process)."""
    return _ACTIVE.get()


@contextlib.contextmanager
def connect(spec: str) -> Iterator[Any]:
    """A :class:`distributed.Client` for ``local:N`` or a ``tcp://`` scheduler address."""
    try:  # Dask (the optional extra `dask`) loads only for `vopf run --dask`
        from distributed import Client, LocalCluster
    except ImportError:
        raise ValueError(
            "--dask: the package `distributed` is not installed; install vopf[dask]"
        ) from None
    if spec.startswith("local:"):
        text = spec.split(":", 1)[1]
        if not text.isdigit() or int(text) < 1:
            raise ValueError(f"--dask: expected local:N with N >= 1 workers; got {spec!r}")
        with LocalCluster(
            n_workers=int(text), threads_per_worker=1, processes=True,
            host="127.0.0.1", dashboard_address=None,
        ) as cluster, Client(cluster) as client:  # fmt: skip
            warm(client)
            yield client
        return
    if not spec.startswith("tcp://"):
        raise ValueError(f"--dask: expected local:N or a tcp:// scheduler address; got {spec!r}")
    try:
        client = Client(spec, timeout=30)
    except OSError as exc:
        raise ValueError(f"--dask: cannot reach the scheduler at {spec}: {exc}") from None
    with client:
        warm(client)
        yield client


@contextlib.contextmanager
def using(client: Any, chunk_rollouts: int = CHUNK_ROLLOUTS) -> Iterator[DaskEvaluator]:
    """Within the block, every study evaluation runs on ``client``'s cluster."""
    evaluator = DaskEvaluator(client, chunk_rollouts)
    token = _ACTIVE.set(evaluator)
    try:
        yield evaluator
    finally:
        _ACTIVE.reset(token)


class DaskEvaluator:
    """Evaluates the candidates of a :class:`~vopf_study.optimize.problem.Setting` on a cluster."""

    def __init__(self, client: Any, chunk_rollouts: int = CHUNK_ROLLOUTS) -> None:
        self.client = client
        self.chunk_rollouts = max(1, int(chunk_rollouts))
        self.workers = max(1, len(client.nthreads()))
        self._sent: dict[int, tuple[Any, Any]] = {}  # id(setting) -> (setting, its future)
        self.tasks = 0

    def evaluate(self, setting: Any, params: np.ndarray, scenes: Any = None) -> BatchResult:
        """``setting.evaluate_here(params, scenes)``, in chunks of candidates on the workers."""
        params = np.atleast_2d(np.asarray(params, dtype=np.float64))
        n_scenes = setting.packed.n_scenes if scenes is None else len(scenes)
        if scenes is not None:
            scenes = [int(j) for j in scenes]
        key = id(setting)
        if key not in self._sent:
            self._sent[key] = (setting, self.client.scatter(setting, broadcast=True))
        remote = self._sent[key][1]
        # at most chunk_rollouts per task, and at least one task per worker
        per = min(
            self.chunk_rollouts // max(1, n_scenes),
            -(-params.shape[0] // self.workers),
        )
        per = max(1, per)
        chunks = [params[i : i + per] for i in range(0, params.shape[0], per)]
        futures = [
            self.client.submit(_evaluate_chunk, remote, c, scenes, pure=False) for c in chunks
        ]
        self.tasks += len(futures)
        parts = self.client.gather(futures)
        return BatchResult(
            **{
                f.name: np.concatenate([getattr(p, f.name) for p in parts], axis=0)
                for f in fields(BatchResult)
            }
        )


def _evaluate_chunk(setting: Any, params: np.ndarray, scenes: Any = None) -> BatchResult:
    return setting.evaluate_here(params, scenes)


def warm(client: Any) -> None:
    """Compile (or load from numba's cache) the kernels on every worker, before any task."""
    client.run(_warm_worker)


def _warm_worker() -> bool:
    s = paper_figure2()
    simulate(s.start, s.goal, s.obstacles, 0.5, 1.0, 0.1, robot_radius=0.2)
    evaluate_batch([[0.5, 1.0, 0.1]], s, robot_radius=0.2, margin=0.2)
    return True
