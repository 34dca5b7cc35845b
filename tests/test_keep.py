"""The clearance the controller keeps (``keep``): every sensed obstacle grown by it.

The law, the escape and the landing check see the grown discs, in the kernel and
in the Controller alike, so the two follow the same path bit for bit, noise
included; ``keep`` 0 is today's rollout; and a robot that keeps 0.1 m passes a
cylinder with at least that clearance where the plain law grazes it.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from test_controller import drive
from test_controller_escape import fixed_table
from test_escape import u_trap
from test_noise_rollout import GOAL, MODELS, START, R, drive_with_noise, field_scene

from vopf_runtime import Controller, TableError
from vopf_runtime.escape import Escape
from vopf_runtime.noise import Noise
from vopf_runtime.sensing import Sensor
from vopf_study import Scene, evaluate_batch, simulate

ESCAPE = Escape().to_spec().to_json()
LIDAR = Sensor.lidar(beams=120, resolution=math.radians(3.0), range=4.0)


@pytest.mark.parametrize("model", [Noise(), *MODELS[:2]], ids=str)
@pytest.mark.parametrize("sensor", [Sensor.disc(2.0), LIDAR], ids=["disc", "lidar"])
@pytest.mark.parametrize("escape", [False, True])
def test_the_controller_keeping_a_clearance_follows_the_kernel(
    model: Noise, sensor: Sensor, escape: bool
) -> None:
    obs = u_trap() if escape else field_scene()
    eta = 0.1 if sensor.kind == "lidar" else 1.0
    sim = simulate(START, GOAL, obs, 0.6, eta, 0.05, robot_radius=R, max_steps=1500,
                   sensor=sensor, escape=escape, noise=model, keep=0.1)  # fmt: skip
    table = fixed_table(0.6, eta, ESCAPE if escape else None, margin=0.1, keep=0.1)
    controller = Controller(table, R, sensing_range=math.inf)
    assert controller.keep == 0.1 and controller.margin == 0.1
    assert controller.reach == pytest.approx(2.1)
    moves = sim.path.shape[0] - 1 + (sim.status == "stalled")
    path = drive_with_noise(controller, obs, sensor, model, max(moves, 1))
    assert path.shape == sim.path.shape and np.array_equal(path, sim.path)


@pytest.mark.parametrize("sensor", [None, Sensor.disc(2.0), LIDAR], ids=["full", "disc", "lidar"])
def test_keep_zero_is_the_plain_rollout_bit_for_bit(sensor: Sensor | None) -> None:
    obs = field_scene()
    a = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, sensor=sensor, escape=True)
    b = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, sensor=sensor, escape=True,
                 keep=0.0)  # fmt: skip
    assert np.array_equal(a.path, b.path) and a.status == b.status


def test_keep_is_a_world_of_grown_obstacles() -> None:
    """Full knowledge with keep k is, move for move, the plain law among discs grown by k
    (without the escape, whose landing check also remembers the move before with keep)."""
    obs = field_scene()
    grown = [(x, y, r + 0.1) for x, y, r in obs]
    a = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, keep=0.1)
    b = simulate(START, GOAL, grown, 0.6, 1.0, 0.05, robot_radius=R, index=False)
    n = min(a.path.shape[0], b.path.shape[0])
    assert n > 10 and np.array_equal(a.path[:n], b.path[:n])
    # the true clearance is measured against the true discs: 0.1 m more than the grown ones
    np.testing.assert_allclose(a.clearance[:n], b.clearance[:n] + 0.1, atol=1e-12)


def test_a_robot_that_keeps_a_clearance_passes_a_cylinder_with_it() -> None:
    """A cylinder across the straight line: the plain law grazes it, keep 0.1 passes clear."""
    obs = [(1.5, 0.02, 0.3)]
    plain = simulate(START, GOAL, obs, 0.6, 0.002, 0.05, robot_radius=R,
                     sensor=Sensor.disc(2.0), escape=True)  # fmt: skip
    kept = simulate(START, GOAL, obs, 0.6, 0.002, 0.05, robot_radius=R,
                    sensor=Sensor.disc(2.0), escape=True, keep=0.1)  # fmt: skip
    assert plain.status == "reached" and kept.status == "reached"
    assert float(plain.clearance.min()) - R == pytest.approx(0.0504, abs=1e-3)  # unsafe at 0.1
    assert float(kept.clearance.min()) - R == pytest.approx(0.1503, abs=1e-3)  # 0.1 more


def test_the_batch_keeps_what_simulate_keeps() -> None:
    obs = field_scene()
    scene = Scene("field", START, GOAL, tuple(obs))
    sim = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, sensor=Sensor.disc(2.0),
                   escape=True, keep=0.1, max_steps=800)  # fmt: skip
    res = evaluate_batch([(0.6, 1.0, 0.05)], [scene], robot_radius=R, margin=0.0,
                         sensor=Sensor.disc(2.0), escape=True, keep=0.1, max_steps=800)  # fmt: skip
    assert int(res.moves[0, 0]) == sim.n_moves
    assert res.min_safe[0, 0] == pytest.approx(float(sim.clearance.min()) - R, abs=1e-12)


def test_a_forced_margin_must_be_the_entrys() -> None:
    table = fixed_table(0.6, 1.0, margin=0.1, keep=0.12)
    assert Controller(table, R, margin=0.1).keep == 0.12
    with pytest.raises(TableError) as info:
        Controller(table, R, margin=0.05)
    assert str(info.value) == (
        "Controller(): `margin` 0.05 m: the table's entry for diameter 0.4 m (robots[0]) was "
        "trained to keep a margin of 0.1 m, not 0.05 m (omit margin to take the entry's, or use "
        "a table trained for 0.05 m)"
    )
    assert info.value.field == "robots[0].margin"
    with pytest.raises(ValueError, match=r"`margin` must be a finite number >= 0; got -0.1"):
        Controller(table, R, margin=-0.1)
    with pytest.raises(ValueError, match=r"simulate\(\): `keep` must be a finite number >= 0"):
        simulate(START, GOAL, [], 0.6, 1.0, 0.05, keep=-0.01)


def test_an_entry_records_its_margin_keep_and_noise() -> None:
    from vopf_runtime import dump_table, load_table  # this test's own round trip

    noise = {"range_sigma": 0.02, "dropout": 0.02, "pose_sigma": 0.01, "seed": 1}
    table = fixed_table(0.6, 1.0, margin=0.1, keep=0.12, noise=noise)
    entry = table.robots[0]
    assert (entry.margin, entry.keep) == (0.1, 0.12)
    assert entry.noise == Noise(0.02, 0.02, 0.01, 1)
    again = load_table(dump_table(table).encode())
    assert again == table and again.robots[0].to_json()["noise"] == noise
    with pytest.raises(TableError, match=r"robots\[0\]\.noise\.dropout: expected a probability in"):
        fixed_table(0.6, 1.0, noise={**noise, "dropout": 1.0})
    with pytest.raises(TableError, match=r"robots\[0\]\.keep: expected a number >= 0; found -0.1"):
        fixed_table(0.6, 1.0, keep=-0.1)
    assert "margin" not in fixed_table(0.6, 1.0).robots[0].to_json()  # 1.1 entries hash as before


def test_a_study_file_gives_each_robot_its_margin_and_keep(tmp_path: Path) -> None:
    from _study_files import PARETO, write  # the tests' small study files

    from vopf_study.studies.config import load_study

    plain = load_study(write(tmp_path, "a.toml", PARETO))
    assert all(r.margin == 0.0 and r.keep == 0.0 for r in plain.robots)
    assert "margin" not in plain.to_json()["rollout"]  # older study files keep their hashes
    text = PARETO.replace(
        "[figure_8]",
        """[[robot]]
