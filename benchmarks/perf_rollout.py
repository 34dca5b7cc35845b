"""Where the compiled rollout spends its time, by function: `perf record` of numba code.

perf cannot name numba's functions (they are compiled in memory, without a symbol
map), so this script asks numba's own engine where each function the rollout calls
was loaded, samples a child process that runs the rollouts, and attributes every
sample to the function whose code starts last below it. The child compiles the
kernels afresh into an empty numba cache (a minute or two: the call graph is read
from the compiled code's IR, which a cached kernel no longer has).

numba's reference counts (``NRT_incref``, ``NRT_decref``: an atomic operation each
on an array's memory handle) are compiled in the same engine and named too; they took
41 % of the samples before the rollout borrowed its arrays (vopf_study.engine._borrow,
docs/performance.md).

The workload: the rollouts of `benchmarks/barn_train_size.toml`'s setting (0.4 m
robot, disc sensing 2 m, the escape, the index) on every 5th of its 140 training
worlds, for two candidates ((lambda, eta, step) = (0.5, 0.2, 0.1) and (0.3, 0.4,
0.05)), called from Python in a loop; one thread. With ``--batch``, the training batch
of `benchmarks/bench_moves.py` instead (40 random candidates on all 140 worlds, one
`Setting.evaluate` after another; the rollouts run inside the batch's compiled loop,
whose own code counts as unresolved). With ``--noise``, the noise of
`benchmarks/barn_train_size_noise.toml`.

Needs Linux `perf` (Debian: `apt-get install linux-perf`), binutils' `nm` (each
function's extent, from its compiled object) and the right to sample a process of
the same user (`kernel.perf_event_paranoid` <= 2).

With ``--annotate N``, also the N hottest 64-byte windows of the busiest function (the
rollout), instruction by instruction, from ``objdump`` of its compiled object: where
inside the inlined loops the time goes (docs/performance.md, "Packing eight at a time").

Run: python benchmarks/perf_rollout.py [--seconds 12] [--noise] [--batch] [--annotate 12]
"""

from __future__ import annotations

import argparse
import bisect
import collections
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]

CHILD = r"""
import re, sys, time
import numpy as np
from numba.core.registry import cpu_target
from vopf_study import simulate
from vopf_study.engine import kernel
import vopf_study.engine.rollout as ro
from vopf_study.studies import compute
from vopf_study.studies.config import load_study
study = load_study(sys.argv[1])
scenes = compute.scenes_of(study)
robot = study.robots[0]
setting = compute.setting_of(study, scenes, robot, compute.spec_of(study))
calls = []
real = kernel.rollout
def grab(*args):
    calls.append(args)
    return real(*args)
batch = sys.argv[3] == "batch"
if not batch:  # the batch's compiled loop calls the kernel itself
    ro.kernel.rollout = grab
if batch:  # the training batch of benchmarks/bench_moves.py: 40 random rows, every world
    import numba
    numba.set_num_threads(1)
    steps = compute.step_levels(robot.robot_radius, study.pareto.step_levels)
    rng = np.random.default_rng(0)
    lam = rng.uniform(*study.pareto.lambda_bounds, 40)
    eta = rng.uniform(*study.pareto.eta_bounds, 40)
    X = np.column_stack([lam, eta, steps[rng.integers(0, steps.size, 40)]])
    setting.evaluate(X)
for s in scenes[::5] if not batch else ():
    for lam, eta, step in ((0.5, 0.2, 0.1), (0.3, 0.4, 0.05)):
        simulate(s.start, s.goal, s.obstacles, lam, eta, step, robot_radius=robot.robot_radius,
                 sensor=setting.sensor, escape=setting.escape, keep=setting.keep,
                 noise=setting.noise, max_steps=600)
import subprocess, tempfile
from numba.core.registry import CPUDispatcher
engine = cpu_target.target_context.codegen()._engine._ee
dispatchers = [real]  # and every jitted function its code refers to, through the globals
for d in dispatchers:
    for o in list(d.py_func.__globals__.values()):
        if isinstance(o, CPUDispatcher) and all(o is not e for e in dispatchers):
            dispatchers.append(o)
seen = set()
keep = sys.argv[4]  # where each function's object stays, for --annotate
for d in dispatchers:
    for cres in d.overloads.values():
        name = cres.fndesc.llvm_func_name
        if name in seen:
            continue
        seen.add(name)
        obj = f"{keep}/{len(seen)}.o"
        with open(obj, "wb") as f:
            f.write(cres.library._get_compiled_object())
        out = subprocess.run(["nm", "-S", "--defined-only", obj], capture_output=True,
                             text=True).stdout
        for line in out.splitlines():  # offset size type name: the function's extent
            p = line.split()
            if len(p) == 4 and p[2] in "tT" and p[3] == name:
                print("FN", hex(engine.get_function_address(name)), int(p[1], 16), name, obj,
                      int(p[0], 16), flush=True)
for name in ("NRT_incref", "NRT_decref"):  # numba's reference counts, compiled in the engine
    address = engine.get_function_address(name)
    if address:
        print("FN", hex(address), 32, name, "-", 0, flush=True)
print("READY", flush=True)
end = time.time() + float(sys.argv[2])
while time.time() < end:
    if batch:
        setting.evaluate(X)
    for args in calls:
        real(*args)
"""


