"""``vopf run`` and ``vopf reproduce``: argument handling around runs and the report."""

from __future__ import annotations

import argparse
import contextlib
import sys
import time
from collections.abc import Iterator
from pathlib import Path

from vopf_runtime._atomic import atomic_write_bytes
from vopf_study.optimize.distributed import connect, using
from vopf_study.reports.reproduction import summary, write_report
from vopf_study.runs.directory import RunDirError, prepare_dir
from vopf_study.runs.execute import CHECKPOINT_EVERY, resume_study, run_study
from vopf_study.runs.progress import Progress
from vopf_study.studies.config import load_study
from vopf_study.studies.parallel import cores

PAPER_STUDIES = ("paper_3_2", "paper_3_3", "paper_3_4")


def default_studies_dir() -> Path:
    """``studies/`` beside the package (a checkout or an editable install), else in the
    current folder (a regular install run from the checkout, as README's main command)."""
    beside = Path(__file__).resolve().parent.parent / "studies"
    if (beside / f"{PAPER_STUDIES[0]}.toml").is_file():
        return beside
    return Path.cwd() / "studies"


@contextlib.contextmanager
def cluster(spec: str | None) -> Iterator[None]:
    """Within the block, evaluations run on the Dask cluster ``spec`` (None: in-process)."""
    if spec is None:
        yield
        return
    with connect(spec) as client, using(client):
        yield


def _workers(args: argparse.Namespace) -> int:
    """``--workers``, or the cores this process may use; 1 with ``--dask`` (the cluster
    evaluates, in one process here)."""
    if getattr(args, "dask", None) is not None:
        return 1
    workers = getattr(args, "workers", None)
    return cores() if workers is None else int(workers)


def _progress(args: argparse.Namespace) -> Progress:
    """Bars on stderr when it is a terminal, unless ``--quiet``."""
    return Progress(quiet=bool(getattr(args, "quiet", False)))


def run_command(args: argparse.Namespace) -> int:
    with cluster(getattr(args, "dask", None)):
        return _run_command(args)


def _run_command(args: argparse.Namespace) -> int:
    resume = getattr(args, "resume", None)
    every = getattr(args, "checkpoint_every", CHECKPOINT_EVERY)
    if resume is not None:
        if args.study is not None or args.out or args.seed is not None or args.force:
            raise RunDirError(
                "run: --resume DIR takes the study file, seed and output directory from DIR; "
                "give it alone"
            )
        info = resume_study(
            resume, progress=_progress(args), checkpoint_every=every, workers=_workers(args)
        )
        if info.already_complete:
            print(f"{info.study.name}: the run in {info.path} is complete; nothing to resume "
                  f"(its outputs are in {info.path})")  # fmt: skip
            return 0
        print(
            f"{info.study.name}: run directory {info.path} resumed and complete "
            f"({info.timings['total']:.1f} s this session, seed {info.seed})"
        )
        return 0
    if args.study is None:
        raise RunDirError("run: give a study file (vopf run STUDY.toml) or --resume DIR")
    study = load_study(args.study)
    out = Path(args.out) if args.out else Path("runs") / study.name
    text = Path(args.study).read_text(encoding="utf-8")
    info = run_study(
        study, out, seed=args.seed, force=args.force, study_text=text, progress=_progress(args),
        checkpoint_every=every, workers=_workers(args),
    )  # fmt: skip
    print(
        f"{study.name}: run directory {info.path} ({info.timings['total']:.1f} s, seed {info.seed})"
    )
    return 0


def reproduce_command(args: argparse.Namespace) -> int:
    t0 = time.perf_counter()
    folder = Path(args.studies) if args.studies else default_studies_dir()
    files = [folder / f"{name}.toml" for name in PAPER_STUDIES]
    missing = [f for f in files if not f.is_file()]
    if missing:
        raise RunDirError(f"{missing[0]}: study file not found (use --studies DIR)")
    studies = [load_study(f) for f in files]  # every file checked before any work
    out = prepare_dir(args.out, force=args.force, kind="reproduction")
    infos = []
    pairs = list(zip(files, studies, strict=True))
    with _progress(args) as progress:  # its bars closed before an error message
        for f, study in progress.track(pairs, "reproduce", unit="study"):
            progress.phase(f"running {f}")
            infos.append(
                run_study(
                    study,
                    out / "runs" / study.name,
                    seed=args.seed,
                    study_text=f.read_text(encoding="utf-8"),
                    progress=progress,
                    command=list(sys.argv),
                    workers=_workers(args),
                )
            )
    (out / "figures").mkdir(exist_ok=True)
    for info in infos:
        for fig in info.figures:
            atomic_write_bytes(out / "figures" / fig.name, fig.read_bytes())
    paths = write_report(out, infos, seconds=time.perf_counter() - t0)
    for line in summary(out):
        print(line)
    print(f"reproduction: {', '.join(str(p) for p in paths)} ({time.perf_counter() - t0:.1f} s)")
    return 0
