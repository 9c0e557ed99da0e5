"""The :class:`ForceTable` object: node data, lookup with named errors, export and atomic save."""

from __future__ import annotations

import math
import os
import tempfile
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ahv.atmosphere import Z_MAX_M, Z_MIN_M, speed_of_sound_kernel
from ahv.errors import (
    ABOVE_RANGE,
    BELOW_RANGE,
    CHOKED,
    DETACHED,
    NONFINITE,
    OK,
    STATUS_NAMES,
    ConfigError,
    DetachedShockError,
    EnvelopeError,
    ThermalChokingError,
    raise_for_status,
)
from ahv.fileio import ensure_dir
from ahv.forces.model import OUTPUT_NAMES, Forces
from ahv.table.grid import (
    AXIS_NAMES,
    AXIS_UNITS,
    DIMENSIONLESS_UNITS,
    N_AXES,
    N_CORNERS,
    N_OUT,
    OUTPUT_UNITS,
    OUTPUT_VARIABLES,
    TableGrid,
    policy_flag,
)
from ahv.table.kernels import locate, rigid_slice_data, table_lookup_kernel
from ahv.units import DEG

SCHEMA_VERSION = "1"
"""Version of the file schema described in the module docstring."""
DEFAULT_SOURCE = "ahv first-principles model"
"""``source`` attribute of tables built by :func:`build_table`."""
_ENCODING = {"zlib": True, "complevel": 1, "shuffle": True}
"""netCDF4 encoding of each data variable (standard filters; readable by any netCDF4 / HDF5 tool)."""


