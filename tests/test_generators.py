"""Procedural scenes: determinism, the format, the guarantees, the plain law's failures."""

from __future__ import annotations

import itertools
import json
import math
import subprocess
import sys
from collections import Counter

import numpy as np
import pytest

from vopf_study.engine.rollout import simulate
from vopf_study.scenes import generators as gen
from vopf_study.scenes.format import load_scenes, save_scenes

KINDS = sorted(gen.GENERATORS)
PLAIN = {"lam": 0.6, "eta": 1.0, "step": 0.05, "robot_radius": 0.2, "virtual": False}


@pytest.fixture(scope="module")
def sets():
    return {kind: gen.GENERATORS[kind](6, seed=3) for kind in KINDS}


def _surface(point, scene):
    o = np.array(scene.obstacles)
    return float((np.hypot(o[:, 0] - point[0], o[:, 1] - point[1]) - o[:, 2]).min())


def _polyline_clearance(points, scene):
    """Smallest surface distance from any point of the polyline to a disc (exact)."""
    o = np.array(scene.obstacles)
    best = math.inf
    for a, b in itertools.pairwise(points):
        ab = b - a
        t = np.clip(((o[:, :2] - a) @ ab) / float(ab @ ab), 0.0, 1.0)
        p = a + t[:, None] * ab
        best = min(best, float((np.hypot(*(p - o[:, :2]).T) - o[:, 2]).min()))
    return best


def test_registry_names_the_five_families():
    assert KINDS == ["corridor", "disc-field", "gnron", "narrow-gap", "u-trap"]


@pytest.mark.parametrize("kind", KINDS)
def test_same_seed_same_bytes_other_seed_other_scenes(kind, tmp_path):
    f = gen.GENERATORS[kind]
    a, b = tmp_path / "a.json", tmp_path / "b.json"
    save_scenes(a, f(4, seed=11), source="t")
    save_scenes(b, f(4, seed=11), source="t")
    assert a.read_bytes() == b.read_bytes()
    first = f(4, seed=11)
    other = f(4, seed=12)
    assert all(x.obstacles != y.obstacles for x, y in zip(first, other, strict=True))
    # scene i depends on (seed, i) alone: a shorter run is a prefix
    assert f(2, seed=11) == first[:2]
    assert len({s.obstacles for s in first}) == 4  # the scenes of one file differ too


@pytest.mark.parametrize("kind", KINDS)
def test_round_trip_and_meta(kind, sets, tmp_path):
    scenes = sets[kind]
    path = save_scenes(tmp_path / "s.json", scenes, source="test")
    assert load_scenes(path) == scenes
    for i, s in enumerate(scenes):
        assert s.name == f"{kind}-s3-{i:03d}"
        assert s.meta["generator"] == kind and s.meta["seed"] == 3 and s.meta["index"] == i
        assert s.meta["robot_diameter"] == 0.8 and s.meta["clearance"] == 0.1
        assert s.reference_path_length is not None
        assert s.reference_path_length >= math.dist(s.start, s.goal) - 1e-9


@pytest.mark.parametrize("kind", KINDS)
def test_start_and_goal_clearance(kind, sets):
    need = 0.8 / 2 + 0.1
    worst = min(min(_surface(s.start, s), _surface(s.goal, s)) for s in sets[kind])
    assert worst >= need - 1e-9
    assert worst < 4.0  # a real obstacle nearby (narrow-gap: the wall 3.9 m ahead)


@pytest.mark.parametrize("kind", KINDS)
def test_a_path_exists_for_the_stated_diameter(kind, sets):
    for s in sets[kind]:
        bounds = tuple(s.meta["planner_bounds"])
        path = gen.plan_path(s.start, s.goal, np.array(s.obstacles), bounds, robot_radius=0.4)
        assert path is not None
        assert np.allclose(path.points[0], s.start) and np.allclose(path.points[-1], s.goal)
        assert _polyline_clearance(path.points, s) >= 0.4 - 1e-9
        lo, hi = np.array(bounds[:2]), np.array(bounds[2:])
        assert np.all(path.points >= lo - 1e-9) and np.all(path.points <= hi + 1e-9)
        assert path.length == pytest.approx(s.reference_path_length, abs=1e-4)


def test_planner_refuses_a_gap_narrower_than_the_robot(sets):
    s = sets["narrow-gap"][0]  # a 1 m gap; the strip forbids going round
    bounds = tuple(s.meta["planner_bounds"])
    obs = np.array(s.obstacles)
    assert s.meta["params"]["width"] == 1.0
    # a 0.78 m robot passes (1.0 >= 0.78 + (1 + sqrt 2) * 0.05); a 1.04 m one cannot
    assert gen.plan_path(s.start, s.goal, obs, bounds, robot_radius=0.39) is not None
    assert gen.plan_path(s.start, s.goal, obs, bounds, robot_radius=0.52) is None


