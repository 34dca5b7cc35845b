"""Scenes as data: the paper's cases and vopf-scenes/1 files."""

from __future__ import annotations

import json
import math

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from vopf_study import Scene, SceneError, load_scenes, paper_figure1, paper_figure2, save_scenes
from vopf_study.scenes.format import scenes_from_json, scenes_to_json


def test_paper_scenes():
    f1, f2 = paper_figure1(), paper_figure2()
    assert f1.start == f2.start == (0.5, 1.0) and f1.goal == f2.goal == (2.0, 1.0)
    assert f1.obstacles == ((1.5, 1.0, 0.0),)
    assert f2.obstacles == ((1.5, 1.1, 0.0),)


def test_barn_file_loads(barn_path):
    scenes = load_scenes(barn_path)
    assert len(scenes) == 200
    s = scenes[0]
    assert s.name == "barn-000" and s.start == (-2.25, 3.0) and s.goal == (-2.25, 13.0)
    assert s.meta == {"barn_world": 0}
    assert s.reference_path_length == pytest.approx(13.5923)
    assert s.obstacle_array().shape == (len(s.obstacles), 3)
    assert all(r == 0.075 for s in scenes[:5] for _, _, r in s.obstacles)


coord = st.floats(-50, 50, allow_nan=False)
scene_st = st.builds(
    Scene,
    name=st.text("abcdefghij-0123456789", min_size=1, max_size=12),
    start=st.tuples(coord, coord),
    goal=st.tuples(coord, coord),
    obstacles=st.lists(st.tuples(coord, coord, st.floats(0, 5)), max_size=6).map(tuple),
    reference_path_length=st.none() | st.floats(0.1, 100),
    meta=st.dictionaries(st.sampled_from(["barn_world", "seed"]), st.integers(0, 300)),
).filter(  # a file may not put the start or goal inside an obstacle (load_scenes refuses it)
    lambda s: all(
        math.hypot(p[0] - x, p[1] - y) >= r for p in (s.start, s.goal) for x, y, r in s.obstacles
    )
)


@settings(max_examples=50, deadline=None)
@given(scenes=st.lists(scene_st, min_size=1, max_size=4, unique_by=lambda s: s.name))
def test_round_trip_through_a_file(tmp_path_factory, scenes):
    path = tmp_path_factory.mktemp("scenes") / "s.json"
    save_scenes(path, scenes, source="hypothesis", note="round trip")
    assert load_scenes(path) == scenes
    assert not [p for p in path.parent.iterdir() if p.name.endswith(".tmp")]


def _doc(**scene):
    base = {"name": "a", "start": [0, 0], "goal": [1, 1], "obstacles": [[0.5, 0.0, 0.1]]}
    base.update(scene)
    return {"format": "vopf-scenes/1", "source": "t", "note": "", "units": "m", "scenes": [base]}


@pytest.mark.parametrize(
    ("doc", "message"),
    [
        ({**_doc(), "format": "vopf-scenes/2"}, "`format` must be 'vopf-scenes/1'; got 'vopf-scenes/2'"),
        ({**_doc(), "scenes": []}, "`scenes` must be a non-empty list; got []"),
        ({**_doc(), "extra": 1}, "unknown key 'extra'"),
        (_doc(obstacles=[[0.5, 0.0, -0.1]]), "scenes[0]: scene 'a': `obstacles[0]` radius must be >= 0; got -0.1"),
        (_doc(start=[0, 0, 0]), "`start` must be a point [x, y]; got [0, 0, 0]"),
        (_doc(goal=[1, "x"]), "`goal[1]` must be a number; got 'x'"),
        (_doc(obstacles=[[0.5, True, 0.1]]), "`obstacles[0][1]` must be a number; got True"),
        (_doc(colour="red"), "scenes[0]: unknown key 'colour'"),
        (_doc(name=""), "`name` must be a non-empty string; got ''"),
    ],
)  # fmt: skip
def test_bad_documents_name_the_defect(doc, message):
    with pytest.raises(SceneError) as err:
        scenes_from_json(doc, where="f.json")
    assert message in str(err.value)
    assert str(err.value).startswith("f.json")


def test_missing_key_is_named():
    doc = _doc()
    del doc["scenes"][0]["goal"]
    with pytest.raises(SceneError, match=r"f.json: scenes\[0\]: missing required key 'goal'"):
        scenes_from_json(doc, where="f.json")


def test_non_finite_numbers_in_a_file_are_refused(tmp_path):
    path = tmp_path / "nan.json"
    path.write_text(json.dumps(_doc()).replace("0.1]", "NaN]"))
    with pytest.raises(SceneError, match=r"non-finite literal NaN"):
        load_scenes(path)


def test_invalid_json_names_the_line(tmp_path):
    path = tmp_path / "bad.json"
    path.write_text('{\n  "format": "vopf-scenes/1",\n  oops\n}')
    with pytest.raises(SceneError, match=r"bad.json: invalid JSON at line 3"):
        load_scenes(path)


def test_missing_file_is_a_scene_error(tmp_path):
    with pytest.raises(SceneError, match=r"cannot read scene file"):
        load_scenes(tmp_path / "absent.json")


def test_serialised_form_matches_the_format():
    doc = scenes_to_json([paper_figure2()], source="paper")
    assert doc["format"] == "vopf-scenes/1"
    assert set(doc) == {"format", "source", "note", "units", "scenes"}
    assert doc["scenes"][0]["obstacles"] == [[1.5, 1.1, 0.0]]
