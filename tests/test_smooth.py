"""Smoothing the exported choices in the step size, and the table's ``undetermined`` field."""

from __future__ import annotations

import copy
import itertools
import json
import math
import random
from pathlib import Path
from typing import Any

import pytest
from helpers import assert_schema_valid

import vopf_runtime
from vopf_runtime import TableError, dump_table, load_table, seal_table
from vopf_study.deploy.export import (
    SMOOTH_DEFAULT,
    choose,
    export_table,
    non_dominated,
    smooth_levels,
    within_tolerance,
)
from vopf_study.studies.config import load_study

GEN = {"config_sha256": "0" * 64, "seed": 3, "description": "test"}
WHEN = "2026-12-13T00:00:00Z"


def pt(d: float, a: float, lam: float, eta: float = 1.0) -> dict[str, float]:
    return {"lambda": lam, "eta": eta, "d": d, "alphapath": a}


def robot(*levels: list[dict[str, float]], diameter: float = 0.4) -> dict[str, Any]:
    steps = [{"step_size": 0.02 * (j + 1), "pareto": p} for j, p in enumerate(levels)]
    return {"robot_diameter": diameter, "safety_margin": diameter / 2, "steps": steps}


def lams(doc: dict[str, Any], r: int = 0) -> list[float]:
    return [s["lambda"] for s in doc["robots"][r]["steps"]]


def sets_of(doc: dict[str, Any]) -> list[dict[str, Any]]:
    """The Pareto sets a table was exported from, as its `pareto` lists keep them."""
    return [
        {
            "robot_diameter": r["robot_diameter"],
            "safety_margin": r["safety_margin"],
            "escape": r.get("escape"),
            "steps": [{"step_size": s["step_size"], "pareto": s["pareto"]} for s in r["steps"]],
        }
        for r in doc["robots"]
    ]


# The default table as it was shipped before it was retrained for the margin-and-noise
# issue (schema 1.2, not smoothed): a fixed table to smooth (tests/data/).
BEFORE = Path(__file__).parent / "data" / "default-table-before-issue-12.json"
SHIPPED = json.loads(dump_table(load_table(BEFORE.read_bytes())))

# Two flat levels between two single-point ones: the policy's choice (least F) jumps
# to lam 0.9, a point 3-4 % worse in F sits next to its neighbours' lam 0.2.
FLAT = robot(
    [pt(1.0, 1.0, 0.2)],
    [pt(0.95, 1.0, 0.9), pt(1.0, 1.02, 0.22)],  # F 1.95 vs 2.02 (+3.6 %)
    [pt(1.0, 0.95, 0.85, 2.0), pt(1.02, 1.0, 0.21)],  # F 1.95 vs 2.02
    [pt(1.0, 1.0, 0.2)],
)


# --- tolerance 0 is today's choice -------------------------------------------------


def test_tolerance_zero_reexports_the_shipped_table_bit_for_bit() -> None:
    doc = export_table(
        sets_of(SHIPPED), SHIPPED["policy"], SHIPPED["generator"], created=SHIPPED["created"],
        smooth=0,
    )  # fmt: skip
    assert doc == SHIPPED
    assert doc["content_sha256"] == load_table(BEFORE.read_bytes()).content_sha256
    assert dump_table(load_table(doc)) == BEFORE.read_text(encoding="utf-8")


@pytest.mark.parametrize("policy", ["min-F", "knee", "safest"])
def test_tolerance_zero_is_the_policys_choice_at_every_level(policy: str) -> None:
    doc = export_table(sets_of(SHIPPED), policy, GEN, created=WHEN, smooth=0.0)
    assert "smoothing" not in doc and doc["schema_version"] == "1.2.0"
    for r_in, r_out in zip(sets_of(SHIPPED), doc["robots"], strict=True):
        for level, out in zip(r_in["steps"], r_out["steps"], strict=True):
            front = non_dominated(level["pareto"])
            want = front[choose(front, policy)]
            assert {k: out[k] for k in want} == want
            assert out["pareto"] == front and "undetermined" not in out


# --- the smoothing -----------------------------------------------------------------