label = "r020"
robot_diameter = 0.4
margin = 0.05
keep = 0.06

[rollout]
sensor = "disc"
margin = 0.1
keep = 0.12
escape_gap = 0.02

[figure_8]""",
    )
    study = load_study(write(tmp_path, "b.toml", text))
    assert [(r.label, r.margin, r.keep) for r in study.robots] == [
        ("r035", 0.1, 0.12),
        ("r020", 0.05, 0.06),
    ]
    assert study.rollout.escape_gap == 0.02 and study.sha256() != plain.sha256()


@pytest.mark.parametrize("hug, target", [(False, 0.9), (True, 0.2 + 0.02)])
def test_a_robot_that_keeps_a_clearance_follows_with_a_hand_on_the_wall(
    hug: bool, target: float
) -> None:
    """Stuck 0.9 m from a wall: it follows at that distance, or at radius + gap with hug."""
    from vopf_runtime import escape as esc  # the escape's own state machine

    params = Escape(window=0.2, gap=0.02).params(robot_radius=0.2, hug=hug)
    assert params[esc.HUG] == float(hug)
    state = [0.0] * esc.STATE_SIZE
    esc.reset(state, 5.0)
    wall = [(1.1, 0.0, 0.0)]  # the field balanced 0.9 m short of it: no progress
    for _ in range(5):
        esc.steer(state, params, 0.0, 0.0, 5.0, 0.0, 1e-9, 0.0, -1.0, 0.0, 0.9, 0.05, wall, 1, 0.5)
    assert state[esc.MODE] == esc.FOLLOWING and state[esc.TARGET] == pytest.approx(target)
    # with the hand on the wall, the Bug2 hit point is where it reaches the wall: until then
    # it does not leave, however much closer to the goal it comes
    assert state[esc.HIT] == (0.0 if hug else 1.0)
    d = esc.steer(state, params, 0.5, 0.0, 5.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.6, 0.05, wall, 1, 0.5)
    assert state[esc.MODE] == (esc.FOLLOWING if hug else esc.NORMAL), d
    if hug:  # on the wall now (within leave of the target): the hit point, then leaving
        esc.steer(state, params, 0.8, 0.0, 5.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.3, 0.05, wall, 1, 0.5)
        assert state[esc.HIT] == 1.0 and state[esc.STUCK_DIST] == pytest.approx(4.2)
        esc.steer(state, params, 0.95, 0.0, 5.0, 0.0, 1.0, 0.0, -1.0, 0.0, 0.15, 0.05, wall, 1,
                  0.5)  # fmt: skip
        assert state[esc.MODE] == esc.NORMAL  # 0.15 m closer than the hit point


def test_the_batch_and_simulate_follow_the_wall_when_keeping() -> None:
    """keep > 0 switches the hand on the wall on in the kernel as in the Controller: out of
    the U-trap with one stuck event (it leaves the wall only after it has reached it)."""
    obs = u_trap()
    a = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, escape=Escape(gap=0.02),
                 sensor=Sensor.disc(2.0), keep=0.05)  # fmt: skip
    table = fixed_table(0.6, 1.0, Escape(gap=0.02).to_spec().to_json(), margin=0.05, keep=0.05)
    c = Controller(table, R, sensing_range=2.0)
    q, path = START, [START]
    for _ in range(a.n_moves):
        out = c.step(q, GOAL, [tuple(o) for o in obs], 0.05)
        q = out.position
        path.append(q)
        if out.status != "moving":
            break
    assert a.status == "reached" and a.escapes == 1 and np.array_equal(np.array(path), a.path)
    assert float(a.clearance.min()) - R == pytest.approx(0.0809, abs=1e-3)  # >= keep


def test_the_studys_constraint_counts_an_unsafe_arrival_as_a_failure() -> None:
    """Through a gap that leaves 0.08 m: feasible at a success margin of 0.05 m, not 0.10."""
    from helpers import ring_with_gap  # the tests' hand-made scenes

    from vopf_study.optimize.problem import Setting

    scene = ring_with_gap(0.56)
    X = np.array([[0.6, 0.01, 0.05]])
    scored = {}
    for margin in (0.0, 0.05, 0.10):
        setting = Setting([scene], 0.2, 0.2, sensor=Sensor.disc(2.0), max_steps=1500,
                          success_margin=margin)  # fmt: skip
        result = setting.evaluate(X)
        assert result.status[0, 0] == 0  # reached, every time
        scored[margin] = setting.score(result)
    assert scored[0.0].violation[0] == 0.0 and scored[0.05].violation[0] == 0.0
    assert scored[0.10].violation[0] == 1.0 and scored[0.10].failed[0] == 1.0
    assert scored[0.05].d[0] == scored[0.0].d[0]  # the objectives are the reached runs'


def test_with_full_sensing_the_controller_and_the_kernel_see_every_grown_obstacle() -> None:
    """Full sensing and keep 0.1 m: the escape of the kernel (with or without the index)
    and of the Controller sees every obstacle grown by keep, not only those within
    reach, and the three follow one path bit for bit. A field where the plain loop's
    escape and the index's once parted (tests/test_index.py)."""
    from test_index import _field

    rng = np.random.default_rng(99)
    obs = _field(rng, 35, 4.0)
    start, goal = (-4.0, 0.0), (4.0, 0.0)
    paths = []
    for index in (False, True):
        sim = simulate(start, goal, obs, 0.6, 0.3, 0.05, robot_radius=R, max_steps=600,
                       escape=True, keep=0.1, index=index)  # fmt: skip
        paths.append(sim.path)
    np.testing.assert_array_equal(paths[0], paths[1])
    assert sim.status == "reached" and sim.escapes >= 1  # the escape had work to do
    table = fixed_table(0.6, 0.3, ESCAPE, margin=0.1, keep=0.1)
    controller = Controller(table, R, sensing_range=math.inf)
    rows = [tuple(o) for o in obs.tolist()]
    driven, _ = drive(controller, start, goal, rows, 0.05, sim.path.shape[0] - 1)
    np.testing.assert_array_equal(driven, sim.path)
