"""Study files: the paper's parse; every defect is an error naming the file and the key."""

from __future__ import annotations

from pathlib import Path

import pytest
from _study_files import PARETO, SWEEP, write

from vopf_study.cli.run import default_studies_dir
from vopf_study.studies.config import StudyError, load_study

STUDIES = default_studies_dir()


def test_paper_studies_parse() -> None:
    s32 = load_study(STUDIES / "paper_3_2.toml")
    assert s32.kind == "sweep" and s32.study.section == "3.2"
    assert [(c.robot_diameter, c.step_size, c.safety_margin, c.eta) for c in s32.cases] == [
        (0.3, 0.1, 0.15, 1.0),
        (0.4, 0.1, 0.2, 1.0),
    ]
    s33 = load_study(STUDIES / "paper_3_3.toml")
    c = s33.cases[0]
    assert (c.robot_diameter, c.step_size, c.safety_margin, c.lambda_eta) == (0.7, 0.35, 0.35, True)
    assert c.paper_lambda == 0.8 and c.paper_lambda_eta == (0.6, 5.15)
    assert s33.sweep.eta_bounds == (1.0, 6.0)
    assert {v.choice for v in s33.sensitivity} >= {"geometry", "window", "eta", "goal"}
    s34 = load_study(STUDIES / "paper_3_4.toml")
    assert s34.pareto.step_levels == 10 and s34.pareto.eta_bounds == (0.0, 6.0)
    assert [(r.robot_radius, r.safety_margin) for r in s34.robots] == [(0.35, 0.2625), (0.3, 0.225)]
    assert s34.objectives.preset == "sec_3_4"
    assert s34.figure_8 is not None and s34.figure_8.eta_values == (1.0, 3.0, 5.0, 7.0, 9.0)


def test_resolved_config_hash_is_stable_and_sensitive(tmp_path: Path) -> None:
    a = load_study(write(tmp_path, "a.toml", PARETO))
    b = load_study(write(tmp_path, "b.toml", PARETO + "\n# a comment changes nothing\n"))
    c = load_study(write(tmp_path, "c.toml", PARETO.replace("n_gen = 8", "n_gen = 9")))
    assert a.sha256() == b.sha256() != c.sha256()
    assert a.to_json()["nsga"]["mutation_eta"] == 20.0  # defaults filled in


def test_a_rollout_memory_is_read_and_a_file_without_one_keeps_its_hash(tmp_path: Path) -> None:
    from vopf_runtime.memory import Memory  # what the keys build

    plain = PARETO + '\n[rollout]\nsensor = "disc"\n'
    a = load_study(write(tmp_path, "a.toml", plain))
    assert a.rollout.memory is None and "memory" not in a.to_json()["rollout"]
    b = load_study(write(tmp_path, "b.toml", plain + "memory = false\n"))
    assert b.sha256() == a.sha256()
    c = load_study(write(tmp_path, "c.toml", plain + "memory = true\nmemory_pose_gain = 0.1\n"))
    assert c.rollout.memory == Memory(pose_gain=0.1) and c.sha256() != a.sha256()
    assert c.to_json()["rollout"]["memory"] == {"depth": 50, "gate": 0.07, "forget": 5,
                                                 "pose_gain": 0.1}  # fmt: skip