def test_reference_length_is_close_to_the_straight_line_when_nothing_is_in_the_way():
    obs = np.array([[5.0, 5.0, 0.1]])
    path = gen.plan_path((0.0, 0.0), (0.0, 8.0), obs, (-2, -1, 6, 9), robot_radius=0.3)
    assert path is not None
    assert path.length == pytest.approx(8.0, abs=1e-9)  # string pulling leaves one segment
    # round a disc of radius 1 in the way: the exact shortest path for a 0.3 m robot is
    # 2 * sqrt(d^2 - R^2) + R * (pi - 2 * acos(R / d)) with d = 4, R = 1.3
    obs = np.array([[0.0, 4.0, 1.0]])
    path = gen.plan_path((0.0, 0.0), (0.0, 8.0), obs, (-3, -1, 3, 9), robot_radius=0.3)
    d, r = 4.0, 1.3
    exact = 2 * math.sqrt(d * d - r * r) + r * (math.pi - 2 * math.acos(r / d))
    assert exact <= path.length <= exact * 1.02


def test_disc_field_density_and_blocked_straight_line():
    scenes = gen.disc_field(6, 0.12, seed=5)
    field = 5.0 * (10.0 - 4.0)
    for s in scenes:
        o = np.array(s.obstacles)
        covered = float(np.sum(np.pi * o[:, 2] ** 2)) / field
        assert 0.12 <= covered <= 0.12 + math.pi * 0.3**2 / field
        assert covered == pytest.approx(s.meta["covered"], abs=1e-3)
        gaps = np.hypot(*(o[:, None, :2] - o[None, :, :2]).T) - o[:, 2][:, None] - o[:, 2]
        assert gaps[~np.eye(len(o), dtype=bool)].min() >= -1e-9  # no overlaps
        assert np.all(np.abs(o[:, 0]) + o[:, 2] <= 2.5 + 1e-9)
        # going straight hits a disc: some disc centre within r + 0.4 of the segment x = 0
        hit = (np.abs(o[:, 0]) < o[:, 2] + 0.4) & (o[:, 1] > 0) & (o[:, 1] < 10)
        assert hit.any()


def test_narrow_gap_has_the_stated_width():
    for s in gen.narrow_gap(4, 1.2, seed=2):
        o = np.array(s.obstacles)
        assert np.allclose(o[:, 1], 4.0)
        xs = np.sort(o[:, 0])
        gaps = np.diff(xs) - 2 * gen.WALL_RADIUS
        assert gaps.max() == pytest.approx(1.2, abs=2e-4)
        assert np.sort(gaps)[-2] < 0  # every other pair of wall discs overlaps
        centre = xs[np.argmax(np.diff(xs))] + gen.WALL_RADIUS + 0.6
        assert centre == pytest.approx(s.meta["gap_centre"], abs=2e-4)


def test_corridor_walls_keep_off_the_centreline_and_the_turns_are_recorded():
    for s in gen.corridor(4, 3, width=1.4, seed=8):
        line = np.array(s.meta["centreline"])
        assert len(line) == 5 and len(s.meta["turn_angles"]) == 3
        assert all(45 <= abs(a) <= 90 for a in s.meta["turn_angles"])
        assert _polyline_clearance(line, s) >= 0.7 - 1e-3
        assert s.reference_path_length <= np.hypot(*np.diff(line, axis=0).T).sum() + 1e-6


def test_u_trap_holds_the_plain_law():
    # Measured: 30 of 30 (seed 0) end "max_steps" near where they started: the U is
    # closed toward the goal and sealed (overlapping discs), and leaving it means moving
    # away from the goal, against the attraction. We allow one escape in 30 so that a
    # change of the rollout's tie-breaking does not break the test; 29/30 is "most".
    scenes = gen.u_trap(30, seed=0)
    out = [simulate(s.start, s.goal, s.obstacles, **PLAIN) for s in scenes]
    status = Counter(r.status for r in out)
    assert status["reached"] <= 1
    assert status["collision"] == 0
    trapped = [r for r in out if r.status == "max_steps"]
    assert len(trapped) >= 29
    for r, s in zip(out, scenes, strict=True):
        if r.status == "max_steps":  # still inside the U: within its reach of the start
            reach = s.meta["front"] + s.meta["width"] / 2 + 0.3
            assert math.dist(r.path[-1], s.start) < reach


def test_disc_field_without_a_straight_line_is_reached_by_some_plain_runs():
    # Measured: 8 of 40 reached (seed 0), the other 32 stuck ("max_steps") in front of
    # the discs, no collision; every scene's straight line is blocked, so a reach means a
    # detour. The band 5..12 leaves room for numerical changes in the rollout.
    scenes = gen.disc_field(40, seed=0)
    status = Counter(simulate(s.start, s.goal, s.obstacles, **PLAIN).status for s in scenes)
    assert 5 <= status["reached"] <= 12
    assert status["reached"] + status["max_steps"] == 40


