"""The local-minimum escape: off by default, frees a U-trap that holds the plain law."""

from __future__ import annotations

import math
from itertools import product
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vopf_runtime import escape as esc
from vopf_runtime import shipped_table
from vopf_runtime.sensing import Sensor
from vopf_study import paper_figure2, simulate

REPO = Path(__file__).resolve().parents[1]


def u_trap(radius=0.1, spacing=0.15):
    """A U of discs open toward the start, closed toward the goal: back wall at x = 1 m."""
    back = [(1.0, y, radius) for y in np.arange(-1.0, 1.0001, spacing)]
    sides = [(x, s, radius) for x in np.arange(-0.6, 1.0, spacing) for s in (-1.0, 1.0)]
    return np.array(back + sides)


@pytest.mark.parametrize("eta", [0.1, 1.0])
def test_escape_frees_a_u_trap_that_holds_the_plain_law(eta):
    obs = u_trap()
    args = ((0.0, 0.0), (3.0, 0.0), obs, 0.6, eta, 0.05)
    held = simulate(*args, robot_radius=0.2, max_steps=4000)
    assert held.status == "stuck"  # 182 m without coming closer: it ends, 18 m short of 200
    assert 182.0 <= 0.05 * held.n_moves < 182.0 + 5.0 + 0.05
    assert held.path[:, 0].max() < 1.0  # never got past the back wall
    forever = simulate(*args, robot_radius=0.2, max_steps=4000, stop_stuck=False)
    assert forever.status == "max_steps"
    assert np.array_equal(forever.path[: held.path.shape[0]], held.path)
    freed = simulate(*args, robot_radius=0.2, max_steps=3000, escape=True)
    assert freed.status == "reached"
    assert freed.escapes >= 1
    assert freed.clearance.min() >= 0.2 + esc.GAP_DEFAULT  # kept the gap while following
    # 259 moves at eta 0.1; at eta 1.0, 511: its sides lead 1.4 m away from the goal,
    # past TURN_BACK (1 m), so the follower turns round once more than it needs to
    # (4 stuck events; 202 moves with a TURN_BACK of 2 m, worse on BARN: docs/model.md)
    assert freed.n_moves < 600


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


# --- a goal next to an obstacle (GNRON, issue 17) ----------------------------------------------


def goal_by_a_disc(radius: float, gap: float, bearing: float, distance: float = 5.0):
    """Start (0, 0), goal (0, ``distance``), one disc whose surface lies ``gap`` from the goal.

    The disc's centre is at ``bearing`` [deg] from the direction from the goal back
    to the start, as in the ``gnron`` family: the robot comes from the disc's far side.
    """
    a = math.radians(-90.0 + bearing)
    disc = ((radius + gap) * math.cos(a), distance + (radius + gap) * math.sin(a), radius)
    return (0.0, 0.0), (0.0, distance), np.array([disc])


@pytest.mark.parametrize("sensor", ["lidar", "disc"])
def test_a_goal_next_to_a_disc_is_reached_not_orbited(sensor):
    """Within 0.3 m of a disc's surface: stuck by the goal, the escape goes for it (homing).

    Before, with the lidar, each of these orbited the disc until max_steps: stuck
    within `leave` of the goal, the Bug2 leave rule could not fire.
    """
    table = shipped_table("default-lidar" if sensor == "lidar" else "default")
    escape = esc.Escape()  # the defaults (the tables' gap is smaller: they keep a clearance)
    sensing = Sensor.lidar() if sensor == "lidar" else Sensor.disc(2.0)
    for radius, gap, bearing in product((0.2, 0.5), (0.22, 0.3), (-60.0, 0.0, 45.0)):
        start, goal, obs = goal_by_a_disc(radius, gap, bearing)
        run = simulate(
            start, goal, obs, 0.5, 1.0, 0.05, robot_radius=0.2, sensor=sensing, escape=escape,
            levels=table.levels(0.4), index=True, max_steps=4000,
        )  # fmt: skip
        where = (radius, gap, bearing)
        assert run.status == "reached", where
        assert run.n_moves < 300, where  # about 7.5 m for 5 m, wait included: no lap of the disc
        least = run.clearance.min() - 0.2  # robot disc to obstacle surface [m]
        if sensor == "lidar":  # never closer to the disc than the goal itself lies (less 1 cm)
            assert least >= gap - 0.2 - 0.01, where
        else:  # the disc-sensed field comes 5 cm close head-on (as before the homing rule)
            assert least >= min(gap - 0.2, 0.05) - 0.01, where


