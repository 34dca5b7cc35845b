"""The ROS node ``vopf_local_planner`` against a real roscore on loopback (docs/ros.md).

One ``roscore`` on a free port for the module; each test starts the simulated
robot (``vopf_study.simulators.ros_robot``, on simulated time) and the node as processes, as
``vopf ros-sim`` does. Where rospy or roscore are missing the ROS tests are
skipped with the reason, except under ``CI=true``, where that is a failure. The
first tests need no ROS: the node's logic without rospy.
"""

from __future__ import annotations

import importlib.util
import json
import math
import os
import shutil
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np
import pytest

from vopf_runtime.integrations import ros
from vopf_runtime.integrations._drive import diff_command, omni_command
from vopf_study import load_scenes

REPO = Path(__file__).resolve().parents[1]

# The worlds the Jackal (differential drive) must reach, as the kernel does: the U-trap and
# five of the ten bundled BARN worlds (studies/irsim/barn/); docs/ros.md has all ten.
WORLDS = ["u_trap", "barn-000", "barn-036", "barn-068", "barn-102", "barn-158"]
# The differential-drive robot turns before it moves, the kernel's robot does not: their
# paths agree within this Hausdorff distance [m] (measured at most 0.070 m; docs/ros.md).
DIFF_TOLERANCE = 0.15
# An omnidirectional robot fed the scan's 32-bit ranges stays this close to the kernel's
# moves [m] (fed 64-bit ranges it makes them exactly; test_an_omni_robot_makes_the_kernels_moves)
OMNI_TOLERANCE = 0.1


def _results() -> Any:
    spec = importlib.util.spec_from_file_location("ros_results", REPO / "studies/ros/results.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


# --- without ROS ------------------------------------------------------------------------


def _scan(**kw: Any) -> SimpleNamespace:
    n = kw.pop("n", 360)
    inc = 2.0 * math.pi / n
    base = dict(angle_min=0.0, angle_max=(n - 1) * inc, angle_increment=inc, range_min=0.0,
                range_max=10.0, ranges=[math.inf] * n, intensities=[])  # fmt: skip
    base.update(kw)
    return SimpleNamespace(**base)


def _settings(**kw: Any) -> ros.Settings:
    return ros.read_settings(lambda name, default: kw.get(name, default))


def test_settings_defaults_are_the_jackals_topics() -> None:
    s = _settings()
    assert (s.scan_topic, s.odom_topic, s.cmd_topic) == (
        "/front/scan", "/odometry/filtered", "/cmd_vel")  # fmt: skip
    assert s.step_size == pytest.approx(0.05) and s.gain == 10.0


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"robot_radius": -1}, "parameter ~robot_radius: expected a number > 0 [m]; found -1"),
        ({"rate": "fast"}, "parameter ~rate: expected a number > 0 [Hz]; found 'fast'"),
        ({"drive": "tank"}, "parameter ~drive: expected one of ['diff', 'omni']; found 'tank'"),
        ({"goal": [1, "x"]}, "parameter ~goal: expected a list of 2 finite numbers"),
        ({"laser_pose": [0, 0]}, "parameter ~laser_pose: expected a list of 3 finite numbers"),
        ({"escape": "yes"}, "parameter ~escape: expected true, false or 'table'"),
        ({"scan_topic": 3}, "parameter ~scan_topic: expected a non-empty string; found 3"),
    ],
)
def test_a_bad_parameter_is_named(params: dict[str, Any], message: str) -> None:
    with pytest.raises(ros.ParamError) as err:
        _settings(**params)
    assert str(err.value).startswith(message)


def test_an_unknown_parameter_is_named() -> None:
    with pytest.raises(ros.ParamError, match=r"^parameter ~robot_radious: unknown to "
                       r"vopf_local_planner; expected one of align, base_frame, "):  # fmt: skip
        ros.read_settings(lambda name, default: default, ["robot_radious", "rate"])


def test_a_bad_table_is_named(tmp_path: Path) -> None:
    with pytest.raises(ros.ParamError, match=r"parameter ~table: expected 'default', 'paper'"):
        ros.build_controller(_settings(table=str(tmp_path / "missing.json")))
    with pytest.raises(ros.ParamError, match=r"~robot_radius"):
        ros.build_controller(_settings(robot_radius=5.0))  # larger than any entry


