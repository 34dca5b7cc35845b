"""The unicycle (issue 13): a robot with a heading that tracks the field's targets.

The integrator is the exact arc; every command keeps the limits; the kernel and a
plain-Python loop around ``Controller.command`` give the same paths bit for bit,
with disc and lidar sensing, the escape, noise and ``keep``; bad limits are refused
with one clear message each. The holonomic default is the existing suites'.
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from test_controller_escape import fixed_table
from test_escape import u_trap
from test_noise_rollout import GOAL, START, NoisySensor, R, field_scene

from vopf_runtime import Controller, TableError, dump_table, load_table
from vopf_runtime.escape import Escape
from vopf_runtime.kinematics import (
    ARC_ROOM,
    ARC_SPARE,
    BISECTIONS,
    CREEP,
    DEPTH,
    Unicycle,
    headway,
    integrate,
    leash,
    stopping_distance,
    stopping_speed,
    track,
    wrap,
)
from vopf_runtime.noise import Noise
from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import Sensor
from vopf_study import Scene, evaluate_batch, simulate

LIDAR = Sensor.lidar(beams=120, resolution=math.radians(3.0), range=4.0)
ROBOT = Unicycle()  # issue 13's limits: 2 m/s, 3 rad/s, 2 m/s^2, 6 rad/s^2, 0.1 s
SLOW = StepPolicy.by_clearance(0.02, 0.2, 1.0)  # [m] per period: 0.2 to 2 m/s
ESCAPE = Escape().to_spec().to_json()


def drive_unicycle(
    controller: Controller,
    obstacles: Any,
    sensor: Sensor,
    model: Noise,
    moves: int,
    speed: StepPolicy | None = None,
) -> tuple[np.ndarray, list[tuple[float, float]]]:
    """The kernel's unicycle loop in plain Python around ``Controller.command``: the true
    path (start first, one position per period) and the commands."""
    kin = controller.kinematics
    assert kin is not None
    eyes = NoisySensor(obstacles, sensor, model, controller.reach)
    q, g = START, GOAL
    theta = math.atan2(g[1] - q[1], g[0] - q[0])  # the kernel's: facing the goal, at rest
    path = [q]
    commands = []
    for k in range(moves):
        b = eyes.believed(q, k)
        out = controller.command((b[0], b[1], theta), g, eyes.sense(q, b, k), speed)
        if out.result.status == "stalled":
            break
        commands.append((out.v, out.omega))
        x, y, theta = integrate(q[0], q[1], theta, out.v, out.omega, kin.dt)
        q = (x, y)
        path.append(q)
        if out.result.status == "reached":
            break
    return np.array(path), commands


def exact_arc(x: float, y: float, theta: float, v: float, omega: float, dt: float) -> Any:
    """The textbook closed form of the unicycle's arc (omega != 0)."""
    return (
        x + v / omega * (math.sin(theta + omega * dt) - math.sin(theta)),
        y - v / omega * (math.cos(theta + omega * dt) - math.cos(theta)),
        theta + omega * dt,
    )


@pytest.mark.parametrize("omega", [3.0, -2.5, 0.7, -0.01, 1e-3])
@pytest.mark.parametrize("theta", [0.0, 1.2, -2.9, math.pi - 1e-3])
def test_the_integrator_is_the_exact_arc(omega: float, theta: float) -> None:
    x, y, th = integrate(0.3, -1.1, theta, 1.7, omega, 0.1)
    ex, ey, eth = exact_arc(0.3, -1.1, theta, 1.7, omega, 0.1)
    assert x == pytest.approx(ex, abs=1e-12) and y == pytest.approx(ey, abs=1e-12)
    assert th == pytest.approx(wrap(eth), abs=1e-12) and -math.pi <= th < math.pi
    # the arc keeps its chord: |displacement| = 2 v/omega sin(omega dt / 2)
    chord = 2.0 * 1.7 / abs(omega) * math.sin(abs(omega) * 0.05)
    assert math.hypot(x - 0.3, y + 1.1) == pytest.approx(chord, rel=1e-12)


