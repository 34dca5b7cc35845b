"""The parameter table: round trips, messages, lookup, the shipped files."""

from __future__ import annotations

import copy
import itertools
import json
import math
from pathlib import Path
from typing import Any

import pytest
from helpers import assert_schema_valid, schema_errors
from hypothesis import given, settings
from hypothesis import strategies as st
from strategies import table_documents

from vopf_runtime import (
    SCHEMA_VERSION,
    ParameterTable,
    TableError,
    default_table,
    dump_table,
    load_table,
    parse_table,
    seal_table,
)
from vopf_runtime.codec import content_sha256
from vopf_runtime.table import DIAMETER_RTOL
from vopf_study.deploy.export import write_table

DEFAULT = (
    Path(__file__).resolve().parents[1] / "vopf_runtime" / "data" / "paper-table.json"
)  # a real table


def small_doc(**robot_overrides: Any) -> dict[str, Any]:
    """A sealed two-robot table with three step levels each."""

    def level(step: float, lam: float, eta: float) -> dict[str, Any]:
        p = {"lambda": lam, "eta": eta, "d": 0.5, "alphapath": 0.25}
        return {"step_size": step, **p, "pareto": [p, {**p, "d": 0.25, "alphapath": 1.0}]}

    robots = [
        {
            "robot_diameter": 0.4,
            "safety_margin": 0.2,
            "steps": [level(0.1, 0.5, 1.0), level(0.2, 0.7, 3.0), level(0.4, 0.6, 2.0)],
        },
        {
            "robot_diameter": 0.6,
            "safety_margin": 0.3,
            "steps": [level(0.1, 0.8, 5.0), level(0.3, 0.9, 6.0)],
        },
    ]
    robots[0].update(robot_overrides)
    return seal_table(
        {
            "schema_version": SCHEMA_VERSION,
            "generator": {
                "package": "vopf",
                "version": "0.1.0",
                "config_sha256": "ab" * 32,
                "seed": 7,
                "description": "hand-made test table",
            },
            "created": "2026-12-13T12:00:00Z",
            "policy": "manual",
            "robots": robots,
        }
    )


# --- round trips -----------------------------------------------------------------


@settings(max_examples=150, deadline=None)
@given(table_documents())
def test_round_trip_of_generated_tables(doc: dict[str, Any]) -> None:
    t = load_table(doc)
    text = dump_table(t)
    assert load_table(text.encode("utf-8")) == t
    assert parse_table(text) == t
    assert load_table(t.to_json()) == t
    assert dump_table(parse_table(text)) == text  # deterministic text
    assert_schema_valid(text)


def test_round_trip_through_a_file(tmp_path: Path) -> None:
    t = load_table(small_doc())
    path = write_table(tmp_path / "t.json", t.to_json())
    assert_schema_valid(path)
    assert load_table(path) == t
    assert load_table(str(path)) == t
    assert path.read_text("utf-8") == dump_table(t)
    assert [p.name for p in tmp_path.iterdir()] == ["t.json"]  # no temporary left


def test_hash_ignores_created_and_covers_the_rest() -> None:
    doc = small_doc()
    later = {**doc, "created": "2030-01-01T00:00:00+02:00"}
    assert load_table(later).content_sha256 == doc["content_sha256"]
    assert load_table(later) != load_table(doc)  # created is kept and compared
    renamed = copy.deepcopy(doc)
    renamed["generator"]["description"] = "edited"
    with pytest.raises(TableError, match=r"^<mapping>: content_sha256: expected [0-9a-f]{64}"):
        load_table(renamed)


def test_integers_and_floats_hash_alike() -> None:
    doc = small_doc()
    as_int = copy.deepcopy(doc)
    as_int["robots"][1]["steps"][0]["eta"] = 5  # 5 and 5.0: one content
    for p in as_int["robots"][1]["steps"][0]["pareto"]:
        p["eta"] = 5
    assert load_table(as_int) == load_table(doc)
    assert content_sha256(load_table(as_int).to_json()) == doc["content_sha256"]


def test_text_is_strict_json_without_nan(tmp_path: Path) -> None:
    text = dump_table(load_table(small_doc()))
    json.loads(text, parse_constant=lambda name: pytest.fail(f"{name} in table text"))
    assert "NaN" not in text and "Infinity" not in text


# --- the shipped files -------------------------------------------------------------


def test_default_table_loads_and_validates() -> None:
    t = default_table()
    assert isinstance(t, ParameterTable)
    assert_schema_valid(DEFAULT)
    assert t.diameters == (0.3, 0.4, 0.5, 0.6, 0.7, 0.8)
    for r in t.robots:
        radius = r.robot_diameter / 2
        assert r.safety_margin == pytest.approx(radius)
        assert [s.step_size for s in r.steps] == pytest.approx(
            [radius * k / 10 for k in range(1, 11)]
        )
    assert t.generator.description  # says how it was made
    assert default_table() is t  # loaded once


