"""Atomic file writes: a crash or an interrupt never leaves a half-written output file."""

from __future__ import annotations

import os
import tempfile
from collections.abc import Callable
from pathlib import Path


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
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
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
