"""Run directories: one study run, with everything needed to trust and reuse it.

This module owns the directory itself (its marker, ``run.json``, the lock, the
clean-up after a kill); :mod:`vopf_study.runs.execute` fills it.

Layout of a run directory (docs/studies.md)::

    study.toml      the study file as given
    config.json     the resolved configuration (every default filled in) and its sha256
    run.json        seed, package and library versions, git commit, command, times, timings,
                    ``"completed": false`` until the run finished (then true)
    results.json    the results (the study's part of reproduction.json, and more)
    pareto.json     Pareto studies: Algorithm 1's Pareto set per robot and step size
    csv/            sweeps and Pareto sets as CSV
    figures/        PNG figures
    checkpoint/     while running: state.pkl, the study's state after the last generation
                    (``vopf run --resume DIR`` carries on from it); removed when complete
    complete        written last: the run finished and every file above is whole
    .vopf-output    written first: vopf made this folder (``--force`` may clear it)

Every file is written atomically. An existing directory is refused unless
``force``; even then only an empty directory or one that vopf made (holding
``.vopf-output``, finished or not) is cleared, never another folder.
"""

from __future__ import annotations

import fcntl
import json
import os
import platform
import shutil
import subprocess
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numba
import numpy
import pymoo

from vopf_runtime import __version__
from vopf_runtime._atomic import atomic_write_text
from vopf_study.studies.config import Study

COMPLETE = "complete"
MARKER = ".vopf-output"  # written first: a folder vopf made, which --force may clear


class RunDirError(ValueError):
    """A run directory that cannot be used (exists without --force, not a run directory)."""


def now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def write_json(path: Path, data: Any) -> Path:
    return atomic_write_text(path, json.dumps(data, indent=1, allow_nan=False) + "\n")


def _strip_seconds(x: Any) -> Any:
    if isinstance(x, dict):
        return {k: _strip_seconds(v) for k, v in x.items() if k != "seconds"}
    if isinstance(x, list):
        return [_strip_seconds(v) for v in x]
    return x


def reproducible_content(run_dir: str | os.PathLike[str]) -> dict[str, bytes]:
    """Every file of a finished run that must not depend on interruptions or timing.

    All files but ``run.json``, ``complete`` and the marker, byte for byte, and
    ``results.json`` without its ``seconds`` entries: what a resumed run must
    share with an uninterrupted one of the same study and seed.
    """
    root = Path(run_dir)
    volatile = {"run.json", COMPLETE, MARKER, "results.json"}
    files = {
        str(p.relative_to(root)): p.read_bytes()
        for p in sorted(root.rglob("*"))
        if p.is_file() and p.name not in volatile
    }
    results = json.loads((root / "results.json").read_text())
    files["results.json minus seconds"] = json.dumps(_strip_seconds(results)).encode()
    return files


def prepare_dir(path: str | os.PathLike[str], *, force: bool, kind: str = "run") -> Path:
    """Create ``path`` with its :data:`MARKER`; refuse an existing one unless ``force``.

    With ``force``, an existing directory is cleared only if it is empty or holds
    the marker (a vopf output, finished or not); any other folder is refused.
    """
    p = Path(path)
    if p.exists() or p.is_symlink():
        if not p.is_dir():
            raise RunDirError(f"{p}: exists and is not a directory")
        entries = list(p.iterdir())
        if not force:
            raise RunDirError(f"{p}: directory exists; use --force to replace it")
        if entries and not (p / MARKER).exists():
            raise RunDirError(
                f"{p}: not a vopf output directory (no {MARKER}); refusing to clear it even "
                "with --force"
            )
        for e in entries:
            if e.is_dir() and not e.is_symlink():
                shutil.rmtree(e)
            else:
                e.unlink()
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunDirError(
            f"{p}: cannot create the output directory: {exc.strerror or exc}; expected a path "
            "where a folder can be made"
        ) from None
    write_json(p / MARKER, {"kind": kind, "created": now(), "package_version": __version__})
    return p


def tidy(path: Path) -> list[Path]:
    """Remove the temporary files that a killed atomic write left in ``path`` (``.NAME.*.tmp``)."""
    stray = [p for p in path.rglob(".*.tmp") if p.is_file()]
    for p in stray:
        try:
            p.unlink()
        except OSError:
            pass
    return stray


def read_run(out: str | os.PathLike[str]) -> tuple[Path, dict[str, Any]]:
    """The run directory ``out`` and its ``run.json``, if it is a run that can be resumed.

    A complete run is returned as it is (``run["completed"]`` is true), after the
    clean-up that a kill between its last two writes may have left undone.
    """
    p = Path(out)
    if not p.is_dir():
        raise RunDirError(f"{p}: no such run directory; nothing to resume")
    if not (p / MARKER).is_file():
        raise RunDirError(f"{p}: not a vopf run directory (no {MARKER}); refusing to resume it")
    if not (p / "run.json").is_file():
        raise RunDirError(
            f"{p}: the run stopped before it was set up (no run.json); start it again with "
            f"`vopf run STUDY.toml --out {p} --force`"
        )
    try:
        run = json.loads((p / "run.json").read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise RunDirError(f"{p / 'run.json'}: unreadable ({exc})") from None
    needed = ("study", "config_sha256", "seed", "completed", "started")
    if not isinstance(run, dict) or any(k not in run for k in needed):
        raise RunDirError(
            f"{p / 'run.json'}: not the record of a `vopf run` (expected the keys "
            f"{', '.join(needed)})"
        )
    if run["completed"] or (p / COMPLETE).exists():
        if (p / COMPLETE).exists():  # killed between `complete` and the clean-up: finish it
            shutil.rmtree(p / "checkpoint", ignore_errors=True)
            tidy(p)
        run = {**run, "completed": True}
    return p, run


def lock_run(path: Path, ckdir: Path) -> int:
    """Hold ``checkpoint/lock`` (flock) while this process runs the study; refuse a second one.

    The kernel releases the lock when the process ends, however it ends (SIGKILL too).
    """
    ckdir.mkdir(exist_ok=True)
    fd = os.open(ckdir / "lock", os.O_RDWR | os.O_CREAT, 0o644)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise RunDirError(
            f"{path}: another vopf process is running this study (it holds checkpoint/lock); "
            "wait for it to finish or stop it first"
        ) from None
    return fd


@dataclass(frozen=True)
class RunInfo:
    """A finished run: its directory, study, seed, results, figure files and timings [s]."""

    path: Path
    study: Study
    seed: int
    results: dict[str, Any]
    figures: tuple[Path, ...]
    timings: dict[str, float]
    already_complete: bool = False  # a resume found the run complete and did nothing


def git_commit() -> tuple[str | None, bool | None]:
    """(commit, dirty) of the source tree this package runs from, or (None, None)."""
    here = Path(__file__).resolve().parents[2]
    try:
        head = subprocess.run(
            ["git", "-C", str(here), "rev-parse", "HEAD"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout.strip()
        status = subprocess.run(
            ["git", "-C", str(here), "status", "--porcelain", "--untracked-files=no"],
            capture_output=True,
            text=True,
            timeout=10,
            check=True,
        ).stdout
    except (OSError, subprocess.SubprocessError):
        return None, None
    return head or None, bool(status.strip())


def environment() -> dict[str, Any]:
    commit, dirty = git_commit()
    return {
        "package_version": __version__,
        "git_commit": commit,
        "git_dirty": dirty,
        "python": platform.python_version(),
        "numpy": numpy.__version__,
        "numba": numba.__version__,
        "pymoo": pymoo.__version__,
        "numba_threads": int(numba.get_num_threads()),
        "platform": platform.platform(),
    }