def test_flat_levels_take_the_point_closest_to_their_neighbours() -> None:
    assert lams(export_table([FLAT], "min-F", GEN, created=WHEN, smooth=0)) == [0.2, 0.9, 0.85, 0.2]
    doc = export_table([FLAT], "min-F", GEN, created=WHEN, smooth=0.05)
    assert lams(doc) == [0.2, 0.22, 0.21, 0.2]
    assert [s["eta"] for s in doc["robots"][0]["steps"]] == [1.0, 1.0, 1.0, 1.0]
    assert doc["schema_version"] == "1.2.0"
    assert doc["smoothing"] == {"tolerance": 0.05, "undetermined_span": 0.25}
    # lam spans 0.68 of 0.7 and ln(eta) all of its range at level 2: both left open
    assert [s.get("undetermined") for s in doc["robots"][0]["steps"]] == [
        None, ["lambda"], ["lambda", "eta"], None,
    ]  # fmt: skip
    assert_schema_valid(doc)
    t = load_table(doc)
    assert t.smoothing is not None and t.smoothing.tolerance == 0.05
    assert [s.undetermined for s in t.robots[0].steps] == [(), ("lambda",), ("lambda", "eta"), ()]
    # a tolerance below the 3.6 % gap keeps the policy's choice
    assert lams(export_table([FLAT], "min-F", GEN, created=WHEN, smooth=0.03)) == [
        0.2, 0.9, 0.85, 0.2,
    ]  # fmt: skip


def test_the_chain_is_optimal_not_greedy() -> None:
    """Level 0 is free; greedy from level 0's choice would pay a jump, the DP does not."""
    free = robot(
        [pt(1.0, 1.0, 0.9), pt(1.0, 1.01, 0.1)],  # choice 0.9; 0.1 within 0.5 %
        [pt(1.0, 1.0, 0.1)],
        [pt(1.0, 1.0, 0.1)],
    )
    assert lams(export_table([free], "min-F", GEN, created=WHEN)) == [0.1, 0.1, 0.1]
    picks, open_ = smooth_levels([[pt(0, 0, 0.9), pt(0, 0, 0.1)], [pt(0, 0, 0.1)]])
    assert picks == [1, 0] and open_ == [("lambda",), ()]
    # equal jumps either way: the policy's own choice is kept
    picks, _ = smooth_levels([[pt(0, 0, 0.5), pt(0, 0, 0.3)], [pt(0, 0, 0.4)]])
    assert picks == [0, 0]


def test_a_dominated_point_within_tolerance_is_a_candidate_and_kept() -> None:
    dominated = pt(1.01, 1.01, 0.2)  # dominated by the first point, F +1 %
    levels = robot([pt(1.0, 1.0, 0.2)], [pt(1.0, 1.0, 0.8), dominated], [pt(1.0, 1.0, 0.2)])
    doc = export_table([levels], "min-F", GEN, created=WHEN)
    assert lams(doc) == [0.2, 0.2, 0.2]
    level = doc["robots"][0]["steps"][1]
    assert level["pareto"] == [pt(1.0, 1.0, 0.8), dominated]
    assert load_table(doc).robots[0].steps[1].chosen.d == 1.01
    zero = export_table([levels], "min-F", GEN, created=WHEN, smooth=0)
    assert zero["robots"][0]["steps"][1]["pareto"] == [pt(1.0, 1.0, 0.8)]


def criterion_ok(
    front: list[dict[str, float]], p: dict[str, float], policy: str, tol: float
) -> bool:
    best = front[choose(front, policy)]
    if policy == "safest":
        return p["d"] <= (1 + tol) * best["d"]
    if policy == "min-F" or len(front) < 3:
        return p["d"] + p["alphapath"] <= (1 + tol) * (best["d"] + best["alphapath"])
    d = [q["d"] for q in front]
    a = [q["alphapath"] for q in front]

    def nsum(q: dict[str, float]) -> float:
        return (q["d"] - min(d)) / (max(d) - min(d)) + (q["alphapath"] - min(a)) / (max(a) - min(a))

    return nsum(p) <= nsum(best) + tol


