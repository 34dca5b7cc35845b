"""The spatial index: the same path, bit for bit, as the plain loop."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st

from vopf_runtime.sensing import Sensor
from vopf_study import Scene, evaluate_batch, simulate
from vopf_study.engine import index as index_mod
from vopf_study.engine import rollout as rollout_mod
from vopf_study.engine._cells import NEAR_CAP
from vopf_study.engine.index import SUBDIVISIONS, build_index, cached_index


def _field(rng, n, size, radii=(0.0, 0.05, 0.3)):
    obs = np.column_stack(
        [rng.uniform(-size, size, n), rng.uniform(-size, size, n), rng.choice(radii, n)]
    )
    keep = (np.hypot(obs[:, 0] + size, obs[:, 1]) - obs[:, 2] > 0.5) & (
        np.hypot(obs[:, 0] - size, obs[:, 1]) - obs[:, 2] > 0.5
    )
    return obs[keep]


def _same(a, b):
    assert a.status == b.status
    np.testing.assert_array_equal(a.path, b.path)
    np.testing.assert_array_equal(a.clearance, b.clearance)


@pytest.mark.parametrize("n", [0, 1, 10, 200, 1000, 5000])
def test_index_gives_the_plain_loops_path(n):
    rng = np.random.default_rng(n)
    size = max(2.0, np.sqrt(n) / 2)  # about one obstacle per square metre
    obs = _field(rng, n, size)
    start, goal = (-size, 0.0), (size, 0.0)
    for lam, eta, step in ((0.6, 0.1, 0.05), (0.3, 1.0, 0.2)):
        args = (start, goal, obs, lam, eta, step)
        kw = dict(robot_radius=0.1, max_steps=600)
        plain = simulate(*args, **kw, index=False)
        _same(plain, simulate(*args, **kw, index=True))
        _same(plain, simulate(*args, **kw))  # the default: by the scene's size
        _same(simulate(*args, **kw, escape=True), simulate(*args, **kw, escape=True, index=True))


def test_obstacles_on_cell_borders_and_larger_than_a_cell():
    reach = 2.0
    # two sentinels fix the bounding box, so the grid's origin is known before the rest
    frame = np.array([[-6.0, -6.0, 0.0], [6.0, 6.0, 0.0]])
    x0, y0, h = build_index(frame, reach).meta[:3]
    assert h == reach / SUBDIVISIONS
    ks = np.arange(6, 23)
    border = np.array([[x0 + k * h, y, 0.0] for k in ks for y in (-1.5, 1.5)])
    border_y = np.array([[x, y0 + k * h, 0.0] for k in (9, 14) for x in (-3.3, 0.4)])
    big = np.array([[0.0, 3.0, 3 * h], [2.0, -3.2, 2.5 * h]])  # discs wider than a cell
    obs = np.vstack([frame, border, border_y, big])
    grid = build_index(obs, reach)
    np.testing.assert_array_equal(grid.meta[:3], [x0, y0, h])
    frac = (border[:, 0] - x0) / h
    np.testing.assert_array_equal(frac, np.round(frac))  # exactly on cell borders
    for start, goal in (((-3.0, 0.0), (3.0, 0.2)), ((-2.0, -1.0), (2.5, 2.0))):
        for eta in (0.2, 1.0):
            args = (start, goal, obs, 0.5, eta, 0.1)
            kw = dict(robot_radius=0.1, max_steps=400)
            plain, indexed = simulate(*args, **kw), simulate(*args, **kw, index=True)
            _same(plain, indexed)
            assert plain.n_moves > 10


def test_index_lists_hold_every_obstacle_in_reach():
    rng = np.random.default_rng(11)
    obs = _field(rng, 400, 10.0, radii=(0.0, 0.2, 1.5))
    reach = 2.0
    g = build_index(obs, reach)
    x0, y0, h, nx, ny = g.meta
    q = rng.uniform(-13, 13, (2000, 2))
    for qx, qy in q:
        ix = int(np.clip(np.floor((qx - x0) / h), 0, nx - 1))
        iy = int(np.clip(np.floor((qy - y0) / h), 0, ny - 1))
        c = iy * int(nx) + ix
        listed = g.items[g.start[c] : g.start[c + 1]]
        near = np.flatnonzero(np.hypot(obs[:, 0] - qx, obs[:, 1] - qy) - obs[:, 2] <= reach)
        assert set(near) <= set(listed.tolist())
        assert np.all(np.diff(listed) > 0)  # ascending, no duplicates
    # the lists hug the disc of influence: a list averages well under the whole field
    assert g.mean_list_length < 0.2 * len(obs)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    seed=st.integers(0, 2**32 - 1),
    n=st.integers(0, 60),
    sensor=st.sampled_from([Sensor.full(), Sensor.disc(1.0), Sensor.disc(3.0), Sensor.lidar(90)]),
    keep=st.sampled_from([0.0, 0.05]),
)
@example(seed=99, n=35, sensor=Sensor.full(), keep=0.0)  # the escape's straight way, far
def test_property_batch_with_and_without_index(seed, n, sensor, keep):
    """The same batch with and without the index, every sensor, with and without a kept
    clearance: the disc sensor's ranges 1 m (some gathered discs unseen) and 3 m (all
    seen: the index's copy without compaction) against the loop without the index."""
    rng = np.random.default_rng(seed)
    obs = _field(rng, n, 4.0)
    scenes = [Scene("s", (-4.0, 0.0), (4.0, 0.0), obs)]
    params = np.column_stack(
        [rng.uniform(0.1, 1, 6), rng.uniform(0, 2, 6), rng.uniform(0.05, 0.3, 6)]
    )
    kw = dict(robot_radius=0.1, margin=0.1, max_steps=300, sensor=sensor, escape=True, keep=keep)
    a = evaluate_batch(params, scenes, **kw)
    b = evaluate_batch(params, scenes, **kw, index=True)
    for name in ("d", "alphapath", "min_safe", "status", "moves", "length", "escapes"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


@pytest.mark.parametrize("keep", [0.0, 0.1])
def test_with_full_sensing_the_escape_sees_every_obstacle_with_or_without_index(keep):
    """Full sensing: the escape's straight-way test (``free``) looks at the goal's nearest
    surface, which can lie beyond the law's reach; the index must not hide it. Found by
    hypothesis (seed 99, 35 obstacles): runs 1 and 2 left the plain loop's path at moves
    23 and 40 when the escape saw the index's near obstacles alone."""
    rng = np.random.default_rng(99)
    obs = _field(rng, 35, 4.0)
    params = np.column_stack(
        [rng.uniform(0.1, 1, 6), rng.uniform(0, 2, 6), rng.uniform(0.05, 0.3, 6)]
    )
    for lam, eta, step in params:
        kw = dict(robot_radius=0.1, max_steps=300, escape=True, keep=keep)
        a = simulate((-4.0, 0.0), (4.0, 0.0), obs, lam, eta, step, index=False, **kw)
        b = simulate((-4.0, 0.0), (4.0, 0.0), obs, lam, eta, step, index=True, **kw)
        _same(a, b)


def test_nearest_surface_through_the_index_is_exact_everywhere():
    from vopf_study.engine.kernel import nearest_indexed, nearest_surface

    rng = np.random.default_rng(4)
    for n, size in ((3, 10.0), (40, 20.0), (500, 15.0)):
        obs = _field(rng, n, size, radii=(0.0, 0.1, 2.5))
        g = build_index(obs, 2.0)
        for qx, qy in rng.uniform(-size - 8, size + 8, (3000, 2)):
            exact = nearest_surface(qx, qy, obs)
            got = nearest_indexed(qx, qy, obs, g.meta, g.near_start, g.near_items)
            if exact > 2.0:
                assert got == exact


def _reference_index(obs, reach, subdivisions):
    """The index by its definition, in numpy: every cell against every obstacle."""
    x, y, r = obs[:, 0], obs[:, 1], obs[:, 2]
    grow = index_mod.GROW * reach
    lo_x, lo_y = float(np.min(x - r)) - grow, float(np.min(y - r)) - grow
    hi_x, hi_y = float(np.max(x + r)) + grow, float(np.max(y + r)) + grow
    cell = reach / subdivisions
    nx = int(np.floor((hi_x - lo_x) / cell)) + 1
    ny = int(np.floor((hi_y - lo_y) / cell)) + 1
    scale = max(1.0, abs(lo_x), abs(lo_y), abs(hi_x), abs(hi_y))
    slack = 1e-9 * scale + 1e-9 * reach
    lim = reach + r + slack
    starts, items, near_starts, near_items = [0], [], [0], []
    for c in range(nx * ny):
        rx0, ry0 = lo_x + (c % nx) * cell, lo_y + (c // nx) * cell
        gx = np.maximum(np.maximum(rx0 - x, x - (rx0 + cell)), 0.0)
        gy = np.maximum(np.maximum(ry0 - y, y - (ry0 + cell)), 0.0)
        fx = np.maximum(np.abs(x - rx0), np.abs(x - (rx0 + cell)))
        fy = np.maximum(np.abs(y - ry0), np.abs(y - (ry0 + cell)))
        listed = np.flatnonzero(gx * gx + gy * gy <= lim * lim)
        items += listed.tolist()
        starts.append(len(items))
        far = np.sqrt(fx * fx + fy * fy) - r
        if not np.any(far[listed] <= reach * (1.0 - 1e-9)):
            least = np.sqrt(gx * gx + gy * gy) - r
            bound = far.min()
            near = np.flatnonzero(least <= bound + 1e-9 * (1.0 + abs(bound)))
            cap = max(NEAR_CAP, obs.shape[0] // 2)
            near_items += near.tolist() if near.size <= cap else []  # else: scan all
        near_starts.append(len(near_items))
    return np.array([lo_x, lo_y, cell, nx, ny]), starts, items, near_starts, near_items


@pytest.mark.parametrize(
    ("n", "size", "radii", "subdivisions"),
    [
        (1, 1.0, (0.0,), 2),
        (2, 40.0, (0.1,), 2),  # sparse: the nearest lists scan every obstacle
        (30, 5.0, (0.0, 0.05, 0.3), 4),
        (300, 12.0, (0.0, 0.05, 0.3, 2.5), 2),  # discs wider than a cell
        (1500, 20.0, (0.0, 0.05), 2),
        (1500, 60.0, (0.0, 0.1, 1.2), 1),
        (3000, 30.0, (0.075,), 4),
    ],
)
def test_compiled_builder_gives_the_reference_index(n, size, radii, subdivisions):
    rng = np.random.default_rng(n)
    obs = _field(rng, n, size, radii=radii)
    g = build_index(obs, 2.0, subdivisions=subdivisions)
    meta, starts, items, near_starts, near_items = _reference_index(obs, 2.0, subdivisions)
    np.testing.assert_array_equal(g.meta, meta)
    np.testing.assert_array_equal(g.start, starts)
    np.testing.assert_array_equal(g.items, items)  # every list ascending, as the reference's
    m = len(items)  # the listed obstacles' x, then y, then r, in list order
    np.testing.assert_array_equal(g.listed, obs[np.asarray(items, dtype=np.int64)].T.reshape(-1))
    assert g.listed.shape == (3 * m,)
    np.testing.assert_array_equal(g.near_start, near_starts)
    np.testing.assert_array_equal(g.near_items, near_items)
    assert g.near_items.size > 0 and g.items.size >= obs.shape[0] > 0  # not vacuous


def test_index_cache_builds_a_scene_once_and_stays_bounded(monkeypatch):
    index_mod.clear_cache()
    rng = np.random.default_rng(5)
    obs = _field(rng, 300, 8.0)
    built = []
    real = index_mod.build_index
    monkeypatch.setattr(index_mod, "build_index", lambda o, r: built.append(r) or real(o, r))
    g = cached_index(obs, 2.0)
    assert cached_index(obs.copy(), 2.0) is g  # the same values: the same index
    assert cached_index(obs, 2.5) is not g  # another reach
    moved = obs.copy()
    moved[7, 0] = np.nextafter(moved[7, 0], np.inf)  # one value one ulp off
    assert cached_index(moved, 2.0) is not g
    assert built == [2.0, 2.5, 2.0]
    # simulate() reuses it: no build for a second rollout on the scene
    args = ((-8.0, 0.0), (8.0, 0.0), obs, 0.6, 0.1, 0.05)
    simulate(*args, robot_radius=0.1, max_steps=50, index=True)
    simulate(*args, robot_radius=0.1, max_steps=80, index=True)
    assert built == [2.0, 2.5, 2.0]
    monkeypatch.setattr(index_mod, "CACHE_ENTRIES", 3)
    for k in range(6):
        cached_index(obs[k:], 2.0)
    assert len(index_mod._CACHE) == 3
    assert index_mod._CACHED_BYTES == sum(o.nbytes + x.nbytes for o, x in index_mod._CACHE.values())
    index_mod.clear_cache()
    assert index_mod._CACHED_BYTES == 0 and not index_mod._CACHE


def test_default_takes_the_index_from_the_threshold_on(monkeypatch):
    calls = []

    def spy(real):  # called exactly when the rollout goes through the index
        def called(obs, reach):
            calls.append(obs.shape[0])
            return real(obs, reach)

        return called

    monkeypatch.setattr(rollout_mod, "cached_index", spy(rollout_mod.cached_index))  # batch
    monkeypatch.setattr(rollout_mod, "scene_index", spy(rollout_mod.scene_index))  # simulate
    rng = np.random.default_rng(9)
    k = rollout_mod.INDEX_FROM
    big = _field(rng, 4 * k, 12.0)
    for n, expected in ((k - 1, []), (k, [k])):
        calls.clear()
        obs = big[:n]
        assert obs.shape[0] == n
        simulate((-12.0, 0.0), (12.0, 0.0), obs, 0.6, 0.1, 0.1, max_steps=20)
        assert calls == expected, n
        calls.clear()
        scene = Scene("s", (-12.0, 0.0), (12.0, 0.0), obs)
        evaluate_batch([[0.6, 0.1, 0.1]], [scene], robot_radius=0.0, margin=0.1, max_steps=20)
        assert calls == expected, n
    calls.clear()
    simulate((-12.0, 0.0), (12.0, 0.0), obs, 0.6, 0.1, 0.1, max_steps=20, index=False)
    simulate((-12.0, 0.0), (12.0, 0.0), obs[:5], 0.6, 0.1, 0.1, max_steps=20, index=True)
    assert calls == [5]
    with pytest.raises(ValueError, match=r"`index` must be True, False or None .*got 'yes'"):
        simulate((-12.0, 0.0), (12.0, 0.0), obs, 0.6, 0.1, 0.1, index="yes")


def test_a_barn_worlds_start_and_goal_lie_inside_its_grid():
    # the goal lies 3.5 m past the last obstacle: inside the grid (GROW reaches past reach),
    # a robot approaching it finds its nearest obstacle through the lists, without a scan
    from vopf_study import load_barn
    from vopf_study.engine.kernel import _cell_of, nearest_indexed, nearest_surface

    for scene in load_barn()[::20]:
        obs = np.asarray(scene.obstacles, dtype=np.float64)
        g = build_index(obs, 2.0)
        for qx, qy in (scene.start, scene.goal):
            c, inside = _cell_of(qx, qy, g.meta)
            assert inside
            assert g.near_start[c + 1] > g.near_start[c] or g.start[c + 1] > g.start[c]
            assert nearest_indexed(qx, qy, obs, g.meta, g.near_start, g.near_items) == (
                nearest_surface(qx, qy, obs)
            )
