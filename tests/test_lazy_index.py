"""The lazy index: cells filled on the robot's first visit, the full build's lists and paths."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vopf_runtime.kinematics import Unicycle
from vopf_runtime.memory import Memory
from vopf_runtime.noise import Noise
from vopf_runtime.sensing import Sensor
from vopf_study import load_barn, simulate
from vopf_study.engine import index as index_mod
from vopf_study.engine import rollout as rollout_mod
from vopf_study.engine._cells import LAZY_META, fill_cell, near_cell
from vopf_study.engine.index import (
    GridIndex,
    LazyIndex,
    build_index,
    clear_cache,
    lazy_index,
    scene_index,
)


def _cells_of(obs, reach, subdivisions=None):
    """Every cell's (list, x, y, r, nearest candidates) from the lazy index's fills."""
    lazy = lazy_index(obs, reach, subdivisions=subdivisions)
    assert isinstance(lazy, LazyIndex) and lazy.meta.size == LAZY_META
    m = lazy.meta
    n = obs.shape[0]
    ids, xs, ys, rs = np.empty(n, np.int64), np.empty(n), np.empty(n), np.empty(n)
    cand, lows, near = np.empty(n, np.int64), np.empty(n), np.empty(n, np.int64)
    for c in range(int(m[3] * m[4])):
        k, covered = fill_cell(obs, c, m, lazy.start, lazy.items, lazy.large, reach, ids, xs, ys,
                               rs)  # fmt: skip
        end = 0
        if not covered:
            end = near_cell(obs, lazy.start, lazy.items, c, m[0], m[1], m[2], int(m[3]),
                            int(m[4]), int(m[9]), m[5], m[11], cand, lows, near, 0)  # fmt: skip
        yield c, ids[:k].copy(), xs[:k].copy(), ys[:k].copy(), rs[:k].copy(), near[:end].copy()


def _assert_same_cells(obs, reach, subdivisions=None):
    full = build_index(obs, reach, subdivisions=subdivisions)
    lazy = lazy_index(obs, reach, subdivisions=subdivisions)
    np.testing.assert_array_equal(lazy.meta[:5], full.meta)
    total = full.items.size
    for c, ids, xs, ys, rs, near in _cells_of(obs, reach, subdivisions):
        lo, hi = full.start[c], full.start[c + 1]
        np.testing.assert_array_equal(ids, full.items[lo:hi], err_msg=f"cell {c}")
        np.testing.assert_array_equal(xs, full.listed[lo:hi])
        np.testing.assert_array_equal(ys, full.listed[total + lo : total + hi])
        np.testing.assert_array_equal(rs, full.listed[2 * total + lo : 2 * total + hi])
        nlo, nhi = full.near_start[c], full.near_start[c + 1]
        np.testing.assert_array_equal(near, full.near_items[nlo:nhi], err_msg=f"cell {c} nearest")


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**31),
    n=st.integers(1, 120),
    size=st.sampled_from([0.5, 4.0, 15.0]),
    radii=st.sampled_from([(0.0,), (0.05, 0.3), (0.0, 0.1, 1.5, 6.0)]),  # some wider than a bucket
    reach=st.sampled_from([0.3, 1.0, 2.0, 2.3]),
    subdivisions=st.sampled_from([1, 2, 3]),
)
def test_property_each_filled_cell_is_the_full_builds(seed, n, size, radii, reach, subdivisions):
    rng = np.random.default_rng(seed)
    obs = np.column_stack([rng.uniform(-size, size, n), rng.uniform(-size, size, n),
                           rng.choice(radii, n)])  # fmt: skip
    _assert_same_cells(np.ascontiguousarray(obs), reach, subdivisions)


def test_cells_on_bucket_borders_and_a_grown_grid(monkeypatch):
    # centres on cell and bucket borders of a known grid, and discs wider than a bucket
    reach = 2.0
    frame = np.array([[-6.0, -6.0, 0.0], [6.0, 6.0, 0.0]])
    x0, y0, h = build_index(frame, reach).meta[:3]
    border = [[x0 + k * h, y, r] for k in range(6, 23) for y in (-1.5, 1.5) for r in (0.0, 0.05)]
    border += [[x, y0 + k * h, 0.0] for k in (8, 9, 14) for x in (-3.3, 0.4, 2.0)]
    big = [[0.0, 3.0, 3 * h], [2.0, -3.2, 2.5 * h], [-4.0, 0.0, 4.0 + 1e-12]]
    obs = np.ascontiguousarray(np.vstack([frame, border, big]))
    _assert_same_cells(obs, reach)
    assert lazy_index(obs, reach).large.tolist() == [obs.shape[0] - 3, obs.shape[0] - 2,
                                                     obs.shape[0] - 1]  # fmt: skip
    monkeypatch.setattr(index_mod, "MAX_CELLS", 64)  # the cells grow: buckets of one cell
    assert build_index(obs, reach).meta[2] > h
    _assert_same_cells(obs, reach)


def _fresh(*args, **kw):
    """simulate() on a scene not seen before: through a lazy index."""
    clear_cache()
    return simulate(*args, **kw)


def _same(a, b):
    assert a.status == b.status and a.escapes == b.escapes
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.clearance, b.clearance)


CASES = {
    "full": {},
    "escape": {"escape": True},
    "keep": {"keep": 0.1, "escape": True},
    "disc": {"sensor": Sensor.disc(1.5)},
    "disc-noise": {"sensor": Sensor.disc(2.0), "noise": Noise(0.01, 0.05, 0.005, seed=3)},
    "disc-memory": {"sensor": Sensor.disc(1.5), "memory": Memory()},
    "lidar": {"sensor": Sensor.lidar(beams=90, range=2.0)},
    "unicycle": {"kinematics": Unicycle()},
    "unicycle-keep": {"kinematics": Unicycle(), "keep": 0.05, "escape": True},
}


@pytest.mark.parametrize("case", sorted(CASES))
def test_first_call_lazy_then_full_give_the_plain_loops_path(case, monkeypatch):
    kinds = []
    real = rollout_mod.scene_index

    def spy(obs, reach):
        grid = real(obs, reach)
        kinds.append(type(grid))
        return grid

    monkeypatch.setattr(rollout_mod, "scene_index", spy)
    rng = np.random.default_rng(5)
    size = 12.0
    obs = rng.uniform(-size, size, (250, 3))
    obs[:, 2] = rng.choice([0.05, 0.2, 0.6], 250)
    obs = obs[(np.hypot(obs[:, 0] + size, obs[:, 1]) - obs[:, 2] > 0.5)]
    args = ((-size, 0.0), (size + 3.0, 0.5), obs, 0.6, 0.1, 0.08)
    kw = {"robot_radius": 0.1, "max_steps": 700, **CASES[case]}
    plain = simulate(*args, **kw, index=False)
    first = _fresh(*args, **kw, index=True)
    second = simulate(*args, **kw, index=True)
    third = simulate(*args, **kw)
    assert kinds == [LazyIndex, GridIndex, GridIndex]
    for got in (first, second, third):
        _same(plain, got)
    assert plain.n_moves > 100, plain.status  # the path crosses many cells


def test_barn_worlds_paths_with_the_lazy_index():
    for scene in load_barn()[::10]:
        for step in (0.05, 0.2):
            args = (scene.start, scene.goal, scene.obstacles, 0.6, 0.5, step)
            kw = {"robot_radius": 0.2, "escape": True}
            _same(simulate(*args, **kw, index=False), _fresh(*args, **kw, index=True))


def test_scene_index_builds_the_full_index_at_the_second_sighting(monkeypatch):
    built = []
    real = index_mod.build_index
    monkeypatch.setattr(index_mod, "build_index", lambda o, r: built.append(r) or real(o, r))
    clear_cache()
    rng = np.random.default_rng(1)
    obs = rng.uniform(0, 10, (50, 3)) * [1, 1, 0.01]
    assert isinstance(scene_index(obs, 2.0), LazyIndex) and built == []
    assert isinstance(scene_index(obs, 2.5), LazyIndex)  # another reach: another key
    assert isinstance(scene_index(obs, 2.0), GridIndex) and built == [2.0]
    assert scene_index(obs.copy(), 2.0) is scene_index(obs, 2.0) and built == [2.0]
    assert scene_index(np.zeros((0, 3)), 2.0).items.size == 0
    monkeypatch.setattr(index_mod, "SEEN_ENTRIES", 2)
    for k in range(1, 4):
        scene_index(obs[k:], 2.0)
    assert len(index_mod._SEEN) == 2
    clear_cache()
    assert not index_mod._SEEN and not index_mod._CACHE


def test_a_tight_cluster_is_scanned_not_listed_in_every_cell():
    # 200 coincident discs and 10 others: every far cell could name all 200 as its nearest;
    # such a cell keeps no list (it scans every obstacle), so the build stays small
    from vopf_study.engine.kernel import nearest_indexed, nearest_surface

    rng = np.random.default_rng(3)
    obs = np.vstack([np.tile([0.0, 0.0, 0.3], (200, 1)),
                     np.column_stack([rng.uniform(-30, 30, (10, 2)), np.full(10, 0.1)])])  # fmt: skip
    g = build_index(obs, 2.0)
    assert g.near_items.size < 10 * g.n_cells  # not 200 a cell
    assert np.diff(g.near_start).max() <= obs.shape[0] // 2
    _assert_same_cells(obs, 2.0)
    for qx, qy in rng.uniform(-35, 35, (300, 2)):
        assert nearest_indexed(qx, qy, obs, g.meta, g.near_start, g.near_items) == (
            nearest_surface(qx, qy, obs)
        )
