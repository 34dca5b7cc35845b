"""The slide: a holonomic robot whose move the landing check refuses is not pinned.

With noise, the landing check refuses a 0.6 m robot's move in a BARN gap a
few millimetres wider than the robot and its kept clearance (the field points
diagonally into a side), or one that noise has put inside a grown disc. Before
the slide it stood still there, move after move. Here the shipped disc table's
0.6 m entry in one held-out world, with validation's noise (the first seed):
the Controller and the kernel give the same path bit for bit, the slide fires,
and without it (patched out of the Controller) the same run stands still for
145 moves and takes twice as many moves to the goal.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from test_noise_rollout import drive_with_noise

from vopf_runtime import Controller, shipped_table
from vopf_runtime import escape as esc
from vopf_runtime.noise import Noise, scene_seed
from vopf_runtime.sensing import Sensor
from vopf_study import simulate
from vopf_study.scenes.bundled import load_barn
from vopf_study.validation.validate import entry_planner

D = 0.6  # [m] robot diameter
MARGIN = 0.05  # [m] the 0.6 m robot's margin (issue 12)
DISC = Sensor.disc(2.0)


def held_out_world(name: str) -> tuple[int, Any]:
    """Scene ``name`` and its index in the held-out split (index % 10 >= 7), which
    seeds its noise in `vopf validate`."""
    held = [s for i, s in enumerate(load_barn()) if i % 10 >= 7]
    j = next(j for j, s in enumerate(held) if s.name == name)
    return j, held[j]


def drive(scene: Any, model: Noise, moves: int) -> tuple[np.ndarray, str, int]:
    """The shipped table's Controller in ``scene`` fed the kernel's noisy observations
    (its memory smooths the pose: the moves start where it believes it is): the true
    path, the last status, and the moves it stood still."""
    controller = Controller(shipped_table("default"), D / 2, sensing_range=math.inf)
    statuses: list[str] = []
    path = drive_with_noise(controller, scene.obstacle_array(), DISC, model, moves,
                            from_believed=True, start=tuple(map(float, scene.start)),
                            goal=tuple(map(float, scene.goal)), statuses=statuses)  # fmt: skip
    still = int(np.all(path[1:] == path[:-1], axis=1).sum())
    return path, statuses[-1], still


def test_a_robot_refused_in_a_narrow_gap_slides_through(monkeypatch: pytest.MonkeyPatch) -> None:
    j, scene = held_out_world("barn-126")
    model = Noise(range_sigma=0.02, dropout=0.02, pose_sigma=0.01, seed=scene_seed(1, j))
    entry = shipped_table("default").robot(D)
    assert (entry.margin, entry.keep) == (MARGIN, 0.06)
    planner = entry_planner(entry, "default", memory=entry.memory)
    sim = simulate(scene.start, scene.goal, scene.obstacle_array(), 0.5, 1.0, 0.05,
                   robot_radius=D / 2, sensor=DISC, escape=planner.escape, levels=planner.levels,
                   max_steps=4000, noise=model, keep=planner.keep, memory=planner.memory)  # fmt: skip
    assert sim.status == "reached" and sim.n_moves == 278
    assert float(sim.clearance.min()) - D / 2 >= MARGIN  # safe: 0.0595 m at the closest
    slides: list[bool] = []
    slide = esc._slide

    def counted(qx: float, qy: float, *rest: Any) -> tuple[float, float]:
        out = slide(qx, qy, *rest)
        slides.append(out != (qx, qy))
        return out

    monkeypatch.setattr(esc, "_slide", counted)
    path, status, still = drive(scene, model, sim.n_moves)
    assert status == "reached" and np.array_equal(path, sim.path)  # bit for bit
    assert sum(slides) == len(slides) == 34 and still == 0
    # without the slide the landing check holds the robot where it stands
    monkeypatch.setattr(esc, "_slide", lambda qx, qy, *rest: (qx, qy))
    pinned, status, still = drive(scene, model, 4000)
    assert status == "reached" and pinned.shape[0] - 1 == 595 and still == 145
