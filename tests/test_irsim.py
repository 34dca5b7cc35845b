"""The vopf behaviour inside the ir-sim simulator (extra ``irsim``), headless.

The simulator's outcome per world must be the kernel's (``vopf validate``'s
rollouts, lidar sensing) on the world's disc twin: the U-trap and corridor of
``studies/irsim/`` (twins in ``walls-scenes.json``) and ten BARN scenes
converted by ``studies/irsim/convert_barn.py``.
"""

from __future__ import annotations

import importlib.util
import io
import math
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import irsim
import numpy as np
import pytest

from vopf_runtime.integrations import irsim as vi
from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import Sensor
from vopf_study.cli.main import main
from vopf_study.engine.rollout import STATUS_NAMES
from vopf_study.scenes.format import Scene, load_scenes
from vopf_study.validation.validate import Planner, escape_from_options, validate

REPO = Path(__file__).resolve().parents[1]
WORLDS = REPO / "studies" / "irsim"
OUTCOME = {"reached": "reached", "collision": "collision", "stalled": "timeout",
           "max_steps": "timeout", "stuck": "timeout"}  # fmt: skip


def _convert_barn() -> Any:
    spec = importlib.util.spec_from_file_location("convert_barn", WORLDS / "convert_barn.py")
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _kernel(scenes: list[Scene], *, beams: int, max_steps: int, escape: bool = True) -> list[str]:
    """``vopf validate --table default --sensor lidar``'s outcome per scene (0.4 m, 0.05 m)."""
    table = vi.resolve_table("default")
    entry = table.robot(0.4)
    levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
    esc = None
    if escape and entry.escape is not None:
        esc = escape_from_options(entry.escape.kind, dict(entry.escape.options))
    v = validate(
        scenes, Planner("primary", levels, escape=esc), robot_diameter=0.4,
        sensor=Sensor.lidar(beams=beams, resolution=2.0 * math.pi / beams),
        policy=StepPolicy.constant(0.05), max_steps=max_steps,
    )  # fmt: skip
    status = v.runs[0].result.status[0]
    return [OUTCOME[STATUS_NAMES[int(s)]] for s in status]


def test_walled_worlds_agree_with_the_kernel() -> None:
    twins = load_scenes(WORLDS / "walls-scenes.json")
    assert [s.name for s in twins] == ["u_trap", "corridor"]
    for escape in (True, False):
        # 1000 periods: ir-sim's scan, not bit for bit the kernel's, takes the trap in 662
        # (1173 before the escape turned inner corners: it stood in one until give_up)
        expected = _kernel(twins, beams=360, max_steps=1000, escape=escape)
        got = [
            vi.run_world(WORLDS / f"{s.name}.yaml", escape=None if escape else False,
                         max_steps=1000).outcome
            for s in twins
        ]  # fmt: skip
        assert got == expected, (escape, got, expected)
        if escape:  # the escape frees the robot from the trap, in both simulators
            assert got == ["reached", "reached"]
        else:
            assert got == ["timeout", "reached"]


def test_ten_barn_scenes_agree_with_the_kernel(barn_path: Path, tmp_path: Path) -> None:
    # 180 beams 2 degrees apart (the kernel senses the same): ir-sim's ray casting of 360 beams
    # against BARN's cylinders is several times slower; docs/irsim.md has the 360-beam runs.
    beams = 180
    convert = _convert_barn()
    scenes = load_scenes(barn_path)[::20]
    assert len(scenes) == 10
    # 2000 moves (100 m): the kernel's boundary-following out of barn-271's start box
    # takes more than 1000 (ir-sim's scan, not bit for bit the kernel's, finds another way)
    expected = _kernel(scenes, beams=beams, max_steps=2000)
    got = []
    for s in scenes:
        world = tmp_path / f"{s.name}.yaml"
        world.write_text(convert.world_yaml(s, beams=beams))
        r = vi.run_world(world, max_steps=2000)
        got.append(r.outcome)
        if r.outcome == "reached":
            assert r.min_clearance > 0.0
    assert got == expected, list(zip([s.name for s in scenes], got, expected, strict=True))
    assert expected.count("reached") >= 9  # ... wherever the kernel reaches it


