"""Sensing: lidar hits against analytic ray-disc intersections; disc sensing by range."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vopf_runtime.sensing import (
    LIDAR_RESOLUTION_DEFAULT,
    Sensor,
    beam_directions,
    lidar_ranges,
    ray_disc,
    scan_start,
)
from vopf_study import simulate


def _scan(
    q, obstacles, beams=360, resolution=LIDAR_RESOLUTION_DEFAULT, max_range=12.0, heading=0.0
):
    start = scan_start(heading, beams, resolution)
    ux, uy = [0.0] * beams, [0.0] * beams
    beam_directions(start, resolution, ux, uy)
    ranges = [0.0] * beams
    lidar_ranges(*q, obstacles, len(obstacles), start, resolution, max_range, ux, uy, ranges)
    return start, ranges


def test_ray_disc_analytic():
    # from the origin along +x to a disc at (3, 0) of radius 1: surface at 2
    assert ray_disc(0.0, 0.0, 1.0, 0.0, 3.0, 0.0, 1.0) == 2.0
    # offset by 0.6: t = 3 - sqrt(1 - 0.36) = 2.2
    assert ray_disc(0.0, 0.0, 1.0, 0.0, 3.0, 0.6, 1.0) == pytest.approx(2.2, rel=1e-15)
    assert ray_disc(0.0, 0.0, 1.0, 0.0, 3.0, 1.2, 1.0) == math.inf  # passes by
    assert ray_disc(0.0, 0.0, -1.0, 0.0, 3.0, 0.0, 1.0) == math.inf  # behind
    assert ray_disc(3.0, 0.5, 1.0, 0.0, 3.0, 0.0, 1.0) == 0.0  # from inside


def test_scan_of_one_disc_matches_the_analytic_intersections():
    disc = (3.0, 1.0, 0.5)
    _, ranges = _scan((0.0, 0.0), [disc])
    c = math.hypot(3.0, 1.0)
    half = math.degrees(math.asin(0.5 / c))
    centre = math.degrees(math.atan2(1.0, 3.0))
    hit = [b for b in range(360) if ranges[b] < math.inf]
    assert hit == [b for b in range(360) if abs(b - centre) < half]  # every beam in the shadow
    for b in hit:  # analytic: t = p - sqrt(p^2 - (c^2 - r^2)), p = u . centre
        u = (math.cos(math.radians(b)), math.sin(math.radians(b)))
        p = u[0] * 3.0 + u[1] * 1.0
        assert ranges[b] == pytest.approx(p - math.sqrt(p * p - (c * c - 0.25)), rel=1e-12)


def test_occlusion_keeps_the_nearer_surface():
    near, far = (2.0, 0.0, 0.5), (5.0, 0.0, 2.0)
    _, ranges = _scan((0.0, 0.0), [far, near])
    assert ranges[0] == pytest.approx(1.5)  # the near disc hides the far one
    assert ranges[20] == pytest.approx(ray_disc(0, 0, math.cos(math.radians(20)),
                                                math.sin(math.radians(20)), *far))  # fmt: skip


def test_range_limits_the_hits():
    _, ranges = _scan((0.0, 0.0), [(10.0, 0.0, 1.0)], max_range=8.0)
    assert all(r == math.inf for r in ranges)
    _, ranges = _scan((0.0, 0.0), [(10.0, 0.0, 1.0)], max_range=9.0)
    assert ranges[0] == 9.0


def test_partial_field_of_view_is_centred_on_the_heading():
    beams, res = 91, math.radians(1)
    start, ranges = _scan((0.0, 0.0), [(0.0, 3.0, 0.3)], beams=beams, resolution=res,
                          heading=math.pi / 2)  # fmt: skip
    assert start == pytest.approx(math.pi / 2 - math.radians(45))
    assert ranges[45] == pytest.approx(2.7)  # the middle beam looks along the heading
    _, behind = _scan((0.0, 0.0), [(0.0, -3.0, 0.3)], beams=beams, resolution=res,
                      heading=math.pi / 2)  # fmt: skip
    assert all(r == math.inf for r in behind)


def test_random_scans_match_brute_force():
    rng = np.random.default_rng(5)
    for trial in range(200):
        obs = [tuple(o) for o in np.column_stack(
            [rng.uniform(-5, 5, 6), rng.uniform(-5, 5, 6), rng.choice([0.05, 0.3, 1.0], 6)]
        )]  # fmt: skip
        q = tuple(rng.uniform(-1, 1, 2))
        beams = 360 if trial % 2 else int(rng.integers(5, 200))
        res = math.radians(1.0) if trial % 2 else math.radians(rng.uniform(0.3, 1.5))
        start, ranges = _scan(q, obs, beams, res, 6.0, heading=rng.uniform(-3, 3))
        for b in range(beams):
            a = start + b * res
            t = min(ray_disc(*q, math.cos(a), math.sin(a), *o) for o in obs)
            assert ranges[b] == (t if t <= 6.0 else math.inf)


def test_sensor_validation_messages():
    with pytest.raises(
        ValueError, match=r"Sensor: `kind` must be one of \['full', 'disc', 'lidar'\]; got 'sonar'"
    ):
        Sensor("sonar")
    with pytest.raises(ValueError, match=r"Sensor: `range` must be a finite number > 0; got -1.0"):
        Sensor.disc(-1.0)
    with pytest.raises(ValueError, match=r"must not exceed a full circle"):
        Sensor.lidar(beams=720, resolution=math.radians(1))


def test_disc_sensing_beyond_rho0_is_the_paper_law():
    obs = [(1.5, 1.1, 0.0), (3.0, 0.0, 0.2)]
    a = simulate((0.5, 1.0), (4.0, 1.0), obs, 0.6, 1.0, 0.1, robot_radius=0.2)
    b = simulate((0.5, 1.0), (4.0, 1.0), obs, 0.6, 1.0, 0.1, robot_radius=0.2,
                 sensor=Sensor.disc(2.0))  # fmt: skip
    np.testing.assert_array_equal(a.path, b.path)


def test_short_disc_sensing_sees_the_obstacle_late():
    obs = [(1.5, 1.1, 0.0)]
    a = simulate((0.5, 1.0), (2.0, 1.0), obs, 0.6, 1.0, 0.05, robot_radius=0.2)
    b = simulate((0.5, 1.0), (2.0, 1.0), obs, 0.6, 1.0, 0.05, robot_radius=0.2,
                 sensor=Sensor.disc(0.5))  # fmt: skip
    # the first moves, with the obstacle out of sight, go straight at the goal
    first = int(np.argmax(b.clearance <= 0.5))  # the first position that sees it
    assert first > 5
    np.testing.assert_array_equal(b.path[: first + 1, 1], 1.0)
    assert np.all(a.path[1 : first + 1, 1] != 1.0)  # the full law bent the path at once
    assert b.status == "reached"


def test_lidar_rollout_sees_points_on_the_surfaces():
    obs = [(1.5, 1.3, 0.2)]
    r = simulate((0.5, 1.0), (2.5, 1.0), obs, 0.6, 0.02, 0.05, robot_radius=0.1,
                 sensor=Sensor.lidar())  # fmt: skip
    assert r.status == "reached"
    assert np.all(r.clearance >= 0.1)
    assert r.path[:, 1].max() < 1.1 or r.path[:, 1].min() < 1.0  # it was pushed off the line
