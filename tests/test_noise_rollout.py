"""Noise in the rollout: reproducible by seed, silent at zero, and the Controller's paths.

A robot that believes it is at a noisy pose and senses noisy ranges or disc
centres (vopf_runtime.noise) moves by the displacement it computes there. The
kernel does this inside its loop; here a plain-Python harness feeds the
Controller the same noisy observations, drawn with the runtime's own functions
and the move counter, and the two paths agree bit for bit.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
from test_controller_escape import fixed_table
from test_escape import u_trap

from vopf_runtime import Controller, noise
from vopf_runtime.noise import Noise
from vopf_runtime.sensing import Sensor, beam_directions, lidar_ranges, surface_distance
from vopf_study import PackedScenes, Scene, evaluate_batch, simulate

START, GOAL = (0.0, 0.0), (3.0, 0.0)
R = 0.2


def field_scene() -> list[tuple[float, float, float]]:
    rng = np.random.default_rng(5)
    pts = rng.uniform([0.6, -1.5], [2.6, 1.5], size=(14, 2))
    return [(float(x), float(y), 0.12) for x, y in pts if math.hypot(x, y) > 0.6]


class NoisySensor:
    """The kernel's noisy sensing in plain Python: what the robot at true position ``q``,
    believing it is at ``b``, senses at move ``k`` (disc centres or lidar hits, placed from
    ``b``), drawn with the runtime's own noise functions."""

    def __init__(self, obstacles: Any, sensor: Sensor, model: Noise, reach: float) -> None:
        self.obs = [(float(x), float(y), float(r)) for x, y, r in obstacles]
        self.sensor, self.model = sensor, model
        self.cast = min(sensor.range, reach)
        self.ux, self.uy = [0.0] * sensor.beams, [0.0] * sensor.beams
        beam_directions(0.0, sensor.resolution, self.ux, self.uy)  # a full circle: from 0

    def believed(self, q: tuple[float, float], k: int) -> tuple[float, float]:
        m = self.model
        return noise.noisy_pose(q[0], q[1], m.pose_sigma, m.seed, k)

    def sense(self, q: tuple[float, float], b: tuple[float, float], k: int) -> list[Any]:
        m, sensor, cast, ux, uy = self.model, self.sensor, self.cast, self.ux, self.uy
        sensed: list[Any] = []
        if sensor.kind == "disc":
            for i, (x, y, r) in enumerate(self.obs):  # the kernel's order: by obstacle index
                if surface_distance(q[0], q[1], x, y, r) > sensor.range:
                    continue
                if noise.disc_missed(m.dropout, m.seed, k, i):
                    continue
                ox, oy = noise.noisy_centre(x, y, m.range_sigma, m.seed, k, i)
                sensed.append((ox + (b[0] - q[0]), oy + (b[1] - q[1]), r))
            return sensed
        ranges = [0.0] * sensor.beams
        lidar_ranges(q[0], q[1], self.obs, len(self.obs), 0.0, sensor.resolution, cast, ux, uy,
                     ranges)  # fmt: skip
        for j in range(sensor.beams):
            t = noise.noisy_range(ranges[j], cast, m.range_sigma, m.dropout, m.seed, k, j)
            if t <= cast:
                sensed.append((b[0] + t * ux[j], b[1] + t * uy[j]))
        return sensed


def drive_with_noise(
    controller: Controller,
    obstacles: Any,
    sensor: Sensor,
    model: Noise,
    moves: int,
    *,
    from_believed: bool = False,
    start: tuple[float, float] = START,
    goal: tuple[float, float] = GOAL,
    statuses: list[str] | None = None,
) -> np.ndarray:
    """The kernel's noisy loop in plain Python around ``Controller.step``; the true path.

    ``from_believed``: the move starts where the controller believes it is
    (``Controller.believed``, a memory that smooths the pose), not at the noisy pose.
    ``statuses``, if given, collects each step's status.
    """
    eyes = NoisySensor(obstacles, sensor, model, controller.reach)
    q, g = start, goal
    path = [q]
    for k in range(moves):
        b = eyes.believed(q, k)
        out = controller.step(b, g, eyes.sense(q, b, k), 0.05)
        if statuses is not None:
            statuses.append(out.status)
        if out.status == "stalled":
            break
        if from_believed:
            assert controller.believed is not None
            b = controller.believed
        q = (q[0] + (out.position[0] - b[0]), q[1] + (out.position[1] - b[1]))
        path.append(q)
        if out.status == "reached":
            break
    return np.array(path)


MODELS = [
    Noise(range_sigma=0.02, dropout=0.02, pose_sigma=0.01, seed=11),
    Noise(range_sigma=0.05, seed=3),
    Noise(pose_sigma=0.02, seed=4),
    Noise(dropout=0.2, seed=9),
]


