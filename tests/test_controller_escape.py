"""The Controller's escape and lidar: the semantics of the study's jitted rollout.

Issue 5: "same semantics in the kernel and in vopf_runtime.Controller". A
controller with the escape on follows the path of ``simulate(..., escape=...)``
number for number, with every obstacle known, with disc sensing, with a step
policy and with a lidar whose hits are fed to it as points in beam order.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pytest
from helpers import assert_schema_valid
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st
from strategies import scenes
from test_escape import u_trap

from vopf_runtime import (
    Controller,
    TableError,
    load_table,
    paper_table,
    seal_table,
    shipped_table,
)
from vopf_runtime import escape as esc
from vopf_runtime.codec import table_schema
from vopf_runtime.escape import ESCAPE_KIND, ESCAPE_OPTIONS, Escape, EscapeSpec
from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import (
    Sensor,
    beam_directions,
    lidar_ranges,
    scan_start,
    scan_to_points,
)
from vopf_runtime.table import SCHEMA_VERSION
from vopf_study import simulate
from vopf_study.validation.validate import escape_from_options, escape_to_json

TABLE = paper_table()  # the paper-case table: its entries carry no escape
START, GOAL = (0.0, 0.0), (3.0, 0.0)
Sense = Callable[[tuple[float, float], tuple[float, float]], list[Any]]


def fixed_table(lam: float, eta: float, escape: dict[str, Any] | None = None, **entry: Any) -> Any:
    """A one-robot (0.4 m), one-level table: (lam, eta) at every step size; ``entry``
    adds fields to the robot's entry (``margin``, ``keep``, ``noise``)."""
    point = {"lambda": lam, "eta": eta, "d": 0.0, "alphapath": 0.0}
    robot: dict[str, Any] = {
        "robot_diameter": 0.4,
        "safety_margin": 0.2,
        "steps": [{"step_size": 0.05, **point, "pareto": [point]}],
    }
    if escape is not None:
        robot["escape"] = escape
    robot.update(entry)
    doc = {**TABLE.to_json(), "schema_version": SCHEMA_VERSION, "policy": "manual"}
    doc["robots"] = [robot]
    return load_table(seal_table(doc))


def rows(obstacles: Any) -> list[tuple[float, float, float]]:
    return [(float(x), float(y), float(r)) for x, y, r in obstacles]


def discs(obstacles: Any) -> Sense:
    """What a disc sensor hands the controller: every disc (the controller filters)."""
    known = rows(obstacles)
    return lambda q, heading: known


def drive(
    controller: Controller,
    start: Sequence[float],
    goal: Sequence[float],
    sense: Sense,
    step: float | StepPolicy,
    moves: int,
) -> tuple[np.ndarray, list[Any]]:
    """Step the controller up to ``moves`` times; the positions and the results.

    ``sense(q, heading)`` gives the obstacles sensed at ``q``; ``heading`` is the
    last move's displacement, at first toward the goal (the kernel's heading).
    """
    q = (float(start[0]), float(start[1]))
    g = (float(goal[0]), float(goal[1]))
    heading = (g[0] - q[0], g[1] - q[1])
    path, results = [q], []
    for _ in range(moves):
        res = controller.step(q, g, sense(q, heading), step)
        results.append(res)
        if res.status == "stalled":
            break
        if res.position != q:
            heading = (res.position[0] - q[0], res.position[1] - q[1])
        q = res.position
        path.append(q)
        if res.status == "reached":
            break
    return np.array(path), results


def assert_same_rollout(sim: Any, path: np.ndarray, results: list[Any]) -> None:
    """The controller made the moves of the kernel's rollout, bit for bit."""
    n = sim.path.shape[0]
    assert path.shape[0] == n, (path.shape[0], n, sim.status)
    assert np.array_equal(path, sim.path), "paths differ"
    escapes = results[-1].escapes if results else 0
    assert escapes == sim.escapes
    if sim.status == "reached":
        assert results[-1].status == "reached"
    elif sim.status == "stalled":
        assert results[-1].status == "stalled"


def moves_of(sim: Any) -> int:
    """How many steps the controller makes for the kernel's rollout."""
    moves = sim.path.shape[0] - 1
    return moves + 1 if sim.status == "stalled" else max(moves, 1)


# --- the U-trap ----------------------------------------------------------------------------


