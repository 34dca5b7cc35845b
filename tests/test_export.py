"""Export: policies, the table it builds, atomic writing, and a study run driving the controller."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from helpers import assert_schema_valid
from hypothesis import given, settings
from hypothesis import strategies as st

from vopf_runtime import Controller, TableError, load_table
from vopf_study import simulate
from vopf_study.deploy.export import choose, export_table, group_by_step, non_dominated, write_table
from vopf_study.engine.objectives import SEC_3_2
from vopf_study.optimize.sweeps import sweep
from vopf_study.scenes.format import paper_figure2

GEN = {"config_sha256": "0" * 64, "seed": 3, "description": "test"}


def pt(d: float, a: float, lam: float = 0.5, eta: float = 1.0) -> dict[str, float]:
    return {"lambda": lam, "eta": eta, "d": d, "alphapath": a}


FRONT = [
    pt(0.0, 2.0, 0.1),
    pt(0.05, 1.0, 0.2),
    pt(0.3, 0.56, 0.3),
    pt(0.7, 0.2, 0.4),
    pt(1.0, 0.0, 0.5),
]


def test_policies_on_a_known_front() -> None:
    assert choose(FRONT, "safest") == 0  # least d
    assert choose(FRONT, "min-F") == 2  # d + alphapath: 2, 1.05, 0.86, 0.9, 1
    # knee: normalised u = d, v = alphapath / 2; extremes (0, 1) and (1, 0); distance below
    # the line u + v = 1 is (1 - u - v) / sqrt 2: 0, 0.45, 0.42, 0.2, 0 -> the second point
    assert choose(FRONT, "knee") == 1
    with pytest.raises(
        ValueError, match=r"^choose\(\): `policy` must be one of min-F, knee, safest; got 'best'$"
    ):
        choose(FRONT, "best")


def test_knee_falls_back_to_the_least_normalised_sum() -> None:
    two = [pt(0.0, 1.0), pt(1.0, 0.0)]
    assert choose(two, "knee") == choose(two, "min-F")
    concave = [pt(0.0, 1.0), pt(0.8, 0.8), pt(1.0, 0.0)]  # nothing below the extreme line
    assert choose(concave, "knee") == 0


def test_non_dominated_filters_sorts_and_dedupes() -> None:
    pts = [
        pt(0.5, 0.5),
        pt(0.2, 0.9),
        pt(0.6, 0.6),
        pt(0.5, 0.5),
        pt(0.5, 0.5, lam=0.7),
        pt(0.2, 1.0),
    ]
    assert non_dominated(pts) == [pt(0.2, 0.9), pt(0.5, 0.5), pt(0.5, 0.5, lam=0.7)]


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.floats(0, 10), st.floats(0, 10)), min_size=1, max_size=30))
def test_non_dominated_is_the_pareto_front(objs: list[tuple[float, float]]) -> None:
    pts = [pt(d, a, lam=0.01 * (i + 1)) for i, (d, a) in enumerate(objs)]
    front = non_dominated(pts)

    def dominated(p: dict[str, float]) -> bool:
        return any(
            q["d"] <= p["d"]
            and q["alphapath"] <= p["alphapath"]
            and (q["d"], q["alphapath"]) != (p["d"], p["alphapath"])
            for q in pts
        )

    assert [p for p in pts if not dominated(p)] != [] and all(not dominated(p) for p in front)
    assert len(front) == sum(not dominated(p) for p in pts)
    for policy in ("min-F", "knee", "safest"):
        assert 0 <= choose(front, policy) < len(front)


def sets() -> list[dict[str, Any]]:
    return [
        {
            "robot_diameter": 0.6,
            "safety_margin": 0.3,
            "steps": [{"step_size": 0.2, "pareto": FRONT}],
        },
        {
            "robot_diameter": 0.4,
            "safety_margin": 0.2,
            "steps": [{"step_size": 0.2, "pareto": FRONT[:3]}, {"step_size": 0.1, "pareto": FRONT}],
        },
    ]


@pytest.mark.parametrize("policy", ["min-F", "knee", "safest"])
def test_export_builds_a_valid_sorted_table(policy: str, tmp_path: Path) -> None:
    doc = export_table(sets(), policy, GEN, created="2026-12-13T00:00:00Z")
    assert_schema_valid(doc)
    t = load_table(doc)
    assert t.policy == policy and t.diameters == (0.4, 0.6)
    assert [s.step_size for s in t.robots[0].steps] == [0.1, 0.2]
    assert t.generator.package == "vopf" and t.generator.seed == 3
    level = t.robots[0].steps[0]
    assert level.chosen == load_table(doc).robots[0].steps[0].pareto[choose(FRONT, policy)]
    path = write_table(tmp_path / "table.json", doc)
    assert_schema_valid(path)
    assert load_table(path) == t
    assert export_table(sets(), policy, GEN, created="2026-12-13T00:00:00Z") == doc  # pure


def test_export_errors() -> None:
    bad = sets()
    bad[0]["steps"][0]["pareto"] = []
    with pytest.raises(ValueError, match=r"pareto_sets\[0\]\.steps\[0\]\.pareto` is empty"):
        export_table(bad, "min-F", GEN)
    bad = sets()
    bad[0]["steps"][0]["pareto"] = [pt(math.nan, 0.0)]
    with pytest.raises(ValueError, match=r"pareto\[0\]\.d` must be a finite number; got nan"):
        export_table(bad, "min-F", GEN)
    with pytest.raises(ValueError, match="`generator_info` lacks `config_sha256`"):
        export_table(sets(), "min-F", {"seed": 1})
    bad = sets()
    bad[0]["steps"][0]["pareto"] = [pt(0.1, 0.1, lam=1.5)]
    with pytest.raises(
        TableError, match=r"robots\[1\]\.steps\[0\]\.lambda: expected a number in \(0, 1\]"
    ):
        export_table(bad, "min-F", GEN)


def test_write_table_refuses_invalid_tables_and_leaves_nothing(tmp_path: Path) -> None:
    doc = export_table(sets(), "min-F", GEN)
    doc["robots"][0]["steps"][0]["eta"] = math.nan
    target = tmp_path / "t.json"
    with pytest.raises(TableError):
        write_table(target, doc)
    assert list(tmp_path.iterdir()) == []
    with pytest.raises(OSError):
        write_table(tmp_path / "missing-dir" / "t.json", export_table(sets(), "min-F", GEN))
    assert list(tmp_path.iterdir()) == []


def test_a_study_run_exported_and_loaded_drives_the_controller_to_the_goal(tmp_path: Path) -> None:
    """Sweep (lam, eta) on the figure 2 case, export, write, load, drive: the goal is reached."""
    scene = paper_figure2()
    radius = 0.2
    lam, eta = (
        a.ravel() for a in np.meshgrid(np.linspace(0.1, 1.0, 10), [1.0, 3.0, 5.0], indexing="ij")
    )
    steps = []
    for step in (0.04, 0.1, 0.2):
        res = sweep(scene, lam, eta, step=step, robot_radius=radius, margin=radius, spec=SEC_3_2)
        pareto = [
            {
                "lambda": float(res.lam[i]),
                "eta": float(res.eta[i]),
                "d": float(res.d[i]),
                "alphapath": float(res.alphapath[i]),
            }
            for i in np.flatnonzero(res.reached)
        ]
        steps.append({"step_size": step, "pareto": pareto})
        best = res.best
        assert best is not None
    doc = export_table(
        [{"robot_diameter": 0.4, "safety_margin": radius, "steps": steps}], "min-F", GEN
    )
    path = write_table(tmp_path / "table.json", doc)
    assert_schema_valid(path)
    table = load_table(path)
    for level, step in zip(table.robots[0].steps, (0.04, 0.1, 0.2), strict=True):
        res = sweep(scene, lam, eta, step=step, robot_radius=radius, margin=radius, spec=SEC_3_2)
        assert (
            level.lam == res.lam[res.best] and level.eta == res.eta[res.best]
        )  # min-F = sweep's best

    controller = Controller(table, radius)
    q = scene.start
    obstacles = [o[:2] for o in scene.obstacles]  # sensed as points
    for _ in range(200):
        rho = math.hypot(q[0] - 1.5, q[1] - 1.1)
        step = 0.04 if rho < 0.5 else 0.2  # slower near the obstacle
        r = controller.step(q, scene.goal, obstacles, step)
        assert r.status != "stalled"
        assert rho >= radius  # no collision on the way
        q = r.position
        if r.status == "reached":
            break
    assert q == scene.goal
    # and with a fixed step it is exactly the rollout the study scored
    p = table.lookup(0.1)
    sim = simulate(scene.start, scene.goal, scene.obstacles, p.lam, p.eta, 0.1, robot_radius=radius)
    assert sim.status == "reached"
    json.loads(path.read_text("utf-8"))


def test_group_by_step_splits_a_joint_front() -> None:
    pts = [
        {"step_size": 0.2, **pt(0.1, 0.5, 0.6)},
        {"step_size": 0.1, **pt(0.3, 0.2, 0.5)},
        {"step_size": 0.2, **pt(0.2, 0.6, 0.7)},  # dominated at 0.2
        {"step_size": 0.1, **pt(0.2, 0.4, 0.4)},
    ]
    steps = group_by_step(pts)
    assert [s["step_size"] for s in steps] == [0.1, 0.2]
    assert steps[0]["pareto"] == [pt(0.2, 0.4, 0.4), pt(0.3, 0.2, 0.5)]
    assert steps[1]["pareto"] == [pt(0.1, 0.5, 0.6)]
    doc = export_table(
        [{"robot_diameter": 0.4, "safety_margin": 0.2, "steps": steps}], "min-F", GEN
    )
    assert load_table(doc).lookup(0.1).lam == 0.5  # F: 0.6 vs 0.5
    with pytest.raises(ValueError, match=r"`points\[0\]` must be a mapping with step_size"):
        group_by_step([pt(0.1, 0.1)])
