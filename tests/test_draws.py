"""The sensing draws of a noisy batch, drawn once per scene and move for every candidate.

``PackedScenes.draws`` fills a table with the very numbers the rollout would draw
(vopf_runtime.noise: a disc missed, its centre's offsets; a beam dropped, its
range's offset), so a batch with the table gives the paths of a batch without it,
bit for bit: moves below the table's rows read it, later ones draw their own.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import vopf_study.engine.rollout as ro
from vopf_runtime import noise
from vopf_runtime.escape import Escape
from vopf_runtime.memory import Memory
from vopf_runtime.noise import Noise
from vopf_runtime.sensing import Sensor
from vopf_study import PackedScenes, Scene, evaluate_batch
from vopf_study.engine import kernel

FIELDS = [f.name for f in dataclasses.fields(ro.BatchResult)]


def scenes() -> list[Scene]:
    """Five random disc fields, 40 discs each, start to goal 6 m."""
    out = []
    for s in range(5):
        rng = np.random.default_rng(100 + s)
        pts = rng.uniform([0.8, -1.6], [5.2, 1.6], size=(40, 2))
        obs = [(float(x), float(y), 0.15) for x, y in pts
               if math.hypot(x, y) > 0.8 and math.hypot(x - 6.0, y) > 0.8]  # fmt: skip
        out.append(Scene(f"f{s}", (0.0, 0.0), (6.0, 0.0), obs))
    return out


def candidates(m: int) -> np.ndarray:
    rng = np.random.default_rng(7)
    return np.column_stack(
        [rng.uniform(0.05, 0.95, m), rng.uniform(0.02, 0.3, m), rng.uniform(0.03, 0.12, m)]
    )


def batch(packed: PackedScenes, params: np.ndarray, sensor: Sensor, **kw: object) -> list:
    res = evaluate_batch(
        params, packed, robot_radius=0.2, margin=0.2, sensor=sensor, escape=Escape(),
        index=True, max_steps=600, **kw,
    )  # fmt: skip
    return [getattr(res, f) for f in FIELDS]


@pytest.fixture
def fresh(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(ro, "_DRAWS", {})


def same(a: list, b: list) -> None:
    for name, x, y in zip(FIELDS, a, b, strict=True):
        assert np.array_equal(x, y, equal_nan=True), name


@pytest.mark.parametrize(
    "sensor, kw",
    [
        (Sensor.disc(2.0), {"keep": 0.05}),
        (Sensor.disc(2.0), {"keep": 0.05, "memory": Memory(pose_gain=0.5)}),
        (Sensor.lidar(beams=90, resolution=math.radians(4.0), range=4.0), {}),
    ],
    ids=["disc", "disc-memory", "lidar"],
)
@pytest.mark.parametrize("budget", [ro.DRAWS_BYTES, 40_000], ids=["every-move", "first-moves"])
def test_the_table_gives_the_paths_of_the_draws_it_replaces(
    fresh: None, monkeypatch: pytest.MonkeyPatch, sensor: Sensor, kw: dict, budget: int
) -> None:
    """With the table (all moves, or only the first few that fit a small budget) and
    without it, every output of every rollout is the same, bit for bit."""
    packed = PackedScenes.of(scenes())
    params = candidates(6)
    model = Noise(0.03, 0.05, 0.01, seed=11)
    monkeypatch.setattr(ro, "DRAWS_FROM", 10**9)  # never built: the rollouts draw
    plain = batch(packed, params, sensor, noise=model, **kw)
    monkeypatch.setattr(ro, "DRAWS_FROM", 1)
    monkeypatch.setattr(ro, "DRAWS_BYTES", budget)
    tabled = batch(packed, params, sensor, noise=model, **kw)
    draws, starts, rows = packed.draws(sensor.code, sensor.beams, model, 600, build=False)
    sizes = np.diff(packed.offsets) if sensor.kind == "disc" else np.full(5, sensor.beams)
    width = 2 * sizes if sensor.kind == "disc" else sizes  # draws per scene and move
    assert starts.tolist() == np.concatenate([[0], np.cumsum(width * rows)[:-1]]).tolist()
    assert draws.size == int((width * rows).sum())
    moves = plain[FIELDS.index("moves")]
    if budget > 40_000:
        assert rows == 601  # every move the rollouts can make
    else:
        assert 0 < rows < int(moves.max())  # the later moves drew their own
    same(plain, tabled)
    assert int(moves.sum()) > 5 * 6 * 40  # the rollouts went somewhere
    # and the draws matter: another seed's table gives other paths
    other = batch(packed, params, sensor, noise=dataclasses.replace(model, seed=12), **kw)
    assert not np.array_equal(other[FIELDS.index("d")], plain[FIELDS.index("d")])


def test_a_subset_reads_the_table_of_the_packing_it_came_from(
    fresh: None, monkeypatch: pytest.MonkeyPatch
) -> None:
    """A race's rounds are subsets: they share their packing's table (built once), and
    score as the same scenes evaluated alone without one."""
    monkeypatch.setattr(ro, "DRAWS_FROM", 1)
    packed = PackedScenes.of(scenes())
    sensor, model = Sensor.disc(2.0), Noise(0.03, 0.05, 0.0, seed=3)
    params = candidates(4)
    full = batch(packed, params, sensor, noise=model)
    built = ro._DRAWS.copy()
    part = packed.subset([3, 1])
    sub = batch(part, params, sensor, noise=model)
    assert ro._DRAWS.keys() == built.keys()  # no second table
    for name, x, y in zip(FIELDS, full, sub, strict=True):
        assert np.array_equal(x[:, [3, 1]], y, equal_nan=True), name
    # a packing of the same scenes shares it too
    again = batch(PackedScenes.of(scenes()), params, sensor, noise=model)
    assert ro._DRAWS.keys() == built.keys()
    same(full, again)


def test_the_table_holds_the_runtimes_own_draws(fresh: None) -> None:
    """Each entry is what vopf_runtime.noise draws for that disc or beam and move."""
    seeds = np.array([5.0, 9.0])
    sizes = np.array([3, 2], dtype=np.int64)
    rows, sigma, p = 50, 0.04, 0.3
    starts = np.array([0, 2 * 3 * rows, 2 * 3 * rows + 2 * 2 * rows], dtype=np.int64)
    out = np.empty(int(starts[-1]))
    kernel.disc_draws(seeds, sizes, starts, rows, sigma, p, out)
    missed = 0
    for j in range(2):
        for s in range(rows):
            for d in range(int(sizes[j])):
                b = int(starts[j]) + 2 * (s * int(sizes[j]) + d)
                seed = int(seeds[j])
                if noise.disc_missed(p, seed, s, d):
                    missed += 1
                    assert math.isnan(out[b]) and math.isnan(out[b + 1])
                else:
                    x, y = noise.noisy_centre(1.5, -2.5, sigma, seed, s, d)
                    assert (1.5 + out[b], -2.5 + out[b + 1]) == (x, y)
    assert 0.2 * 250 < missed < 0.4 * 250  # about p of the 250 discs and moves
    beams = 7
    starts = np.array([0, beams * rows, 2 * beams * rows], dtype=np.int64)
    out = np.empty(int(starts[-1]))
    kernel.beam_draws(seeds, beams, starts, rows, sigma, p, out)
    for j in range(2):
        for s in range(rows):
            for b in range(beams):
                o = out[int(starts[j]) + s * beams + b]
                want = noise.noisy_range(1.0, 2.0, sigma, p, int(seeds[j]), s, b)
                assert (math.isinf(want) and math.isnan(o)) or min(max(1.0 + o, 0.0), 2.0) == want


def test_small_batches_build_no_table(fresh: None) -> None:
    """Below DRAWS_FROM candidates (a validation's single planner) no table is built."""
    packed = PackedScenes.of(scenes())
    batch(packed, candidates(ro.DRAWS_FROM - 1), Sensor.disc(2.0), noise=Noise(0.02, 0.02))
    assert ro._DRAWS == {}
    batch(packed, candidates(ro.DRAWS_FROM), Sensor.disc(2.0), noise=Noise(0.02, 0.02))
    assert len(ro._DRAWS) == 1
    # the noiseless and the pose-only batches draw nothing per disc
    batch(packed, candidates(ro.DRAWS_FROM), Sensor.disc(2.0), noise=Noise(pose_sigma=0.02))
    assert len(ro._DRAWS) == 1
