"""Run directories: one study run, with everything needed to trust and reuse it.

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

import dataclasses
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, TextIO

from vopf_runtime import __version__
from vopf_runtime._atomic import atomic_write_text
from vopf_study.studies.config import Study

COMPLETE = "complete"
CHECKPOINT_EVERY = 1.0  # [s] default least time between generation checkpoints


class RunDirError(ValueError):
    """A run directory that cannot be used (exists without --force, not a run directory)."""


def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def write_json(path: Path, data: Any) -> Path:
    return atomic_write_text(path, json.dumps(data, indent=1, allow_nan=False) + "\n")


MARKER = ".vopf-output"  # written first: a folder vopf made, which --force may clear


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
    write_json(p / MARKER, {"kind": kind, "created": _now(), "package_version": __version__})
    return p


def git_commit() -> tuple[str | None, bool | None]:
    """(commit, dirty) of the source tree this package runs from, or (None, None)."""
    here = Path(__file__).resolve().parent.parent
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
    import numba
    import numpy
    import pymoo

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


class Progress:
    """Progress lines on a terminal (``stream.isatty()``); silent in logs and pipes."""

    def __init__(self, stream: TextIO | None = None) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.enabled = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = 0.0

    def phase(self, text: str) -> None:
        if self.enabled:
            print(f"\r\033[K{text}", file=self.stream, flush=True)

    def generations(self, name: str) -> Callable[[Any], None] | None:
        if not self.enabled:
            return None

        def show(algo: Any) -> None:
            now = time.monotonic()
            last_gen = algo.termination.n_max_gen if hasattr(algo.termination, "n_max_gen") else 0
            if now - self._last < 0.2 and algo.n_gen != last_gen:
                return
            self._last = now
            F = algo.pop.get("F")
            feas = algo.pop.get("CV")[:, 0] <= 0
            best = (
                f"min d {F[feas, 0].min():.4g}, min alphapath {F[feas, 1].min():.4g}"
                if (feas.any())
                else "no feasible member yet"
            )
            print(
                f"\r\033[K  {name}: generation {algo.n_gen}, {algo.evaluator.n_eval} "
                f"evaluations, {int(feas.sum())}/{len(feas)} feasible, {best}",
                end="",
                file=self.stream,
                flush=True,
            )

        return show

    def done(self) -> None:
        if self.enabled:
            print("\r\033[K", end="", file=self.stream, flush=True)


@dataclass(frozen=True)
class RunInfo:
    path: Path
    study: Study
    seed: int
    results: dict[str, Any]
    figures: tuple[Path, ...]
    timings: dict[str, float]


def write_table_of(
    path: Path, study: Study, seed: int, pareto_doc: dict[str, Any], *, created: str | None = None
) -> Path:
    """``table.json`` of a table study: its Pareto sets, chosen by ``[table] policy``."""
    from vopf_runtime.escape import Escape
    from vopf_study.cli.export import pareto_sets_of
    from vopf_study.deploy.export import export_table, write_table
    from vopf_study.validation.validate import escape_to_json

    sets = pareto_sets_of(pareto_doc)
    if study.rollout.escape:
        for entry in sets:
            entry["escape"] = escape_to_json(Escape())
    policy = str(study.table.policy)
    info = {
        "config_sha256": study.sha256(),
        "seed": seed,
        "description": f"table study {study.name!r} ({study.study.title or study.kind}), "
        f"policy {policy}: `vopf run` of its study file",
    }
    return write_table(path / "table.json", export_table(sets, policy, info, created=created))


def _created(started: str) -> str:
    """``created`` of a table: the run's first start as ``...Z``, the same in every session.

    ``SOURCE_DATE_EPOCH`` (seconds since 1970, the reproducible-builds convention)
    overrides it, so that two separate runs write byte-identical tables.
    """
    epoch = os.environ.get("SOURCE_DATE_EPOCH")
    if epoch:
        try:
            when = datetime.fromtimestamp(int(epoch), UTC)
        except (ValueError, OverflowError, OSError):
            raise ValueError(
                f"SOURCE_DATE_EPOCH must be an integer number of seconds since 1970; got {epoch!r}"
            ) from None
        return when.isoformat(timespec="seconds").replace("+00:00", "Z")
    return started.replace("+00:00", "Z")


def run_study(
    study: Study,
    out: str | os.PathLike[str],
    *,
    seed: int | None = None,
    force: bool = False,
    study_text: str | None = None,
    progress: Progress | None = None,
    command: list[str] | None = None,
    checkpoint: bool = True,
    checkpoint_every: float = CHECKPOINT_EVERY,
) -> RunInfo:
    """Run ``study`` into the run directory ``out`` (see the module docstring).

    The directory is set up first (marker, study file, configuration, ``run.json``
    with ``"completed": false``); then the study runs, saving a checkpoint after
    every generation in ``out/checkpoint/`` unless ``checkpoint`` is False, so
    that :func:`resume_study` can carry on after a kill or Ctrl-C: after the
    first generation that ends ``checkpoint_every`` seconds or more after the
    last checkpoint (0: after every generation), and after every finished part.
    """
    from vopf_study.studies.compute import scenes_of

    progress = progress or Progress()
    seed = study.study.seed if seed is None else int(seed)
    if seed < 0:
        raise ValueError(f"run: `seed` must be an integer >= 0; got {seed}")
    scenes_of(study)  # a bad scene file is refused before the run directory is made
    path = prepare_dir(out, force=force)
    started = _now()
    atomic_write_text(path / "study.toml", study_text if study_text is not None else "")
    write_json(path / "config.json", {"sha256": study.sha256(), "config": study.to_json()})
    (path / "csv").mkdir()
    (path / "figures").mkdir()
    run = {
        "study": study.name,
        "study_file": study.source,
        "study_dir": str(Path(study.base_dir).resolve()),
        "config_sha256": study.sha256(),
        "seed": seed,
        "completed": False,
        "checkpointed": bool(checkpoint),
        **environment(),
        "command": command if command is not None else list(sys.argv),
        "started": started,
        "resumed": [],
    }
    write_json(path / "run.json", run)  # last: from here on the directory can be resumed
    return _execute(study, path, seed, run, progress, checkpoint=checkpoint, every=checkpoint_every)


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
    """The run directory ``out`` and its ``run.json``, if it is a run that can be resumed."""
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
        raise RunDirError(
            f"{p}: the run is complete; nothing to resume (to run it again: "
            f"`vopf run {run.get('study_file') or 'STUDY.toml'} --out {p} --force`)"
        )
    return p, run


def resume_study(
    out: str | os.PathLike[str],
    *,
    progress: Progress | None = None,
    command: list[str] | None = None,
    checkpoint_every: float = CHECKPOINT_EVERY,
) -> RunInfo:
    """Carry on the interrupted run in ``out``: its study file and seed, from its checkpoint."""
    import tomllib

    from vopf_study.studies.config import parse_study

    path, run = read_run(out)
    progress = progress or Progress()
    where = path / "study.toml"
    try:
        data = tomllib.loads(where.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise RunDirError(f"{where}: unreadable study file ({exc})") from None
    study = parse_study(data, where=str(where), base_dir=str(run.get("study_dir") or path))
    if study.sha256() != run["config_sha256"]:
        raise RunDirError(
            f"{where}: its configuration hash {study.sha256()[:12]}... does not match "
            f"run.json's config_sha256 {str(run['config_sha256'])[:12]}...; refusing to resume"
        )
    study = dataclasses.replace(study, source=str(run.get("study_file") or where))
    run = {**run, "resumed": [*run.get("resumed", []), _now()]}
    run["resume_command"] = command if command is not None else list(sys.argv)
    return _execute(
        study, path, int(run["seed"]), run, progress,
        checkpoint=bool(run.get("checkpointed", True)), every=checkpoint_every,
    )  # fmt: skip


def _execute(
    study: Study,
    path: Path,
    seed: int,
    run: dict[str, Any],
    progress: Progress,
    *,
    checkpoint: bool,
    every: float = CHECKPOINT_EVERY,
) -> RunInfo:
    """Compute the study in the prepared directory ``path``, write its files, mark it complete."""
    t0 = time.perf_counter()
    ckdir = path / "checkpoint"
    lock = _lock(path, ckdir) if checkpoint else None
    tidy(path)  # a resumed run: what a kill left half-written (never a target file)
    try:
        return _compute_and_write(study, path, seed, run, progress, checkpoint, every, t0)
    except OSError as exc:  # a full disk: say so, and how to carry on once there is room
        progress.done()
        if not checkpoint:
            raise
        raise type(exc)(
            exc.errno,
            f"{exc.strerror or exc}; once that is fixed, resume with `vopf run --resume {path}`",
            exc.filename,
        ) from None
    except KeyboardInterrupt:
        progress.done()
        if not checkpoint:
            raise
        raise KeyboardInterrupt(
            f"checkpoint saved in {ckdir}; resume with `vopf run --resume {path}`"
        ) from None
    finally:
        if lock is not None:
            os.close(lock)


def _lock(path: Path, ckdir: Path) -> int:
    """Hold ``checkpoint/lock`` (flock) while this process runs the study; refuse a second one.

    The kernel releases the lock when the process ends, however it ends (SIGKILL too).
    """
    import fcntl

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


def _compute_and_write(
    study: Study,
    path: Path,
    seed: int,
    run: dict[str, Any],
    progress: Progress,
    checkpoint: bool,
    every: float,
    t0: float,
) -> RunInfo:
    from vopf_study.figures import study as fig
    from vopf_study.optimize.checkpoint import Checkpoint
    from vopf_study.studies import results as res_
    from vopf_study.studies.compute import run_pareto_study, run_sweep_study, scenes_of

    timings: dict[str, float] = {}
    figures: list[Path] = []
    import numpy
    import pymoo

    # a checkpoint is resumed only by the same study, seed and libraries (pickles of
    # pymoo's objects need not carry over between versions, nor give the same stream)
    identity = {"config_sha256": study.sha256(), "seed": seed, "package_version": __version__,
                "pymoo": pymoo.__version__, "numpy": numpy.__version__}  # fmt: skip
    ckdir = path / "checkpoint"  # its lock is held by _execute
    ck = Checkpoint.open(ckdir, identity, every=every) if checkpoint else Checkpoint(None)
    if ck.restored:
        progress.phase(f"{study.name}: resuming at {ck.restored}")
    with ck.interruptible():
        t = time.perf_counter()
        if study.kind == "sweep":
            sres = run_sweep_study(study, phase=progress.phase, checkpoint=ck)
            timings.update({f"compute/{k}": v for k, v in sres.timings.items()})
            results = res_.sweep_json(sres)
        else:
            pres = run_pareto_study(
                study,
                seed,
                phase=progress.phase,
                progress=progress.generations,
                checkpoint=ck,
            )
            progress.done()
            timings.update({f"compute/{k}": v for k, v in pres.timings.items()})
            results = res_.pareto_json(pres)
    timings["compute"] = time.perf_counter() - t
    results = {"seed": seed, **results}

    t = time.perf_counter()
    write_json(path / "results.json", results)
    if study.kind == "sweep":
        for cr in sres.cases:
            atomic_write_text(
                path / "csv" / f"{cr.case.label}_lambda.csv", res_.sweep_csv(cr, which="lambda")
            )
            if cr.lambda_eta is not None:
                atomic_write_text(
                    path / "csv" / f"{cr.case.label}_lambda_eta.csv",
                    res_.sweep_csv(cr, which="lambda_eta"),
                )
    else:
        pareto_doc = res_.pareto_sets_json(pres)
        write_json(path / "pareto.json", pareto_doc)
        if study.table.policy is not None:
            write_table_of(path, study, seed, pareto_doc, created=_created(run["started"]))
        for rr in pres.robots:
            for prun in (rr.algorithm1, rr.per_level, rr.grid):
                if prun is not None:
                    name = prun.method.replace("-", "_")
                    atomic_write_text(
                        path / "csv" / f"{rr.robot.label}_{name}.csv", res_.fronts_csv(prun)
                    )
    timings["write"] = time.perf_counter() - t

    t = time.perf_counter()
    progress.phase(f"{study.name}: figures")
    fdir = path / "figures"
    if study.kind == "sweep":
        scene = scenes_of(study)[0]
        cases = sres.cases
        f5 = [c for c in cases if "figure_5" in c.case.figures]
        if f5:
            figures.append(fig.save(fig.figure_5(f5, scene), fdir / "figure_5.png"))
        for c in cases:
            if "figure_3" in c.case.figures:
                figures.append(fig.save(fig.figure_3(c, scene), fdir / "figure_3.png"))
        f6 = [c for c in cases if "figure_6" in c.case.figures]
        for c in f6[:1]:
            panels = _optimum_panels(c, scene, fig)
            if not panels:  # no rollout reached the goal: nothing to draw
                continue
            figures.append(
                fig.save(
                    fig.path_figure(
                        panels,
                        f"Figure 6: robot diameter "
                        f"{c.case.robot_diameter:g} m, safety margin "
                        f"{c.case.safety_margin:g} m",
                    ),
                    fdir / "figure_6.png",
                )
            )
        f7 = [c for c in cases if "figure_7" in c.case.figures]
        panels = []
        if f7:
            panels = [
                dataclasses.replace(
                    p,
                    title=f"{c.case.robot_diameter:g} m robot, step {c.case.step_size:g} m, "
                    f"margin {c.case.safety_margin:g} m: " + p.title.split(": ", 1)[1],
                )
                for c in f7
                for p in _optimum_panels(c, scene, fig)[-1:]
            ]
        if panels:
            figures.append(
                fig.save(
                    fig.path_figure(panels, "Figure 7: other robots (lambda x eta optimum)"),
                    fdir / "figure_7.png",
                )
            )
    else:
        by_label = {rr.robot.label: rr for rr in pres.robots}
        if pres.figure_8 is not None:
            rr = by_label[pres.figure_8.robot.label]
            figures.append(fig.save(fig.figure_8(pres.figure_8, rr), fdir / "figure_8.png"))
        if study.figure_9 is not None:
            figures.append(
                fig.save(fig.figure_9(by_label[study.figure_9.robot]), fdir / "figure_9.png")
            )
        for rr in pres.robots:
            if rr.grid is not None:
                figures.append(
                    fig.save(fig.hypervolume_figure(rr), fdir / f"hypervolume_{rr.robot.label}.png")
                )
    timings["figures"] = time.perf_counter() - t
    timings["total"] = time.perf_counter() - t0

    finished = _now()
    run = {
        **run,
        "completed": True,
        "finished": finished,
        "timings": {k: round(v, 4) for k, v in timings.items()},
    }
    if run["resumed"]:
        run["timings_note"] = "timings of the last session only (the run was resumed)"
    write_json(path / "run.json", run)
    files = sorted(
        str(p.relative_to(path))
        for p in path.rglob("*")
        if p.is_file() and p.name != MARKER and "checkpoint" not in p.relative_to(path).parts
    )
    write_json(path / COMPLETE, {"finished": finished, "files": files})
    shutil.rmtree(ckdir, ignore_errors=True)  # the run is complete: nothing left to resume
    return RunInfo(path, study, seed, results, tuple(figures), timings)


def _optimum_panels(cr: Any, scene: Any, fig: Any) -> list[Any]:
    """Path panels at the lambda-only optimum and, if any, the lambda x eta optimum."""
    c = cr.case
    panels = []
    b = cr.lambda_only.best
    if b is not None:
        lam = float(cr.lambda_only.lam[b])
        panels.append(
            fig.PathPanel(
                f"(a) lambda alone: lambda* = {lam:.2f}, eta = {c.eta:g}",
                scene,
                lam,
                c.eta,
                c.step_size,
                c.robot_radius,
                c.safety_margin,
            )
        )
    if cr.lambda_eta is not None and cr.lambda_eta.best is not None:
        b = cr.lambda_eta.best
        lam, eta = float(cr.lambda_eta.lam[b]), float(cr.lambda_eta.eta[b])
        panels.append(
            fig.PathPanel(
                f"(b) lambda x eta: lambda* = {lam:.2f}, eta* = {eta:.2f}",
                scene,
                lam,
                eta,
                c.step_size,
                c.robot_radius,
                c.safety_margin,
            )
        )
    return panels