@pytest.mark.parametrize("policy", ["min-F", "knee", "safest"])
@pytest.mark.parametrize("tol", [0.02, 0.1, 0.3])
def test_every_chosen_point_is_within_tolerance_of_the_policys_best(
    policy: str, tol: float
) -> None:
    rng = random.Random(f"{policy} {tol}")
    for _ in range(20):
        levels = []
        for _ in range(rng.randint(1, 6)):
            pts = []
            for _ in range(rng.randint(1, 8)):
                d = rng.uniform(0.1, 2.0)
                pts.append(
                    pt(d, rng.uniform(0.1, 2.0), rng.uniform(0.01, 1.0), rng.uniform(0.1, 5))
                )
            levels.append(pts)
        doc = export_table([robot(*levels)], policy, GEN, created=WHEN, smooth=tol)
        for pts, out in zip(levels, doc["robots"][0]["steps"], strict=True):
            chosen = {k: out[k] for k in ("lambda", "eta", "d", "alphapath")}
            assert chosen in pts
            assert criterion_ok(non_dominated(pts), chosen, policy, tol), (chosen, pts)


def test_within_tolerance_rules() -> None:
    front = [pt(1.0, 3.0, 0.1), pt(2.0, 1.9, 0.2), pt(3.0, 1.0, 0.3)]  # F 4, 3.9, 4
    assert [p["lambda"] for p in within_tolerance(front, front, "min-F", 0.0)] == [0.2]
    assert [p["lambda"] for p in within_tolerance(front, front, "min-F", 0.03)] == [0.2, 0.1, 0.3]
    assert [p["lambda"] for p in within_tolerance(front, front, "min-F", 0.02)] == [0.2]
    assert [p["lambda"] for p in within_tolerance(front, front, "safest", 0.99)] == [0.1]
    assert [p["lambda"] for p in within_tolerance(front, front, "safest", 1.0)] == [0.1, 0.2]
    # knee: normalised sums 1, 0.95, 1; the knee is the middle one
    assert choose(front, "knee") == 1
    assert [p["lambda"] for p in within_tolerance(front, front, "knee", 0.04)] == [0.2]
    assert [p["lambda"] for p in within_tolerance(front, front, "knee", 0.06)] == [0.2, 0.1, 0.3]


def test_the_export_is_deterministic_and_ignores_input_order() -> None:
    doc = export_table(sets_of(SHIPPED), "min-F", GEN, created=WHEN)
    shuffled = copy.deepcopy(sets_of(SHIPPED))
    rng = random.Random(7)
    rng.shuffle(shuffled)
    for r in shuffled:
        rng.shuffle(r["steps"])
        for s in r["steps"]:
            rng.shuffle(s["pareto"])
    assert export_table(shuffled, "min-F", GEN, created=WHEN) == doc
    assert export_table(sets_of(SHIPPED), "min-F", GEN, created=WHEN) == doc


def total_variation(values: list[float]) -> float:
    return sum(abs(b - a) for a, b in itertools.pairwise(values))


def test_on_the_shipped_table_smoothing_never_adds_variation() -> None:
    doc = export_table(sets_of(SHIPPED), "min-F", SHIPPED["generator"], created=WHEN)
    assert SMOOTH_DEFAULT == 0.05
    for before, after in zip(SHIPPED["robots"], doc["robots"], strict=True):

        def tv(r: dict[str, Any]) -> float:
            lo = min(p["lambda"] for s in r["steps"] for p in s["pareto"])
            hi = max(p["lambda"] for s in r["steps"] for p in s["pareto"])
            el = min(math.log(p["eta"]) for s in r["steps"] for p in s["pareto"])
            eh = max(math.log(p["eta"]) for s in r["steps"] for p in s["pareto"])
            return total_variation([(s["lambda"] - lo) / (hi - lo) for s in r["steps"]]) + (
                total_variation([(math.log(s["eta"]) - el) / (eh - el) for s in r["steps"]])
            )

        assert tv(after) <= tv(before) + 1e-12
    # the 0.5 m entry: lambda 0.95 at the third level gives way to its neighbours' 0.33
    assert [round(x, 2) for x in lams(doc, 2)] == [
        0.25, 0.33, 0.33, 0.72, 0.77, 0.71, 0.96, 0.96, 0.96, 0.97,
    ]  # fmt: skip
    assert round(total_variation(lams(SHIPPED, 2)), 2) == 3.60
    assert round(total_variation(lams(doc, 2)), 2) == 0.86


def test_bad_smoothing_arguments() -> None:
    with pytest.raises(ValueError, match=r"`smooth` must be a finite number >= 0; got -0.1"):
        export_table([FLAT], "min-F", GEN, smooth=-0.1)
    with pytest.raises(ValueError, match=r"`smooth` must be a finite number; got nan"):
        export_table([FLAT], "min-F", GEN, smooth=math.nan)
    with pytest.raises(ValueError, match=r"`undetermined_span` must be in \(0, 1\]; got 0.0"):
        export_table([FLAT], "min-F", GEN, undetermined_span=0)


