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
    CHOKED,
    OK,
    ConfigError,
)
from ahv.forces.model import ForceModel, choking_limit_kernel, forces_kernel
from ahv.progress import run_each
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


FILL_LIMIT_SECANT = 0
"""Choked-node fill (default): F(Phi_lim) + (phi - Phi_lim) S, S the secant over [Phi_lim - dphi, Phi_lim]."""
FILL_NODE_EXTRAPOLATION = 1
"""Choked-node fill: linear extrapolation along phi from the last two unchoked nodes (for comparison)."""
FILL_LIMIT_VALUE = 2
"""Choked-node fill: the value at the limit, F(Phi_lim), at every choked node (for comparison)."""
FILL_NONE = 3
"""No fill: choked nodes stay NaN (the schema-1 table, for comparison)."""


@kernel(parallel=True)
def _choke_chunk(i0, i1, start, step, n, p, choke):
    """Phi_choke (:func:`~ahv.forces.model.choking_limit_kernel`) at the (alpha, eta_f) nodes of slab
    (i0, i1).

    NaN where the limit fails (the model fails there for another reason, e.g. a detached bow shock).
    """
    h = start[0] + i0 * step[0]
    v = (start[1] + i1 * step[1]) * speed_of_sound_kernel(h)
    first = (i0 * n[1] + i1) * n[2] * n[3]
    for k in numba.prange(n[2] * n[3]):
        i2 = k // n[3]
        i3 = k % n[3]
        pc, st = choking_limit_kernel(h, v, (start[2] + i2 * step[2]) * DEG, start[3] + i3 * step[3], p)
        choke[first + k] = pc if st == OK else np.nan


@kernel
def _forces_below_limit(h, v, alpha, eta_f, eta_a, delta_e, phi_choke, p, no_diag):
    """Forces at the largest tried Phi <= phi_choke that does not choke, and that Phi.

    Phi = phi_choke (1 - 2^(k - 52)) for k = 0, 1, ...: rounding in T0 ratio can make the limit itself
    choke by an ulp. Returns ``(phi, lift, drag, moment, thrust, n_f, n_a, status)``; a status other than
    OK / CHOKED means the model fails there for another reason (e.g. a detached elevator shock).
    """
    phi = phi_choke
    lift = drag = moment = thrust = n_f = n_a = np.nan
    st = CHOKED
    for k in range(41):
        phi = phi_choke * (1.0 - 2.0 ** (k - 52))
        lift, drag, moment, thrust, n_f, n_a, st = forces_kernel(
            h, v, alpha, eta_f, eta_a, delta_e, phi, p, no_diag
        )
        if st != CHOKED:
            break
    return phi, lift, drag, moment, thrust, n_f, n_a, st


