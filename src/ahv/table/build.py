"""Building the force table from the first-principles model: a parallel compiled loop over the nodes."""

from __future__ import annotations

import json
import math
import time
import warnings
from datetime import UTC, datetime

import numba
import numpy as np

from ahv import __version__
from ahv._jit import kernel
from ahv.atmosphere import speed_of_sound_kernel
from ahv.errors import (
    OK,
    ConfigError,
)
from ahv.forces.model import ForceModel, forces_kernel
from ahv.provenance import git_revision
from ahv.table.forcetable import DEFAULT_SOURCE, SCHEMA_VERSION, ForceTable
from ahv.table.grid import N_AXES, N_OUT, TableGrid, resolve_grid
from ahv.units import DEG


@kernel(parallel=True)
def _build_chunk(first, count, start, step, n, p, out, status):
    """Evaluate :func:`forces_kernel` at flat nodes ``first .. first + count - 1`` (C order) in parallel."""
    no_diag = np.empty(0)
    for k in numba.prange(count):
        rem = first + k
        i6 = rem % n[6]
        rem //= n[6]
        i5 = rem % n[5]
        rem //= n[5]
        i4 = rem % n[4]
        rem //= n[4]
        i3 = rem % n[3]
        rem //= n[3]
        i2 = rem % n[2]
        rem //= n[2]
        i1 = rem % n[1]
        i0 = rem // n[1]
        h = start[0] + i0 * step[0]
        v = (start[1] + i1 * step[1]) * speed_of_sound_kernel(h)
        lift, drag, moment, thrust, n_f, n_a, st = forces_kernel(
            h,
            v,
            (start[2] + i2 * step[2]) * DEG,
            start[3] + i3 * step[3],
            start[4] + i4 * step[4],
            (start[5] + i5 * step[5]) * DEG,
            start[6] + i6 * step[6],
            p,
            no_diag,
        )
        flat = first + k
        out[flat, 0] = lift
        out[flat, 1] = drag
        out[flat, 2] = moment
        out[flat, 3] = thrust
        out[flat, 4] = n_f
        out[flat, 5] = n_a
        status[flat] = st


def _provenance(model: ForceModel, grid: TableGrid, source: str) -> dict[str, str]:
    vehicle = model.vehicle
    toml = vehicle.to_toml_string() if hasattr(vehicle, "to_toml_string") else ""
    return {
        "source": source,
        "ahv_version": __version__,
        "git_revision": git_revision(),
        "vehicle_hash": vehicle.hash(),
        "vehicle_toml": toml,
        "force_options": json.dumps(model.options.to_dict(), sort_keys=True),
        "grid": json.dumps(grid.to_dict()),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
        "schema_version": SCHEMA_VERSION,
    }


def build_table(
    model: ForceModel,
    grid: str | TableGrid = "default",
    progress: bool = True,
    source: str = DEFAULT_SOURCE,
) -> ForceTable:
    """Evaluate the force model at every node of ``grid`` (parallel numba loop) and return the table.

    Parameters
    ----------
    model : ForceModel
        The vehicle and options to tabulate.
    grid : str or TableGrid
        A built-in grid name (:data:`GRIDS`) or a grid.
    progress : bool
        Show a ``rich`` progress bar on stderr, advanced once per altitude-Mach slab.
    source : str
        The ``source`` provenance attribute.

    Returns
    -------
    ForceTable
        Nodes where the kernel returns a non-OK status (e.g. thermal choking at high phi) hold NaN; the
        status of every node is kept in ``table.status``.

    Notes
    -----
    Each node's Mach number is converted to the airspeed with the US-1976 speed of sound at the node's
    altitude, V = M a(h), and the angles from degrees to radians. The work is split into one chunk per
    (altitude, Mach) pair; each chunk is a ``numba.prange`` loop over its nodes, using
    ``numba.get_num_threads()`` threads.
    """
    if not isinstance(model, ForceModel):
        raise ConfigError(f"build_table needs a ForceModel, got {type(model).__name__}")
    grid = resolve_grid(grid)
    n_nodes = grid.n_nodes
    data = np.empty((n_nodes, N_OUT))
    status = np.empty(n_nodes, dtype=np.int8)
    start = np.array(grid.start)
    step = np.array(grid.step)
    n = np.array(grid.n, dtype=np.int64)
    chunk = math.prod(grid.n[2:])
    n_chunks = grid.n[0] * grid.n[1]

    def run(c: int) -> None:
        _build_chunk(c * chunk, chunk, start, step, n, model.params, data, status)
        if c == 0 and not _agrees_with_model(model, grid, data, status, 0, chunk):
            # numba's cache=True does not see edits of callees in other modules (forces/*.py): a stale
            # compiled copy of the force model. Recompile once and check again.
            warnings.warn(
                "build_table: the cached compiled build loop disagrees with the force model (stale numba "
                "cache after an edit of ahv.forces); recompiling it",
                RuntimeWarning,
                stacklevel=3,
            )
            _build_chunk.recompile()
            _build_chunk(0, chunk, start, step, n, model.params, data, status)

    t0 = time.perf_counter()
    if progress:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeRemainingColumn

        columns = (
            TextColumn("force table"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("slabs"),
            TimeRemainingColumn(),
        )
        with Progress(*columns, console=Console(stderr=True), transient=False) as bar:
            task = bar.add_task("build", total=n_chunks)
            for c in range(n_chunks):
                run(c)
                bar.advance(task)
    else:
        for c in range(n_chunks):
            run(c)
    elapsed = time.perf_counter() - t0
    bad = (status == OK) & ~np.isfinite(data).all(axis=1)
    if bad.any():  # a model bug, not an envelope limit: keep NaN, record it, say so
        status[bad] = -1
        warnings.warn(
            f"build_table: the force model returned status OK with non-finite outputs at {int(bad.sum())} "
            f"nodes (status stored as -1); please report",
            RuntimeWarning,
            stacklevel=2,
        )
    data[status != OK] = np.nan
    if not _agrees_with_model(model, grid, data, status, 0, n_nodes):
        raise RuntimeError(
            "build_table: the compiled build loop disagrees with ForceModel at spot-check nodes even after "
            "recompiling (stale numba caches of ahv.forces?); delete the __pycache__ directories of ahv "
            "and retry"
        )
    attrs = _provenance(model, grid, source)
    attrs["build_seconds"] = f"{elapsed:.3f}"
    attrs["build_threads"] = str(numba.get_num_threads())
    return ForceTable(grid, data, status, attrs)


def _agrees_with_model(
    model: ForceModel, grid: TableGrid, data: np.ndarray, status: np.ndarray, first: int, count: int
) -> bool:
    """Spot check: 16 nodes spread over ``first .. first + count - 1`` equal the kernel called directly."""
    no_diag = np.empty(0)
    for flat in np.unique(np.linspace(first, first + count - 1, 16).astype(np.int64)):
        idx = np.unravel_index(int(flat), grid.shape)
        x = [grid.start[k] + int(idx[k]) * grid.step[k] for k in range(N_AXES)]
        v = x[1] * speed_of_sound_kernel(x[0])
        *out, st = forces_kernel(x[0], v, x[2] * DEG, x[3], x[4], x[5] * DEG, x[6], model.params, no_diag)
        if int(status[flat]) != st and not (st == OK and status[flat] == -1):
            return False
        if st == OK and not np.allclose(data[flat], out, rtol=1e-9, atol=0.0, equal_nan=True):
            return False
    return True