def test_schema_refuses_what_the_loader_refuses_where_it_can() -> None:
    doc = small_doc()
    bad = copy.deepcopy(doc)
    bad["robots"][0]["steps"][0]["lambda"] = 1.5
    assert any("1.5" in m for m in schema_errors(bad))
    bad = copy.deepcopy(doc)
    bad["robots"][0]["colour"] = "red"
    assert any("colour" in m for m in schema_errors(bad))
    bad = {**doc, "schema_version": "2.0.0"}
    assert schema_errors(bad)


# --- error messages ------------------------------------------------------------------


def default_doc() -> dict[str, Any]:
    return json.loads(DEFAULT.read_text("utf-8"))


def edited(doc: dict[str, Any], path: str, value: Any) -> dict[str, Any]:
    """A deep copy of ``doc`` with the field at ``path`` (a.b[2].c) set, or deleted if DELETE."""
    out = copy.deepcopy(doc)
    parts: list[Any] = []
    for token in path.replace("]", "").replace("[", ".").split("."):
        parts.append(int(token) if token.isdigit() else token)
    node = out
    for p in parts[:-1]:
        node = node[p]
    if value is DELETE:
        del node[parts[-1]]
    else:
        node[parts[-1]] = value
    return out


DELETE = object()

MESSAGES = [
    (
        "robots[2].steps[3].lambda",
        1.5,
        "<mapping>: robots[2].steps[3].lambda: expected a number in (0, 1]; found 1.5 (a number)",
    ),
    (
        "robots[2].steps[3].lambda",
        0.0,
        "<mapping>: robots[2].steps[3].lambda: expected a number in (0, 1]; found 0.0 (a number)",
    ),
    (
        "robots[0].steps[1].eta",
        -1.0,
        "<mapping>: robots[0].steps[1].eta: expected a number > 0; found -1.0 (a number)",
    ),
    (
        "robots[0].steps[1].eta",
        True,
        "<mapping>: robots[0].steps[1].eta: expected a number; found true (a boolean)",
    ),
    (
        "robots[1].steps[0].pareto[2].d",
        "0.3",
        "<mapping>: robots[1].steps[0].pareto[2].d: expected a number; found '0.3' (a string)",
    ),
    (
        "robots[1].steps[4].step_size",
        math.nan,
        "<mapping>: robots[1].steps[4].step_size: expected a finite number; found nan (a number)",
    ),
    (
        "robots[1].steps[4].step_size",
        0.01,
        "<mapping>: robots[1].steps[4].step_size: expected step sizes strictly increasing: "
        "a step size > 0.08 (that of steps[3]); found 0.01 (a number)",
    ),
    (
        "robots[3].robot_diameter",
        0.5,
        "<mapping>: robots[3].robot_diameter: expected robot diameters strictly increasing: "
        "a diameter > 0.5 (that of robots[2]); found 0.5 (a number)",
    ),
    (
        "robots[0].steps",
        [],
        "<mapping>: robots[0].steps: expected a non-empty array; found an empty array",
    ),
    (
        "robots[0].safety_margin",
        DELETE,
        "<mapping>: robots[0].safety_margin: expected the field to be present; found it absent",
    ),
    (
        "robots[0].colour",
        "red",
        "<mapping>: robots[0].colour: expected only the fields robot_diameter, safety_margin, "
        "steps, escape, margin, keep, noise, kinematics, memory in robots[0]; found an unknown field",
    ),
    (
        "schema_version",
        "2.0.0",
        "<mapping>: schema_version: expected major version 1 (1.x.y), the one this reader "
        "supports; found '2.0.0' (major 2)",
    ),
    (
        "schema_version",
        "1.0",
        "<mapping>: schema_version: expected a semantic version MAJOR.MINOR.PATCH; "
        "found '1.0' (a string)",
    ),
    (
        "policy",
        "best",
        "<mapping>: policy: expected one of min-F, knee, safest, manual; found 'best' (a string)",
    ),
    (
        "created",
        "yesterday",
        "<mapping>: created: expected an ISO 8601 date-time with a time zone; "
        "found 'yesterday' (a string)",
    ),
    (
        "created",
        "2026-W50-1T12:00:00+00:00",
        "<mapping>: created: expected an ISO 8601 date-time with a time zone; "
        "found '2026-W50-1T12:00:00+00:00' (a string)",
    ),
    (
        "created",
        "2026-12-13T12:00:00",
        "<mapping>: created: expected an ISO 8601 date-time with a time zone; "
        "found '2026-12-13T12:00:00' (a string)",
    ),
    (
        "generator.seed",
        -3,
        "<mapping>: generator.seed: expected an integer >= 0 or null; found -3 (a number)",
    ),
    (
        "content_sha256",
        "abc",
        "<mapping>: content_sha256: expected 64 lowercase hexadecimal digits; "
        "found 'abc' (a string)",
    ),
]