def test_committed_barn_worlds_are_the_converters(barn_path: Path) -> None:
    convert = _convert_barn()
    scenes = {s.name: s for s in load_scenes(barn_path)}
    files = sorted((WORLDS / "barn").glob("*.yaml"))
    assert len(files) >= 10
    for f in files:
        assert f.read_text() == convert.world_yaml(scenes[f.stem]), f.name


def test_differential_drive_escapes_the_trap() -> None:
    # 1200 periods: with the escape's doubling turn-round the robot tries the trap's wall
    # both ways before it leaves (1117 periods, 22.9 m; 800 were enough before that rule)
    r = vi.run_world(WORLDS / "u_trap_diff.yaml", max_steps=1200)
    assert (r.outcome, r.escapes >= 1) == ("reached", True), r
    assert r.min_clearance > 0.05


def test_random_world_is_reproducible() -> None:
    a = vi.run_world(WORLDS / "random.yaml", max_steps=600, seed=3)
    b = vi.run_world(WORLDS / "random.yaml", max_steps=600, seed=3)
    assert a == b


WORLD = """
world: {{width: 6, height: 4, step_time: 0.1, collision_mode: stop}}
robot:
  - kinematics: {{name: {kinematics}}}
    shape: {{name: circle, radius: 0.2}}
    state: [0.5, 2, 0]
    goal: [5.5, 2, 0]
    vel_max: [0.5, 1.0]
    behavior: {{name: vopf{options}}}
{sensors}
obstacle:
  - shape: {{name: circle, radius: 0.3}}
    state: [3, 2.1, 0]
"""
LIDAR = """    sensors:
      - {name: lidar2d, range_max: 2.5, angle_range: 6.265732, number: 360}"""


def _world(
    tmp_path: Path, *, kinematics: str = "omni", options: str = "", sensors: str = LIDAR
) -> Path:
    p = tmp_path / f"w-{kinematics}-{abs(hash((options, sensors)))}.yaml"
    p.write_text(WORLD.format(kinematics=kinematics, options=options, sensors=sensors))
    return p


@pytest.mark.parametrize("kinematics", ["omni", "diff"])
def test_goes_round_an_obstacle(tmp_path: Path, kinematics: str) -> None:
    r = vi.run_world(_world(tmp_path, kinematics=kinematics), max_steps=400)
    assert r.outcome == "reached" and r.min_clearance > 0.05, r


def test_step_is_speed_times_step_time(tmp_path: Path) -> None:
    env = irsim.make(
        str(_world(tmp_path, options=", speed: 0.3")), headless=True, log_level="ERROR"
    )
    try:
        robot = env.robot_list[0]
        env.step()
        b = vi.behavior_of(robot)
        assert b.step_size == pytest.approx(0.03)
        assert b.last is not None and b.last.step_size == pytest.approx(0.03)
        lam, eta, *_ = vi.resolve_table("default").lookup(0.03, 0.4)
        assert (b.last.lam, b.last.eta) == pytest.approx((lam, eta))
        moved = float(np.hypot(*(robot.state.ravel()[:2] - [0.5, 2.0])))
        assert moved == pytest.approx(0.03, abs=1e-9)
    finally:
        env.end(ending_time=0.1)


def test_fixed_params_and_options(tmp_path: Path) -> None:
    env = irsim.make(
        str(_world(tmp_path, options=", params: [0.6, 5.15], escape: true")),
        headless=True, log_level="ERROR",
    )  # fmt: skip
    try:
        env.step()
        b = vi.behavior_of(env.robot_list[0])
        assert b.last is not None and (b.last.lam, b.last.eta) == (0.6, 5.15)
        assert b.controller is not None and b.controller.escape is not None
    finally:
        env.end(ending_time=0.1)


