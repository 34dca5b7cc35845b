"""Step policies and table interpolation: one meaning in the runtime and the kernel."""

from __future__ import annotations

from bisect import bisect_right

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from vopf_runtime.policy import StepPolicy, clearance_step, interpolate
from vopf_study import paper_figure2, simulate
from vopf_study.engine.kernel import nearest_surface

LEVELS = [(0.02, 0.5, 1.0), (0.05, 0.6, 2.0), (0.1, 0.8, 5.0)]


def test_interpolation_between_and_beyond_the_levels():
    assert interpolate(LEVELS, 3, 0.05) == (0.6, 2.0, False)
    lam, eta, ext = interpolate(LEVELS, 3, 0.075)
    assert (lam, eta, ext) == (pytest.approx(0.7), pytest.approx(3.5), False)
    assert interpolate(LEVELS, 3, 0.01) == (0.5, 1.0, True)
    assert interpolate(LEVELS, 3, 0.2) == (0.8, 5.0, True)
    assert interpolate(LEVELS, 3, 0.1) == (0.8, 5.0, False)


@given(st.floats(0.001, 0.3))
def test_interpolation_uses_bisect_right(step):
    i = bisect_right([s for s, _, _ in LEVELS], step)
    lam, _, _ = interpolate(LEVELS, 3, step)
    if 0 < i < 3:
        lo, hi = LEVELS[i - 1], LEVELS[i]
        assert min(lo[1], hi[1]) <= lam <= max(lo[1], hi[1])


def test_clearance_step_grows_with_the_gap():
    assert clearance_step(0.2, 0.2, 0.02, 0.1, 1.0) == 0.02
    assert clearance_step(0.7, 0.2, 0.02, 0.1, 1.0) == pytest.approx(0.06)
    assert clearance_step(5.0, 0.2, 0.02, 0.1, 1.0) == 0.1
    assert clearance_step(float("inf"), 0.2, 0.02, 0.1, 1.0) == 0.1


def test_policy_validation():
    with pytest.raises(
        ValueError,
        match=r"StepPolicy: `slowest` must be <= `fastest`; got slowest 0.2 > fastest 0.1",
    ):
        StepPolicy.by_clearance(0.2, 0.1)
    with pytest.raises(
        ValueError,
        match=r"StepPolicy: `kind` must be one of \['constant', 'clearance'\]; got 'pid'",
    ):
        StepPolicy("pid")


def reference(start, goal, obstacles, levels, policy, robot_radius, max_steps=2000):
    """Variable step and interpolated (lam, eta), in plain Python over the runtime's functions."""
    from vopf_runtime import law

    obs = np.asarray(obstacles, dtype=float)
    q = start
    path = [q]
    for _ in range(max_steps):
        clear = nearest_surface(*q, obs)
        step = policy.step(clear, robot_radius)
        lam, eta, _ = interpolate(levels, len(levels), step)
        fx, fy, _ = law.net_force(*q, *goal, [tuple(o) for o in obs], lam, eta, 1.0, 2.0, True)
        x, y, outcome = law.advance(*q, *goal, fx, fy, step)
        q = (x, y)
        path.append(q)
        if outcome == law.ARRIVED:
            break
    return np.array(path)


def test_variable_step_with_a_table_matches_the_plain_python_reference():
    s = paper_figure2()
    policy = StepPolicy.by_clearance(0.02, 0.1, slow_within=1.5)
    r = simulate(s.start, s.goal, s.obstacles, 0.1, 0.1, 0.1, robot_radius=0.2, levels=LEVELS,
                 policy=policy)  # fmt: skip
    assert r.status == "reached"
    seg = np.hypot(*np.diff(r.path, axis=0).T)
    assert seg[:-1].min() < 0.05 < seg[:-1].max()  # it slowed down near the obstacle
    ref = reference(s.start, s.goal, s.obstacles, LEVELS, policy, 0.2)
    np.testing.assert_allclose(r.path, ref, rtol=0, atol=1e-12)
    indexed = simulate(s.start, s.goal, s.obstacles, 0.1, 0.1, 0.1, robot_radius=0.2,
                       levels=LEVELS, policy=policy, index=True)  # fmt: skip
    np.testing.assert_array_equal(indexed.path, r.path)


def test_bad_levels_are_named():
    s = paper_figure2()
    with pytest.raises(
        ValueError, match=r"`levels` steps must be strictly increasing; got \[0.1, 0.05\]"
    ):
        simulate(s.start, s.goal, s.obstacles, 0.5, 1, 0.1, levels=[(0.1, 0.5, 1), (0.05, 0.5, 1)])
    with pytest.raises(ValueError, match=r"`levels\[0\]` lam must be > 0; got 0.0"):
        simulate(s.start, s.goal, s.obstacles, 0.5, 1, 0.1, levels=[(0.1, 0.0, 1)])
