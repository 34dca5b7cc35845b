"""The disc memory (``vopf_runtime.memory``): each disc's centre averaged over its sightings.

A static disc seen with i.i.d. noise is remembered with the noise shrunk by
1/sqrt(N); discs are associated by the nearest centre within the gate (never by
id), a disc missed for a step is still there, and one unseen for longer than
``forget`` steps, or beyond the horizon, is dropped. The kernel and the
Controller, fed the same noisy discs, follow the same path bit for bit with the
memory on; with it off (``memory=None``) every other test holds today's paths.
"""

from __future__ import annotations

import math
import random
from collections.abc import MutableSequence, Sequence
from typing import Any

import numpy as np
import pytest
from test_controller_escape import fixed_table
from test_escape import u_trap
from test_noise_rollout import GOAL, MODELS, START, R, drive_with_noise, field_scene
from test_unicycle import ESCAPE, ROBOT, drive_unicycle

from vopf_runtime import Controller, Memory
from vopf_runtime import memory as tracking
from vopf_runtime.memory import (
    CAPACITY,
    COUNT,
    SEEN,
    TRACK_SIZE,
    X,
    Y,
    believe,
    scratch_size,
    update,
)
from vopf_runtime.noise import Noise
from vopf_runtime.sensing import Sensor
from vopf_study import Scene, evaluate_batch, simulate

DISC = Sensor.disc(2.0)


def empty(capacity: int = CAPACITY) -> tuple[list[list[float]], list[float]]:
    return [[0.0] * TRACK_SIZE for _ in range(capacity)], [0.0] * scratch_size(capacity)


def fold(tracks: Any, n: int, sensed: Any, step: int, taken: Any, m: Memory | None = None) -> int:
    depth, gate, forget, _ = (m or Memory()).params()
    return update(tracks, n, sensed, len(sensed), 0.0, 0.0, step, depth, gate, forget, 2.0, taken)


def brute_update(
    tracks: Sequence[MutableSequence[float]],
    n: int,
    sensed: Sequence[Sequence[float]],
    m: int,
    qx: float,
    qy: float,
    step: int,
    depth: float,
    gate: float,
    forget: float,
    horizon: float,
    taken: MutableSequence[float],
) -> int:
    """The association :func:`update` makes, by comparing each disc with every track (the
    reference the hash grid must agree with); folds the discs ``sensed[:m]`` (rows ``(x, y, radius)`` [m], world frame) seen at
    ``step`` from ``(qx, qy)`` into ``tracks[:n]``; return how many tracks remain.

    Each disc, in order, updates the nearest track within ``gate`` [m] not yet taken
    at this step (the running mean over at most ``depth`` sightings), or starts a
    track. Then the tracks not seen for more than ``forget`` steps, or whose surface
    lies farther than ``horizon`` [m] from ``(qx, qy)``, are dropped; the others keep
    their order (new ones last). ``taken`` is scratch space, one number per track.
    """
    for i in range(n):
        taken[i] = 0.0
    g2 = gate * gate
    for j in range(m):
        row = sensed[j]
        sx = row[0]
        sy = row[1]
        best = -1
        best_d2 = math.inf
        for i in range(n):
            t = tracks[i]
            dx = sx - t[X]
            if dx > gate or dx < -gate:
                continue
            dy = sy - t[Y]
            if dy > gate or dy < -gate:
                continue
            d2 = dx * dx + dy * dy
            if d2 <= g2 and d2 < best_d2 and taken[i] == 0.0:
                best = i
                best_d2 = d2
        best, n = tracking.fold(tracks, n, best, sx, sy, row[2], step, depth)
        taken[best] = 1.0
    return tracking.prune(tracks, n, qx, qy, step, forget, horizon)


