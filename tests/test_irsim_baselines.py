"""ir-sim's own behaviours beside ours (``vopf irsim --scenes ... --baselines``), headless.

Each baseline drives the same robot in the same world through the same pool and
loop as the ``vopf`` behaviour, and becomes a planner of the same metrics,
rows and figures.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import pytest

from vopf_runtime.kinematics import Unicycle
from vopf_study.cli.main import main
from vopf_study.scenes.format import Scene, save_scenes
from vopf_study.validation import irsim_baselines as peers
from vopf_study.validation.irsim_pool import IrsimSettings

# an open field: one obstacle 1.5 m off the straight line from the start to the goal
OPEN = Scene("open", (0.0, 0.0), (4.0, 0.0), ((2.0, 1.5, 0.2),), reference_path_length=4.0)
NAMES = ["rvo", "sfm", "dash"]


@pytest.mark.parametrize("kinematics", ["unicycle", "holonomic"])
def test_every_baseline_reaches_the_goal_of_an_open_world(
    kinematics: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Each baseline's run of an open world: a row of metrics.json beside the kernel's and
    ir-sim's (the same metrics), its columns in scenes.csv, its options in the record."""
    scenes = tmp_path / "open.json"
    save_scenes(scenes, [OPEN], source="tests: an open world")
    out = tmp_path / "out"
    args = ["irsim", "--scenes", str(scenes), "--robot-diameter", "0.4", "--kinematics",
            kinematics, "--max-speed", "1.0", "--baselines", ",".join(NAMES),
            "--baseline-option", "sfm.relaxation_time=0.4", "--baseline-option",
            "dash.angle_tolerance=0.05", "--workers", "2", "--out", str(out)]  # fmt: skip
    assert main(args) == 0
    printed = capsys.readouterr().out
    doc = json.loads((out / "metrics.json").read_text())
    assert list(doc["planners"]) == ["kernel", "irsim", *NAMES]
    ours = doc["planners"]["irsim"]
    rows = list(csv.DictReader(io.StringIO((out / "scenes.csv").read_text())))
    assert len(rows) == 1
    row = rows[0]
    for name in NAMES:
        m = doc["planners"][name]
        assert set(m) == set(ours)  # the same metrics as the other planners
        assert m["success_rate"] == 1.0 and m["collision_rate"] == 0.0, (name, m)
        assert m["max_steps_rate"] == 0.0 and m["unsafe_rate"] == 0.0
        assert m["mean_escapes"] == 0.0
        # the obstacle's surface is 1.3 m from the line; ir-sim's 64-gon is inscribed
        assert 0.6 < m["min_clearance"] < 1.31, (name, m["min_clearance"])
        assert 0.97 <= m["mean_path_ratio"] < 1.15, (name, m["mean_path_ratio"])  # 0.1 m short
        assert 0.0 < m["mean_nav_metric"] <= 0.5  # BARN's metric caps at 2x the optimal time
        assert row[f"{name}_status"] == "reached"
        length = float(row[f"{name}_path_length_m"])
        assert 3.9 < length < 4.6, (name, length)  # within ir-sim's 0.1 m of the goal
        steps = int(row[f"{name}_steps"])
        assert 39 <= steps < 80, (name, steps)  # 3.9 m at 1 m/s is 39 steps of 0.1 s
        assert float(row[f"{name}_min_clearance_m"]) == pytest.approx(m["min_clearance"])
        assert float(row[f"{name}_seconds"]) > 0.0
        assert f"\n{name} " in printed or printed.startswith(f"{name} ")
        record = doc["irsim"]["baselines"][name]
        assert record["behavior"] == name and record["steps"] == steps
    options = {n: doc["irsim"]["baselines"][n]["options"] for n in NAMES}
    assert options["rvo"] == {"vxmax": 1.0, "vymax": 1.0, "mode": "vo"}  # our top speed
    assert options["sfm"] == {"vmax": 1.0, "safety_radius": 0.2, "relaxation_time": 0.4}
    assert options["dash"] == {"angle_tolerance": 0.05}
    assert doc["agreement"]["n_scenes"] == 1  # the kernel against ir-sim's vopf only
    assert (out / "success.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_baseline_collides_where_it_must(tmp_path: Path) -> None:
    """dash goes straight at the goal: through an obstacle on the line it collides, at the
    obstacle (the same collision test as ours), where rvo goes round it."""
    from vopf_study.validation import irsim as cmp
    from vopf_study.validation.validate import Planner, fixed_levels

    wall = Scene("blocked", (0.0, 0.0), (4.0, 0.0), ((2.0, 0.0, 0.3),), reference_path_length=4.2)
    settings = IrsimSettings(robot_diameter=0.4, unicycle=Unicycle(1.0, 3.0, 2.0, 6.0, 0.1),
                             behavior={"accept_kinematics": True, "params": [0.6, 5.15]},
                             max_steps=300)  # fmt: skip
    baselines = peers.baseline_settings(["dash", "rvo"], {}, settings)
    primary = Planner("primary", fixed_levels(0.6, 5.15))
    c = cmp.compare([wall], primary, settings, margin=0.1, workers=1, baselines=baselines)
    assert [r.planner.name for r in c.validation.runs] == ["kernel", "irsim", "dash", "rvo"]
    dash, rvo = c.baselines["dash"][0], c.baselines["rvo"][0]
    assert dash.outcome == "collision" and dash.min_clearance == 0.0
    # it stops where the robot's disc meets the obstacle's: 2.0 - 0.3 - 0.2 = 1.5 m along
    assert 1.4 < float(dash.path[-1][0]) < 1.6 and abs(float(dash.path[-1][1])) < 1e-9
    assert cmp.irsim_outcomes(c, "dash") == ["collision"]
    assert rvo.outcome == "reached" and rvo.min_clearance > 0.1
    assert cmp.irsim_outcomes(c, "rvo") == ["reached"]
    row = cmp.scene_rows(c)[0]
    assert row["dash_status"] == "collision" and row["rvo_status"] == "reached"
    assert row["dash_steps"] == dash.steps and row["rvo_path_length_m"] == rvo.path_length


@pytest.mark.parametrize(
    ("text", "value"),
    [("2", 2), ("0.5", 0.5), ("-1e-3", -0.001), ("true", True), ("false", False),
     ("vo", "vo"), ("NaN", "NaN"), ("Infinity", "Infinity"), ("[1, 2]", "[1, 2]"),
     ("null", "null"), ('"vo"', '"vo"')],
)  # fmt: skip
def test_option_values_are_json_numbers_and_booleans_else_strings(text: str, value: object) -> None:
    got = peers.parse_value(text)
    assert got == value and type(got) is type(value)


def test_options_override_the_defaults_per_baseline() -> None:
    settings = IrsimSettings(robot_diameter=0.4, unicycle=Unicycle(1.5, 3.0, 2.0, 6.0, 0.1))
    names = peers.parse_baselines("sfm, rvo")
    assert names == ["sfm", "rvo"]
    options = peers.parse_options(["rvo.factor=2", "rvo.mode=hrvo", "sfm.vmax = 0.8"], names)
    assert options == {"sfm": {"vmax": 0.8}, "rvo": {"factor": 2, "mode": "hrvo"}}
    made = peers.baseline_settings(names, options, settings)
    assert made["rvo"].behavior == {"vxmax": 1.5, "vymax": 1.5, "mode": "hrvo", "factor": 2}
    assert made["rvo"].behavior_name == "rvo"
    assert made["sfm"].behavior == {"vmax": 0.8, "safety_radius": 0.2}
    assert made["sfm"].unicycle == settings.unicycle and made["sfm"].behavior_module is None
    omni = IrsimSettings(robot_diameter=0.4, speed=0.7)
    assert peers.BASELINES["sfm"].options(omni) == {"vmax": 0.7, "safety_radius": 0.2}
    assert math.isinf(peers.top_speed(IrsimSettings(robot_diameter=0.4, speed=math.inf)))


def test_a_new_baseline_is_one_entry(monkeypatch: pytest.MonkeyPatch) -> None:
    """Another behaviour plugs in with one entry of BASELINES (any option key then)."""
    monkeypatch.setitem(peers.BASELINES, "wander", peers.Baseline("dash", {"k": 1}, "test"))
    assert peers.parse_baselines("rvo,wander") == ["rvo", "wander"]
    assert peers.parse_options(["wander.anything=x"], ["wander"]) == {"wander": {"anything": "x"}}
    peers.check_registered(["wander"], "diff")  # ir-sim's dash under another name
    monkeypatch.setitem(peers.BASELINES, "nowhere", peers.Baseline("nowhere"))
    with pytest.raises(ValueError, match=r"^--baselines nowhere: expected ir-sim's behaviour "
                                         r"'nowhere' for a diff robot; found only \["):  # fmt: skip
        peers.check_registered(["nowhere"], "diff")


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["--baselines", "rvo,orca"],
         "--baselines rvo,orca: expected comma-separated names among ['dash', 'dwa', 'rvo', 'sfm']; "
         "found 'orca'"),
        (["--baselines", "rvo,,sfm"],
         "--baselines rvo,,sfm: expected comma-separated names among ['dash', 'dwa', 'rvo', 'sfm']; "
         "found an empty name"),
        (["--baselines", "rvo,rvo"],
         "--baselines rvo,rvo: expected each name once; found ['rvo'] twice"),
        (["--baselines", "rvo", "--baseline-option", "orca.factor=2"],
         "--baseline-option orca.factor=2: expected a baseline among ['dash', 'dwa', 'rvo', 'sfm']; "
         "found 'orca'"),
        (["--baselines", "rvo", "--baseline-option", "sfm.vmax=1"],
         "--baseline-option sfm.vmax=1: expected an option of a baseline that runs "
         "(--baselines rvo); found 'sfm'"),
        (["--baseline-option", "sfm.vmax=1"],
         "--baseline-option sfm.vmax=1: expected an option of a baseline that runs "
         "(--baselines not given); found 'sfm'"),
        (["--baselines", "sfm", "--baseline-option", "sfm.factor=2"],
         "--baseline-option sfm.factor=2: expected an option of ir-sim's sfm behaviour, one of "
         "['force_factor_desired', 'force_factor_obstacle', 'force_factor_social', 'gamma', "
         "'lambda_importance', 'n_angular', 'n_velocity', 'neighbor_threshold', "
         "'relaxation_time', 'safety_radius', 'sigma_obstacle', 'vmax']; found 'factor'"),
        (["--baselines", "sfm", "--baseline-option", "sfm=2"],
         "--baseline-option sfm=2: expected NAME.key=value (e.g. sfm.vmax=1.5); found 'sfm=2'"),
    ],
)  # fmt: skip
def test_bad_baselines_are_one_line(
    args: list[str], message: str, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "out"
    base = ["irsim", "--scenes", "barn", "--robot-diameter", "0.4", "--out", str(out)]
    assert main([*base, *args]) == 2
    err = capsys.readouterr().err
    assert err == f"vopf: error: {message}\n"
    assert not out.exists()  # nothing written before the error


def test_baselines_are_for_scenes_only(capsys: pytest.CaptureFixture[str]) -> None:
    world = Path(__file__).resolve().parents[1] / "studies" / "irsim" / "u_trap.yaml"
    assert main(["irsim", str(world), "--baselines", "rvo"]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (f"vopf: error: vopf irsim {world}: --baselines is for --scenes only; "
                   "expected none of them with a world file")  # fmt: skip


def test_the_dwa_baseline_senses_with_the_lidar_and_goes_round(tmp_path: Path) -> None:
    """Our DWA as ir-sim's `dwa` behaviour: it has the lidar (with ir-sim's noise), takes the
    shipped gains for the robot's size and speed, and passes an obstacle on the line,
    keeping the margin."""
    from vopf_runtime.dwa import shipped_dwa_table

    blocked = Scene(
        "blocked", (0.0, 0.0), (5.0, 0.0), ((2.5, 0.05, 0.3),), reference_path_length=5.2
    )
    scenes = tmp_path / "blocked.json"
    save_scenes(scenes, [blocked], source="tests: an obstacle on the line")
    out = tmp_path / "out"
    assert main(["irsim", "--scenes", str(scenes), "--robot-diameter", "0.4", "--kinematics",
                 "unicycle", "--range-noise", "0.02", "--baselines", "dwa", "--workers", "1",
                 "--quiet", "--out", str(out)]) == 0  # fmt: skip
    doc = json.loads((out / "metrics.json").read_text())
    m = doc["planners"]["dwa"]
    assert m["success_rate"] == 1.0 and m["collision_rate"] == 0.0
    assert m["min_clearance"] >= 0.10  # the margin, kept by the grown lidar hits
    entry = shipped_dwa_table().entry(0.4, 2.0)
    assert doc["irsim"]["baselines"]["dwa"]["options"] == {**entry.gains.to_json(), "keep": 0.1}
