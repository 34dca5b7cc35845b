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