class ForceTable:
    """A 7-D force table: uniform axes, node data ``(n_nodes, 6)`` C-contiguous float64, node status, attrs.

    Build one with :func:`build_table` or :func:`cached_table`, read one with :func:`load_table`.

    Parameters
    ----------
    grid : TableGrid
        The axes.
    data : ndarray, shape (grid.n_nodes, 6)
        Node values in :data:`OUTPUT_VARIABLES` order, flat index in C order of :data:`AXIS_NAMES`
        (converted to C-contiguous float64).
    status : ndarray of int8, shape (grid.n_nodes,), optional
        Kernel status per node; default: ``OK`` where the row is finite, ``CHOKED`` elsewhere.
    attrs : mapping, optional
        Provenance attributes (strings); ``schema_version`` is set to :data:`SCHEMA_VERSION`.
    path : path, optional
        The file the table was read from or last saved to.
    """

    def __init__(
        self,
        grid: TableGrid,
        data: np.ndarray,
        status: np.ndarray | None = None,
        attrs: Mapping[str, Any] | None = None,
        path: str | os.PathLike[str] | None = None,
    ) -> None:
        if not isinstance(grid, TableGrid):
            raise ConfigError(f"ForceTable grid must be a TableGrid, got {type(grid).__name__}")
        data = np.ascontiguousarray(data, dtype=np.float64)
        if data.shape != (grid.n_nodes, N_OUT):
            raise ConfigError(f"ForceTable data has shape {data.shape}, expected ({grid.n_nodes}, {N_OUT})")
        if np.isinf(data).any():
            raise ConfigError("ForceTable data contains +-inf (NaN marks nodes without data)")
        if status is None:
            status = np.where(np.isnan(data).any(axis=1), CHOKED, OK)
        status = np.ascontiguousarray(status, dtype=np.int8)
        if status.shape != (grid.n_nodes,):
            raise ConfigError(f"ForceTable status has shape {status.shape}, expected ({grid.n_nodes},)")
        self.grid = grid
        self.data = data
        self.status = status
        self.attrs: dict[str, str] = {k: str(v) for k, v in (attrs or {}).items()}
        self.attrs["schema_version"] = SCHEMA_VERSION
        self.path = Path(path) if path is not None else None
        self.start = np.array(grid.start, dtype=np.float64)
        self.step = np.array(grid.step, dtype=np.float64)
        self.n = np.array(grid.n, dtype=np.int64)
        self.choke = np.empty(0)  # Phi_choke at the (h, M, alpha, eta_f) nodes; empty: from the NaN nodes
        for arr in (self.data, self.status, self.start, self.step, self.n, self.choke):
            arr.setflags(write=False)

    axis_names = AXIS_NAMES
    output_names = OUTPUT_NAMES

    def __repr__(self) -> str:
        src = self.attrs.get("source", "?")
        where = f", path={str(self.path)!r}" if self.path else ""
        return f"ForceTable({self.grid}, source={src!r}{where})"

    def rigid_slice(self) -> ForceTable:
        """The table interpolated at eta_f = eta_a = 0, as a table whose eta axes are the nodes {0, 1}.

        Both eta layers hold the same (eta = 0) values, so a lookup at eta = 0 gives exactly this table's
        multilinear value there while visiting 32 corners instead of 128: the rigid design model of the
        controller (paper Section 4) evaluates four such lookups per sample. Cached on the table.
        """
        cached = getattr(self, "_rigid_slice", None)
        if cached is not None:
            return cached
        start, stop, n = list(self.grid.start), list(self.grid.stop), list(self.grid.n)
        for k in (3, 4):
            start[k], stop[k], n[k] = 0.0, 1.0, 2
        grid = TableGrid(tuple(start), tuple(stop), tuple(n))
        data = rigid_slice_data(self.start, self.step, self.n, self.data, np.array(grid.n, dtype=np.int64))
        sliced = ForceTable(grid, data, attrs=self.attrs | {"derived": "eta_f = eta_a = 0 slice"})
        self._rigid_slice = sliced
        return sliced

    @property
    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(start, step, n, data, choke)``: the arguments of :func:`table_lookup_kernel` after the state."""
        return self.start, self.step, self.n, self.data, self.choke

    def lookup(
        self,
        altitude_m: float,
        velocity_m_s: float,
        alpha: float,
        eta_f: float = 0.0,
        eta_a: float = 0.0,
        delta_e: float = 0.0,
        phi: float = 0.0,
        policy: str = "error",
    ) -> Forces:
        """L, D, M_y, T, N_f, N_a at one state by multilinear interpolation (angles in radians).

        Parameters
        ----------
        altitude_m : float
            Geometric altitude [m].
        velocity_m_s : float
            Airspeed [m/s] (converted to Mach with the US-1976 speed of sound at ``altitude_m``).
        alpha, delta_e : float
            Angle of attack, elevator deflection [rad].
        eta_f, eta_a : float
            Beam-mode generalised coordinates [kg^0.5 m^0.5].
        phi : float
            Fuel equivalence ratio [-].
        policy : {"error", "clip"}
            Outside an axis: raise (default) or clamp to the axis edge.

        Returns
        -------
        Forces
            Same type as :meth:`ForceModel.evaluate` (no diagnostics).

        Raises
        ------
        ahv.errors.EnvelopeError
            A coordinate outside its axis (policy "error"); the message names the axis, value and range.
        ahv.errors.ThermalChokingError
            The cell has a NaN corner from thermal choking (:class:`~ahv.errors.DetachedShockError` or
            :class:`~ahv.errors.EnvelopeError` for NaN corners of another stored status).
        ahv.errors.NonFiniteInputError
            NaN or infinite input.
        """
        flag = policy_flag(policy)
        state = (altitude_m, velocity_m_s, alpha, eta_f, eta_a, delta_e, phi)
        args = tuple(float(x) for x in state)
        *out, status = table_lookup_kernel(*args, *self.kernel_arrays, flag)
        if status != OK:
            self._raise(status, args, flag)
        return Forces(*out)

    def _coordinates(self, state: tuple[float, ...]) -> tuple[float, ...]:
        h, v, alpha, eta_f, eta_a, delta_e, phi = state
        a = speed_of_sound_kernel(h)
        return h, v / a, alpha / DEG, eta_f, eta_a, delta_e / DEG, phi

    def _raise(self, status: int, state: tuple[float, ...], flag: int) -> None:
        names = ("altitude_m", "velocity_m_s", "alpha", "eta_f", "eta_a", "delta_e", "phi")
        where = ", ".join(f"{k}={x:.6g}" for k, x in zip(names, state, strict=True))
        if status == NONFINITE:
            raise_for_status(status, "ForceTable.lookup", dict(zip(names, state, strict=True)), {})
        h = state[0]
        coords = self._coordinates(state)
        if status in (BELOW_RANGE, ABOVE_RANGE):
            for k, axis in enumerate(AXIS_NAMES):
                if k > 0 and not math.isfinite(coords[1]):
                    break
                _, _, st = locate(coords[k], self.start[k], self.step[k], self.n[k], flag)
                if st != OK:
                    lo, hi = self.grid.start[k], self.grid.stop[k]
                    side = "below" if st == BELOW_RANGE else "above"
                    unit = "" if AXIS_UNITS[axis] in DIMENSIONLESS_UNITS else f" {AXIS_UNITS[axis]}"
                    extra = ""
                    if axis == "mach":
                        extra = f" (velocity_m_s={state[1]:.6g} / a={state[1] / coords[1]:.6g} m/s at h)"
                    elif axis in ("alpha_deg", "delta_e_deg"):
                        extra = f" ({'alpha' if k == 2 else 'delta_e'}={state[k]:.6g} rad)"
                    raise EnvelopeError(
                        f"ForceTable.lookup: {axis}={coords[k]:.6g}{extra} is {side} the table axis "
                        f"{axis!r} range [{lo:.6g}, {hi:.6g}]{unit} at {where}; the table "
                        f"does not extrapolate (policy='clip' clamps to the edge)"
                    )
            raise EnvelopeError(
                f"ForceTable.lookup: altitude_m={h:.6g} is outside the US-1976 range "
                f"[{Z_MIN_M:g}, {Z_MAX_M:g}] m needed to convert velocity to Mach ({where})"
            )
        if status == CHOKED:
            bad = self._nan_corner_status(coords, flag)
            codes = sorted(set(bad))
            names = STATUS_NAMES | {-1: "non-finite model output (a force-model bug)"}
            detail = ", ".join(f"{names.get(c, f'status {c}')} at {bad.count(c)}" for c in codes)
            cls = EnvelopeError
            if CHOKED in codes:
                cls = ThermalChokingError
            elif DETACHED in codes:
                cls = DetachedShockError
            raise cls(
                f"ForceTable.lookup: the table cell containing {where} has corner nodes without data "
                f"({detail} of its 128 corners); the model is not valid at those nodes (e.g. phi beyond "
                f"the thermal-choking limit), so the table's envelope ends up to one node short of the "
                f"model's (phi axis step {self.grid.step[6]:.6g})"
            )
        raise_for_status(status, "ForceTable.lookup", {}, {})

    def _nan_corner_status(self, coords: tuple[float, ...], flag: int) -> list[int]:
        """Stored status of the NaN corners (non-zero weight) of the cell containing ``coords``."""
        cell = [locate(coords[k], self.start[k], self.step[k], self.n[k], flag) for k in range(N_AXES)]
        strides = np.array([math.prod(self.grid.n[k + 1 :]) for k in range(N_AXES)], dtype=np.int64)
        base = sum(int(c[0]) * int(s) for c, s in zip(cell, strides, strict=True))
        found = []
        for c in range(N_CORNERS):
            bits = [(c >> (N_AXES - 1 - k)) & 1 for k in range(N_AXES)]
            w = math.prod(cell[k][1] if b else 1.0 - cell[k][1] for k, b in enumerate(bits))
            off = base + sum(int(strides[k]) for k, b in enumerate(bits) if b)
            if w != 0.0 and np.isnan(self.data[off]).any():
                found.append(int(self.status[off]))
        return found

    # --- export / save ------------------------------------------------------------------------------
    def to_xarray(self) -> Any:
        """The table as an ``xarray.Dataset`` in the file schema (module docstring)."""
        import xarray as xr

        shape = self.grid.shape
        coords = {a: xr.Variable(a, self.grid.nodes(a), attrs={"units": AXIS_UNITS[a]}) for a in AXIS_NAMES}
        data_vars = {
            name: xr.Variable(
                AXIS_NAMES,
                self.data[:, j].reshape(shape),
                attrs={"units": OUTPUT_UNITS[name], "long_name": OUTPUT_NAMES[j]},
            )
            for j, name in enumerate(OUTPUT_VARIABLES)
        }
        data_vars["status"] = xr.Variable(
            AXIS_NAMES,
            self.status.reshape(shape),
            attrs={"long_name": "force-model kernel status (ahv.errors codes; 0 = ok)"},
        )
        return xr.Dataset(data_vars, coords=coords, attrs=dict(self.attrs))

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the table to a netCDF4 file (h5netcdf engine), atomically.

        The file is written to a temporary file in the same directory and moved over ``path`` with
        :func:`os.replace`, so readers never see a partial file. Data variables are stored with the
        standard netCDF4 zlib (level 1) and shuffle filters, about half the raw size for the default grid.

        Returns
        -------
        Path
            ``path``.
        """
        path = Path(path)
        ensure_dir(path.parent, f"directory of {path.name}")
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        os.close(fd)
        try:
            ds = self.to_xarray()
            encoding = {name: dict(_ENCODING) for name in ds.data_vars}
            ds.to_netcdf(tmp, engine="h5netcdf", encoding=encoding)
            os.chmod(tmp, path.stat().st_mode & 0o777 if path.exists() else 0o666 & ~_umask())
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        self.path = path
        return path

    def info(self) -> dict[str, Any]:
        """Axes (range, step, size, units), node count, NaN fraction, status counts, provenance, file."""
        nan_rows = np.isnan(self.data).any(axis=1)
        codes, counts = np.unique(self.status, return_counts=True)
        out: dict[str, Any] = {
            "axes": {
                a: {
                    "start": self.grid.start[k],
                    "stop": self.grid.stop[k],
                    "step": self.grid.step[k],
                    "n": self.grid.n[k],
                    "units": AXIS_UNITS[a],
                }
                for k, a in enumerate(AXIS_NAMES)
            },
            "outputs": {name: OUTPUT_UNITS[name] for name in OUTPUT_VARIABLES},
            "n_nodes": self.grid.n_nodes,
            "nan_fraction": float(nan_rows.mean()),
            "status_counts": {
                STATUS_NAMES.get(int(c), str(int(c))): int(m) for c, m in zip(codes, counts, strict=True)
            },
            "data_bytes": int(self.data.nbytes),
            "provenance": dict(self.attrs),
        }
        if self.path is not None:
            out["file"] = str(self.path)
            out["file_size_bytes"] = self.path.stat().st_size if self.path.exists() else None
        return out


def _umask() -> int:
    mask = os.umask(0o022)
    os.umask(mask)
    return mask