@pytest.mark.parametrize(("path", "value", "message"), MESSAGES, ids=[m[0] for m in MESSAGES])
def test_messages_name_field_expectation_and_finding(path: str, value: Any, message: str) -> None:
    with pytest.raises(TableError) as info:
        load_table(edited(default_doc(), path, value))
    assert str(info.value) == message
    assert info.value.field == path
    assert isinstance(info.value, ValueError)


def test_a_newer_minor_version_names_the_unknown_field() -> None:
    doc = edited(default_doc(), "robots[0].wheelbase", 0.3)
    doc["schema_version"] = "1.4.0"  # newer than this reader
    with pytest.raises(
        TableError, match=r"robots\[0\]\.wheelbase: .*knows schema 1\.3; the table's is newer"
    ):
        load_table(doc)


def test_chosen_point_must_be_in_its_pareto_set() -> None:
    doc = edited(
        default_doc(),
        "robots[0].steps[0].pareto",
        [{"lambda": 0.1, "eta": 1.0, "d": 0.0, "alphapath": 0.0}],
    )
    with pytest.raises(
        TableError, match=r"^<mapping>: robots\[0\]\.steps\[0\]: expected the chosen"
    ):
        load_table(doc)


TEXT_MESSAGES = [
    (b"", "<bytes>: table: expected valid JSON; found Expecting value at line 1 column 1"),
    (b'{"a": NaN}', "<bytes>: table: expected finite numbers only; found NaN (not a JSON number)"),
    (
        b'{"a": -Infinity}',
        "<bytes>: table: expected finite numbers only; found -Infinity (not a JSON number)",
    ),
    (
        b'{"a": 1e999}',
        "<bytes>: table: expected finite numbers only; found 1e999 (beyond the range of a float)",
    ),
    (b'{"a": 1, "a": 2}', "<bytes>: table: expected each field once per object; found 'a' twice"),
    (
        b"\xff\xfe",
        "<bytes>: table: expected UTF-8 JSON text; found a byte that is not UTF-8 at offset 0",
    ),
    (b"[1, 2]", "<bytes>: table: expected a JSON object; found an array of 2 item(s)"),
    (
        b"[" * 100000,
        "<bytes>: table: expected valid JSON of reasonable depth; "
        "found arrays or objects nested too deep",
    ),
    (b"{}", "<bytes>: schema_version: expected the field to be present; found it absent"),
]


@pytest.mark.parametrize(
    ("data", "message"), TEXT_MESSAGES, ids=[m[1][9:40] for m in TEXT_MESSAGES]
)
def test_messages_for_bad_text(data: bytes, message: str) -> None:
    with pytest.raises(TableError) as info:
        load_table(data)
    assert str(info.value) == message


def test_messages_for_bad_sources(tmp_path: Path) -> None:
    missing = tmp_path / "nope.json"
    with pytest.raises(
        TableError,
        match=r"nope\.json: expected a readable table file; found it unreadable: No such file",
    ):
        load_table(missing)
    with pytest.raises(TableError, match=r"expected a readable table file; found it unreadable"):
        load_table(tmp_path)  # a directory
    with pytest.raises(
        TableError,
        match=r"^load_table\(\): expected a file path, JSON bytes or a mapping; "
        r"found 42 \(a number\)$",
    ):
        load_table(42)  # type: ignore[arg-type]
    with pytest.raises(TableError, match=r"^load_table\(\): .*found null$"):
        load_table(None)  # type: ignore[arg-type]
    with pytest.raises(TableError, match=r"^<text>: table: expected valid JSON"):
        parse_table('{"schema_version": ')


def test_hostile_mapping_still_raises_table_error() -> None:
    class Hostile(dict):  # type: ignore[type-arg]
        def __getitem__(self, key: Any) -> Any:
            raise RuntimeError("boom")

    doc = Hostile(default_doc())
    with pytest.raises(TableError, match="RuntimeError: boom"):
        load_table(doc)


# --- lookup ----------------------------------------------------------------------------


def test_lookup_interpolates_between_levels_and_hits_them_exactly() -> None:
    t = load_table(small_doc())
    p = t.lookup(0.15, 0.4)
    assert (p.lam, p.eta) == pytest.approx((0.6, 2.0))
    assert p.step_size == 0.15 and p.robot_diameter == 0.4 and p.extrapolated is False
    for level in t.robots[0].steps:
        q = t.lookup(level.step_size, 0.4)
        assert (q.lam, q.eta, q.extrapolated) == (level.lam, level.eta, False)
    q = t.lookup(0.3, 0.4)  # halfway 0.2 -> 0.4: lam 0.7 -> 0.6, eta 3 -> 2
    assert (q.lam, q.eta) == pytest.approx((0.65, 2.5))


