"""The example scripts run end to end on small inputs."""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]


def _load(path: Path):  # type: ignore[no-untyped-def]
    spec = importlib.util.spec_from_file_location(path.stem, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[path.stem] = module
    spec.loader.exec_module(module)
    return module


def test_drive_barn_example_on_a_small_scene(tmp_path: Path) -> None:
    pytest.importorskip("matplotlib")
    drive_barn = _load(REPO / "docs" / "examples" / "drive_barn.py")
    scenes = tmp_path / "scenes.json"
    scene = {
        "name": "gap",
        "start": [0.0, 0.0],
        "goal": [0.0, 6.0],
        "obstacles": [[-0.9, 3.0, 0.3], [0.8, 3.2, 0.3], [0.1, 4.5, 0.1]],
        "reference_path_length": 6.0,
    }
    scenes.write_text(
        json.dumps(
            {
                "format": "vopf-scenes/1",
                "source": "test",
                "note": "",
                "units": "m",
                "scenes": [scene],
            }
        )
    )
    out = tmp_path / "fig.png"
    code = drive_barn.main(["--scenes", str(scenes), "--scene", "gap", "--out", str(out)])
    assert code == 0
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    run = drive_barn.drive(drive_barn.Controller(drive_barn.default_table(), 0.3), scene)
    assert run["status"] == "reached"
    assert min(run["step"]) < max(run["step"])  # slower near the obstacles
    assert len(set(run["lam"])) > 1  # and lambda follows the step size
    assert drive_barn.main(["--scenes", str(tmp_path / "none.json")]) == 2
    # the example's path is the study kernel's, variable step and interpolated table included
    from vopf_runtime import Escape
    from vopf_runtime.sensing import Sensor
    from vopf_study import simulate

    table = drive_barn.default_table()
    entry = table.robot(0.6)
    escape = Escape.from_spec(entry.escape) if entry.escape is not None else None
    sim = simulate(
        scene["start"], scene["goal"], scene["obstacles"], 0.5, 1.0, 0.3, robot_radius=0.3,
        sensor=Sensor.disc(2.0), levels=table.levels(0.6), policy=drive_barn.step_policy(0.3),
        escape=escape, keep=entry.keep, memory=entry.memory,
    )  # fmt: skip
    assert sim.status == "reached"
    assert [tuple(p) for p in sim.path] == run["path"]
