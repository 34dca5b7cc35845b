"""The stuck rule: a run that cannot succeed ends early, and no run that succeeds changes.

Issue 14: "With the shipped tables, early stopping changes no run that reaches
the goal within the step limit, on the bundled BARN worlds and on the procedural
families: the same paths, bit for bit." Every run is rolled out twice, with the
rule and without it (``stop_stuck=False``); a run that reached its goal without
the rule must have the same status, moves, length, turn and clearance with it.
"""

from __future__ import annotations

import numpy as np
import pytest

from vopf_runtime import monitor, shipped_table
from vopf_runtime.escape import Escape
from vopf_runtime.sensing import Sensor
from vopf_study import PackedScenes, evaluate_batch, load_barn
from vopf_study.engine.kernel import MAX_STEPS, REACHED, STUCK
from vopf_study.scenes.generators import GENERATORS

SENSORS = {"disc": (Sensor.disc(2.0), "default"), "lidar": (Sensor.lidar(), "default-lidar")}


def families() -> list:
    return [s for kind in sorted(GENERATORS) for s in GENERATORS[kind](n=40, seed=1)]


def both(scenes: list, sensor: Sensor, table: str, *, escape: bool, diameter: float = 0.4) -> tuple:
    """The shipped entry as a robot runs it (its escape and kept clearance), or without the
    escape (as the classical baseline runs, keeping nothing), with and without the rule."""
    entry = shipped_table(table).robot(diameter)
    levels = np.array([[s.step_size, s.lam, s.eta] for s in entry.steps])
    packed = PackedScenes.of(scenes)
    r = diameter / 2
    kw = {"robot_radius": r, "margin": r, "sensor": sensor, "index": True,
          "levels": levels, "max_steps": 4000,
          "escape": Escape.from_spec(entry.escape) if escape else None,
          "keep": entry.keep if escape else 0.0}  # fmt: skip
    on = evaluate_batch([[0.5, 1.0, 0.05]], packed, **kw)
    off = evaluate_batch([[0.5, 1.0, 0.05]], packed, stop_stuck=False, **kw)
    return on, off


@pytest.mark.parametrize("sensor", sorted(SENSORS))
@pytest.mark.parametrize("which", ["barn", "families"])
@pytest.mark.parametrize("escape", [True, False])
def test_early_stopping_changes_no_run_that_reaches_the_goal(
    sensor: str, which: str, escape: bool
) -> None:
    scenes = load_barn() if which == "barn" else families()
    on, off = both(scenes, *SENSORS[sensor], escape=escape)
    reached = off.status[0] == REACHED
    assert reached.sum() > 0.5 * len(scenes) or not escape
    for name in ("status", "moves", "length", "turn", "min_safe", "d", "alphapath", "escapes"):
        a, b = getattr(on, name)[0][reached], getattr(off, name)[0][reached]
        assert np.array_equal(a, b), name
    # what it stops ends stuck, having moved no more than without the rule
    stopped = on.status[0] == STUCK
    assert np.all(off.status[0][stopped] != REACHED)
    assert np.all(on.moves[0][stopped] <= off.moves[0][stopped])
    assert np.all(on.status[0][~stopped] == off.status[0][~stopped])


def test_a_failing_run_stops_after_the_budget_not_the_step_limit() -> None:
    # the 0.7 m robot: 0.4 m reaches every BARN world now, and some worlds leave a 0.7 m
    # robot no way through (docs/validation.md), so its runs there loop
    scenes = load_barn()
    on, off = both(scenes, *SENSORS["disc"], escape=True, diameter=0.7)
    looping = off.status[0] == MAX_STEPS
    assert looping.any()
    limit = monitor.budget(Escape().window, Escape().give_up)  # 182 m
    assert limit == pytest.approx(182.0)
    # a looping run ends once it has gone the budget without progress, before the 200 m of
    # the step limit; one that made progress late enough reaches the step limit first
    stopped = looping & (on.status[0] == STUCK)
    assert stopped.sum() >= looping.sum() // 2
    assert np.all(on.status[0][looping & ~stopped] == MAX_STEPS)
    # the budget counts the moves' step sizes (0.05 m here): a robot the landing check pins
    # in place travels less than that, so its path is no longer than the budget
    assert np.all(on.moves[0][stopped] <= off.moves[0][stopped])
    assert np.all(on.length[0][stopped] <= off.length[0][stopped])
    assert np.all(on.moves[0][stopped] * 0.05 > limit - 0.05)
    assert np.mean(on.length[0][stopped] > limit) > 0.5  # most of them move all the while