def test_free_segment_keeps_the_gap_or_comes_no_closer_than_the_goal():
    disc = [(0.0, 0.0, 0.5)]
    # passes 0.45 m from the surface: beyond R + gap = 0.3
    assert esc.free(-2.0, 0.95, 2.0, 0.95, disc, 1, 0.2, 0.3)
    # passes 0.25 m from the surface, inside the segment: blocked
    assert not esc.free(-2.0, 0.75, 2.0, 0.75, disc, 1, 0.2, 0.3)
    # straight toward a goal 0.25 m from the surface: no nearer than the goal, free
    assert esc.free(0.0, 2.0, 0.0, 0.75, disc, 1, 0.2, 0.3)
    # straight away from a surface 0.22 m behind the robot: free
    assert esc.free(0.0, 0.72, 0.0, 2.0, disc, 1, 0.2, 0.3)
    # the goal overlaps the robot's disc with the obstacle: never free
    assert not esc.free(0.0, 2.0, 0.0, 0.65, disc, 1, 0.2, 0.3)
    # lidar hits on a wall y = 0: a descent toward a goal 0.25 m above the wall is
    # free, though it passes 0.27 m from the hit at x = -0.1 (nearer than R + gap,
    # not nearer than the goal's 0.25 m)
    wall = [(0.1 * k, 0.0, 0.0) for k in range(-30, 31)]
    assert esc.free(-1.0, 0.5, 0.0, 0.25, wall, len(wall), 0.2, 0.3)
    # ... but not along the wall to a goal 0.4 m above it, past a hit at 0.2 m
    assert not esc.free(-1.0, 0.4, 1.0, 0.4, [*wall, (0.0, 0.2, 0.0)], len(wall) + 1, 0.2, 0.3)


def test_homing_starts_where_the_field_leads_no_closer_and_ends_when_blocked():
    params = esc.Escape().params(robot_radius=0.2)
    state = [0.0] * esc.STATE_SIZE
    esc.reset(state, 1.0)
    disc = [(0.0, -1.0, 0.3)]  # beside the path: its surface 0.7 m below the goal's line
    # within reach (1 m < 2 m): a field along +x leads closer, left alone
    d = esc.steer(state, params, 0.0, 0.0, 1.0, 0.0, 1.0, 0.2, 0.0, 0.1, 0.7, 0.1, disc, 1, 2.0)
    assert d == (1.0, 0.2)
    assert state[esc.MODE] == esc.NORMAL
    # a field across the goal's direction (a move of 0.1 m would not come closer): homing
    d = esc.steer(state, params, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0, 0.0, 0.1, 0.7, 0.1, disc, 1, 2.0)
    assert d == (1.0, 0.0) and state[esc.MODE] == esc.HOMING and state[esc.EVENTS] == 0.0
    # the goal farther than reach: the field, whatever it does
    state = [0.0] * esc.STATE_SIZE
    esc.reset(state, 3.0)
    d = esc.steer(state, params, 0.0, 0.0, 3.0, 0.0, 0.0, 1.0, 0.0, 0.1, 0.7, 0.1, disc, 1, 2.0)
    assert d == (0.0, 1.0) and state[esc.MODE] == esc.NORMAL
    # homing, then a disc sensed on the segment: back to the field, a fresh progress window
    state[esc.MODE] = esc.HOMING
    state[esc.SINCE] = 1.5
    wall = [(0.5, 0.1, 0.05)]
    d = esc.steer(state, params, 0.0, 0.0, 1.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.39, 0.1, wall, 1, 2.0)
    assert state[esc.MODE] == esc.NORMAL and state[esc.BEST] == 1.0 and state[esc.SINCE] == 0.0
    assert d == (1.0, 0.0)  # the field (its inward part is dropped only within R + gap)