def readable(symbol: str) -> str:
    """``vopf_runtime.escape.steer`` from numba's mangled name."""
    if symbol.startswith("NRT_"):
        return f"{symbol} (numba's reference count: an atomic operation)"
    s, parts = symbol[3:], []
    while s and s[0].isdigit():
        digits = re.match(r"\d+", s)
        assert digits is not None
        n = int(digits.group(0))
        parts.append(s[len(digits.group(0)) : len(digits.group(0)) + n])
        s = s[len(digits.group(0)) + n :]
    return ".".join(parts) or symbol[:60]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=12.0, help="how long to sample [s]")
    parser.add_argument("--noise", action="store_true", help="the noisy training setting")
    parser.add_argument(
        "--batch",
        action="store_true",
        help="the training batch (Setting.evaluate) instead of single rollouts",
    )
    parser.add_argument(
        "--annotate",
        type=int,
        default=0,
        metavar="N",
        help="also list the N hottest 64-byte windows of the busiest function, instruction "
        "by instruction (objdump of its compiled object)",
    )
    args = parser.parse_args()
    for tool, package in (("perf", "linux-perf"), ("nm", "binutils"), ("objdump", "binutils")):
        if shutil.which(tool) is None:
            raise SystemExit(f"perf_rollout: needs `{tool}` on PATH (Debian: {package})")
    study = REPO / "benchmarks" / ("barn_train_size_noise.toml" if args.noise
                                   else "barn_train_size.toml")  # fmt: skip
    cache = tempfile.TemporaryDirectory()
    objects = tempfile.TemporaryDirectory()
    env = dict(os.environ, PYTHONPATH=str(REPO), NUMBA_NUM_THREADS="1", NUMBA_CACHE_DIR=cache.name)
    child = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(study), str(args.seconds + 30.0),
         "batch" if args.batch else "single", objects.name],
        stdout=subprocess.PIPE, text=True, env=env,
    )  # fmt: skip
    assert child.stdout is not None
    functions: list[tuple[int, int, str]] = []
    where: dict[int, tuple[str, int]] = {}  # function start: its object and offset there
    for line in child.stdout:
        if line.startswith("READY"):
            break
        if line.startswith("FN "):
            _, address, size, name, obj, offset = line.split()
            functions.append((int(address, 16), int(size), readable(name)))
            where[int(address, 16)] = (obj, int(offset))
    time.sleep(1.0)  # past the first calls
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "perf.data"
        subprocess.run(["perf", "record", "-q", "-F", "4000", "-o", str(data), "-p",
                        str(child.pid), "--", "sleep", str(args.seconds)],
                       check=True, capture_output=True)  # fmt: skip
        child.kill()
        child.wait()
        script = subprocess.run(["perf", "script", "-i", str(data), "-F", "ip,sym"],
                                check=True, capture_output=True, text=True).stdout  # fmt: skip
    cache.cleanup()
    functions.sort()
    starts = [a for a, _, _ in functions]
    counts: collections.Counter[str] = collections.Counter()
    at_ip: collections.Counter[int] = collections.Counter()  # samples per compiled address
    total = 0
    for line in script.splitlines():
        fields = line.split()
        if not fields:
            continue
        ip = int(fields[0], 16)
        total += 1
        i = bisect.bisect_right(starts, ip) - 1
        if i >= 0 and ip - starts[i] < functions[i][1]:  # inside a compiled function
            counts[functions[i][2]] += 1
            at_ip[ip] += 1
        else:
            known = len(fields) > 1 and fields[1] != "[unknown]"
            counts[fields[1] if known else "(unresolved: other jitted code)"] += 1
    print(f"{total} samples at 4 kHz over {args.seconds:g} s, {study.name}, one thread\n")
    print("| share | function |")
    print("|---:|---|")
    for name, n in counts.most_common(15):
        print(f"| {100.0 * n / total:.1f} % | `{name}` |")
    if args.annotate > 0:
        annotate(functions, where, at_ip, total, args.annotate)
    objects.cleanup()


def annotate(functions, where, at_ip, total, n_windows):  # type: ignore[no-untyped-def]
    """The busiest compiled function's hottest 64-byte windows, with each instruction's
    samples (objdump of the object the child kept)."""
    busiest = collections.Counter()
    for ip, n in at_ip.items():
        i = bisect.bisect_right([a for a, _, _ in functions], ip) - 1
        busiest[functions[i][0]] += n
    start, _ = busiest.most_common(1)[0]
    size, name = next((sz, nm) for a, sz, nm in functions if a == start)
    obj, offset = where[start]
    listing = subprocess.run(["objdump", "-d", "--no-show-raw-insn", obj], check=True,
                             capture_output=True, text=True).stdout  # fmt: skip
    code: dict[int, str] = {}
    for line in listing.splitlines():
        head, _, text = line.partition(":")
        if text and re.fullmatch(r"\s*[0-9a-f]+", head):
            code[int(head, 16)] = " ".join(text.split())
    own = {ip - start + offset: n for ip, n in at_ip.items() if start <= ip < start + size}
    windows: collections.Counter[int] = collections.Counter()
    for address, n in own.items():
        windows[address // 64 * 64] += n
    print(
        f"\n`{name}`: {100.0 * sum(own.values()) / total:.1f} % of the samples; "
        f"its {n_windows} hottest 64-byte windows (offsets in its object):"
    )
    for window, n in windows.most_common(n_windows):
        print(f"\n{100.0 * n / total:.1f} % at {window:#x}")
        for address in sorted(a for a in code if window <= a < window + 64):
            print(f"  {own.get(address, 0):6d}  {address:#8x}  {code[address][:80]}")


if __name__ == "__main__":
    main()
