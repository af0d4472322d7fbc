"""Progress bars of the long-running commands (``reproduce``, ``compare``, ``sweep``, ``animate``).

A bar shows the count, rate and ETA on a terminal (tqdm). It is silent when the stream is
not a TTY (a pipe, a CI log) or when the user asked for ``--quiet``. The library itself
never prints: it takes a ``progress`` callback (``Callable[[int], None]``, called with the
number of units just finished) and the CLI passes one made here.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any, TextIO

Progress = Callable[[int], None]
ProgressFactory = Callable[[int], Progress]


def make_bar(total: int, desc: str, unit: str = "step", *, quiet: bool = False,
             stream: TextIO | None = None, initial: int = 0,
             mininterval: float = 0.5) -> Any:
    """A tqdm bar with rate and ETA, disabled when quiet or when ``stream`` is not a TTY.

    Parameters
    ----------
    total
        Number of units the task has.
    desc
        Label shown before the bar.
    unit
        Name of one unit (``"step"``, ``"run"``, ``"frame"``).
    quiet
        Never show the bar.
    stream
        Where the bar is drawn (default: ``sys.stderr``).
    initial
        Units already done (a resumed task).
    mininterval
        Least time between redraws [s].

    Returns
    -------
    tqdm.tqdm
        The bar; close it when the task ends.
    """
    from tqdm import tqdm

    out = sys.stderr if stream is None else stream
    shown = not quiet and bool(getattr(out, "isatty", lambda: False)())
    return tqdm(total=total, initial=initial, desc=desc, unit=unit,
                unit_scale=total >= 10_000, leave=False, disable=not shown,
                mininterval=mininterval, file=out, dynamic_ncols=True)


class ProgressBars:
    """Factory of progress callbacks for one command; closes its bars at :meth:`close`.

    Parameters
    ----------
    desc
        Label of the bars.
    unit
        Name of one unit.
    quiet
        Never show a bar.
    stream
        Where the bars are drawn (default: ``sys.stderr``).
    mininterval
        Least time between redraws [s].
    """

    def __init__(self, desc: str, unit: str = "step", *, quiet: bool = False,
                 stream: TextIO | None = None, mininterval: float = 0.5) -> None:
        self.desc = desc
        self.unit = unit
        self.quiet = quiet
        self.stream = stream
        self.mininterval = mininterval
        self._bars: list[Any] = []

    def __call__(self, total: int) -> Progress:
        """Start a bar of ``total`` units; return the callback that advances it."""
        bar = make_bar(total, self.desc, self.unit, quiet=self.quiet, stream=self.stream,
                       mininterval=self.mininterval)
        self._bars.append(bar)

        def update(n: int) -> None:
            bar.update(n)

        return update

    def close(self) -> None:
        """Close every bar this factory started."""
        for bar in self._bars:
            bar.close()
        self._bars.clear()

    def __enter__(self) -> ProgressBars:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