def test_landing_refuses_a_move_into_an_obstacle_and_lets_a_leader_inside_back_out() -> None:
    from vopf_runtime.escape import land

    wall = [(1.0, 0.0, 0.1)]  # surface at 0.9 m
    for back_out in (False, True):  # from clear: the same either way
        # a move whose disc (0.2 m) would overlap it is cut to the first clear part
        assert land(0.0, 0.0, 0.8, 0.0, wall, 1, 0.2, back_out) == (0.4, 0.0)
        assert land(0.0, 0.0, 0.6, 0.0, wall, 1, 0.2, back_out) == (0.6, 0.0)
    # inside already (at 0.75 m: 0.05 m of overlap): the holonomic robot takes only a
    # move that ends clear (and stays put if none does) ...
    assert land(0.75, 0.0, 0.72, 0.0, wall, 1, 0.2) == (0.75, 0.0)
    assert land(0.75, 0.0, 0.6, 0.0, wall, 1, 0.2) == (0.6, 0.0)
    # ... a unicycle's leader may back out: deeper is refused, however little, ...
    assert land(0.75, 0.0, 0.76, 0.0, wall, 1, 0.2, True) == (0.75, 0.0)
    # ... out, or sideways and out, is taken
    assert land(0.75, 0.0, 0.72, 0.0, wall, 1, 0.2, True) == (0.72, 0.0)
    assert land(0.75, 0.0, 0.75, 0.3, wall, 1, 0.2, True) == (0.75, 0.3)
    # but not into another obstacle it did not overlap: cut to the first part that is not
    two = [(1.0, 0.0, 0.1), (0.75, 0.55, 0.1)]
    assert land(0.75, 0.0, 0.75, 0.3, two, 2, 0.2, True) == (0.75, 0.15)


def test_a_refused_holonomic_move_slides_along_the_disc_or_steps_out_of_it() -> None:
    from vopf_runtime.escape import land

    wall = [(1.0, 0.0, 0.1)]  # surface at 0.9 m; a 0.2 m robot is clear from x <= 0.7
    # clear by 1 mm, a move at 37 degrees into the wall: its eighth overlaps already
    q, move = (0.699, 0.0), (0.739, 0.03)
    assert land(*q, *move, wall, 1, 0.2) == q  # without the slide: no move
    x, y = land(*q, *move, wall, 1, 0.2, slide=True)
    assert (x, y) == (0.699, 0.03)  # its part along the wall: the inward 0.04 m dropped
    assert math.hypot(x - 1.0, y) - 0.1 >= 0.2  # and it lands clear
    # 0.05 m inside (noise moved the disc onto it), a move that goes deeper: no slide
    # (it runs head-on) but a step of the move's length straight out, which is clear
    x, y = land(0.75, 0.0, 0.85, 0.0, wall, 1, 0.2, slide=True)
    assert (x, y) == pytest.approx((0.65, 0.0), abs=1e-12)
    assert land(0.75, 0.0, 0.85, 0.0, wall, 1, 0.2) == (0.75, 0.0)
    # a step out shorter than the overlap lands inside: refused, no move
    assert land(0.75, 0.0, 0.77, 0.0, wall, 1, 0.2, slide=True) == (0.75, 0.0)
    # a slide that would run into a second disc is shortened, here to its quarter
    two = [(1.0, 0.0, 0.1), (0.699, 0.31, 0.1)]
    x, y = land(*q, *move, two, 2, 0.2, slide=True)
    assert (x, y) == pytest.approx((0.699, 0.0075), abs=1e-12)
    # a move that is clear is not touched
    assert land(0.0, 0.0, 0.1, 0.0, wall, 1, 0.2, slide=True) == (0.1, 0.0)


coordinate = st.floats(-1.0, 1.0)  # [m]
discs = st.lists(st.tuples(coordinate, coordinate, st.floats(0.0, 0.3)), min_size=1, max_size=6)


angle = st.floats(0.0, 2.0 * math.pi)


