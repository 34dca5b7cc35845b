"""The DWA peer (vopf_runtime.dwa, its compiled twin, the kernel's rollout, its table)."""

from __future__ import annotations

import io
import math
import random

import numpy as np
import pytest

from vopf_runtime import dwa
from vopf_runtime.dwa import DwaGains, DwaTable
from vopf_runtime.kinematics import Unicycle, integrate, stopping_distance
from vopf_runtime.sensing import Sensor
from vopf_study.engine.law import dwa_command
from vopf_study.engine.rollout import evaluate_batch, simulate
from vopf_study.scenes.format import Scene

LIMITS = Unicycle()  # 2 m/s, 3 rad/s, 2 m/s^2, 6 rad/s^2, 0.1 s
GAINS = DwaGains(0.5, 1.0, 1.5)
R = 0.2  # [m] robot radius


def args(limits: Unicycle = LIMITS, gains: DwaGains = GAINS) -> tuple[float, ...]:
    return (limits.v_max, limits.omega_max, limits.a_max, limits.alpha_max, limits.dt,
            gains.clearance_gain, gains.speed_gain, gains.horizon, gains.v_samples,
            gains.w_samples)  # fmt: skip


def nearest(x: float, y: float, obstacles: list[list[float]]) -> float:
    return min((math.hypot(x - o[0], y - o[1]) - o[2] for o in obstacles), default=math.inf)


def test_the_compiled_command_is_the_runtime_s_bit_for_bit() -> None:
    """One law, two speeds: the jitted DWA returns the plain Python's very numbers."""
    rnd = random.Random(3)
    for _ in range(200):
        obs = [[rnd.uniform(-3, 3), rnd.uniform(-3, 3), rnd.uniform(0.05, 0.4)] for _ in range(8)]
        x, y, th = rnd.uniform(-1, 1), rnd.uniform(-1, 1), rnd.uniform(-math.pi, math.pi)
        v, w = rnd.uniform(0, 2), rnd.uniform(-3, 3)
        clear = nearest(x, y, obs)
        plain = dwa.command(x, y, th, v, w, 3.0, 1.0, obs, len(obs), R, clear, *args())
        jitted = dwa_command(x, y, th, v, w, 3.0, 1.0, np.array(obs), len(obs), R, clear, *args())
        assert plain == jitted


def test_the_window_holds_the_limits() -> None:
    v_lo, v_hi, w_lo, w_hi = dwa.window(1.95, -2.9, 10.0, 2.0, 3.0, 2.0, 6.0, 0.1)
    assert (v_lo, v_hi) == pytest.approx((1.75, 2.0))
    assert (w_lo, w_hi) == pytest.approx((-3.0, -2.3))
    # near the goal: no faster than it can stop there (sqrt(2 a d) = 0.2 m/s at 1 cm)
    v_lo, v_hi, _, _ = dwa.window(0.1, 0.0, 0.01, 2.0, 3.0, 2.0, 6.0, 0.1)
    assert (v_lo, v_hi) == pytest.approx((0.0, 0.2))


def test_it_drives_straight_to_a_goal_in_the_open() -> None:
    """No obstacle: the robot faces the goal, speeds up at a_max to v_max, stays on the
    line and arrives within the tolerance."""
    r = simulate((0.0, 0.0), (8.0, 0.0), np.zeros((0, 3)), 0.5, 1.0, 0.2, robot_radius=R,
                 kinematics=LIMITS, dwa=GAINS, max_steps=500)  # fmt: skip
    assert r.status == "reached"
    assert np.max(np.abs(r.path[:, 1])) < 1e-12  # never off the line
    speeds = np.hypot(*np.diff(r.path, axis=0).T) / LIMITS.dt
    assert speeds[:5] == pytest.approx([0.2, 0.4, 0.6, 0.8, 1.0])  # a_max dt per period
    assert speeds.max() == pytest.approx(2.0)
    assert math.hypot(r.path[-1, 0] - 8.0, r.path[-1, 1]) <= dwa.GOAL_TOLERANCE
    # 8 m: 10 periods of speeding up (1 m), then 2 m/s, then braking to the goal
    assert 45 <= r.n_moves <= 60


def test_it_stops_before_a_wall_it_cannot_turn_away_from() -> None:
    """At 2 m/s toward a wall across its path, with a turn rate too small to swerve: every
    arc ahead touches, so the robot brakes and stops short of the wall."""
    slow_turn = Unicycle(2.0, 0.05, 2.0, 0.5, 0.1)
    wall = [[2.5, y, 0.1] for y in np.arange(-3.0, 3.01, 0.1)]
    x, y, th, v, w = 0.0, 0.0, 0.0, 2.0, 0.0
    for _ in range(60):
        v, w = dwa.command(x, y, th, v, w, 5.0, 0.0, wall, len(wall), R, nearest(x, y, wall),
                           *args(slow_turn))  # fmt: skip
        x, y, th = integrate(x, y, th, v, w, slow_turn.dt)
        assert nearest(x, y, wall) - R > 0.0  # never touches
    assert v == 0.0  # stopped
    assert nearest(x, y, wall) - R < 1.0  # and went on until it had to
    # it could stop only because it braked in time: its stopping distance from 2 m/s
    assert stopping_distance(2.0, 2.0, 0.1) < 2.5 - 0.1 - R