@pytest.mark.parametrize("sensing", [math.inf, 2.0, 1.0])
@pytest.mark.parametrize("eta", [0.1, 1.0])
def test_escape_controller_equals_simulate_on_the_u_trap(sensing: float, eta: float) -> None:
    obs = u_trap()
    controller = Controller(fixed_table(0.6, eta), 0.2, sensing_range=sensing, escape=True)
    sensor = None if sensing == math.inf else Sensor.disc(sensing)
    sim = simulate(
        START, GOAL, obs, 0.6, eta, 0.05, robot_radius=0.2, max_steps=3000, sensor=sensor,
        escape=True,
    )  # fmt: skip
    assert sim.status == "reached" and sim.escapes >= 1
    path, results = drive(controller, START, GOAL, discs(obs), 0.05, moves_of(sim))
    assert_same_rollout(sim, path, results)
    modes = [r.mode for r in results]
    # left the boundary: by the field, or straight for the goal once in reach (homing)
    assert "following" in modes and modes[-1] in ("normal", "homing")
    assert controller.escapes == sim.escapes and controller.mode == modes[-1]


def test_the_plain_controller_is_held_by_the_u_trap_like_simulate() -> None:
    obs = u_trap()
    controller = Controller(TABLE, 0.2, sensing_range=math.inf)  # the paper-case table: no escape
    assert controller.escape is None
    p = controller.params(0.05)
    sim = simulate(START, GOAL, obs, p.lam, p.eta, 0.05, robot_radius=0.2, max_steps=1500)
    assert sim.status == "max_steps"
    path, results = drive(controller, START, GOAL, discs(obs), 0.05, moves_of(sim))
    assert_same_rollout(sim, path, results)
    assert {r.mode for r in results} == {"normal"} and results[-1].escapes == 0


def test_escape_with_a_step_policy_equals_simulate_on_the_u_trap() -> None:
    obs = u_trap()
    policy = StepPolicy.by_clearance(0.02, 0.2, slow_within=1.0)
    controller = Controller(TABLE, 0.2, escape=Escape(window=1.0))
    sim = simulate(
        START, GOAL, obs, 0.5, 1.0, 0.2, robot_radius=0.2, max_steps=3000,
        sensor=Sensor.disc(2.0), levels=TABLE.levels(0.4), policy=policy,
        escape=Escape(window=1.0),
    )  # fmt: skip
    assert sim.status == "reached" and sim.escapes >= 1
    path, results = drive(controller, START, GOAL, discs(obs), policy, moves_of(sim))
    assert_same_rollout(sim, path, results)
    steps = [r.step_size for r in results]
    assert min(steps) < max(steps)  # the policy slowed the robot near the discs


# --- random scenes -------------------------------------------------------------------------

escapes = st.builds(
    Escape,
    window=st.floats(0.2, 2.0),
    progress=st.floats(0.01, 0.3),
    leave=st.floats(0.01, 0.3),
    give_up=st.floats(0.5, 30.0),
    gap=st.floats(0.01, 0.3),
)


@st.composite
def trapped_scenes(draw: st.DrawFn) -> tuple[Any, ...]:
    """A U-trap moved, turned and thinned at random, with random discs around it."""
    angle = draw(st.floats(-math.pi, math.pi))
    shift = np.array([draw(st.floats(-2.0, 2.0)), draw(st.floats(-2.0, 2.0))])
    rot = np.array([[math.cos(angle), -math.sin(angle)], [math.sin(angle), math.cos(angle)]])
    trap = u_trap(radius=draw(st.floats(0.05, 0.15)), spacing=draw(st.floats(0.12, 0.2)))
    trap[:, :2] = trap[:, :2] @ rot.T + shift
    extra = draw(
        st.lists(
            st.tuples(st.floats(-5.0, 5.0), st.floats(-5.0, 5.0), st.floats(0.0, 0.4)),
            max_size=6,
        )
    )
    obstacles = [tuple(r) for r in trap.tolist()] + extra
    start = tuple(
        (rot @ np.array([draw(st.floats(-0.2, 0.4)), draw(st.floats(-0.4, 0.4))])) + shift
    )
    goal = tuple((rot @ np.array([draw(st.floats(2.0, 4.0)), draw(st.floats(-1.5, 1.5))])) + shift)
    return start, goal, obstacles


def clear_start(start: Sequence[float], obstacles: Any, radius: float) -> bool:
    return all(math.hypot(start[0] - x, start[1] - y) - r >= radius for x, y, r in obstacles)


