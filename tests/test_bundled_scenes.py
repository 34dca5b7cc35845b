"""The BARN worlds ship with the package and are reachable by name everywhere a scene file is."""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest

import vopf_study
from vopf_study import SceneError, load_scenes
from vopf_study.scenes import bundled_names, bundled_path, load_barn, load_bundled
from vopf_study.scenes.bundled import resolve_scenes
from vopf_study.studies.compute import held_out, scenes_of
from vopf_study.studies.config import StudyError, load_study, parse_study

REPO = Path(__file__).resolve().parents[1]
STUDY = REPO / "studies" / "barn_train.toml"


def test_barn_is_bundled_with_its_licence_and_provenance():
    path = bundled_path("barn")
    assert path.name == "barn-200.json" and path.is_file()
    assert path.parent == REPO / "vopf_study" / "scenes" / "data"
    assert "MIT License" in (path.parent / "LICENSE").read_text(encoding="utf-8")
    readme = (path.parent / "README.md").read_text(encoding="utf-8")
    assert "Daffan/the-barn-challenge" in readme and "Perille" in readme


def test_load_barn_gives_the_200_worlds_in_order():
    scenes = load_barn()
    assert len(scenes) == 200
    assert scenes[0].name == "barn-000" and len({s.name for s in scenes}) == 200
    assert scenes == load_scenes(bundled_path("barn")) == load_bundled("barn")
    assert vopf_study.load_barn is load_barn and bundled_names() == ("barn",)


def test_a_scene_reference_is_a_name_or_a_path(tmp_path):
    assert resolve_scenes("barn") == (bundled_path("barn"), "barn")
    assert resolve_scenes(tmp_path / "x.json") == (tmp_path / "x.json", None)
    assert resolve_scenes("missing.json") == (Path("missing.json"), None)  # reported when read
    msg = (
        "barm: neither a bundled scene set nor a scene file; expected one of ['barn'] "
        "or the path of a vopf-scenes/1 file"
    )
    with pytest.raises(SceneError) as err:
        resolve_scenes("barm")
    assert str(err.value) == msg
    with pytest.raises(SceneError, match=r"unknown bundled scene set 'barm'; expected one of"):
        load_bundled("barm")


def _with_scene(line: str, base_dir: Path) -> str:
    text = STUDY.read_text(encoding="utf-8")
    assert 'bundled = "barn"' in text
    lines = [line if ln.startswith('bundled = "barn"') else ln for ln in text.splitlines()]
    return parse_study(tomllib.loads("\n".join(lines)), where="s.toml", base_dir=str(base_dir))


def test_the_configuration_names_the_scenes_not_the_path_to_them(tmp_path):
    """By name, by the bundled file's path, or by a byte copy of it: one configuration, one hash."""
    by_name = load_study(STUDY)
    scene = by_name.to_json()["scene"]
    assert scene["file"] is None
    assert scene["bundled"] == {
        "name": "barn",
        "sha256": "5c0e7fe05840d15b8f2fff2b97bdd0ba934c0b53db727f3a1d8b4c4cb626ed5b",
    }
    copy = tmp_path / "elsewhere" / "barn-copy.json"
    copy.parent.mkdir()
    shutil.copyfile(bundled_path("barn"), copy)
    refs = [
        'file = "../vopf_study/scenes/data/barn-200.json"',  # relative to studies/
        f'file = "{bundled_path("barn")}"',
        f'file = "{copy}"',
    ]
    for ref in refs:
        study = _with_scene(ref, STUDY.parent)
        assert study.scene.bundled == "barn" and study.scene.file is None, ref
        assert study.sha256() == by_name.sha256(), ref
    # a different file stays a file, named by its path
    other = tmp_path / "other.json"
    other.write_text(copy.read_text(encoding="utf-8").replace("barn-000", "other-000"))
    study = _with_scene(f'file = "{other}"', tmp_path)
    assert study.scene.file == str(other) and study.scene.bundled is None
    assert "bundled" not in study.to_json()["scene"]
    assert study.sha256() != by_name.sha256()


def test_the_train_split_of_the_bundled_set():
    study = load_study(STUDY)
    train, rest = scenes_of(study), held_out(study)
    assert len(train) == 140 and len(rest) == 60
    assert {s.name for s in train} | {s.name for s in rest} == {s.name for s in load_barn()}


def test_bad_bundled_references_in_a_study_file(tmp_path):
    with pytest.raises(StudyError) as err:
        _with_scene('bundled = "barm"', tmp_path)
    assert str(err.value) == "s.toml: `scene.bundled` must be one of ['barn']; got 'barm'"
    text = STUDY.read_text(encoding="utf-8").replace(
        'bundled = "barn"', 'bundled = "barn"\nfile = "x.json"'
    )
    with pytest.raises(StudyError) as err:
        parse_study(tomllib.loads(text), where="s.toml")
    assert str(err.value) == "s.toml: `scene.file` and `scene.bundled` exclude each other; give one"


def test_vopf_validate_takes_the_name(tmp_path):
    out = tmp_path / "val"
    proc = subprocess.run(
        [sys.executable, "-m", "vopf_study.cli.main", "validate", "--scenes", "barn",
         "--params", "0.6,0.1", "--robot-diameter", "0.4", "--max-steps", "20",
         "--out", str(out)],
        capture_output=True, text=True, cwd=tmp_path,
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    m = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    assert m["scenes_file"] == "barn" and m["n_scenes"] == 200
    assert (
        m["settings"]["scenes_sha256"] == load_study(STUDY).to_json()["scene"]["bundled"]["sha256"]
    )