def _step_error(world: Path, patch: Any = None) -> str:
    env = irsim.make(str(world), headless=True, log_level="ERROR")
    try:
        if patch is not None:
            patch(env.robot_list[0])
        with pytest.raises(ValueError) as info:
            env.step()
        return str(info.value)
    finally:
        env.end(ending_time=0.1)


def test_robot_without_a_lidar_is_named(tmp_path: Path) -> None:
    msg = _step_error(_world(tmp_path, sensors=""))
    assert msg.startswith("robot_0: ") and "lidar2d" in msg, msg
    assert isinstance(_exc(_world(tmp_path, sensors="")), vi.ScanError)


def _exc(world: Path) -> BaseException:
    env = irsim.make(str(world), headless=True, log_level="ERROR")
    try:
        env.step()
    except Exception as exc:
        return exc
    finally:
        env.end(ending_time=0.1)
    raise AssertionError("no error")


def _bad_scan(**changes: Any) -> Any:
    def patch(robot: Any) -> None:
        good = robot.lidar.get_scan

        def scan() -> dict[str, Any]:
            s = dict(good())
            for k, v in changes.items():
                s[k] = v(s[k]) if callable(v) else v
            return s

        robot.lidar.get_scan = scan

    return patch


@pytest.mark.parametrize(
    ("changes", "words"),
    [
        ({"ranges": lambda r: r[:100]}, ["expected 360 ranges", "found 100"]),
        ({"valid": lambda v: v[:10]}, ["expected 360 `valid` flags", "found 10"]),
        ({"ranges": lambda r: np.where(np.arange(r.size) == 7, -1.0, r),
          "valid": lambda v: np.ones_like(v)}, ["ranges[7]", ">= 0"]),
        ({"ranges": lambda r: np.where(np.arange(r.size) == 9, -0.5, r)}, ["ranges[9]", ">= 0"]),
        ({"ranges": ["far"] * 360}, ["`ranges` must be numbers"]),
        ({"angle_increment": math.nan}, ["angle_increment", "finite"]),
    ],
)  # fmt: skip
def test_malformed_scan_is_named(tmp_path: Path, changes: dict[str, Any], words: list[str]) -> None:
    msg = _step_error(_world(tmp_path), _bad_scan(**changes))
    assert msg.startswith("robot_0: "), msg
    for w in words:
        assert w in msg, msg


def test_missing_scan_keys_are_named(tmp_path: Path) -> None:
    def patch(robot: Any) -> None:
        robot.lidar.get_scan = lambda: {"ranges": []}

    msg = _step_error(_world(tmp_path), patch)
    assert msg.startswith("robot_0: ") and "angle_min" in msg, msg


def test_bad_options_are_named(tmp_path: Path) -> None:
    msg = _step_error(_world(tmp_path, options=", tabel: paper"))
    assert "robot_0" in msg and "tabel" in msg, msg
    msg = _step_error(_world(tmp_path, options=", params: [2, 1]"))
    assert "params[0]" in msg, msg


def test_cli_prints_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["irsim", str(WORLDS / "u_trap.yaml"), "--headless"]) == 0
    out = capsys.readouterr().out.splitlines()
    assert len(out) == 1 and re.fullmatch(r"reached steps=\d+ min_clearance=0\.\d{3} m", out[0]), (
        out
    )
    args = ["irsim", str(WORLDS / "u_trap.yaml"), "--headless", "--no-escape", "--max-steps", "50"]
    assert main(args) == 0
    assert re.fullmatch(r"timeout steps=50 min_clearance=\d\.\d{3} m\n", capsys.readouterr().out)
    assert main(["irsim", str(_world(tmp_path)), "--headless", "--params", "0.6,5.15"]) == 0
    assert capsys.readouterr().out.startswith(("reached", "timeout"))


