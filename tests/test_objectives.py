"""The paper's objectives (eqs. 5-11) on hand-made paths, and the section 3.2 known answer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from vopf_study import SEC_3_2, SEC_3_4, ObjectiveSpec, paper_figure2, path_objectives
from vopf_study.optimize.sweeps import lambda_grid, lambda_sweep

# A staircase: right, up, right. Turns: +pi/2 at (1, 0), -pi/2 at (1, 1).
STAIRS = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [2.0, 1.0]])


def test_alphapath_eq7_sums_squared_normalised_turns():
    o = path_objectives(STAIRS, np.full(4, np.inf), robot_radius=0.1, margin=0.1)
    assert o.alphapath == pytest.approx(0.25 + 0.25, rel=1e-15)
    assert o.d == 0.0  # no position within rho0: the influence window is empty
    assert o.F == o.alphapath


def test_a_reversal_is_a_turn_of_pi_not_minus_pi():
    back = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    o = path_objectives(back, np.full(3, np.inf), robot_radius=0.0, margin=0.1)
    assert o.alphapath == 1.0
    o34 = path_objectives(back, np.full(3, np.inf), robot_radius=0.0, margin=0.1, spec=SEC_3_4)
    assert o34.alphapath == pytest.approx(5.0)  # eq. 9: |pi| > pi/2 -> 5 pi; eq. 11: / pi


def test_d_eq6_penalises_positions_inside_the_margin_by_w():
    # R = 0.2, margin = 0.2: safe = clearance - 0.4
    clearance = np.array([0.5, 0.3, 0.4, 3.0])
    o = path_objectives(STAIRS, clearance, robot_radius=0.2, margin=0.2)
    # influence window: the first three (clearance <= rho0 = 2); safe = 0.1, -0.1, 0
    assert o.d == pytest.approx((0.1 / 2) ** 2 + (20 * -0.1 / 2) ** 2, rel=1e-12)
    assert o.min_safe == pytest.approx(-0.1)
    whole = path_objectives(
        STAIRS, clearance, robot_radius=0.2, margin=0.2, spec=ObjectiveSpec(window="path")
    )
    assert whole.d == pytest.approx(o.d + (2.6 / 2) ** 2, rel=1e-12)


def test_d_a_to_b_window_runs_from_entering_the_margin_to_moving_away():
    path = np.column_stack([np.arange(7.0), np.zeros(7)])
    clearance = np.array([1.0, 0.5, 0.35, 0.3, 0.38, 0.6, 0.3])  # R + margin = 0.4
    spec = ObjectiveSpec(window="a-to-b")
    o = path_objectives(path, clearance, robot_radius=0.2, margin=0.2, spec=spec)
    # A = position 2 (first safe <= 0); B = position 5 (moving away, safe > 0): 2, 3, 4 count
    safe = clearance[2:5] - 0.4
    assert o.d == pytest.approx(np.sum((20 * safe / 2) ** 2), rel=1e-12)


def test_section_3_4_penalty_for_turns_deep_inside_the_margin():
    # one right-angle turn at a vertex 0.1 m inside the margin (safe = -0.1)
    clearance = np.array([1.0, 0.3, 1.0, 1.0])
    o = path_objectives(STAIRS, clearance, robot_radius=0.2, margin=0.2, spec=SEC_3_4)
    turn1 = math.pi / 2 + 100 * math.pi * (-0.04 + 0.1) / 0.2  # eq. 10 at the first vertex
    turn2 = math.pi / 2
    assert o.alphapath == pytest.approx((turn1 + turn2) / math.pi, rel=1e-12)
    # d with w = 3
    safe = clearance - 0.4
    expected_d = sum((3 * s if s < 0 else s) ** 2 / 4 for s in safe)
    assert o.d == pytest.approx(expected_d, rel=1e-12)


def test_section_3_4_needs_a_positive_margin():
    with pytest.raises(ValueError, match=r"`margin` must be a finite number > 0; got 0.0"):
        path_objectives(STAIRS, np.ones(4), robot_radius=0.2, margin=0.0, spec=SEC_3_4)


def test_objective_spec_rejects_unknown_readings():
    with pytest.raises(ValueError, match=r"`window` must be one of .*; got 'a-b'"):
        ObjectiveSpec(window="a-b")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"`scale` must be a finite number > 0; got 0.0"):
        ObjectiveSpec(scale=0.0)


def test_fitness_eq8_weights():
    assert ObjectiveSpec(w1=2.0, w2=0.5).fitness(d=4.0, alphapath=1.0) == 4.0
    assert SEC_3_2.fitness(d=4.0, alphapath=1.0) == 5.0


@pytest.mark.parametrize("window", ["influence", "a-to-b"])
def test_section_3_2_known_answer_lambda_near_0_64(window):
    """Paper, section 3.2 / Figure 3: 0.4 m robot, step 0.1 m, margin = radius, eta = 1: lam = 0.64.

    Tolerance 0.03: the paper's grid and several readings are unstated (obstacle size,
    d's window, the goal rule); across our readings lam* moves by at most 0.01, and the
    minimum is interior (F rises on both sides of it).
    """
    res = lambda_sweep(
        paper_figure2(),
        step=0.1,
        robot_radius=0.2,
        margin=0.2,
        eta=1.0,
        lam=lambda_grid(99),
        spec=ObjectiveSpec(window=window),
    )
    b = res.best
    assert b is not None
    assert abs(res.lam[b] - 0.64) <= 0.03
    reached = np.flatnonzero(res.reached)
    assert reached[0] < b < reached[-1]
    assert res.F[b] < res.F[reached[0]] and res.F[b] < res.F[reached[-1]]
    assert res.min_safe[b] > -0.01  # at the optimum the robot keeps (nearly) the margin