def test_lookup_clamps_outside_with_extrapolated() -> None:
    t = load_table(small_doc())
    lo = t.lookup(0.01, 0.4)
    hi = t.lookup(7.0, 0.4)
    assert (lo.lam, lo.eta, lo.extrapolated) == (0.5, 1.0, True)
    assert (hi.lam, hi.eta, hi.extrapolated) == (0.6, 2.0, True)
    assert t.lookup(0.4, 0.4).extrapolated is False  # the last level itself


def test_diameter_takes_the_nearest_entry_no_smaller() -> None:
    t = load_table(small_doc())
    assert t.lookup(0.1, 0.1).robot_diameter == 0.4
    assert t.lookup(0.1, 0.4).robot_diameter == 0.4
    assert t.lookup(0.1, 0.4000001).robot_diameter == 0.6
    assert t.lookup(0.1, 0.4 * (1 + DIAMETER_RTOL / 2)).robot_diameter == 0.4  # 0.1 * 4 and such
    assert t.lookup(0.1, 0.6).robot_diameter == 0.6
    with pytest.raises(TableError) as info:
        t.lookup(0.1, 0.61)
    assert str(info.value) == (
        "lookup(): no robot entry with a diameter >= 0.61 m: the largest in the table is 0.6 m "
        "(diameters [0.4, 0.6] m)"
    )
    with pytest.raises(TableError) as info:
        t.lookup(0.1)
    assert str(info.value) == (
        "lookup(): `robot_diameter` is required: the table holds 2 robots (diameters [0.4, 0.6] m)"
    )


def test_diameter_none_with_one_robot() -> None:
    doc = small_doc()
    doc["robots"] = doc["robots"][:1]
    t = load_table(seal_table(doc))
    assert t.lookup(0.2) == t.lookup(0.2, 0.4)


@pytest.mark.parametrize("step", [0.0, -0.1, math.nan, math.inf, -math.inf, "0.1", None, True])
def test_bad_step_sizes_raise_value_error(step: Any) -> None:
    t = load_table(small_doc())
    with pytest.raises(
        ValueError, match=r"^lookup\(\): `step_size` must be a finite number > 0 \[m\]; got "
    ):
        t.lookup(step, 0.4)


@pytest.mark.parametrize("dia", [0.0, -0.4, math.nan, math.inf, "0.4", True])
def test_bad_diameters_raise_value_error(dia: Any) -> None:
    t = load_table(small_doc())
    with pytest.raises(ValueError, match=r"^lookup\(\): `robot_diameter` must be a"):
        t.lookup(0.1, dia)


@settings(max_examples=80, deadline=None)
@given(table_documents(), st.data())
def test_lookup_continuous_monotone_and_clamped(doc: dict[str, Any], data: st.DataObject) -> None:
    t = load_table(doc)
    robot = t.robots[data.draw(st.integers(0, len(t.robots) - 1))]
    dia = robot.robot_diameter
    steps = robot.steps
    for level in steps:  # exactly at the levels
        p = t.lookup(level.step_size, dia)
        assert (p.lam, p.eta, p.extrapolated) == (level.lam, level.eta, False)
    first, last = steps[0], steps[-1]
    below = data.draw(st.floats(min_value=1e-300, max_value=first.step_size, exclude_max=True))
    above = data.draw(st.floats(min_value=last.step_size, exclude_min=True, allow_infinity=False))
    assert t.lookup(below, dia)[:2] == (first.lam, first.eta) and t.lookup(below, dia).extrapolated
    assert t.lookup(above, dia)[:2] == (last.lam, last.eta) and t.lookup(above, dia).extrapolated
    for a, b in itertools.pairwise(steps):
        xs = sorted(
            data.draw(st.lists(st.floats(a.step_size, b.step_size), min_size=2, max_size=6))
        )
        ps = [t.lookup(x, dia) for x in xs]
        for key, lo, hi in (("lam", a.lam, b.lam), ("eta", a.eta, b.eta)):
            vals = [getattr(p, key) for p in ps]
            tol = 1e-12 * max(abs(lo), abs(hi))
            assert all(min(lo, hi) - tol <= v <= max(lo, hi) + tol for v in vals)
            pairs = list(itertools.pairwise(vals))
            if hi >= lo:
                assert all(v <= w for v, w in pairs)
            else:
                assert all(v >= w for v, w in pairs)
            # continuity: the value near a level is near the level's value
            eps = (b.step_size - a.step_size) * 1e-9
            near = getattr(t.lookup(b.step_size - eps, dia), key)
            assert near == pytest.approx(hi, rel=1e-6, abs=1e-6 * abs(hi - lo) + tol)
