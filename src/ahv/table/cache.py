"""The per-user cache of force tables, keyed by vehicle, options, grid, schema and version."""

from __future__ import annotations

import hashlib
import json
import math
import os
import warnings
from pathlib import Path

import numpy as np

from ahv import __version__
from ahv.errors import (
    ConfigError,
)
from ahv.forces.model import ForceModel
from ahv.table.build import build_table
from ahv.table.forcetable import SCHEMA_VERSION, ForceTable
from ahv.table.grid import N_OUT, TableGrid, resolve_grid
from ahv.table.schema import load_table


class TableCacheWarning(UserWarning):
    """A cached force-table file was unreadable or stale and is being rebuilt."""


def table_cache_key(model: ForceModel, grid: str | TableGrid = "default") -> str:
    """SHA-256 of (vehicle hash, force options, grid, schema version, ahv version): the cache identity."""
    grid = resolve_grid(grid)
    payload = {
        "vehicle_hash": model.vehicle.hash(),
        "force_options": model.options.to_dict(),
        "grid": grid.to_dict(),
        "schema_version": SCHEMA_VERSION,
        "ahv_version": __version__,
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode("utf-8")).hexdigest()


def _cache_dir(cache_dir: str | os.PathLike[str] | None) -> Path:
    from ahv._numba_cache import cache_base

    return Path(cache_dir) if cache_dir is not None else cache_base()


def table_cache_path(
    model: ForceModel, grid: str | TableGrid = "default", cache_dir: str | os.PathLike[str] | None = None
) -> Path:
    """The file :func:`cached_table` reads or writes for ``model`` over ``grid`` (it may not exist yet)."""
    return _table_path(table_cache_key(model, resolve_grid(grid)), cache_dir)


def _table_path(key: str, cache_dir: str | os.PathLike[str] | None) -> Path:
    return _cache_dir(cache_dir) / f"force_table_{key[:32]}.nc"


def cached_table(
    model: ForceModel,
    grid: str | TableGrid = "default",
    progress: bool = True,
    cache_dir: str | os.PathLike[str] | None = None,
) -> ForceTable:
    """The force table of ``model`` over ``grid``, from the cache or built (and cached) on first use.

    Parameters
    ----------
    model : ForceModel
        Vehicle and options.
    grid : str or TableGrid
        Built-in grid name or grid.
    progress : bool
        Progress bar while building.
    cache_dir : path, optional
        Cache directory; default ``$AHV_CACHE_DIR`` if set, else ``platformdirs.user_cache_dir("ahv")``.

    Returns
    -------
    ForceTable

    Notes
    -----
    The file name holds :func:`table_cache_key`, so a change of the vehicle, the options, the grid, the
    schema or the ahv version selects another file. A cached file that cannot be read, breaks the schema or
    carries another key is rebuilt with a :class:`TableCacheWarning`; it is never used silently.
    """
    grid = resolve_grid(grid)
    key = table_cache_key(model, grid)
    path = _table_path(key, cache_dir)
    opened = _OPENED.get((str(path), key))
    if opened is not None and opened[0] == _file_state(path):  # opened before, the file untouched since
        return opened[1]
    table = _open_or_build(model, grid, key, path, progress)
    if len(_OPENED) >= _OPENED_MAX:
        _OPENED.pop(next(iter(_OPENED)))
    _OPENED[(str(path), key)] = (_file_state(path), table)
    return table


_OPENED: dict[tuple[str, str], tuple[tuple[int, int] | None, ForceTable]] = {}
_OPENED_MAX = 4
"""Tables :func:`cached_table` has opened in this process, by (file, key), with the file's state then: a
script that simulates many times opens (maps and checks, ~0.2 s for the default table) the cached file
once. Choice: a handful (a process uses the first-principles and perhaps a calibrated plant's table);
memory-mapped, so they cost address space, not RAM."""


def _file_state(path: Path) -> tuple[int, int] | None:
    """(mtime in ns, size) of a file, None when it is gone: a rewritten cache file is opened again."""
    try:
        st = path.stat()
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


def _open_or_build(model: ForceModel, grid: TableGrid, key: str, path: Path, progress: bool) -> ForceTable:
    """The cached table at ``path`` (its raw copy memory-mapped), or a new one built and cached."""
    fast = path.with_suffix(".npy")
    if path.exists():
        try:
            table = _load_fast(fast, path, grid, key) if fast.exists() else None
            if table is None:
                table = load_table(path)
                if table.attrs.get("cache_key") != key:
                    raise ConfigError(f"cache_key attribute {table.attrs.get('cache_key')!r} != {key!r}")
                _save_fast(table, fast)
            return table
        except (ConfigError, OSError, ValueError) as exc:
            warnings.warn(
                f"cached force table {str(path)!r} is unusable and will be rebuilt: {exc}",
                TableCacheWarning,
                stacklevel=3,
            )
    table = build_table(model, grid, progress=progress)
    table.attrs["cache_key"] = key
    table.save(path)
    _save_fast(table, fast)
    return table


def _save_fast(table: ForceTable, fast: Path) -> None:
    """Raw copy of a cached table's data, status and choking limit beside its netCDF file (memory-mapped on
    load).

    The netCDF file stays the exchange format; reading and decompressing its ~300 MB takes ~3 s, which
    would dominate the start of every simulation, while the raw copy maps in milliseconds.
    """
    arrays = (
        (fast, table.data),
        (fast.with_suffix(".status.npy"), table.status),
        (fast.with_suffix(".choke.npy"), table.choke),
    )
    for target, array in arrays:
        tmp = target.with_name(f"{target.name}.{os.getpid()}.tmp")  # per process: workers may race here
        with open(tmp, "wb") as fh:
            np.save(fh, array)
        os.replace(tmp, target)
    meta = fast.with_suffix(".json")
    tmp = meta.with_name(f"{meta.name}.{os.getpid()}.tmp")
    tmp.write_text(json.dumps(table.attrs))
    os.replace(tmp, meta)


def _load_fast(fast: Path, source: Path, grid: TableGrid, key: str) -> ForceTable | None:
    """The table from its raw copy, or None when the copy is older than its netCDF file or mismatched."""
    meta, status_file = fast.with_suffix(".json"), fast.with_suffix(".status.npy")
    choke_file = fast.with_suffix(".choke.npy")
    if not (meta.exists() and status_file.exists() and choke_file.exists()):
        return None
    if fast.stat().st_mtime < source.stat().st_mtime:
        return None
    attrs = json.loads(meta.read_text())
    data = np.load(fast, mmap_mode="r")
    status = np.load(status_file)
    choke = np.load(choke_file)
    shapes_ok = data.shape == (grid.n_nodes, N_OUT) and status.shape == (grid.n_nodes,)
    shapes_ok = shapes_ok and choke.shape == (math.prod(grid.n[:4]),)
    if attrs.get("cache_key") != key or not shapes_ok:
        return None
    return ForceTable(grid, data, status, attrs, path=source, choke=choke)
