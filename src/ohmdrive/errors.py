"""The one exception family of ohmdrive.

Every error that is the user's to fix (a bad scenario value, an impossible plan, an
unwritable output folder) is an :class:`OhmdriveError`. It carries the file, the key and
the message, and renders as one line: ``file: key: message``. The CLI prints that line on
stderr and exits with status 2; anything else that escapes is a bug.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path


@dataclass(eq=False)
class OhmdriveError(Exception):
    """Base class of all user-facing ohmdrive errors.

    Parameters
    ----------
    message
        What is wrong, in words a user can act on.
    key
        Dotted name of the offending input (``"fault.p"``, ``"obstacles[2].width"``), if any.
    file
        The input file the key belongs to, if any.
    """

    message: str
    key: str | None = None
    file: str | Path | None = None

    def __post_init__(self) -> None:
        super().__init__(str(self))

    def __str__(self) -> str:
        parts = [str(p) for p in (self.file, self.key) if p is not None and str(p) != ""]
        return ": ".join([*parts, self.message])

    def in_file(self, file: str | Path) -> OhmdriveError:
        """Return this error with ``file`` set (the original class and fields kept).

        Parameters
        ----------
        file
            The input file.
        """
        if self.file is None:
            self.file = file
            self.args = (str(self),)
        return self

    def under(self, prefix: str) -> OhmdriveError:
        """Return this error with its key prefixed by ``prefix`` (``"fault"`` + ``"p"``).

        Parameters
        ----------
        prefix
            Dotted key of the enclosing table.
        """
        self.key = prefix if self.key is None else f"{prefix}.{self.key}"
        self.args = (str(self),)
        return self


class ScenarioError(OhmdriveError):
    """A scenario, parameter or option value is missing, unknown, mistyped or out of range."""


class NoPathError(OhmdriveError):
    """The planner found no collision-free path; ``key`` names the blocking obstacles."""


@dataclass(eq=False)
class BlockedRoadError(NoPathError):
    """Obstacles block every route of the planner's lattice.

    Parameters
    ----------
    message, key, file
        As :class:`OhmdriveError`.
    blockers
        Indices of the obstacle boxes in the way (the planner's boxes: on a CommonRoad
        road, the message names the CommonRoad obstacles they come from).
    start, end
        The stretch of road they block [m along the planner's road, from its start: on a
        CommonRoad road, from the ego's station].
    """

    blockers: tuple[int, ...] = ()
    start: float = float("nan")
    end: float = float("nan")


class OutputError(OhmdriveError):
    """An output folder or file cannot be written."""


def require_positive(obj: object, *names: str) -> None:
    """Raise a :class:`ScenarioError` unless every field ``names`` of ``obj`` is finite > 0.

    The shared range check of the frozen parameter dataclasses (``__post_init__``).

    Parameters
    ----------
    obj
        The dataclass instance.
    *names
        Field names to check.
    """
    import math

    for name in names:
        value = getattr(obj, name)
        if isinstance(value, bool) or not isinstance(value, int | float) \
                or not math.isfinite(value) or value <= 0:
            raise ScenarioError(f"must be finite and > 0, got {value!r}", key=name)
