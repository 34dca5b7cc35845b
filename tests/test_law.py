"""The force law (eqs. 1-4) against hand-computed values, and its guards."""

from __future__ import annotations

import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from vopf_runtime import RHO_FLOOR, law, total_force

# Robot at the origin, goal (2, 0), a disc of radius 0.5 centred at (0, 1); eta = 2, lam = 0.5.
# eq. 1: (2, 0). eq. 2: rho = 0.5, |f| = 2 (1/0.5 - 1/2) / 0.5**2 = 12, along (0, -1).
# eq. 4: rho_vo = (2 + 0.5) / 2 = 1.25; eq. 3: |f| = 2 (1/0.625 - 1/2) / 0.625**2 = 5.632, along +x.
CASE = dict(q=(0.0, 0.0), goal=(2.0, 0.0), obstacles=[(0.0, 1.0, 0.5)], lam=0.5, eta=2.0)


def test_hand_computed_total_force():
    fx, fy = total_force(**CASE)
    assert fx == pytest.approx(2.0 + 5.632, rel=1e-12)
    assert fy == pytest.approx(-12.0, rel=1e-12)


def test_classical_field_has_no_virtual_obstacle():
    fx, fy = total_force(**CASE, virtual=False)
    assert (fx, fy) == pytest.approx((2.0, -12.0), rel=1e-12)


def test_zeta_scales_attraction_only():
    fx, fy = total_force(**CASE, zeta=3.0)
    assert (fx, fy) == pytest.approx((6.0 + 5.632, -12.0), rel=1e-12)


def test_nothing_acts_beyond_rho0():
    # surface distance 2.5 m > rho0 = 2 m: no repulsion, so no virtual obstacle either
    fx, fy = total_force((0.0, 0.0), (2.0, 0.0), [(0.0, 3.0, 0.5)], 0.5, 2.0)
    assert (fx, fy) == (2.0, 0.0)


def test_repulsion_vanishes_continuously_at_rho0():
    fx, fy, rho = law.repulsion(0.0, 0.0, 0.0, 2.5, 0.5, 1.0, 2.0)
    assert rho == 2.0 and fx == 0.0 and fy == 0.0
    fx, fy, _ = law.repulsion(0.0, 0.0, 0.0, 2.5 - 1e-9, 0.5, 1.0, 2.0)
    assert 0.0 < -fy < 1e-9


def test_virtual_obstacle_inactive_when_rho_vo_beyond_rho0():
    # nearest surface 1 m, goal 3.5 m away: rho_vo = 2.25 > 2
    assert law.virtual_force(0.0, 0.0, 3.5, 0.0, 1.0, 0.5, 1.0, 2.0) == (0.0, 0.0)
    # goal 2.9 m away: rho_vo = 1.95, |f| = (1/0.975 - 1/2) / 0.975**2
    fx, fy = law.virtual_force(0.0, 0.0, 2.9, 0.0, 1.0, 0.5, 1.0, 2.0)
    assert fx == pytest.approx((1 / 0.975 - 0.5) / 0.975**2, rel=1e-12) and fy == 0.0


def test_smaller_lambda_pushes_harder():
    f = [law.virtual_force(0.0, 0.0, 1.0, 0.0, 0.5, lam, 1.0, 2.0)[0] for lam in (0.3, 0.5, 0.9)]
    assert f[0] > f[1] > f[2] > 0.0


def test_robot_on_goal_is_finite_and_has_no_virtual_push():
    fx, fy = total_force((2.0, 0.0), (2.0, 0.0), [(2.0, 1.0, 0.5)], 0.5, 1.0)
    # attraction 0, virtual 0 (no direction), repulsion of the disc 0.5 m away: 1 * (2 - 0.5) / 0.25
    assert fx == 0.0 and fy == pytest.approx(-6.0, rel=1e-12)


def test_robot_on_obstacle_centre_is_finite():
    fx, fy = total_force((1.0, 1.0), (3.0, 1.0), [(1.0, 1.0, 0.3)], 0.5, 1.0)
    assert math.isfinite(fx) and math.isfinite(fy)
    # the coincident disc has no direction: only attraction and the virtual obstacle remain
    rho_vo = (2.0 + RHO_FLOOR) / 2
    expected = 2.0 + (1 / (0.5 * rho_vo) - 0.5) / (0.5 * rho_vo) ** 2
    assert fx == pytest.approx(expected, rel=1e-12) and fy == 0.0


def test_distance_floor_bounds_the_force():
    # 1e-12 m from the surface: the distance is clamped at RHO_FLOOR
    fx, fy, rho = law.repulsion(1.0 + 1e-12, 0.0, 0.0, 0.0, 1.0, 1.0, 2.0)
    assert rho == pytest.approx(1e-12, abs=1e-15)
    assert fx == pytest.approx((1 / RHO_FLOOR - 0.5) / RHO_FLOOR**2, rel=1e-9) and fy == 0.0


@given(
    qx=st.floats(-10, 10),
    qy=st.floats(-10, 10),
    ox=st.floats(-10, 10),
    oy=st.floats(-10, 10),
    r=st.floats(0, 2),
    lam=st.floats(1e-3, 1.0),
    eta=st.floats(0, 10),
)
def test_force_is_always_finite(qx, qy, ox, oy, r, lam, eta):
    fx, fy = total_force((qx, qy), (0.0, 0.0), [(ox, oy, r)], lam, eta)
    assert math.isfinite(fx) and math.isfinite(fy)


@given(
    qx=st.floats(-5, 5),
    qy=st.floats(-5, 5),
    ox=st.floats(-5, 5),
    oy=st.floats(-5, 5),
    r=st.floats(0, 1),
    gx=st.floats(-5, 5),
)
def test_mirror_symmetry(qx, qy, ox, oy, r, gx):
    """Reflecting the scene in the x-axis reflects the force, exactly."""
    fx, fy = total_force((qx, qy), (gx, 0.0), [(ox, oy, r)], 0.6, 1.5)
    mx, my = total_force((qx, -qy), (gx, 0.0), [(ox, -oy, r)], 0.6, 1.5)
    assert mx == fx and my == -fy


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(lam=0.0), "total_force(): `lam` must be a finite number > 0; got 0.0"),
        (dict(eta=-1.0), "total_force(): `eta` must be a finite number >= 0; got -1.0"),
        (dict(q=(math.nan, 0.0)), "total_force(): `q[0]` must be a finite number; got nan"),
        (
            dict(goal=(1.0,)),
            "total_force(): `goal` must be a point (x, y) of 2 numbers; got (1.0,)",
        ),
        (
            dict(obstacles=[(0.0, 1.0, -0.5)]),
            "total_force(): `obstacles[0]` radius must be >= 0; got -0.5",
        ),
        (dict(rho0=math.inf), "total_force(): `rho0` must be a finite number; got inf"),
        (dict(lam="0.5"), "total_force(): `lam` must be a real number; got '0.5'"),
    ],
)
def test_bad_arguments_name_themselves(kwargs, message):
    args = {**CASE, **kwargs}
    rho0 = args.pop("rho0", 2.0)
    with pytest.raises(ValueError) as err:
        total_force(**args, rho0=rho0)
    assert str(err.value) == message
