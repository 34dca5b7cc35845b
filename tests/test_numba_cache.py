"""numba's cache of vopf's kernels lives in a per-user folder, never in the install tree."""

from __future__ import annotations

import os
import shutil
import stat
import subprocess
import sys
import time
from pathlib import Path

import pytest

import vopf_runtime
from vopf_study.engine import _cache

REPO = Path(__file__).resolve().parents[1]

# Compile one runtime function (vopf_runtime/law.py, jitted by vopf_study/engine/law.py) and
# one of vopf_study's own kernels, with numba imported before vopf.
COMPILE = """
import numba, numpy as np
from numba.core import config
from vopf_study.engine.law import attraction
from vopf_study.optimize.algorithms import crowding_distance
assert attraction(0.0, 0.0, 1.0, 2.0, 1.0) == (1.0, 2.0)
crowding_distance(np.array([[0.0, 1.0], [1.0, 0.0], [0.5, 0.5]]))
print(config.CACHE_DIR)
"""


def _numba_files(root: Path) -> list[Path]:
    return sorted(p for p in root.rglob("*") if p.suffix in (".nbi", ".nbc"))


def test_the_folder_is_numba_cache_dir_or_the_user_cache_dir(monkeypatch, tmp_path):
    name = f"vopf-{vopf_runtime.__version__}-{_cache.fingerprint()[:16]}"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "nc"))
    assert _cache.kernel_cache_dir() == tmp_path / "nc" / name
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    import platformdirs

    assert _cache.kernel_cache_dir() == Path(platformdirs.user_cache_dir("vopf")) / name
    if sys.platform.startswith("linux"):
        monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
        assert _cache.kernel_cache_dir() == tmp_path / "xdg" / "vopf" / name


def test_the_folder_follows_the_runtime_sources(monkeypatch):
    before = _cache.kernel_cache_dir()
    monkeypatch.setattr(_cache, "fingerprint", lambda: "f" * 64)
    after = _cache.kernel_cache_dir()
    assert after.parent == before.parent and after != before
    assert after.name == f"vopf-{vopf_runtime.__version__}-{'f' * 16}"


@pytest.mark.parametrize("where", ["user-cache-dir", "NUMBA_CACHE_DIR"])
def test_numba_writes_nothing_into_a_read_only_install(tmp_path, where):
    """A copy of both packages, read-only: the kernels compile and cache outside it."""
    site = tmp_path / "site"
    for package in ("vopf_runtime", "vopf_study"):
        shutil.copytree(
            REPO / package, site / package, ignore=shutil.ignore_patterns("__pycache__")
        )
    for path in [site, *site.rglob("*")]:
        mode = path.stat().st_mode
        path.chmod(mode & ~(stat.S_IWUSR | stat.S_IWGRP | stat.S_IWOTH))
    env = {**os.environ, "PYTHONPATH": str(site)}
    env["PYTHONDONTWRITEBYTECODE"] = "1"  # Python's own .pyc are not the question here
    if where == "NUMBA_CACHE_DIR":
        cache = tmp_path / "numba-cache"
        env["NUMBA_CACHE_DIR"] = str(cache)
    else:  # the default: platformdirs' user cache dir, which XDG_CACHE_HOME moves on Linux
        if not sys.platform.startswith("linux"):
            pytest.skip("XDG_CACHE_HOME moves the user cache dir on Linux only")
        env.pop("NUMBA_CACHE_DIR", None)
        env["XDG_CACHE_HOME"] = str(tmp_path / "xdg")
        cache = tmp_path / "xdg" / "vopf"
    try:
        for _ in range(2):  # compile and save, then load from the cache
            proc = subprocess.run(
                [sys.executable, "-c", COMPILE], env=env, capture_output=True, text=True,
                cwd=tmp_path,
            )  # fmt: skip
            assert proc.returncode == 0, proc.stderr
            folder = Path(proc.stdout.strip())
            assert folder == cache / f"vopf-{vopf_runtime.__version__}-{_cache.fingerprint()[:16]}"
        assert _numba_files(site) == [], "numba wrote into the install tree"
        cached = _numba_files(folder)
        assert any("vopf_runtime" in p.parent.name and "attraction" in p.name for p in cached)
        assert any("optimize" in p.parent.name and "crowding_distance" in p.name for p in cached)
        assert (folder / "vopf-runtime-sources.sha256").read_text() == _cache.fingerprint()
    finally:
        for path in [site, *site.rglob("*")]:
            path.chmod(path.stat().st_mode | stat.S_IWUSR)