@pytest.mark.parametrize("seed", range(6))
def test_the_hash_grid_finds_what_comparing_every_track_finds(seed: int) -> None:
    """Random discs, some on a grid 0.15 m apart, some anywhere, some twice at a distance
    of exactly the gate or on a cell's edge; the grid's association is the brute one's."""
    rng = random.Random(seed)
    memory = Memory(gate=0.07, forget=3, depth=8)
    depth, gate, forget, _ = memory.params()
    a, sa = empty(64)
    b, sb = empty(64)
    na = nb = 0
    base = [(0.15 * rng.randint(-8, 8), 0.15 * rng.randint(-8, 8), 0.075) for _ in range(40)]
    for k in range(60):
        seen = [(x + rng.gauss(0.0, 0.03), y + rng.gauss(0.0, 0.03), r) for x, y, r in base
                if rng.random() > 0.2]  # fmt: skip
        seen += [(rng.uniform(-1.2, 1.2), rng.uniform(-1.2, 1.2), 0.05) for _ in range(5)]
        seen += [(seen[0][0] + gate, seen[0][1], 0.05), (7 * gate, -3 * gate, 0.05)]
        na = update(a, na, seen, len(seen), 0.0, 0.0, k, depth, gate, forget, 2.0, sa)
        nb = brute_update(b, nb, seen, len(seen), 0.0, 0.0, k, depth, gate, forget, 2.0, sb)
        assert na == nb and a[:na] == b[:nb]


@pytest.mark.parametrize("sightings", [1, 4, 16, 50])
def test_a_static_disc_is_remembered_with_the_noise_shrunk_by_root_n(sightings: int) -> None:
    sigma, trials = 0.02, 400
    rng = random.Random(sightings)
    errors = []
    for _ in range(trials):
        tracks, taken = empty(4)
        n = 0
        for k in range(sightings):
            seen = [(1.0 + rng.gauss(0.0, sigma), 0.5 + rng.gauss(0.0, sigma), 0.075)]
            n = fold(tracks, n, seen, k, taken, Memory(gate=0.2))  # 7 sigma: never lost
        assert n == 1 and tracks[0][COUNT] == sightings
        errors.append(tracks[0][X] - 1.0)
    spread = float(np.std(errors))
    # the standard error of a standard deviation from 400 trials is about 3.5 %
    assert spread == pytest.approx(sigma / math.sqrt(sightings), rel=0.15)


def test_the_depth_caps_the_average() -> None:
    tracks, taken = empty(4)
    n = 0
    for k in range(30):
        n = fold(tracks, n, [(0.01 * k, 0.0, 0.1)], k, taken, Memory(depth=3, gate=1.0))
    assert n == 1 and tracks[0][COUNT] == 3.0  # a running mean of weight 1/3 from then on
    assert tracks[0][X] == pytest.approx(0.27, abs=1e-6)  # a ramp, lagged by 2 steps


def test_neighbours_are_told_apart_by_the_nearest_centre_within_the_gate() -> None:
    """BARN's cylinders touch (0.15 m apart): noisy sightings never swap their tracks."""
    centres = [(0.15 * i, 0.0, 0.075) for i in range(5)]
    rng = random.Random(3)
    tracks, taken = empty()
    n = 0
    for k in range(200):
        seen = [(x + rng.gauss(0.0, 0.02), y + rng.gauss(0.0, 0.02), r) for x, y, r in centres]
        rng.shuffle(seen)  # no ids, no order to rely on
        n = fold(tracks, n, seen, k, taken)
    live = sorted((t[X], t[Y]) for t in tracks[:n] if t[COUNT] > 10)
    assert len(live) == 5
    for (x, y), (cx, cy, _) in zip(live, centres, strict=True):
        assert math.hypot(x - cx, y - cy) < 0.01


def test_a_missed_disc_is_remembered_then_forgotten() -> None:
    tracks, taken = empty(4)
    a, b = (0.0, 1.0, 0.1), (0.0, -1.0, 0.1)
    n = fold(tracks, 0, [a, b], 0, taken)
    for k in range(1, 6):  # b unseen for five steps: forget 5 keeps it
        n = fold(tracks, n, [a], k, taken)
        assert n == 2 and tracks[1][SEEN] == 0
    n = fold(tracks, n, [a], 6, taken)
    assert n == 1 and (tracks[0][X], tracks[0][Y]) == (0.0, 1.0)


def test_a_disc_beyond_the_horizon_is_dropped_and_the_order_kept() -> None:
    tracks, taken = empty(8)
    rows = [(1.0, 0.0, 0.1), (3.0, 0.0, 0.1), (0.0, 1.0, 0.1)]
    n = fold(tracks, 0, rows, 0, taken)  # horizon 2 m from the origin
    assert n == 2 and [t[X] for t in tracks[:2]] == [1.0, 0.0]


