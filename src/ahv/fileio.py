"""Output files: writable directories checked with a clear error, and atomic writes (a crash or an interrupt
never leaves a half-written output file)."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

from ahv.errors import OutputPathError


def ensure_dir(directory: str | os.PathLike[str], what: str = "output directory") -> Path:
    """Create ``directory`` (and its parents) if needed and check that files can be written in it.

    Raises
    ------
    OutputPathError
        When it cannot be created or is not writable; the message names the path and the reason, e.g.
        ``cannot use /proc/x as the output directory: No such file or directory``.
    """
    path = Path(directory)
    try:
        path.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise OutputPathError(
            f"cannot use {path} as the {what}: {exc.strerror or exc} (give a writable directory)"
        ) from None
    if not os.access(path, os.W_OK | os.X_OK):
        raise OutputPathError(f"cannot use {path} as the {what}: not writable (give a writable directory)")
    return path


def atomic_write(path: str | os.PathLike[str], write: Callable[[str], None], *, fsync: bool = False) -> Path:
    """Call ``write(tmp)`` on a temporary file beside ``path``, then move it over ``path`` (``os.replace``).

    Parameters
    ----------
    path : path-like
        Target file; its directory is created if missing.
    write : callable
        Writes the complete content to the temporary path it receives.
    fsync : bool
        Flush the temporary file to disk before the rename (durability across a power loss).

    Returns
    -------
    Path
        ``path``. An existing file keeps its permission bits; a new one gets the umask's default. On any
        exception the temporary file is removed and the target is untouched.

    Raises
    ------
    OutputPathError
        When the directory cannot be created or written (:func:`ensure_dir`).
    """
    path = Path(path)
    ensure_dir(path.parent, f"directory of {path.name}")
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    except OSError as exc:
        raise OutputPathError(f"cannot write {path}: {exc.strerror or exc}") from None
    os.close(fd)
    try:
        write(tmp)
        if fsync:
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        mask = os.umask(0o022)
        os.umask(mask)
        os.chmod(tmp, path.stat().st_mode & 0o777 if path.exists() else 0o666 & ~mask)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return path


def save_figure(fig: Any, path: str | os.PathLike[str], dpi: int = 100) -> Path:
    """Write a matplotlib figure as PNG through :func:`atomic_write` (never a half-written file), then clear
    it (its memory is released). Returns ``path``."""

    def write(tmp: str) -> None:
        fig.savefig(tmp, dpi=dpi, format="png")

    try:
        return atomic_write(path, write)
    finally:
        fig.clear()