# --- the format: undetermined and smoothing ---------------------------------------


def smoothed() -> dict[str, Any]:
    return export_table([FLAT], "min-F", GEN, created=WHEN)


def test_undetermined_round_trips_and_is_omitted_when_empty() -> None:
    t = load_table(smoothed())
    assert load_table(dump_table(t).encode()) == t
    assert vopf_runtime.parse_table(dump_table(t)) == t
    assert t.to_json() == smoothed()
    assert '"undetermined": ["lambda", "eta"]' in dump_table(t)
    assert '"smoothing": {"tolerance": 0.05, "undetermined_span": 0.25}' in dump_table(t)
    # no field where nothing is undetermined: old tables keep their text and hash
    assert "undetermined" not in json.dumps(SHIPPED) and "smoothing" not in json.dumps(SHIPPED)


def with_change(path: tuple[Any, ...], value: Any) -> dict[str, Any]:
    doc = smoothed()
    node = doc
    for p in path[:-1]:
        node = node[p]
    node[path[-1]] = value
    return doc


UNDET = ("robots", 0, "steps", 1, "undetermined")


@pytest.mark.parametrize(
    ("path", "value", "message"),
    [
        (UNDET, ["lambda", "speed"], "<mapping>: robots[0].steps[1].undetermined[1]: expected "
         "one of lambda, eta; found 'speed' (a string)"),
        (UNDET, ["eta", "eta"], "<mapping>: robots[0].steps[1].undetermined: expected a list of "
         "distinct parameter names from lambda, eta; found 'eta' twice"),
        (UNDET, "lambda", "<mapping>: robots[0].steps[1].undetermined: expected an array; "
         "found 'lambda' (a string)"),
        (("smoothing", "tolerance"), -1, "<mapping>: smoothing.tolerance: expected a number "
         ">= 0; found -1.0 (a number)"),
        (("smoothing", "undetermined_span"), 2, "<mapping>: smoothing.undetermined_span: "
         "expected a fraction in (0, 1]; found 2.0 (a number)"),
        (("smoothing",), {"tolerance": 0.1}, "<mapping>: smoothing.undetermined_span: expected "
         "the field to be present; found it absent"),
    ],
)  # fmt: skip
def test_bad_undetermined_or_smoothing_is_one_clear_error(
    path: tuple[Any, ...], value: Any, message: str
) -> None:
    with pytest.raises(TableError) as info:
        seal_table(with_change(path, value))
    assert str(info.value) == message
    assert info.value.field == message.split(": ")[1]


def test_an_empty_undetermined_list_loads_as_none() -> None:
    doc = seal_table(with_change(UNDET, []))
    assert load_table(doc).robots[0].steps[1].undetermined == ()
    assert "undetermined" not in doc["robots"][0]["steps"][1]


# --- study files and the command line -----------------------------------------------


def test_study_files_read_table_smooth_and_keep_their_hashes_without_it(tmp_path: Path) -> None:
    text = (vopf_runtime_root() / "studies" / "paper_table.toml").read_text()
    plain = load_study(write(tmp_path / "a.toml", text))
    zero = load_study(write(tmp_path / "b.toml", text.replace('policy = "min-F"',
                                                              'policy = "min-F"\nsmooth = 0')))  # fmt: skip
    tuned = load_study(write(tmp_path / "c.toml", text.replace('policy = "min-F"',
                                                               'policy = "min-F"\nsmooth = 0.05')))  # fmt: skip
    assert plain.table.smooth == 0.0 and tuned.table.smooth == 0.05
    assert plain.sha256() == zero.sha256() == vopf_runtime.paper_table().generator.config_sha256
    assert tuned.sha256() != plain.sha256()
    assert tuned.to_json()["table"] == {"policy": "min-F", "smooth": 0.05}
    bad = text.replace('policy = "min-F"', 'policy = "min-F"\nsmooth = -1')
    with pytest.raises(ValueError, match=r"smooth.*a finite number >= 0.*-1"):
        load_study(write(tmp_path / "d.toml", bad))


def vopf_runtime_root() -> Path:
    return Path(__file__).resolve().parents[1]


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path