BAD = [
    # (description, text transform, message fragments)
    ("unknown top key", lambda t: t + "\n[extra]\nx = 1\n", ["unknown key `extra`"]),
    (
        "unknown key in a table",
        lambda t: t.replace("n_gen = 8", "n_gen = 8\nngen = 3"),
        ["unknown key `nsga.ngen`"],
    ),
    (
        "unknown key in an array of tables",
        lambda t: t.replace("margin_factor = 0.75", 'margin_factor = 0.75\ncolour = "red"'),
        ["unknown key `robot[0].colour`"],
    ),
    (
        "wrong type",
        lambda t: t.replace("pop_size = 30", 'pop_size = "30"'),
        ["`nsga.pop_size` must be an integer >= 4", "'30'"],
    ),
    (
        "float for an integer",
        lambda t: t.replace("pop_size = 30", "pop_size = 30.0"),
        ["`nsga.pop_size` must be an integer"],
    ),
    (
        "bool for a number",
        lambda t: t.replace("robot_diameter = 0.7", "robot_diameter = true"),
        ["`robot[0].robot_diameter` must be a finite number > 0", "True"],
    ),
    (
        "out of range",
        lambda t: t.replace("robot_diameter = 0.7", "robot_diameter = -0.7"),
        ["`robot[0].robot_diameter` must be a finite number > 0", "-0.7"],
    ),
    (
        "nan",
        lambda t: t.replace("robot_diameter = 0.7", "robot_diameter = nan"),
        ["`robot[0].robot_diameter` must be a finite number"],
    ),
    (
        "missing required",
        lambda t: t.replace("robot_diameter = 0.7\n", ""),
        ["missing required key `robot[0].robot_diameter`"],
    ),
    (
        "bad choice",
        lambda t: t.replace('kind = "pareto"', 'kind = "grid"'),
        ["`study.kind` must be one of ['sweep', 'pareto', 'dwa']", "'grid'"],
    ),
    (
        "table of the other kind",
        lambda t: t + "\n[sweep]\nlambda_count = 9\n",
        ["unknown key `sweep`"],
    ),
    ("no robot", lambda t: t.split("[[robot]]")[0], ["needs at least one [[robot]]"]),
    (
        "dangling figure robot",
        lambda t: t.replace('robot = "r035"\nlambda', 'robot = "x"\nlambda'),
        ["`figure_8.robot` must be the label of a [[robot]]", "'x'"],
    ),
    (
        "bounds not increasing",
        lambda t: t.replace("step_levels = 3", "step_levels = 3\neta_bounds = [6.0, 1.0]"),
        ["`pareto.eta_bounds` must be strictly increasing"],
    ),
    (
        "bounds wrong length",
        lambda t: t.replace("step_levels = 3", "step_levels = 3\neta_bounds = [1.0]"),
        ["`pareto.eta_bounds` must be a list of 2 numbers"],
    ),
    (
        "margin given twice",
        lambda t: t.replace("margin_factor = 0.75", "margin_factor = 0.75\nsafety_margin = 0.2"),
        ["exclude each other"],
    ),
    (
        "pop smaller than levels",
        lambda t: t.replace("pop_size = 30", "pop_size = 5").replace(
            "step_levels = 3", "step_levels = 6"
        ),
        ["`nsga.pop_size` must be at least"],
    ),
    (
        "memory options without the memory",
        lambda t: t + '\n[rollout]\nsensor = "disc"\nmemory_gate = 0.05\n',
        ["`rollout.memory_gate` must be given only with `memory = true`", "0.05"],
    ),
    (
        "memory with the lidar",
        lambda t: t + '\n[rollout]\nsensor = "lidar"\nmemory = true\n',
        ['`rollout.sensor` must be "disc" with `memory = true`', "'lidar'"],
    ),
    (
        "memory pose gain above 1",
        lambda t: t + '\n[rollout]\nsensor = "disc"\nmemory = true\nmemory_pose_gain = 1.5\n',
        ["`rollout.memory_pose_gain` must be a finite number > 0 and <= 1", "1.5"],
    ),
    (
        "label naming files",
        lambda t: t.replace('label = "r035"', 'label = "../r"'),
        ["`robot[0].label` must be letters, digits"],
    ),
]


@pytest.mark.parametrize(("text_of", "fragments"), [b[1:] for b in BAD], ids=[b[0] for b in BAD])
def test_bad_pareto_files_name_the_key(tmp_path: Path, text_of, fragments) -> None:  # type: ignore[no-untyped-def]
    path = write(tmp_path, "bad.toml", text_of(PARETO))
    with pytest.raises(StudyError) as err:
        load_study(path)
    msg = str(err.value)
    assert msg.startswith(str(path) + ":")
    for f in fragments:
        assert f in msg, msg


def test_bad_sweep_files_name_the_key(tmp_path: Path) -> None:
    cases = [
        (SWEEP.replace('case = "d040"', 'case = "d999"'), "`sensitivity[0].case` must be"),
        (SWEEP.replace('choice = "window"', 'choice = "colour"'), "`sensitivity[0].choice`"),
        (SWEEP.replace('figures = ["figure_5"', 'figures = ["figure_99"'), "`case[0].figures`"),
        (SWEEP.replace("lambda_eta = true", "lambda_eta = 1"), "`case[0].lambda_eta` must be true"),
        (SWEEP.replace("lambda_count = 19", "lambda_count = 0"), "`sweep.lambda_count` must be"),
        (
            SWEEP + '\n[[case]]\nlabel = "d040"\nrobot_diameter = 0.5\nstep_size = 0.1\n',
            "`case[1].label` must be unique",
        ),
        (
            SWEEP.replace('[scene]\nbuiltin = "paper-figure-2"', '[scene]\nbuiltin = "x"'),
            "`scene.builtin` must be one of",
        ),
    ]
    for text, fragment in cases:
        with pytest.raises(StudyError, match=r"bad\.toml") as err:
            load_study(write(tmp_path, "bad.toml", text))
        assert fragment in str(err.value), str(err.value)


def test_invalid_toml_names_the_line(tmp_path: Path) -> None:
    path = write(tmp_path, "broken.toml", '[study]\nkind = "sweep"\nname = \n')
    with pytest.raises(StudyError, match=r"broken.toml: invalid TOML: .*line 3"):
        load_study(path)


def test_missing_file_is_a_study_error(tmp_path: Path) -> None:
    with pytest.raises(StudyError, match="cannot read study file"):
        load_study(tmp_path / "nope.toml")


def test_missing_study_table(tmp_path: Path) -> None:
    with pytest.raises(StudyError, match=r"missing required table `\[study\]`"):
        load_study(write(tmp_path, "x.toml", "[scene]\noffset = 0.1\n"))
