"""Every bad input the ``vopf`` command refuses, with the one line it prints.

Each :class:`Case` builds its bad input inside a scratch folder ``D`` and gives
the command line; ``message`` is the exact line on standard error, with ``{D}``
standing for the folder. tests/test_errors.py runs every case and checks the
line, the exit status (2) and that no traceback is printed; docs/errors.md
lists the same cases (``python tests/error_cases.py`` prints its table, and a
test holds the two equal).
"""

from __future__ import annotations

import contextlib
import copy
import errno
import json
import os
import sys
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

REPO = Path(__file__).resolve().parents[1]
SMOKE = REPO / "studies" / "smoke.toml"
TABLE = REPO / "vopf_runtime" / "data" / "paper-table.json"

SWEEP = """\
[study]
kind = "sweep"
name = "bad"

[scene]
builtin = "paper-figure-2"

[sweep]
lambda_count = 9
"""

PARETO_HEAD = """\
[study]
kind = "pareto"
name = "bad"

[scene]
{scene}

[nsga]
pop_size = 10
n_gen = 2
"""

DWA_STUDY = """\
[study]
kind = "dwa"
name = "bad"

[scene]
bundled = "barn"

[rollout]
{rollout}

[[robot]]
label = "d040"
robot_diameter = 0.4
margin_factor = 1.0
{extra}"""

ROBOT = """
[[robot]]
label = "d040"
robot_diameter = 0.4
margin_factor = 1.0
"""


@dataclass(frozen=True)
class Case:
    id: str
    group: str
    what: str
    setup: Callable[[Path], list[str]]
    fault: str | None = None  # "enospc": the disk is full (os.fsync fails) from the start
    fault_after: int = 0  # ... after this many successful fsyncs

    @property
    def message(self) -> str:
        return MESSAGES[self.id]


def _write(path: Path, text: str | bytes) -> Path:
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def _study(text: str) -> Callable[[Path], list[str]]:
    def setup(d: Path) -> list[str]:
        return ["run", str(_write(d / "study.toml", text)), "--out", str(d / "out")]

    return setup


def _smoke_with(old: str, new: str) -> str:
    text = SMOKE.read_text(encoding="utf-8")
    assert old in text, old
    return text.replace(old, new, 1)


GOOD_SCENE = {"name": "s", "start": [0.0, 0.0], "goal": [3.0, 0.0], "obstacles": [[1.5, 0.4, 0.2]]}


def _scene_doc(**changes: Any) -> dict[str, Any]:
    doc: dict[str, Any] = {
        "format": "vopf-scenes/1",
        "source": "test",
        "note": "",
        "units": "metres; obstacles are [x, y, radius] discs",
        "scenes": [copy.deepcopy(GOOD_SCENE)],
    }
    for k, v in changes.items():
        if k.startswith("scene_"):
            doc["scenes"][0][k[len("scene_") :]] = v
        else:
            doc[k] = v
    return doc


def _scenes(content: str | bytes | dict[str, Any]) -> Callable[[Path], list[str]]:
    """A Pareto study whose `[scene] file` is the bad scene file."""

    def setup(d: Path) -> list[str]:
        text = json.dumps(content) if isinstance(content, dict) else content
        _write(d / "scenes.json", text)
        study = PARETO_HEAD.format(scene='file = "scenes.json"') + ROBOT
        return ["run", str(_write(d / "study.toml", study)), "--out", str(d / "out")]

    return setup


def _table_doc() -> dict[str, Any]:
    return json.loads(TABLE.read_text(encoding="utf-8"))


def _sealed(change: Callable[[dict[str, Any]], None]) -> dict[str, Any]:
    """The shipped paper table, changed, with its hash recomputed over the change."""
    from vopf_runtime.codec import content_sha256

    doc = _table_doc()
    change(doc)
    doc["content_sha256"] = content_sha256(doc)
    return doc


def _table(content: str | bytes | Callable[[], dict[str, Any]]) -> Callable[[Path], list[str]]:
    """``vopf validate`` with a bad ``--table`` file (and a good scene file)."""

    def setup(d: Path) -> list[str]:
        _write(d / "scenes.json", json.dumps(_scene_doc()))
        text = content if isinstance(content, (str, bytes)) else json.dumps(content(), indent=1)
        _write(d / "table.json", text)
        return ["validate", "--scenes", str(d / "scenes.json"), "--table", str(d / "table.json"),
                "--robot-diameter", "0.4", "--out", str(d / "val")]  # fmt: skip

    return setup


def _set(path: tuple[Any, ...], value: Any) -> Callable[[dict[str, Any]], None]:
    def change(doc: dict[str, Any]) -> None:
        node = doc
        for p in path[:-1]:
            node = node[p]
        if value is _DELETE:
            del node[path[-1]]
        else:
            node[path[-1]] = value

    return change


_DELETE = object()


