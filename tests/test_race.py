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
    for r, scenes in enumerate(setting.rounds()):  # none raced yet: the spread over the file
        np.testing.assert_array_equal(scenes, np.arange(r, 47, 3))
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
    first = setting.rounds()[0]  # before the race: the rounds follow the failures it sees
    raced = setting.race(params)
    out = ~full.feasible
    assert np.all(raced.violation[out] > 0.0)  # never as good as a feasible candidate
    # dropped after the first round: G = max(failed - t, collided) over its 16 scenes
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
    # unless the optimiser says which candidates are moot, the problem drops none
    out = problem.evaluate(X, return_as_dictionary=True)
    assert len(moves) == 1
    for name, col in (("d", 0), ("alphapath", 1)):
        np.testing.assert_array_equal(out["F"][:, col], getattr(full, name))
    np.testing.assert_array_equal(out["G"][:, 0], full.violation)
    moves.clear()
    on = _setting(barn, 0.15)
    problem = VOPFProblem(on, [0.04, 0.1, 0.2])
    out = problem.evaluate(X, return_as_dictionary=True, moot=np.ones(len(X), dtype=bool))
    assert len(moves) == 3  # the rounds of a race
    np.testing.assert_array_equal(out["G"][:, 0], _setting(barn, 0.15).race(params).violation)


def test_only_the_moot_candidates_are_dropped(barn):
    setting = _setting(barn, 0.15)
    params = _params(0, 40)
    full = setting.score(setting.evaluate(params))
    moot = np.arange(40) % 2 == 0
    raced = setting.race(params, moot)
    keep = ~moot | full.feasible  # run on every scene: the full evaluation's values
    assert (~moot & ~full.feasible).sum() >= 3
    for name in FIELDS:
        np.testing.assert_array_equal(getattr(raced, name)[keep], getattr(full, name)[keep])
    dropped = moot & ~full.feasible
    assert np.all(raced.violation[dropped] > 0.0)
    assert np.any(raced.violation[dropped] != full.violation[dropped])  # some ran on fewer
    with pytest.raises(ValueError, match=r"`moot` must hold one flag per candidate \(40\); got"):
        setting.race(params, moot[:3])


def test_the_rounds_follow_the_failures_a_race_saw(barn, monkeypatch):
    params = _params(0, 40)
    fresh = _setting(barn, 0.15)
    moves = _counting(monkeypatch)
    first = fresh.race(params)  # the spread's rounds
    fresh_moves = sum(m for *_, m in moves)
    fresh_alive = moves[1][0]  # candidates left after the first round
    setting = _setting(barn, 0.15)
    full = setting.race(params, np.zeros(40, dtype=bool))  # none moot: every scene, one call
    failed = (~setting.successes(setting.evaluate(params))).sum(axis=0)
    # the scenes most failed on come first, ties in the spread's order
    order = setting.scene_order()
    spread = np.concatenate([np.arange(r, 47, 3) for r in range(3)])
    np.testing.assert_array_equal(order, spread[np.argsort(-failed[spread], kind="stable")])
    assert failed[order[0]] == failed.max() and np.all(np.diff(failed[order]) <= 0)
    assert set(setting.rounds()[0]) == set(order[:16])
    np.testing.assert_array_equal(np.sort(setting.rounds()[0]), setting.rounds()[0])
    moves.clear()
    second = setting.race(params)
    # the same feasible candidates and values, reached with fewer moves
    np.testing.assert_array_equal(second.feasible, full.feasible)
    np.testing.assert_array_equal(first.feasible, full.feasible)
    for name in FIELDS:
        np.testing.assert_array_equal(
            getattr(second, name)[full.feasible], getattr(full, name)[full.feasible]
        )
    # the first round, on the scenes failed on most, drops more candidates than the spread's
    assert moves[1][0] < fresh_alive
    assert sum(m for *_, m in moves) < fresh_moves


@pytest.mark.parametrize("method", ["algorithm-1", "per-level"])
def test_a_raced_optimisation_ends_with_the_fronts_of_the_unraced_one(barn, monkeypatch, method):
    """Only candidates moot if infeasible are dropped (the survival says which: Algorithm
    1's step-niched one, or pymoo's rank and crowding per level), so the optimiser's
    populations, and the fronts, are the unraced run's, bit for bit."""
    from vopf_study.optimize.algorithms import NSGASettings, run_algorithm1, run_per_level

    steps = [0.04, 0.1, 0.2]
    nsga = NSGASettings(pop_size=24, n_gen=10)
    bounds = {"lambda_bounds": (0.01, 0.99), "eta_bounds": (0.02, 0.5)}
    run_algorithm = run_algorithm1 if method == "algorithm-1" else run_per_level
    moves = _counting(monkeypatch)
    plain = run_algorithm(_setting(barn, 0.15, racing=False), steps, nsga, 3, **bounds)
    plain_moves = sum(m for *_, m in moves)
    moves.clear()
    raced = run_algorithm(_setting(barn, 0.15), steps, nsga, 3, **bounds)
    raced_moves = sum(m for *_, m in moves)
    assert plain.evaluations == raced.evaluations
    for a, b in zip(plain.fronts, raced.fronts, strict=True):
        assert len(a) > 0
        for name in ("lam", "eta", "d", "alphapath", "min_safe"):
            np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    assert raced_moves < plain_moves  # and some candidates were dropped


def test_a_setting_keeps_its_last_subsets_only(barn, monkeypatch):
    setting = _setting(barn, 0.15)
    monkeypatch.setattr(problem_mod, "SUBSETS_KEPT", 3)
    first = setting.subset([0, 1])
    assert setting.subset([0, 1]) is first  # packed once
    for j in range(2, 5):
        setting.subset([j])
    assert len(setting.__dict__["_subsets"]) == 3
    assert setting.subset([0, 1]) is not first  # the oldest went
    setting.subset([3])  # used again: now the newest
    setting.subset([5])
    kept = setting.__dict__["_subsets"]
    assert (3,) in kept and (4,) not in kept  # the least recently used went