@kernel(parallel=True)
def _fill_choked_chunk(i0, i1, start, step, n, p, data, status, choke, method):
    """Give the choked nodes of slab (i0, i1) values that continue the force function beyond the limit.

    Along each phi line of the slab (fixed alpha, eta_f, eta_a, delta_e) the nodes at or above the line's
    Phi_choke (status ``CHOKED``, NaN so far) get, by ``method``:

    * :data:`FILL_LIMIT_SECANT`: F_lim + (phi - Phi_lim) (F_lim - F_b) / (Phi_lim - phi_b), the force at the
      limit Phi_lim (:func:`_forces_below_limit`) continued with the secant slope over one phi step below
      it, phi_b = max(0, Phi_lim - dphi). It is exact at the limit, and smooth across the other axes (it
      moves with Phi_choke, not with the node that happens to lie below it);
    * :data:`FILL_NODE_EXTRAPOLATION`: the line through the last two unchoked nodes;
    * :data:`FILL_LIMIT_VALUE`: F_lim itself.

    Their status stays ``CHOKED`` (for information). A line whose limit evaluation fails for another
    reason (``DETACHED`` elevator, ...) keeps NaN there and takes that status, as those nodes would without
    choking.
    """
    no_diag = np.empty(0)
    h = start[0] + i0 * step[0]
    v = (start[1] + i1 * step[1]) * speed_of_sound_kernel(h)
    dphi = step[6]
    lines = n[2] * n[3] * n[4] * n[5]
    for k in numba.prange(lines):
        rem = k + 0  # (a copy: the prange index itself must not be overwritten)
        i5 = rem % n[5]
        rem //= n[5]
        i4 = rem % n[4]
        rem //= n[4]
        i3 = rem % n[3]
        i2 = rem // n[3]
        base = ((((i0 * n[1] + i1) * n[2] + i2) * n[3] + i3) * n[4] + i4) * n[5] + i5
        base *= n[6]
        j1 = -1
        for j in range(n[6]):
            if status[base + j] == CHOKED:
                j1 = j
                break
        if j1 < 0 or method == FILL_NONE:
            continue
        pc = choke[((i0 * n[1] + i1) * n[2] + i2) * n[3] + i3]
        if not pc > 0.0:  # no limit at this node (NaN) or no unchoked phi at all: no data
            continue
        alpha = (start[2] + i2 * step[2]) * DEG
        eta_f = start[3] + i3 * step[3]
        eta_a = start[4] + i4 * step[4]
        delta_e = (start[5] + i5 * step[5]) * DEG
        phi_lim, l0, d0, m0, t0, f0, a0, st = _forces_below_limit(
            h, v, alpha, eta_f, eta_a, delta_e, pc, p, no_diag
        )
        if st != OK:
            if st != CHOKED:
                for j in range(j1, n[6]):
                    if status[base + j] == CHOKED:
                        status[base + j] = st
            continue
        if method == FILL_NODE_EXTRAPOLATION and j1 >= 2:
            phi_a = start[6] + (j1 - 1) * dphi
            r = base + j1 - 1
            l0, d0, m0, t0, f0, a0 = data[r, 0], data[r, 1], data[r, 2], data[r, 3], data[r, 4], data[r, 5]
            q = r - 1
            sl = (l0 - data[q, 0]) / dphi
            sd = (d0 - data[q, 1]) / dphi
            sm = (m0 - data[q, 2]) / dphi
            st_ = (t0 - data[q, 3]) / dphi
            sf = (f0 - data[q, 4]) / dphi
            sa = (a0 - data[q, 5]) / dphi
            phi_lim = phi_a
        elif method == FILL_LIMIT_VALUE:
            sl = sd = sm = st_ = sf = sa = 0.0
        else:
            phi_b = max(0.0, phi_lim - dphi)
            if not phi_b < phi_lim:
                continue
            lb, db, mb, tb, fb, ab, stb = forces_kernel(h, v, alpha, eta_f, eta_a, delta_e, phi_b, p, no_diag)
            if stb != OK:
                continue
            span = phi_lim - phi_b
            sl = (l0 - lb) / span
            sd = (d0 - db) / span
            sm = (m0 - mb) / span
            st_ = (t0 - tb) / span
            sf = (f0 - fb) / span
            sa = (a0 - ab) / span
        for j in range(j1, n[6]):
            r = base + j
            if status[r] != CHOKED:
                continue
            x = start[6] + j * dphi - phi_lim
            data[r, 0] = l0 + x * sl
            data[r, 1] = d0 + x * sd
            data[r, 2] = m0 + x * sm
            data[r, 3] = t0 + x * st_
            data[r, 4] = f0 + x * sf
            data[r, 5] = a0 + x * sa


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
        With the thermal-choking limit Phi_choke at every (altitude, Mach, alpha, eta_f) node
        (``table.choke``). Nodes at or above the limit keep status ``CHOKED`` and hold the force function
        continued beyond the limit (:func:`_fill_choked_chunk`), so that a cell straddling the limit
        interpolates the states below it; nodes where the model fails for another reason (e.g. a detached
        shock) hold NaN. The status of every node is kept in ``table.status``.

    Notes
    -----
    Each node's Mach number is converted to the airspeed with the US-1976 speed of sound at the node's
    altitude, V = M a(h), and the angles from degrees to radians. The work is split into one chunk per
    (altitude, Mach) pair; each chunk is a ``numba.prange`` loop over its nodes, using
    ``numba.get_num_threads()`` threads.
    """
    return _build(model, grid, progress, source, FILL_LIMIT_SECANT)


def _build(model: ForceModel, grid: str | TableGrid, progress: bool, source: str, fill: int) -> ForceTable:
    """:func:`build_table` with a choice of the choked-node fill (``FILL_*``; the others for comparison)."""
    if not isinstance(model, ForceModel):
        raise ConfigError(f"build_table needs a ForceModel, got {type(model).__name__}")
    grid = resolve_grid(grid)
    n_nodes = grid.n_nodes
    data = np.empty((n_nodes, N_OUT))
    status = np.empty(n_nodes, dtype=np.int8)
    choke = np.empty(math.prod(grid.n[:4]))
    start = np.array(grid.start)
    step = np.array(grid.step)
    n = np.array(grid.n, dtype=np.int64)
    chunk = math.prod(grid.n[2:])
    n_chunks = grid.n[0] * grid.n[1]

    def run(c: int) -> None:
        i0, i1 = divmod(c, grid.n[1])
        _build_chunk(c * chunk, chunk, start, step, n, model.params, data, status)
        _choke_chunk(i0, i1, start, step, n, model.params, choke)
        if c == 0 and not _agrees_with_model(model, grid, data, status, 0, chunk, choke):
            # numba's cache=True does not see edits of callees in other modules (forces/*.py): a stale
            # compiled copy of the force model. Recompile once and check again.
            warnings.warn(
                "build_table: the cached compiled build loop disagrees with the force model (stale numba "
                "cache after an edit of ahv.forces); recompiling it",
                RuntimeWarning,
                stacklevel=4,
            )
            for func in (_build_chunk, _choke_chunk, _fill_choked_chunk):
                func.recompile()
            _build_chunk(0, chunk, start, step, n, model.params, data, status)
            _choke_chunk(i0, i1, start, step, n, model.params, choke)
        rows = slice(c * chunk, (c + 1) * chunk)
        block, codes = data[rows], status[rows]
        codes[(codes == OK) & ~np.isfinite(block).all(axis=1)] = -1  # a model bug, not an envelope limit
        block[codes != OK] = np.nan
        _fill_choked_chunk(i0, i1, start, step, n, model.params, data, status, choke, fill)
        block[:] = block.astype(np.float32)  # the storage precision (ForceTable, file schema)

    t0 = time.perf_counter()
    run_each(n_chunks, run, "force table", "slabs", show=progress)
    elapsed = time.perf_counter() - t0
    bad = status == -1
    if bad.any():  # keep NaN, record it, say so
        warnings.warn(
            f"build_table: the force model returned status OK with non-finite outputs at {int(bad.sum())} "
            f"nodes (status stored as -1); please report",
            RuntimeWarning,
            stacklevel=3,
        )
    if not _agrees_with_model(model, grid, data, status, 0, n_nodes, choke):
        raise RuntimeError(
            "build_table: the compiled build loop disagrees with ForceModel at spot-check nodes even after "
            "recompiling (stale numba caches of ahv.forces?); delete the __pycache__ directories of ahv "
            "and retry"
        )
    attrs = _provenance(model, grid, source)
    attrs["build_seconds"] = f"{elapsed:.3f}"
    attrs["build_threads"] = str(numba.get_num_threads())
    return ForceTable(grid, data, status, attrs, choke=choke)


STORAGE_RTOL = 2.0**-23
"""Relative agreement of a stored node value with the kernel's: 2 ulps of float32, the storage precision."""


