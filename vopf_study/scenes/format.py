"""Scenes as data: the paper's test cases and ``vopf-scenes/1`` files.

A scene is a start, a goal and disc obstacles ``(x, y, radius)`` in metres.
The file format is the one of the BARN data (see docs/scenes.md)::

    {"format": "vopf-scenes/1", "source": ..., "note": ..., "units": ...,
     "scenes": [{"name", "start", "goal", "obstacles",
                 "reference_path_length"?, "meta"?}, ...]}
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from vopf_runtime._atomic import atomic_write_text
from vopf_runtime._checks import COORD_MAX

FORMAT = "vopf-scenes/1"
UNITS = "metres; obstacles are [x, y, radius] discs"
_SCENE_KEYS = {"name", "start", "goal", "obstacles", "reference_path_length", "meta"}
_FILE_KEYS = {"format", "source", "note", "units", "scenes"}


class SceneError(ValueError):
    """A scene or scene file that does not follow ``vopf-scenes/1``."""


@dataclass(frozen=True)
class Scene:
    """A start, a goal [m] and disc obstacles ``(x, y, radius)`` [m]."""

    name: str
    start: tuple[float, float]
    goal: tuple[float, float]
    obstacles: tuple[tuple[float, float, float], ...]
    reference_path_length: float | None = None
    meta: Mapping[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        where = f"scene {self.name!r}"
        object.__setattr__(self, "start", _point(where, "start", self.start))
        object.__setattr__(self, "goal", _point(where, "goal", self.goal))
        object.__setattr__(self, "obstacles", _discs(where, self.obstacles))
        if self.reference_path_length is not None:
            ref = _number(where, "reference_path_length", self.reference_path_length)
            if ref <= 0:
                raise SceneError(f"{where}: `reference_path_length` must be > 0; got {ref!r}")
            object.__setattr__(self, "reference_path_length", ref)

    def obstacle_array(self) -> np.ndarray:
        """The obstacles as a C-contiguous (n, 3) float64 array."""
        return np.array(self.obstacles, dtype=np.float64).reshape(-1, 3)

    def to_json(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "name": self.name,
            "start": list(self.start),
            "goal": list(self.goal),
            "obstacles": [list(o) for o in self.obstacles],
        }
        if self.reference_path_length is not None:
            out["reference_path_length"] = self.reference_path_length
        if self.meta:
            out["meta"] = dict(self.meta)
        return out


def _number(where: str, key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating, np.integer)):
        raise SceneError(f"{where}: `{key}` must be a number; got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise SceneError(f"{where}: `{key}` must be a finite number; got {x!r}")
    return x


def _coordinate(where: str, key: str, value: Any) -> float:
    x = _number(where, key, value)
    if abs(x) > COORD_MAX:
        raise SceneError(
            f"{where}: `{key}` must be within +-{COORD_MAX:g} m (distances beyond it "
            f"overflow); got {x!r}"
        )
    return x


def _point(where: str, key: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, (Sequence, np.ndarray)) or isinstance(value, str) or len(value) != 2:
        raise SceneError(f"{where}: `{key}` must be a point [x, y]; got {value!r}")
    return _coordinate(where, f"{key}[0]", value[0]), _coordinate(where, f"{key}[1]", value[1])


def _discs(where: str, value: Any) -> tuple[tuple[float, float, float], ...]:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, Sequence) or isinstance(value, str):
        raise SceneError(f"{where}: `obstacles` must be a list of [x, y, radius]; got {value!r}")
    out = []
    for i, row in enumerate(value):
        key = f"obstacles[{i}]"
        if not isinstance(row, (Sequence, np.ndarray)) or isinstance(row, str) or len(row) != 3:
            raise SceneError(f"{where}: `{key}` must be a disc [x, y, radius]; got {row!r}")
        x = _coordinate(where, f"{key}[0]", row[0])
        y = _coordinate(where, f"{key}[1]", row[1])
        r = _coordinate(where, f"{key}[2]", row[2])
        if r < 0:
            raise SceneError(f"{where}: `{key}` radius must be >= 0; got {r!r}")
        out.append((x, y, r))
    return tuple(out)


def scene_from_json(data: Any, *, where: str = "scene") -> Scene:
    """One scene from its ``vopf-scenes/1`` mapping; raises :class:`SceneError`."""
    if not isinstance(data, Mapping):
        raise SceneError(f"{where}: must be an object; got {type(data).__name__}")
    unknown = sorted(set(data) - _SCENE_KEYS)
    if unknown:
        raise SceneError(f"{where}: unknown key {unknown[0]!r}; expected {sorted(_SCENE_KEYS)}")
    for key in ("name", "start", "goal", "obstacles"):
        if key not in data:
            raise SceneError(f"{where}: missing required key {key!r}")
    if not isinstance(data["name"], str) or not data["name"]:
        raise SceneError(f"{where}: `name` must be a non-empty string; got {data['name']!r}")
    meta = data.get("meta", {})
    if not isinstance(meta, Mapping):
        raise SceneError(f"{where}: `meta` must be an object; got {meta!r}")
    try:
        scene = Scene(
            name=data["name"],
            start=data["start"],
            goal=data["goal"],
            obstacles=data["obstacles"],
            reference_path_length=data.get("reference_path_length"),
            meta=dict(meta),
        )
    except SceneError as exc:
        raise SceneError(f"{where}: {exc}") from None
    _outside_obstacles(where, scene)
    return scene


def _outside_obstacles(where: str, scene: Scene) -> None:
    """Refuse a start or goal strictly inside an obstacle disc (on its rim is allowed)."""
    for key in ("start", "goal"):
        px, py = getattr(scene, key)
        for i, (x, y, r) in enumerate(scene.obstacles):
            if r > 0.0 and math.hypot(px - x, py - y) < r:
                raise SceneError(
                    f"{where}: `{key}` {[px, py]} lies inside `obstacles[{i}]` (centre "
                    f"{[x, y]}, radius {r:g}); expected a {key} outside every obstacle"
                )


def load_scenes(path: str | os.PathLike[str]) -> list[Scene]:
    """Read a ``vopf-scenes/1`` file; raises :class:`SceneError` naming the defect."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise SceneError(f"{path}: cannot read scene file: {exc.strerror or exc}") from None
    try:
        data = json.loads(text, parse_constant=_reject_constant)
    except json.JSONDecodeError as exc:
        raise SceneError(f"{path}: invalid JSON at line {exc.lineno}: {exc.msg}") from None
    except ValueError as exc:
        raise SceneError(f"{path}: {exc}") from None
    return scenes_from_json(data, where=str(path))


