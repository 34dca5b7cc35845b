"""The vopf behaviour inside the ir-sim simulator (extra ``irsim``), headless.

The simulator's outcome per world must be the kernel's (``vopf validate``'s
rollouts, lidar sensing) on the world's disc twin: the U-trap and corridor of
``studies/irsim/`` (twins in ``walls-scenes.json``) and ten BARN scenes
converted by ``studies/irsim/convert_barn.py``.
"""

from __future__ import annotations

import importlib.util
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
        expected = _kernel(twins, beams=360, max_steps=600, escape=escape)
        got = [
            vi.run_world(WORLDS / f"{s.name}.yaml", escape=None if escape else False,
                         max_steps=600).outcome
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
    expected = _kernel(scenes, beams=beams, max_steps=1000)
    got = []
    for s in scenes:
        world = tmp_path / f"{s.name}.yaml"
        world.write_text(convert.world_yaml(s, beams=beams))
        r = vi.run_world(world, max_steps=1000)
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
    r = vi.run_world(WORLDS / "u_trap_diff.yaml", max_steps=800)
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
