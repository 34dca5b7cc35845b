"""Progress bars (tqdm): drawn on a terminal with the rate and an ETA; nothing in pipes or quiet."""

from __future__ import annotations

import fcntl
import io
import os
import re
import struct
import subprocess
import sys
import termios
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import Any

import numpy as np

from vopf_runtime.policy import StepPolicy
from vopf_runtime.sensing import Sensor
from vopf_study import Scene
from vopf_study.cli.main import build_parser
from vopf_study.runs.progress import Progress
from vopf_study.validation.validate import Planner, fixed_levels, validate

REPO = Path(__file__).resolve().parents[1]
# a bar with a count, the elapsed time, a numeric ETA and a numeric rate: "3/5 [00:00<00:00, 8.9gen/s"
BAR = r"(\d+)/(\d+) \[\d\d:\d\d<\d\d:\d\d, \d+(\.\d+)?{unit}/s"


class Stream(io.StringIO):
    def __init__(self, tty: bool) -> None:
        super().__init__()
        self.tty = tty

    def isatty(self) -> bool:
        return self.tty


class Pop:
    def __init__(self, n: int) -> None:
        self.F = np.column_stack([np.linspace(0.5, 1.0, n), np.linspace(2.0, 1.0, n)])
        self.CV = np.zeros((n, 1))

    def get(self, key: str) -> np.ndarray:
        return {"F": self.F, "CV": self.CV}[key]


def _algorithm(n_max_gen: int) -> SimpleNamespace:
    return SimpleNamespace(termination=SimpleNamespace(n_max_gen=n_max_gen), n_gen=0, pop=Pop(4))


def _generations(progress: Progress, algo: SimpleNamespace, start: int, stop: int) -> None:
    show = progress.generations("study d030 algorithm-1")
    assert show is not None
    _generations_with(show, algo, start, stop)


def _generations_with(show: Callable[[Any], None], algo: SimpleNamespace, start: int,
                      stop: int) -> None:  # fmt: skip
    for gen in range(start, stop + 1):
        time.sleep(0.12)  # past tqdm's least time between two draws (0.1 s)
        algo.n_gen = gen
        show(algo)


def test_generation_bar_with_rate_and_eta_on_a_terminal() -> None:
    stream = Stream(tty=True)
    _generations(Progress(stream), _algorithm(5), 1, 5)
    text = stream.getvalue()
    bars = list(re.finditer(BAR.format(unit="gen"), text))
    assert "study d030 algorithm-1" in text and bars  # tqdm skips some draws: at least one
    assert {m.group(2) for m in bars} == {"5"}  # out of the termination's n_max_gen
    assert "4/4 feasible, min d 0.5, min alphapath 1" in text


def test_a_resumed_algorithm_starts_its_bar_at_its_generation() -> None:
    stream = Stream(tty=True)
    _generations(Progress(stream), _algorithm(6), 4, 6)
    text = stream.getvalue()
    assert "3/6 [" in text and not re.search(r"\b[0-2]/6 \[", text)


def test_nothing_when_not_a_terminal_or_quiet() -> None:
    for stream, quiet in ((Stream(tty=False), False), (Stream(tty=True), True)):
        progress = Progress(stream, quiet=quiet)
        assert not progress.enabled and progress.generations("x") is None
        progress.phase("a phase")
        assert list(progress.track([1, 2, 3], "reproduce", unit="study")) == [1, 2, 3]
        progress.done()
        assert stream.getvalue() == ""


def test_track_draws_a_bar_in_units_of_size() -> None:
    stream = Stream(tty=True)
    progress = Progress(stream)
    seen = []
    for item in progress.track(["primary", "classical", "paper-fixed"], "validate", unit="scene",
                               size=20):  # fmt: skip
        time.sleep(0.12)
        seen.append(item)
    progress.phase("after the bar")
    text = stream.getvalue()
    assert seen == ["primary", "classical", "paper-fixed"]
    bars = list(re.finditer(BAR.format(unit="scene"), text))
    assert bars and {m.group(2) for m in bars} == {"60"}
    assert {int(m.group(1)) for m in bars} <= {20, 40, 60}  # a step per batch of 20 scenes
    assert text.endswith("after the bar\n")


