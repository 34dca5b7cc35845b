"""The jitted rollout: the step rule, degenerate inputs, agreement with the runtime law."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vopf_runtime import law
from vopf_study import (
    SEC_3_2,
    SEC_3_4,
    STATUS_NAMES,
    Scene,
    evaluate_batch,
    paper_figure1,
    paper_figure2,
    simulate,
)


def reference_rollout(start, goal, obstacles, lam, eta, step, robot_radius=0.0, max_steps=2000):
    """The step rule of docs/model.md spelled out in plain Python over the runtime's law."""
    q = tuple(map(float, start))
    path = [q]
    for _ in range(max_steps):
        fx, fy, _ = law.net_force(*q, *goal, obstacles, lam, eta, 1.0, 2.0, True)
        x, y, outcome = law.advance(*q, *goal, fx, fy, step)
        if outcome == law.STALLED:
            return np.array(path), "stalled"
        q = (x, y)
        path.append(q)
        _, _, rho_min = law.net_force(*q, *goal, obstacles, lam, eta, 1.0, 2.0, True)
        if rho_min < robot_radius:
            return np.array(path), "collision"
        if outcome == law.ARRIVED:
            return np.array(path), "reached"
    return np.array(path), "max_steps"


def test_no_obstacles_gives_a_straight_path_of_ceil_l_over_step_moves():
    start, goal, step = (0.0, 0.0), (3.0, 4.0), 0.3  # L = 5 m, L / step = 16.67
    r = simulate(start, goal, [], 0.5, 1.0, step)
    assert r.status == "reached"
    assert r.n_moves == math.ceil(5.0 / step) == 17
    seg = np.hypot(*np.diff(r.path, axis=0).T)
    np.testing.assert_allclose(seg[:-1], step, rtol=1e-12)
    assert seg[-1] == pytest.approx(5.0 - 16 * step, rel=1e-9)
    # every position lies on the line from start to goal
    np.testing.assert_allclose(r.path[:, 0] * 4.0 - r.path[:, 1] * 3.0, 0.0, atol=1e-12)
    np.testing.assert_array_equal(r.path[-1], goal)
    assert np.all(np.isinf(r.clearance))


def test_a_whole_number_of_steps_takes_no_micro_step():
    r = simulate((0.0, 0.0), (1.0, 0.0), [], 0.5, 1.0, 0.1)
    assert r.n_moves == 10


def test_every_move_has_length_step_but_the_last():
    s = paper_figure2()
    r = simulate(s.start, s.goal, s.obstacles, 0.6, 1.0, 0.1, robot_radius=0.2)
    assert r.status == "reached"
    seg = np.hypot(*np.diff(r.path, axis=0).T)
    np.testing.assert_allclose(seg[:-1], 0.1, rtol=1e-12)
    assert 0.0 < seg[-1] <= 0.1 * (1 + 1e-9)


def test_mirror_symmetry_of_the_path():
    """The figure 2 case moved to y = 0 and mirrored in the x-axis: an exactly mirrored path."""
    obstacle = (1.5, 0.1, 0.0)
    r = simulate((0.5, 0.0), (2.0, 0.0), [obstacle], 0.6, 1.0, 0.1, robot_radius=0.2)
    m = simulate((0.5, 0.0), (2.0, 0.0), [(1.5, -0.1, 0.0)], 0.6, 1.0, 0.1, robot_radius=0.2)
    assert r.status == m.status == "reached" and m.n_moves == r.n_moves
    np.testing.assert_array_equal(m.path[:, 0], r.path[:, 0])
    np.testing.assert_array_equal(m.path[:, 1], -r.path[:, 1])
    np.testing.assert_array_equal(m.clearance, r.clearance)


def test_kernel_agrees_with_the_runtime_law_on_the_paper_case():
    s = paper_figure2()
    for lam in (0.3, 0.64, 0.9):
        r = simulate(s.start, s.goal, s.obstacles, lam, 1.0, 0.1, robot_radius=0.2)
        ref_path, ref_status = reference_rollout(
            s.start, s.goal, s.obstacles, lam, 1.0, 0.1, robot_radius=0.2
        )
        assert r.status == ref_status
        np.testing.assert_allclose(r.path, ref_path, rtol=0, atol=1e-12)


