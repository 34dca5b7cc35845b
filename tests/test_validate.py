"""`vopf validate`: metrics on hand-made scenes with known outcomes, and end to end on BARN."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import Sensor
from vopf_study import Scene, load_scenes, save_scenes
from vopf_study.validation.validate import Planner, fixed_levels, metrics, validate


def _run(scenes, planner, sensor=None):
    v = validate(scenes, planner, robot_diameter=0.4, sensor=sensor or Sensor.disc(2.0),
                 policy=StepPolicy.constant(0.05), max_steps=1500)  # fmt: skip
    return v, metrics(v, scenes_file="hand-made")


def test_a_free_straight_path_succeeds_with_ratio_one():
    # an obstacle far off the line: it never acts, the path is the straight segment
    free = Scene("free", (0.0, 0.0), (0.0, 5.0), ((10.0, 2.0, 0.2),), reference_path_length=5.0)
    _, m = _run([free], Planner("primary", fixed_levels(0.6, 0.1)))
    for name in ("primary", "classical", "paper-fixed"):
        p = m["planners"][name]
        assert p["success_rate"] == 1.0 and p["collision_rate"] == 0.0
        assert p["mean_path_ratio"] == pytest.approx(1.0, abs=1e-12)
        assert p["mean_turn_per_metre"] == pytest.approx(0.0, abs=1e-9)
        assert p["min_clearance"] == pytest.approx(10.0 - 0.2 - 0.2)  # abreast, at (0, 2)


def test_a_wall_across_the_corridor_is_not_reached_and_not_hit():
    wall = tuple((x, 3.0, 0.1) for x in np.arange(-6.0, 6.01, 0.15))
    sides = tuple((s, y, 0.1) for s in (-6.0, 6.0) for y in np.arange(-1.0, 3.0, 0.15))
    scene = Scene("wall", (0.0, 0.0), (0.0, 5.0), wall + sides, reference_path_length=5.0)
    _, m = _run([scene], Planner("primary", fixed_levels(0.6, 1.0), escape=None))
    for name in ("primary", "classical", "paper-fixed"):
        p = m["planners"][name]
        assert p["success_rate"] == 0.0 and p["collision_rate"] == 0.0
        assert p["max_steps_rate"] + p["stalled_rate"] == 1.0
        assert p["min_clearance"] > 0.0
        assert p["mean_path_ratio"] is None


def test_metrics_document_has_the_agreed_keys():
    free = Scene("free", (0.0, 0.0), (0.0, 2.0), (), reference_path_length=2.0)
    _, m = _run([free], Planner("primary", fixed_levels(0.6, 0.1)))
    assert {"scenes_file", "n_scenes", "robot_diameter", "sensor", "primary", "planners"} <= set(m)
    assert m["primary"] == "primary" and m["sensor"] == "disc" and m["n_scenes"] == 1
    assert set(m["planners"]) == {"primary", "classical", "paper-fixed"}
    keys = {"success_rate", "collision_rate", "max_steps_rate", "stalled_rate", "min_clearance",
            "mean_path_ratio", "mean_turn_per_metre"}  # fmt: skip
    assert all(keys <= set(p) for p in m["planners"].values())
    assert m["planners"]["primary"]["min_clearance"] is None  # no obstacle at all
    json.dumps(m, allow_nan=False)


def test_vopf_validate_end_to_end_on_barn_scenes(barn_path, tmp_path):
    scenes = load_scenes(barn_path)[:6]
    small = tmp_path / "barn6.json"
    save_scenes(small, scenes, source="first six BARN worlds")
    out = tmp_path / "val"
    proc = subprocess.run(
        [sys.executable, "-m", "vopf_study.cli.main", "validate", "--scenes", str(small),
         "--table", "default", "--robot-diameter", "0.4", "--out", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["n_scenes"] == 6 and m["robot_diameter"] == 0.4
    assert m["planners"]["primary"]["success_rate"] >= m["planners"]["classical"]["success_rate"]
    assert m["planners"]["primary"]["collision_rate"] == 0.0
    rows = (out / "scenes.csv").read_text().splitlines()
    assert len(rows) == 1 + 3 * 6
    for fig in ("success.png", "paths.png", "clearance.png"):
        assert (out / fig).stat().st_size > 1000
    again = subprocess.run(
        [sys.executable, "-m", "vopf_study.cli.main", "validate", "--scenes", str(small),
         "--params", "0.6,0.1", "--robot-diameter", "0.4", "--out", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert again.returncode == 2
    assert f"{out}: directory exists; use --force to replace it" in again.stderr
    assert "Traceback" not in again.stderr
    forced = subprocess.run(
        [sys.executable, "-m", "vopf_study.cli.main", "validate", "--scenes", str(small),
         "--params", "0.6,0.1", "--robot-diameter", "0.4", "--out", str(out), "--force"],
        capture_output=True, text=True,
    )  # fmt: skip
    assert forced.returncode == 0, forced.stderr  # a vopf output directory is replaced
    assert json.loads((out / "metrics.json").read_text())["settings"]["params"] == [0.6, 0.1]


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--params", "1.5,0.1"], "expected LAM,ETA with lam in (0, 1] and eta > 0; got '1.5,0.1'"),
        (["--step-policy", "clearance:0.1,0.05"], "SLOWEST must be <= FASTEST"),
        (["--robot-diameter", "-1"], "expected a finite number > 0; got '-1'"),
    ],
)
def test_bad_arguments_are_one_line(tmp_path, barn_path, args, message):
    base = ["--scenes", str(barn_path), "--robot-diameter", "0.4", "--out", str(tmp_path / "o")]
    proc = subprocess.run(
        [sys.executable, "-m", "vopf_study.cli.main", "validate", *base, *args],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 2
    assert message in proc.stderr and "Traceback" not in proc.stderr


def test_a_run_closer_than_the_margin_is_unsafe_not_a_success():
    """The only way out of a ring of discs is a gap that leaves a 0.4 m robot 0.08 m."""
    from helpers import ring_with_gap

    from vopf_study.validation.validate import least_clearance, outcomes
    from vopf_study.validation.widest import widest_clearances

    scene = ring_with_gap(0.56)  # surfaces 0.56 m apart: (0.56 - 0.4) / 2 = 0.08 m each side
    widest = widest_clearances([scene], 0.2)
    assert widest[0] == pytest.approx(0.08, abs=0.01 / 2**0.5)
    runs = {}
    for margin in (0.10, 0.05):
        v = validate([scene], Planner("primary", fixed_levels(0.6, 0.01)), robot_diameter=0.4,
                     sensor=Sensor.disc(2.0), policy=StepPolicy.constant(0.05), max_steps=1500,
                     margin=margin, widest=widest)  # fmt: skip
        runs[margin] = v, metrics(v, scenes_file="hand-made")["planners"]["primary"]
    v, at_10 = runs[0.10]
    primary = v.run("primary")
    assert least_clearance(v, primary)[0] == pytest.approx(0.08, abs=0.002)  # through the middle
    assert outcomes(v, primary) == ["unsafe"]
    assert at_10["reached_rate"] == 1.0 and at_10["unsafe_rate"] == 1.0
    assert at_10["success_rate"] == 0.0 and at_10["n_scenes_with_room"] == 0.0
    assert at_10["success_rate_with_room"] is None  # no scene admits 0.10 m
    _, at_05 = runs[0.05]
    assert at_05["success_rate"] == 1.0 and at_05["unsafe_rate"] == 0.0
    assert at_05["success_rate_with_room"] == 1.0
    assert at_05["mean_clearance_ratio"] == pytest.approx(0.08 / widest[0], rel=0.03)
    assert at_05["clearance_p10"] == pytest.approx(least_clearance(v, primary)[0])


def test_a_negative_margin_is_refused():
    free = Scene("free", (0.0, 0.0), (0.0, 2.0), (), reference_path_length=2.0)
    with pytest.raises(ValueError, match=r"validate\(\): `margin` must be"):
        validate([free], Planner("primary", fixed_levels(0.6, 0.1)), robot_diameter=0.4,
                 sensor=Sensor.disc(2.0), policy=StepPolicy.constant(0.05), margin=-0.1)  # fmt: skip


@pytest.mark.parametrize(
    ("success", "length", "time", "expected"),
    [
        (True, 10.0, 4.0, 0.5),  # AT below 2 OT (OT = 5 s): clipped up to 10 s, 5 / 10
        (True, 10.0, 10.0, 0.5),  # AT = 2 OT
        (True, 10.0, 25.0, 0.2),  # between: 5 / 25
        (True, 10.0, 40.0, 0.125),  # AT = 8 OT
        (True, 10.0, 80.0, 0.125),  # above 8 OT: clipped down to 40 s
        (False, 10.0, 25.0, 0.0),  # a failure scores nothing
        (True, 40.0, 100.0, 0.0),  # the challenge's 100 s limit: a failure
        (True, 40.0, 99.0, 20.0 / 99.0),
    ],
)
def test_the_barn_navigation_metric_by_hand(success, length, time, expected):
    from vopf_study.validation.validate import nav_metric

    assert nav_metric(success, length, time) == pytest.approx(expected, rel=1e-12)


def test_mean_nav_metric_counts_moves_at_the_control_period():
    free = Scene("free", (0.0, 0.0), (0.0, 5.0), ((10.0, 2.0, 0.2),), reference_path_length=5.0)
    v = validate([free], Planner("primary", fixed_levels(0.6, 0.1)), robot_diameter=0.4,
                 sensor=Sensor.disc(2.0), policy=StepPolicy.constant(0.05), max_steps=1500,
                 control_period=0.1)  # fmt: skip
    p = metrics(v, scenes_file="hand-made")["planners"]["primary"]
    # 100 moves of 0.05 m at 0.1 s: AT = 10 s, OT = 2.5 s, 8 OT = 20 s: 2.5 / 10
    assert p["mean_nav_metric"] == pytest.approx(0.25, rel=1e-12)


def test_vopf_validate_drives_the_shipped_unicycle_table(barn_path, tmp_path):
    """`--kinematics unicycle` takes the shipped unicycle table and its limits: the
    settings say so, the moves are control periods, and no move beats v_max."""
    from vopf_study.scenes.bundled import load_barn

    scenes = [s for i, s in enumerate(load_barn()) if i % 10 >= 7][:4]  # held-out worlds
    small = tmp_path / "held4.json"
    save_scenes(small, scenes, source="four held-out BARN worlds")
    out = tmp_path / "uni"
    proc = subprocess.run(
        [sys.executable, "-m", "vopf_study.cli.main", "validate", "--scenes", str(small),
         "--table", "default", "--kinematics", "unicycle", "--sensor", "lidar",
         "--robot-diameter", "0.4", "--range-noise", "0.02", "--dropout", "0.02",
         "--pose-noise", "0.01", "--seed", "1", "--no-widest", "--out", str(out)],
        capture_output=True, text=True,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["settings"]["table"] == "default-unicycle"
    assert m["kinematics"]["model"] == "unicycle" and m["kinematics"]["max_speed"] == 2.0
    assert m["settings"]["step_policy"]["fastest"] == pytest.approx(0.2)  # v_max dt: cruising
    p = m["planners"]["primary"]
    assert p["collision_rate"] == 0.0 and p["success_rate"] >= 0.75
    assert 0.0 < p["mean_nav_metric"] <= 0.5
    rows = [r.split(",") for r in (out / "scenes.csv").read_text().splitlines()[1:]]
    for r in rows:
        if r[1] == "primary" and r[2] == "reached":
            moves, length = int(r[3]), float(r[4])
            assert length <= 2.0 * 0.1 * moves + 1e-9  # v_max 2 m/s, 0.1 s periods