def _reject_constant(name: str) -> Any:
    raise ValueError(f"expected finite numbers only; found the non-finite literal {name}")


def scenes_from_json(data: Any, *, where: str = "scenes") -> list[Scene]:
    """The scenes of a whole ``vopf-scenes/1`` document."""
    if not isinstance(data, Mapping):
        raise SceneError(f"{where}: must be a JSON object; got {type(data).__name__}")
    if data.get("format") != FORMAT:
        raise SceneError(f"{where}: `format` must be {FORMAT!r}; got {data.get('format')!r}")
    unknown = sorted(set(data) - _FILE_KEYS)
    if unknown:
        raise SceneError(f"{where}: unknown key {unknown[0]!r}; expected {sorted(_FILE_KEYS)}")
    for key in ("source", "note", "units"):
        if not isinstance(data.get(key), str):
            raise SceneError(f"{where}: `{key}` must be a string; got {data.get(key)!r}")
    scenes = data.get("scenes")
    if not isinstance(scenes, list) or not scenes:
        raise SceneError(f"{where}: `scenes` must be a non-empty list; got {scenes!r:.60}")
    out = [scene_from_json(s, where=f"{where}: scenes[{i}]") for i, s in enumerate(scenes)]
    names = [s.name for s in out]
    if len(set(names)) != len(names):
        dup = next(n for n in names if names.count(n) > 1)
        raise SceneError(f"{where}: scene names must be unique; {dup!r} appears twice")
    return out


def scenes_to_json(scenes: Iterable[Scene], *, source: str, note: str = "") -> dict[str, Any]:
    return {
        "format": FORMAT,
        "source": source,
        "note": note,
        "units": UNITS,
        "scenes": [s.to_json() for s in scenes],
    }


def save_scenes(
    path: str | os.PathLike[str], scenes: Iterable[Scene], *, source: str, note: str = ""
) -> Path:
    """Write a ``vopf-scenes/1`` file atomically."""
    text = json.dumps(scenes_to_json(scenes, source=source, note=note), indent=1, allow_nan=False)
    return atomic_write_text(path, text + "\n")


# --- the paper's test cases -------------------------------------------------

PAPER_START = (0.5, 1.0)  # [m] robot, section 3.2
PAPER_GOAL = (2.0, 1.0)  # [m]


def paper_figure1() -> Scene:
    """Figure 1: robot (0.5, 1), point obstacle (1.5, 1), goal (2, 1) [m]; all collinear."""
    return Scene("paper-figure-1", PAPER_START, PAPER_GOAL, ((1.5, 1.0, 0.0),))


def paper_figure2(offset: float = 0.1) -> Scene:
    """Figure 2 test case: figure 1 with the obstacle offset by ``offset`` [m] to (1.5, 1.1)."""
    return Scene(
        "paper-figure-2",
        PAPER_START,
        PAPER_GOAL,
        ((1.5, 1.0 + offset, 0.0),),
        meta={"offset": offset},
    )
