"""The local-minimum escape: off by default, frees a U-trap that holds the plain law."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vopf_runtime import escape as esc
from vopf_study import paper_figure2, simulate


def u_trap(radius=0.1, spacing=0.15):
    """A U of discs open toward the start, closed toward the goal: back wall at x = 1 m."""
    back = [(1.0, y, radius) for y in np.arange(-1.0, 1.0001, spacing)]
    sides = [(x, s, radius) for x in np.arange(-0.6, 1.0, spacing) for s in (-1.0, 1.0)]
    return np.array(back + sides)


@pytest.mark.parametrize("eta", [0.1, 1.0])
def test_escape_frees_a_u_trap_that_holds_the_plain_law(eta):
    obs = u_trap()
    args = ((0.0, 0.0), (3.0, 0.0), obs, 0.6, eta, 0.05)
    held = simulate(*args, robot_radius=0.2, max_steps=3000)
    assert held.status == "max_steps"
    assert held.path[:, 0].max() < 1.0  # never got past the back wall
    freed = simulate(*args, robot_radius=0.2, max_steps=3000, escape=True)
    assert freed.status == "reached"
    assert freed.escapes >= 1
    assert freed.clearance.min() >= 0.2 + esc.GAP_DEFAULT  # kept the gap while following
    assert freed.n_moves < 400


def test_escape_leaves_a_free_path_alone():
    s = paper_figure2()
    a = simulate(s.start, s.goal, s.obstacles, 0.6, 1.0, 0.1, robot_radius=0.2)
    b = simulate(s.start, s.goal, s.obstacles, 0.6, 1.0, 0.1, robot_radius=0.2, escape=True)
    assert b.escapes == 0
    np.testing.assert_array_equal(a.path, b.path)


AHEAD = [(0.7, 0.0, 0.2)]  # the disc that repels along -x, its surface 0.5 m ahead


def test_progress_monitor_counts_travel_without_progress():
    params = esc.Escape(window=0.95, progress=0.1).params(robot_radius=0.2)
    state = [0.0] * esc.STATE_SIZE
    esc.reset(state, 5.0)
    # 9 moves of 0.1 m that make no progress: still normal
    for _ in range(9):
        d = esc.steer(
            state, params, 0.0, 0.0, 5.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.5, 0.1, AHEAD, 1, 2.0
        )
        assert d == (1.0, 0.0) and state[esc.MODE] == esc.NORMAL
    # the 10th makes 1 m > 0.95 m of travel: stuck, follow the boundary, left first
    dx, dy = esc.steer(
        state, params, 0.0, 0.0, 5.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.5, 0.1, AHEAD, 1, 2.0
    )
    assert state[esc.MODE] == esc.FOLLOWING and state[esc.EVENTS] == 1.0
    assert state[esc.STUCK_DIST] == 5.0 and state[esc.TARGET] == 0.5
    # repulsion along -x: the left tangent is -y ... at the target clearance, no tilt
    assert (dx, dy) == pytest.approx((0.0, -1.0), abs=1e-15)
    # closer than the stuck point by more than `leave`: back to normal
    d = esc.steer(state, params, 0.0, 0.0, 4.85, 0.0, 1.0, 0.0, -1.0, 0.0, 0.5, 0.1, AHEAD, 1, 2.0)
    assert d == (1.0, 0.0) and state[esc.MODE] == esc.NORMAL and state[esc.BEST] == 4.85


def test_boundary_following_tilts_toward_or_away_to_hold_the_clearance():
    side, nx, ny = 1.0, 1.0, 0.0  # repulsion along +x: the tangent is +y
    far = esc._along_boundary(side, nx, ny, 1.0, 0.5, 0.2)  # twice the target: 45 deg in
    assert far == pytest.approx((-math.sqrt(0.5), math.sqrt(0.5)))
    touch = esc._along_boundary(side, nx, ny, 0.2, 0.5, 0.2)  # touching: straight away
    assert touch == pytest.approx((1.0, 0.0), abs=1e-15)


def test_escape_parameters_are_validated():
    with pytest.raises(ValueError, match=r"Escape: `window` must be a finite number > 0; got 0.0"):
        esc.Escape(window=0.0)


def test_guard_drops_the_inward_part_of_the_field_near_contact():
    # repulsion along +x (the obstacle is at -x); the field points in and up
    assert esc._guard(-1.0, 1.0, 2.0, 0.0, 2.0, 0.25, 0.3) == (0.0, 1.0)
    # outside the guard band, or pointing away already: unchanged
    assert esc._guard(-1.0, 1.0, 2.0, 0.0, 2.0, 0.35, 0.3) == (-1.0, 1.0)
    assert esc._guard(1.0, 1.0, 2.0, 0.0, 2.0, 0.25, 0.3) == (1.0, 1.0)


def test_landing_check_shortens_or_drops_a_move_into_a_sensed_disc():
    disc = [(1.0, 0.0, 0.3)]
    # clear landing: the move as it is, exactly
    assert esc.land(0.0, 0.0, 0.1, 0.0, disc, 1, 0.2) == (0.1, 0.0)
    # landing at x = 0.6 overlaps (0.4 - 0.3 = 0.1 < 0.2): half the move, to 0.3, is clear
    assert esc.land(0.0, 0.0, 0.6, 0.0, disc, 1, 0.2) == (0.3, 0.0)
    # already touching: no fraction is clear, no move
    assert esc.land(0.5, 0.0, 0.6, 0.0, disc, 1, 0.2) == (0.5, 0.0)
