"""Progress on a terminal for the long commands; silent in logs and pipes."""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from typing import Any, TextIO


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
