"""Robust numerics: adversarial states give finite results or a documented ValueError.

The checks of benchmarks/fuzz_numerics.py (force law, ``Controller.step``,
``simulate`` with its objectives, ``evaluate_batch``) over a seeded sample of its
states, and a hypothesis search over states built around obstacles: on a centre,
at 1e-12 m from a surface, on the goal, hundreds of coincident discs, huge and
tiny scales. The 100,000-state run is in docs/reliability.md.
"""

from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vopf_runtime import _checks, total_force

REPO = Path(__file__).resolve().parents[1]
_spec = importlib.util.spec_from_file_location(
    "fuzz_numerics", REPO / "benchmarks" / "fuzz_numerics.py"
)
assert _spec is not None and _spec.loader is not None
fuzz_numerics = importlib.util.module_from_spec(_spec)
sys.modules["fuzz_numerics"] = fuzz_numerics  # dataclasses look their module up
_spec.loader.exec_module(fuzz_numerics)

CHECKER = fuzz_numerics.Checker()


def test_seeded_sample_of_every_kind() -> None:
    report = fuzz_numerics.fuzz(3600, seed=11, batch=400)
    assert report.failures == [], "\n".join(report.failures[:5])
    assert report.non_finite == 0
    assert set(report.states) == set(fuzz_numerics.KINDS)
    assert report.value_errors  # the bad inputs were refused, by name


@pytest.mark.parametrize(
    "value",
    [{"": 0.0, "0": 0.0}, {0.5, 1.5}, "ab", b"xy", {"x": 1.0, "y": 2.0}, [1.0], object()],
    ids=["mapping", "set", "str", "bytes", "xy-mapping", "one", "object"],
)
def test_point_refuses_odd_containers_with_a_value_error(value: object) -> None:
    with pytest.raises(ValueError, match=r"^f\(\): `q` must be a point \(x, y\)"):
        _checks.point("f()", "q", value)
    with pytest.raises(ValueError, match=r"^total_force\(\): `q` must be a point"):
        total_force(value, (1.0, 0.0), [], 0.5, 1.0)  # type: ignore[arg-type]


def test_discs_refuse_a_mapping_row() -> None:
    with pytest.raises(ValueError, match=r"`obstacles\[0\]` must be a disc \(x, y, radius\)"):
        total_force((0.0, 0.0), (1.0, 0.0), [{"x": 0.0, "y": 1.0, "r": 0.1}], 0.5, 1.0)


def test_coordinates_beyond_1e150_are_refused_not_overflowed() -> None:
    with pytest.raises(ValueError, match=r"`goal\[0\]` must be a coordinate within \+-1e\+150 m"):
        total_force((0.0, 0.0), (1e200, 0.0), [], 0.5, 1.0)
    fx, fy = total_force((1e150, -1e150), (-1e150, 1e150), [(1e150, 1e150, 1e149)], 0.5, 1.0)
    assert math.isfinite(fx) and math.isfinite(fy)


@st.composite
def adversarial(draw: st.DrawFn) -> object:
    scale = 10.0 ** draw(st.floats(-250, 140))
    n = draw(st.integers(1, 300))
    centre = np.array(draw(st.tuples(st.floats(-5, 5), st.floats(-5, 5))))
    r = draw(st.sampled_from([0.0, 0.05, 0.3, 1.0]))
    spread = draw(st.sampled_from([0.0, 0.0, 1e-9, 0.5]))
    rng = np.random.default_rng(draw(st.integers(0, 2**32 - 1)))
    obs = np.column_stack(
        [centre[0] + spread * rng.standard_normal(n), centre[1] + spread * rng.standard_normal(n),
         np.full(n, r)]
    )  # fmt: skip
    a = draw(st.floats(0, 2 * math.pi))
    gap = draw(st.sampled_from([0.0, 1e-12, -1e-12, 1e-9, 0.2]))
    radius = draw(st.sampled_from([0.0, 0.1, 0.2]))
    where = draw(st.sampled_from(["centre", "surface", "robot-surface", "away"]))
    off = {"centre": 0.0, "surface": r + gap, "robot-surface": r + radius + gap, "away": 3.0}
    q = centre + off[where] * np.array([math.cos(a), math.sin(a)])
    goal = q.copy() if draw(st.booleans()) and where == "away" else centre + np.array([4.0, 0.5])
    return fuzz_numerics.State(
        f"hypothesis-{where}",
        tuple(float(v) * scale for v in q),
        tuple(float(v) * scale for v in goal),
        obs * scale,
        draw(st.floats(1e-6, 1.0)),
        draw(st.floats(0.0, 10.0)),
        draw(st.sampled_from([1e-3, 0.05, 0.3, 2.0])) * scale,
        radius * scale,
    )


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(state=adversarial())
def test_hypothesis_adversarial_states(state: object) -> None:
    report = fuzz_numerics.Report()
    CHECKER.run(state, report)
    CHECKER.batch([state], report)
    assert report.failures == [], report.failures[0]
