"""Thousands of corrupted variants of a real table: each raises TableError and nothing else.

The real table is the shipped paper-case table (made by studies/paper_table.toml),
whole for a few hundred variants and trimmed (two robots, short Pareto sets) for
the bulk, to keep the run short. Kinds of damage: deleted keys, NaN and
infinities (as numbers and as JSON literals), swapped types, out-of-range
values, shuffled steps, truncated text, wrong hashes, random bit flips, added
fields, a newer major version.
"""

from __future__ import annotations

import copy
import json
import math
import random
from collections import Counter
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from helpers import assert_schema_valid, schema_errors
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from vopf_runtime import TableError, dump_table, load_table, seal_table
from vopf_runtime.codec import content_sha256

DEFAULT = (
    Path(__file__).resolve().parents[1] / "vopf_runtime" / "data" / "paper-table.json"
)  # a real table
FULL_TEXT = DEFAULT.read_bytes()
FULL_DOC: dict[str, Any] = json.loads(FULL_TEXT)


def _trimmed() -> dict[str, Any]:
    doc = copy.deepcopy(FULL_DOC)
    doc["robots"] = doc["robots"][1:3]
    for robot in doc["robots"]:
        for step in robot["steps"]:
            chosen = {k: step[k] for k in ("lambda", "eta", "d", "alphapath")}
            rest = [p for p in step["pareto"] if p != chosen][:2]
            step["pareto"] = [chosen, *rest]
    return seal_table(doc)


SMALL_DOC = _trimmed()
SMALL_TEXT = dump_table(load_table(SMALL_DOC)).encode("utf-8")
SMALL = load_table(SMALL_DOC)


def paths(node: Any, prefix: tuple[Any, ...] = ()) -> Iterator[tuple[Any, ...]]:
    """Every path to a value inside a JSON document (keys and indices)."""
    if isinstance(node, dict):
        for k, v in node.items():
            yield (*prefix, k)
            yield from paths(v, (*prefix, k))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            yield (*prefix, i)
            yield from paths(v, (*prefix, i))


def get(doc: Any, path: tuple[Any, ...]) -> Any:
    for p in path:
        doc = doc[p]
    return doc


def put(doc: Any, path: tuple[Any, ...], value: Any) -> None:
    get(doc, path[:-1])[path[-1]] = value


SMALL_PATHS = list(paths(SMALL_DOC))
FULL_PATHS = list(paths(FULL_DOC))
DICT_KEYS_SMALL = [p for p in SMALL_PATHS if isinstance(p[-1], str)]
NUMBER_PATHS_SMALL = [
    p
    for p in SMALL_PATHS
    if isinstance(get(SMALL_DOC, p), (int, float)) and not isinstance(get(SMALL_DOC, p), bool)
]
OTHER_TYPES: list[Any] = ["x", "", True, False, None, [], {}, [1.0], {"lambda": 0.5}, 0, 0.5, -1]


def _created_span(text: bytes) -> range:
    start = text.index(b'"created": "') + len(b'"created": "')
    return range(start, text.index(b'"', start))


def _must_fail(source: Any) -> str:
    """Load ``source``; it must raise TableError (never another exception). Its message."""
    try:
        load_table(source)
    except TableError as exc:
        text = str(exc)
        assert text and ": expected " in text, text
        return text
    except BaseException as exc:  # pragma: no cover - the failure this test exists for
        pytest.fail(f"{type(exc).__name__} escaped load_table: {exc}")
    pytest.fail("a corrupted table loaded")


# --- mutation kinds: each returns a corrupted source (a mapping or bytes) -------------


def delete_key(rng: random.Random, doc: dict[str, Any]) -> Any:
    out = copy.deepcopy(doc)
    path = rng.choice(DICT_KEYS_SMALL)
    del get(out, path[:-1])[path[-1]]
    return out


def nan_number(rng: random.Random, doc: dict[str, Any]) -> Any:
    out = copy.deepcopy(doc)
    put(out, rng.choice(NUMBER_PATHS_SMALL), rng.choice([math.nan, math.inf, -math.inf]))
    return out


