"""The benchmarks still run: those that call the private kernel with its raw argument list,
and the runtime's.

`benchmarks/bench_kernel.py` and `benchmarks/bench_index.py` time
`vopf_study.engine.kernel.rollout` itself, so they spell out its positional
arguments; when the kernel gains one they break silently (they are not run by the
suite). These tests run their timed calls once, on small inputs, and check the
moves they report. No timing is asserted.
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import numpy as np

REPO = Path(__file__).resolve().parents[1]


def _load(name: str) -> ModuleType:
    spec = importlib.util.spec_from_file_location(name, REPO / "benchmarks" / f"{name}.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    return module


def test_bench_kernel_times_the_whole_straight_run() -> None:
    bench = _load("bench_kernel")
    obs, goal = bench.scene_with(10)
    seconds, moves = bench.time_numba(obs, goal, 1)
    assert moves == bench.STEPS  # the goal is far: every move is made
    assert seconds > 0.0


def test_bench_index_gives_the_same_moves_indexed_and_plain() -> None:
    bench = _load("bench_index")
    obs, start, goal = bench.field(300)
    _, plain = bench.per_step(obs, start, goal, False, 1)
    _, indexed = bench.per_step(obs, start, goal, True, 1)
    assert plain == indexed == bench.moves_inside(300)
    assert np.isfinite(obs).all()


def test_bench_runtime_times_the_bare_step_without_the_memory() -> None:
    """Its bare and `keep` controllers are the shipped entry without its memory (the
    memory costs several times the law: with it the "bare" ratio was 11.8x); the shipped
    entry as it is, memory on, is timed apart. `run` asserts which controller remembers."""
    bench = _load("bench_runtime")
    res = bench.run(200, 1, 20)
    keys = ("controller_step_ns", "controller_step_keep_ns", "controller_step_memory_ns")
    assert all(res[k] > 0.0 for k in keys)
    assert res["keep"] > 0.0 and res["n_obstacles"] == 20