@settings(max_examples=400, deadline=None)
@given(discs, angle, st.floats(-0.05, 0.01), angle, st.floats(0.001, 0.1))
def test_a_landing_is_no_longer_than_the_move_and_clear_unless_it_stays(
    obstacles: list[tuple[float, float, float]],
    bearing: float,
    gap: float,
    heading: float,
    length: float,
) -> None:
    """Whatever the discs: the landing check, sliding or not, moves the robot no farther
    than the move and ends clear of every disc, or leaves the robot where it is. The
    robot starts ``gap`` [m] clear of the first disc's surface (inside it if negative),
    where the plain check refuses most moves and the slide acts."""
    radius = 0.2
    ox, oy, r = obstacles[0]
    qx = ox + (r + radius + gap) * math.cos(bearing)
    qy = oy + (r + radius + gap) * math.sin(bearing)
    x, y = qx + length * math.cos(heading), qy + length * math.sin(heading)
    for slide in (False, True):
        lx, ly = esc.land(qx, qy, x, y, obstacles, len(obstacles), radius, False, slide)
        assert math.hypot(lx - qx, ly - qy) <= length * (1.0 + 1e-12)
        if (lx, ly) != (qx, qy):
            assert all(math.hypot(lx - ox, ly - oy) - r >= radius for ox, oy, r in obstacles)
    # the slide only adds moves: where the plain check moves, the slide moves the same
    plain = esc.land(qx, qy, x, y, obstacles, len(obstacles), radius)
    if plain != (qx, qy):
        assert esc.land(qx, qy, x, y, obstacles, len(obstacles), radius, slide=True) == plain


def _ray_room(qx, qy, ux, uy, obstacles, radius, cap):
    """The room along the ray by its definition: the least hit of every disc ahead, or cap."""
    room = cap
    for ox, oy, r in obstacles:
        if (ox - qx) * ux + (oy - qy) * uy > 0.0:
            room = min(room, esc.ray_disc(qx, qy, ux, uy, ox, oy, radius + r))
    return room


# discs placed along the ray near where a disc of the robot's radius would first touch
# them at cap: the skip's edge, where its rounding allowance matters
along_cap = st.tuples(st.floats(-0.4, 0.4), st.floats(-0.5, 0.5), st.floats(0.0, 0.3))


@settings(max_examples=500, deadline=None)
@given(st.one_of(discs, st.lists(along_cap, min_size=1, max_size=6)), angle,
       st.sampled_from([0.05, 0.2, 0.45]), st.sampled_from([0.3, 1.0, 2.0]))  # fmt: skip
def test_a_ray_is_clear_exactly_where_its_room_reaches_the_cap(
    obstacles: list[tuple[float, float, float]], heading: float, radius: float, cap: float
) -> None:
    """The side choice asks whether a ray is clear for cap: it stops at the first disc in
    the way and skips the discs too far along the ray to be touched first. Its answer is
    the least hit's against cap, also for discs at the edge of the skip."""
    ux, uy = math.cos(heading), math.sin(heading)
    qx, qy = 0.0, 0.0
    placed = []
    for a, side, r in obstacles:
        if a > 0.45 or a < -0.45 or abs(side) > 0.55:  # the general discs, as they come
            placed.append((a, side, r))
            continue
        t = cap + radius + r + a * 1e-6  # [m] along the ray: within a few slacks of the edge
        placed.append((qx + t * ux - side * uy, qy + t * uy + side * ux, r))
    room = _ray_room(qx, qy, ux, uy, placed, radius, cap)
    got = esc._ray_clear(qx, qy, ux, uy, placed, len(placed), radius, cap)
    assert got == (room >= cap)


grid_coordinate = st.sampled_from([-0.5, 0.0, 0.25, 0.5])  # [m] ties and centred discs
tied_discs = st.lists(
    st.tuples(grid_coordinate, grid_coordinate, st.sampled_from([0.0, 0.1, 0.25])),
    min_size=1,
    max_size=6,
)


