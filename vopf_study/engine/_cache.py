"""numba's on-disk cache of vopf's kernels: outside the install tree, in step with the law.

**Where.** numba would write its cache beside the sources, into the package's
``__pycache__`` folders (``vopf_study/...`` and, for the runtime functions it
compiles, ``vopf_runtime/__pycache__``). In site-packages those folders outlive
an uninstall (pip removes only the files it installed), and a folder left with
nothing but a cache is imported as a namespace package that hides a later
editable install. So :func:`configure` points numba at a per-user folder,
before any of vopf's kernels is decorated:

    $NUMBA_CACHE_DIR/vopf-<version>-<fingerprint>/       when NUMBA_CACHE_DIR is set
    <user cache dir>/vopf-<version>-<fingerprint>/       otherwise (platformdirs, "vopf")

e.g. ``~/.cache/vopf/vopf-0.1.0-1a2b3c4d5e6f7a8b/`` on Linux. numba has a single
setting for its cache folder (``numba.core.config.CACHE_DIR``), so other numba
code compiled in the same process after vopf is imported caches there too.
Should that folder not be writable, a per-user folder in the temporary
directory serves instead.

**In step.** numba keys a cached function on its own source file only. The
kernels in :mod:`vopf_study.engine.kernel` inline functions of :mod:`vopf_runtime`
(law, sensing, escape, policy, noise, monitor, kinematics), so an edit there
would leave stale kernels in the cache; so would an edit of the numba intrinsics
the kernels compile in (:mod:`vopf_study.engine._borrow`, :mod:`vopf_study.engine._simd`).
The folder's name carries a fingerprint of those sources (and the stamp file inside it
the whole of it): an edit gives a new, empty folder.
Folders of other fingerprints left unused for :data:`PRUNE_AFTER_DAYS` days are
removed when a new folder is made.
"""

from __future__ import annotations

import contextlib
import getpass
import hashlib
import os
import shutil
import tempfile
import time
from pathlib import Path

import platformdirs
from numba.core import config

import vopf_runtime
from vopf_runtime._atomic import atomic_write_text

ENV = "NUMBA_CACHE_DIR"
_SOURCES = (
    "law.py",
    "sensing.py",
    "escape.py",
    "policy.py",
    "noise.py",
    "monitor.py",
    "memory.py",
    "kinematics.py",
    "dwa.py",
)
# vopf_study.engine modules compiled into the kernels that call them (intrinsics, cell fills)
_INTRINSICS = ("_borrow.py", "_cells.py", "_simd.py")
_STAMP = "vopf-runtime-sources.sha256"
_PREFIX = "vopf-"
PRUNE_AFTER_DAYS = 30
_NUMBA_SUFFIXES = (".nbi", ".nbc")


def fingerprint() -> str:
    """sha256 of the runtime sources the kernels inline, and of the intrinsics."""
    root = Path(vopf_runtime.__file__).parent
    h = hashlib.sha256()
    for name in _SOURCES:
        h.update(name.encode())
        h.update((root / name).read_bytes())
    engine = Path(__file__).parent
    for name in _INTRINSICS:
        h.update(name.encode())
        h.update((engine / name).read_bytes())
    return h.hexdigest()


def user_cache() -> Path:
    """vopf's per-user cache folder: ``$VOPF_CACHE_DIR`` if set, else platformdirs'."""
    given = os.environ.get("VOPF_CACHE_DIR", "")
    if given:
        return Path(given).expanduser()
    return Path(platformdirs.user_cache_dir("vopf", appauthor=False))


def cache_root() -> Path:
    """Where numba's kernels go: ``$NUMBA_CACHE_DIR`` if set, else :func:`user_cache`."""
    given = os.environ.get(ENV, "")
    if given:
        return Path(given).expanduser()
    return user_cache()


def kernel_cache_dir() -> Path:
    """The folder numba caches vopf's kernels in (see the module's docstring)."""
    return cache_root() / f"{_PREFIX}{vopf_runtime.__version__}-{fingerprint()[:16]}"


def _writable(folder: Path) -> bool:
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError:
        return False
    return True


def _fallback_dir() -> Path:
    try:
        user = getpass.getuser()
    except Exception:  # no user name (a container without one): the uid will do
        user = str(os.getuid()) if hasattr(os, "getuid") else "user"
    return Path(tempfile.gettempdir()) / f"vopf-numba-{user}" / kernel_cache_dir().name


_stamped: dict[str, bool] = {}  # folder -> whether stale kernels were dropped from it


def configure() -> Path:
    """Point numba's cache at :func:`kernel_cache_dir` and stamp it; returns the folder.

    Called at the top of every module that decorates a kernel with
    ``njit(cache=True)``, since numba picks a function's cache folder when it is
    decorated; whatever imported numba first, the setting holds from then on.
    Idempotent: only the first call for a folder touches the disk.
    """
    folder = kernel_cache_dir()
    if str(folder) not in _stamped and not _writable(folder):
        folder = _fallback_dir()
        _writable(folder)  # when even this fails numba falls back to its own choice
    if config.CACHE_DIR != str(folder):
        config.CACHE_DIR = str(folder)
    if str(folder) not in _stamped:
        _stamped[str(folder)] = _stamp(folder)
    return folder


def invalidate_stale_kernels() -> bool:
    """:func:`configure`; True if stale kernels were dropped from the folder."""
    return _stamped[str(configure())]


def _stamp(folder: Path) -> bool:
    """Check the folder's stamp: drop its kernels if it names other sources; True if dropped.

    With the fingerprint in the folder's name a mismatch needs a collision of its
    first 16 hex digits or a folder copied by hand; the stamp keeps even those
    from loading stale kernels. A new folder (no stamp) prunes old ones.
    """
    stamp = folder / _STAMP
    current = fingerprint()
    try:
        found: str | None = stamp.read_text()
    except OSError:
        found = None
    if found == current:
        with contextlib.suppress(OSError):
            os.utime(stamp)  # last used: what pruning goes by
        return False
    removed = False
    if found is not None:
        for path in folder.rglob("*"):
            if path.suffix in _NUMBA_SUFFIXES:
                try:
                    path.unlink()
                    removed = True
                except OSError:
                    pass
    try:
        atomic_write_text(stamp, current)
    except OSError:
        return removed  # an unwritable cache: numba does not write there either
    if found is None:
        _prune(folder)
        _drop_in_tree_caches()
    return removed


def _prune(keep: Path) -> None:
    """Remove sibling ``vopf-*`` cache folders whose stamp is older than PRUNE_AFTER_DAYS."""
    limit = time.time() - PRUNE_AFTER_DAYS * 86400
    for other in keep.parent.glob(f"{_PREFIX}*"):
        if other == keep or not other.is_dir():
            continue
        try:
            if (other / _STAMP).stat().st_mtime < limit:
                shutil.rmtree(other, ignore_errors=True)
        except OSError:
            pass  # no stamp: not a folder of ours to judge


def _drop_in_tree_caches() -> None:
    """Remove numba files an earlier vopf left in its own ``__pycache__`` folders."""
    for package in (Path(vopf_runtime.__file__).parent, Path(__file__).parents[1]):
        for path in package.rglob("__pycache__/*.nb[ic]"):
            with contextlib.suppress(OSError):
                path.unlink()