def _swap_steps(doc: dict[str, Any]) -> None:
    steps = doc["robots"][0]["steps"]
    steps[0], steps[1] = steps[1], steps[0]


def _table_text(doc: dict[str, Any], old: str, new: str) -> str:
    text = json.dumps(doc, indent=1)
    assert old in text, old
    return text.replace(old, new, 1)


def _run_dir(d: Path, *, complete: bool) -> Path:
    """A small run directory made by hand: marker, run.json and study.toml."""
    out = d / "run"
    out.mkdir()
    _write(out / ".vopf-output", '{"kind": "run"}\n')
    _write(out / "study.toml", SMOKE.read_text(encoding="utf-8"))
    from vopf_study.studies.config import load_study

    sha = load_study(SMOKE).sha256()
    run = {"study": "smoke", "study_file": str(SMOKE), "study_dir": str(SMOKE.parent),
           "config_sha256": sha, "seed": 7, "completed": complete, "started": "x"}  # fmt: skip
    _write(out / "run.json", json.dumps(run))
    if complete:
        _write(out / "complete", "{}\n")
    return out


_HELD: list[int] = []


def _resume(kind: str) -> Callable[[Path], list[str]]:
    def setup(d: Path) -> list[str]:
        if kind == "missing":
            return ["run", "--resume", str(d / "nowhere")]
        if kind == "foreign":
            (d / "photos").mkdir()
            _write(d / "photos" / "cat.jpg", b"\xff\xd8")
            return ["run", "--resume", str(d / "photos")]
        if kind == "not-set-up":
            (d / "run").mkdir()
            _write(d / "run" / ".vopf-output", '{"kind": "run"}\n')
            return ["run", "--resume", str(d / "run")]
        if kind == "edited":
            out = _run_dir(d, complete=False)
            text = (out / "study.toml").read_text().replace("n_gen = 20", "n_gen = 21")
            _write(out / "study.toml", text)
            return ["run", "--resume", str(out)]
        if kind == "running":  # another process holds the run's lock
            import fcntl

            out = _run_dir(d, complete=False)
            (out / "checkpoint").mkdir()
            fd = os.open(out / "checkpoint" / "lock", os.O_RDWR | os.O_CREAT)
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            _HELD.append(fd)  # held as long as this process lives, as by a running `vopf run`
            return ["run", "--resume", str(out)]
        if kind in ("corrupt-checkpoint", "other-version", "old-format"):
            import pickle

            from vopf_study.optimize.checkpoint import FORMAT

            out = _run_dir(d, complete=False)
            (out / "checkpoint").mkdir()
            state = pickle.dumps({"format": FORMAT - (kind == "old-format"),
                                  "identity": {"seed": 7, "pymoo": "0.1"},
                                  "parts": {}, "current": None})  # fmt: skip
            data = state[: len(state) // 2] if kind == "corrupt-checkpoint" else state
            _write(out / "checkpoint" / "state.pkl", data)
            return ["run", "--resume", str(out)]
        if kind == "with-study":
            return ["run", str(SMOKE), "--resume", str(_run_dir(d, complete=False))]
        raise AssertionError(kind)

    return setup


def _small_study() -> Any:
    import tomllib

    from vopf_study.studies.config import parse_study

    text = SMOKE.read_text(encoding="utf-8").replace("n_gen = 20", "n_gen = 3")

    return parse_study(tomllib.loads(text), where="small.toml")


def _export(kind: str) -> Callable[[Path], list[str]]:
    def setup(d: Path) -> list[str]:
        if kind == "missing":
            return ["export", str(d / "nowhere"), "--out", str(d / "t.json")]
        if kind == "incomplete":
            return ["export", str(_run_dir(d, complete=False)), "--out", str(d / "t.json")]
        if kind == "complete":
            from vopf_study.runs.execute import run_study

            run_study(_small_study(), d / "run", progress=None)
            return ["export", str(d / "run"), "--out", str(d / "t.json")]
        if kind == "exists":
            _write(d / "t.json", "{}")
            return ["export", str(_run_dir(d, complete=True)), "--out", str(d / "t.json")]
        raise AssertionError(kind)

    return setup


def _irsim(*extra: str) -> Callable[[Path], list[str]]:
    return lambda d: ["irsim", "--scenes", "barn", "--robot-diameter", "0.4",
                      "--out", str(d / "out"), *extra]  # fmt: skip


def _out_under_file(d: Path) -> list[str]:
    _write(d / "a-file", "")
    return ["run", str(SMOKE), "--out", str(d / "a-file" / "run")]


def _out_exists(d: Path) -> list[str]:
    (d / "out").mkdir()
    return ["run", str(SMOKE), "--out", str(d / "out")]


def _out_foreign_force(d: Path) -> list[str]:
    (d / "out").mkdir()
    _write(d / "out" / "thesis.tex", "")
    return ["run", str(SMOKE), "--out", str(d / "out"), "--force"]


CASES: list[Case] = [
    # --- study files ------------------------------------------------------------
    Case("study-missing", "study file", "the study file does not exist",
         lambda d: ["run", str(d / "nothere.toml"), "--out", str(d / "out")]),
    Case("study-not-utf8", "study file", "not UTF-8 text",
         lambda d: ["run", str(_write(d / "study.toml", b"\xff\xfe[")), "--out", str(d / "out")]),
    Case("study-invalid-toml", "study file", "invalid TOML (names the line and column)",
         _study('[study]\nkind = "pareto"\nname = \n')),
    Case("study-unknown-key", "study file", "an unknown key",
         _study(_smoke_with("pop_size = 40", "pop_size = 40\npopsize = 40"))),
    Case("study-unknown-table", "study file", "an unknown table",
         _study(_smoke_with("[nsga]", "[nsgaa]\nx = 1\n\n[nsga]"))),
    Case("study-wrong-type", "study file", "a wrong type",
         _study(_smoke_with("pop_size = 40", 'pop_size = "forty"'))),
    Case("study-bool-for-int", "study file", "a boolean where an integer belongs",
         _study(_smoke_with("n_gen = 20", "n_gen = true"))),
    Case("study-out-of-range", "study file", "an out-of-range value",
         _study(_smoke_with("pop_size = 40", "pop_size = 0"))),
    Case("study-bad-bounds", "study file", "bounds in the wrong order",
         _study(_smoke_with("lambda_bounds = [0.01, 0.99]", "lambda_bounds = [0.9, 0.2]"))),
    Case("study-bad-choice", "study file", "a value not among the choices",
         _study(_smoke_with('policy = "min-F"', 'policy = "best"'))),
    Case("study-no-steps", "study file", "an empty step list (zero step levels)",
         _study(_smoke_with("step_levels = 10", "step_levels = 0"))),
    Case("study-no-robots", "study file", "an empty robot list (a Pareto study)",
         _study(PARETO_HEAD.format(scene='builtin = "paper-figure-2"'))),
    Case("study-no-cases", "study file", "an empty case list (a sweep study)",
         _study(SWEEP)),
    Case("study-missing-key", "study file", "a required key missing",
         _study(_smoke_with('kind = "pareto"\n', ""))),
    Case("study-scene-missing", "study file", "its scene file does not exist",
         _study(PARETO_HEAD.format(scene='file = "none.json"') + ROBOT)),
    Case("study-bundled-unknown", "study file", "an unknown bundled scene set",
         _study(PARETO_HEAD.format(scene='bundled = "barm"') + ROBOT)),
    Case("study-scene-twice", "study file", "two scene sources (a file and a bundled set)",
         _study(PARETO_HEAD.format(scene='bundled = "barn"\nfile = "x.json"') + ROBOT)),
    Case("study-dropout", "study file", "a dropout of 1 or more",
         _study(PARETO_HEAD.format(scene='builtin = "paper-figure-2"') + ROBOT
                + '\n[rollout]\nsensor = "lidar"\ndropout = 1.0\n')),
    Case("study-unicycle-limit", "study file", "a unicycle limit that is not > 0",
         _study(PARETO_HEAD.format(scene='builtin = "paper-figure-2"') + ROBOT
                + '\n[rollout]\nkinematics = "unicycle"\nmax_accel = 0\n')),
    Case("study-holonomic-limit", "study file", "a unicycle limit for a holonomic robot",
         _study(PARETO_HEAD.format(scene='builtin = "paper-figure-2"') + ROBOT
                + "\n[rollout]\nmax_speed = 1.5\n")),
    Case("study-noise-full-sensor", "study file", "noise with every obstacle known (no sensor)",
         _study(PARETO_HEAD.format(scene='builtin = "paper-figure-2"') + ROBOT
                + "\n[rollout]\npose_noise = 0.01\n")),
    Case("study-negative-margin", "study file", "a negative success margin",
         _study(PARETO_HEAD.format(scene='builtin = "paper-figure-2"') + ROBOT
                + '\n[rollout]\nsensor = "disc"\nmargin = -0.1\n')),
    Case("study-robot-keep", "study file", "a robot's negative kept clearance",
         _study(PARETO_HEAD.format(scene='builtin = "paper-figure-2"') + ROBOT
                + "keep = -0.05\n")),
    Case("study-negative-sigma", "study file", "a negative noise sigma",
         _study(PARETO_HEAD.format(scene='builtin = "paper-figure-2"') + ROBOT
                + '\n[rollout]\nsensor = "lidar"\nrange_noise = -0.02\n')),
    # --- scene files ------------------------------------------------------------
    Case("scene-invalid-json", "scene file", "invalid JSON (names the line)",
         _scenes('{"format": "vopf-scenes/1",\n "scenes": [,]}')),
    Case("scene-wrong-format", "scene file", "a wrong `format`",
         _scenes(_scene_doc(format="vopf-scenes/2"))),
    Case("scene-nan", "scene file", "a NaN literal",
         _scenes(json.dumps(_scene_doc()).replace("0.4, 0.2", "NaN, 0.2"))),
    Case("scene-infinite", "scene file", "an infinite number (1e999)",
         _scenes(json.dumps(_scene_doc()).replace("3.0, 0.0", "1e999, 0.0"))),
    Case("scene-negative-radius", "scene file", "a negative obstacle radius",
         _scenes(_scene_doc(scene_obstacles=[[1.5, 0.4, -0.2]]))),
    Case("scene-start-inside", "scene file", "the start inside an obstacle",
         _scenes(_scene_doc(scene_obstacles=[[0.1, 0.0, 0.3]]))),
    Case("scene-goal-inside", "scene file", "the goal inside an obstacle",
         _scenes(_scene_doc(scene_obstacles=[[1.5, 0.4, 0.2], [2.9, 0.1, 0.5]]))),
    Case("scene-empty", "scene file", "an empty scene list",
         _scenes(_scene_doc(scenes=[]))),
    Case("scene-bad-point", "scene file", "a start that is not a point [x, y]",
         _scenes(_scene_doc(scene_start=[0.0]))),
    Case("scene-unknown-key", "scene file", "an unknown key in a scene",
         _scenes(_scene_doc(scene_colour="red"))),
    Case("scenes-unknown-name", "scene file",
         "`vopf validate --scenes` names neither a bundled set nor a file",
         lambda d: ["validate", "--scenes", "barm", "--robot-diameter", "0.4",
                    "--out", str(d / "val")]),
    # --- tables -----------------------------------------------------------------
    Case("table-missing", "table file", "the table file does not exist",
         lambda d: [*_table("{}")(d)[:4], str(d / "none.json"), *_table("{}")(d)[5:]]),
    Case("table-invalid-json", "table file", "invalid JSON",
         _table('{"schema_version": "1.0.0",\n "robots": [}')),
    Case("table-truncated", "table file", "truncated text",
         _table(TABLE.read_text()[:500])),
    Case("table-nan", "table file", "a NaN",
         _table(_table_text(_table_doc(), '"lambda": ', '"lambda": NaN, "x": '))),
    Case("table-infinite", "table file", "an infinite number",
         _table(_table_text(_table_doc(), '"eta": ', '"eta": 1e999, "x": '))),
    Case("table-missing-field", "table file", "a missing field",
         _table(lambda: _sealed(_set(("robots", 0, "safety_margin"), _DELETE)))),
    Case("table-unknown-field", "table file", "an unknown field",
         _table(lambda: _sealed(_set(("robots", 0, "colour"), "red")))),
    Case("table-wrong-type", "table file", "a wrong type",
         _table(lambda: _sealed(_set(("robots", 0, "robot_diameter"), "0.3")))),
    Case("table-lambda-range", "table file", "lam outside (0, 1]",
         _table(lambda: _sealed(_set(("robots", 0, "steps", 0, "lambda"), 1.5)))),
    Case("table-eta-range", "table file", "eta <= 0",
         _table(lambda: _sealed(_set(("robots", 0, "steps", 0, "eta"), 0.0)))),
    Case("table-undetermined", "table file", "`undetermined` names an unknown parameter",
         _table(lambda: _sealed(_set(("robots", 0, "steps", 0, "undetermined"), ["speed"])))),
    Case("table-negative-keep", "table file", "a negative kept clearance (schema 1.2)",
         _table(lambda: _sealed(_set(("robots", 0, "keep"), -0.1)))),
    Case("table-noise-dropout", "table file", "a trained-for dropout outside [0, 1)",
         _table(lambda: _sealed(_set(("robots", 0, "noise"), {"range_sigma": 0.02,
                "dropout": 1.0, "pose_sigma": 0.01, "seed": 1})))),
    Case("table-memory-gain", "table file", "a memory's pose gain outside (0, 1] (schema 1.3)",
         _table(lambda: _sealed(_set(("robots", 0, "memory"), {"depth": 50, "gate": 0.07,
                "forget": 5, "pose_gain": 1.5})))),
    Case("table-memory-depth", "table file", "a memory's depth that is not an integer >= 1",
         _table(lambda: _sealed(_set(("robots", 0, "memory"), {"depth": 2.5, "gate": 0.07,
                "forget": 5, "pose_gain": 0.1})))),
    Case("table-steps-order", "table file", "step sizes not strictly increasing",
         _table(lambda: _sealed(_swap_steps))),
    Case("table-major", "table file", "an unknown schema major version",
         _table(lambda: _sealed(_set(("schema_version",), "2.0.0")))),
    Case("table-hash", "table file", "a content_sha256 that does not match",
         _table(lambda: {**_table_doc(), "content_sha256": "0" * 64})),
    Case("table-tampered", "table file", "a value changed after sealing",
         _table(lambda: _set(("robots", 0, "steps", 0, "eta"), 1.25)(d := _table_doc()) or d)),
    # --- command-line arguments -----------------------------------------------------
    Case("out-exists", "arguments", "`--out` exists (no --force)", _out_exists),
    Case("out-foreign", "arguments", "`--force` on a folder vopf did not make",
         _out_foreign_force),
    Case("out-under-file", "arguments", "`--out` below a regular file (unwritable)",
         _out_under_file),
    Case("out-unwritable", "arguments", "`--out` on a read-only file system",
         lambda d: ["run", str(SMOKE), "--out", "/sys/vopf-run"]),
    Case("run-no-study", "arguments", "`vopf run` with neither a study file nor --resume",
         lambda d: ["run", "--out", str(d / "out")]),
    Case("resume-missing", "arguments", "`--resume` of a folder that does not exist",
         _resume("missing")),
    Case("resume-foreign", "arguments", "`--resume` of a folder vopf did not make",
         _resume("foreign")),
    Case("resume-not-set-up", "arguments", "`--resume` of a run killed before it was set up",
         _resume("not-set-up")),
    Case("resume-edited", "arguments", "`--resume` after its study.toml was edited",
         _resume("edited")),
    Case("resume-running", "arguments", "`--resume` of a run another process is running",
         _resume("running")),
    Case("resume-corrupt-checkpoint", "arguments", "`--resume` with a damaged checkpoint",
         _resume("corrupt-checkpoint")),
    Case("resume-other-version", "arguments",
         "`--resume` of a checkpoint from another library version", _resume("other-version")),
    Case("resume-old-format", "arguments",
         "`--resume` of a checkpoint an older vopf wrote (another checkpoint format)",
         _resume("old-format")),
    Case("resume-with-study", "arguments", "`--resume` with a study file as well",
         _resume("with-study")),
    Case("export-missing", "arguments", "`vopf export` of a folder that does not exist",
         _export("missing")),
    Case("export-incomplete", "arguments", "`vopf export` of a run that did not complete",
         _export("incomplete")),
    Case("export-exists", "arguments", "`vopf export --out` exists (no --force)",
         _export("exists")),
    Case("export-disk-full", "arguments", "`vopf export` on a full disk (no partial file left)",
         _export("complete"), fault="enospc"),
    Case("run-disk-full", "arguments", "`vopf run` when the disk fills up during the run",
         # one process: the fault is injected into this one's writes, not its workers'
         lambda d: ["run", str(SMOKE), "--out", str(d / "out"), "--workers", "1"],
         fault="enospc", fault_after=40),
    Case("validate-baseline-unknown", "arguments",
         "`vopf validate --baselines` names an unknown baseline",
         lambda d: ["validate", "--scenes", "barn", "--robot-diameter", "0.4", "--baselines",
                    "dwa,orca", "--out", str(d / "out")]),
    Case("validate-dwa-holonomic", "arguments",
         "`vopf validate --baselines dwa` with a holonomic robot",
         lambda d: ["validate", "--scenes", "barn", "--robot-diameter", "0.4", "--baselines",
                    "dwa", "--out", str(d / "out")]),
    Case("validate-memory-lidar", "arguments",
         "`vopf validate --memory` with lidar sensing (the memory remembers discs)",
         lambda d: ["validate", "--scenes", "barn", "--robot-diameter", "0.4", "--sensor",
                    "lidar", "--memory", "--out", str(d / "out")]),
    Case("validate-memory-option-alone", "arguments",
         "`vopf validate --memory-gate` (or -depth, -forget, -pose-gain) with `--no-memory`, "
         "or without `--memory` where the table entry has no memory",
         lambda d: ["validate", "--scenes", "barn", "--robot-diameter", "0.4", "--no-memory",
                    "--memory-gate", "0.1", "--out", str(d / "out")]),
    Case("validate-memory-pose-gain", "arguments",
         "`vopf validate --memory-pose-gain` above 1",
         lambda d: ["validate", "--scenes", "barn", "--robot-diameter", "0.4", "--memory",
                    "--memory-pose-gain", "1.5", "--out", str(d / "out")]),
    Case("study-dwa-holonomic", "study file", "a dwa study with a holonomic robot",
         _study(DWA_STUDY.format(rollout="", extra=""))),
    Case("study-dwa-pareto-table", "study file", "a dwa study with a `[pareto]` table",
         _study(DWA_STUDY.format(rollout='kinematics = "unicycle"', extra="[pareto]\n"))),
    Case("irsim-baseline-unknown", "arguments", "`vopf irsim --baselines` names an unknown baseline",
         _irsim("--baselines", "rvo,orca")),
    Case("irsim-baseline-option-unknown", "arguments",
         "`--baseline-option` of an unknown baseline",
         _irsim("--baselines", "rvo", "--baseline-option", "orca.factor=2")),
    Case("irsim-baseline-option-not-run", "arguments",
         "`--baseline-option` of a baseline not among `--baselines`",
         _irsim("--baselines", "rvo", "--baseline-option", "sfm.vmax=1")),
    Case("irsim-baseline-option-key", "arguments",
         "`--baseline-option` with a key the behaviour does not read",
         _irsim("--baselines", "sfm", "--baseline-option", "sfm.factor=2")),
    Case("irsim-baseline-option-malformed", "arguments", "`--baseline-option` not NAME.key=value",
         _irsim("--baselines", "sfm", "--baseline-option", "sfm=2")),
]  # fmt: skip

# the line after `vopf: error: `; {D} the scratch folder, {REPO} the checkout, {*} anything
MESSAGES: dict[str, str] = {
    'study-negative-margin': '{D}/study.toml: `rollout.margin` must be a finite number >= 0; got -0.1',
    'study-robot-keep': '{D}/study.toml: `robot[0].keep` must be a finite number >= 0; got -0.05',
    'study-negative-sigma': '{D}/study.toml: `rollout.range_noise` must be a finite number >= 0; got -0.02',
    'table-negative-keep': '{D}/table.json: robots[0].keep: expected a number >= 0; found -0.1 (a number)',
    'table-memory-gain': '{D}/table.json: robots[0].memory.pose_gain: expected a weight in (0, 1]; found 1.5 (a number)',
    'table-memory-depth': '{D}/table.json: robots[0].memory.depth: expected an integer >= 1; found 2.5 (a number)',
    'table-noise-dropout': '{D}/table.json: robots[0].noise.dropout: expected a probability in [0, 1); found 1.0 (a number)',
    'study-missing': '{D}/nothere.toml: cannot read study file: No such file or directory',
    'study-not-utf8': '{D}/study.toml: study file is not UTF-8 text: invalid start byte',
    'study-invalid-toml': '{D}/study.toml: invalid TOML: Invalid value (at line 3, column 8)',
    'study-unknown-key': "{D}/study.toml: unknown key `nsga.popsize`; expected one of ['crossover_eta', 'crossover_prob', 'crowding', 'mutation_eta', 'n_gen', 'pop_size']",
    'study-unknown-table': "{D}/study.toml: unknown key `nsgaa`; expected one of ['grid', 'nsga', 'objectives', 'pareto', 'robot', 'rollout', 'scene', 'study', 'table']",
    'study-wrong-type': "{D}/study.toml: `nsga.pop_size` must be an integer >= 4; got 'forty'",
    'study-bool-for-int': '{D}/study.toml: `nsga.n_gen` must be an integer >= 1; got True',
    'study-out-of-range': '{D}/study.toml: `nsga.pop_size` must be an integer >= 4; got 0',
    'study-bad-bounds': '{D}/study.toml: `pareto.lambda_bounds` must be strictly increasing; got [0.9, 0.2]',
    'study-bad-choice': "{D}/study.toml: `table.policy` must be one of ['min-F', 'knee', 'safest']; got 'best'",
    'study-no-steps': '{D}/study.toml: `pareto.step_levels` must be an integer >= 1; got 0',
    'study-no-robots': '{D}/study.toml: a pareto study needs at least one [[robot]]; got none',
    'study-no-cases': '{D}/study.toml: a sweep study needs at least one [[case]]; got none',
    'study-missing-key': '{D}/study.toml: missing required key `study.kind`',
    'study-scene-missing': '{D}/none.json: cannot read scene file: No such file or directory',
    'study-bundled-unknown': "{D}/study.toml: `scene.bundled` must be one of ['barn']; got 'barm'",
    'study-scene-twice': '{D}/study.toml: `scene.file` and `scene.bundled` exclude each other; give one',
    'study-unicycle-limit': '{D}/study.toml: `rollout.max_accel` must be a finite number > 0; got 0',
    'study-holonomic-limit': '{D}/study.toml: `rollout.max_speed` must be given only with kinematics = "unicycle" (a holonomic robot has no such limit); got 1.5',
    'study-dropout': '{D}/study.toml: `rollout.dropout` must be a probability in [0, 1); got 1.0',
    'study-noise-full-sensor': "{D}/study.toml: `rollout.sensor` must be disc or lidar sensing with noise (full knowledge senses nothing); got 'full'",
    'scene-invalid-json': '{D}/scenes.json: invalid JSON at line 2: Expecting value',
    'scene-wrong-format': "{D}/scenes.json: `format` must be 'vopf-scenes/1'; got 'vopf-scenes/2'",
    'scene-nan': '{D}/scenes.json: expected finite numbers only; found the non-finite literal NaN',
    'scene-infinite': "{D}/scenes.json: scenes[0]: scene 's': `goal[0]` must be a finite number; got inf",
    'scene-negative-radius': "{D}/scenes.json: scenes[0]: scene 's': `obstacles[0]` radius must be >= 0; got -0.2",
    'scene-start-inside': '{D}/scenes.json: scenes[0]: `start` [0.0, 0.0] lies inside `obstacles[0]` (centre [0.1, 0.0], radius 0.3); expected a start outside every obstacle',
    'scene-goal-inside': '{D}/scenes.json: scenes[0]: `goal` [3.0, 0.0] lies inside `obstacles[1]` (centre [2.9, 0.1], radius 0.5); expected a goal outside every obstacle',
    'scene-empty': '{D}/scenes.json: `scenes` must be a non-empty list; got []',
    'scene-bad-point': "{D}/scenes.json: scenes[0]: scene 's': `start` must be a point [x, y]; got [0.0]",
    'scene-unknown-key': "{D}/scenes.json: scenes[0]: unknown key 'colour'; expected ['goal', 'meta', 'name', 'obstacles', 'reference_path_length', 'start']",
    'scenes-unknown-name': "barm: neither a bundled scene set nor a scene file; expected one of ['barn'] or the path of a vopf-scenes/1 file",
    'table-missing': '{D}/none.json: expected a readable table file; found it unreadable: No such file or directory',
    'table-invalid-json': '{D}/table.json: table: expected valid JSON; found Expecting value at line 2 column 13',
    'table-truncated': '{D}/table.json: table: expected valid JSON; found Expecting value at line 9 column 24',
    'table-nan': '{D}/table.json: table: expected finite numbers only; found NaN (not a JSON number)',
    'table-infinite': '{D}/table.json: table: expected finite numbers only; found 1e999 (beyond the range of a float)',
    'table-missing-field': '{D}/table.json: robots[0].safety_margin: expected the field to be present; found it absent',
    'table-unknown-field': '{D}/table.json: robots[0].colour: expected only the fields robot_diameter, safety_margin, steps, escape, margin, keep, noise, kinematics, memory in robots[0]; found an unknown field',
    'table-wrong-type': "{D}/table.json: robots[0].robot_diameter: expected a number; found '0.3' (a string)",
    'table-lambda-range': '{D}/table.json: robots[0].steps[0].lambda: expected a number in (0, 1]; found 1.5 (a number)',
    'table-eta-range': '{D}/table.json: robots[0].steps[0].eta: expected a number > 0; found 0.0 (a number)',
    'table-undetermined': "{D}/table.json: robots[0].steps[0].undetermined[0]: expected one of lambda, eta; found 'speed' (a string)",
    'table-steps-order': '{D}/table.json: robots[0].steps[1].step_size: expected step sizes strictly increasing: a step size > 0.03 (that of steps[0]); found 0.015 (a number)',
    'table-major': "{D}/table.json: schema_version: expected major version 1 (1.x.y), the one this reader supports; found '2.0.0' (major 2)",
    'table-hash': "{D}/table.json: content_sha256: expected {*} (the sha256 of the table's content; was the table edited? vopf_runtime.seal_table recomputes it); found '0000000000000000000000000000000000000000000000000000000000000000'",
    'table-tampered': '{D}/table.json: robots[0].steps[0]: expected the chosen (lambda, eta, d, alphapath) to be one of the points of its `pareto` set; found {*} in none of its {*} points',
    'out-exists': '{D}/out: directory exists; use --force to replace it',
    'out-foreign': '{D}/out: not a vopf output directory (no .vopf-output); refusing to clear it even with --force',
    'out-under-file': '{D}/a-file/run: cannot create the output directory: Not a directory; expected a path where a folder can be made',
    'out-unwritable': '/sys/vopf-run: cannot create the output directory: Operation not permitted; expected a path where a folder can be made',
    'run-no-study': 'run: give a study file (vopf run STUDY.toml) or --resume DIR',
    'resume-missing': '{D}/nowhere: no such run directory; nothing to resume',
    'resume-foreign': '{D}/photos: not a vopf run directory (no .vopf-output); refusing to resume it',
    'resume-not-set-up': '{D}/run: the run stopped before it was set up (no run.json); start it again with `vopf run STUDY.toml --out {D}/run --force`',
    'resume-edited': "{D}/run/study.toml: its configuration hash 6e1c06730136... does not match run.json's config_sha256 d2f99384cdfa...; refusing to resume",
    'resume-running': '{D}/run: another vopf process is running this study (it holds checkpoint/lock); wait for it to finish or stop it first',
    'resume-corrupt-checkpoint': '{D}/run/checkpoint/state.pkl: unreadable checkpoint (pickle data was truncated); start the run again with --force',
    'resume-other-version': "{D}/run/checkpoint/state.pkl: checkpoint of another study, seed or library version (expected {*}, found {'seed': 7, 'pymoo': '0.1'}); start the run again with --force",
    'resume-old-format': "{D}/run/checkpoint/state.pkl: checkpoint of format 1, written by another vopf version; this one reads format 2; start the run again with --force",
    'resume-with-study': 'run: --resume DIR takes the study file, seed and output directory from DIR; give it alone',
    'export-missing': '{D}/nowhere: not a run directory (no such folder)',
    'export-incomplete': '{D}/run: the run did not complete (no `complete` marker)',
    'export-exists': '--out {D}/t.json: exists; pass --force to replace it',
    'export-disk-full': '{D}/t.json: cannot write the file: No space left on device; nothing was written',
    'validate-baseline-unknown': "--baselines dwa,orca: expected comma-separated names among ['classical', 'paper-fixed', 'dwa']; found 'orca'",
    'validate-dwa-holonomic': '--baselines dwa: the dynamic window approach drives a differential-drive robot; expected --kinematics unicycle (or a unicycle table); found a holonomic robot',
    'validate-memory-lidar': '--memory: the disc memory remembers sensed discs; expected --sensor disc (or --no-memory); found --sensor lidar',
    'validate-memory-option-alone': '--memory-gate 0.1: expected with --memory or a table entry that has a memory; found --no-memory',
    'validate-memory-pose-gain': '--memory-pose-gain 1.5: expected a number in (0, 1]; found 1.5',
    'study-dwa-holonomic': '{D}/study.toml: `rollout.kinematics` must be "unicycle" in a dwa study (the DWA drives a differential-drive robot); found "holonomic"',
    'study-dwa-pareto-table': '{D}/study.toml: `[pareto]` is for pareto studies; a dwa study tunes the DWA\'s gains (`[dwa]`), found `[pareto]`',
    'irsim-baseline-unknown': "--baselines rvo,orca: expected comma-separated names among ['dash', 'dwa', 'rvo', 'sfm']; found 'orca'",
    'irsim-baseline-option-unknown': "--baseline-option orca.factor=2: expected a baseline among ['dash', 'dwa', 'rvo', 'sfm']; found 'orca'",
    'irsim-baseline-option-not-run': "--baseline-option sfm.vmax=1: expected an option of a baseline that runs (--baselines rvo); found 'sfm'",
    'irsim-baseline-option-key': "--baseline-option sfm.factor=2: expected an option of ir-sim's sfm behaviour, one of ['force_factor_desired', 'force_factor_obstacle', 'force_factor_social', 'gamma', 'lambda_importance', 'n_angular', 'n_velocity', 'neighbor_threshold', 'relaxation_time', 'safety_radius', 'sigma_obstacle', 'vmax']; found 'factor'",
    'irsim-baseline-option-malformed': "--baseline-option sfm=2: expected NAME.key=value (e.g. sfm.vmax=1.5); found 'sfm=2'",
    'run-disk-full': '{D}/out/{*}: cannot write the file: No space left on device; nothing was written; once that is fixed, resume with `vopf run --resume {D}/out`',
}  # fmt: skip


def run_case(case: Case, d: Path) -> tuple[int, str]:
    """Run one case in-process; (exit status, standard error)."""
    import io

    from vopf_study.cli.main import main

    argv = case.setup(d)
    err = io.StringIO()
    with contextlib.ExitStack() as stack:
        stack.enter_context(contextlib.redirect_stderr(err))
        stack.enter_context(contextlib.redirect_stdout(io.StringIO()))
        if case.fault == "enospc":
            stack.enter_context(disk_full(after=case.fault_after))
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = int(exc.code or 0)
    return code, err.getvalue()


@contextlib.contextmanager
def disk_full(after: int = 0) -> Iterator[None]:
    """``os.fsync`` fails with ENOSPC (after ``after`` calls), as on a full disk."""
    real = os.fsync
    calls = [0]

    def fsync(fd: int) -> None:
        calls[0] += 1
        if calls[0] > after:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        real(fd)

    os.fsync = fsync
    try:
        yield
    finally:
        os.fsync = real


def markdown_rows() -> list[str]:
    rows = []
    for c in CASES:
        msg = "vopf: error: " + c.message.replace("|", "\\|")
        code = f"`` {msg} ``" if "`" in msg else f"`{msg}`"  # a code span may hold backticks
        rows.append(f"| `{c.id}` | {c.group} | {c.what} | {code} |")
    return rows


if __name__ == "__main__":
    if sys.argv[1:] == ["--probe"]:
        import tempfile

        for c in CASES:
            with tempfile.TemporaryDirectory() as tmp:
                code, err = run_case(c, Path(tmp))
                msg = err.strip().removeprefix("vopf: error: ")
                print(f"    {c.id!r}: {msg.replace(tmp, '{D}').replace(str(REPO), '{REPO}')!r},")
    else:
        print("\n".join(markdown_rows()))
