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
    NO_SOLUTION,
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
    ETA_EXTRAPOLATION_STEPS,
    N_AXES,
    N_CORNERS,
    N_OUT,
    OUTPUT_UNITS,
    OUTPUT_VARIABLES,
    POLICY_ERROR,
    TableGrid,
    policy_flag,
)
from ahv.table.kernels import TableArrays, choke_lookup_kernel, locate, new_corner_cache, table_lookup_kernel
from ahv.units import DEG, PER_DEG

SCHEMA_VERSION = "2"
"""Version of the file schema described in the module docstring (a table without Phi_choke is written as
version "1", the schema before the choking limit)."""
SCHEMA_VERSION_NO_CHOKE = "1"
"""The earlier schema: the same file without the ``phi_choke`` variable (still read)."""
CHOKE_AXES = AXIS_NAMES[:4]
"""Dimensions of the ``phi_choke`` variable: the axes the thermal-choking limit depends on."""
DEFAULT_SOURCE = "ahv first-principles model"
"""``source`` attribute of tables built by :func:`build_table`."""
_ENCODING = {"zlib": True, "complevel": 1, "shuffle": True}
"""netCDF4 encoding of each data variable (standard filters; readable by any netCDF4 / HDF5 tool)."""


def _with_cell_bounds(choke: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """``choke`` with the per-cell lower bounds of :attr:`ForceTable.kernel_arrays` appended (``choke``
    unchanged when empty or when an axis has a single node)."""
    if not choke.size or min(shape) < 2:
        return choke
    c = choke.reshape(shape)
    low = c[:-1, :-1, :-1, :-1].copy()
    for corner in range(1, 16):
        s = [slice(1, None) if corner >> (3 - k) & 1 else slice(None, -1) for k in range(4)]
        low = np.minimum(low, c[tuple(s)])  # NaN propagates
    bounds = np.full(shape, -np.inf)
    bounds[:-1, :-1, :-1, :-1] = np.where(np.isnan(low), -np.inf, low)
    return np.concatenate([choke, bounds.reshape(-1)])


class ForceTable:
    """A 7-D force table: uniform axes, node data ``(n_nodes, 6)`` C-contiguous float64, node status, the
    thermal-choking limit, attrs.

    Build one with :func:`build_table` or :func:`cached_table`, read one with :func:`load_table`.

    Parameters
    ----------
    grid : TableGrid
        The axes.
    data : ndarray, shape (grid.n_nodes, 6)
        Node values in :data:`OUTPUT_VARIABLES` order, flat index in C order of :data:`AXIS_NAMES`
        (converted to C-contiguous float64). Built tables hold values rounded to float32 (the storage
        precision of their files; <= 6e-8 of each value, four orders of magnitude below the interpolation
        error), kept as float64 because the lookup is faster on float64 nodes.
    status : ndarray of int8, shape (grid.n_nodes,), optional
        Kernel status per node; default: ``OK`` where the row is finite, ``CHOKED`` elsewhere.
    attrs : mapping, optional
        Provenance attributes (strings); ``schema_version`` is set to :data:`SCHEMA_VERSION`, or to
        ``"1"`` for a table without ``choke``.
    path : path, optional
        The file the table was read from or last saved to.
    choke : ndarray, shape (n_alt * n_mach * n_alpha * n_eta_f,), optional
        The thermal-choking limit Phi_choke at the (altitude, Mach, alpha, eta_f) nodes, C order
        (converted to C-contiguous float64); NaN = no limit there (the model fails for another reason),
        +inf = never chokes. Omitted: a schema-1 table, whose choking is read from its NaN nodes.
    eta_extrapolation : float, default :data:`~ahv.table.grid.ETA_EXTRAPOLATION_STEPS` (0.5)
        How far [axis steps, 0 to 1] lookups extrapolate linearly beyond each end of the eta_f and eta_a
        axes (the choking limit along eta_f too); 0: those axes end at their nodes like the others.

    Attributes
    ----------
    choke : ndarray
        As the parameter, or empty (length 0).
    """

    def __init__(
        self,
        grid: TableGrid,
        data: np.ndarray,
        status: np.ndarray | None = None,
        attrs: Mapping[str, Any] | None = None,
        path: str | os.PathLike[str] | None = None,
        choke: np.ndarray | None = None,
        eta_extrapolation: float = ETA_EXTRAPOLATION_STEPS,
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
        n_choke = math.prod(grid.n[:4])
        choke = np.empty(0) if choke is None else np.ascontiguousarray(choke, dtype=np.float64)
        if choke.shape not in ((n_choke,), (0,)):
            raise ConfigError(f"ForceTable choke has shape {choke.shape}, expected ({n_choke},) or (0,)")
        if (choke < 0.0).any():  # NaN compares False: allowed (no limit at that node)
            raise ConfigError(
                f"ForceTable choke has negative values (min {np.nanmin(choke):.6g}); Phi_choke must be >= 0 "
                f"(+inf: never chokes, NaN: no limit at that node)"
            )
        self.grid = grid
        self.data = data
        self.status = status
        self.attrs: dict[str, str] = {k: str(v) for k, v in (attrs or {}).items()}
        self.attrs["schema_version"] = SCHEMA_VERSION if choke.size else SCHEMA_VERSION_NO_CHOKE
        self.path = Path(path) if path is not None else None
        self.start = np.array(grid.start, dtype=np.float64)
        self.step = np.array(grid.step, dtype=np.float64)
        self.n = np.array(grid.n, dtype=np.int64)
        self.choke = choke  # Phi_choke at the (h, M, alpha, eta_f) nodes; empty: from the NaN nodes
        self._kernel_choke = _with_cell_bounds(choke, grid.n[:4])
        # the steps, their reciprocals (kernels.inverse_step) and each axis's extrapolation margin in steps
        # (kernels.extrapolation: the eta axes only)
        self.eta_extrapolation = float(eta_extrapolation)
        if not 0.0 <= self.eta_extrapolation <= 1.0:
            raise ConfigError(
                f"ForceTable eta_extrapolation={eta_extrapolation!r} must be in [0, 1] (axis steps)"
            )
        margins = np.zeros(N_AXES)
        margins[3] = margins[4] = self.eta_extrapolation
        self._kernel_step = np.concatenate([self.step, 1.0 / self.step, margins])
        for arr in (self.data, self.status, self.start, self.step, self.n, self.choke, self._kernel_choke,
                    self._kernel_step):  # fmt: skip
            arr.setflags(write=False)
        self._arrays = TableArrays(self.start, self._kernel_step, self.n, self.data, self._kernel_choke)

    axis_names = AXIS_NAMES
    output_names = OUTPUT_NAMES

    def __repr__(self) -> str:
        src = self.attrs.get("source", "?")
        where = f", path={str(self.path)!r}" if self.path else ""
        return f"ForceTable({self.grid}, source={src!r}{where})"

    def rigid_slice(self) -> ForceTable:
        """The table interpolated at eta_f = eta_a = 0, as a table whose eta axes are the nodes {0, 1}.

        Both eta layers hold the same (eta = 0) values, so a lookup at eta = 0 gives exactly this table's
        value there while visiting 32 corners instead of 128: the rigid design model of the controller
        (paper Section 4) evaluates four such lookups per sample. The choking limit is sliced the same way
        (Phi_choke at eta_f = 0 in both eta_f layers), and the slice's status marks the nodes at or above it
        ``CHOKED``. Cached on the table.
        """
        cached = getattr(self, "_rigid_slice", None)
        if cached is not None:
            return cached
        start, stop, n = list(self.grid.start), list(self.grid.stop), list(self.grid.n)
        for k in (3, 4):
            start[k], stop[k], n[k] = 0.0, 1.0, 2
        grid = TableGrid(tuple(start), tuple(stop), tuple(n))
        data = self._values_at_eta_zero()
        choke = None
        status = np.where(np.isnan(data).any(axis=1), CHOKED, OK).astype(np.int8)
        if self.choke.size:
            i3, t3, st = self._locate(3, 0.0, 0)
            c = self.choke.reshape(self.grid.n[:4])
            at0 = c[..., i3] if t3 == 0.0 else (1.0 - t3) * c[..., i3] + t3 * c[..., i3 + 1]
            if st != OK:  # eta_f = 0 outside the table: no limit (the data are NaN too)
                at0 = np.full_like(at0, np.nan)
            choke = np.repeat(at0[..., None], 2, axis=3).reshape(-1)
            phi = grid.nodes("phi")
            nodes = status.reshape(grid.shape)
            nodes[(nodes == OK) & (phi >= np.repeat(at0[..., None], 2, axis=3)[..., None, None, None])] = (
                CHOKED
            )
        sliced = ForceTable(
            grid, data, status, attrs=self.attrs | {"derived": "eta_f = eta_a = 0 slice"}, choke=choke,
            eta_extrapolation=0.0,  # its eta "axes" {0, 1} are not coordinates: only eta = 0 is looked up
        )  # fmt: skip
        self._rigid_slice = sliced
        return sliced

    def _values_at_eta_zero(self) -> np.ndarray:
        """Node data of :meth:`rigid_slice`: the multilinear value at eta = 0 at every (h, M, a, de, phi)
        node, repeated over the slice's four (eta_f, eta_a) nodes.

        At a node of the other five axes only the four (eta_f, eta_a) corners around eta = 0 carry weight, so
        each value is their bilinear combination, summed in the order of the lookup's corner sum (the same
        value as a lookup there); a NaN corner of non-zero weight makes the row NaN, as a lookup reports it
        choked. NumPy, not a kernel: it runs once per table, and compiling it cost a first run ~4 s.
        """
        g = self.grid
        shape = (g.n[0], g.n[1], g.n[2], 2, 2, g.n[5], g.n[6], N_OUT)
        (i3, t3, st3), (i4, t4, st4) = self._locate(3, 0.0, POLICY_ERROR), self._locate(4, 0.0, POLICY_ERROR)
        if st3 != OK or st4 != OK:  # eta = 0 outside the table: no rigid slice values
            return np.full((math.prod(shape[:-1]), N_OUT), np.nan)
        nodes = self.data.reshape(*g.shape, N_OUT)
        acc = np.zeros((g.n[0], g.n[1], g.n[2], g.n[5], g.n[6], N_OUT))
        choked = np.zeros(acc.shape[:-1], dtype=bool)
        for b3 in range(2):
            w3 = t3 if b3 else 1.0 - t3
            for b4 in range(2):
                w = w3 * (t4 if b4 else 1.0 - t4)
                if w == 0.0:
                    continue
                corner = nodes[:, :, :, i3 + b3, i4 + b4]
                choked |= np.isnan(corner).any(axis=-1)
                acc += w * corner
        acc[choked] = np.nan
        out = np.broadcast_to(acc[:, :, :, None, None], shape)
        return np.ascontiguousarray(out).reshape(-1, N_OUT)

    @property
    def kernel_arrays(self) -> TableArrays:
        """The :class:`~ahv.table.kernels.TableArrays` bundle ``(start, step, n, data, choke)`` that the
        lookup kernels take (:func:`table_lookup_kernel`, :func:`choke_lookup_kernel`, ...).

        ``step`` is :attr:`step` followed by its reciprocals (:func:`~ahv.table.kernels.inverse_step`) and
        each axis's extrapolation margin in steps (:func:`~ahv.table.kernels.extrapolation`; the eta axes'
        :attr:`eta_extrapolation`, 0 elsewhere).
        ``choke`` is :attr:`choke` followed by a lower bound of the limit per (h, M, alpha, eta_f) cell, at
        its lowest node's index (the smallest of its 16 corners; -inf where a corner is NaN), with which the
        lookup kernels skip the interpolation of the limit for a Phi below it.
        """
        return self._arrays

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
            phi at or above the interpolated limit :meth:`phi_choke`; without a stored limit (schema 1),
            the cell has a NaN corner from thermal choking. :class:`~ahv.errors.DetachedShockError` or
            :class:`~ahv.errors.EnvelopeError` for NaN corners of another stored status.
        ahv.errors.NonFiniteInputError
            NaN or infinite input.
        """
        flag = policy_flag(policy)
        state = (altitude_m, velocity_m_s, alpha, eta_f, eta_a, delta_e, phi)
        args = tuple(float(x) for x in state)
        # through a corner cache: the one compiled variant of the lookup, as in the closed loop (one compile)
        *out, status = table_lookup_kernel(*args, self._arrays, flag, new_corner_cache())
        if status != OK:
            self._raise(status, args, flag)
        return Forces(*out)

    def phi_choke(
        self, altitude_m: float, velocity_m_s: float, alpha: float, eta_f: float = 0.0, policy: str = "error"
    ) -> float:
        """The thermal-choking limit Phi_choke interpolated at a flight state (:func:`choke_lookup_kernel`).

        Parameters
        ----------
        altitude_m : float
            Geometric altitude [m].
        velocity_m_s : float
            Airspeed [m/s] (converted to Mach with the US-1976 speed of sound at ``altitude_m``).
        alpha : float
            Angle of attack [rad].
        eta_f : float
            Fore-beam generalised coordinate [kg^0.5 m^0.5].
        policy : {"error", "clip"}
            Outside an axis: raise (default) or clamp to the axis edge.

        Returns
        -------
        float
            Phi_choke [-]; :meth:`lookup` reports choking for phi at or above it.

        Raises
        ------
        ahv.errors.ConfigError
            The table stores no limit (a schema-1 file).
        ahv.errors.EnvelopeError
            A coordinate outside its axis, or a cell corner without a limit (the model fails there for
            another reason, e.g. a detached bow shock); the message names it.
        ahv.errors.NonFiniteInputError
            NaN or infinite input.
        """
        if not self.choke.size:
            where = f" {str(self.path)!r}" if self.path else ""
            raise ConfigError(
                f"ForceTable.phi_choke: the table{where} stores no thermal-choking limit (schema_version "
                f"{SCHEMA_VERSION_NO_CHOKE!r}, no 'phi_choke' variable); rebuild it or add phi_choke "
                f"(schema {SCHEMA_VERSION!r})"
            )
        flag = policy_flag(policy)
        args = tuple(float(x) for x in (altitude_m, velocity_m_s, alpha, eta_f))
        pc, status = choke_lookup_kernel(*args, self._arrays, flag)
        if status == OK:
            return float(pc)
        state = (*args, self.grid.start[4], self.grid.start[5] * DEG, self.grid.start[6])
        if status == NO_SOLUTION:
            coords = self._coordinates(state)
            cell = [self._locate(k, coords[k], flag) for k in range(4)]
            bad = []
            for c in range(16):
                bits = [(c >> (3 - k)) & 1 for k in range(4)]
                w = math.prod(cell[k][1] if b else 1.0 - cell[k][1] for k, b in enumerate(bits))
                idx = tuple(int(cell[k][0]) + b for k, b in enumerate(bits))
                node = int(np.ravel_multi_index(idx, self.grid.n[:4]))
                if w != 0.0 and np.isnan(self.choke[node]):
                    code = int(self.status[node * math.prod(self.grid.n[4:])])  # its first node (phi = 0 ...)
                    bad.append("no value" if code == OK else STATUS_NAMES.get(code, f"status {code}"))
            names = ("altitude_m", "velocity_m_s", "alpha", "eta_f")
            where = ", ".join(f"{k}={x:.6g}" for k, x in zip(names, args, strict=True))
            counts = ", ".join(f"{b} at {bad.count(b)}" for b in sorted(set(bad)))
            raise EnvelopeError(
                f"ForceTable.phi_choke: the table cell containing {where} has corner nodes without a "
                f"choking limit ({counts} of its 16 corners)"
            )
        self._raise(status, state, flag, "ForceTable.phi_choke", n_axes=4)
        raise AssertionError("unreachable")  # pragma: no cover

    def _locate(self, k: int, x: float, flag: int) -> tuple[int, float, int]:
        """Cell, fraction and status of coordinate x on axis k, as the lookup kernels locate it."""
        margin = float(self._kernel_step[2 * N_AXES + k])
        return locate(x, self.start[k], self._kernel_step[N_AXES + k], self.n[k], flag, margin)

    def valid_range(self, axis: int | str) -> tuple[float, float]:
        """The coordinates a lookup accepts on ``axis`` (index or name of :data:`AXIS_NAMES`): the axis's
        first and last node, widened on the eta axes by :attr:`eta_extrapolation` steps at each end."""
        k = AXIS_NAMES.index(axis) if isinstance(axis, str) else int(axis)
        margin = float(self._kernel_step[2 * N_AXES + k]) * self.grid.step[k]
        return float(self.grid.start[k] - margin), float(self.grid.stop[k] + margin)

    def _coordinates(self, state: tuple[float, ...]) -> tuple[float, ...]:
        h, v, alpha, eta_f, eta_a, delta_e, phi = state
        a = speed_of_sound_kernel(h)
        return h, v / a, alpha * PER_DEG, eta_f, eta_a, delta_e * PER_DEG, phi  # as the kernels do

    def _raise(
        self,
        status: int,
        state: tuple[float, ...],
        flag: int,
        function: str = "ForceTable.lookup",
        n_axes: int = 7,
    ) -> None:
        """Raise the named error of a failed lookup of ``state`` (the first ``n_axes`` axes were asked)."""
        names = ("altitude_m", "velocity_m_s", "alpha", "eta_f", "eta_a", "delta_e", "phi")[:n_axes]
        where = ", ".join(f"{k}={x:.6g}" for k, x in zip(names, state[:n_axes], strict=True))
        if status == NONFINITE:
            raise_for_status(status, function, dict(zip(names, state, strict=False)), {})
        h = state[0]
        coords = self._coordinates(state)
        if status in (BELOW_RANGE, ABOVE_RANGE):
            for k, axis in enumerate(AXIS_NAMES[:n_axes]):
                if k > 0 and not math.isfinite(coords[1]):
                    break
                _, _, st = self._locate(k, coords[k], flag)
                if st != OK:
                    lo, hi = self.valid_range(k)
                    side = "below" if st == BELOW_RANGE else "above"
                    unit = "" if AXIS_UNITS[axis] in DIMENSIONLESS_UNITS else f" {AXIS_UNITS[axis]}"
                    extra = ""
                    if axis == "mach":
                        extra = f" (velocity_m_s={state[1]:.6g} / a={state[1] / coords[1]:.6g} m/s at h)"
                    elif axis in ("alpha_deg", "delta_e_deg"):
                        extra = f" ({'alpha' if k == 2 else 'delta_e'}={state[k]:.6g} rad)"
                    if lo == self.grid.start[k] and hi == self.grid.stop[k]:
                        how = "the table does not extrapolate (policy='clip' clamps to the edge)"
                    else:
                        how = (
                            f"the nodes span [{self.grid.start[k]:.6g}, {self.grid.stop[k]:.6g}], "
                            f"extrapolated linearly by {self.eta_extrapolation:g} step at each end"
                        )
                    raise EnvelopeError(
                        f"{function}: {axis}={coords[k]:.6g}{extra} is {side} the table axis "
                        f"{axis!r} range [{lo:.6g}, {hi:.6g}]{unit} at {where}; {how}",
                        variable=axis,
                        value=float(coords[k]),
                        valid_range=(float(lo), float(hi)),
                    )
            raise EnvelopeError(
                f"{function}: altitude_m={h:.6g} is outside the US-1976 range "
                f"[{Z_MIN_M:g}, {Z_MAX_M:g}] m needed to convert velocity to Mach ({where})",
                variable="altitude_m",
                value=float(h),
                valid_range=(Z_MIN_M, Z_MAX_M),
            )
        if status == CHOKED and self.choke.size:
            limit, st = choke_lookup_kernel(*state[:4], self._arrays, flag)
            if st == OK and state[6] >= limit:
                raise ThermalChokingError(
                    f"{function}: phi={state[6]:.6g} is at or above the thermal-choking limit "
                    f"phi_choke={limit:.6g} of the combustor, interpolated from the table at {where} (valid "
                    f"range 0 <= phi < phi_choke)",
                    variable="phi",
                    value=float(state[6]),
                    valid_range=(0.0, float(limit)),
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
            if self.choke.size:
                reason = "the model is not valid at those nodes"
            else:
                reason = (
                    "the model is not valid at those nodes (e.g. phi beyond the thermal-choking limit), and "
                    "this table stores no choking limit (schema 1), so its envelope ends up to one node "
                    f"short of the model's (phi axis step {self.grid.step[6]:.6g})"
                )
            raise cls(
                f"{function}: the table cell containing {where} has corner nodes without data "
                f"({detail} of its 128 corners); {reason}"
            )
        raise_for_status(status, function, {}, {})

    def _nan_corner_status(self, coords: tuple[float, ...], flag: int) -> list[int]:
        """Stored status of the NaN corners (non-zero weight) of the cell containing ``coords``."""
        cell = [self._locate(k, coords[k], flag) for k in range(N_AXES)]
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
        # float32 in the file when that loses nothing (built tables), else float64
        columns = [self.data[:, j].astype(np.float32) for j in range(N_OUT)]
        if not all(np.array_equal(c, self.data[:, j], equal_nan=True) for j, c in enumerate(columns)):
            columns = [self.data[:, j] for j in range(N_OUT)]
        data_vars = {
            name: xr.Variable(
                AXIS_NAMES,
                columns[j].reshape(shape),
                attrs={"units": OUTPUT_UNITS[name], "long_name": OUTPUT_NAMES[j]},
            )
            for j, name in enumerate(OUTPUT_VARIABLES)
        }
        data_vars["status"] = xr.Variable(
            AXIS_NAMES,
            self.status.reshape(shape),
            attrs={"long_name": "force-model kernel status (ahv.errors codes; 0 = ok)"},
        )
        if self.choke.size:
            data_vars["phi_choke"] = xr.Variable(
                CHOKE_AXES,
                self.choke.reshape(shape[:4]),
                attrs={"units": "1", "long_name": "thermal-choking limit of the fuel equivalence ratio"},
            )
        return xr.Dataset(data_vars, coords=coords, attrs=dict(self.attrs))

    def save(self, path: str | os.PathLike[str]) -> Path:
        """Write the table to a netCDF4 file (h5netcdf engine), atomically.

        The file is written to a temporary file in the same directory and moved over ``path`` with
        :func:`os.replace`, so readers never see a partial file. Data variables are stored with the
        standard netCDF4 zlib (level 1) and shuffle filters, about half the raw size for the default grid;
        the outputs as float32 when every value is a float32 (as in built tables), else float64.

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
            "phi_choke": (
                {"stored": True, "min": float(np.nanmin(self.choke)), "max": float(np.nanmax(self.choke))}
                if self.choke.size and not np.isnan(self.choke).all()
                else {"stored": bool(self.choke.size)}
            ),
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
