"""Progress bars: count, rate and ETA on a terminal; nothing off a terminal or with --quiet."""

from __future__ import annotations

import io
import time

from ohmdrive.progress import ProgressBars, make_bar


class _Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def _drive(stream: io.StringIO, quiet: bool = False) -> str:
    with ProgressBars("work", "run", quiet=quiet, stream=stream, mininterval=0.0) as bars:
        step = bars(4)
        for _ in range(4):
            time.sleep(0.01)
            step(1)
    return stream.getvalue()


def test_terminal_shows_count_rate_and_eta() -> None:
    text = _drive(_Terminal())
    assert "work" in text and "4/4" in text
    assert "run/s" in text  # the rate
    assert "<00:00" in text  # elapsed<remaining: the ETA


def test_quiet_on_a_terminal_prints_nothing() -> None:
    assert _drive(_Terminal(), quiet=True) == ""


def test_not_a_terminal_prints_nothing() -> None:
    assert _drive(io.StringIO()) == ""


def test_bar_starts_at_the_resumed_count() -> None:
    stream = _Terminal()
    bar = make_bar(10, "sweep", "run", stream=stream, initial=4, mininterval=0.0)
    bar.update(1)
    bar.close()
    assert "5/10" in stream.getvalue()