def test_leaving_the_with_block_on_an_error_clears_the_open_bars() -> None:
    stream = Stream(tty=True)
    drawn = ""
    try:
        with Progress(stream) as progress:
            show = progress.generations("inner")
            assert show is not None
            for study in progress.track(["a", "b"], "reproduce", unit="study"):
                algo = _algorithm(10)
                _generations_with(show, algo, 1, 3)
                drawn = stream.getvalue()
                raise KeyboardInterrupt(study)
    except KeyboardInterrupt:
        pass
    cleared = stream.getvalue()[len(drawn) :]
    # both bars (inner, then outer) blanked out: the error line that follows starts clean
    assert "reproduce:" in drawn and "inner:" in drawn
    assert cleared.count("\r") >= 2 and cleared.replace("\x1b[A", "").strip() == ""  # [A: line up


def test_validate_steps_the_progress_once_per_planner_batch() -> None:
    free = Scene("free", (0.0, 0.0), (0.0, 2.0), (), reference_path_length=2.0)
    calls = []

    def progress(planners):  # type: ignore[no-untyped-def]
        calls.append([p.name for p in planners])
        yield from planners

    v = validate([free, free], Planner("primary", fixed_levels(0.6, 0.1)), robot_diameter=0.4,
                 sensor=Sensor.disc(2.0), policy=StepPolicy.constant(0.05), max_steps=200,
                 progress=progress)  # fmt: skip
    assert calls == [["primary", "classical", "paper-fixed"]]
    assert [r.planner.name for r in v.runs] == calls[0]


def test_quiet_before_or_after_the_command() -> None:
    parser = build_parser()
    assert parser.parse_args(["run", "s.toml"]).quiet is False
    assert parser.parse_args(["--quiet", "run", "s.toml"]).quiet is True
    assert parser.parse_args(["run", "s.toml", "--quiet"]).quiet is True
    assert parser.parse_args(["validate", "--quiet", "--scenes", "s.json", "--robot-diameter",
                              "0.4", "--out", "o"]).quiet is True  # fmt: skip
    assert parser.parse_args(["--quiet", "reproduce"]).quiet is True


def _run_on_a_terminal(*args: str) -> tuple[int, str, str]:
    """`vopf ARGS` with stderr on a pseudo-terminal (stdout a pipe): (status, stdout, terminal)."""
    master, slave = os.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 24, 120, 0, 0))  # 24 x 120
    # every update drawn (tqdm reads TQDM_* defaults): a rate and an ETA even on a fast run
    env = {**os.environ, "PYTHONPATH": str(REPO), "TQDM_MININTERVAL": "0"}
    proc = subprocess.Popen([sys.executable, "-m", "vopf_study.cli", *args], cwd=REPO, env=env,
                            stdout=subprocess.PIPE, stderr=slave, stdin=subprocess.DEVNULL)  # fmt: skip
    os.close(slave)
    chunks = []
    while True:
        try:
            chunk = os.read(master, 65536)
        except OSError:  # the child closed the terminal
            break
        if not chunk:
            break
        chunks.append(chunk)
    os.close(master)
    assert proc.stdout is not None
    out = proc.stdout.read().decode()
    proc.stdout.close()
    return proc.wait(), out, b"".join(chunks).decode(errors="replace")


def test_vopf_run_on_a_terminal_draws_bars_and_quiet_silences_them(tmp_path: Path) -> None:
    rc, out, term = _run_on_a_terminal("run", "studies/smoke.toml", "--out", str(tmp_path / "a"),
                                       "--workers", "1")  # fmt: skip
    assert rc == 0, term
    assert re.fullmatch(rf"smoke: run directory {re.escape(str(tmp_path / 'a'))} \(.* s, seed 7\)\n",
                        out)  # progress never on stdout  # fmt: skip
    bars = list(re.finditer(BAR.format(unit="gen"), term))
    assert bars and {m.group(2) for m in bars} == {"20"}  # smoke: n_gen = 20
    assert "smoke d050 algorithm-1" in term and "feasible" in term

    rc, out, term = _run_on_a_terminal("run", "studies/smoke.toml", "--out", str(tmp_path / "b"),
                                       "--quiet")  # fmt: skip
    assert rc == 0 and out.startswith("smoke: run directory ")
    assert term == ""

    # its robots in two worker processes: a line for the phase, no bars of their generations
    rc, out, term = _run_on_a_terminal("run", "studies/smoke.toml", "--out", str(tmp_path / "c"),
                                       "--workers", "2")  # fmt: skip
    assert rc == 0 and out.startswith("smoke: run directory "), term
    assert "smoke: robots d030, d050 in 2 processes" in term
    assert not re.search(BAR.format(unit="gen"), term)