@settings(max_examples=300, deadline=None)
@given(scenes(), st.sampled_from([1.0, 2.0, math.inf]), escapes)
def test_escape_controller_equals_simulate_on_random_scenes(
    scene: tuple[Any, ...], sensing: float, escape: Escape
) -> None:
    start, goal, obstacles, radius, step = scene
    assume(clear_start(start, obstacles, radius))
    controller = Controller(TABLE, radius, sensing_range=sensing, escape=escape)
    p = controller.params(step)
    sensor = None if sensing == math.inf else Sensor.disc(sensing)
    sim = simulate(
        start, goal, obstacles, p.lam, p.eta, step, robot_radius=radius, max_steps=400,
        sensor=sensor, escape=escape,
    )  # fmt: skip
    event(f"simulate: {sim.status}, escapes {'>= 1' if sim.escapes else '0'}")
    path, results = drive(controller, start, goal, discs(obstacles), step, moves_of(sim))
    assert_same_rollout(sim, path, results)


SENSINGS = ["full", "disc", "lidar", "lidar-ahead"]


@settings(max_examples=100, deadline=None)
@given(
    trapped_scenes(),
    st.sampled_from([0.15, 0.2, 0.3]),
    st.sampled_from(SENSINGS),
    st.booleans(),
)
def test_escape_controller_equals_simulate_in_random_traps(
    scene: tuple[Any, ...], radius: float, sensing: str, by_clearance: bool
) -> None:
    """Every sensor, with and without a step policy, where the escape is needed."""
    start, goal, obstacles = scene
    assume(clear_start(start, obstacles, radius))
    step = round(0.25 * radius, 6)
    if sensing == "full":
        controller = Controller(TABLE, radius, sensing_range=math.inf, escape=True)
        sensor, sense = None, discs(obstacles)
    elif sensing == "disc":
        controller = Controller(TABLE, radius, sensing_range=2.0, escape=True)
        sensor, sense = Sensor.disc(2.0), discs(obstacles)
    else:
        sensor = LIDARS[0] if sensing == "lidar" else LIDARS[2]
        controller = Controller(TABLE, radius, sensing_range=sensor.range, escape=True)
        sense = kernel_lidar(obstacles, sensor, controller.reach, via_scan=True)
    if by_clearance:
        policy: float | StepPolicy = StepPolicy.by_clearance(0.1 * radius, radius)
        options: dict[str, Any] = {"levels": TABLE.levels(2 * radius), "policy": policy}
        lam, eta = 0.5, 1.0  # replaced by the levels
    else:
        policy, options = step, {}
        p = controller.params(step)
        lam, eta = p.lam, p.eta
    sim = simulate(
        start, goal, obstacles, lam, eta, step, robot_radius=radius, max_steps=1200,
        sensor=sensor, escape=True, **options,
    )  # fmt: skip
    event(f"{sensing}: {sim.status}, escapes {min(sim.escapes, 3)}")
    path, results = drive(controller, start, goal, sense, policy, moves_of(sim))
    assert_same_rollout(sim, path, results)


@settings(max_examples=150, deadline=None)
@given(scenes(), st.sampled_from([1.0, 2.0]), st.floats(0.2, 2.0), escapes)
def test_escape_with_a_step_policy_equals_simulate_on_random_scenes(
    scene: tuple[Any, ...], sensing: float, slow_within: float, escape: Escape
) -> None:
    start, goal, obstacles, radius, _ = scene
    assume(clear_start(start, obstacles, radius))
    controller = Controller(TABLE, radius, sensing_range=sensing, escape=escape)
    policy = StepPolicy.by_clearance(0.1 * radius, radius, slow_within=slow_within)
    sim = simulate(
        start, goal, obstacles, 0.5, 1.0, radius, robot_radius=radius, max_steps=400,
        sensor=Sensor.disc(sensing), levels=TABLE.levels(2 * radius), policy=policy,
        escape=escape,
    )  # fmt: skip
    event(f"simulate: {sim.status}, escapes {'>= 1' if sim.escapes else '0'}")
    path, results = drive(controller, start, goal, discs(obstacles), policy, moves_of(sim))
    assert_same_rollout(sim, path, results)


# --- lidar -----------------------------------------------------------------------------------


