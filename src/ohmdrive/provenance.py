"""Where a result came from: the versions of ohmdrive and its key dependencies, the command."""

from __future__ import annotations

import platform
import shlex
from collections.abc import Sequence
from importlib import metadata

#: Distributions whose versions a report states (ohmdrive first).
KEY_DISTRIBUTIONS = ("ohmdrive", "numpy", "scipy", "control", "pandas", "numba", "matplotlib",
                     "bokeh", "pillow", "pyarrow")


def versions(names: Sequence[str] = KEY_DISTRIBUTIONS) -> dict[str, str]:
    """Installed versions of ``names`` and of Python (``"not installed"`` when missing).

    Parameters
    ----------
    names
        Distribution names, as pip knows them.

    Returns
    -------
    dict of str to str
        ``{"python": "3.11.7", "ohmdrive": "0.1.0", ...}``.
    """
    out = {"python": platform.python_version()}
    for name in names:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def command_line(argv: Sequence[str] | None) -> str:
    """The ``ohmdrive`` command line ``argv`` (arguments after the program), shell-quoted.

    Parameters
    ----------
    argv
        The arguments, or None when the call did not come from the command line.

    Returns
    -------
    str
        ``"ohmdrive simulate s.toml --out runs/a"``, or ``"(library call)"`` for None.
    """
    if argv is None:
        return "(library call)"
    return shlex.join(["ohmdrive", *argv])