def test_a_full_memory_makes_room_by_the_track_seen_longest_ago() -> None:
    tracks, taken = empty(3)
    m = Memory(gate=0.01, forget=100)
    n = 0
    for k, x in enumerate((0.1, 0.2, 0.3)):
        n = fold(tracks, n, [(x, 0.0, 0.05)], k, taken, m)
    n = fold(tracks, n, [(0.2, 0.0, 0.05), (0.3, 0.0, 0.05), (0.4, 0.0, 0.05)], 3, taken, m)
    assert n == 3 and sorted(t[X] for t in tracks) == pytest.approx([0.2, 0.3, 0.4])


@pytest.mark.parametrize("model", MODELS[:3], ids=str)
@pytest.mark.parametrize("keep", [0.0, 0.1])
@pytest.mark.parametrize("escape", [False, True])
def test_the_controller_with_a_memory_follows_the_kernel(
    model: Noise, keep: float, escape: bool
) -> None:
    obs = u_trap() if escape else field_scene()
    memory = Memory()
    sim = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, max_steps=1500,
                   sensor=DISC, escape=escape, noise=model, keep=keep, memory=memory)  # fmt: skip
    entry: dict[str, Any] = {"margin": 0.1, "keep": keep} if keep else {}
    table = fixed_table(0.6, 1.0, ESCAPE if escape else None, **entry)
    controller = Controller(table, R, sensing_range=math.inf, memory=memory)
    assert controller.memory is memory
    moves = sim.path.shape[0] - 1 + (sim.status == "stalled")
    path = drive_with_noise(controller, obs, DISC, model, max(moves, 1))
    assert path.shape == sim.path.shape and np.array_equal(path, sim.path)
    plain = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, max_steps=1500,
                     sensor=DISC, escape=escape, noise=model, keep=keep)  # fmt: skip
    assert not np.array_equal(plain.path, sim.path)  # the memory changes what the law sees


@pytest.mark.parametrize("model", [MODELS[0], MODELS[2], Noise()], ids=str)
@pytest.mark.parametrize("escape", [False, True])
def test_the_controller_smoothing_its_pose_follows_the_kernel(model: Noise, escape: bool) -> None:
    obs = u_trap() if escape else field_scene()
    memory = Memory(pose_gain=0.1)
    sim = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, max_steps=1500,
                   sensor=DISC, escape=escape, noise=model, keep=0.1, memory=memory)  # fmt: skip
    table = fixed_table(0.6, 1.0, ESCAPE if escape else None, margin=0.1, keep=0.1)
    controller = Controller(table, R, sensing_range=math.inf, memory=memory)
    moves = sim.path.shape[0] - 1 + (sim.status == "stalled")
    path = drive_with_noise(controller, obs, DISC, model, max(moves, 1), from_believed=True)
    assert path.shape == sim.path.shape and np.array_equal(path, sim.path)
    if model.pose_sigma > 0.0:
        alone = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, max_steps=1500,
                         sensor=DISC, escape=escape, noise=model, keep=0.1, memory=Memory())  # fmt: skip
        assert not np.array_equal(alone.path, sim.path)


@pytest.mark.parametrize("memory", [Memory(depth=20), Memory(pose_gain=0.2)], ids=str)
def test_the_unicycle_with_a_memory_follows_the_kernel(memory: Memory) -> None:
    """With the memory alone, and smoothing its pose too."""
    model = MODELS[0]
    sim = simulate(START, GOAL, u_trap(), 0.6, 1.0, ROBOT.v_max * ROBOT.dt, robot_radius=R,
                   max_steps=600, sensor=DISC, escape=True, noise=model, keep=0.1,
                   kinematics=ROBOT, levels=[(0.05, 0.6, 1.0)], memory=memory)  # fmt: skip
    table = fixed_table(0.6, 1.0, ESCAPE, margin=0.1, keep=0.1, kinematics=ROBOT.to_json())
    controller = Controller(table, R, sensing_range=math.inf, memory=memory)
    moves = sim.path.shape[0] - 1 + (sim.status == "stalled")
    path, _ = drive_unicycle(controller, u_trap(), DISC, model, max(moves, 1))
    assert path.shape == sim.path.shape and np.array_equal(path, sim.path)


def test_smoothing_shrinks_the_pose_noise() -> None:
    """A robot that stands still (its moves predict where it is) and is told a noisy
    position: the pose it believes has the noise of a running mean, sqrt(g / (2 - g))."""
    rng = random.Random(1)
    gain, sigma = 0.1, 0.01
    px, errors = 0.0, []
    for k in range(20000):
        x = rng.gauss(0.0, sigma)
        px, _ = believe(x, 0.0, px, 0.0, gain) if k else (x, 0.0)
        errors.append(px)
    assert float(np.std(errors[100:])) == pytest.approx(
        sigma * math.sqrt(gain / (2 - gain)), rel=0.1
    )