def test_the_kernel_rollout_is_the_runtime_loop_bit_for_bit() -> None:
    """simulate(..., dwa=) against a plain Python loop of the runtime's command and arc."""
    obs = [[2.0, 0.3, 0.3], [3.5, -0.4, 0.25], [5.0, 0.2, 0.3]]
    r = simulate((0.0, 0.0), (6.5, 0.0), np.array(obs), 0.5, 1.0, 0.2, robot_radius=R,
                 kinematics=LIMITS, dwa=GAINS, max_steps=300, stop_stuck=False)  # fmt: skip
    x, y = 0.0, 0.0
    th = math.atan2(0.0, 6.5)
    v = w = 0.0
    path = [(x, y)]
    while math.hypot(6.5 - x, y) > dwa.GOAL_TOLERANCE and len(path) <= 300:
        v, w = dwa.command(x, y, th, v, w, 6.5, 0.0, obs, 3, R, nearest(x, y, obs), *args())
        x, y, th = integrate(x, y, th, v, w, LIMITS.dt)
        path.append((x, y))
    assert r.status == "reached"
    assert np.array_equal(r.path[: len(path)], np.array(path))


def test_a_batch_of_gains_scores_each_row_as_its_own_rollout() -> None:
    scene = Scene("gap", (0.0, 0.0), (6.0, 0.0), ((3.0, 0.8, 0.4), (3.0, -0.8, 0.4)))
    rows = np.array([[0.5, 1.0, 1.5, 5, 15], [2.0, 0.5, 1.0, 5, 11]])
    b = evaluate_batch(np.tile([0.5, 1.0, 0.2], (2, 1)), [scene], robot_radius=R, margin=R,
                       kinematics=LIMITS, dwa=rows, sensor=Sensor.lidar())  # fmt: skip
    for i in range(2):
        g = DwaGains(*rows[i, :3], int(rows[i, 3]), int(rows[i, 4]))
        one = simulate(scene.start, scene.goal, scene.obstacle_array(), 0.5, 1.0, 0.2,
                       robot_radius=R, kinematics=LIMITS, dwa=g, sensor=Sensor.lidar())  # fmt: skip
        assert b.moves[i, 0] == one.n_moves
        assert b.min_safe[i, 0] == pytest.approx(float(np.min(one.clearance)) - 2 * R, abs=1e-12)


def test_the_dwa_needs_a_unicycle() -> None:
    with pytest.raises(ValueError, match=r"`dwa` drives a unicycle; expected `kinematics`"):
        simulate((0, 0), (1, 0), np.zeros((0, 3)), 0.5, 1.0, 0.1, dwa=GAINS)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"horizon": 0.0}, "DwaGains: `horizon` must be a finite number > 0; got 0.0"),
        ({"speed_gain": -1.0}, "DwaGains: `speed_gain` must be a finite number >= 0; got -1.0"),
        ({"v_samples": 0}, "DwaGains: `v_samples` must be an integer >= 1; got 0"),
        ({"w_samples": 2.5}, "DwaGains: `w_samples` must be an integer >= 1; got 2.5"),
    ],
)
def test_bad_gains_are_named(kwargs: dict[str, float], message: str) -> None:
    with pytest.raises(ValueError) as err:
        DwaGains(**kwargs)  # type: ignore[arg-type]
    assert str(err.value) == message


def test_the_table_round_trips_and_picks_the_entry_by_size_and_speed() -> None:
    doc = {
        "format": dwa.TABLE_FORMAT,
        "source": {"study": "t"},
        "entries": [
            {"robot_diameter": 0.4, "max_speed": 2.0, "margin": 0.1, "keep": 0.1,
             "sensor": "lidar", "gains": GAINS.to_json()},
            {"robot_diameter": 0.4, "max_speed": 0.5, "margin": 0.1, "keep": 0.1,
             "sensor": "lidar", "gains": DwaGains(1.0, 2.0, 2.5).to_json()},
        ],
    }  # fmt: skip
    table = DwaTable.from_json(doc)
    assert DwaTable.from_json(table.to_json()) == table
    assert table.entry(0.4, 1.9).gains == GAINS
    assert table.entry(0.3, 0.6).gains.horizon == 2.5
    with pytest.raises(ValueError) as err:
        table.entry(0.5, 2.0)
    assert str(err.value) == (
        "DWA table: no entry for a robot of diameter 0.5 m; expected one of at most the "
        "largest entry's; found diameters 0.4, 0.4 m"
    )
    bad = {**doc, "entries": [{**doc["entries"][0], "gains": {"horizon": -1}}]}
    with pytest.raises(ValueError) as err:
        DwaTable.from_json(bad, "t.json")
    assert str(err.value) == (
        "t.json: entries[0].gains: DwaGains: `horizon` must be a finite number > 0; got -1.0"
    )