@settings(max_examples=400, deadline=None)
@given(st.one_of(discs, tied_discs), st.sampled_from([(0.0, 0.0), (0.5, 0.0), (0.1, -0.3)]))
def test_the_nearest_normal_is_the_same_with_the_callers_nearest_index(
    obstacles: list[tuple[float, float, float]], q: tuple[float, float]
) -> None:
    """The kernel passes steer the index of the first disc of least rho it found as it
    sensed; the normal is then the one the search finds, bit for bit, also where rhos
    tie and where the nearest disc's centre is the robot's (the search skips it)."""
    qx, qy = q
    rho = [math.sqrt((qx - ox) * (qx - ox) + (qy - oy) * (qy - oy)) - r for ox, oy, r in obstacles]
    first = min(range(len(rho)), key=lambda i: (rho[i], i))
    n = len(obstacles)
    searched = esc._nearest_normal(qx, qy, obstacles, n, 0.6, 0.8)
    assert esc._nearest_normal(qx, qy, obstacles, n, 0.6, 0.8, first) == searched
    dx, dy = qx - obstacles[first][0], qy - obstacles[first][1]
    c = math.sqrt(dx * dx + dy * dy)
    assert searched[2] == rho[first]  # the least rho of them all
    if c > 0.0:  # the index picks the disc the search picks
        assert searched == (dx / c, dy / c, rho[first])


@settings(max_examples=400, deadline=None)
@given(discs, angle, st.floats(-0.02, 0.3), st.floats(0.001, 0.3), st.sampled_from([1.0, -1.0]))
def test_on_the_wall_the_room_bound_turns_the_way_the_landing_check_would(
    obstacles: list[tuple[float, float, float]],
    bearing: float,
    gap: float,
    step: float,
    side: float,
) -> None:
    """A follower on the wall moves along the tangent without the landing check where
    the move is shorter than the least rho less the radius (and SURE); it turns the same
    way, bit for bit, as with the check asked every time (SURE infinite)."""
    params = esc.Escape().params(robot_radius=0.2)
    ox, oy, r = obstacles[0]
    qx = ox + (r + 0.2 + gap) * math.cos(bearing)
    qy = oy + (r + 0.2 + gap) * math.sin(bearing)
    rho = [math.hypot(qx - x, qy - y) - rr for x, y, rr in obstacles]
    clearance = min(rho)
    turns = []
    for sure in (esc.SURE, math.inf):
        state = [0.0] * esc.STATE_SIZE
        esc.reset(state, 10.0)
        state[esc.MODE] = esc.FOLLOWING
        state[esc.SIDE] = side
        state[esc.HIT] = 1.0
        state[esc.STUCK_DIST] = state[esc.RECORD] = 10.0
        state[esc.TARGET] = params[esc.RADIUS] + params[esc.GAP]
        old, esc.SURE = esc.SURE, sure
        try:
            turn = esc.steer(state, params, qx, qy, qx + 10.0, qy, 0.0, 0.0, qx - ox, qy - oy,
                             clearance, step, obstacles, len(obstacles), 2.0)  # fmt: skip
            turns.append(turn)
        finally:
            esc.SURE = old
    assert turns[0] == turns[1]


def test_the_callers_nearest_index_spares_the_search() -> None:
    """steer trusts the index it is given (the search would take the near disc, 0)."""
    two = [(1.0, 0.0, 0.5), (0.0, 2.0, 0.5)]
    assert esc._nearest_normal(0.0, 0.0, two, 2, 0.6, 0.8) == (-1.0, 0.0, 0.5)
    assert esc._nearest_normal(0.0, 0.0, two, 2, 0.6, 0.8, 1) == (0.0, -1.0, 1.5)
    assert esc._nearest_normal(0.0, 0.0, two, 2, 0.6, 0.8, 2) == (-1.0, 0.0, 0.5)  # out of range