def kernel_lidar(obstacles: Any, sensor: Sensor, reach: float, *, via_scan: bool) -> Sense:
    """The kernel's lidar as a robot would run it: cast, then hits as points in beam order.

    The rays are cast against the true discs with the runtime's own
    ``beam_directions`` and ``lidar_ranges``, no farther than ``min(range,
    reach)`` as the kernel does; a full circle starts at angle 0, a partial scan
    is centred on the heading. ``via_scan`` turns the ranges into points with
    :func:`scan_to_points`, as a robot with a LaserScan would, instead of by hand.
    """
    known = rows(obstacles)
    beams, res = sensor.beams, sensor.resolution
    cast = min(sensor.range, reach)
    full = beams * res >= 2.0 * math.pi * (1.0 - 1e-12)

    def sense(q: tuple[float, float], heading: tuple[float, float]) -> list[Any]:
        direction = math.atan2(heading[1], heading[0])
        start = 0.0 if full else scan_start(direction, beams, res)
        ux, uy, ranges = [0.0] * beams, [0.0] * beams, [0.0] * beams
        beam_directions(start, res, ux, uy)
        lidar_ranges(q[0], q[1], known, len(known), start, res, cast, ux, uy, ranges)
        if via_scan:
            if full:
                return scan_to_points(q[0], q[1], 0.0, 0.0, res, ranges, cast)
            angle_min = -0.5 * (beams - 1) * res  # the scan is centred on the heading
            return scan_to_points(q[0], q[1], direction, angle_min, res, ranges, cast)
        return [(q[0] + t * ux[b], q[1] + t * uy[b]) for b, t in enumerate(ranges) if t <= cast]

    return sense


LIDARS = [
    Sensor.lidar(),  # 360 beams, 1 degree, 12 m: a full circle
    Sensor.lidar(beams=90, resolution=math.radians(4.0), range=1.5),
    Sensor.lidar(beams=181, resolution=math.radians(1.0), range=12.0),  # 181 degrees ahead
    Sensor.lidar(beams=64, resolution=math.radians(2.5), range=1.0),  # 160 degrees, short
]


@settings(max_examples=200, deadline=None)
@given(
    scenes(),
    st.sampled_from(range(len(LIDARS))),
    st.none() | escapes,
    st.booleans(),
    st.sampled_from([math.inf, 12.0]),
)
def test_lidar_controller_equals_simulate_with_a_lidar(
    scene: tuple[Any, ...], which: int, escape: Escape | None, via_scan: bool, sensing: float
) -> None:
    start, goal, obstacles, radius, step = scene
    assume(clear_start(start, obstacles, radius))
    sensor = LIDARS[which]
    controller = Controller(
        TABLE, radius, sensing_range=sensing, escape=escape if escape is not None else False
    )
    p = controller.params(step)
    sim = simulate(
        start, goal, obstacles, p.lam, p.eta, step, robot_radius=radius, max_steps=300,
        sensor=sensor, escape=escape,
    )  # fmt: skip
    event(f"simulate: {sim.status}, escapes {'>= 1' if sim.escapes else '0'}")
    sense = kernel_lidar(obstacles, sensor, controller.reach, via_scan=via_scan)
    path, results = drive(controller, start, goal, sense, step, moves_of(sim))
    assert_same_rollout(sim, path, results)


@pytest.mark.parametrize("which", [0, 2])
def test_lidar_controller_with_the_escape_leaves_the_u_trap_like_simulate(which: int) -> None:
    obs = u_trap()
    sensor = LIDARS[which]
    lidar_table = shipped_table("default-lidar")  # trained with the lidar: a lidar's eta
    controller = Controller(lidar_table, 0.2, sensing_range=sensor.range, escape=True)
    p = controller.params(0.05)
    sim = simulate(
        START, GOAL, obs, p.lam, p.eta, 0.05, robot_radius=0.2, max_steps=3000, sensor=sensor,
        escape=controller.escape, keep=controller.keep,  # the entry's escape and kept clearance
    )  # fmt: skip
    assert sim.status == "reached" and sim.escapes >= 1
    sense = kernel_lidar(obs, sensor, controller.reach, via_scan=True)
    path, results = drive(controller, START, GOAL, sense, 0.05, moves_of(sim))
    assert_same_rollout(sim, path, results)


@pytest.mark.parametrize("bearing", [0.0, 45.0])
def test_lidar_controller_homes_onto_a_goal_by_a_disc_like_simulate(bearing: float) -> None:
    """Issue 17: by a goal 0.26 m from a disc, the escape goes straight for it, in both."""
    from test_escape import goal_by_a_disc

    start, goal, obs = goal_by_a_disc(0.35, 0.26, bearing)
    sensor = Sensor.lidar()
    # a lidar's gains (the shipped lidar table keeps 0.10 m: the goal lies 0.06 m from the
    # disc, where a robot that keeps 0.10 m may not go)
    lidar_table = fixed_table(0.7, 0.003)
    # the escape's defaults (the tables' own gap is smaller)
    controller = Controller(lidar_table, 0.2, sensing_range=sensor.range, escape=Escape())
    sim = simulate(
        start, goal, obs, 0.5, 1.0, 0.05, robot_radius=0.2, max_steps=4000, sensor=sensor,
        escape=controller.escape, levels=lidar_table.levels(0.4), index=True,
        keep=controller.keep,
    )  # fmt: skip
    assert sim.status == "reached"
    sense = kernel_lidar(obs, sensor, controller.reach, via_scan=True)
    path, results = drive(controller, start, goal, sense, 0.05, moves_of(sim))
    assert_same_rollout(sim, path, results)
    modes = [r.mode for r in results]
    assert modes[-1] == "homing"  # the last moves, onto the goal, went straight for it
    # head-on, the disc stops the robot first: it follows the disc's boundary before
    assert ("following" in modes) == (bearing == 0.0)


