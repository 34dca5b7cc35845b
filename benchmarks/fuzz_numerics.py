"""Fuzz the force law, the rollouts and the controller with random and adversarial states.

Each state is a robot position, a goal, obstacles and parameters (lam, eta, step,
robot radius), drawn by kind: random scenes; the robot on the goal; on an
obstacle's centre; at 1e-12 m from a surface (outside, inside and on it); huge
(up to 1e150 m, a fifth of them up to 1e307 m, beyond the documented bound)
and tiny (down to 1e-300 m) coordinates; hundreds of coincident obstacles;
extreme parameters; and non-finite or malformed inputs. Every state
goes through

* ``vopf_runtime.total_force`` (the force law),
* ``vopf_runtime.Controller.step`` (the runtime, with a table; escape off and on),
* ``vopf_study.simulate`` (one jitted rollout, with its objectives),
* ``vopf_study.evaluate_batch`` (the batch kernel, the states packed as scenes),

and must give finite forces, positions, paths and objectives, or raise a
``ValueError`` from the function's own validation (its message starts with the
function's name); anything else -- NaN, infinity, another exception -- is a
failure, printed with the state.

    PYTHONPATH=. python benchmarks/fuzz_numerics.py --states 100000 --seed 0

prints a JSON summary (states per kind, checks run, ValueErrors by message,
failures) and exits 1 on any failure. tests/test_fuzz_numerics.py runs a
smaller sample and a hypothesis search through the same checks.
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import time
from collections import Counter
from collections.abc import Iterator
from dataclasses import dataclass, field
from typing import Any

import numpy as np

KINDS = (
    "random",
    "on-goal",
    "on-centre",
    "near-surface",
    "huge",
    "tiny",
    "coincident",
    "extreme-params",
    "bad-input",
)
MAX_STEPS = 40  # moves per rollout: enough to leave the adversarial start


@dataclass
class State:
    kind: str
    q: Any
    goal: Any
    obstacles: Any  # (n, 3) array of discs, or a malformed value for "bad-input"
    lam: float
    eta: float
    step: float
    radius: float  # robot radius [m]

    def describe(self) -> str:
        obs = self.obstacles
        if isinstance(obs, np.ndarray) and obs.size > 12:
            obs = f"<{obs.shape[0]} discs, first {obs[0].tolist()}>"
        elif isinstance(obs, np.ndarray):
            obs = obs.tolist()
        return (
            f"{self.kind}: q={self.q!r} goal={self.goal!r} obstacles={obs!r} lam={self.lam!r} "
            f"eta={self.eta!r} step={self.step!r} radius={self.radius!r}"
        )


def _discs(rng: np.random.Generator, n: int, spread: float, rmax: float) -> np.ndarray:
    xy = rng.uniform(-spread, spread, (n, 2))
    r = rng.uniform(0.0, rmax, (n, 1)) * (rng.random((n, 1)) < 0.8)  # some points (radius 0)
    return np.hstack([xy, r])


def _params(rng: np.random.Generator) -> tuple[float, float, float, float]:
    lam = float(rng.uniform(0.01, 1.0))
    eta = float(rng.uniform(0.0, 6.0))
    step = float(rng.choice([0.01, 0.05, 0.1, 0.35, 1.0]))
    radius = float(rng.choice([0.0, 0.15, 0.2, 0.35, 0.4]))
    return lam, eta, step, radius


def _unit(rng: np.random.Generator) -> np.ndarray:
    a = rng.uniform(0.0, 2.0 * math.pi)
    return np.array([math.cos(a), math.sin(a)])


def states(n: int, seed: int) -> Iterator[State]:
    """``n`` states, the kinds in turn, from ``numpy.random.default_rng(seed)``."""
    rng = np.random.default_rng(seed)
    for i in range(n):
        kind = KINDS[i % len(KINDS)]
        lam, eta, step, radius = _params(rng)
        obs = _discs(rng, int(rng.integers(0, 12)), 5.0, 1.5)
        q = rng.uniform(-5.0, 5.0, 2)
        goal = rng.uniform(-5.0, 5.0, 2)
        if kind == "on-goal":
            goal = q.copy()
        elif kind == "on-centre":
            if obs.shape[0] == 0:
                obs = _discs(rng, 1, 5.0, 1.5)
            q = obs[int(rng.integers(0, obs.shape[0])), :2].copy()
            if rng.random() < 0.5:
                goal = q.copy()
        elif kind == "near-surface":
            if obs.shape[0] == 0:
                obs = _discs(rng, 1, 5.0, 1.5)
            k = int(rng.integers(0, obs.shape[0]))
            gap = float(rng.choice([1e-12, -1e-12, 0.0, 1e-15, 5e-13]))
            along = obs[k, 2] + radius + gap if rng.random() < 0.5 else obs[k, 2] + gap
            q = obs[k, :2] + along * _unit(rng)
        elif kind == "huge":
            scale = 10.0 ** float(rng.uniform(3.0, 150.0 if rng.random() < 0.8 else 307.0))
            q, goal, obs = q * scale, goal * scale, obs * scale
            if rng.random() < 0.5:
                step = float(step * scale)
        elif kind == "tiny":
            scale = 10.0 ** float(rng.uniform(-300.0, -3.0))
            q, goal, obs = q * scale, goal * scale, obs * scale
            radius = float(radius * scale)
            step = float(max(step * scale, 5e-324))
        elif kind == "coincident":
            m = int(rng.integers(100, 500))
            centre = rng.uniform(-3.0, 3.0, 2)
            r = float(rng.choice([0.0, 0.1, 0.5]))
            obs = np.tile([centre[0], centre[1], r], (m, 1))
            where = rng.random()
            if where < 0.3:
                q = centre.copy()  # the robot on all of them
            elif where < 0.6:
                q = centre + (r + radius + float(rng.choice([1e-12, 1e-6, 0.01]))) * _unit(rng)
        elif kind == "extreme-params":
            lam = float(rng.choice([1e-9, 1e-6, 0.01, 1.0, 10.0]))
            eta = float(rng.choice([0.0, 1e-12, 6.0, 1e3, 1e6]))
            step = float(rng.choice([1e-9, 1e-6, 10.0, 1e3]))
        elif kind == "bad-input":
            which = int(rng.integers(0, 10))
            if which == 0:
                q = np.array([math.nan, 0.0])
            elif which == 1:
                goal = np.array([0.0, math.inf])
            elif which == 2:
                obs = np.array([[0.0, 0.0, -1.0]])
            elif which == 3:
                obs = np.array([[math.nan, 0.0, 0.1]])
            elif which == 4:
                lam = float(rng.choice([0.0, -1.0, math.nan]))
            elif which == 5:
                step = float(rng.choice([0.0, -0.1, math.inf]))
            elif which == 6:
                q = {"": 0.0, "0": 0.0}  # a mapping of two entries (was a KeyError)
            elif which == 7:
                goal = str(rng.choice(["ab", "xy"]))
            elif which == 8:
                q = {0.5, 1.5}  # sized, not indexable
            else:
                obs = [{"x": 0.0, "y": 1.0, "r": 0.1}]  # a disc as a mapping of three
        yield State(
            kind,
            q if not isinstance(q, np.ndarray) else tuple(float(v) for v in q),
            goal if not isinstance(goal, np.ndarray) else tuple(float(v) for v in goal),
            obs,
            lam,
            eta,
            step,
            radius,
        )


@dataclass
class Report:
    states: Counter[str] = field(default_factory=Counter)
    checks: Counter[str] = field(default_factory=Counter)
    value_errors: Counter[str] = field(default_factory=Counter)
    failures: list[str] = field(default_factory=list)
    non_finite: int = 0

    def fail(self, what: str, state: State, detail: str) -> None:
        if len(self.failures) < 50:
            self.failures.append(f"{what}: {detail} -- {state.describe()}")
        else:
            self.failures.append(what)

    def to_json(self) -> dict[str, Any]:
        return {
            "states": sum(self.states.values()),
            "states_by_kind": dict(self.states),
            "checks": dict(self.checks),
            "non_finite_outputs": self.non_finite,
            "value_errors": dict(self.value_errors.most_common()),
            "failures": len(self.failures),
            "first_failures": self.failures[:20],
        }


def _finite(*values: Any) -> bool:
    return all(bool(np.all(np.isfinite(np.asarray(v, dtype=np.float64)))) for v in values)


def _documented(exc: ValueError, prefixes: tuple[str, ...]) -> str | None:
    """The message's shape (numbers dropped) if it is the function's own validation."""
    msg = str(exc)
    if not msg.startswith(prefixes):
        return None
    head = re.sub(r"[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?|\b(nan|inf)\b", "#", msg)
    head = re.sub(r"\(#(, #)*\)|\[#(, #)*\]", "#", head)
    return head.split("; got")[0].split(":", 2)[-1 if head.count(":") < 2 else 1][:70].strip()


class Checker:
    def __init__(self) -> None:
        from vopf_runtime import Controller, shipped_table, total_force
        from vopf_study import simulate
        from vopf_study.engine.objectives import SEC_3_4

        self.total_force = total_force
        self.simulate = simulate
        self.spec = SEC_3_4
        self.tables = [shipped_table("paper"), shipped_table("default")]
        self.Controller = Controller
        self._controllers: dict[tuple[int, float], Any] = {}

    def controller(self, which: int, radius: float) -> Any:
        radius = min(max(radius, 1e-3), 0.4)  # a robot the tables hold (diameter <= 0.8 m)
        key = (which, radius)
        if key not in self._controllers:
            self._controllers[key] = self.Controller(self.tables[which], radius)
        ctl = self._controllers[key]
        ctl.reset()
        return ctl

    def run(self, s: State, report: Report) -> None:
        report.states[s.kind] += 1
        self._force(s, report)
        self._controller(s, report)
        self._simulate(s, report)

    def _call(self, what: str, s: State, report: Report, fn: Any, prefixes: tuple[str, ...]) -> Any:
        report.checks[what] += 1
        try:
            return fn()
        except ValueError as exc:
            shape = _documented(exc, prefixes)
            if shape is None:
                report.fail(what, s, f"undocumented ValueError {exc!s:.200}")
            else:
                report.value_errors[shape] += 1
            return None
        except Exception as exc:  # any other exception is a failure
            report.fail(what, s, f"{type(exc).__name__}: {exc!s:.200}")
            return None

    def _force(self, s: State, report: Report) -> None:
        f = self._call(
            "total_force", s, report,
            lambda: self.total_force(s.q, s.goal, s.obstacles, s.lam, s.eta),
            ("total_force()",),
        )  # fmt: skip
        if f is not None and not _finite(f):
            report.non_finite += 1
            report.fail("total_force", s, f"non-finite force {f}")

    def _controller(self, s: State, report: Report) -> None:
        obstacles = s.obstacles
        if isinstance(obstacles, np.ndarray) and obstacles.ndim == 2:
            # as a robot senses them: discs as tuples, points as lidar-style (x, y) pairs
            obstacles = [tuple(r) if r[2] > 0 else (r[0], r[1]) for r in obstacles.tolist()]
        for which in (0, 1):  # the paper table (escape off), the default table (escape on)
            ctl = self.controller(which, s.radius)
            r = self._call(
                "Controller.step", s, report,
                lambda ctl=ctl: ctl.step(s.q, s.goal, obstacles, s.step),
                ("Controller.step()",),
            )  # fmt: skip
            if r is not None and not _finite(r.position, r.force, r.lam, r.eta):
                report.non_finite += 1
                report.fail("Controller.step", s, f"non-finite {r}")

    def _simulate(self, s: State, report: Report) -> None:
        def go() -> Any:
            r = self.simulate(
                s.q, s.goal, s.obstacles, s.lam, s.eta, s.step,
                robot_radius=s.radius, max_steps=MAX_STEPS,
            )  # fmt: skip
            margin = max(s.radius, 1e-3)
            return r, r.objectives(robot_radius=s.radius, margin=margin, spec=self.spec)

        out = self._call("simulate", s, report, go, ("simulate()", "objectives()"))
        if out is None:
            return
        r, obj = out
        values = [obj.d, obj.alphapath, *([obj.F] if r.status == "reached" else [])]
        clear = [r.clearance, obj.min_safe]
        if len(s.obstacles) == 0:  # no obstacle: the clearance is +inf by definition
            clear = [np.where(np.isposinf(c), 0.0, c) for c in clear]
        if not _finite(r.path, *clear, *values):
            report.non_finite += 1
            report.fail("simulate", s, f"non-finite path or objectives {obj}")

    def batch(self, chunk: list[State], report: Report) -> None:
        """The chunk's valid states as scenes, two parameter rows, one evaluate_batch call."""
        from vopf_study import evaluate_batch
        from vopf_study.scenes.format import Scene

        scenes = []
        used = []
        for i, s in enumerate(chunk):
            if s.kind == "bad-input" or not isinstance(s.obstacles, np.ndarray):
                continue
            report.checks["Scene"] += 1
            try:
                scene = Scene(f"s{i}", s.q, s.goal, tuple(map(tuple, s.obstacles.tolist())))
            except ValueError as exc:  # SceneError: the scene's own validation
                report.value_errors["Scene: " + str(_documented(exc, ("scene",)))] += 1
                continue
            scenes.append(scene)
            used.append(s)
        if not scenes:
            return
        empty = np.array([len(s.obstacles) == 0 for s in used])
        for radius in (0.0, 0.2):
            params = np.array([[s.lam, s.eta, s.step] for s in chunk[:2]])
            report.checks["evaluate_batch rollouts"] += params.shape[0] * len(scenes)
            try:
                res = evaluate_batch(
                    params, scenes, robot_radius=radius, margin=max(radius, 1e-3),
                    spec=self.spec, max_steps=MAX_STEPS,
                )  # fmt: skip
            except ValueError as exc:
                shape = _documented(exc, ("evaluate_batch()",))
                if shape is None:
                    report.fail("evaluate_batch", chunk[0], f"ValueError {exc!s:.200}")
                else:
                    report.value_errors[shape] += 1
                continue
            except Exception as exc:
                report.fail("evaluate_batch", chunk[0], f"{type(exc).__name__}: {exc!s:.200}")
                continue
            for name in ("d", "alphapath", "min_safe", "length", "turn"):
                arr = getattr(res, name)
                bad = ~np.isfinite(arr)
                if name == "min_safe":  # no obstacle: the clearance is +inf by definition
                    bad &= ~(np.isposinf(arr) & empty[None, :])
                if bad.any():
                    report.non_finite += int(bad.sum())
                    j, k = (int(v) for v in np.argwhere(bad)[0])
                    report.fail("evaluate_batch", used[k], f"non-finite {name} {arr[j, k]!r} "
                                f"(params {params[j].tolist()}, radius {radius})")  # fmt: skip


def fuzz(n: int, seed: int, *, batch: int = 500) -> Report:
    report = Report()
    checker = Checker()
    chunk: list[State] = []
    for s in states(n, seed):
        checker.run(s, report)
        chunk.append(s)
        if len(chunk) == batch:
            checker.batch(chunk, report)
            chunk = []
    if chunk:
        checker.batch(chunk, report)
    return report


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--states", type=int, default=100_000)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    report = fuzz(args.states, args.seed)
    out = {"seed": args.seed, **report.to_json(), "seconds": round(time.perf_counter() - t0, 1)}
    print(json.dumps(out, indent=1))
    return 1 if report.failures else 0


if __name__ == "__main__":
    sys.exit(main())