scene_strategy = st.builds(
    lambda obs, gx, gy: (obs, (gx, gy)),
    st.lists(
        st.tuples(st.floats(-1, 5), st.floats(-3, 3), st.sampled_from([0.0, 0.05, 0.2, 0.5])),
        max_size=8,
    ),
    st.floats(2.0, 6.0),
    st.floats(-2.0, 2.0),
)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    scene=scene_strategy,
    lam=st.floats(0.05, 1.0),
    eta=st.floats(0.0, 6.0),
    step=st.floats(0.02, 0.5),
    radius=st.sampled_from([0.0, 0.1, 0.2]),
)
def test_property_random_scenes(scene, lam, eta, step, radius):
    obstacles, goal = scene
    start = (0.0, 0.0)
    obstacles = [o for o in obstacles if math.hypot(o[0], o[1]) - o[2] >= radius + 1e-9]
    r = simulate(start, goal, obstacles, lam, eta, step, robot_radius=radius, max_steps=300)
    assert np.all(np.isfinite(r.path))
    assert not np.any(np.isnan(r.clearance))
    assert r.status in STATUS_NAMES
    seg = np.hypot(*np.diff(r.path, axis=0).T)
    if r.n_moves > 1:
        np.testing.assert_allclose(seg[:-1], step, rtol=1e-9)
    if r.status == "reached":
        np.testing.assert_array_equal(r.path[-1], goal)
    # no position but the last overlaps an obstacle; the last does iff the rollout collided
    assert np.all(r.clearance[:-1] >= radius)
    assert (r.clearance[-1] < radius) == (r.status == "collision")
    if r.status == "max_steps":
        assert r.n_moves == 300
    ref_path, ref_status = reference_rollout(
        start, goal, obstacles, lam, eta, step, robot_radius=radius, max_steps=300
    )
    assert ref_status == r.status
    np.testing.assert_allclose(r.path, ref_path, rtol=0, atol=1e-12)


# --- degenerate inputs ---------------------------------------------------------


def test_robot_on_the_goal_arrives_in_one_empty_move():
    r = simulate((1.0, 1.0), (1.0, 1.0), [(2.0, 1.0, 0.2)], 0.5, 1.0, 0.1, robot_radius=0.1)
    assert r.status == "reached" and r.n_moves == 1 and r.length == 0.0


def test_goal_inside_an_obstacle_ends_in_collision():
    r = simulate((0.0, 0.0), (2.0, 0.0), [(2.0, 0.0, 0.2)], 0.5, 1.0, 0.1, robot_radius=0.1)
    assert r.status == "collision"
    assert r.clearance[-1] < 0.1 and np.all(r.clearance[:-1] >= 0.1)


def test_point_goal_on_a_point_obstacle_is_reached_by_a_point_robot():
    r = simulate((0.0, 0.0), (2.0, 0.0), [(2.0, 0.0, 0.0)], 0.5, 1.0, 0.1)
    assert r.status == "reached" and r.n_moves == 20


def test_exactly_collinear_case_is_trapped_on_the_line():
    """Figure 1 exactly collinear: the field is symmetric, the robot never leaves y = 1."""
    s = paper_figure1()
    point = simulate(s.start, s.goal, s.obstacles, 0.5, 1.0, 0.1, max_steps=500)
    assert point.status == "max_steps"
    assert np.all(point.path[:, 1] == 1.0)
    assert point.path[:, 0].max() < 1.5  # never passes the obstacle
    disc = simulate(s.start, s.goal, s.obstacles, 0.5, 1.0, 0.1, robot_radius=0.2)
    assert disc.status == "collision" and np.all(disc.path[:, 1] == 1.0)


def test_the_offset_of_figure_2_breaks_the_trap():
    s = paper_figure2()
    r = simulate(s.start, s.goal, s.obstacles, 0.5, 1.0, 0.1, robot_radius=0.2)
    assert r.status == "reached" and r.path[:, 1].min() < 0.9


def test_zero_eta_is_pure_attraction():
    r = simulate((0.0, 0.0), (1.0, 0.0), [(0.5, 0.05, 0.0)], 0.5, 0.0, 0.1)
    assert r.status == "reached" and r.n_moves == 10


def test_a_non_finite_force_stalls():
    # eta so large that eq. 2 overflows to inf near the obstacle: stalled, never NaN
    r = simulate((0.0, 0.0), (1.0, 0.0), [(0.5, 0.0, 0.0)], 0.5, 1e300, 0.1)
    assert r.status == "stalled"
    assert np.all(np.isfinite(r.path))


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(step=-0.1), "simulate(): `step` must be a finite number > 0; got -0.1"),
        (dict(step=0.0), "simulate(): `step` must be a finite number > 0; got 0.0"),
        (dict(lam=0.0), "simulate(): `lam` must be a finite number > 0; got 0.0"),
        (dict(eta=-1.0), "simulate(): `eta` must be a finite number >= 0; got -1.0"),
        (dict(start=(math.nan, 1.0)), "simulate(): `start[0]` must be a finite number; got nan"),
        (dict(goal=(2.0, math.inf)), "simulate(): `goal[1]` must be a finite number; got inf"),
        (
            dict(obstacles=[(1.5, 1.1, -0.1)]),
            "simulate(): `obstacles[0]` radius must be >= 0; got -0.1",
        ),
        (
            dict(obstacles=np.array([[1.5, np.nan, 0.1]])),
            "simulate(): `obstacles[0][1]` must be a finite number; got nan",
        ),
        (
            dict(obstacles=np.zeros((2, 2))),
            "simulate(): `obstacles` must be an (n, 3) array of (x, y, radius); got shape (2, 2)",
        ),
        (
            dict(robot_radius=-0.2),
            "simulate(): `robot_radius` must be a finite number >= 0; got -0.2",
        ),
        (dict(max_steps=0), "simulate(): `max_steps` must be an integer >= 1; got 0"),
        (
            dict(obstacles=[(0.6, 1.0, 0.05)], robot_radius=0.2),
            "simulate(): `start` (0.5, 1.0) overlaps obstacle 0 (0.6, 1.0, 0.05): "
            "surface distance 0.05 m < robot_radius 0.2 m",
        ),
    ],
)
def test_bad_inputs_raise_naming_the_argument(kwargs, message):
    args = dict(
        start=(0.5, 1.0), goal=(2.0, 1.0), obstacles=[(1.5, 1.1, 0.0)], lam=0.6, eta=1.0, step=0.1
    )
    robot_radius = kwargs.pop("robot_radius", 0.0)
    max_steps = kwargs.pop("max_steps", 2000)
    args.update(kwargs)
    with pytest.raises(ValueError) as err:
        simulate(**args, robot_radius=robot_radius, max_steps=max_steps)
    assert str(err.value) == message