def nan_literal(rng: random.Random, doc: dict[str, Any]) -> Any:
    out = copy.deepcopy(doc)
    path = rng.choice(NUMBER_PATHS_SMALL)
    marker = "__LITERAL__"
    put(out, path, marker)
    literal = rng.choice(["NaN", "Infinity", "-Infinity", "1e400", "-1e999"])
    return json.dumps(out).replace(f'"{marker}"', literal).encode()


def swap_type(rng: random.Random, doc: dict[str, Any]) -> Any:
    out = copy.deepcopy(doc)
    path = rng.choice(SMALL_PATHS)
    old = get(out, path)
    new = rng.choice([v for v in OTHER_TYPES if type(v) is not type(old)])
    if path[-1] == "seed" and new is None:  # a null seed is valid
        new = "7"
    put(out, path, new)
    return out


def out_of_range(rng: random.Random, doc: dict[str, Any]) -> Any:
    out = copy.deepcopy(doc)
    path = rng.choice(NUMBER_PATHS_SMALL)
    key = path[-1]
    bad = {
        "lambda": [0.0, -0.5, 1.0000001, 2.0],
        "eta": [0.0, -1.0],
        "d": [-1e-9, -3.0],
        "alphapath": [-1e-9, -3.0],
        "step_size": [0.0, -0.1],
        "robot_diameter": [0.0, -0.4],
        "safety_margin": [-0.1],
    }.get(key, [-1])
    put(out, path, rng.choice(bad))
    return out


def shuffle_steps(rng: random.Random, doc: dict[str, Any]) -> Any:
    out = copy.deepcopy(doc)
    robot = rng.choice(out["robots"])
    steps = robot["steps"]
    original = list(steps)
    while steps == original:
        rng.shuffle(steps)
    if rng.random() < 0.5:  # with a matching hash or not: still refused
        out["content_sha256"] = content_sha256(out)
    return out


def duplicate_step(rng: random.Random, doc: dict[str, Any]) -> Any:
    out = copy.deepcopy(doc)
    robot = rng.choice(out["robots"])
    i = rng.randrange(len(robot["steps"]))
    robot["steps"].insert(i, copy.deepcopy(robot["steps"][i]))
    return out


def truncate(rng: random.Random, text: bytes) -> Any:
    return text[: rng.randrange(len(text) - 1)]


def wrong_hash(rng: random.Random, doc: dict[str, Any]) -> Any:
    out = copy.deepcopy(doc)
    h = list(out["content_sha256"])
    i = rng.randrange(64)
    h[i] = rng.choice([c for c in "0123456789abcdef" if c != h[i]])
    out["content_sha256"] = "".join(h)
    return out


def add_field(rng: random.Random, doc: dict[str, Any]) -> Any:
    out = copy.deepcopy(doc)
    holders = [()] + [p for p in SMALL_PATHS if isinstance(get(out, p), dict)]
    holder = get(out, rng.choice(holders))
    holder[rng.choice(["extra", "Lambda", "notes", "eta "])] = 1.0
    return out


def major_version(rng: random.Random, doc: dict[str, Any]) -> Any:
    return {**doc, "schema_version": rng.choice(["0.9.0", "2.0.0", "10.1.2", "1", "v1.0.0"])}


MAPPING_KINDS = [
    delete_key,
    nan_number,
    nan_literal,
    swap_type,
    out_of_range,
    shuffle_steps,
    duplicate_step,
    wrong_hash,
    add_field,
    major_version,
]


def flip_bit(rng: random.Random, text: bytes) -> bytes:
    created = _created_span(text)
    while True:
        i = rng.randrange(len(text))
        if i not in created:
            break
    data = bytearray(text)
    data[i] ^= 1 << rng.randrange(8)
    return bytes(data)