def test_gnron_defeats_the_plain_law_and_not_the_virtual_obstacle():
    # Measured on 20 scenes: plain law 0/20 reached; the paper's law (lam 0.6, eta 5.15) 20/20.
    scenes = gen.gnron(20, seed=0)
    plain = [simulate(s.start, s.goal, s.obstacles, **PLAIN).status for s in scenes]
    paper = [
        simulate(s.start, s.goal, s.obstacles, 0.6, 5.15, 0.05, robot_radius=0.2).status
        for s in scenes
    ]
    assert plain.count("reached") == 0
    assert paper.count("reached") == 20
    for s in scenes:
        assert _surface(s.goal, s) == pytest.approx(s.meta["goal_gap"], abs=2e-4)
        assert s.meta["goal_gap"] < 2.0  # inside the influence distance rho0


@pytest.mark.parametrize(
    ("call", "message"),
    [
        (lambda: gen.disc_field(0), "disc_field(): `n` must be an integer >= 1; got 0"),
        (lambda: gen.disc_field(2, 0.5), "disc_field(): `density` must be in (0, 0.4]; got 0.5"),
        (
            lambda: gen.narrow_gap(2, 0.9),
            "`width` must be >= `robot_diameter` + (1 + sqrt 2) * `resolution` = 0.9207 m",
        ),
        (lambda: gen.corridor(2, -1), "corridor(): `turns` must be an integer in [0, 20]; got -1"),
        (lambda: gen.u_trap(2, width=(3, 2)), "u_trap(): `width` must be a range (low, high)"),
        (lambda: gen.gnron(2, seed=-1), "gnron(): `seed` must be an integer >= 0; got -1"),
    ],
)
def test_bad_parameters_are_named(call, message):
    with pytest.raises(ValueError) as err:
        call()
    assert message in str(err.value)


def test_impossible_request_says_so():
    with pytest.raises(gen.GenerationError, match="no scene with start/goal clearance"):
        gen.disc_field(1, 0.4, radius_min=0.3, robot_diameter=1.5, seed=0)


def _vopf(*args):
    return subprocess.run(
        [sys.executable, "-m", "vopf_study.cli.main", *args], capture_output=True, text=True
    )


def test_cli_generate_end_to_end(tmp_path):
    out = tmp_path / "c.json"
    proc = _vopf("scenes", "generate", "corridor", "--n", "3", "--seed", "4", "--turns", "3",
                 "--out", str(out))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "wrote 3 corridor scenes" in proc.stdout
    scenes = load_scenes(out)
    assert [s.name for s in scenes] == ["corridor-s4-000", "corridor-s4-001", "corridor-s4-002"]
    assert scenes == gen.corridor(3, 3, seed=4)
    data = json.loads(out.read_text())
    assert data["source"].startswith("vopf scenes generate corridor --n 3 --seed 4 --turns 3")
    # refuses to overwrite, then overwrites with --force
    before = out.read_bytes()
    again = _vopf("scenes", "generate", "gnron", "--n", "1", "--out", str(out))
    assert again.returncode == 2
    assert again.stderr == f"vopf: error: {out}: exists; pass --force to overwrite it\n"
    assert out.read_bytes() == before
    forced = _vopf("scenes", "generate", "gnron", "--n", "1", "--out", str(out), "--force")
    assert forced.returncode == 0 and load_scenes(out)[0].name == "gnron-s0-000"


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["u-trap", "--density", "0.2"],
         "vopf: error: scenes generate u-trap: option --density does not apply to u-trap; "
         "it applies to disc-field\n"),
        (["narrow-gap", "--width", "0.5"],
         "vopf: error: scenes generate narrow-gap: --width must be >= --robot-diameter + "
         "(1 + sqrt 2) * --resolution = 0.9207 m (the gap must pass a 0.8 m robot on the grid); "
         "got 0.5\n"),
        (["disc-field", "--density", "0.9"],
         "vopf: error: scenes generate disc-field: --density must be in (0, 0.4]; got 0.9\n"),
        (["corridor", "--turns", "two"], "argument --turns: expected an integer >= 0; got 'two'"),
        (["maze"], "argument KIND: invalid choice: 'maze'"),
    ],
)  # fmt: skip
def test_cli_bad_option_is_one_clear_line(args, message, tmp_path):
    out = tmp_path / "x.json"
    proc = _vopf("scenes", "generate", *args, "--n", "2", "--out", str(out))
    assert proc.returncode == 2
    assert message in proc.stderr
    assert "Traceback" not in proc.stderr
    assert not out.exists()


def test_candidates_too_close_to_the_start_are_redrawn():
    # the U's base lies `front` ahead of the start; the start needs 0.4 + 0.1 m
    # (nearest base disc: at most half a 0.15 m spacing off the axis)
    scenes = gen.u_trap(6, front=(0.4, 0.52), seed=0)
    assert max(s.meta["attempt"] for s in scenes) > 1  # some draws were refused
    for s in scenes:
        f = s.meta["front"]
        assert 0.5 - 1e-9 <= _surface(s.start, s) <= math.hypot(f + 0.1, 0.075) - 0.1 + 2e-4
        assert f > 0.47
    with pytest.raises(gen.GenerationError, match="in 200 draws"):
        gen.u_trap(1, front=(0.4, 0.45), seed=0)