# --- the batch ----------------------------------------------------------------


def _random_scenes(rng, k):
    scenes = []
    for j in range(k):
        n = int(rng.integers(0, 12))
        obs = np.column_stack(
            [rng.uniform(0.5, 4.5, n), rng.uniform(-2, 2, n), rng.choice([0.0, 0.1, 0.3], n)]
        )
        obs = obs[np.hypot(obs[:, 0], obs[:, 1]) - obs[:, 2] > 0.3]
        obs = obs[np.hypot(obs[:, 0] - 5.0, obs[:, 1]) - obs[:, 2] > 0.3]
        scenes.append(Scene(f"random-{j}", (0.0, 0.0), (5.0, 0.0), obs))
    return scenes


@pytest.mark.parametrize("spec", [SEC_3_2, SEC_3_4], ids=["3.2", "3.4"])
def test_batch_equals_one_rollout_at_a_time(spec):
    rng = np.random.default_rng(7)
    scenes = _random_scenes(rng, 4)
    params = np.column_stack(
        [rng.uniform(0.05, 1.0, 12), rng.uniform(0.0, 6.0, 12), rng.uniform(0.03, 0.3, 12)]
    )
    res = evaluate_batch(params, scenes, robot_radius=0.15, margin=0.15, spec=spec, max_steps=400)
    for i, (lam, eta, step) in enumerate(params):
        for j, s in enumerate(scenes):
            r = simulate(s.start, s.goal, s.obstacles, lam, eta, step, robot_radius=0.15,
                         max_steps=400)  # fmt: skip
            o = r.objectives(robot_radius=0.15, margin=0.15, spec=spec)
            assert STATUS_NAMES[res.status[i, j]] == r.status
            assert res.moves[i, j] == r.n_moves
            assert res.d[i, j] == o.d and res.alphapath[i, j] == o.alphapath
            assert res.min_safe[i, j] == o.min_safe
            assert res.length[i, j] == pytest.approx(r.length, rel=1e-12)


def test_batch_is_identical_with_one_thread_or_two():
    import numba

    rng = np.random.default_rng(3)
    scenes = _random_scenes(rng, 3)
    params = np.column_stack(
        [rng.uniform(0.05, 1.0, 40), rng.uniform(0.0, 6.0, 40), rng.uniform(0.03, 0.3, 40)]
    )
    before = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = evaluate_batch(params, scenes, robot_radius=0.1, margin=0.1)
        numba.set_num_threads(min(2, numba.config.NUMBA_NUM_THREADS))
        two = evaluate_batch(params, scenes, robot_radius=0.1, margin=0.1)
    finally:
        numba.set_num_threads(before)
    for name in ("d", "alphapath", "min_safe", "status", "moves", "length"):
        np.testing.assert_array_equal(getattr(one, name), getattr(two, name))


@pytest.mark.parametrize(
    ("params", "message"),
    [
        (
            np.zeros((2, 2)),
            "`params` must be an (m, 3) array of (lam, eta, step); got shape (2, 2)",
        ),
        ([[0.5, 1.0, np.nan]], "`params[0][2]` must be finite; got nan"),
        ([[0.5, 1.0, 0.1], [0.0, 1.0, 0.1]], "`params[1]` lam must be > 0; got 0.0"),
        ([[0.5, -1.0, 0.1]], "`params[0]` eta must be >= 0; got -1.0"),
        ([[0.5, 1.0, -0.1]], "`params[0]` step must be > 0; got -0.1"),
    ],
)
def test_batch_rejects_bad_candidates(params, message):
    with pytest.raises(ValueError) as err:
        evaluate_batch(params, paper_figure2(), robot_radius=0.2, margin=0.2)
    assert str(err.value) == "evaluate_batch(): " + message