def test_a_robot_leaves_a_boundary_only_closer_than_it_ever_left_one():
    """Bug2's leave rule with a record: a leave point 0.15 m closer than the hit point is
    taken, and the record kept; stuck again farther away (the field led it into another
    pocket), the robot passes a point as close as that leave point and leaves only once it
    is `leave` closer than it, so it cannot shuttle between two pockets."""
    params = esc.Escape(window=0.25, progress=0.1, leave=0.1).params(robot_radius=0.2)

    def at(state, dist):  # one move 0.1 m long, the goal `dist` ahead, the wall beside it
        return esc.steer(state, params, 0.0, 0.0, dist, 0.0, 1e-9, 0.0, -1.0, 0.0, 0.5, 0.1,
                         AHEAD, 1, 2.0)  # fmt: skip

    state = [0.0] * esc.STATE_SIZE
    esc.reset(state, 8.0)
    assert state[esc.RECORD] == math.inf
    while state[esc.MODE] != esc.FOLLOWING:  # no progress at 8 m: stuck, following
        at(state, 8.0)
    assert state[esc.HIT] == 1.0 and state[esc.RECORD] == 8.0
    at(state, 7.95)
    assert state[esc.MODE] == esc.FOLLOWING  # 0.05 m closer: on the wall still
    at(state, 7.85)
    assert state[esc.MODE] == esc.NORMAL and state[esc.RECORD] == 7.85  # left, and recorded
    while state[esc.MODE] != esc.FOLLOWING:  # led to another pocket, 8.2 m from the goal
        at(state, 8.2)
    assert state[esc.STUCK_DIST] == 8.2 and state[esc.RECORD] == 7.85
    for dist in (8.0, 7.85, 7.76):  # closer than where it got stuck, not than its record
        at(state, dist)
        assert state[esc.MODE] == esc.FOLLOWING, dist
    at(state, 7.74)
    assert state[esc.MODE] == esc.NORMAL and state[esc.RECORD] == 7.74


def test_a_boundary_that_leads_away_is_turned_round_by_doubling():
    """Following a boundary (not homing: the goal out of reach), a robot that finds itself
    TURN_BACK farther from the goal than where it hit the wall follows it the other way;
    the next turn comes at twice that, then four times: the side alternates only there."""
    params = esc.Escape(window=0.95, progress=0.1).params(robot_radius=0.2)
    state = [0.0] * esc.STATE_SIZE
    esc.reset(state, 5.0)
    for _ in range(10):  # stuck at 5 m from the goal: following, the left side
        esc.steer(state, params, 0.0, 0.0, 5.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.5, 0.1, AHEAD, 1,
                  2.0)  # fmt: skip
    assert state[esc.MODE] == esc.FOLLOWING and state[esc.SIDE] == 1.0
    assert state[esc.STUCK_DIST] == 5.0
    side = 1.0
    for turns, farther in enumerate((1.0, 2.0, 4.0)):
        limit = 5.0 + farther * esc.TURN_BACK
        for gx in (limit - 0.05, limit + 0.05):  # just within the limit, then beyond it
            esc.steer(state, params, 0.0, 0.0, gx, 0.0, 1.0, 0.0, -1.0, 0.0, 0.5, 0.1, AHEAD,
                      1, 2.0)  # fmt: skip
            if gx < limit:
                assert state[esc.SIDE] == side and state[esc.TURNED] == turns
        side = -side
        assert state[esc.SIDE] == side and state[esc.TURNED] == turns + 1
        assert state[esc.MODE] == esc.FOLLOWING and state[esc.FOLLOWED] == 0.0


def test_on_the_wall_the_robot_follows_the_nearest_surface_not_the_summed_field():
    """Beside the nearer of two discs, the robot moves along that disc's tangent; the summed
    repulsion, pulled round by the farther disc, would turn it away from the gap between
    them. Farther out than twice the held clearance it follows the summed field."""
    params = esc.Escape(window=0.1, gap=0.02).params(robot_radius=0.2, hug=True)
    obstacles = [(0.0, 0.5, 0.1), (0.6, 0.5, 0.1)]  # the robot 0.2 m below the first

    def follow(q: tuple[float, float], clearance: float) -> tuple[tuple[float, float], tuple]:
        state = [0.0] * esc.STATE_SIZE
        esc.reset(state, 10.0)
        state[esc.MODE] = esc.FOLLOWING
        state[esc.TARGET] = 0.2
        state[esc.HIT] = 1.0
        state[esc.STUCK_DIST] = math.hypot(q[0], 10.0 - q[1])  # neither leaving nor turning
        state[esc.RECORD] = state[esc.STUCK_DIST]
        rx = ry = 0.0
        for ox, oy, r in obstacles:  # eq. 2's directions, weighted by 1 / rho^2
            c = math.hypot(q[0] - ox, q[1] - oy)
            rx += (q[0] - ox) / c / (c - r) ** 2
            ry += (q[1] - oy) / c / (c - r) ** 2
        got = esc.steer(state, params, q[0], q[1], 0.0, 10.0, 0.0, 1.0, rx, ry, clearance,
                        0.05, obstacles, 2, 2.0)  # fmt: skip
        n = math.hypot(rx, ry)
        return got, esc._along_boundary(1.0, rx / n, ry / n, clearance, 0.2, 0.2)

    got, summed = follow((0.0, 0.2), 0.2)  # on the wall, at the held clearance: no tilt
    assert got == pytest.approx((1.0, 0.0), abs=1e-15)  # the near disc's tangent, left side
    assert summed[1] < -0.05  # the summed tangent turns away, down from the gap
    got, summed = follow((0.0, -0.3), 0.7)  # 0.7 >= 2 x 0.2: the summed field's tangent
    assert got == summed


