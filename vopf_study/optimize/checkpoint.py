"""Checkpoints of a running study, so that ``vopf run --resume DIR`` carries on.

A study is a tree of *parts* (a robot; its Algorithm 1 run; one per-level run;
its reference grid; a sweep case) whose results are kept once computed, and
NSGA-II runs that advance one generation at a time. After every generation --
or, with ``every`` > 0, after the first generation that ends at least ``every``
seconds after the last checkpoint, and after every finished part -- the whole
state (the results of the finished parts and the running algorithm with its
population and random generator) is written to ``DIR/checkpoint/state.pkl``
atomically (temporary file, fsync, rename): a kill at any moment leaves the last
complete checkpoint. Which generations are saved changes nothing in the
results, only how much work a kill can lose.

Resuming restores the algorithm and calls ``next()`` where it stopped; because
the algorithm's random generator travels with it and the rollouts are
deterministic, the resumed run computes exactly what the uninterrupted one
would have.

The running algorithm is pickled without its problem (which holds the packed
scenes and compiled kernels): the problem is written as a reference and the
caller's freshly built, identical problem takes its place on restore.

``state.pkl`` is a pickle: resume only run directories you made yourself.
"""

from __future__ import annotations

import io
import pickle
import signal
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

from pymoo.core.algorithm import Algorithm
from pymoo.core.problem import Problem

from vopf_runtime._atomic import atomic_write_bytes
from vopf_study.optimize.columns import ColumnNSGA2

T = TypeVar("T")
STATE = "state.pkl"
FORMAT = 2  # 2: the running algorithm is a ColumnNSGA2 (vopf_study.optimize.columns)
_PROBLEM = "vopf-problem"


class CheckpointError(ValueError):
    """A checkpoint that cannot be used (unreadable, another study or seed)."""


class _Pickler(pickle.Pickler):
    def persistent_id(self, obj: Any) -> Any:
        return _PROBLEM if isinstance(obj, Problem) else None


class _Unpickler(pickle.Unpickler):
    def __init__(self, data: bytes, problem: Problem) -> None:
        super().__init__(io.BytesIO(data))
        self.problem = problem

    def persistent_load(self, pid: Any) -> Any:
        if pid != _PROBLEM:
            raise pickle.UnpicklingError(f"unknown persistent id {pid!r}")
        return self.problem


def dump_algorithm(algo: Algorithm | ColumnNSGA2) -> bytes:
    """``algo`` pickled with its problem left out (a reference, see :func:`load_algorithm`)."""
    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(algo)
    return buf.getvalue()


def load_algorithm(data: bytes, problem: Problem) -> Algorithm | ColumnNSGA2:
    """The algorithm of :func:`dump_algorithm`, attached to ``problem``."""
    algo = _Unpickler(data, problem).load()
    if not isinstance(algo, Algorithm | ColumnNSGA2):
        raise CheckpointError(f"checkpoint holds a {type(algo).__name__}, not an algorithm")
    return algo