def _folder_with_kernels(root: Path, name: str, stamp: str | None) -> Path:
    folder = root / name
    (folder / "engine_0123").mkdir(parents=True)
    for f in ("kernel.rollout-150.py311.nbi", "kernel.rollout-150.py311.1.nbc"):
        (folder / "engine_0123" / f).write_bytes(b"x")
    if stamp is not None:
        (folder / "vopf-runtime-sources.sha256").write_text(stamp)
    return folder


def test_a_stamp_of_other_sources_drops_the_kernels(tmp_path):
    current = _cache.fingerprint()
    same = _folder_with_kernels(tmp_path, "vopf-a", current)
    assert _cache._stamp(same) is False and len(_numba_files(same)) == 2
    stale = _folder_with_kernels(tmp_path, "vopf-b", "0" * 64)
    assert _cache._stamp(stale) is True and _numba_files(stale) == []
    assert (stale / "vopf-runtime-sources.sha256").read_text() == current


def test_a_new_folder_prunes_folders_unused_for_a_month(tmp_path):
    old = _folder_with_kernels(tmp_path, "vopf-0.0.9-aaaa", "a" * 64)
    month = time.time() - (_cache.PRUNE_AFTER_DAYS + 1) * 86400
    os.utime(old / "vopf-runtime-sources.sha256", (month, month))
    recent = _folder_with_kernels(tmp_path, "vopf-0.0.9-bbbb", "b" * 64)
    foreign = tmp_path / "not-ours"
    foreign.mkdir()
    new = tmp_path / "vopf-0.1.0-cccc"
    new.mkdir()
    assert _cache._stamp(new) is False
    assert not old.exists() and recent.exists() and foreign.exists()
    assert (new / "vopf-runtime-sources.sha256").read_text() == _cache.fingerprint()


def test_the_process_uses_the_folder():
    from numba.core import config

    import vopf_study.engine.kernel  # decorates the kernels

    assert config.CACHE_DIR == str(_cache.configure())
    # the folder numba's locator chose for a kernel when it was decorated
    assert vopf_study.engine.kernel.rollout._cache.cache_path.startswith(config.CACHE_DIR)


def test_every_runtime_module_the_kernels_compile_is_in_the_fingerprint():
    """A change to any runtime source that vopf_study.engine.law compiles must recompile
    the kernels: each module it imports from vopf_runtime is in the fingerprint."""
    import re

    source = (Path(_cache.__file__).parent / "law.py").read_text(encoding="utf-8")
    compiled = set(re.findall(r"^from vopf_runtime import (\w+) as _", source, re.M))
    assert compiled >= {"law", "kinematics", "dwa"}
    assert {f"{m}.py" for m in compiled} <= set(_cache._SOURCES)


def test_every_intrinsic_module_the_kernels_import_is_in_the_fingerprint():
    """The kernel compiles in the intrinsics of vopf_study.engine's private modules
    (numba keys its cache on the kernel's own file): each one it imports is fingerprinted,
    and an edit of one changes the fingerprint."""
    import re

    engine = Path(_cache.__file__).parent
    source = (engine / "kernel.py").read_text(encoding="utf-8")
    imported = set(re.findall(r"^from vopf_study\.engine\.(_\w+) import", source, re.M))
    assert imported >= {"_borrow", "_simd"}
    assert {f"{m}.py" for m in imported if m != "_cache"} <= set(_cache._INTRINSICS)


def test_an_edit_of_an_intrinsic_changes_the_fingerprint(monkeypatch, tmp_path):
    engine = Path(_cache.__file__).parent
    before = _cache.fingerprint()
    real = Path.read_bytes

    def edited(self):  # type: ignore[no-untyped-def]
        data = real(self)
        return data + b"\n# edited\n" if self == engine / "_simd.py" else data

    monkeypatch.setattr(Path, "read_bytes", edited)
    assert _cache.fingerprint() != before