def test_in_an_inner_corner_the_robot_follows_the_wall_it_runs_into():
    """A hand on wall A (0.205 m clear, the held clearance) leads down into wall B, which
    is 0.206 m clear: the landing check would drop even an eighth of the move along A. The
    robot follows B instead, left along it, and that move lands whole."""
    params = esc.Escape(window=0.1, gap=0.005).params(robot_radius=0.2, hug=True)
    obstacles = [(0.405, 0.0, 0.2), (0.0, -0.406, 0.2)]  # A to the right, B below
    state = [0.0] * esc.STATE_SIZE
    esc.reset(state, 10.0)
    state[esc.MODE] = esc.FOLLOWING
    state[esc.TARGET] = 0.205
    state[esc.HIT] = 1.0
    state[esc.STUCK_DIST] = state[esc.RECORD] = math.hypot(10.0, 0.0)
    along_a = esc._along_boundary(1.0, -1.0, 0.0, 0.205, 0.205, 0.2)
    assert along_a == pytest.approx((0.0, -1.0), abs=1e-15)  # down, into B
    blocked = (0.05 * along_a[0], 0.05 * along_a[1])
    assert esc.land(0.0, 0.0, *blocked, obstacles, 2, 0.2) == (0.0, 0.0)  # dropped whole
    # the summed repulsion of eq. 2 (1 / rho^2 weights) and the nearest surface, A's
    rx = -1.0 / 0.205**2
    ry = 1.0 / 0.206**2
    d = esc.steer(state, params, 0.0, 0.0, 0.0, 10.0, 0.0, 1.0, rx, ry, 0.205, 0.05,
                  obstacles, 2, 2.0)  # fmt: skip
    assert d == pytest.approx((-1.0, 0.0), abs=0.01)  # B's tangent, the wall on the same hand
    move = (0.05 * d[0], 0.05 * d[1])
    assert esc.land(0.0, 0.0, *move, obstacles, 2, 0.2) == move


def test_the_walled_u_traps_inner_corners_are_turned_not_waited_out():
    """The ROS and ir-sim U-trap (studies/irsim/walls-scenes.json) with the shipped lidar
    table: its follower reached the U's inner corners and stood there until `give_up`
    (1224 moves, 500 of them in one corner); it turns them and is out in 663."""
    from vopf_study import load_scenes

    walls = load_scenes(REPO / "studies" / "irsim" / "walls-scenes.json")
    scene = next(s for s in walls if s.name == "u_trap")
    entry = shipped_table("default-lidar").robot(0.4)
    levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
    r = simulate(scene.start, scene.goal, scene.obstacles, 0.5, 0.01, 0.05, robot_radius=0.2,
                 sensor=Sensor.lidar(beams=360, resolution=2.0 * math.pi / 360),
                 escape=esc.Escape.from_spec(entry.escape), levels=levels, max_steps=1000,
                 keep=entry.keep)  # fmt: skip
    assert r.status == "reached" and r.n_moves < 700
    assert r.clearance.min() >= entry.keep  # the kept clearance, against the true walls
    moved = np.hypot(*np.diff(r.path, axis=0).T) > 1e-9
    standing = max(len(run) for run in "".join("1" if m else "0" for m in moved).split("1"))
    assert standing < 20  # never stands 20 moves in a row