def test_the_batch_remembers_what_simulate_remembers() -> None:
    scene = Scene("trap", START, GOAL, tuple(u_trap()))
    model = Noise(range_sigma=0.02, dropout=0.02, pose_sigma=0.01, seed=4)
    memory = Memory()
    kw: dict[str, Any] = {"sensor": DISC, "escape": True, "keep": 0.1, "memory": memory}
    batch = evaluate_batch([[0.6, 1.0, 0.05]], [scene], robot_radius=R, margin=R, noise=model,
                           max_steps=800, **kw)  # fmt: skip
    alone = simulate(START, GOAL, u_trap(), 0.6, 1.0, 0.05, robot_radius=R, max_steps=800,
                     noise=Noise(0.02, 0.02, 0.01, seed=_seed(4, 0)), **kw)  # fmt: skip
    assert batch.moves[0, 0] == alone.path.shape[0] - 1
    assert batch.min_safe[0, 0] == float(np.min(alone.clearance)) - 2 * R


def _seed(seed: int, scene: int) -> int:
    from vopf_runtime.noise import scene_seed  # why: only the batch test needs it

    return scene_seed(seed, scene)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"depth": 0}, "Memory: `depth` must be an integer >= 1; got 0"),
        ({"depth": 2.5}, "Memory: `depth` must be an integer >= 1; got 2.5"),
        ({"depth": True}, "Memory: `depth` must be an integer >= 1; got True"),
        ({"forget": -1}, "Memory: `forget` must be an integer >= 0; got -1"),
        ({"gate": 0.0}, "Memory: `gate` must be a finite number > 0; got 0.0"),
        ({"gate": math.nan}, "Memory: `gate` must be a"),
        ({"pose_gain": 0.0}, "Memory: `pose_gain` must be a finite number > 0; got 0.0"),
        ({"pose_gain": 1.5}, "Memory: `pose_gain` must be a number in (0, 1]; got 1.5"),
    ],
)
def test_a_bad_memory_is_refused_naming_its_parameter(kwargs: Any, message: str) -> None:
    with pytest.raises(ValueError, match=message.replace("(", r"\(").replace(")", r"\)")):
        Memory(**kwargs)


def test_the_memory_needs_disc_sensing_and_a_memory() -> None:
    with pytest.raises(ValueError, match=r"simulate\(\): `memory` needs disc sensing"):
        simulate(START, GOAL, u_trap(), 0.6, 1.0, 0.05, sensor=Sensor.lidar(), memory=Memory())
    with pytest.raises(ValueError, match=r"simulate\(\): `memory` must be a"):
        simulate(START, GOAL, u_trap(), 0.6, 1.0, 0.05, sensor=DISC, memory=(50, 0.07, 5))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"Controller\(\): `memory` must be a"):
        Controller(fixed_table(0.6, 1.0), R, memory="on")  # type: ignore[arg-type]


def test_the_memory_starts_afresh_with_a_new_goal_and_on_reset() -> None:
    controller = Controller(fixed_table(0.6, 1.0), R, memory=Memory())
    disc = [(1.0, 1.0, 0.1)]
    controller.step((0.0, 0.0), GOAL, disc, 0.05)
    controller.step((0.0, 0.0), GOAL, [(1.01, 1.0, 0.1)], 0.05)
    assert controller._tick == 2 and controller._tracks[0][X] == pytest.approx(1.005)
    controller.step((0.0, 0.0), (2.0, 2.0), disc, 0.05)  # a new goal: a new rollout
    assert controller._tick == 1 and controller._tracks[0][X] == 1.0
    controller.reset()
    controller.step((0.0, 0.0), (2.0, 2.0), [(1.02, 1.0, 0.1)], 0.05)
    assert controller._tick == 1 and controller._tracks[0][X] == 1.02


# --- the table entry's memory (schema 1.3) ----------------------------------------------


