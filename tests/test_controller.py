"""The Controller: the same paths as vopf_study.simulate, sensing, and clear errors."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from hypothesis import assume, event, given, settings
from hypothesis import strategies as st
from strategies import scenes

from vopf_runtime import Controller, TableError, load_table, paper_table, seal_table
from vopf_runtime.law import net_force
from vopf_runtime.policy import StepPolicy, interpolate
from vopf_runtime.sensing import Sensor
from vopf_study import simulate

TABLE = paper_table()  # no escape: the paths are the plain law's


def drive(
    controller: Controller, start: Any, goal: Any, obstacles: Any, step: float, n: int
) -> tuple[np.ndarray, list[str]]:
    q = (float(start[0]), float(start[1]))
    path = [q]
    statuses = []
    for _ in range(n):
        res = controller.step(q, goal, obstacles, step)
        statuses.append(res.status)
        if res.status == "stalled":
            break
        q = res.position
        path.append(q)
        if res.status in ("reached", "stuck"):
            break
    return np.array(path), statuses


@settings(max_examples=250, deadline=None)
@given(scenes(), st.sampled_from([0.5, 1.0, 2.0, 5.0, math.inf]))
def test_controller_paths_equal_simulate_bit_for_bit(
    scene: tuple[Any, ...], sensing: float
) -> None:
    start, goal, obstacles, radius, step = scene
    rho = [math.hypot(start[0] - x, start[1] - y) - r for x, y, r in obstacles]
    assume(not rho or min(rho) >= radius)
    controller = Controller(TABLE, radius, sensing_range=sensing)
    p = controller.params(step)
    # the kernel's disc sensor filters as the controller does; with every obstacle
    # known (sensor None) the field is the same whenever the range is >= rho0 = 2 m
    sensor = None if sensing == math.inf or sensing == 5.0 else Sensor.disc(sensing)
    sim = simulate(
        start, goal, obstacles, p.lam, p.eta, step, robot_radius=radius, max_steps=400,
        sensor=sensor,
    )  # fmt: skip
    moves = sim.path.shape[0] - 1
    event(f"simulate: {sim.status}")
    path, statuses = drive(
        controller,
        start,
        goal,
        obstacles,
        step,
        max(moves, 1) if sim.status != "stalled" else moves + 1,
    )
    n = min(path.shape[0], sim.path.shape[0])
    assert np.array_equal(path[:n], sim.path[:n]), "paths differ"
    if sim.status == "reached":
        assert path.shape[0] == sim.path.shape[0] and statuses[-1] == "reached"
        assert tuple(path[-1]) == (float(goal[0]), float(goal[1]))
    elif sim.status == "stalled":
        assert statuses[-1] == "stalled" and path.shape[0] == sim.path.shape[0]
    elif sim.status == "stuck":  # the same move trips the stuck rule in both
        assert path.shape[0] == sim.path.shape[0] and statuses[-1] == "stuck"
        assert set(statuses[:-1]) <= {"moving"}
    else:  # collision or max_steps: the controller moved along the same path
        assert path.shape[0] == sim.path.shape[0]
        assert set(statuses[:-1]) <= {"moving"}
        # a collision can be the move onto a goal that overlaps an obstacle
        assert statuses[-1] == "moving" or (sim.status == "collision" and statuses[-1] == "reached")


def test_controller_drives_the_figure2_case_like_simulate() -> None:
    c = Controller(TABLE, 0.2)
    p = c.params(0.1)
    assert p.robot_diameter == 0.4
    sim = simulate((0.5, 1.0), (2.0, 1.0), [(1.5, 1.1, 0.0)], p.lam, p.eta, 0.1, robot_radius=0.2)
    assert sim.status == "reached"
    path, statuses = drive(
        c, (0.5, 1.0), (2.0, 1.0), [(1.5, 1.1)], 0.1, 100
    )  # a point, as a lidar hit
    assert np.array_equal(path, sim.path)
    assert statuses[-1] == "reached" and statuses.count("reached") == 1


def test_step_result_fields() -> None:
    c = Controller(TABLE, 0.2)
    obstacles = [(1.0, 0.2, 0.1), (5.0, 5.0, 0.1)]
    res = c.step((0.0, 0.0), (3.0, 0.0), obstacles, 0.1)
    p = TABLE.lookup(0.1, 0.4)
    fx, fy, rho = net_force(0.0, 0.0, 3.0, 0.0, obstacles[:1], p.lam, p.eta, 1.0, 2.0, True)
    assert res.lam == p.lam and res.eta == p.eta and not res.extrapolated
    assert res.force == (fx, fy) and res.clearance == rho
    assert res.status == "moving"
    assert math.hypot(res.position[0], res.position[1]) == pytest.approx(0.1)
    far = c.step((0.0, 0.0), (3.0, 0.0), [], 0.1)
    assert far.clearance == math.inf and far.position == pytest.approx((0.1, 0.0))
    assert c.step((0.0, 0.0), (0.05, 0.0), [], 0.1).status == "reached"
    assert c.step((0.0, 0.0), (3.0, 0.0), [], 5.0).extrapolated
    stall = Controller(TABLE, 0.2, zeta=0.0).step((0.0, 0.0), (3.0, 0.0), [], 0.1)
    assert stall.status == "stalled" and stall.position == (0.0, 0.0)


@settings(max_examples=200, deadline=None)
@given(
    st.sampled_from([0.15, 0.2, 0.27, 0.3, 0.4]),
    st.floats(1e-6, 1.0) | st.integers(1, 3) | st.sampled_from([0.015, 0.02, 0.4]),
)
def test_controller_params_are_the_table_lookup(radius: float, step: float) -> None:
    assert Controller(TABLE, radius).params(step) == TABLE.lookup(step, 2 * radius)


def test_step_size_selects_lam_and_eta_by_interpolation() -> None:
    c = Controller(TABLE, 0.25)
    levels = TABLE.robot(0.5).steps
    a, b = levels[2], levels[3]
    mid = 0.5 * (a.step_size + b.step_size)
    res = c.step((0.0, 0.0), (3.0, 0.0), [(1.0, 0.5)], mid)
    assert res.lam == pytest.approx(0.5 * (a.lam + b.lam))
    assert res.eta == pytest.approx(0.5 * (a.eta + b.eta))


def test_obstacles_beyond_sensing_range_are_ignored() -> None:
    c = Controller(TABLE, 0.2, sensing_range=1.0)
    near = [(0.8, 0.3, 0.1)]
    far = [(1.2, 0.0, 0.1), (0.0, -1.2, 0.0), (3.0, 3.0, 1.0)]  # surfaces at 1.1, 1.2, 3.24 m
    assert c.step((0.0, 0.0), (3.0, 0.0), near + far, 0.1) == c.step(
        (0.0, 0.0), (3.0, 0.0), near, 0.1
    )
    edge = [(1.5, 0.0, 0.5)]  # surface exactly at the range: sensed
    assert c.sense((0.0, 0.0), edge) == [(1.5, 0.0, 0.5)]
    assert c.sense((0.0, 0.0), [(0.5, 0.5)]) == [(0.5, 0.5, 0.0)]
    arr = np.array([[0.5, 0.5, 0.1], [9.0, 9.0, 0.1]])
    assert c.sense((0.0, 0.0), arr) == [(0.5, 0.5, 0.1)]


BAD_STEPS = [
    (
        (math.nan, 0.0),
        (1.0, 1.0),
        [],
        0.1,
        "Controller.step(): `position[0]` must be a finite number; got nan",
    ),
    (
        (0.0, 0.0, 0.0),
        (1.0, 1.0),
        [],
        0.1,
        "Controller.step(): `position` must be a point (x, y) of 2 numbers; got (0.0, 0.0, 0.0)",
    ),
    ((0.0, 0.0), "ab", [], 0.1, "Controller.step(): `goal[0]` must be a real number; got 'a'"),
    (
        (0.0, 0.0),
        (1.0, math.inf),
        [],
        0.1,
        "Controller.step(): `goal[1]` must be a finite number; got inf",
    ),
    (
        (0.0, 0.0),
        (1.0, 1.0),
        [(1.0, 2.0, 3.0, 4.0)],
        0.1,
        "Controller.step(): `obstacles[0]` must be (x, y) or (x, y, radius); got 4 values",
    ),
    (
        (0.0, 0.0),
        (1.0, 1.0),
        [(1.0, 1.0), (1.0, math.nan)],
        0.1,
        "Controller.step(): `obstacles[1][1]` must be a finite number; got nan",
    ),
    (
        (0.0, 0.0),
        (1.0, 1.0),
        [(1.0, 1.0, -0.1)],
        0.1,
        "Controller.step(): `obstacles[0]` radius must be >= 0 [m]; got -0.1",
    ),
    (
        (0.0, 0.0),
        (1.0, 1.0),
        [(1.0, "y")],
        0.1,
        "Controller.step(): `obstacles[0][1]` must be a real number; got 'y'",
    ),
    (
        (0.0, 0.0),
        (1.0, 1.0),
        [1.0],
        0.1,
        "Controller.step(): `obstacles[0]` must be (x, y) or (x, y, radius); got 1.0",
    ),
    (
        (0.0, 0.0),
        (1.0, 1.0),
        None,
        0.1,
        "Controller.step(): `obstacles` must be a sequence of (x, y) points or "
        "(x, y, radius) discs; got None",
    ),
    (
        (0.0, 0.0),
        (1.0, 1.0),
        [],
        0.0,
        "Controller.step(): `step_size` must be a finite number > 0 [m] or a StepPolicy; got 0.0",
    ),
    (
        (0.0, 0.0),
        (1.0, 1.0),
        [],
        math.nan,
        "Controller.step(): `step_size` must be a finite number > 0 [m] or a StepPolicy; got nan",
    ),
    (
        (0.0, 0.0),
        (1.0, 1.0),
        [],
        -0.1,
        "Controller.step(): `step_size` must be a finite number > 0 [m] or a StepPolicy; got -0.1",
    ),
    (
        (0.0, 0.0),
        (1.0, 1.0),
        [(1e308, 1e308, 0.0)],
        0.1,
        "Controller.step(): `obstacles[0]` is too far away to compute with: (1e+308, 1e+308, 0.0)",
    ),
]


@pytest.mark.parametrize(
    ("position", "goal", "obstacles", "step", "message"),
    BAD_STEPS,
    ids=[b[4][19:60] for b in BAD_STEPS],
)
def test_bad_step_input_raises_value_error_naming_it(
    position: Any, goal: Any, obstacles: Any, step: Any, message: str
) -> None:
    c = Controller(TABLE, 0.2)
    with pytest.raises(ValueError) as info:
        c.step(position, goal, obstacles, step)
    assert str(info.value) == message


def test_obstacles_from_any_iterable_and_mixed_rows() -> None:
    c = Controller(TABLE, 0.2)
    rows = [(1.0, 0.5, 0.1), [0.5, -0.4], (0.9, 0.0, 0.0)]
    want = c.step((0.0, 0.0), (3.0, 0.0), [(1.0, 0.5, 0.1), (0.5, -0.4, 0.0), (0.9, 0.0, 0.0)], 0.1)
    assert c.step((0.0, 0.0), (3.0, 0.0), iter(rows), 0.1) == want
    assert c.step((0.0, 0.0), (3.0, 0.0), (r for r in rows), 0.1) == want
    assert c.step((0.0, 0.0), (3.0, 0.0), tuple(rows), 0.1) == want
    bad = (r for r in [*rows, (1.0, math.inf)])  # the careful pass sees the same rows again
    with pytest.raises(ValueError, match=r"`obstacles\[3\]\[1\]` must be a finite number; got inf"):
        c.step((0.0, 0.0), (3.0, 0.0), bad, 0.1)


def test_numbers_of_other_types_are_accepted() -> None:
    c = Controller(TABLE, 0.2)
    a = c.step(np.array([0.0, 0.0]), [3, 0], np.array([[1.0, 0.5, 0.1]]), np.float64(0.1))
    b = c.step((0.0, 0.0), (3.0, 0.0), [(1.0, 0.5, 0.1)], 0.1)
    assert a == b


BAD_CONTROLLERS = [
    (
        {"table": "default"},
        "Controller(): `table` must be a ParameterTable (see vopf_runtime.load_table); got str",
    ),
    ({"robot_radius": -0.2}, "Controller(): `robot_radius` must be a finite number > 0; got -0.2"),
    ({"robot_radius": math.nan}, "Controller(): `robot_radius` must be a finite number; got nan"),
    ({"sensing_range": 0.0}, "Controller(): `sensing_range` must be a number > 0 [m]; got 0.0"),
    (
        {"sensing_range": math.nan},
        "Controller(): `sensing_range` must be a number > 0 [m]; got nan",
    ),
    ({"zeta": -1.0}, "Controller(): `zeta` must be a finite number >= 0; got -1.0"),
    ({"rho0": 0.0}, "Controller(): `rho0` must be a finite number > 0; got 0.0"),
]


@pytest.mark.parametrize(
    ("kwargs", "message"), BAD_CONTROLLERS, ids=[b[1][14:40] for b in BAD_CONTROLLERS]
)
def test_bad_construction_raises_value_error(kwargs: dict[str, Any], message: str) -> None:
    args = {"table": TABLE, "robot_radius": 0.2, **kwargs}
    table = args.pop("table")
    radius = args.pop("robot_radius")
    with pytest.raises(ValueError) as info:
        Controller(table, radius, **args)
    assert str(info.value) == message


def test_robot_larger_than_every_entry_is_a_table_error() -> None:
    with pytest.raises(TableError, match=r"no robot entry with a diameter >= 1\.0 m"):
        Controller(TABLE, 0.5)
    c = Controller(TABLE, 0.17)  # 0.34 m: the 0.4 m entry, the nearest no smaller
    assert c.entry.robot_diameter == 0.4


def test_an_entry_asking_for_an_unknown_escape_is_refused() -> None:
    doc = TABLE.to_json()
    doc["robots"][0]["escape"] = {"kind": "virtual-wall", "window": 20}
    table = load_table(seal_table(doc))
    assert table.robots[0].escape is not None and table.robots[0].escape.kind == "virtual-wall"
    with pytest.raises(
        TableError,
        match="asks for the escape 'virtual-wall', which this runtime does not implement",
    ):
        Controller(table, 0.15)
    Controller(table, 0.2)  # other entries are fine (tests/test_controller_escape.py: more)


finite_coords = st.floats(-1e6, 1e6, allow_nan=False)
junk = st.one_of(
    st.none(),
    st.booleans(),
    st.text(max_size=3),
    st.floats(),
    st.integers(-5, 5),
    st.lists(st.floats(), max_size=4),
    st.dictionaries(st.text(max_size=2), st.floats(), max_size=2),
)


@settings(max_examples=300, deadline=None)
@given(
    st.tuples(finite_coords, finite_coords),
    st.tuples(finite_coords, finite_coords),
    st.lists(
        st.tuples(finite_coords, finite_coords, st.floats(0.0, 10.0))
        | st.tuples(finite_coords, finite_coords),
        max_size=30,
    ),
    st.floats(1e-9, 100.0),
)
def test_valid_input_gives_finite_results(
    position: Any, goal: Any, obstacles: Any, step: float
) -> None:
    r = Controller(TABLE, 0.2, sensing_range=math.inf).step(position, goal, obstacles, step)
    assert all(math.isfinite(v) for v in (*r.position, *r.force, r.lam, r.eta))
    assert r.status in ("moving", "reached", "stalled")


@settings(max_examples=300, deadline=None)
@given(
    st.one_of(junk, st.tuples(finite_coords, finite_coords)),
    st.one_of(junk, st.tuples(finite_coords, finite_coords)),
    st.one_of(
        junk,
        st.lists(st.one_of(junk, st.tuples(st.floats(), st.floats(), st.floats())), max_size=5),
    ),
    st.one_of(junk, st.floats(1e-3, 1.0)),
)
def test_any_input_gives_a_result_or_a_value_error(
    position: Any, goal: Any, obstacles: Any, step: Any
) -> None:
    c = Controller(TABLE, 0.2)
    try:
        r = c.step(position, goal, obstacles, step)
    except ValueError as exc:
        assert str(exc).startswith("Controller.step(): `")
        return
    assert all(math.isfinite(v) for v in (*r.position, r.lam, r.eta))


# --- variable step sizes: the table's interpolation in the kernel and in the controller ---


@settings(max_examples=300, deadline=None)
@given(st.sampled_from(TABLE.diameters), st.floats(1e-4, 1.0) | st.sampled_from([0.015, 0.4]))
def test_lookup_is_policy_interpolate_bit_for_bit(diameter: float, step: float) -> None:
    levels = TABLE.levels(diameter)
    p = TABLE.lookup(step, diameter)
    assert (p.lam, p.eta, p.extrapolated) == interpolate(levels, len(levels), step)


def drive_with_policy(
    controller: Controller, start: Any, goal: Any, obstacles: Any, policy: StepPolicy, n: int
) -> tuple[np.ndarray, list[float]]:
    q = (float(start[0]), float(start[1]))
    path, steps = [q], []
    for _ in range(n):
        res = controller.step(q, goal, obstacles, policy)
        if res.status == "stalled":
            break
        q = res.position
        path.append(q)
        steps.append(res.step_size)
        if res.status == "reached":
            break
    return np.array(path), steps


@settings(max_examples=150, deadline=None)
@given(scenes(), st.sampled_from([1.0, 2.0]), st.floats(0.2, 2.0))
def test_variable_step_controller_equals_simulate_with_levels_and_policy(
    scene: tuple[Any, ...], sensing: float, slow_within: float
) -> None:
    """A clearance-driven step and the table's (lam, eta) at each move: the kernel's path."""
    start, goal, obstacles, radius, _ = scene
    rho = [math.hypot(start[0] - x, start[1] - y) - r for x, y, r in obstacles]
    assume(not rho or min(rho) >= radius)
    controller = Controller(TABLE, radius, sensing_range=sensing)
    policy = StepPolicy.by_clearance(0.1 * radius, radius, slow_within=slow_within)
    sim = simulate(
        start, goal, obstacles, 0.5, 1.0, radius, robot_radius=radius, max_steps=400,
        sensor=Sensor.disc(sensing), levels=TABLE.levels(2 * radius), policy=policy,
    )  # fmt: skip
    event(f"simulate: {sim.status}")
    moves = sim.path.shape[0] - 1
    path, _ = drive_with_policy(controller, start, goal, obstacles, policy, max(moves, 1))
    n = min(path.shape[0], sim.path.shape[0])
    assert n == sim.path.shape[0] or sim.status == "stalled"
    assert np.array_equal(path[:n], sim.path[:n])


def test_variable_step_on_the_figure2_case() -> None:
    c = Controller(TABLE, 0.2)
    policy = StepPolicy.by_clearance(0.02, 0.2, slow_within=1.0)
    path, steps = drive_with_policy(c, (0.5, 1.0), (2.0, 1.0), [(1.5, 1.1)], policy, 300)
    assert tuple(path[-1]) == (2.0, 1.0)
    assert min(steps) < 0.1 < max(steps)  # slower near the obstacle
    sim = simulate(
        (0.5, 1.0), (2.0, 1.0), [(1.5, 1.1, 0.0)], 0.5, 1.0, 0.2, robot_radius=0.2,
        sensor=Sensor.disc(2.0), levels=TABLE.levels(0.4), policy=policy,
    )  # fmt: skip
    assert sim.status == "reached" and np.array_equal(path, sim.path)