def test_cli_gif(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    gif = tmp_path / "out" / "run.gif"
    assert main(["irsim", str(_world(tmp_path)), "--gif", str(gif), "--max-steps", "3"]) == 0
    assert capsys.readouterr().out.startswith("timeout steps=3 ")
    assert gif.read_bytes()[:6] in (b"GIF89a", b"GIF87a")


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["nope.yaml"], ["nope.yaml", "no such file"]),
        ([str(WORLDS / "u_trap.yaml"), "--table", "missing.json"], ["robot_0", "missing.json"]),
        ([str(WORLDS / "u_trap.yaml"), "--gif", "x.png"], ["--gif", ".gif"]),
    ],
)
def test_cli_errors_are_one_line(
    args: list[str], words: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    assert main(["irsim", *args, "--headless"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("vopf: error: "), err
    for w in words:
        assert w in err[0], err


def test_cli_robot_without_the_behaviour(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    w = tmp_path / "dash.yaml"
    w.write_text(_world(tmp_path).read_text().replace("{name: vopf}", "{name: dash}"))
    assert main(["irsim", str(w), "--headless"]) == 2
    err = capsys.readouterr().err
    assert "robot_0" in err and "name: vopf" in err, err


def test_import_vopf_runtime_does_not_import_irsim() -> None:
    code = "import sys, vopf_runtime; print('irsim' in sys.modules, 'vopf_runtime.integrations.irsim' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                         cwd=REPO).stdout  # fmt: skip
    assert out.strip() == "False False"


# --- ir-sim at scale: scenes built in memory, beside the kernel ---------------------------------


def test_scene_world_in_memory_has_the_scene(barn_path: Path, tmp_path: Path) -> None:
    """The in-memory world of one BARN scene: its cylinders as circles, the start facing the
    goal, the goal, the robot's radius and limits, the lidar; no file is left behind."""
    from vopf_runtime.kinematics import Unicycle

    scene = load_scenes(barn_path)[0]
    limits = Unicycle(1.5, 2.5, 1.0, 4.0, 0.1)
    world = vi.scene_world(scene.start, scene.goal, scene.obstacles, robot_diameter=0.4,
                           unicycle=limits, range_noise=0.02)  # fmt: skip
    tempfile_dir = tmp_path / "tmp"
    tempfile_dir.mkdir()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr("tempfile.tempdir", str(tempfile_dir))
        env = vi.make_env(world, seed=3)
    try:
        assert list(tempfile_dir.iterdir()) == []  # the YAML went through a removed directory
        obstacles = env.obstacle_list
        assert len(obstacles) == len(scene.obstacles) == 209
        got = sorted((round(float(o.state[0, 0]), 9), round(float(o.state[1, 0]), 9))
                     for o in obstacles)  # fmt: skip
        want = sorted((round(x, 9), round(y, 9)) for x, y, _ in scene.obstacles)
        assert got == want
        for o in obstacles:  # ir-sim's circles are 64-gons inscribed in the discs
            x, y = float(o.state[0, 0]), float(o.state[1, 0])
            far = max(math.hypot(px - x, py - y) for px, py in o.geometry.exterior.coords)
            assert far == pytest.approx(0.075, abs=1e-9)
        robot = env.robot_list[0]
        heading = math.atan2(scene.goal[1] - scene.start[1], scene.goal[0] - scene.start[0])
        assert robot.state.ravel()[:3] == pytest.approx([*scene.start, heading])
        assert np.asarray(robot.goal).ravel()[:2] == pytest.approx(scene.goal)
        assert robot.radius == pytest.approx(0.2)
        assert robot.kinematics == "diff"
        assert robot.vel_max.ravel() == pytest.approx([1.5, 2.5])
        assert robot.vel_min.ravel() == pytest.approx([0.0, -2.5])
        assert np.asarray(robot.info.acce).ravel() == pytest.approx([1.0, 4.0])
        assert env.step_time == pytest.approx(0.1)
        lidar = robot.lidar
        assert (lidar.number, lidar.range_max, lidar.noise, lidar.std) == (360, 2.5, True, 0.02)
        assert lidar.angle_inc == pytest.approx(math.radians(1.0))
    finally:
        env.end(ending_time=0.0)


def test_unicycle_behaviour_returns_the_controllers_command(barn_path: Path) -> None:
    """A unicycle's first step: the behaviour's (v, omega) is Controller.command's at the
    robot's pose and scan, within the limits from rest, and ir-sim integrates it (Euler)."""
    from vopf_runtime import Controller
    from vopf_runtime.kinematics import Unicycle

    scene = load_scenes(barn_path)[0]
    limits = Unicycle(2.0, 3.0, 2.0, 6.0, 0.1)
    env = vi.make_env(vi.scene_world(scene.start, scene.goal, scene.obstacles,
                                     robot_diameter=0.4, unicycle=limits,
                                     behavior={"accept_kinematics": True}))  # fmt: skip
    try:
        robot = env.robot_list[0]
        before = robot.state.ravel()[:3].copy()
        points = vi.scan_points(robot, 2.1)
        table, _, _ = vi.unicycle_table()
        ctrl = Controller(table, 0.2, sensing_range=math.inf, kinematics=limits,
                          accept_kinematics=True)  # fmt: skip
        want = ctrl.command(tuple(before), scene.goal, points)
        env.step()
        b = vi.behavior_of(robot)
        assert b.unicycle == limits and b.command == pytest.approx((want.v, want.omega))
        assert 0.0 < want.v <= limits.a_max * limits.dt + 1e-12  # from rest: one period's accel
        after = robot.state.ravel()[:3]
        x, y, theta = before
        assert after == pytest.approx([x + want.v * 0.1 * math.cos(theta),
                                       y + want.v * 0.1 * math.sin(theta),
                                       theta + want.omega * 0.1], abs=1e-12)  # fmt: skip
    finally:
        env.end(ending_time=0.0)


def test_fast_ray_casting_gives_irsims_scans(barn_path: Path) -> None:
    """The faster caster returns ir-sim's own ranges (to 1e-12 m) and hit objects, on scans
    from random poses in four BARN worlds (some of them inside cylinders)."""
    from vopf_runtime.integrations import _irsim_fast as fast

    rng = np.random.default_rng(7)
    scenes = load_scenes(barn_path)
    compared = hits = 0
    for scene in scenes[::50]:
        env = vi.make_env(vi.scene_world(scene.start, scene.goal, scene.obstacles,
                                         robot_diameter=0.4))  # fmt: skip
        try:
            lidar = env.robot_list[0].lidar
            for _ in range(6):
                pose = np.array([[rng.uniform(-4.5, 0.0)], [rng.uniform(0.0, 10.0)],
                                 [rng.uniform(-math.pi, math.pi)]])  # fmt: skip
                beams = lidar._world_geometry(pose)
                seen = lidar._get_detected_objects(beams)
                a = fast._ORIGINAL(beams, seen, lidar.range_max)
                b = fast.cast_rays(beams, seen, lidar.range_max)
                assert np.max(np.abs(a[0] - b[0])) < 1e-12
                assert np.array_equal(a[1], b[1])
                compared += 1
                hits += int(np.count_nonzero(a[1] >= 0))
        finally:
            env.end(ending_time=0.0)
    assert compared == 24 and hits > 24 * 100  # BARN's cylinders return most beams


def test_lean_environment_is_irsims_run_bit_for_bit(
    barn_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Skipping the static obstacles' bookkeeping (`_irsim_fast.lean`) changes nothing of the
    robot's run: 150 steps of a BARN world with lidar noise, the same path to the last bit."""
    from vopf_runtime.integrations import _irsim_fast as fast
    from vopf_runtime.kinematics import Unicycle

    scene = load_scenes(barn_path)[5]
    runs = []
    monkeypatch.setattr(fast._lidar2d, "cast_rays", fast.cast_rays)  # both runs: the same caster
    for lean in (True, False):
        world = vi.scene_world(scene.start, scene.goal, scene.obstacles, robot_diameter=0.4,
                               unicycle=Unicycle(), range_noise=0.02,
                               behavior={"accept_kinematics": True})  # fmt: skip
        env = vi.make_env(world, seed=11)
        try:
            if lean:
                assert fast.lean(env) and "_status_step" in vars(env)
            else:
                assert "_status_step" not in vars(env)  # ir-sim's own methods
            runs.append(vi._drive(env, scene.name, {}, 150, None, None, stop_on_stall=True))
        finally:
            env.end(ending_time=0.0)
    a, b = runs
    assert a.steps == b.steps and a.outcome == b.outcome
    assert np.array_equal(a.path, b.path)
    assert (a.min_clearance, a.path_length, a.turn) == (b.min_clearance, b.path_length, b.turn)
    assert a.path_length > 5.0  # it went somewhere


def _kernel_planner() -> Any:
    from vopf_study.validation.validate import Planner

    table, _, _ = vi.unicycle_table()
    entry = table.robot(0.4)
    levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
    assert entry.escape is not None
    esc = escape_from_options(entry.escape.kind, dict(entry.escape.options))
    return Planner("primary", levels, escape=esc, keep=entry.keep)


def test_irsim_agrees_with_the_kernel_on_ten_barn_worlds(barn_path: Path) -> None:
    """ir-sim and the kernel on every 20th BARN world, as `vopf irsim --scenes` runs them
    (docs/irsim.md): the shipped unicycle table, a unicycle at 2 m/s, 3 rad/s, 2 m/s^2, 6
    rad/s^2, 0.1 s, a 360-beam lidar of 2.5 m with 0.02 m range noise (seed 0), 1000 steps,
    the 0.10 m margin. The same outcome on at least 9 of the 10 (measured: 9; in ir-sim
    barn-000 reaches the goal closer than the margin). Where both reach the goal, the path
    lengths agree within 3 % of the kernel's when neither robot needed the escape (all but
    one such world, that one within 20 %), within 50 % when it did, and within 4 % in the
    median.

    The tolerances, measured first. Without an escape the robot follows the field in both,
    along the same line: the six such worlds here differ by at most 0.9 % (barn-244, 10.91 m
    in ir-sim against 10.81 m); over all 200 worlds (docs/irsim.md) such runs differ by 0.4 %
    in the median and 97 % lie within 3 %. The small differences are the robots': ir-sim
    integrates each command with an Euler step (x += v cos(theta) dt), the kernel along the
    exact arc (up to 3 cm apart in one period at 2 m/s and 3 rad/s); ir-sim counts the robot
    arrived 0.1 m from the goal; its beams are cast from the heading, the kernel's at whole
    degrees in the world frame; its cylinders are 64-gons; the noises are independent draws.
    With the escape (boundary following out of a trap) a few millimetres decide where the
    robot leaves the boundary: here 2.6 %, 2.9 %, 7.6 % and 38 % (barn-271: 26.4 m in ir-sim,
    19.1 m in the kernel, the same two escapes); over 200 worlds 3.8 % in the median and 90 %
    within 28 %. 3 % is three times the largest field-only difference measured here, 50 %
    above the largest escape one; the median over all ten (0.7 %) was held to 2 %. With the
    unicycle that brakes by the room along its arc (docs/model.md) the robot runs faster
    beside walls, and the two integrators part more: the five field-only worlds both reach
    differ by 0.5-2.9 % (barn-244: 11.20 m against 10.89 m), the four with the escape by
    9-18 %, 2.9 % in the median, held to 4 %. With the tracking rule's start from rest (a
    robot stopped against a wall turns off it), a robot that stops in one simulator and not
    in the other takes a longer way: over all 200 worlds 120 of the 124 field-only runs
    both reach differ by at most 4 %, four by 13-18 % (barn-088, -062, -179, -119); here
    barn-158 differed by 7.6 % (11.04 m in ir-sim against 11.94 m), so one field-only world
    may differ by up to 20 %. With the escape's side chosen from the sensed obstacles
    (session 17, docs/model.md), which side a stuck robot takes can differ between the two:
    over all 200 worlds the escape runs both reach differ by 3.1 % in the median, 36 % at
    the 90th percentile and 107 % at most (8 of 95 above 50 %); here barn-127 differed by 58
    % (18.5 m in ir-sim against 11.7 m), so an escape run may differ by up to 120 %, and the
    median over all ten stays held to 4 %.
    """
    from vopf_runtime.kinematics import Unicycle
    from vopf_study.validation import irsim as cmp
    from vopf_study.validation.irsim_pool import IrsimSettings

    scenes = load_scenes(barn_path)[::20]
    settings = IrsimSettings(robot_diameter=0.4, unicycle=Unicycle(), max_steps=1000,
                             range_noise=0.02, seed=0,
                             behavior={"accept_kinematics": True})  # fmt: skip
    c = cmp.compare(scenes, _kernel_planner(), settings, margin=0.1, workers=2)
    kernel, irsim = cmp.kernel_outcomes(c), cmp.irsim_outcomes(c)
    same = [cmp.same_outcome(a, b) for a, b in zip(kernel, irsim, strict=True)]
    assert sum(same) >= 9, list(zip([s.name for s in scenes], kernel, irsim, strict=True))
    assert irsim.count("reached") >= 8 and "collision" not in irsim
    kr, ir = c.validation.runs[0].result, c.validation.runs[1].result
    both = [j for j in range(10) if kernel[j] == irsim[j] == "reached"]
    assert len(both) >= 8
    deviations, field_only, loose = [], 0, []
    for j in both:
        k_len, i_len = float(kr.length[0, j]), float(ir.length[0, j])
        # BARN's field is 10 m long; an escape out of the start box that turns round (the
        # doubling rule) may triple that (barn-271: 31.8 m)
        assert 9.5 < k_len < 50.0, (scenes[j].name, k_len)
        escaped = int(kr.escapes[0, j]) > 0 or c.runs[j].escapes > 0
        deviation = abs(i_len - k_len) / k_len
        assert deviation <= (1.20 if escaped else 0.20), (scenes[j].name, i_len, k_len, escaped)
        if not escaped and deviation > 0.03:
            loose.append((scenes[j].name, i_len, k_len))
        field_only += not escaped
        deviations.append(deviation)
        assert c.runs[j].min_clearance >= 0.1  # reached is reached with the margin kept
    assert field_only >= 4  # the tight bound is tested on most of them
    assert len(loose) <= 1, loose
    assert float(np.median(deviations)) <= 0.04
    a = cmp.agreement(c)
    assert a["same_outcome"] == sum(same) and a["both_reached"] == len(both)


def test_cli_scenes_writes_both_planners(
    barn_path: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """`vopf irsim --scenes` on two BARN scenes: metrics.json with the kernel and ir-sim,
    scenes.csv with one row per scene side by side, the figures; no overwrite without
    --force."""
    import csv
    import json

    from vopf_study.scenes.format import save_scenes

    two = tmp_path / "two.json"
    save_scenes(two, load_scenes(barn_path)[1:3], source="tests: BARN scenes 1 and 2")
    out = tmp_path / "out"
    args = ["irsim", "--scenes", str(two), "--robot-diameter", "0.4", "--kinematics",
            "unicycle", "--range-noise", "0.01", "--seed", "4", "--workers", "1",
            "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    printed = capsys.readouterr().out
    assert re.search(r"^kernel +success", printed, re.M) and re.search(r"^irsim +success",
                                                                        printed, re.M)  # fmt: skip
    doc = json.loads((out / "metrics.json").read_text())
    assert doc["n_scenes"] == 2 and doc["primary"] == "kernel" and doc["margin"] == 0.1
    assert set(doc["planners"]) == {"kernel", "irsim"}
    assert doc["kinematics"]["max_speed"] == 2.0 and doc["kinematics"]["control_period"] == 0.1
    assert doc["settings"]["noise"]["range_sigma"] == 0.01
    assert doc["irsim"]["lidar"]["range_noise_std"] == 0.01 and doc["irsim"]["steps"] > 100
    rows = list(csv.DictReader(io.StringIO((out / "scenes.csv").read_text())))
    assert [r["scene"] for r in rows] == [s.name for s in load_scenes(two)]
    for name in ("kernel", "irsim"):
        m = doc["planners"][name]
        status = [r[f"{name}_status"] for r in rows]
        assert m["success_rate"] == status.count("reached") / 2
        assert m["collision_rate"] == status.count("collision") / 2
        assert m["unsafe_rate"] == status.count("unsafe") / 2
        reached = [r for r in rows if r[f"{name}_status"] == "reached"]
        for r in reached:
            assert float(r[f"{name}_min_clearance_m"]) >= 0.1
            assert 9.0 < float(r[f"{name}_path_length_m"]) < 16.0
    assert doc["agreement"]["same_outcome"] == sum(r["same_outcome"] == "True" for r in rows)
    for f in ("success.png", "paths.png", "clearance.png"):
        assert (out / f).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert main(args) == 2  # the directory exists
    assert "--force" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("args", "words"),
    [
        ([], ["world file", "--scenes", "found neither"]),
        ([str(WORLDS / "u_trap.yaml"), "--scenes", "barn"], ["not both", "u_trap.yaml"]),
        (["--scenes", "barn", "--out", "x"], ["--robot-diameter", "found none"]),
        (["--scenes", "barn", "--robot-diameter", "0.4"], ["--out", "found none"]),
        (["--scenes", "nosuchset", "--robot-diameter", "0.4", "--out", "x"], ["nosuchset"]),
        (["--scenes", "barn", "--robot-diameter", "0.4", "--out", "x", "--gif", "a.gif"],
         ["--gif is for one world file only"]),
        ([str(WORLDS / "u_trap.yaml"), "--range-noise", "0.1"], ["--range-noise is for --scenes only"]),
        (["--scenes", "barn", "--robot-diameter", "0.4", "--out", "x", "--kinematics",
          "holonomic", "--max-turn-rate", "2"], ["--max-turn-rate is for --kinematics unicycle only"]),
        (["--scenes", "barn", "--robot-diameter", "0.4", "--out", "x", "--table",
          "missing.json"], ["--table missing.json", "no such file"]),
        (["--scenes", "barn", "--robot-diameter", "9", "--out", "x"], ["--table", "9"]),
    ],
)  # fmt: skip
def test_cli_scenes_errors_are_one_line(
    args: list[str], words: list[str], tmp_path: Path, capsys: pytest.CaptureFixture[str],
    monkeypatch: pytest.MonkeyPatch,
) -> None:  # fmt: skip
    monkeypatch.chdir(tmp_path)
    assert main(["irsim", *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("vopf: error: "), err
    for w in words:
        assert w in err[0], err
    assert not (tmp_path / "x").exists()  # nothing written before the error


@pytest.mark.parametrize(
    ("args", "words"),
    [
        (["--max-speed", "0"], ["--max-speed", "> 0"]),
        (["--workers", "0"], ["--workers", ">= 1"]),
        (["--kinematics", "tank"], ["--kinematics", "tank"]),
    ],
)
def test_cli_scenes_bad_values_are_named(
    args: list[str], words: list[str], capsys: pytest.CaptureFixture[str]
) -> None:
    with pytest.raises(SystemExit) as info:
        main(["irsim", "--scenes", "barn", "--robot-diameter", "0.4", "--out", "x", *args])
    assert info.value.code == 2
    err = capsys.readouterr().err
    for w in words:
        assert w in err, err