def test_the_integrator_is_continuous_into_the_straight_line() -> None:
    straight = integrate(0.3, -1.1, 0.8, 1.7, 0.0, 0.1)
    assert straight == (0.3 + 0.17 * math.cos(0.8), -1.1 + 0.17 * math.sin(0.8), 0.8)
    for omega in (1e-12, -1e-9, 1e-6, 1.9e-3, 2.1e-3):  # either side of the series' switch
        x, y, _ = integrate(0.3, -1.1, 0.8, 1.7, omega, 0.1)
        # the arc bends by v dt^2 omega / 2 sideways from the straight line
        bend = 0.17 * 0.1 * abs(omega) / 2.0
        assert math.hypot(x - straight[0], y - straight[1]) == pytest.approx(bend, rel=1e-3)
        if omega >= 1e-3:  # below, the textbook form loses digits to cancellation
            ex, ey, _ = exact_arc(0.3, -1.1, 0.8, 1.7, omega, 0.1)
            assert x == pytest.approx(ex, abs=1e-11) and y == pytest.approx(ey, abs=1e-11)


NOTHING: list[tuple[float, float, float]] = []


def test_the_tracking_rule() -> None:
    kin = (ROBOT.v_max, ROBOT.omega_max, ROBOT.a_max, ROBOT.alpha_max, ROBOT.dt)
    free = (math.inf, NOTHING, 0, 0.2)  # nothing sensed
    # ahead, at rest: full acceleration, no turn
    assert track(0, 0, 0.0, 1, 0, 5, 0, 0.0, 0.0, 2.0, *kin, *free) == (0.2, 0.0)
    # behind: turn in place, at the turn acceleration's rate
    v, w = track(0, 0, 0.0, -1, 0.001, 5, 0, 0.0, 0.0, 2.0, *kin, *free)
    assert v == 0.0 and w == pytest.approx(0.6)
    # braking for the goal: no faster than sqrt(2 a_max d)
    v, _ = track(0, 0, 0.0, 0.1, 0, 0.1, 0, 2.0, 0.0, 2.0, *kin, *free)
    assert v == pytest.approx(max(2.0 - 0.2, math.sqrt(0.4)))
    # the turn rate never overshoots: at most half the error per period
    v, w = track(0, 0, 0.0, 1, 0.01, 5, 0, 1.0, 0.5, 2.0, *kin, *free)
    assert 0.0 < w <= 0.5 * math.atan2(0.01, 1) / 0.1 + 1e-12 or w == pytest.approx(0.5 - 0.6)


def test_stopping_speed_stops_within_the_room() -> None:
    for room in (0.004, 0.01, 0.3, 0.77, 1.0, 4.0):
        v = stopping_speed(room, 2.0, 0.1)
        assert stopping_distance(v, 2.0, 0.1) == pytest.approx(room, rel=1e-12)
        # the discrete stop (v for one period, then v - a dt, ...) fits in the room
        travel, u = 0.0, v
        while u > 0.0:
            travel += u * 0.1
            u -= 0.2
        assert travel <= room + 1e-12
        assert travel >= room - 0.2 * 0.1 / 8 - 1e-12  # and wastes at most a dt^2 / 8
    assert stopping_speed(0.0, 2.0, 0.1) == 0.0 and stopping_speed(-1.0, 2.0, 0.1) == 0.0
    assert stopping_speed(math.inf, 2.0, 0.1) == math.inf


def _sampled_headway(theta: float, kappa: float, obstacles: list, radius: float) -> float:
    """The first arc length, on a 1e-4 m grid, where the disc overlaps an obstacle."""
    for k in range(1, 40001):
        s = k * 1e-4
        if abs(kappa) < 1e-12:
            fx, fy = s, 0.0
        else:
            fx, fy = math.sin(kappa * s) / kappa, (1 - math.cos(kappa * s)) / kappa
        x = fx * math.cos(theta) - fy * math.sin(theta)
        y = fx * math.sin(theta) + fy * math.cos(theta)
        if any(math.hypot(x - ox, y - oy) - r < radius for ox, oy, r in obstacles):
            return s
    return math.inf