@pytest.mark.parametrize("model", MODELS, ids=str)
@pytest.mark.parametrize("sensor", [Sensor.disc(2.0), Sensor.lidar(beams=120,
                         resolution=math.radians(3.0), range=4.0)], ids=["disc", "lidar"])  # fmt: skip
@pytest.mark.parametrize("escape", [False, True])
def test_the_controller_fed_the_same_noisy_observations_follows_the_kernel(
    model: Noise, sensor: Sensor, escape: bool
) -> None:
    obs = u_trap() if escape else field_scene()
    eta = 0.1 if sensor.kind == "lidar" else 1.0
    sim = simulate(START, GOAL, obs, 0.6, eta, 0.05, robot_radius=R, max_steps=1500,
                   sensor=sensor, escape=escape, noise=model)  # fmt: skip
    controller = Controller(fixed_table(0.6, eta), R, sensing_range=math.inf, escape=escape)
    moves = sim.path.shape[0] - 1 + (sim.status == "stalled")
    path = drive_with_noise(controller, obs, sensor, model, max(moves, 1))
    assert path.shape == sim.path.shape and np.array_equal(path, sim.path)


@pytest.mark.parametrize("sensor", [Sensor.disc(2.0), Sensor.lidar()], ids=["disc", "lidar"])
def test_silent_noise_is_todays_rollout_and_a_seed_is_a_path(sensor: Sensor) -> None:
    obs = u_trap()
    kw: dict[str, Any] = {"robot_radius": R, "max_steps": 2000, "sensor": sensor, "escape": True}
    exact = simulate(START, GOAL, obs, 0.6, 0.1, 0.05, **kw)
    silent = simulate(START, GOAL, obs, 0.6, 0.1, 0.05, noise=Noise(seed=123), **kw)
    assert np.array_equal(silent.path, exact.path) and silent.status == exact.status
    model = Noise(range_sigma=0.02, dropout=0.02, pose_sigma=0.01, seed=7)
    a = simulate(START, GOAL, obs, 0.6, 0.1, 0.05, noise=model, **kw)
    b = simulate(START, GOAL, obs, 0.6, 0.1, 0.05, noise=model, **kw)
    c = simulate(START, GOAL, obs, 0.6, 0.1, 0.05, noise=Noise(range_sigma=0.02, dropout=0.02,
                 pose_sigma=0.01, seed=8), **kw)  # fmt: skip
    assert np.array_equal(a.path, b.path)
    assert not np.array_equal(a.path, exact.path) and not np.array_equal(a.path, c.path)


def test_the_batch_gives_each_scene_its_own_seed_and_every_candidate_the_same_noise() -> None:
    scene = Scene("field", START, GOAL, tuple(field_scene()))
    model = Noise(range_sigma=0.02, dropout=0.02, pose_sigma=0.01, seed=21)
    sensor = Sensor.disc(2.0)
    batch = evaluate_batch([[0.6, 1.0, 0.05], [0.6, 1.0, 0.05]], [scene, scene], robot_radius=R,
                           margin=R, sensor=sensor, noise=model)  # fmt: skip
    assert np.array_equal(batch.min_safe[0], batch.min_safe[1])  # the same noise per scene
    for j in range(2):
        alone = simulate(START, GOAL, scene.obstacles, 0.6, 1.0, 0.05, robot_radius=R,
                         sensor=sensor, noise=Noise(range_sigma=0.02, dropout=0.02,
                         pose_sigma=0.01, seed=noise.scene_seed(21, j)))  # fmt: skip
        assert batch.min_safe[0, j] == float(np.min(alone.clearance)) - 2 * R  # margin R
    assert batch.min_safe[0, 0] != batch.min_safe[0, 1]  # two scenes, two noise streams


def test_noise_needs_a_sensor() -> None:
    with pytest.raises(ValueError, match=r"simulate\(\): `noise` needs disc or lidar sensing"):
        simulate(START, GOAL, u_trap(), 0.6, 1.0, 0.05, robot_radius=R, noise=Noise(pose_sigma=0.1))


def test_a_subset_of_scenes_keeps_each_scenes_noise() -> None:
    """Racing evaluates subsets of the scenes: a scene meets the same noise in a subset."""
    scenes = [Scene(f"s{k}", START, GOAL, tuple(field_scene()[k:])) for k in range(4)]
    packed = PackedScenes.of(scenes)
    model = Noise(range_sigma=0.02, dropout=0.02, pose_sigma=0.01, seed=5)
    kw: dict[str, Any] = {
        "robot_radius": R,
        "margin": R,
        "sensor": Sensor.disc(2.0),
        "noise": model,
    }
    full = evaluate_batch([[0.6, 1.0, 0.05]], packed, **kw)
    part = evaluate_batch([[0.6, 1.0, 0.05]], packed.subset([3, 1]), **kw)
    assert np.array_equal(part.min_safe[0], full.min_safe[0][[3, 1]])
    assert np.array_equal(part.moves[0], full.moves[0][[3, 1]])