@pytest.mark.parametrize(
    ("scan", "message"),
    [
        (_scan(ranges=[1.0] * 100), "expected 360.0 ranges"),
        (_scan(angle_increment=math.nan), "`angle_increment` must be a finite number; got nan"),
        (_scan(intensities=[1.0] * 3), "expected 0 or 360 intensities"),
        (_scan(ranges=[1.0] * 10 + [-1.0] + [1.0] * 349), "`ranges[10]` must be >= 0"),
        (_scan(range_max=math.nan), "`range_max` must be a finite number"),
    ],
)
def test_a_malformed_scan_is_named(scan: Any, message: str) -> None:
    with pytest.raises(ros.ScanError, match=message.replace("[", r"\[").replace("(", r"\(")):
        ros.scan_points(scan, (0.0, 0.0, 0.0), 2.0)


def test_scan_points_use_the_lasers_pose() -> None:
    scan = _scan(n=4, ranges=[1.0, math.nan, math.inf, 1.0])  # NaN, inf: no return (REP 117)
    laser = ros.compose((1.0, 2.0, math.pi / 2), (0.5, 0.0, math.pi))  # mounted backwards
    pts = ros.scan_points(scan, laser, 2.0)
    assert np.allclose(pts, [(1.0, 1.5), (0.0, 2.5)], atol=1e-12)  # beams -y and -x


def test_planner_stale_malformed_and_goal() -> None:
    p = ros.LocalPlanner(_settings(timeout=0.5))
    scan, pose, laser = _scan(), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    assert p.tick(1.0, scan, 1.0, laser, pose, 1.0).status == "idle"
    p.set_goal(3.0, 0.0)
    c = p.tick(1.0, scan, 1.0, laser, pose, 1.0)
    assert c.status == "moving" and c.vx == pytest.approx(0.5) and c.omega == 0.0
    for now, scan_time, pose_time, status in [(1.5, 1.0, 1.5, "stale_scan"),
                                              (1.5, 1.5, 1.0, "stale_odometry")]:  # fmt: skip
        c = p.tick(now, scan, scan_time, laser, pose, pose_time)
        assert (c.status, c.vx, c.vy, c.omega) == (status, 0.0, 0.0, 0.0)
    c = p.tick(2.0, _scan(ranges=[1.0]), 2.0, laser, pose, 2.0)
    assert (c.status, c.vx, c.omega) == ("error", 0.0, 0.0) and "ranges" in c.detail["error"]
    assert json.loads(c.message(2.0))["error"] == c.detail["error"]
    c = p.tick(2.1, scan, 2.1, laser, (2.98, 0.0, 0.0), 2.1)
    assert (c.status, c.vx) == ("reached", 0.0)
    assert p.tick(2.2, scan, 2.2, laser, (2.98, 0.0, 0.0), 2.2).status == "reached"  # latched
    p.set_goal(3.0, 3.0)
    c = p.tick(2.3, scan, 2.3, laser, (2.98, 0.0, 0.0), 2.3)
    assert c.status == "moving" and c.vx == 0.0 and c.omega > 0.0  # turns to the new goal


def _former_irsim_rules(dx: float, dy: float, heading: float) -> tuple[Any, Any]:
    """irsim.py's _diff_velocity and _omni_velocity before the rules moved to _drive.py."""
    dt, vmax, gain, align = 0.1, np.array([0.5, 1.5]), 10.0, 0.5
    length = math.hypot(dx, dy)
    if length == 0.0:
        diff = np.zeros((2, 1))
    else:
        e = math.atan2(dy, dx) - heading
        e = math.atan2(math.sin(e), math.cos(e))
        w_max = float(vmax[1])
        omega = max(-w_max, min(w_max, gain * e))
        v = 0.0
        if abs(e) <= align:
            v = max(0.0, min(float(vmax[0]), length / dt * math.cos(e)))
        diff = np.array([[v], [omega]])
    c, s = math.cos(heading), math.sin(heading)
    vx, vy = (c * dx + s * dy) / dt, (c * dy - s * dx) / dt
    scale = 1.0
    if abs(vx) > vmax[0]:
        scale = min(scale, float(vmax[0]) / abs(vx))
    if abs(vy) > vmax[1]:
        scale = min(scale, float(vmax[1]) / abs(vy))
    return diff, np.array([[vx * scale], [vy * scale]])


