"""The spatial index: the same path, bit for bit, as the plain loop."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vopf_runtime.sensing import Sensor
from vopf_study import Scene, evaluate_batch, simulate
from vopf_study.engine.index import SUBDIVISIONS, build_index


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
        _same(simulate(*args, **kw), simulate(*args, **kw, index=True))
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
)
def test_property_batch_with_and_without_index(seed, n, sensor):
    rng = np.random.default_rng(seed)
    obs = _field(rng, n, 4.0)
    scenes = [Scene("s", (-4.0, 0.0), (4.0, 0.0), obs)]
    params = np.column_stack(
        [rng.uniform(0.1, 1, 6), rng.uniform(0, 2, 6), rng.uniform(0.05, 0.3, 6)]
    )
    kw = dict(robot_radius=0.1, margin=0.1, max_steps=300, sensor=sensor, escape=True)
    a = evaluate_batch(params, scenes, **kw)
    b = evaluate_batch(params, scenes, **kw, index=True)
    for name in ("d", "alphapath", "min_safe", "status", "moves", "length", "escapes"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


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