def _agrees_with_model(
    model: ForceModel,
    grid: TableGrid,
    data: np.ndarray,
    status: np.ndarray,
    first: int,
    count: int,
    choke: np.ndarray | None = None,
) -> bool:
    """Spot check: 16 nodes spread over ``first .. first + count - 1`` equal the kernels called directly.

    The node's status and (where OK) its six values against :func:`forces_kernel`, and with ``choke`` the
    node's Phi_choke against :func:`choking_limit_kernel`. A choked node may carry another failure status
    (the fill found the model failing there for another reason too).
    """
    no_diag = np.empty(0)
    for flat in np.unique(np.linspace(first, first + count - 1, 16).astype(np.int64)):
        idx = np.unravel_index(int(flat), grid.shape)
        x = [grid.start[k] + int(idx[k]) * grid.step[k] for k in range(N_AXES)]
        v = x[1] * speed_of_sound_kernel(x[0])
        *out, st = forces_kernel(x[0], v, x[2] * DEG, x[3], x[4], x[5] * DEG, x[6], model.params, no_diag)
        stored = int(status[flat])
        if stored != st and not (st == OK and stored == -1) and not (st == CHOKED and stored != OK):
            return False
        if st == OK and not np.allclose(data[flat], out, rtol=STORAGE_RTOL, atol=0.0, equal_nan=True):
            return False
        if choke is not None:
            pc, st = choking_limit_kernel(x[0], v, x[2] * DEG, x[3], model.params)
            node = np.ravel_multi_index(idx[:4], grid.shape[:4])
            if not np.allclose(choke[node], pc if st == OK else np.nan, rtol=1e-9, atol=0.0, equal_nan=True):
                return False
    return True