def test_reach_is_what_the_kernel_casts_to() -> None:
    assert Controller(TABLE, 0.2).reach == 2.0
    assert Controller(TABLE, 0.2, rho0=0.1).reach == 0.2


# --- scan_to_points ----------------------------------------------------------------------------


def test_scan_to_points_against_hand_computed_points() -> None:
    # robot at (1, 2) facing +y; beams at -90, 0, +90, +180 degrees from the heading
    pts = scan_to_points(
        1.0, 2.0, math.pi / 2, -math.pi / 2, math.pi / 2, [1.0, 2.0, 0.5, 3.0], 10.0
    )
    want = [(2.0, 2.0), (1.0, 4.0), (0.5, 2.0), (1.0, -1.0)]
    assert len(pts) == 4
    for (x, y), (wx, wy) in zip(pts, want, strict=True):
        assert x == pytest.approx(wx, abs=1e-12) and y == pytest.approx(wy, abs=1e-12)
    # a 45-degree beam, by hand
    ((x, y),) = scan_to_points(0.0, 0.0, 0.0, math.pi / 4, 0.1, [math.sqrt(2.0)], 5.0)
    assert (x, y) == pytest.approx((1.0, 1.0), abs=1e-12)


def test_scan_to_points_skips_what_is_no_return() -> None:
    ranges = [1.0, math.nan, math.inf, -math.inf, 5.0, 4.0, 0.05, 0.0]
    pts = scan_to_points(0.0, 0.0, 0.0, 0.0, math.pi / 4, ranges, 4.0, range_min=0.1)
    # kept: beam 0 (1 m at 0 deg) and beam 5 (4 m = range_max, at 225 deg), in beam order
    assert pts == [
        (1.0, 0.0),
        (4.0 * math.cos(5 * math.pi / 4), 4.0 * math.sin(5 * math.pi / 4)),
    ]
    # range_min 0 (the default) keeps a 0 m return, at the sensor
    assert scan_to_points(3.0, 4.0, 1.0, 0.0, 0.1, [0.0], 4.0) == [(3.0, 4.0)]
    assert scan_to_points(0.0, 0.0, 0.0, 0.0, 0.1, [], 4.0) == []
    # numpy arrays and integer ranges
    arr = scan_to_points(0.0, 0.0, 0.0, 0.0, math.pi / 2, np.array([1.0, np.nan, 2.0]), 4.0)
    np.testing.assert_allclose(np.array(arr), [[1.0, 0.0], [-2.0, 0.0]], atol=1e-12)
    assert all(type(c) is float for p in arr for c in p)
    assert scan_to_points(0.0, 0.0, 0.0, 0.0, 0.1, [2], 4.0) == [(2.0, 0.0)]


BAD_SCANS = [
    (
        {"ranges": [1.0, 2.0, -0.5]},
        "scan_to_points(): `ranges[2]` must be >= 0 [m] (NaN or inf for no return); got -0.5",
    ),
    ({"ranges": [1.0, "x"]}, "scan_to_points(): `ranges[1]` must be a real number; got 'x'"),
    ({"ranges": [None]}, "scan_to_points(): `ranges[0]` must be a real number; got None"),
    ({"ranges": 3.0}, "scan_to_points(): `ranges` must be a sequence of numbers [m]; got 3.0"),
    ({"ranges": "123"}, "scan_to_points(): `ranges` must be a sequence of numbers [m]; got '123'"),
    ({"x": math.nan}, "scan_to_points(): `x` must be a finite number; got nan"),
    ({"heading": math.inf}, "scan_to_points(): `heading` must be a finite number; got inf"),
    (
        {"angle_increment": "a"},
        "scan_to_points(): `angle_increment` must be a real number; got 'a'",
    ),
    ({"range_max": 0.0}, "scan_to_points(): `range_max` must be a finite number > 0; got 0.0"),
    ({"range_min": -1.0}, "scan_to_points(): `range_min` must be a finite number >= 0; got -1.0"),
    (
        {"range_min": 5.0},
        "scan_to_points(): `range_min` must be <= `range_max`; got range_min 5.0 > range_max 4.0",
    ),
]


