"""Hypothesis strategies shared by the tests: parameter-table documents and scenes."""

from __future__ import annotations

from datetime import UTC, datetime
from typing import Any

from hypothesis import strategies as st

from vopf_runtime import seal_table

lams = st.floats(min_value=1e-6, max_value=1.0, allow_nan=False, allow_infinity=False)
etas = st.floats(min_value=1e-6, max_value=1e6, allow_nan=False, allow_infinity=False)
objectives = st.floats(min_value=0.0, max_value=1e9, allow_nan=False, allow_infinity=False)
texts = st.text(max_size=30)  # any unicode, the canonical JSON must hold it


@st.composite
def points(draw: st.DrawFn) -> dict[str, float]:
    return {
        "lambda": draw(lams),
        "eta": draw(etas),
        "d": draw(objectives),
        "alphapath": draw(objectives),
    }


def increasing(
    lo: float, hi: float, *, min_size: int, max_size: int
) -> st.SearchStrategy[list[float]]:
    """Sorted lists of distinct floats in [lo, hi]."""
    return st.lists(
        st.floats(min_value=lo, max_value=hi, allow_nan=False, allow_infinity=False),
        min_size=min_size,
        max_size=max_size,
        unique=True,
    ).map(sorted)


@st.composite
def step_levels(draw: st.DrawFn, step_size: float) -> dict[str, Any]:
    pareto = draw(st.lists(points(), min_size=1, max_size=4))
    chosen = pareto[draw(st.integers(0, len(pareto) - 1))]
    return {"step_size": step_size, **chosen, "pareto": pareto}


@st.composite
def robots(draw: st.DrawFn, diameter: float) -> dict[str, Any]:
    steps = draw(increasing(1e-4, 10.0, min_size=1, max_size=6))
    out: dict[str, Any] = {
        "robot_diameter": diameter,
        "safety_margin": draw(st.floats(0.0, 5.0)),
        "steps": [draw(step_levels(s)) for s in steps],
    }
    if draw(st.booleans()) and draw(st.booleans()):
        out["escape"] = {
            "kind": draw(st.text(min_size=1, max_size=10)),
            **draw(
                st.dictionaries(
                    st.text(min_size=1, max_size=8).filter(lambda k: k != "kind"),
                    st.one_of(
                        st.none(),
                        st.booleans(),
                        st.text(max_size=8),
                        st.floats(allow_nan=False, allow_infinity=False),
                    ),
                    max_size=3,
                )
            ),
        }
    return out


created_times = st.datetimes(
    min_value=datetime(2000, 1, 1), max_value=datetime(2100, 1, 1), timezones=st.just(UTC)
).map(lambda t: t.isoformat())


@st.composite
def table_documents(draw: st.DrawFn) -> dict[str, Any]:
    """Valid, sealed table documents (plain dicts), ready for ``load_table``."""
    diameters = draw(increasing(1e-3, 5.0, min_size=1, max_size=4))
    doc = {
        "schema_version": draw(st.sampled_from(["1.0.0", "1.0.3"])),
        "generator": {
            "package": draw(st.text(min_size=1, max_size=10)),
            "version": draw(st.text(min_size=1, max_size=10)),
            "config_sha256": draw(st.text("0123456789abcdef", min_size=64, max_size=64)),
            "seed": draw(st.one_of(st.none(), st.integers(0, 2**63))),
            "description": draw(texts),
        },
        "created": draw(created_times),
        "policy": draw(st.sampled_from(["min-F", "knee", "safest", "manual"])),
        "robots": [draw(robots(d)) for d in diameters],
    }
    return seal_table(doc)


# --- scenes for the controller -------------------------------------------------------

coords = st.floats(-4.0, 4.0, allow_nan=False)


@st.composite
def scenes(draw: st.DrawFn) -> tuple[Any, ...]:
    """(start, goal, discs, robot radius, step size): a random scene in a 8 m square."""
    start = (draw(coords), draw(coords))
    goal = (draw(coords), draw(coords))
    obstacles = draw(
        st.lists(st.tuples(coords, coords, st.floats(0.0, 0.6)), min_size=0, max_size=8)
    )
    radius = draw(st.sampled_from([0.15, 0.2, 0.25, 0.3, 0.35, 0.4]))
    factor = draw(st.floats(0.1, 1.0))
    return start, goal, obstacles, radius, round(factor * radius, 6)
