"""The widest clearance of a scene: against the analytic gap between two discs."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from helpers import ring_with_gap

from vopf_study import Scene
from vopf_study.validation.widest import (
    RESOLUTION_DEFAULT,
    widest_clearance,
    widest_clearances,
)

GRID_ERROR = RESOLUTION_DEFAULT / math.sqrt(2.0)  # a grid path's worst case [m]


@pytest.mark.parametrize(("gap", "radius"), [(0.5, 0.1), (0.5, 0.2), (0.8, 0.3), (0.46, 0.15)])
def test_widest_clearance_is_half_the_gap_less_the_radius(gap: float, radius: float) -> None:
    got = widest_clearance(ring_with_gap(gap), radius)
    assert got == pytest.approx(gap / 2.0 - radius, abs=GRID_ERROR)


def test_a_gap_narrower_than_the_robot_leaves_a_negative_widest_clearance() -> None:
    assert widest_clearance(ring_with_gap(0.3), 0.2) == pytest.approx(-0.05, abs=GRID_ERROR)


def test_open_space_is_capped_and_larger_robots_have_less_room() -> None:
    scene = Scene("one", (0.0, 0.0), (5.0, 0.0), ((2.5, 0.0, 0.3),))
    assert widest_clearance(scene, 0.2) == pytest.approx(1.0)  # CAP: "at least 1 m"
    narrow = ring_with_gap(0.6)
    assert widest_clearance(narrow, 0.1) > widest_clearance(narrow, 0.2)


def test_answers_are_cached_per_scene_and_radius(tmp_path: Path) -> None:
    scenes = [ring_with_gap(0.5), ring_with_gap(0.7)]
    first = widest_clearances(scenes, 0.1, cache=tmp_path)
    assert len(list(tmp_path.glob("*.json"))) == 2
    (next(tmp_path.glob("*.json"))).write_text("{not json")  # damaged: recomputed
    again = widest_clearances(scenes, 0.1, cache=tmp_path)
    assert again.tolist() == first.tolist()
    assert first.tolist() == pytest.approx([0.15, 0.25], abs=GRID_ERROR)


@pytest.mark.parametrize(
    ("radius", "resolution", "message"),
    [(-0.1, 0.01, "`robot_radius` must be a finite number >= 0 [m]; got -0.1"),
     (0.2, 0.05, "`resolution` must be a number in (0, 0.01] [m]; got 0.05")],
)  # fmt: skip
def test_bad_arguments_are_named(radius: float, resolution: float, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")
                       .replace("[", r"\[").replace("]", r"\]")):  # fmt: skip
        widest_clearance(ring_with_gap(0.5), radius, resolution=resolution)