def test_the_shared_rules_are_irsims_bit_for_bit() -> None:
    irsim = pytest.importorskip("vopf_runtime.integrations.irsim")
    rng = np.random.default_rng(0)
    cases = [*(rng.uniform(-1.0, 1.0, size=(500, 3)) * [0.2, 0.2, 4.0]), (0.0, 0.0, 1.0)]
    for dx, dy, heading in cases:
        diff, omni = _former_irsim_rules(dx, dy, heading)
        assert diff_command(dx, dy, heading, 0.1, 0.5, 1.5, 10.0, 0.5) == tuple(diff[:, 0])
        assert omni_command(dx, dy, heading, 0.1, 0.5, 1.5) == tuple(omni[:, 0])
        vmax = np.array([0.5, 1.5])
        assert np.array_equal(irsim._diff_velocity(dx, dy, heading, 0.1, vmax, 10.0, 0.5), diff)
        assert np.array_equal(irsim._omni_velocity(dx, dy, heading, 0.1, vmax), omni)


# --- against a roscore --------------------------------------------------------------------


def _ros_missing() -> str | None:
    if shutil.which("roscore") is None:
        return "roscore is not on PATH (Debian: apt-get install ros-core; .ci/run does)"
    probe = ("from vopf_runtime.integrations.ros import import_ros; import_ros(); "
             "import sensor_msgs.msg, nav_msgs.msg, geometry_msgs.msg, std_msgs.msg, "
             "rosgraph_msgs.msg")  # fmt: skip
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    if r.returncode != 0:
        last = (r.stderr.strip().splitlines() or ["(no output)"])[-1]
        return f"rospy is not importable: {last}"
    return None


@pytest.fixture(scope="module")
def master() -> Iterator[Any]:
    reason = _ros_missing()
    if reason is not None:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI=true and the ROS tests cannot run: {reason}")
        pytest.skip(reason)
    from vopf_study.simulators.ros_launch import RosMaster

    with RosMaster() as m:
        yield m


@pytest.fixture(scope="module")
def scenes(tmp_path_factory: pytest.TempPathFactory) -> Path:
    path: Path = _results().write_scenes(tmp_path_factory.mktemp("ros-scenes"))
    return path


def _play(master: Any, scenes: Path, name: str, *, node: dict[str, Any] | None = None,
          **sim: Any) -> dict[str, Any]:  # fmt: skip
    from vopf_study.simulators.ros_launch import run_scene

    record = run_scene(master, scenes, name, node=node, sim=sim, timeout=120)
    assert record["missed_commands"] == 0, record["node_log"]
    return record


def _each_tick_saw_its_own_data(rec: dict[str, Any]) -> None:
    """The lockstep's premise: each tick used the scan and odometry of its own time."""
    late = [r[:1] + r[7:] for r in rec["rows"] if r[9] != 0.0 or r[10] != 0.0]
    assert not late, late[:5]


@pytest.fixture(scope="module")
def kernel(scenes: Path) -> dict[str, Any]:
    results = _results()
    return {s.name: results.kernel(s, max_steps=1000) for s in load_scenes(scenes)
            if s.name in WORLDS}  # fmt: skip


@pytest.mark.parametrize("name", WORLDS)
def test_the_jackal_reaches_the_goal_as_the_kernel(
    master: Any, scenes: Path, kernel: dict[str, Any], name: str
) -> None:
    rec = _play(
        master,
        scenes,
        name,
        max_steps=1000,
        laser_pose=[0.0, 0.0, math.pi],
        laser_frame="rear_laser",
    )  # fmt: skip  (mounted backwards: the node asks tf)
    _each_tick_saw_its_own_data(rec)
    ref = kernel[name]
    cmp = _results().compare(rec, ref)
    assert (cmp["ros"], cmp["kernel"]) == ("reached", "reached"), cmp
    assert rec["min_clearance"] > 0.0, cmp  # no collision
    assert cmp["hausdorff"] <= DIFF_TOLERANCE, cmp
    assert {r[7] for r in rec["rows"]} == {"moving"}, cmp
    # ROS adds nothing: the same simulator and node logic in this process, without ROS
    scene = next(s for s in load_scenes(scenes) if s.name == name)
    offline = _results().replay(scene, drive="diff", laser_pose=(0.0, 0.0, math.pi))
    path = np.array([[r[1], r[2]] for r in rec["rows"]])
    assert path.shape == offline.shape and np.allclose(path, offline, rtol=0.0, atol=1e-9)