def test_thousands_of_corrupted_variants_raise_table_error() -> None:
    rng = random.Random(20261213)
    kinds: Counter[str] = Counter()
    for _ in range(120):  # every mapping kind
        for kind in MAPPING_KINDS:
            _must_fail(kind(rng, SMALL_DOC))
            kinds[kind.__name__] += 1
    for _ in range(200):
        _must_fail(truncate(rng, SMALL_TEXT))
        kinds["truncate"] += 1
    unchanged = 0
    for _ in range(400):
        flipped = flip_bit(rng, SMALL_TEXT)
        try:
            table = load_table(flipped)
        except TableError:
            kinds["flip_bit"] += 1
            continue
        # A flip that keeps the meaning (1e-05 -> 1E-05) must load the same table.
        assert table == SMALL
        unchanged += 1
    assert unchanged <= 8
    total = sum(kinds.values())
    assert total >= 1500, kinds


def test_corrupted_full_default_table() -> None:
    """A few hundred variants of the whole shipped table, text and mapping."""
    rng = random.Random(7)
    n = 0
    for _ in range(60):
        _must_fail(FULL_TEXT[: rng.randrange(len(FULL_TEXT) - 1)])
        out = copy.deepcopy(FULL_DOC)
        path = rng.choice([p for p in FULL_PATHS if isinstance(p[-1], str)])
        del get(out, path[:-1])[path[-1]]
        _must_fail(out)
        out = copy.deepcopy(FULL_DOC)
        path = rng.choice(FULL_PATHS)
        put(out, path, rng.choice([math.nan, "nan", None, [], True]))
        _must_fail(out)
        data = bytearray(FULL_TEXT)
        span = _created_span(FULL_TEXT)
        i = rng.choice([j for j in range(0, len(data), 97) if j not in span])
        data[i] = rng.choice(b'{}[],:"x\x00\xff')
        if bytes(data) != FULL_TEXT:
            try:
                assert load_table(bytes(data)) is not None  # the rare harmless edit
            except TableError:
                pass
        n += 4
    assert n >= 240


def test_messages_of_typical_damage() -> None:
    rng = random.Random(1)
    msg = _must_fail(truncate(rng, SMALL_TEXT))
    assert msg.startswith("<bytes>: table: expected valid JSON; found ")
    out = shuffle_steps(rng, SMALL_DOC)
    assert "step sizes strictly increasing" in _must_fail(out)
    assert "content_sha256: expected" in _must_fail(wrong_hash(rng, SMALL_DOC))


# --- the same, driven by hypothesis ----------------------------------------------------


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from(MAPPING_KINDS),
    st.randoms(use_true_random=False),
)
def test_hypothesis_mapping_corruptions(kind: Any, rng: random.Random) -> None:
    _must_fail(kind(rng, SMALL_DOC))


@settings(max_examples=300, deadline=None)
@given(st.integers(0, len(SMALL_TEXT) - 2))
def test_hypothesis_truncations(n: int) -> None:
    _must_fail(SMALL_TEXT[:n])


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_garbage_bytes_raise_table_error(data: bytes) -> None:
    _must_fail(data)


@settings(max_examples=200, deadline=None)
@given(
    st.recursive(
        st.none() | st.booleans() | st.floats() | st.integers() | st.text(max_size=5),
        lambda kids: (
            st.lists(kids, max_size=4) | st.dictionaries(st.text(max_size=8), kids, max_size=4)
        ),
        max_leaves=20,
    )
)
def test_garbage_documents_raise_table_error(doc: Any) -> None:
    if isinstance(doc, (str, bytes)):  # a str would be a path; give it as a document instead
        doc = [doc]
    _must_fail(doc if isinstance(doc, dict) else json.dumps(doc, allow_nan=True).encode())


def test_the_schema_refuses_the_variants_it_can_see() -> None:
    """Deleted keys, out-of-range values, added fields and other majors: the schema agrees."""
    rng = random.Random(99)
    for kind in (delete_key, out_of_range, add_field, major_version):
        for _ in range(40):
            doc = kind(rng, SMALL_DOC)
            assert schema_errors(doc), (kind.__name__, doc)
            _must_fail(doc)
    assert_schema_valid(SMALL_DOC)
    assert_schema_valid(FULL_DOC)