# --- through the commands ------------------------------------------------------------------

GAP = Scene("gap", (0.0, 0.0), (6.0, 0.0), ((3.0, 1.1, 0.4), (3.0, -1.1, 0.4)),
            reference_path_length=6.0)  # fmt: skip
WALL = Scene("wall", (0.0, 0.0), (6.0, 0.0), ((3.0, 0.0, 0.5),), reference_path_length=6.3)


def test_vopf_validate_drives_the_dwa_beside_the_primary(tmp_path, capsys) -> None:
    """`--baselines dwa`: the DWA is a planner of the same metrics and rows, with the
    shipped gains of the robot's size and speed and their kept clearance."""
    import csv
    import json

    from vopf_runtime.dwa import shipped_dwa_table
    from vopf_study.cli.main import main
    from vopf_study.scenes.format import save_scenes

    scenes = tmp_path / "two.json"
    save_scenes(scenes, [GAP, WALL], source="tests: a gap and a wall")
    out = tmp_path / "out"
    assert main(["validate", "--scenes", str(scenes), "--robot-diameter", "0.4",
                 "--kinematics", "unicycle", "--sensor", "lidar", "--baselines", "dwa",
                 "--no-widest", "--quiet", "--out", str(out)]) == 0  # fmt: skip
    doc = json.loads((out / "metrics.json").read_text())
    assert list(doc["planners"]) == ["primary", "dwa"]
    m = doc["planners"]["dwa"]
    assert m["success_rate"] == 1.0 and m["collision_rate"] == 0.0
    assert m["min_clearance"] >= doc["margin"]
    assert 0.0 < m["mean_nav_metric"] <= 0.5
    entry = shipped_dwa_table().entry(0.4, 2.0)
    described = doc["settings"]["planners"]["dwa"]
    assert described["dwa"] == entry.gains.to_json() and described["keep"] == entry.keep
    rows = list(csv.DictReader(io.StringIO((out / "scenes.csv").read_text())))
    assert [(r["scene"], r["planner"], r["status"]) for r in rows if r["planner"] == "dwa"] == [
        ("gap", "dwa", "reached"), ("wall", "dwa", "reached")]  # fmt: skip


def test_a_dwa_study_writes_a_table_the_runtime_loads(tmp_path) -> None:
    """`vopf run` of a dwa study: NSGA-II over the gains; the table holds the chosen gains
    (the least d + alphapath of the feasible front), one entry per robot and speed."""
    import json

    from vopf_runtime.dwa import load_dwa_table
    from vopf_study.cli.main import main
    from vopf_study.scenes.format import save_scenes

    save_scenes(tmp_path / "two.json", [GAP, WALL], source="tests")
    study = tmp_path / "dwa.toml"
    study.write_text(
        '[study]\nkind = "dwa"\nname = "t"\n\n[scene]\nfile = "two.json"\n\n'
        "[nsga]\npop_size = 4\nn_gen = 2\n\n"
        '[rollout]\nsensor = "lidar"\nkinematics = "unicycle"\nmax_steps = 400\n'
        "failure_tolerance = 0.5\nkeep = 0.1\nmargin = 0.1\n\n"
        '[[robot]]\nlabel = "a"\nrobot_diameter = 0.4\nmargin_factor = 1.0\n\n'
        '[[robot]]\nlabel = "b"\nrobot_diameter = 0.4\nmargin_factor = 1.0\nmax_speed = 0.5\n',
        encoding="utf-8",
    )
    out = tmp_path / "run"
    assert main(["run", str(study), "--out", str(out), "--quiet"]) == 0
    table = load_dwa_table(out / "dwa-table.json")
    assert [(e.robot_diameter, e.max_speed, e.keep) for e in table.entries] == [
        (0.4, 2.0, 0.1), (0.4, 0.5, 0.1)]  # fmt: skip
    results = json.loads((out / "results.json").read_text())
    assert results["kind"] == "dwa"
    for robot, entry in zip(results["robots"], table.entries, strict=True):
        assert robot["chosen"] == entry.gains.to_json()
        front = robot["front"]
        assert front, "two easy worlds: some gains succeed"
        best = min(front, key=lambda p: p["d"] + p["alphapath"])
        assert robot["chosen_point"] == best
        assert all(p["violation"] <= 0.0 for p in front)
        lo, hi = results["bounds"]["horizon"]
        assert lo <= entry.gains.horizon <= hi
    assert (out / "figures" / "dwa_a.png").is_file()