@pytest.mark.parametrize(("change", "message"), BAD_SCANS, ids=[b[1][18:50] for b in BAD_SCANS])
def test_scan_to_points_names_bad_input(change: dict[str, Any], message: str) -> None:
    args: dict[str, Any] = {
        "x": 0.0,
        "y": 0.0,
        "heading": 0.0,
        "angle_min": 0.0,
        "angle_increment": 0.1,
        "ranges": [1.0],
        "range_max": 4.0,
    }
    args.update(change)
    with pytest.raises(ValueError) as info:
        scan_to_points(**args)
    assert str(info.value) == message


# --- the table's escape ------------------------------------------------------------------------


def table_with_escape(escape: dict[str, Any] | None, index: int = 1) -> Any:
    doc = TABLE.to_json()
    doc["schema_version"] = SCHEMA_VERSION
    doc["robots"][index]["escape"] = escape
    return load_table(seal_table(doc))


def test_a_table_whose_entry_carries_the_escape_drives_out_of_the_u_trap() -> None:
    obs = u_trap()
    spec = Escape().to_spec().to_json()
    assert spec == {"kind": ESCAPE_KIND, **{k: getattr(Escape(), k) for k in ESCAPE_OPTIONS}}
    table = table_with_escape(spec)  # robots[1]: the 0.4 m robot
    assert table.robots[1].escape == Escape().to_spec()
    assert_schema_valid(table.to_json())
    controller = Controller(table, 0.2)
    assert controller.escape == Escape()
    path, results = drive(controller, START, GOAL, discs(obs), 0.05, 3000)
    assert results[-1].status == "reached" and tuple(path[-1]) == GOAL
    assert results[-1].escapes >= 1 and path[:, 0].max() > 1.0  # round the back wall
    assert "following" in {r.mode for r in results}
    # forced off, the same table's controller stays in the trap
    held = Controller(table, 0.2, escape=False)
    assert held.escape is None
    path, results = drive(held, START, GOAL, discs(obs), 0.05, 1500)
    assert results[-1].status == "moving" and path[:, 0].max() < 1.0
    # the other entries carry no escape: off
    assert Controller(table, 0.15).escape is None
    # the table's options are the escape's
    slow = table_with_escape({"kind": ESCAPE_KIND, "window": 4.0, "gap": 0.05})
    assert Controller(slow, 0.2).escape == Escape(window=4.0, gap=0.05)
    assert Controller(slow, 0.2, escape=True).escape == Escape(window=4.0, gap=0.05)
    assert Controller(slow, 0.2, escape=Escape(window=1.0)).escape == Escape(window=1.0)
    assert Controller(TABLE, 0.2, escape=True).escape == Escape()


def test_an_unknown_escape_kind_is_a_table_error_naming_it() -> None:
    table = table_with_escape({"kind": "virtual-wall", "window": 20}, index=0)
    assert table.robots[0].escape == EscapeSpec("virtual-wall", (("window", 20.0),))
    with pytest.raises(TableError) as info:
        Controller(table, 0.15)
    assert str(info.value) == (
        "Controller(): the table's entry for diameter 0.3 m (robots[0]) asks for the escape "
        "'virtual-wall', which this runtime does not implement: it knows only "
        "'boundary-following' (pass escape=False to drive without an escape)"
    )
    assert info.value.field == "robots[0].escape.kind"
    with pytest.raises(TableError, match="'virtual-wall'"):
        Controller(table, 0.15, escape=True)
    assert Controller(table, 0.15, escape=False).escape is None  # not read
    assert Controller(table, 0.15, escape=Escape()).escape == Escape()
    assert Controller(table, 0.2).escape is None  # other entries are fine


BAD_OPTIONS = [
    (
        {"window": -1.0},
        "robots[1].escape.window",
        "<mapping>: robots[1].escape.window: expected a finite number > 0 [m]; "
        "found -1.0 (a number)",
    ),
    (
        {"gap": 0},
        "robots[1].escape.gap",
        "<mapping>: robots[1].escape.gap: expected a finite number > 0 [m]; found 0 (a number)",
    ),
    (
        {"leave": "far"},
        "robots[1].escape.leave",
        "<mapping>: robots[1].escape.leave: expected a number > 0 [m]; found 'far' (a string)",
    ),
    (
        {"give_up": True},
        "robots[1].escape.give_up",
        "<mapping>: robots[1].escape.give_up: expected a number > 0 [m]; found true (a boolean)",
    ),
    (
        {"wndow": 2.0},
        "robots[1].escape.wndow",
        "<mapping>: robots[1].escape.wndow: expected only the options window, progress, leave, "
        "give_up, gap of the escape 'boundary-following'; found an unknown option",
    ),
]