@pytest.mark.parametrize("kappa", [0.0, 0.5, -0.5, 2.0, -3.0])
@pytest.mark.parametrize("theta", [0.0, 1.0, -2.5])
def test_headway_is_the_first_contact_along_the_arc(kappa: float, theta: float) -> None:
    rng = np.random.default_rng(int(10 * kappa + theta * 7) % 2**32)
    obstacles = [
        (float(x), float(y), float(r))
        for x, y, r in zip(
            rng.uniform(-2, 2, 12), rng.uniform(-2, 2, 12), rng.uniform(0.0, 0.3, 12), strict=True
        )
        if math.hypot(x, y) - r > 0.25
    ]
    got = headway(0.0, 0.0, theta, kappa, obstacles, len(obstacles), 0.2, 4.0)
    want = min(_sampled_headway(theta, kappa, obstacles, 0.2), 4.0)
    assert got == pytest.approx(want, abs=2e-4)


def test_headway_of_an_obstacle_overlapped_already() -> None:
    inside = [(0.1, 0.0, 0.05)]  # 0.05 m from the centre of a 0.2 m disc
    assert headway(0.0, 0.0, 0.0, 0.0, inside, 1, 0.2, 3.0) == 0.0  # heading into it
    assert headway(0.0, 0.0, math.pi, 0.0, inside, 1, 0.2, 3.0) == 3.0  # heading away


def test_track_brakes_for_what_lies_ahead() -> None:
    kin = (ROBOT.v_max, ROBOT.omega_max, ROBOT.a_max, ROBOT.alpha_max, ROBOT.dt)
    tol = ROBOT.a_max * ROBOT.dt / 2**BISECTIONS  # the bisection's resolution [m/s]
    wall = [(1.0 + 0.2, 0.0, 0.0)]  # a point 1.2 m ahead: 1.0 m of room for a 0.2 m disc
    # at 2 m/s toward it: needs 0.1 + 1.0 m to stop, so the speed drops to what stops in
    # the gap (1.0 m), by at most a dt
    v, _ = track(0, 0, 0.0, 0.2, 0, 5, 0, 2.0, 0.0, 2.0, *kin, 1.2, wall, 1, 0.2)
    assert stopping_speed(1.0, 2.0, 0.1) - tol <= v <= stopping_speed(1.0, 2.0, 0.1)
    assert 1.8 < v < 2.0
    # beside a wall 0.05 m off, the target 0.2 m ahead along it: the gap allows 0.35
    # m/s; its arc runs clear beside the wall, ARC_ROOM of room: faster than the gap
    side = [(x / 20, 0.25, 0.0) for x in range(-10, 40)]
    v, _ = track(0, 0, 0.0, 0.2, 0, 5, 0, 1.5, 0.0, 2.0, *kin, 0.25, side, len(side), 0.2)
    fits = stopping_speed(ARC_ROOM, 2.0, 0.1)  # 1.45 m/s
    # (from 1.5 m/s the bisection spans v - a dt .. v + a dt: twice the resolution)
    assert fits - 2 * tol <= v <= fits and v > stopping_speed(0.05, 2, 0.1)
    v, _ = track(0, 0, 0.0, 0.2, 0, 5, 0, 0.5, 0.0, 2.0, *kin, 0.25, side, len(side), 0.2)
    assert v == pytest.approx(0.7)  # stops within ARC_ROOM: it speeds up by a dt
    # turning toward the wall, its arc meets it: slower than along it
    along, _ = track(0, 0, 0.0, 0.2, 0, 5, 0, 1.0, 0.0, 2.0, *kin, 0.25, side, len(side), 0.2)
    assert along == pytest.approx(1.2)  # along the wall from 1 m/s: speeds up by a dt
    v, w = track(0, 0, 0.0, 0.2, 0.05, 5, 0, 1.0, 1.0, 2.0, *kin, 0.25, side, len(side), 0.2)
    assert w > 0.0 and v < along - tol
    assert stopping_distance(v, 2.0, 0.1) <= max(
        0.05, headway(0, 0, 0.0, w / v, side, len(side), 0.2 + ARC_SPARE, 3.0)
    )
    # a tight passage, 1 mm each side: no gap; it creeps toward a target CREEP ahead at
    # a dt, its own disc's arc clear that far; one nearer than that stops it until the
    # target moves on
    lane = [(x / 10, side * 0.201, 0.0) for x in range(-5, 20) for side in (-1, 1)]
    v, _ = track(0, 0, 0.0, CREEP, 0, 5, 0, 0.0, 0.0, 2.0, *kin, 0.201, lane, len(lane), 0.2)
    assert v == pytest.approx(ROBOT.a_max * ROBOT.dt)
    v, _ = track(0, 0, 0.0, 0.02, 0, 5, 0, 0.0, 0.0, 2.0, *kin, 0.201, lane, len(lane), 0.2)
    assert v == 0.0


