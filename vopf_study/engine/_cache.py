"""Keep numba's on-disk cache of the kernels in step with the runtime's law.

numba keys a cached function on its own source file only. The kernels in
:mod:`vopf_study.engine.kernel` inline functions of :mod:`vopf_runtime` (law, sensing,
escape), so an edit there would leave stale kernels in the cache. At import,
this module fingerprints those sources and, when the fingerprint changed since
the cache was written, removes vopf_study's cached kernels so they recompile.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

import vopf_runtime
from vopf_runtime._atomic import atomic_write_text

_SOURCES = ("law.py", "sensing.py", "escape.py", "policy.py", "noise.py")
_STAMP = "vopf-runtime-sources.sha256"


def fingerprint() -> str:
    root = Path(vopf_runtime.__file__).parent
    h = hashlib.sha256()
    for name in _SOURCES:
        h.update(name.encode())
        h.update((root / name).read_bytes())
    return h.hexdigest()


def invalidate_stale_kernels() -> bool:
    """Remove vopf_study's cached kernels if the runtime's sources changed; True if removed."""
    cache = Path(__file__).parent / "__pycache__"
    stamp = cache / _STAMP
    current = fingerprint()
    try:
        if stamp.read_text() == current:
            return False
    except OSError:
        pass
    removed = False
    for path in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
        try:
            path.unlink()
            removed = True
        except OSError:
            pass
    try:
        cache.mkdir(exist_ok=True)
        atomic_write_text(stamp, current)
    except OSError:
        pass  # a read-only install: its sources cannot change under it either
    return removed