@pytest.mark.parametrize(
    ("options", "path", "message"), BAD_OPTIONS, ids=[b[1] for b in BAD_OPTIONS]
)
def test_the_loader_checks_the_boundary_following_options(
    options: dict[str, Any], path: str, message: str
) -> None:
    doc = TABLE.to_json()
    doc["robots"][1]["escape"] = {"kind": ESCAPE_KIND, **options}
    doc["content_sha256"] = "0" * 64
    with pytest.raises(TableError) as info:
        load_table(doc)
    assert str(info.value) == message
    assert info.value.field == path


def test_from_spec_and_to_spec() -> None:
    e = Escape(window=1.5, progress=0.2, leave=0.05, give_up=12.0, gap=0.2)
    assert Escape.from_spec(e.to_spec()) == e
    assert Escape.from_spec(EscapeSpec(ESCAPE_KIND)) == Escape()
    with pytest.raises(TableError) as info:
        Escape.from_spec(EscapeSpec("bug2"), field="robots[3].escape", source="t.json")
    assert str(info.value) == (
        "t.json: robots[3].escape.kind: expected the escape kind 'boundary-following', the one "
        "this runtime implements; found 'bug2'"
    )
    assert info.value.field == "robots[3].escape.kind" and info.value.source == "t.json"
    with pytest.raises(TableError, match=r"^escape\.window: expected a finite number > 0 \[m\]"):
        Escape.from_spec(EscapeSpec(ESCAPE_KIND, (("window", math.nan),)))
    # the study's names for them (vopf_study.validation.validate) are these
    assert escape_to_json(e) == e.to_spec().to_json()
    assert escape_from_options(ESCAPE_KIND, {"window": 1.5, "gap": 0.2}) == Escape(
        window=1.5, gap=0.2
    )
    with pytest.raises(ValueError, match="found 'bug2'"):
        escape_from_options("bug2", {})


def test_the_schema_documents_the_escape_with_the_runtime_defaults() -> None:
    schema = table_schema()
    props = schema["$defs"]["boundary_following"]["properties"]
    assert props["kind"] == {"const": ESCAPE_KIND}
    assert sorted(k for k in props if k != "kind") == sorted(ESCAPE_OPTIONS)
    for name in ESCAPE_OPTIONS:
        assert props[name]["default"] == getattr(Escape(), name), name
        assert props[name]["description"].startswith("[m]")
    assert SCHEMA_VERSION == "1.3.0"
    # a 1.0 table still loads, and 1.1 ones with every escape form
    one_o = seal_table({**TABLE.to_json(), "schema_version": "1.0.0"})
    assert load_table(one_o).robots == TABLE.robots
    one_o["robots"][1]["escape"] = Escape().to_spec().to_json()  # 1.0 reserved the object
    assert Controller(load_table(seal_table(one_o)), 0.2).escape == Escape()
    for escape in (None, {"kind": ESCAPE_KIND}, Escape(gap=0.3).to_spec().to_json()):
        doc = table_with_escape(escape).to_json()
        assert doc["schema_version"] == SCHEMA_VERSION
        assert_schema_valid(json.loads(json.dumps(doc)))


# --- state ---------------------------------------------------------------------------------


def test_the_escape_state_resets_on_a_new_goal_after_reaching_and_on_reset() -> None:
    obs = rows(u_trap())
    table = fixed_table(0.6, 1.0)

    def make() -> Controller:
        return Controller(table, 0.2, sensing_range=math.inf, escape=True)

    c, kept = make(), make()
    q = START
    for _ in range(400):  # into the trap and stuck: following the boundary
        kept.step(q, GOAL, obs, 0.05)
        q = c.step(q, GOAL, obs, 0.05).position
        if c.mode == "following":
            break
    assert c.escapes == kept.escapes == 1 and c.mode == kept.mode == "following"
    following = kept.step(q, GOAL, obs, 0.05)
    assert following.mode == "following"
    # reset(): the next step is a fresh controller's
    c.reset()
    assert c.escapes == 0 and c.mode == "normal"
    assert c.step(q, GOAL, obs, 0.05) == make().step(q, GOAL, obs, 0.05) != following
    # a new goal: a fresh state, the result of a fresh controller
    other = (3.0, 0.5)
    assert kept.step(q, other, obs, 0.05) == make().step(q, other, obs, 0.05)
    assert kept.escapes == 0 and kept.mode == "normal"
    # after "reached" the next step starts afresh, even toward the same goal
    d = make()
    _, results = drive(d, START, GOAL, discs(obs), 0.05, 3000)
    assert results[-1].status == "reached" and d.escapes >= 1
    again = d.step(START, GOAL, obs, 0.05)
    assert again.escapes == 0 and again == make().step(START, GOAL, obs, 0.05)


