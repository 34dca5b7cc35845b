"""Scene sets that ship inside the package, reachable by name.

``barn``: 200 of the 300 static worlds of the BARN benchmark as disc
obstacles (MIT licence; ``data/README.md`` and ``data/LICENSE`` beside this
module say where they come from and how they were converted).

A name goes wherever a scene file does: ``vopf validate --scenes barn``, a
study file's ``[scene] bundled = "barn"``, :func:`load_bundled` (or
:func:`load_barn`) in Python. :func:`resolve_scenes` takes a name or a path.
"""

from __future__ import annotations

import functools
import hashlib
import os
from pathlib import Path

from vopf_study.scenes.format import Scene, SceneError, load_scenes

DATA = Path(__file__).resolve().parent / "data"

# name -> file in DATA
BUNDLED: dict[str, str] = {"barn": "barn-200.json"}


def bundled_names() -> tuple[str, ...]:
    """The names of the bundled scene sets, sorted."""
    return tuple(sorted(BUNDLED))


def _unknown(name: str) -> SceneError:
    return SceneError(
        f"unknown bundled scene set {name!r}; expected one of {list(bundled_names())}"
    )


def bundled_path(name: str) -> Path:
    """The file of the bundled scene set ``name``; :class:`SceneError` for an unknown name."""
    if name not in BUNDLED:
        raise _unknown(name)
    return DATA / BUNDLED[name]


@functools.cache
def _file_sha256(path: str, size: int, mtime_ns: int) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def file_sha256(path: str | os.PathLike[str]) -> str:
    """sha256 (hex) of a file's bytes (memoised on its size and modification time)."""
    st = os.stat(path)
    return _file_sha256(os.fspath(path), st.st_size, st.st_mtime_ns)


def bundled_sha256(name: str) -> str:
    """sha256 of the bundled scene set's file: what a study's configuration records."""
    return file_sha256(bundled_path(name))


def load_bundled(name: str) -> list[Scene]:
    """The scenes of the bundled set ``name`` (see :data:`BUNDLED`)."""
    return load_scenes(bundled_path(name))


def load_barn() -> list[Scene]:
    """The 200 bundled BARN worlds (named ``barn-NNN`` by their BARN world number), in order."""
    return load_bundled("barn")


def bundled_name_of(path: str | os.PathLike[str]) -> str | None:
    """The name of the bundled set whose file has the same bytes as ``path``, else None.

    An unreadable ``path`` is None too: the caller reports it when it reads the file.
    """
    try:
        size = os.stat(path).st_size
    except OSError:
        return None
    for name in bundled_names():
        bundled = bundled_path(name)
        try:
            if bundled.stat().st_size == size and file_sha256(bundled) == file_sha256(path):
                return name
        except OSError:
            return None
    return None


def looks_like_name(ref: str) -> bool:
    """True for a reference with no folder and no suffix (``barn``), which can only be a name."""
    return bool(ref) and os.sep not in ref and "/" not in ref and not Path(ref).suffix


def resolve_scenes(ref: str | os.PathLike[str]) -> tuple[Path, str | None]:
    """The file a scene reference means and the bundled set's name (None for a plain file).

    ``ref`` is a bundled set's name (``barn``) or a path to a ``vopf-scenes/1``
    file. A name wins over a file of the same name in the current folder. A
    reference that is neither a known name nor an existing file, and has the shape
    of a name (no folder, no suffix), raises :class:`SceneError` listing the names;
    a missing path is reported when it is read.
    """
    text = os.fspath(ref)
    if text in BUNDLED:
        return bundled_path(text), text
    if looks_like_name(text) and not Path(text).exists():
        raise SceneError(
            f"{text}: neither a bundled scene set nor a scene file; expected one of "
            f"{list(bundled_names())} or the path of a vopf-scenes/1 file"
        )
    return Path(text), None


def load_scene_ref(ref: str | os.PathLike[str]) -> list[Scene]:
    """The scenes of a bundled set's name or of a scene file (see :func:`resolve_scenes`)."""
    path, _ = resolve_scenes(ref)
    return load_scenes(path)
