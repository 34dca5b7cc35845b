"""Progress bars (tqdm) on a terminal for the long commands; silent in logs and pipes.

One :class:`Progress` is made by a command and passed down explicitly. On a
terminal (its stream's ``isatty()``, stderr by default) it draws tqdm bars with
the rate and an ETA and prints phase lines above them; when the stream is not a
terminal, or with ``quiet``, it writes nothing at all. It never writes to stdout.

- :meth:`Progress.generations` gives pymoo a per-generation callback: one bar
  per NSGA-II run, out of the generations its termination allows.
- :meth:`Progress.track` wraps a loop (the studies of ``vopf reproduce``, the
  planners of ``vopf validate``, the worlds of a loop over ir-sim worlds): one
  step per item, or ``size`` units per item.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TextIO, TypeVar

from tqdm import tqdm

T = TypeVar("T")


class Progress:
    """Bars on a terminal (``stream.isatty()``); nothing in logs and pipes or with ``quiet``."""

    def __init__(self, stream: TextIO | None = None, *, quiet: bool = False) -> None:
        self.stream = stream if stream is not None else sys.stderr
        self.quiet = quiet
        self.enabled = not quiet and bool(getattr(self.stream, "isatty", lambda: False)())
        self._generation_bars: list[tqdm[Any]] = []
        self._bars: list[tqdm[Any]] = []

    def __enter__(self) -> Progress:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def bar(self, total: float | None, desc: str, unit: str, *, initial: float = 0,
            leave: bool = False, postfix: str | None = None) -> tqdm[Any]:  # fmt: skip
        """A tqdm bar on the stream (a disabled one, which writes nothing, when off).

        :meth:`close` closes it if it is still open (an error, Ctrl-C).
        """
        bar = tqdm(
            total=total, desc=desc, unit=unit, initial=initial, leave=leave, postfix=postfix,
            file=self.stream, disable=not self.enabled, dynamic_ncols=True,
        )  # fmt: skip
        self._bars = [b for b in self._bars if not b.disable]  # the closed ones let go
        self._bars.append(bar)
        return bar

    def phase(self, text: str) -> None:
        """A line above the bars."""
        if self.enabled:
            tqdm.write(text, file=self.stream)

    def track(self, items: Sequence[T], desc: str, *, unit: str = "it",
              size: int = 1) -> Iterator[T]:  # fmt: skip
        """The ``items``, advancing a bar by ``size`` units after each one is done."""
        with self.bar(len(items) * size, desc, unit) as bar:
            for item in items:
                yield item
                bar.update(size)

    def generations(self, name: str) -> Callable[[Any], None] | None:
        """A pymoo callback (after each generation) drawing a bar per algorithm; None when off.

        A new algorithm object (the next level of a per-level run) starts a new bar;
        a resumed algorithm starts at the generation it was saved at.
        """
        if not self.enabled:
            return None
        current: list[Any] = [None, None]  # the algorithm, its bar

        def show(algo: Any) -> None:
            F = algo.pop.get("F")
            feas = algo.pop.get("CV")[:, 0] <= 0
            best = (
                f"min d {F[feas, 0].min():.3g}, min alphapath {F[feas, 1].min():.3g}"
                if feas.any()
                else "no feasible member yet"
            )
            postfix = f"{int(feas.sum())}/{len(feas)} feasible, {best}"
            if algo is not current[0]:
                if current[1] is not None:
                    current[1].close()
                total = getattr(algo.termination, "n_max_gen", None)
                bar = self.bar(total, name, "gen", initial=int(algo.n_gen) - 1, postfix=postfix)
                current[:] = [algo, bar]
                self._generation_bars.append(bar)
            bar = current[1]
            bar.set_postfix_str(postfix, refresh=False)
            bar.update(int(algo.n_gen) - bar.n)
            if bar.total is not None and bar.n >= bar.total:
                bar.close()

        return show

    def done(self) -> None:
        """Close the generation bars still open (after a run, or when it stops early)."""
        for bar in self._generation_bars:
            bar.close()
        self._generation_bars.clear()

    def close(self) -> None:
        """Close every bar still open, innermost first, so that a message after it starts
        on a clean line (``with Progress() as progress:`` does this on the way out)."""
        self.done()
        for bar in reversed(self._bars):
            bar.close()
        self._bars.clear()
