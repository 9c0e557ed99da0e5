"""An on-disk memo of nominal trims: a fresh process finds the trim of a condition trimmed before.

A trim is deterministic in its inputs and the code, and every ``ahv simulate``, campaign worker or
environment starts by trimming its plant; solving it costs little (~40 ms), but importing
``scipy.optimize`` for it costs ~0.3 s of every command's start (and ``scipy.linalg`` with it). So the
closed loop (:func:`ahv.sim.engine._plant_trim`) keeps each trim it solves in a small JSON file and reads it
back in later processes, bit for bit (floats are written with ``repr``, which round-trips exactly):

    <ahv cache>/trims/<ahv version>-<source hash>/<sha256 of the key>.json

``<ahv cache>`` is ``$AHV_CACHE_DIR`` or the user cache directory (:mod:`ahv._numba_cache`). The directory
name holds the hash of ahv's sources, so an edited tree never reads a trim its code did not solve; the key
holds everything else the trim depends on (the caller's: model, force model content, force table identity,
flight condition, actuator limits) and the NumPy and SciPy versions. A file that cannot be read or does not
match its key is ignored (the trim is solved again and the file rewritten). Failed trims are not stored.
Choice: ``AHV_TRIM_CACHE=0`` turns it off (a clean-room measurement, a read-only home).
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
from pathlib import Path

import numpy as np

from ahv._numba_cache import cache_base, code_key, prune
from ahv.analysis.operating_point import OperatingPoint

__all__ = ["enabled", "load", "path_for", "store"]

_PRUNED: set[Path] = set()


@functools.cache
def _code_key() -> str:
    """:func:`ahv._numba_cache.code_key`, hashed once per process (the sources do not change under it)."""
    return code_key()


def enabled() -> bool:
    """False when ``AHV_TRIM_CACHE`` is ``0``, ``off`` or ``false``."""
    return os.environ.get("AHV_TRIM_CACHE", "1").strip().lower() not in ("0", "off", "false", "no")


def _full_key(key: dict) -> dict:
    import scipy  # the package only (~5 ms); its version decides least_squares' last bits

    return {"key": key, "numpy": np.__version__, "scipy": scipy.__version__}


def _key_text(key: dict) -> str:
    """The canonical JSON of ``key`` with the library versions: what a file is named by and must hold."""
    return json.dumps(_full_key(key), sort_keys=True)


def path_for(key: dict) -> Path:
    """The file of ``key`` (a JSON-serialisable dict)."""
    return _path(_key_text(key))


def _path(text: str) -> Path:
    name = hashlib.sha256(text.encode("utf-8")).hexdigest()[:32]
    return cache_base() / "trims" / _code_key() / f"{name}.json"


def load(key: dict) -> OperatingPoint | None:
    """The stored trim of ``key``, or None (none stored, unreadable, another key, or the memo off)."""
    if not enabled():
        return None
    text = _key_text(key)
    try:
        payload = json.loads(_path(text).read_text(encoding="utf-8"))
        if json.dumps(payload["key"], sort_keys=True) != text:
            return None
        op = payload["op"]
        return OperatingPoint(
            op["model"], float(op["mach"]), float(op["altitude_m"]), np.array(op["x"], dtype=np.float64),
            np.array(op["u"], dtype=np.float64), float(op["residual"]), bool(op["converged"]), op["info"],
        )  # fmt: skip
    except (OSError, ValueError, KeyError, TypeError):
        return None


def store(key: dict, op: OperatingPoint) -> None:
    """Keep ``op`` as the trim of ``key`` (best effort: an unwritable cache only costs the next trim)."""
    if not enabled():
        return
    from ahv.fileio import atomic_write

    text = _key_text(key)
    payload = {
        "key": json.loads(text),
        "op": {
            "model": op.model, "mach": op.mach, "altitude_m": op.altitude_m, "x": op.x.tolist(),
            "u": op.u.tolist(), "residual": op.residual, "converged": op.converged, "info": op.info,
        },
    }  # fmt: skip
    path = _path(text)
    try:
        content = json.dumps(payload, sort_keys=True, default=_plain)
        atomic_write(path, lambda tmp: Path(tmp).write_text(content, encoding="utf-8"))
    except (OSError, TypeError, ValueError):
        return
    if path.parent not in _PRUNED:  # other source trees' trims, untouched for a month
        _PRUNED.add(path.parent)
        prune(path.parent)


def _plain(value):
    """JSON for NumPy scalars and arrays in a trim's ``info``."""
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")
