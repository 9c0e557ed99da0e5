"""ahv's own numba cache directory, set when ``ahv`` is imported (before any kernel is compiled).

numba's ``cache=True`` notices edits of a function's own file only, not of the kernels it calls from other
modules, and by default writes its cache beside the sources. So ``ahv`` keeps its compiled kernels in a
directory of its own, keyed by everything that decides the machine code: ahv's version, the hash of its
source files and numba's version::

    <user cache>/ahv/numba/<ahv version>-<source hash>-numba<version>/

``<user cache>`` is ``$AHV_CACHE_DIR`` if set (the force tables' cache too), else
``platformdirs.user_cache_dir``. ``python dev.py run``, ``python dev.py test`` and the bare ``ahv`` command
therefore share one cache, and an edited source tree can never be served stale code. ``NUMBA_CACHE_DIR``
still wins when set. Directories of other keys untouched for :data:`PRUNE_AFTER_DAYS` are removed.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import sys
import time
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path

__all__ = ["PRUNE_AFTER_DAYS", "cache_base", "cache_dir", "code_key", "configure", "prune", "source_hash"]

PRUNE_AFTER_DAYS = 30
"""Cache directories of other keys not modified for this long are removed (choice: a month of other
versions or branches stays compiled; each directory holds a few tens of MB)."""


def source_hash() -> str:
    """SHA-256 (first 16 hex digits) of the package's Python sources, paths included (~10 ms)."""
    root = Path(__file__).resolve().parent
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()[:16]


def cache_base() -> Path:
    """ahv's cache root: ``$AHV_CACHE_DIR`` if set, else ``platformdirs.user_cache_dir("ahv")``."""
    env = os.environ.get("AHV_CACHE_DIR")
    if env:
        return Path(env)
    import platformdirs

    return Path(platformdirs.user_cache_dir("ahv"))


def code_key() -> str:
    """``<ahv version>-<source hash>``: what names the caches of things the code computes."""
    from ahv import __version__

    return f"{__version__}-{source_hash()}"


def cache_dir() -> Path:
    """The numba cache directory of this ``ahv`` (module docstring)."""
    try:
        numba_version = version("numba")
    except PackageNotFoundError:  # pragma: no cover - numba is a dependency
        numba_version = "unknown"
    return cache_base() / "numba" / f"{code_key()}-numba{numba_version}"


def prune(current: Path) -> None:
    """Remove the sibling key directories of ``current`` not modified for :data:`PRUNE_AFTER_DAYS`."""
    cutoff = time.time() - PRUNE_AFTER_DAYS * 86_400
    try:
        siblings = [p for p in current.parent.iterdir() if p.is_dir() and p != current]
    except OSError:
        return
    for old in siblings:
        try:
            if old.stat().st_mtime < cutoff:
                shutil.rmtree(old, ignore_errors=True)
        except OSError:
            continue


def configure() -> str:
    """Point numba at :func:`cache_dir` unless ``NUMBA_CACHE_DIR`` is set; returns the directory in use.

    Sets ``NUMBA_CACHE_DIR`` in the environment (processes ``ahv`` starts inherit it: campaign workers, the
    CLI's subprocesses), and numba's configuration if numba was imported first.
    """
    chosen = os.environ.get("NUMBA_CACHE_DIR")
    if chosen:
        return chosen
    try:
        path = cache_dir()
        path.mkdir(parents=True, exist_ok=True)
    except OSError:  # an unwritable cache location: numba's default (beside the sources)
        return ""
    prune(path)
    try:
        os.utime(path)  # in use: another version's pruning keeps it
    except OSError:
        pass
    os.environ["NUMBA_CACHE_DIR"] = str(path)
    config = sys.modules.get("numba.core.config")
    if config is not None:
        config.CACHE_DIR = str(path)
    return str(path)
