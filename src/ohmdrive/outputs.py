"""Atomic output files: a reader sees the old file or the whole new one, never a part."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from ohmdrive.errors import OutputError


def ensure_writable_dir(path: str | Path) -> Path:
    """Create ``path`` if needed and check that files can be written in it.

    Parameters
    ----------
    path
        The folder.

    Raises
    ------
    OutputError
        If the folder cannot be created or written.
    """
    folder = Path(path)
    try:
        folder.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=folder, prefix=".ohmdrive-probe-"):
            pass
    except OSError as exc:
        raise OutputError(f"cannot write to this folder: {exc.strerror or exc}",
                          file=str(folder)) from None
    return folder


def check_output_target(path: str | Path) -> Path:
    """Check, without creating anything, that the folder ``path`` could be written.

    The nearest existing ancestor must be a writable folder (and ``path`` itself, if it
    exists, a folder). Call :func:`ensure_writable_dir` when the results are in hand.

    Parameters
    ----------
    path
        The folder.
    """
    folder = Path(path)
    probe = folder
    while not probe.exists():
        if probe.parent == probe:
            break
        probe = probe.parent
    if not probe.is_dir() or not os.access(probe, os.W_OK | os.X_OK):
        what = "is not a folder" if probe.exists() and not probe.is_dir() else "is not writable"
        raise OutputError(f"cannot write to this folder: {probe} {what}", file=str(folder))
    return folder


def _file_mode() -> int:
    """``0o666`` less the process umask: the mode ``open()`` would give a new file."""
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


def write_bytes_atomic(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file and an atomic rename.

    Parameters
    ----------
    path
        Target file.
    data
        Its content.
    """
    target = Path(path)
    tmp_name: str | None = None
    try:
        fd, tmp_name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                        suffix=".tmp")
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp_name, _file_mode())
        os.replace(tmp_name, target)
        tmp_name = None
    except OSError as exc:
        raise OutputError(f"cannot write file: {exc.strerror or exc}", file=str(target)) from None
    finally:
        if tmp_name is not None and os.path.exists(tmp_name):
            os.unlink(tmp_name)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically.

    Parameters
    ----------
    path
        Target file.
    text
        Its content.
    """
    write_bytes_atomic(path, text.encode("utf-8"))