def test_the_robot_never_runs_faster_than_the_arc_through_its_target() -> None:
    """A target a few centimetres off and nearly abeam (the leader at a local minimum):
    the speed is at most omega_max d / (2 |sin e|), the arc through the target at the
    largest turn rate; without that cap the robot circled such targets."""
    kin = (ROBOT.v_max, ROBOT.omega_max, ROBOT.a_max, ROBOT.alpha_max, ROBOT.dt)
    free = (math.inf, NOTHING, 0, 0.2)
    tx, ty = 0.03, 0.09
    d, e = math.hypot(tx, ty), math.atan2(ty, tx)
    arc = ROBOT.omega_max * d / (2.0 * math.sin(e))
    assert arc == pytest.approx(0.15, abs=0.001)
    v, w = track(0, 0, 0.0, tx, ty, 5, 0, 0.2, 0.0, 2.0, *kin, *free)
    assert v == pytest.approx(arc, rel=1e-12)  # cos e and d / dt alone allow 0.30 m/s
    assert w == pytest.approx(ROBOT.alpha_max * ROBOT.dt)
    # far ahead, nearly straight, the cap does not bind: full acceleration
    assert track(0, 0, 0.0, 1.0, 0.01, 5, 0, 1.0, 0.0, 2.0, *kin, *free)[0] == pytest.approx(1.2)
    # the target held there, the robot comes closer at every period instead of circling
    q, v, w = (0.0, 0.0, 0.0), 0.2, 0.0
    gaps = []
    for _ in range(12):
        v, w = track(*q, tx, ty, 5, 0, v, w, 2.0, *kin, *free)
        q = integrate(*q, v, w, ROBOT.dt)
        gaps.append(math.hypot(q[0] - tx, q[1] - ty))
    assert all(b < a for a, b in itertools.pairwise(gaps)) and gaps[-1] < 0.025


