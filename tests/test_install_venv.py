"""README's two set-up commands in one fresh virtual environment: a regular install that
compiles kernels, then an editable install over it, and `vopf` still works.

numba used to cache the kernels in the packages' ``__pycache__`` folders; pip's
uninstall left those folders in site-packages holding nothing but the cache, and
Python imported them as namespace packages that hid the editable install
(``ImportError: cannot import name '__version__' from 'vopf_runtime' (unknown
location)``). The second install here has the ``study`` extra only: the bug is
about what the first leaves behind, and the other extras would only add minutes.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

import vopf_runtime

REPO = Path(__file__).resolve().parents[1]
IGNORE = shutil.ignore_patterns(
    ".git", "__pycache__", "build", "dist", "*.egg-info", ".*_cache", ".hypothesis",
    "runs", "reproduction", "*.nbi", "*.nbc",
)  # fmt: skip


def _run(args: list[str], *, cwd: Path, env: dict[str, str], timeout: float = 600) -> str:
    proc = subprocess.run(
        args, cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout, check=False
    )
    assert proc.returncode == 0, f"{' '.join(args)} failed:\n{proc.stdout}\n{proc.stderr}"
    return proc.stdout


def _numba_files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.suffix in (".nbi", ".nbc"))


@pytest.mark.slow
def test_regular_then_editable_install_in_one_venv(tmp_path: Path) -> None:
    t0 = time.perf_counter()
    src = tmp_path / "vopf"
    shutil.copytree(REPO, src, ignore=IGNORE)
    venv = tmp_path / "venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, timeout=300)
    bindir = venv / ("Scripts" if os.name == "nt" else "bin")
    python, vopf = bindir / "python", bindir / "vopf"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "NUMBA_CACHE_DIR")}
    env["VIRTUAL_ENV"] = str(venv)
    env["PATH"] = f"{bindir}{os.pathsep}{env.get('PATH', '')}"
    env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")  # the user cache dir, on Linux
    env["PIP_DISABLE_PIP_VERSION_CHECK"] = "1"
    work = tmp_path / "work"  # not the source tree: nothing may be imported from there
    work.mkdir()

    _run([str(python), "-m", "pip", "install", "-q", ".[study]"], cwd=src, env=env)
    site = Path(
        _run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
             cwd=work, env=env).strip()
    )  # fmt: skip
    assert (site / "vopf_runtime" / "__init__.py").is_file()
    out = _run([str(vopf), "sweep", "--n-lambda", "5", "--diameter", "0.4"], cwd=work, env=env)
    assert "lambda*" in out  # compiled (or loaded) the rollout and objective kernels
    assert _numba_files(site / "vopf_runtime") == [] and _numba_files(site / "vopf_study") == []
    if sys.platform.startswith("linux"):
        assert _numba_files(tmp_path / "xdg" / "vopf"), "no kernel cached in the user cache dir"
    # the bundled BARN worlds are package data of a regular install
    _run([str(python), "-c", "import vopf_study; assert len(vopf_study.load_barn()) == 200"],
         cwd=work, env=env)  # fmt: skip

    _run([str(python), "-m", "pip", "install", "-q", "-e", ".[study]"], cwd=src, env=env)
    version = _run([str(vopf), "--version"], cwd=work, env=env)
    assert version.strip() == f"vopf {vopf_runtime.__version__}"
    where = _run([str(python), "-c", "import vopf_runtime; print(vopf_runtime.__file__)"],
                 cwd=work, env=env)  # fmt: skip
    assert Path(where.strip()).resolve().is_relative_to(src.resolve())
    assert not (site / "vopf_runtime").exists() and not (site / "vopf_study").exists()
    print(f"venv install sequence: {time.perf_counter() - t0:.0f} s")