@pytest.mark.parametrize("name", WORLDS)
def test_an_omni_robot_makes_the_kernels_moves(
    master: Any, scenes: Path, kernel: dict[str, Any], name: str
) -> None:
    """The node's logic makes the kernel's very moves; ROS adds the scan's 32-bit rounding.

    Fed 64-bit ranges, the node (offline, without ROS) makes the kernel's moves to 1e-6 m.
    Through ROS a LaserScan carries 32-bit ranges (1e-7 m apart from the kernel's): the
    robot then makes the offline node's moves on those ranges, to 1e-9 m. The rounding's
    own effect is small but can grow along a boundary the escape follows: 0.05 m by the
    end of the corridor with the shipped lidar table, which keeps 0.10 m (docs/ros.md).
    """
    rec = _play(master, scenes, name, node={"drive": "omni"}, kinematics="omni",
                max_steps=1000)  # fmt: skip
    _each_tick_saw_its_own_data(rec)
    ref = kernel[name]
    path = np.array([[r[1], r[2]] for r in rec["rows"]])
    assert rec["outcome"] == "reached" and ref.status == "reached"
    scene = next(s for s in load_scenes(scenes) if s.name == name)
    exact = _results().replay(scene, drive="omni", bits=64)
    # the kernel's moves, to the velocity command's rounding (move / period * period)
    assert np.allclose(exact, ref.path[: len(exact)], rtol=0.0, atol=1e-6)
    # the simulator's referee stops within 0.1 m of the goal
    far = np.hypot(*(ref.path - np.asarray(ref.path[-1])).T) > 0.1
    assert len(exact) == int(np.argmin(far))
    rounded = _results().replay(scene, drive="omni", bits=32)
    assert path.shape == rounded.shape and np.allclose(path, rounded, rtol=0.0, atol=1e-9)
    n = min(len(path), len(ref.path))
    assert float(np.max(np.hypot(*(path[:n] - ref.path[:n]).T))) <= OMNI_TOLERANCE
    assert rec["min_clearance"] > 0.0


def test_a_270_degree_laser_ahead_of_the_centre(master: Any, scenes: Path) -> None:
    # 720 beams over 270 degrees, mounted 0.12 m ahead of the centre (the node asks tf): it
    # sees nothing behind it and still reaches the goal, clear of every cylinder.
    laser = {"fov": 1.5 * math.pi, "beams": 720, "laser_pose": [0.12, 0.0, 0.0]}
    rec = _play(master, scenes, "barn-036", max_steps=600, **laser)
    _each_tick_saw_its_own_data(rec)
    assert rec["outcome"] == "reached" and rec["min_clearance"] > 0.0
    assert {r[7] for r in rec["rows"]} == {"moving"}


def _rows(rec: dict[str, Any], t0: float, t1: float) -> list[list[Any]]:
    return [r for r in rec["rows"] if t0 - 1e-9 <= r[0] < t1 - 1e-9]


def test_stale_scan_or_odometry_gives_a_zero_twist_within_the_timeout(
    master: Any, scenes: Path
) -> None:
    rec = _play(master, scenes, "barn-036", node={"timeout": 0.5},
                faults=[[4.0, 6.0, "drop"], [8.0, 9.0, "drop_odom"]])  # fmt: skip
    assert rec["outcome"] == "reached"
    last_scan, last_odom = 3.9, 7.9
    for t0, t1, status, last in ((4.0, 6.0, "stale_scan", last_scan),
                                 (8.0, 9.0, "stale_odometry", last_odom)):  # fmt: skip
        window = _rows(rec, t0, t1)
        moving = [r for r in window if r[0] < last + 0.5]
        zero = [r for r in window if r[0] >= last + 0.5]
        assert moving and all(r[7] == "moving" for r in moving), moving
        assert zero and all(r[7] == status and r[4:7] == [0.0, 0.0, 0.0] for r in zero), zero
        # and drives on: the first tick after the gap may still miss the new data (the
        # planner waits a tenth of ~sync_wait for a source that went missing), not two
        after = [r[7] for r in _rows(rec, t1, t1 + 0.3)]
        assert after[1:] == ["moving", "moving"], after


def test_a_malformed_scan_gives_a_zero_twist_and_an_error(master: Any, scenes: Path) -> None:
    faults = [[4.0, 4.5, "short"], [5.0, 5.5, "nan_increment"], [6.0, 6.5, "negative"]]
    rec = _play(master, scenes, "barn-036", faults=faults)
    assert rec["outcome"] == "reached"  # the node kept running
    for (t0, t1, _), text in zip(faults, ["expected 360.0 ranges", "`angle_increment` must be "
                                          "a finite number; got nan", "`ranges[120]` must be "
                                          ">= 0"], strict=True):  # fmt: skip
        window = _rows(rec, t0, t1)
        assert window and all(r[7] == "error" and r[4:7] == [0.0, 0.0, 0.0] for r in window)
        assert all(text in r[8] for r in window), window[0]
        assert _rows(rec, t1, t1 + 0.1)[0][7] == "moving"