def test_a_robot_at_rest_against_a_wall_turns_off_it_and_moves_on() -> None:
    """At rest, the straight way to a target ahead cut by a surface 4 mm off ahead-left:
    it turns right in place (by the heading rule, toward CLEAR_TURN past abeam), then
    moves on and reaches the target, never touching the surface. The rule before it
    stood there, its heading error already 0."""
    kin = (ROBOT.v_max, ROBOT.omega_max, ROBOT.a_max, ROBOT.alpha_max, ROBOT.dt)
    wall = [(0.06, 0.195, 0.0)]
    clear = math.hypot(0.06, 0.195)
    assert headway(0, 0, 0.0, 0.0, wall, 1, 0.2, 1.0) < stopping_distance(0.2, 2.0, 0.1)
    v, w = track(0, 0, 0.0, 0.3, 0.0, 5, 0, 0.0, 0.0, 2.0, *kin, clear, wall, 1, 0.2)
    assert (v, w) == (0.0, pytest.approx(-ROBOT.alpha_max * ROBOT.dt))
    # the target behind: it turns toward it, whatever the surface ahead
    v, w = track(0, 0, 0.0, -0.3, -0.01, 5, 0, 0.0, 0.0, 2.0, *kin, clear, wall, 1, 0.2)
    assert v == 0.0 and w < 0.0
    v, w = track(0, 0, 0.0, -0.3, 0.01, 5, 0, 0.0, 0.0, 2.0, *kin, clear, wall, 1, 0.2)
    assert v == 0.0 and w > 0.0
    q, v, w = (0.0, 0.0, 0.0), 0.0, 0.0
    started = None
    for k in range(30):
        clear = math.hypot(q[0] - 0.06, q[1] - 0.195)
        assert clear > 0.2
        v, w = track(*q, 0.3, 0.0, 5, 0, v, w, 2.0, *kin, clear, wall, 1, 0.2)
        if v > 0.0 and started is None:
            started = k
        q = integrate(*q, v, w, ROBOT.dt)
        if math.hypot(q[0] - 0.3, q[1]) < 0.03:
            break
    assert started == 2 and math.hypot(q[0] - 0.3, q[1]) < 0.03 and k < 10
    # where the arc toward a target ahead-left cuts a surface 0.5 mm off that the
    # straight line clears, it starts straight ahead instead of turning first
    wall = [(0.02, 0.2005, 0.0)]
    clear = math.hypot(0.02, 0.2005)
    v, w = track(0, 0, 0.0, 0.3, 0.1, 5, 0, 0.0, 0.0, 2.0, *kin, clear, wall, 1, 0.2)
    assert (v, w) == (pytest.approx(ROBOT.a_max * ROBOT.dt), 0.0)
    kappa = ROBOT.alpha_max * ROBOT.dt / v  # the arc it asked for: 0.6 rad/s at 0.2 m/s
    assert headway(0, 0, 0.0, kappa, wall, 1, 0.2 + ARC_SPARE, 1.0) < stopping_distance(v, 2, 0.1)


def test_headway_lets_a_disc_run_beside_what_it_overlaps_by_less_than_depth() -> None:
    beside = [(0.0, 0.2 - DEPTH / 2, 0.0)]  # overlapped by DEPTH / 2, abeam
    assert headway(0.0, 0.0, 0.0, 0.0, beside, 1, 0.2, 3.0) == 3.0
    # one ahead of it, overlapped by less than DEPTH: it meets it as a disc DEPTH smaller
    near = [(0.1, 0.17, 0.0)]
    assert math.hypot(0.1, 0.17) > 0.2 - DEPTH
    for kappa in (0.0, 2.0, -2.0):
        room = headway(0.0, 0.0, 0.0, kappa, near, 1, 0.2, 3.0)
        assert room == headway(0.0, 0.0, 0.0, kappa, near, 1, 0.2 - DEPTH, 3.0)
    assert 0.0 < headway(0.0, 0.0, 0.0, 0.0, near, 1, 0.2, 3.0) < 0.1
    ahead = [(0.2 - 2 * DEPTH, 0.0, 0.0)]  # overlapped deeper than DEPTH, ahead
    assert headway(0.0, 0.0, 0.0, 0.0, ahead, 1, 0.2, 3.0) == 0.0
    assert headway(0.0, 0.0, math.pi, 0.0, ahead, 1, 0.2, 3.0) == 3.0


def test_the_leash_grows_with_the_speed() -> None:
    assert leash(0.02, 0.0) == 0.1  # at rest: 0.1 m
    assert leash(0.02, 1.0) == pytest.approx(0.4)  # 0.4 s at 1 m/s
    assert leash(0.5, 1.0) == 0.5  # never shorter than the step