def test_a_table_entry_carries_its_memory_and_round_trips() -> None:
    """An entry's ``memory`` loads into a Memory, writes back the same JSON, and stamps the
    table 1.3.0; a table without one stays 1.2.0."""
    from vopf_runtime.codec import load_table, seal_table  # the document layer
    from vopf_runtime.table import memory_to_json, schema_version_for

    memory = Memory(depth=20, gate=0.05, forget=3, pose_gain=0.1)
    table = fixed_table(0.6, 1.0, ESCAPE, margin=0.1, keep=0.11, memory=memory_to_json(memory))
    entry = table.robots[0]
    assert entry.memory == memory
    doc = table.to_json()
    assert doc["robots"][0]["memory"] == {"depth": 20, "gate": 0.05, "forget": 3,
                                          "pose_gain": 0.1}  # fmt: skip
    assert load_table(seal_table(doc)).robots == table.robots
    assert schema_version_for(doc["robots"]) == "1.3.0"
    assert schema_version_for(fixed_table(0.6, 1.0).to_json()["robots"]) == "1.2.0"


def test_the_controller_takes_the_entrys_memory_unless_told_otherwise() -> None:
    """``memory=None`` takes the entry's and ``False`` none; with the entry's, the Controller
    drives the kernel's path with that memory, bit for bit, under noise."""
    from vopf_runtime.table import memory_to_json  # the entry's JSON form

    memory = Memory(pose_gain=0.1)
    table = fixed_table(0.6, 1.0, ESCAPE, margin=0.1, keep=0.1, memory=memory_to_json(memory))
    assert Controller(table, R).memory == memory
    assert Controller(table, R, memory=True).memory == memory
    assert Controller(table, R, memory=False).memory is None
    other = Memory(depth=10)
    assert Controller(table, R, memory=other).memory is other
    assert Controller(fixed_table(0.6, 1.0), R).memory is None  # an entry without one
    assert Controller(fixed_table(0.6, 1.0), R, memory=True).memory == Memory()
    model = MODELS[2]
    obs = u_trap()
    sim = simulate(START, GOAL, obs, 0.6, 1.0, 0.05, robot_radius=R, max_steps=1500,
                   sensor=DISC, escape=True, noise=model, keep=0.1, memory=memory)  # fmt: skip
    controller = Controller(table, R, sensing_range=math.inf)
    moves = sim.path.shape[0] - 1 + (sim.status == "stalled")
    path = drive_with_noise(controller, obs, DISC, model, max(moves, 1), from_believed=True)
    assert sim.status == "reached" and np.array_equal(path, sim.path)


def test_vopf_validate_takes_the_entrys_memory_and_no_memory_switches_it_off(tmp_path) -> None:
    """The primary of ``vopf validate --table FILE`` plans with the entry's memory (the
    metrics record it, and its runs differ from --no-memory's under noise); the
    ``--memory-*`` options change it."""
    import csv
    import json

    from vopf_runtime.codec import dump_table  # the table file a user passes
    from vopf_runtime.table import memory_to_json
    from vopf_study.cli.main import main
    from vopf_study.scenes.bundled import load_barn
    from vopf_study.scenes.format import save_scenes

    memory = Memory(pose_gain=0.1)
    table = fixed_table(0.6, 1.0, ESCAPE, margin=0.1, keep=0.11, memory=memory_to_json(memory))
    path = tmp_path / "table.json"
    path.write_text(dump_table(table))
    scenes = tmp_path / "scenes.json"
    save_scenes(scenes, load_barn()[:6], source="the first six BARN worlds", note="a test")
    common = ["validate", "--scenes", str(scenes), "--table", str(path), "--robot-diameter",
              "0.4", "--baselines", "none", "--range-noise", "0.02", "--pose-noise", "0.01",
              "--seed", "1", "--max-steps", "600"]  # fmt: skip
    runs = {}
    for tag, extra in (("entry", []), ("off", ["--no-memory"]),
                       ("gain", ["--memory-pose-gain", "1"])):  # fmt: skip
        out = tmp_path / tag
        assert main([*common, *extra, "--out", str(out)]) == 0
        doc = json.loads((out / "metrics.json").read_text())
        runs[tag] = (
            doc["settings"]["planners"]["primary"].get("memory"),
            [row["moves"] for row in csv.DictReader((out / "scenes.csv").open())],
        )
    assert runs["entry"][0] == {"depth": 50, "gate": 0.07, "forget": 5, "pose_gain": 0.1}
    assert runs["off"][0] is None
    assert runs["gain"][0] == {"depth": 50, "gate": 0.07, "forget": 5, "pose_gain": 1.0}
    assert runs["entry"][1] != runs["off"][1] and runs["entry"][1] != runs["gain"][1]
