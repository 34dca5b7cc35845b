"""Matplotlib without a screen, and PNG files written atomically: shared by every figure."""

from __future__ import annotations

import io
import os
from pathlib import Path
from typing import Any

from vopf_runtime._atomic import atomic_write_bytes


def pyplot() -> Any:
    """``matplotlib.pyplot`` on the Agg backend (no display needed)."""
    # pyplot, and the choice of its backend, only for the callers that use it: the
    # study figures are drawn with matplotlib's object API and never load it
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # after use(): the backend is chosen first

    return plt


def save_png(fig: Any, path: str | os.PathLike[str], *, dpi: int = 100, close: bool = True) -> Path:
    """Render ``fig`` as PNG and write it atomically (temporary file, fsync, rename)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=dpi)
    if close:
        pyplot().close(fig)
    return atomic_write_bytes(path, buf.getvalue())