def test_the_robot_can_always_brake_before_what_it_senses() -> None:
    """Driving straight at a wall from rest at full throttle, on the kernel's rule alone:
    it stops clear of it, the stop at most a period's travel short of contact, and
    never touches it (turning off it, then creeping along it, toward a target behind
    it)."""
    kin = ROBOT
    wall = [(3.0, y / 10, 0.05) for y in range(-10, 11)]
    x, y, th, v, w = 0.0, 0.0, 0.0, 0.0, 0.0
    stop = None
    for _ in range(200):
        clear = min(math.hypot(ox - x, oy - y) - r for ox, oy, r in wall)
        v, w = track(x, y, th, 10.0, 0.0, 10.0, 0.0, v, w, 2.0, kin.v_max, kin.omega_max,
                     kin.a_max, kin.alpha_max, kin.dt, clear, wall, len(wall), 0.2)  # fmt: skip
        x, y, th = integrate(x, y, th, v, w, kin.dt)
        assert min(math.hypot(ox - x, oy - y) - r for ox, oy, r in wall) >= 0.2
        if v == 0.0 and stop is None:
            stop = x
    assert stop is not None and 3.0 - 0.05 - 0.2 - stop < 0.25


def assert_within_limits(commands: list[tuple[float, float]], kin: Unicycle) -> None:
    v = np.array([0.0] + [c[0] for c in commands])
    w = np.array([0.0] + [c[1] for c in commands])
    tol = 1e-12
    assert np.all(v >= 0.0) and np.all(v <= kin.v_max)
    assert np.all(np.abs(w) <= kin.omega_max)
    assert np.all(np.abs(np.diff(v)) / kin.dt <= kin.a_max * (1 + tol))
    assert np.all(np.abs(np.diff(w)) / kin.dt <= kin.alpha_max * (1 + tol))


CASES = [
    ("field", "disc", False, Noise(), None),
    ("field", "lidar", False, Noise(), SLOW),
    ("u", "disc", True, Noise(), SLOW),
    ("u", "lidar", True, Noise(), None),
    ("u", "lidar", True, Noise(), StepPolicy.constant(0.1)),
    ("u", "disc", True, Noise(range_sigma=0.02, dropout=0.02, pose_sigma=0.01, seed=11), SLOW),
    ("field", "lidar", True, Noise(range_sigma=0.02, dropout=0.02, pose_sigma=0.01, seed=11), None),
]


@pytest.mark.parametrize(("scene", "sensor", "escape", "model", "speed"), CASES, ids=str)
def test_the_controller_commanding_a_unicycle_follows_the_kernel(
    scene: str, sensor: str, escape: bool, model: Noise, speed: StepPolicy | None
) -> None:
    obs = u_trap() if scene == "u" else field_scene()
    sense = LIDAR if sensor == "lidar" else Sensor.disc(2.0)
    eta = 0.1 if sensor == "lidar" else 1.0
    cruising = ROBOT.v_max * ROBOT.dt if speed is None else speed.fastest  # None: at v_max
    sim = simulate(START, GOAL, obs, 0.6, eta, cruising, robot_radius=R, max_steps=1500,
                   sensor=sense, escape=escape, noise=model, kinematics=ROBOT,
                   levels=[(0.05, 0.6, eta)], policy=speed)  # fmt: skip
    # the table's entry says the model: the controller takes it
    table = fixed_table(0.6, eta, ESCAPE if escape else None, kinematics=ROBOT.to_json())
    controller = Controller(table, R, sensing_range=math.inf)
    assert controller.kinematics == ROBOT
    moves = sim.path.shape[0] - 1 + (sim.status == "stalled")
    path, commands = drive_unicycle(controller, obs, sense, model, max(moves, 1), speed)
    assert path.shape == sim.path.shape and np.array_equal(path, sim.path)
    assert_within_limits(commands, ROBOT)
    steps = np.hypot(*np.diff(path, axis=0).T)
    assert np.all(steps <= ROBOT.v_max * ROBOT.dt * (1 + 1e-12))


