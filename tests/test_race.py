"""Racing a population over scenes: infeasible candidates stop early, feasible ones score
bit for bit as on a full evaluation."""

from __future__ import annotations

import numpy as np
import pytest

from vopf_runtime.escape import Escape
from vopf_runtime.sensing import Sensor
from vopf_study import SEC_3_2, Scene, load_scenes, paper_figure2
from vopf_study.optimize import problem as problem_mod
from vopf_study.optimize.problem import Setting, VOPFProblem, score

FIELDS = ("d", "alphapath", "min_safe", "failed", "violation")


@pytest.fixture(scope="module")
def barn(barn_path):
    return load_scenes(barn_path)[:140:3]  # 47 worlds: three rounds of a race


def _params(seed, m):
    rng = np.random.default_rng(seed)
    return np.column_stack(
        [rng.uniform(0.01, 0.99, m), rng.uniform(0.02, 0.5, m), rng.choice([0.04, 0.1, 0.2], m)]
    )


def _counting(monkeypatch):
    moves = []
    real = problem_mod.evaluate_batch

    def counting(params, packed, **kw):  # type: ignore[no-untyped-def]
        res = real(params, packed, **kw)
        moves.append((params.shape[0], packed.n_scenes, int(res.moves.sum())))
        return res

    monkeypatch.setattr(problem_mod, "evaluate_batch", counting)
    return moves


def _setting(scenes, tolerance, racing=True):
    return Setting(
        scenes, 0.2, 0.2, SEC_3_2, max_steps=800, sensor=Sensor.disc(2.0), escape=Escape(),
        failure_tolerance=tolerance, max_travel=30.0, racing=racing,
    )  # fmt: skip


def test_racing_leaves_every_feasible_candidate_bit_for_bit(barn, monkeypatch):
    setting = _setting(barn, 0.15)
    assert setting.allowed_failures() == 7  # 7 / 47 <= 0.15 < 8 / 47
    assert [r.size for r in setting.rounds()] == [16, 16, 15]
    params = _params(0, 40)
    moves = _counting(monkeypatch)
    full = score(setting.evaluate(params), failure_tolerance=0.15)
    full_moves = moves.pop()[2]
    raced = setting.race(params)
    feasible = full.feasible
    assert 5 <= feasible.sum() <= 35  # both kinds present
    np.testing.assert_array_equal(raced.feasible, feasible)  # raced out only if infeasible
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(raced, name)[feasible], getattr(full, name)[feasible])
    # the race ran three rounds, the later ones on fewer candidates, and saved moves
    assert [n_scenes for _, n_scenes, _ in moves] == [16, 16, 15]
    assert moves[0][0] == 40 and moves[1][0] < 40
    assert sum(m for *_, m in moves) < 0.9 * full_moves


def test_a_raced_out_candidate_scores_over_the_scenes_it_ran_on(barn):
    setting = _setting(barn, 0.15)
    params = _params(0, 40)
    full = score(setting.evaluate(params), failure_tolerance=0.15)
    raced = setting.race(params)
    out = ~full.feasible
    assert np.all(raced.violation[out] > 0.0)  # never as good as a feasible candidate
    # dropped after the first round: G = max(failed - t, collided) over its 16 scenes
    first = setting.rounds()[0]
    early = setting.evaluate(params, first)
    fails = (early.status != 0).sum(axis=1)
    gone = (fails > setting.allowed_failures()) | (early.status == 1).any(axis=1)
    assert gone.sum() >= 3 and np.all(out[gone])
    np.testing.assert_array_equal(
        raced.violation[gone], score(early, failure_tolerance=0.15).violation[gone]
    )
    # G ranks them as the full evaluation does, up to the noise of fewer scenes:
    # the candidates failing most on all scenes are the ones raced out worst
    worst = np.argsort(full.violation)[-5:]
    assert np.all(raced.violation[worst] >= np.median(raced.violation[out]))


def test_racing_with_no_tolerance_drops_at_the_first_failure():
    base = paper_figure2()
    scenes = [
        Scene(
            f"fig2-{k}", (0.5, 1.0 + 0.01 * k), (2.0, 1.0 + 0.01 * k), [(1.5, 1.1 + 0.013 * k, 0.0)]
        )
        for k in range(40)
    ]
    assert base.goal == (2.0, 1.0)
    setting = Setting(scenes, 0.2, 0.2, SEC_3_2, max_steps=300, racing=True)
    assert setting.allowed_failures() == 0
    params = _params(4, 60)
    params[:, 1] *= 10.0
    full = setting.score(setting.evaluate(params))
    raced = setting.race(params)
    assert 5 <= full.feasible.sum() <= 55
    np.testing.assert_array_equal(raced.feasible, full.feasible)
    for name in FIELDS:
        np.testing.assert_array_equal(
            getattr(raced, name)[full.feasible], getattr(full, name)[full.feasible]
        )
    assert np.all(raced.violation[~full.feasible] > 0.0)


def test_racing_off_by_default_and_the_problem_races_when_on(barn, monkeypatch):
    params = _params(1, 24)
    off = _setting(barn, 0.15, racing=False)
    assert Setting(barn, 0.2, 0.2).racing is False  # off unless asked for
    full = off.score(off.evaluate(params))
    moves = _counting(monkeypatch)
    not_raced = off.race(params)
    assert len(moves) == 1  # one call on every scene
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(not_raced, name), getattr(full, name))
    moves.clear()
    on = _setting(barn, 0.15)
    problem = VOPFProblem(on, [0.04, 0.1, 0.2])
    X = np.column_stack(
        [params[:, 0], params[:, 1], np.searchsorted([0.04, 0.1, 0.2], params[:, 2])]
    )
    out = problem.evaluate(X, return_as_dictionary=True)
    assert len(moves) == 3  # the rounds of a race
    np.testing.assert_array_equal(out["G"][:, 0], on.race(params).violation)


def test_a_study_races_only_when_its_file_says_so(tmp_path):
    from vopf_study.studies.compute import setting_of, spec_of
    from vopf_study.studies.config import load_study

    text = (
        '[study]\nkind = "pareto"\nname = "r"\n[[robot]]\nlabel = "a"\n'
        "robot_diameter = 0.4\n[rollout]\nfailure_tolerance = 0.1\n"
    )
    plain, raced = tmp_path / "plain.toml", tmp_path / "raced.toml"
    plain.write_text(text)
    raced.write_text(text + "race = true\n")
    a, b = load_study(plain), load_study(raced)
    assert (a.rollout.race, b.rollout.race) == (False, True)
    assert "race" not in a.to_json()["rollout"]  # studies before racing keep their hash
    assert b.to_json()["rollout"]["race"] is True and a.sha256() != b.sha256()
    scenes = [paper_figure2()]
    assert setting_of(b, scenes, b.robots[0], spec_of(b)).racing is True
    assert setting_of(a, scenes, a.robots[0], spec_of(a)).racing is False
