"""Benchmark the runtime: table lookup, and Controller.step against the bare force law.

Run from the repository root::

    python benchmarks/bench_runtime.py            # a table of medians
    python benchmarks/bench_runtime.py --json     # the same as JSON

Issue 4's budgets: ``lookup`` at most 1 microsecond median; ``Controller.step``
with 20 sensed obstacles at most 2.5x a bare pure-Python loop of the force law
(:func:`vopf_runtime.law.net_force`) over the same obstacles, both measured
here in the same run. Issue 5 adds ``Controller.step`` with the local-minimum
escape on (:mod:`vopf_runtime.escape`), in normal mode and while following a
boundary, against the same bare loop, and :func:`vopf_runtime.sensing.scan_to_points`
on a 360-beam scan. Each figure is the median over ``--repeat`` rounds of the
mean time per call in a round of about ``--number`` calls; the rounds of the
things compared are interleaved, so that bursts of other work on a shared
machine hit them alike.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import random
import statistics
import sys
import timeit
from collections.abc import Callable
from typing import Any

from vopf_runtime import Controller, default_table, load_table, seal_table
from vopf_runtime.escape import FOLLOWING, MODE, Escape
from vopf_runtime.law import advance, net_force
from vopf_runtime.sensing import scan_to_points


def median_ns(fn: Callable[[], Any], number: int, repeat: int) -> float:
    rounds = timeit.repeat(fn, number=number, repeat=repeat)
    return statistics.median(rounds) / number * 1e9


def scene(n: int, seed: int = 1) -> tuple[tuple[float, float], tuple[float, float], list[Any]]:
    """``n`` discs whose surfaces are all within 2 m (sensed, and inside rho0) of the robot."""
    rng = random.Random(seed)
    q = (0.0, 0.0)
    obstacles = []
    while len(obstacles) < n:
        angle = rng.uniform(-math.pi, math.pi)
        dist = rng.uniform(0.6, 1.9)
        r = rng.uniform(0.0, 0.2)
        obstacles.append((dist * math.cos(angle), dist * math.sin(angle), r))
    return q, (6.0, 0.5), obstacles


def run(number: int, repeat: int, n_obstacles: int) -> dict[str, Any]:
    table = default_table()
    diameter = 0.4
    levels = [s.step_size for s in table.robot(diameter).steps]
    steps = [levels[0] + (levels[-1] - levels[0]) * k / 97 for k in range(97)]  # inside the range
    out: dict[str, Any] = {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "number": number,
        "repeat": repeat,
        "load_average_1min": os.getloadavg()[0],
        "cpus": os.cpu_count(),
    }
    doc = table.to_json()
    doc["robots"] = [r for r in doc["robots"] if r["robot_diameter"] == diameter]
    one = load_table(seal_table(doc))
    per_round = max(number // len(steps), 1)
    timers = {
        key: timeit.Timer(stmt, globals={"steps": steps, **env})
        for key, stmt, env in (
            ("lookup_ns", "for s in steps: lookup(s, 0.4)", {"lookup": table.lookup}),
            (
                "lookup_other_diameter_ns",
                "for s in steps: lookup(s, 0.35)",
                {"lookup": table.lookup},
            ),
            ("lookup_single_robot_ns", "for s in steps: lookup(s)", {"lookup": one.lookup}),
            ("loop_overhead_ns", "for s in steps: pass", {}),
        )
    }
    samples: dict[str, list[float]] = {key: [] for key in timers}
    for _ in range(repeat):  # interleaved, so that a burst of other work hits all alike
        for key, timer in timers.items():
            samples[key].append(timer.timeit(per_round) / (per_round * len(steps)) * 1e9)
    for key, values in samples.items():
        out[key] = statistics.median(values)

    q, goal, obstacles = scene(n_obstacles)

    def stripped(*keys: str) -> Any:
        """The shipped table with ``keys`` taken out of every robot entry."""
        doc = table.to_json()
        for robot in doc["robots"]:
            for key in keys:
                robot.pop(key, None)
        return load_table(seal_table(doc))

    # the shipped entry without its escape, kept clearance and memory: the bare controller
    plain = stripped("escape", "margin", "keep", "noise", "memory")
    controller = Controller(plain, diameter / 2)
    step = 0.1
    p = table.lookup(step, diameter)
    lam, eta = p.lam, p.eta
    qx, qy = q
    gx, gy = goal

    def bare_law() -> None:
        net_force(qx, qy, gx, gy, obstacles, lam, eta, 1.0, 2.0, True)

    def bare_law_and_move() -> None:
        fx, fy, _ = net_force(qx, qy, gx, gy, obstacles, lam, eta, 1.0, 2.0, True)
        advance(qx, qy, gx, gy, fx, fy, step)

    def controller_step() -> None:
        controller.step(q, goal, obstacles, step)

    points = [(x, y) for x, y, _ in obstacles]  # lidar hits: points, radius 0
    point_rows = [(x, y, 0.0) for x, y in points]

    def bare_law_points() -> None:
        net_force(qx, qy, gx, gy, point_rows, lam, eta, 1.0, 2.0, True)

    def controller_step_points() -> None:
        controller.step(q, goal, points, step)

    # The escape: a monitor that never sees progress (window 1e9 m: it stays in
    # normal mode), and one held in boundary-following mode (window 1e-9 m: stuck at
    # once; leave and give_up 1e9 m: it never leaves nor turns). The state would
    # change between calls, so each call starts from a copy of the state.
    normal = Controller(plain, diameter / 2, escape=Escape(window=1e9))
    following = Controller(plain, diameter / 2, escape=Escape(window=1e-9, leave=1e9, give_up=1e9))
    # the shipped entry without its memory: the escape in normal mode, keeping its
    # clearance (issue 12); and as it is, remembering what it senses (the disc memory)
    keeping = Controller(stripped("memory"), diameter / 2, escape=Escape(window=1e9))
    assert keeping.keep > 0.0 and keeping.step(q, goal, obstacles, step).mode == "normal"
    remembering = Controller(table, diameter / 2, escape=Escape(window=1e9))
    assert remembering.memory is not None and keeping.memory is None
    assert remembering.step(q, goal, obstacles, step).mode == "normal"
    assert normal.step(q, goal, obstacles, step).mode == "normal"
    assert following.step(q, goal, obstacles, step).mode == "following"
    following_state = list(following._state)
    assert following_state[MODE] == FOLLOWING

    def controller_step_escape() -> None:
        normal.step(q, goal, obstacles, step)

    def controller_step_keep() -> None:
        keeping.step(q, goal, obstacles, step)

    def controller_step_memory() -> None:
        remembering.step(q, goal, obstacles, step)

    def controller_step_following() -> None:
        following._state[:] = following_state
        following.step(q, goal, obstacles, step)

    ranges = [1.0 + 0.5 * math.sin(0.1 * b) for b in range(360)]
    ranges[::7] = [math.inf] * len(ranges[::7])  # some beams return nothing
    increment = math.radians(1.0)

    def scan() -> None:
        scan_to_points(qx, qy, 0.3, 0.0, increment, ranges, 2.0)

    out["scan_returns"] = len(scan_to_points(qx, qy, 0.3, 0.0, increment, ranges, 2.0))

    assert len(controller.sense(q, obstacles)) == n_obstacles  # all of them are sensed
    assert len(controller.sense(q, points)) == n_obstacles
    k = max(number // 10, 100)
    runs = {
        "law_ns": bare_law,
        "law_and_move_ns": bare_law_and_move,
        "controller_step_ns": controller_step,
        "law_points_ns": bare_law_points,
        "controller_step_points_ns": controller_step_points,
        "controller_step_escape_ns": controller_step_escape,
        "controller_step_following_ns": controller_step_following,
        "controller_step_keep_ns": controller_step_keep,
        "controller_step_memory_ns": controller_step_memory,
        "scan_to_points_360_ns": scan,
    }
    samples: dict[str, list[float]] = {key: [] for key in runs}
    for _ in range(repeat):  # interleaved, as above
        for key, fn in runs.items():
            samples[key].append(median_ns(fn, k, 1))
    out["n_obstacles"] = n_obstacles
    for key, values in samples.items():
        out[key] = statistics.median(values)
    out["ratio_step_to_law"] = out["controller_step_ns"] / out["law_ns"]
    out["ratio_step_to_law_and_move"] = out["controller_step_ns"] / out["law_and_move_ns"]
    out["ratio_points"] = out["controller_step_points_ns"] / out["law_points_ns"]
    out["ratio_escape"] = out["controller_step_escape_ns"] / out["law_ns"]
    out["ratio_following"] = out["controller_step_following_ns"] / out["law_ns"]
    out["ratio_escape_to_step"] = out["controller_step_escape_ns"] / out["controller_step_ns"]
    out["ratio_following_to_step"] = out["controller_step_following_ns"] / out["controller_step_ns"]
    out["keep"] = keeping.keep
    out["ratio_keep_to_escape"] = out["controller_step_keep_ns"] / out["controller_step_escape_ns"]
    out["ratio_memory_to_keep"] = out["controller_step_memory_ns"] / out["controller_step_keep_ns"]
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--number", type=int, default=10000, help="calls per round (10000)")
    parser.add_argument("--repeat", type=int, default=41, help="rounds (41)")
    parser.add_argument("--obstacles", type=int, default=20, help="sensed obstacles (20)")
    parser.add_argument("--json", action="store_true", help="print JSON")
    args = parser.parse_args(argv)
    res = run(args.number, args.repeat, args.obstacles)
    if args.json:
        print(json.dumps(res, indent=2))
        return 0
    print(
        f"Python {res['python']} on {res['machine']}, {res['cpus']} CPUs, load average "
        f"{res['load_average_1min']:.2f}; medians of {res['repeat']} rounds"
    )
    print(
        f"  lookup(step, 0.4) [diameter in the table]   {res['lookup_ns']:8.0f} ns  (budget 1000)"
    )
    print(
        f"  lookup(step, 0.35) [nearest no smaller]     {res['lookup_other_diameter_ns']:8.0f} ns"
    )
    print(f"  lookup(step) [one-robot table]              {res['lookup_single_robot_ns']:8.0f} ns")
    print(f"  (the timing loop's own cost, included above {res['loop_overhead_ns']:8.0f} ns)")
    n = res["n_obstacles"]
    print(f"  bare law: net_force over {n} obstacles        {res['law_ns']:8.0f} ns")
    print(f"  bare law + advance                          {res['law_and_move_ns']:8.0f} ns")
    print(f"  Controller.step, {n} sensed obstacles        {res['controller_step_ns']:8.0f} ns")
    print(
        f"  ratio Controller.step / bare law            {res['ratio_step_to_law']:8.2f}x "
        f"(budget 2.5x; {res['ratio_step_to_law_and_move']:.2f}x of law + advance)"
    )
    print(f"  bare law over {n} points (x, y, 0)           {res['law_points_ns']:8.0f} ns")
    print(
        f"  Controller.step, {n} points (x, y)           {res['controller_step_points_ns']:8.0f} ns"
    )
    print(f"  ratio for points (lidar hits)               {res['ratio_points']:8.2f}x")
    print(
        f"  Controller.step, escape on, normal mode     {res['controller_step_escape_ns']:8.0f} ns"
        f"  ({res['ratio_escape']:.2f}x the bare law, "
        f"{res['ratio_escape_to_step']:.2f}x the step without escape)"
    )
    print(
        f"  Controller.step, escape on, following       "
        f"{res['controller_step_following_ns']:8.0f} ns  ({res['ratio_following']:.2f}x, "
        f"{res['ratio_following_to_step']:.2f}x)"
    )
    print(
        f"  Controller.step, escape on, keep {res['keep']:.2f} m    "
        f"{res['controller_step_keep_ns']:8.0f} ns  ({res['ratio_keep_to_escape']:.2f}x the "
        f"escape's normal mode without keep)"
    )
    print(
        f"  Controller.step, the shipped entry (memory) "
        f"{res['controller_step_memory_ns']:8.0f} ns  ({res['ratio_memory_to_keep']:.2f}x the "
        f"same without its memory)"
    )
    returns = f"360 beams ({res['scan_returns']} returns)"
    print(f"  scan_to_points, {returns:27} {res['scan_to_points_360_ns']:8.0f} ns")
    return 0


if __name__ == "__main__":
    sys.exit(main())