def test_a_goal_changed_mid_run_is_followed(master: Any, scenes: Path) -> None:
    # barn-036 runs from (-2.25, 3) to (-2.25, 13); at 4 s the goal moves to (-2.25, 6) behind
    # the field's entrance, then back up; five steps after arriving the node still says so.
    rec = _play(master, scenes, "barn-036", goals=[[4.0, -3.5, 4.0]], linger_steps=5,
                goal_tolerance=0.06)  # fmt: skip
    assert rec["outcome"] == "reached" and rec["goal"] == [-3.5, 4.0]
    before = _rows(rec, 1.0, 4.0)
    assert before[-1][2] > before[0][2] + 1.0  # heading up toward the first goal
    assert math.hypot(rec["final"][0] + 3.5, rec["final"][1] - 4.0) <= 0.06
    tail = rec["rows"][-5:]
    assert all(r[7] == "reached" and r[4:7] == [0.0, 0.0, 0.0] for r in tail), tail


def test_stuck_in_the_trap_gives_a_zero_twist(master: Any, scenes: Path) -> None:
    # Without the escape the robot stays in the U-trap's local minimum: once it has stayed
    # within ~stuck_radius (its radius) for ~stuck_time it is stuck, and stands. With the
    # marker on (the field's next target for rviz), which changes nothing else.
    node = {"escape": False, "stuck_time": 5.0, "marker": True}
    rec = _play(master, scenes, "u_trap", node=node, max_steps=300)
    assert rec["outcome"] == "timeout"
    stuck = [i for i, r in enumerate(rec["rows"]) if r[7] == "stuck"]
    assert stuck and stuck[-1] == len(rec["rows"]) - 1 and len(stuck) == stuck[-1] - stuck[0] + 1
    assert all(r[4:7] == [0.0, 0.0, 0.0] for r in rec["rows"][stuck[0] :])
    assert "Traceback" not in rec["node_log"] and "stuck" in rec["node_log"]


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"robot_radius": -1}, "parameter ~robot_radius: expected a number > 0 [m]; found -1"),
        ({"table": "/nonexistent/table.json"}, "parameter ~table: expected 'default', 'paper'"),
        ({"laser_pose": "[0, 0]"}, "parameter ~laser_pose: expected a list of 3 finite numbers"),
        ({"robot_radious": 0.3}, "parameter ~robot_radious: unknown to vopf_local_planner"),
    ],
)
def test_a_bad_parameter_gives_one_clear_error_at_start_up(
    master: Any, params: dict[str, Any], message: str
) -> None:
    from vopf_study.simulators.ros_launch import start_node

    proc = start_node(master, params)
    out, err = proc.communicate(timeout=60)
    lines = err.decode().strip().splitlines()
    assert proc.returncode == 2, (out, err)
    assert len(lines) == 1 and "Traceback" not in err.decode(), lines
    assert lines[0].startswith("python -m vopf_runtime.integrations.ros: error: " + message)


def test_vopf_ros_sim_plays_one_barn_world(master: Any, scenes: Path) -> None:
    # its own roscore (another free port), the simulator and the node; an ir-sim BARN world
    world = REPO / "studies" / "irsim" / "barn" / "barn-036.yaml"
    cmd = [sys.executable, "-m", "vopf_study.cli", "ros-sim"]
    r = subprocess.run([*cmd, str(world)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "reached steps=200 time=20.0 s min_clearance=0.328 m\n"
    bad = subprocess.run([*cmd, str(scenes), "--scene", "nowhere"], capture_output=True,
                         text=True)  # fmt: skip
    assert bad.returncode == 2 and bad.stderr.startswith("vopf: error: --scene 'nowhere'")
    bad = subprocess.run([*cmd, str(world), "--table", "/nonexistent/t.json"],
                         capture_output=True, text=True, timeout=120)  # fmt: skip
    assert bad.returncode == 2 and bad.stderr.count("\n") == 1, bad.stderr
    assert bad.stderr.startswith("vopf: error: vopf ros-sim: the planner exited (2): python -m "
                                 "vopf_runtime.integrations.ros: error: parameter ~table: ")  # fmt: skip
    walls = REPO / "studies" / "irsim" / "u_trap.yaml"
    bad = subprocess.run([*cmd, str(walls)], capture_output=True, text=True)
    assert bad.returncode == 2 and bad.stderr == (
        f"vopf: error: {walls}: expected an ir-sim world of circles; expected circle "
        "obstacles; found 'rectangle'\n"
    )