def test_a_step_that_raises_changes_no_state() -> None:
    obs = rows(u_trap())
    c = Controller(TABLE, 0.2, escape=True)
    twin = Controller(TABLE, 0.2, escape=True)
    q = START
    for _ in range(50):
        twin.step(q, GOAL, obs, 0.05)
        q = c.step(q, GOAL, obs, 0.05).position
    with pytest.raises(ValueError):
        c.step(q, (9.0, 9.0), [(1.0, math.nan)], 0.05)
    assert c.step(q, GOAL, obs, 0.05) == twin.step(q, GOAL, obs, 0.05)


def test_step_result_keeps_its_fields_and_adds_mode_and_escapes() -> None:
    res = Controller(TABLE, 0.2).step(START, GOAL, [(1.0, 0.2, 0.1)], 0.1)
    assert res._fields == (
        "position", "lam", "eta", "force", "status", "clearance", "extrapolated", "step_size",
        "mode", "escapes",
    )  # fmt: skip
    assert res.mode == "normal" and res.escapes == 0
    on = Controller(TABLE, 0.2, escape=True).step(START, GOAL, [(1.0, 0.2, 0.1)], 0.1)
    assert on == res  # in normal mode, away from contact, the escape changes nothing


def test_a_bad_escape_argument_raises_value_error() -> None:
    with pytest.raises(ValueError) as info:
        Controller(TABLE, 0.2, escape="on")  # type: ignore[arg-type]
    assert str(info.value) == (
        "Controller(): `escape` must be a vopf_runtime.escape.Escape, True, False or None "
        "(as the table says); got 'on'"
    )


def test_steer_is_the_kernel_state_machine() -> None:
    """The controller's state is the kernel's: STATE_SIZE floats, reset as a rollout does."""
    c = Controller(TABLE, 0.2, escape=True)
    c.step(START, GOAL, [], 0.1)
    state = [0.0] * esc.STATE_SIZE
    esc.reset(state, math.hypot(GOAL[0] - START[0], GOAL[1] - START[1]))
    esc.steer(
        state, Escape().params(0.2), *START, *GOAL, 3.0, 0.0, 0.0, 0.0, math.inf, 0.1, [], 0,
        c.reach,
    )  # fmt: skip
    assert c._state == state


# --- BARN: the deployment setting ------------------------------------------------------------


@pytest.mark.parametrize("sensing", ["disc", "lidar"])
def test_escape_controller_equals_simulate_on_barn_scenes(barn_path: Any, sensing: str) -> None:
    """The default table at 0.4 m, the clearance step policy, the escape on: as ``validate``."""
    from vopf_study.scenes.format import load_scenes

    scenes = load_scenes(barn_path)[:: 200 // 4][:4]
    radius = 0.2
    policy = StepPolicy.by_clearance(0.1 * radius, radius, slow_within=1.0)
    outcomes = []
    for scene in scenes:
        if sensing == "disc":
            sensor = Sensor.disc(2.0)
            controller = Controller(TABLE, radius, sensing_range=2.0, escape=True)
            sense = discs(scene.obstacles)
        else:
            sensor = Sensor.lidar()
            controller = Controller(TABLE, radius, sensing_range=sensor.range, escape=True)
            sense = kernel_lidar(scene.obstacles, sensor, controller.reach, via_scan=True)
        sim = simulate(
            scene.start, scene.goal, scene.obstacle_array(), 0.5, 1.0, radius,
            robot_radius=radius, max_steps=1500, sensor=sensor, escape=True,
            levels=TABLE.levels(2 * radius), policy=policy, index=True,
        )  # fmt: skip
        path, results = drive(controller, scene.start, scene.goal, sense, policy, moves_of(sim))
        assert_same_rollout(sim, path, results)
        outcomes.append((sim.status, sim.escapes))
    assert any(escapes for _, escapes in outcomes), outcomes  # the escape was exercised