def test_the_unicycle_reaches_the_goal_past_a_cylinder_within_its_limits() -> None:
    obs = [(1.5, 0.05, 0.3)]
    sim = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, sensor=Sensor.disc(2.0),
                   escape=True, kinematics=ROBOT, levels=[(0.05, 0.6, 1.0)], policy=SLOW)  # fmt: skip
    assert sim.status == "reached" and float(sim.clearance.min()) > R
    table = fixed_table(0.6, 1.0, ESCAPE)
    controller = Controller(table, R, sensing_range=math.inf, kinematics=ROBOT,
                            accept_kinematics=True)  # fmt: skip
    path, commands = drive_unicycle(controller, obs, Sensor.disc(2.0), Noise(), 500, SLOW)
    assert np.array_equal(path, sim.path)
    assert_within_limits(commands, ROBOT)
    assert math.hypot(path[-1, 0] - GOAL[0], path[-1, 1] - GOAL[1]) <= 0.05 + 1e-9
    # the speed never jumps: one period's travel changes by a_max dt^2 at most, and by
    # the arc's chord shortening 1 - sinc(omega dt / 2) <= 0.4 % of it
    steps = np.hypot(*np.diff(path, axis=0).T)
    assert np.all(np.abs(np.diff(steps)) <= ROBOT.a_max * ROBOT.dt**2 + 0.004 * 0.2)


def test_the_batch_rolls_out_the_unicycle_as_simulate_does() -> None:
    obs = field_scene()
    scene = Scene("field", START, GOAL, tuple(obs))
    kw: dict[str, Any] = dict(robot_radius=R, sensor=Sensor.disc(2.0), escape=True,
                              kinematics=ROBOT, policy=SLOW, max_steps=800)  # fmt: skip
    sim = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, **kw)
    res = evaluate_batch([(0.6, 1.0, 0.05)], [scene], margin=0.0, **kw)
    assert int(res.moves[0, 0]) == sim.n_moves
    assert res.length[0, 0] == pytest.approx(sim.length, rel=1e-12)
    assert res.min_safe[0, 0] == pytest.approx(float(sim.clearance.min()) - R, abs=1e-12)
    plain = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, kinematics=None)
    assert np.array_equal(plain.path, simulate(START, GOAL, obs, 0.6, 1.0, 0.05,
                                               robot_radius=R).path)  # fmt: skip


@pytest.mark.parametrize(
    ("name", "value", "unit"),
    [
        ("v_max", 0.0, "m/s"),
        ("omega_max", -3.0, "rad/s"),
        ("a_max", math.inf, "m/s^2"),
        ("alpha_max", math.nan, "rad/s^2"),
        ("dt", "0.1", "s"),
    ],
)
def test_bad_limits_are_refused_naming_them(name: str, value: Any, unit: str) -> None:
    with pytest.raises(ValueError) as info:
        Unicycle(**{name: value})
    assert (
        str(info.value) == f"Unicycle: `{name}` must be a finite number > 0 [{unit}]; got {value!r}"
    )


def test_a_table_entry_records_its_kinematics() -> None:
    table = fixed_table(0.6, 1.0, kinematics=ROBOT.to_json())
    assert table.robots[0].kinematics == ROBOT
    again = load_table(dump_table(table).encode())
    assert again == table and again.robots[0].to_json()["kinematics"] == ROBOT.to_json()
    assert "kinematics" not in fixed_table(0.6, 1.0).robots[0].to_json()
    bad = {**ROBOT.to_json(), "max_turn_rate": 0}
    with pytest.raises(TableError, match=r"robots\[0\]\.kinematics\.max_turn_rate: expected a "
                       r"number > 0 \[rad/s\]; found 0.0 \(a number\)"):  # fmt: skip
        fixed_table(0.6, 1.0, kinematics=bad)
    with pytest.raises(TableError, match=r"robots\[0\]\.kinematics\.model: expected \"unicycle\""):
        fixed_table(0.6, 1.0, kinematics={**ROBOT.to_json(), "model": "car"})
    with pytest.raises(TableError, match=r"robots\[0\]\.kinematics\.dt: expected only the fields"):
        fixed_table(0.6, 1.0, kinematics={**ROBOT.to_json(), "dt": 0.1})