class Checkpoint:
    """Finished parts and the running algorithm of one study run.

    ``directory`` None: nothing is saved (a plain in-process run); the parts are
    computed as usual. ``identity`` (the configuration hash and the seed) is
    stored and checked on :meth:`open`.
    """

    def __init__(
        self,
        directory: Path | None,
        identity: dict[str, Any] | None = None,
        *,
        every: float = 0.0,
    ) -> None:
        self.directory = directory
        self.every = float(every)  # [s] least time between two generation checkpoints
        self._last = time.monotonic()
        self.identity = dict(identity or {})
        self.parts: dict[str, Any] = {}
        self.current: tuple[str, int, bytes] | None = None  # key, generation, algorithm
        self.saves = 0
        self.restored: str | None = None  # where a resumed run picked up, for the message
        self.stop_requested = False
        self._in_drive = False

    # --- files ---------------------------------------------------------------

    @property
    def path(self) -> Path | None:
        return None if self.directory is None else self.directory / STATE

    @classmethod
    def open(cls, directory: Path, identity: dict[str, Any], *, every: float = 0.0) -> Checkpoint:
        """The checkpoint in ``directory`` (a fresh one when there is none yet)."""
        ck = cls(directory, identity, every=every)
        path = directory / STATE
        if not path.exists():
            return ck
        try:
            state = pickle.loads(path.read_bytes())
        except OSError as exc:
            raise CheckpointError(
                f"{path}: cannot read checkpoint: {exc.strerror or exc}"
            ) from None
        except Exception as exc:  # any unpickling failure
            raise CheckpointError(
                f"{path}: unreadable checkpoint ({exc}); start the run again with --force"
            ) from None
        if not isinstance(state, dict) or "format" not in state:
            raise CheckpointError(f"{path}: not a vopf checkpoint (no `format` in it)")
        if state["format"] != FORMAT:
            raise CheckpointError(
                f"{path}: checkpoint of format {state['format']!r}, written by another vopf "
                f"version; this one reads format {FORMAT}; start the run again with --force"
            )
        if state.get("identity") != ck.identity:
            raise CheckpointError(
                f"{path}: checkpoint of another study, seed or library version (expected "
                f"{ck.identity}, found {state.get('identity')}); start the run again with --force"
            )
        ck.parts = dict(state["parts"])
        ck.current = state["current"]
        if ck.current is not None:
            ck.restored = f"{ck.current[0]}, generation {ck.current[1]}"
        elif ck.parts:
            ck.restored = f"{len(ck.parts)} finished part(s)"
        return ck

    def save(self) -> None:
        if self.directory is None:
            return
        state = {
            "format": FORMAT,
            "identity": self.identity,
            "parts": self.parts,
            "current": self.current,
        }
        self.directory.mkdir(exist_ok=True)
        atomic_write_bytes(self.directory / STATE, pickle.dumps(state, pickle.HIGHEST_PROTOCOL))
        self.saves += 1
        self._last = time.monotonic()
        if self.stop_requested:
            raise KeyboardInterrupt

    # --- parts and generations -------------------------------------------------

    def part(self, key: str, compute: Callable[[], T]) -> T:
        """The result of part ``key``: kept from an earlier session, or computed and kept."""
        if key in self.parts:
            return self.parts[key]  # type: ignore[no-any-return]
        value = compute()
        self.parts = {k: v for k, v in self.parts.items() if not k.startswith(key + "/")}
        self.parts[key] = value
        if self.current is not None and (
            self.current[0] == key or self.current[0].startswith(key + "/")
        ):
            self.current = None
        self.save()
        return value

    def drive(
        self,
        key: str,
        algo: Any,
        problem: Problem,
        n_gen: int,
        seed: int,
        progress: Callable[[Any], None] | None = None,
    ) -> Any:
        """Run ``algo`` for ``n_gen`` generations, saving after each; resume ``key`` if it ran."""
        if self.current is not None and self.current[0] == key:
            algo = load_algorithm(self.current[2], problem)
        else:
            algo.setup(problem, termination=("n_gen", int(n_gen)), seed=int(seed), verbose=False)
        self._in_drive = True
        try:
            while algo.has_next():
                algo.next()
                if self.directory is not None and (
                    self.stop_requested or time.monotonic() - self._last >= self.every
                ):
                    self.current = (key, int(algo.n_gen), dump_algorithm(algo))
                    self.save()
                if progress is not None:
                    progress(algo)
        finally:
            self._in_drive = False
        return algo

    # --- Ctrl-C ------------------------------------------------------------------

    @contextmanager
    def interruptible(self) -> Iterator[None]:
        """SIGINT and SIGTERM stop after the next checkpoint (at once outside a generation loop).

        A second signal stops at once. Either way the directory keeps its last
        checkpoint and ``KeyboardInterrupt`` propagates.
        """
        if threading.current_thread() is not threading.main_thread():
            yield
            return

        def handler(signum: int, frame: Any) -> None:
            if self._in_drive and not self.stop_requested and self.directory is not None:
                self.stop_requested = True
                return
            raise KeyboardInterrupt

        old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
        try:
            yield
        finally:
            for s, h in old.items():
                signal.signal(s, h)