def test_a_controller_refuses_an_entry_trained_for_another_model() -> None:
    holonomic = fixed_table(0.6, 1.0)
    with pytest.raises(TableError) as info:
        Controller(holonomic, R, kinematics=ROBOT)
    assert str(info.value) == (
        "Controller(): `kinematics`: the table's entry for diameter 0.4 m (robots[0]) was trained "
        f"for the holonomic model, not the unicycle {ROBOT!r} (omit kinematics to take the "
        "entry's, pass accept_kinematics=True to drive it anyway, or use a table trained for "
        "this model)"
    )
    assert info.value.field == "robots[0].kinematics"
    trained = fixed_table(0.6, 1.0, kinematics=ROBOT.to_json())
    with pytest.raises(TableError, match="was trained for the unicycle Unicycle"):
        Controller(trained, R, kinematics="holonomic")
    with pytest.raises(TableError, match=r"not the unicycle Unicycle\(v_max=1.0"):
        Controller(trained, R, kinematics=Unicycle(v_max=1.0))
    assert Controller(trained, R, kinematics="holonomic", accept_kinematics=True).kinematics is None
    with pytest.raises(ValueError, match=r"command\(\): this controller is holonomic"):
        Controller(holonomic, R).command((0.0, 0.0, 0.0), GOAL, [])
    with pytest.raises(ValueError, match=r"`pose` must be \(x, y, theta\)"):
        Controller(trained, R).command((0.0, 0.0), GOAL, [])


def test_the_command_state_starts_at_rest_on_a_new_goal_and_after_reset() -> None:
    controller = Controller(fixed_table(0.6, 1.0, kinematics=ROBOT.to_json()), R)
    first = controller.command((0.0, 0.0, 0.0), GOAL, [])
    assert (first.v, first.omega) == (0.2, 0.0) and first.result.status == "moving"
    assert controller.command((0.02, 0.0, 0.0), GOAL, []).v == pytest.approx(0.4)
    assert controller.command((0.06, 0.0, 0.0), (5.0, 0.0), []).v == 0.2  # a new goal
    controller.reset()
    assert controller.velocity == (0.0, 0.0)


def test_a_study_file_names_the_robot_model(tmp_path: Path) -> None:
    from _study_files import PARETO, write  # the tests' small study files

    from vopf_study.studies.config import StudyError, load_study
    from vopf_study.studies.results import deployed_fields

    plain = load_study(write(tmp_path, "a.toml", PARETO))
    assert plain.rollout.kinematics is None
    assert "kinematics" not in plain.to_json()["rollout"]  # holonomic files keep their hashes
    text = PARETO.replace(
        "[figure_8]",
        '[rollout]\nkinematics = "unicycle"\nmax_speed = 1.5\ncontrol_period = 0.05\n\n[figure_8]',
    )
    study = load_study(write(tmp_path, "b.toml", text))
    assert study.rollout.kinematics == Unicycle(v_max=1.5, dt=0.05)
    assert study.sha256() != plain.sha256()
    robot = study.robots[0]
    assert deployed_fields(study, robot)["kinematics"] == Unicycle(v_max=1.5, dt=0.05).to_json()
    for bad, fragment in (
        ('kinematics = "tank"', "`rollout.kinematics` must be one of ['holonomic', 'unicycle']"),
        (
            'kinematics = "unicycle"\nmax_accel = 0',
            "`rollout.max_accel` must be a finite number > 0",
        ),
        ("max_speed = 2.0", '`rollout.max_speed` must be given only with kinematics = "unicycle"'),
    ):
        path = write(
            tmp_path, "c.toml", PARETO.replace("[figure_8]", f"[rollout]\n{bad}\n\n[figure_8]")
        )
        with pytest.raises(StudyError) as err:
            load_study(path)
        assert fragment in str(err.value), str(err.value)
