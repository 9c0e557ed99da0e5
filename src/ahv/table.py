"""The 7-D force table, as the paper does it (paper Sec. 2: forces "calculated by interpolation based on a
seven-dimensional interpolation table", its Ref. 31): build it in parallel from the first-principles
:class:`~ahv.forces.model.ForceModel`, save / load it as netCDF4, look it up with a compiled multilinear
kernel, and cache it per vehicle and options.

Axes and outputs
----------------
Seven uniform axes, in this order (the last varies fastest in memory):

==============  =================  ===========================================================
axis            units attribute    meaning
==============  =================  ===========================================================
``altitude_m``  ``m``              geometric altitude h
``mach``        ``1``              flight Mach number M = V / a(h)
``alpha_deg``   ``deg``            angle of attack
``eta_f``       ``kg^0.5 m^0.5``   fore-beam generalised coordinate (mass-normalised mode)
``eta_a``       ``kg^0.5 m^0.5``   aft-beam generalised coordinate
``delta_e_deg`` ``deg``            elevator deflection, trailing edge down +
``phi``         ``1``              fuel equivalence ratio
==============  =================  ===========================================================

The second axis is the Mach number, not the airspeed: the flight envelope is a rectangle in (h, M) but not
in (h, V). A lookup takes V [m/s] like :meth:`ForceModel.evaluate` and converts it with the US-1976 speed of
sound at the lookup altitude, M = V / a(h) (:func:`ahv.atmosphere.speed_of_sound_kernel`), exactly as the
build converted each node's Mach number to V. Angles are radians in every call and degrees on the axes
only.

Six outputs per node, the :data:`~ahv.forces.model.OUTPUT_NAMES` in kernel order:

===================  ======================  ==========================================================
variable             units attribute         meaning
===================  ======================  ==========================================================
``lift_N_per_m``     ``N/m``                 lift L per unit span (wind axes)
``drag_N_per_m``     ``N/m``                 drag D per unit span
``moment_Nm_per_m``  ``N m/m``               pitching moment M_y about the CG, nose up +
``thrust_N_per_m``   ``N/m``                 thrust T along the body axis
``N_f``              ``kg^0.5 m^0.5 s^-2``   generalised force of the fore-beam mode
``N_a``              ``kg^0.5 m^0.5 s^-2``   generalised force of the aft-beam mode
===================  ======================  ==========================================================

File schema (schema_version "1")
--------------------------------
A netCDF4 (HDF5) file, written with xarray's ``h5netcdf`` engine. Any tool that writes this layout (e.g.
a CFD post-processor) produces a table that :func:`load_table` accepts; it checks every row below and
raises :class:`~ahv.errors.ConfigError` naming the item that is wrong.

======================  ===========  ======================  ============  ==================================
item                    kind         dimensions              dtype         requirement
======================  ===========  ======================  ============  ==================================
the 7 axes above        coordinate   itself                  float         required; ``units`` as in the
                                                                           axes table (``1``, ``-`` or ``""``
                                                                           for mach / phi); >= 2 values,
                                                                           strictly increasing, uniform to
                                                                           1e-9 of the step
the 6 outputs above     variable     the 7 axes, any order   float         required; ``units`` as in the
                                                                           outputs table; NaN = node without
                                                                           data; +-inf rejected
``status``              variable     the 7 axes, any order   int8          optional; :mod:`ahv.errors` code
                                                                           per node (0 ok, 5 choking, ...);
                                                                           default 0 / 5 for finite / NaN
``schema_version``      attribute    -                       str           required, ``"1"``
provenance              attributes   -                       str           optional: ``source``,
                                                                           ``ahv_version``, ``git_revision``,
                                                                           ``vehicle_hash``,
                                                                           ``vehicle_toml``,
                                                                           ``force_options`` (JSON),
                                                                           ``grid`` (JSON), ``created_utc``,
                                                                           ``build_seconds``,
                                                                           ``build_threads``, ``cache_key``
======================  ===========  ======================  ============  ==================================

Lookup and out-of-range policy
------------------------------
:func:`table_lookup_kernel` finds the cell of each axis in O(1) (uniform axes) and interpolates
multilinearly over its 2^7 = 128 corners. By default (``policy="error"``) a coordinate outside its axis
(beyond a tolerance of 1e-9 of the step) returns ``BELOW_RANGE`` / ``ABOVE_RANGE`` and
:meth:`ForceTable.lookup` raises :class:`~ahv.errors.EnvelopeError` naming the axis, the value and the
range. A cell with a NaN corner of non-zero weight returns ``CHOKED`` (the NaNs come from thermal
choking) and the wrapper raises :class:`~ahv.errors.ThermalChokingError` (or the class matching the
corner nodes' stored status). So the table's usable envelope ends up to one node short of the model's.
``policy="clip"`` clamps each coordinate to its axis range instead (the table is constant beyond its
edges); it is never applied unless asked for.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import tempfile
import time
import warnings
from collections.abc import Mapping
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numba
import numpy as np

from ahv import __version__
from ahv._jit import kernel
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
from ahv.forces.model import OUTPUT_NAMES, ForceModel, Forces, forces_kernel
from ahv.provenance import git_revision
from ahv.units import DEG

__all__ = [
    "AXIS_NAMES",
    "AXIS_UNITS",
    "GRIDS",
    "OUTPUT_UNITS",
    "OUTPUT_VARIABLES",
    "POLICY_CLIP",
    "POLICY_ERROR",
    "SCHEMA_VERSION",
    "ForceTable",
    "TableCacheWarning",
    "TableGrid",
    "build_table",
    "cached_table",
    "load_table",
    "table_cache_key",
    "table_lookup_kernel",
]

SCHEMA_VERSION = "1"
"""Version of the file schema described in the module docstring."""
DEFAULT_SOURCE = "ahv first-principles model"
"""``source`` attribute of tables built by :func:`build_table`."""

AXIS_NAMES = ("altitude_m", "mach", "alpha_deg", "eta_f", "eta_a", "delta_e_deg", "phi")
"""Table axes, in storage order (``phi`` varies fastest)."""
AXIS_UNITS = {
    "altitude_m": "m",
    "mach": "1",
    "alpha_deg": "deg",
    "eta_f": "kg^0.5 m^0.5",
    "eta_a": "kg^0.5 m^0.5",
    "delta_e_deg": "deg",
    "phi": "1",
}
"""``units`` attribute of each axis coordinate."""
OUTPUT_VARIABLES = ("lift_N_per_m", "drag_N_per_m", "moment_Nm_per_m", "thrust_N_per_m", "N_f", "N_a")
"""File variable of each output, in the order of :data:`~ahv.forces.model.OUTPUT_NAMES`."""
OUTPUT_UNITS = {
    "lift_N_per_m": "N/m",
    "drag_N_per_m": "N/m",
    "moment_Nm_per_m": "N m/m",
    "thrust_N_per_m": "N/m",
    "N_f": "kg^0.5 m^0.5 s^-2",
    "N_a": "kg^0.5 m^0.5 s^-2",
}
"""``units`` attribute of each output variable."""
_DIMENSIONLESS = ("1", "-", "")

POLICY_ERROR = 0
"""Kernel flag: a coordinate outside its axis returns ``BELOW_RANGE`` / ``ABOVE_RANGE`` (default)."""
POLICY_CLIP = 1
"""Kernel flag: a coordinate outside its axis is clamped to the axis edge."""
_POLICIES = {"error": POLICY_ERROR, "clip": POLICY_CLIP}

_EDGE_TOL = 1e-9
"""Tolerance in units of the step: at the axis edges (out of range) and for snapping onto a node."""
_ENCODING = {"zlib": True, "complevel": 1, "shuffle": True}
"""netCDF4 encoding of each data variable (standard filters; readable by any netCDF4 / HDF5 tool)."""
_N_AXES = 7
_N_OUT = 6
_N_CORNERS = 1 << _N_AXES


class TableCacheWarning(UserWarning):
    """A cached force-table file was unreadable or stale and is being rebuilt."""


# --- grid ---------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class TableGrid:
    """Uniform nodes of the seven axes: ``n[k]`` values from ``start[k]`` to ``stop[k]`` (both included).

    Parameters
    ----------
    start, stop : tuple of 7 float
        First and last node of each axis of :data:`AXIS_NAMES`, in the axis units (m, -, deg, eta units,
        eta units, deg, -).
    n : tuple of 7 int
        Number of nodes per axis (>= 2).

    Raises
    ------
    ConfigError
        On a wrong length, a non-finite or non-increasing range, ``n < 2``, an altitude outside the US-1976
        range [-5000, 86000] m, Mach <= 0 or phi < 0.

    Examples
    --------
    >>> g = TableGrid.from_axes(altitude_m=(20e3, 30e3, 3), mach=(6, 8, 3), alpha_deg=(0, 4, 3),
    ...     eta_f=(0, 8, 2), eta_a=(0, 4, 2), delta_e_deg=(0, 20, 3), phi=(0.1, 0.4, 4))
    >>> g.n_nodes, g.step[0]
    (1296, 5000.0)
    """

    start: tuple[float, ...]
    stop: tuple[float, ...]
    n: tuple[int, ...]

    def __post_init__(self) -> None:
        for name in ("start", "stop", "n"):
            value = getattr(self, name)
            try:
                items = tuple(value)
            except TypeError:
                raise ConfigError(f"TableGrid.{name} must be a sequence of 7 values, got {value!r}") from None
            if len(items) != _N_AXES:
                raise ConfigError(
                    f"TableGrid.{name} must have one value per axis {AXIS_NAMES}, got {len(items)}"
                )
            for axis, x in zip(AXIS_NAMES, items, strict=True):
                if isinstance(x, (bool, np.bool_)) or not isinstance(
                    x, (int, float, np.integer, np.floating)
                ):
                    raise ConfigError(f"TableGrid.{name}[{axis!r}] must be a real number, got {x!r}")
                if name == "n" and int(x) != x:
                    raise ConfigError(f"TableGrid.n[{axis!r}] must be an integer, got {x!r}")
            object.__setattr__(self, name, tuple(int(x) if name == "n" else float(x) for x in items))
        for k, axis in enumerate(AXIS_NAMES):
            lo, hi, n = self.start[k], self.stop[k], self.n[k]
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise ConfigError(
                    f"TableGrid axis {axis!r}: start={lo:g} and stop={hi:g} must be finite with start < stop"
                )
            if n < 2:
                raise ConfigError(f"TableGrid axis {axis!r}: n={n} must be >= 2")
        if not (Z_MIN_M <= self.start[0] and self.stop[0] <= Z_MAX_M):
            raise ConfigError(
                f"TableGrid axis 'altitude_m' = [{self.start[0]:g}, {self.stop[0]:g}] m must lie inside the "
                f"US-1976 range [{Z_MIN_M:g}, {Z_MAX_M:g}] m"
            )
        if self.start[1] <= 0.0:
            raise ConfigError(f"TableGrid axis 'mach': start={self.start[1]:g} must be > 0")
        if self.start[6] < 0.0:
            raise ConfigError(f"TableGrid axis 'phi': start={self.start[6]:g} must be >= 0")

    @classmethod
    def from_axes(cls, **axes: tuple[float, float, int]) -> TableGrid:
        """Grid from ``axis_name=(start, stop, n)`` for each of the seven :data:`AXIS_NAMES`."""
        unknown = set(axes) - set(AXIS_NAMES)
        missing = [a for a in AXIS_NAMES if a not in axes]
        if unknown or missing:
            raise ConfigError(
                f"TableGrid.from_axes needs exactly the axes {AXIS_NAMES}; unknown: {sorted(unknown)}, "
                f"missing: {missing}"
            )
        for axis in AXIS_NAMES:
            if len(tuple(axes[axis])) != 3:
                raise ConfigError(f"TableGrid axis {axis!r} must be (start, stop, n), got {axes[axis]!r}")
        return cls(*(tuple(axes[a][j] for a in AXIS_NAMES) for j in range(3)))

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> TableGrid:
        """Inverse of :meth:`to_dict`."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"TableGrid.from_dict needs a mapping, got {type(data).__name__}")
        return cls.from_axes(**{k: tuple(v) for k, v in data.items()})

    @classmethod
    def builtin(cls, name: str) -> TableGrid:
        """A built-in grid by name (:data:`GRIDS`: ``"default"``, ``"coarse"``)."""
        try:
            return GRIDS[name]
        except KeyError:
            raise ConfigError(f"unknown table grid {name!r}; built-in grids: {', '.join(GRIDS)}") from None

    def to_dict(self) -> dict[str, list[float]]:
        """``{axis: [start, stop, n]}`` (JSON-friendly; used in the file and the cache key)."""
        return {a: [self.start[k], self.stop[k], self.n[k]] for k, a in enumerate(AXIS_NAMES)}

    @property
    def step(self) -> tuple[float, ...]:
        """Node spacing per axis, (stop - start) / (n - 1), in the axis units."""
        return tuple((b - a) / (n - 1) for a, b, n in zip(self.start, self.stop, self.n, strict=True))

    @property
    def shape(self) -> tuple[int, ...]:
        """Nodes per axis (same as ``n``)."""
        return self.n

    @property
    def n_nodes(self) -> int:
        """Total number of nodes."""
        return math.prod(self.n)

    def nodes(self, axis: str) -> np.ndarray:
        """Node values of one axis, ``start + i * step`` [axis units]."""
        k = _axis_index(axis)
        return self.start[k] + np.arange(self.n[k]) * self.step[k]

    def subgrid(self, **ranges: tuple[float, float]) -> TableGrid:
        """The smallest grid of *this grid's nodes* covering ``axis=(lo, hi)`` for the axes given.

        Axes not given keep their full range. The result has the same steps and node positions (to
        rounding), so a table built on it interpolates exactly as this grid's table does inside it.
        """
        start, stop, n = list(self.start), list(self.stop), list(self.n)
        for axis, (lo, hi) in ranges.items():
            k = _axis_index(axis)
            a, h = self.start[k], self.step[k]
            i0 = max(0, math.floor((lo - a) / h + _EDGE_TOL))
            i1 = min(self.n[k] - 1, math.ceil((hi - a) / h - _EDGE_TOL))
            i1 = max(i1, i0 + 1)
            if i1 > self.n[k] - 1:
                i0, i1 = self.n[k] - 2, self.n[k] - 1
            start[k], stop[k], n[k] = a + i0 * h, a + i1 * h, i1 - i0 + 1
        return TableGrid(tuple(start), tuple(stop), tuple(n))

    def __str__(self) -> str:
        axes = ", ".join(
            f"{a}=[{self.start[k]:g}, {self.stop[k]:g}] x{self.n[k]}" for k, a in enumerate(AXIS_NAMES)
        )
        return f"TableGrid({axes}; {self.n_nodes} nodes)"


def _axis_index(axis: str) -> int:
    try:
        return AXIS_NAMES.index(axis)
    except ValueError:
        raise ConfigError(f"unknown table axis {axis!r}; axes: {', '.join(AXIS_NAMES)}") from None


GRIDS: dict[str, TableGrid] = {
    # default: steps 1250 m, M 1, 1 deg, 7.5, 6, 2 deg, 0.1; 4 062 240 nodes (195 MB of float64). Sized by
    # measurement: near trim the error is dominated by altitude (p ~ exp(-h/H)) and the elevator and alpha
    # (convex drag), and the per-axis errors add almost linearly; these steps give ~0.7 % RMS drag error
    # (the worst output) near the M8 / 26 km trim; the build takes ~5 s on 2 cores, ~8 s on one
    # (tests/test_table.py, benchmarks/bench_forces.py).
    "default": TableGrid.from_axes(
        altitude_m=(20_000.0, 35_000.0, 13),
        mach=(5.0, 10.0, 6),
        alpha_deg=(-5.0, 10.0, 16),
        eta_f=(-10.0, 20.0, 5),
        eta_a=(-4.0, 8.0, 3),
        delta_e_deg=(-30.0, 30.0, 31),
        phi=(0.0, 0.6, 7),
    ),
    # coarse: a few nodes per axis over the same box, for tests and CI (builds in well under a second)
    "coarse": TableGrid.from_axes(
        altitude_m=(20_000.0, 35_000.0, 3),
        mach=(5.0, 10.0, 3),
        alpha_deg=(-5.0, 10.0, 4),
        eta_f=(-10.0, 20.0, 3),
        eta_a=(-4.0, 8.0, 3),
        delta_e_deg=(-30.0, 30.0, 4),
        phi=(0.0, 0.6, 4),
    ),
}
"""Built-in grids; both cover M 5-10, h 20-35 km, alpha -5..10 deg, eta_f -10..20, eta_a -4..8,
delta_e -30..30 deg and phi 0..0.6 (actuator limit 0.55; thermal choking at some corners)."""


def _resolve_grid(grid: str | TableGrid) -> TableGrid:
    if isinstance(grid, TableGrid):
        return grid
    if isinstance(grid, str):
        return TableGrid.builtin(grid)
    raise ConfigError(f"grid must be a TableGrid or a built-in name ({', '.join(GRIDS)}), got {grid!r}")


# --- compiled kernels ---------------------------------------------------------------------------------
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


@kernel(inline=True)
def _node_strides(n):
    """C-order strides in nodes of the first six axes (the last axis has stride 1)."""
    k5 = n[6]
    k4 = k5 * n[5]
    k3 = k4 * n[4]
    k2 = k3 * n[3]
    k1 = k2 * n[2]
    return k1 * n[1], k1, k2, k3, k4, k5


@kernel(allocates=True)
def _rigid_slice_data(start, step, n, data, n_out):
    """Node data of :meth:`ForceTable.rigid_slice`: the multilinear value at eta = 0 at every (h, M, a, de,
    phi) node.

    At a node of the other five axes only the four (eta_f, eta_a) corners around eta = 0 carry weight, so
    each value is their bilinear combination, summed in the order of :func:`_corner_sum` (the same value as
    a lookup there); a NaN corner of non-zero weight makes the row NaN, as a lookup reports it choked.
    """
    out = np.full((n_out[0] * n_out[1] * n_out[2] * 4 * n_out[5] * n_out[6], _N_OUT), np.nan)
    i3, t3, st3 = _locate(0.0, start[3], step[3], n[3], POLICY_ERROR)
    i4, t4, st4 = _locate(0.0, start[4], step[4], n[4], POLICY_ERROR)
    if st3 != OK or st4 != OK:  # eta = 0 outside the table: no rigid slice values
        return out
    k0, k1, k2, k3, k4, k5 = _node_strides(n)
    acc = np.empty(_N_OUT)
    row = 0
    for i0 in range(n[0]):
        for i1 in range(n[1]):
            for i2 in range(n[2]):
                for _ in range(4):  # (eta_f, eta_a) nodes (0,0), (0,1), (1,0), (1,1): the same values
                    for i5 in range(n[5]):
                        for i6 in range(n[6]):
                            node = i0 * k0 + i1 * k1 + i2 * k2 + i3 * k3 + i4 * k4 + i5 * k5 + i6
                            acc[:] = 0.0
                            choked = False
                            for b3 in range(2):
                                w3 = t3 if b3 else 1.0 - t3
                                for b4 in range(2):
                                    w = w3 * (t4 if b4 else 1.0 - t4)
                                    if w == 0.0:
                                        continue
                                    r = node + b3 * k3 + b4 * k4
                                    for j in range(_N_OUT):
                                        choked |= math.isnan(data[r, j])
                                        acc[j] += w * data[r, j]
                            if not choked:
                                out[row] = acc
                            row += 1
    return out


@kernel(inline=True)
def _locate(x, start, step, n, policy):
    """Cell index i (0 <= i <= n - 2), fraction t in [0, 1] and status of coordinate x on a uniform axis.

    Within ``_EDGE_TOL`` steps of a node, x snaps onto it, so node values are reproduced exactly and a
    lookup on a node never touches a neighbouring NaN node.
    """
    s = (x - start) / step
    last = n - 1
    if s < 0.0:
        if s < -_EDGE_TOL and policy != POLICY_CLIP:
            return 0, 0.0, BELOW_RANGE
        s = 0.0
    elif s > last:
        if s > last + _EDGE_TOL and policy != POLICY_CLIP:
            return 0, 0.0, ABOVE_RANGE
        s = float(last)
    r = math.floor(s + 0.5)
    if abs(s - r) < _EDGE_TOL:
        s = r
    i = int(s)
    if i > n - 2:
        i = n - 2
    return i, s - i, OK


@kernel(inline=True)
def _locate_state(h, v, alpha, eta_f, eta_a, start, step, n, policy):
    """Cells and fractions of the first five axes at (h, V, alpha, eta_f, eta_a), and a status.

    The Mach coordinate uses the US-1976 speed of sound at ``h``; alpha is converted to degrees.
    """
    i0, t0, st = _locate(h, start[0], step[0], n[0], policy)
    if st != OK:
        return 0, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, st
    a = speed_of_sound_kernel(h)
    if not a > 0.0:  # altitude outside US-1976 (only reachable with a user table and policy clip)
        return 0, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, ABOVE_RANGE if h > 0.0 else BELOW_RANGE
    i1, t1, st = _locate(v / a, start[1], step[1], n[1], policy)
    if st != OK:
        return 0, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, st
    i2, t2, st = _locate(alpha / DEG, start[2], step[2], n[2], policy)
    if st != OK:
        return 0, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, st
    i3, t3, st = _locate(eta_f, start[3], step[3], n[3], policy)
    if st != OK:
        return 0, 0, 0, 0, 0, 0.0, 0.0, 0.0, 0.0, 0.0, st
    i4, t4, st = _locate(eta_a, start[4], step[4], n[4], policy)
    return i0, i1, i2, i3, i4, t0, t1, t2, t3, t4, st


# The lookup kernels from here on allocate nothing, like every per-step kernel of a simulation; the
# interpolation sums may contract FMAs (ahv._jit).
@kernel(contract=True)
def table_lookup_kernel(
    h, v, alpha, eta_f, eta_a, delta_e, phi, start, step, n, data, policy=POLICY_ERROR, cache=None
):  # fmt: skip
    """Multilinear lookup of the six forces at one state (compiled; never raises).

    Parameters
    ----------
    h : float
        Geometric altitude [m].
    v : float
        Airspeed [m/s]; converted to the Mach axis with the US-1976 speed of sound at ``h``.
    alpha, delta_e : float
        Angle of attack and elevator deflection [rad] (the axes are in degrees).
    eta_f, eta_a : float
        Beam-mode generalised coordinates [kg^0.5 m^0.5].
    phi : float
        Fuel equivalence ratio [-].
    start, step : ndarray of float64, shape (7,)
        First node and spacing of each axis of :data:`AXIS_NAMES` [axis units].
    n : ndarray of int64, shape (7,)
        Nodes per axis.
    data : ndarray of float64, shape (prod(n), 6), C-contiguous
        Node values, flat index in C order of the axes.
    policy : int
        :data:`POLICY_ERROR` (default) or :data:`POLICY_CLIP`.
    cache : ndarray of float64, shape (CORNER_CACHE_SIZE,), optional
        The corners of the last cell looked up (:func:`new_corner_cache`): a caller that looks up many
        nearby states (an integrator) passes one, and the corners are gathered only when the cell changes.

    Returns
    -------
    lift, drag, moment, thrust, n_f, n_a : float
        As :func:`~ahv.forces.model.forces_kernel`; NaN unless ``status == OK``.
    status : int
        ``OK``; ``NONFINITE``; ``BELOW_RANGE`` / ``ABOVE_RANGE`` (a coordinate off its axis, policy
        error; or an altitude outside US-1976 under either policy); ``CHOKED`` (a corner with non-zero
        weight is NaN).

    Notes
    -----
    O(1) per axis: s = (x - start) / step, i = min(floor(s), n - 2), t = s - i (s snaps to a node
    within 1e-9); then :func:`_corner_sum` over the 128 corners of the cell (~0.25 us per call), or with a
    cache :func:`_cached_corner_sum`. Corners of zero weight do not count. No allocation.
    """
    nan = np.nan
    if not (
        math.isfinite(h) and math.isfinite(v) and math.isfinite(alpha) and math.isfinite(eta_f)
        and math.isfinite(eta_a) and math.isfinite(delta_e) and math.isfinite(phi)
    ):  # fmt: skip
        return nan, nan, nan, nan, nan, nan, NONFINITE
    i0, i1, i2, i3, i4, t0, t1, t2, t3, t4, st = _locate_state(
        h, v, alpha, eta_f, eta_a, start, step, n, policy
    )
    if st != OK:
        return nan, nan, nan, nan, nan, nan, st
    i5, t5, st = _locate(delta_e / DEG, start[5], step[5], n[5], policy)
    if st != OK:
        return nan, nan, nan, nan, nan, nan, st
    i6, t6, st = _locate(phi, start[6], step[6], n[6], policy)
    if st != OK:
        return nan, nan, nan, nan, nan, nan, st
    if cache is None:
        return _corner_sum(i0, i1, i2, i3, i4, i5, i6, t0, t1, t2, t3, t4, t5, t6, n, data)
    return _cached_corner_sum(i0, i1, i2, i3, i4, i5, i6, t0, t1, t2, t3, t4, t5, t6, n, data, cache)


CORNER_CACHE_SIZE = 1 + (_N_OUT + 1) * _N_CORNERS
"""Length of a corner cache: the cell's node index, its 128 corners output-major, 128 weights."""


def new_corner_cache() -> np.ndarray:
    """An empty corner cache for :func:`table_lookup_kernel` (it holds no cell yet)."""
    return np.full(CORNER_CACHE_SIZE, -1.0)


@kernel(contract=True, reassoc=True)
def _cached_corner_sum(i0, i1, i2, i3, i4, i5, i6, t0, t1, t2, t3, t4, t5, t6, n, data, cache):
    """:func:`_corner_sum` through a cache of the cell's corners (same value to rounding).

    When the cell differs from the cached one, its 128 corners are gathered output-major into ``cache``;
    the 128 tensor-product weights and six dot products then run over contiguous memory, which the compiler
    vectorises (reassociation allowed; measured ~2x faster than the scattered sum when the cell repeats, as
    it does from step to step of an integrator). A NaN result is settled by :func:`_corner_sum_careful`.
    """
    k0, k1, k2, k3, k4, k5 = _node_strides(n)
    node = i0 * k0 + i1 * k1 + i2 * k2 + i3 * k3 + i4 * k4 + i5 * k5 + i6
    nc = _N_CORNERS
    if cache[0] != node:
        for c in range(nc):  # corner c takes the upper node of axis k where bit 6 - k of c is set
            off = node + (k0 if c & 64 else 0) + (k1 if c & 32 else 0) + (k2 if c & 16 else 0)
            off += (k3 if c & 8 else 0) + (k4 if c & 4 else 0) + (k5 if c & 2 else 0) + (c & 1)
            for j in range(_N_OUT):
                cache[1 + j * nc + c] = data[off, j]
        cache[0] = node
    w = 1 + _N_OUT * nc
    cache[w] = 1.0
    m = 1
    for t in (t6, t5, t4, t3, t2, t1, t0):  # doubling: weights of the last k axes, lowest bits first
        u = 1.0 - t
        for c in range(m):
            cache[w + m + c] = cache[w + c] * t
            cache[w + c] = cache[w + c] * u
        m *= 2
    r0 = r1 = r2 = r3 = r4 = r5 = 0.0
    for c in range(nc):
        wc = cache[w + c]
        r0 += wc * cache[1 + c]
        r1 += wc * cache[1 + nc + c]
        r2 += wc * cache[1 + 2 * nc + c]
        r3 += wc * cache[1 + 3 * nc + c]
        r4 += wc * cache[1 + 4 * nc + c]
        r5 += wc * cache[1 + 5 * nc + c]
    if math.isnan(r0 + r1 + r2 + r3 + r4 + r5):
        return _corner_sum_careful(node, k0, k1, k2, k3, k4, k5, t0, t1, t2, t3, t4, t5, t6, data)
    return r0, r1, r2, r3, r4, r5, OK


@kernel
def design_lookup_kernel(h, v, alpha, delta_e, phi, start, step, n, data, policy, out):
    """Lift, drag, moment and thrust at eta_f = eta_a = 0 for four inputs, sharing one locate.

    The controller's rigid design model (paper Section 4) needs the forces at (delta_e, phi), (0, phi),
    (delta_e, 0) and (0, 0) for the Eq. (43) control effectiveness relative to zero input. The first five
    axes are located once (one atmosphere call); each of the four rows is then one :func:`_corner_sum`.
    On a table whose eta axes are the nodes {0, 1} (:meth:`ForceTable.rigid_slice`) the eta = 0 weights are
    exactly 0 or 1 and each row visits 32 corners.

    Parameters
    ----------
    h, v, alpha, delta_e, phi : float
        As :func:`table_lookup_kernel`.
    start, step, n, data, policy
        As :func:`table_lookup_kernel`.
    out : ndarray (4, 4)
        Receives rows (delta_e, phi), (0, phi), (delta_e, 0), (0, 0) of (lift, drag, moment, thrust).

    Returns
    -------
    int
        ``OK`` or the status of the first failing lookup (``out`` then incomplete).
    """
    if not (
        math.isfinite(h) and math.isfinite(v) and math.isfinite(alpha) and math.isfinite(delta_e)
        and math.isfinite(phi)
    ):  # fmt: skip
        return NONFINITE
    i0, i1, i2, i3, i4, t0, t1, t2, t3, t4, st = _locate_state(h, v, alpha, 0.0, 0.0, start, step, n, policy)
    if st != OK:
        return st
    de_i, de_t, st = _locate(delta_e / DEG, start[5], step[5], n[5], policy)
    if st != OK:
        return st
    de0_i, de0_t, st = _locate(0.0, start[5], step[5], n[5], policy)
    if st != OK:
        return st
    ph_i, ph_t, st = _locate(phi, start[6], step[6], n[6], policy)
    if st != OK:
        return st
    ph0_i, ph0_t, st = _locate(0.0, start[6], step[6], n[6], policy)
    if st != OK:
        return st
    for k in range(4):
        for j in range(4):
            out[k, j] = 0.0
    _design_corner_sum(i0, i1, i2, i3, i4, t0, t1, t2, t3, t4, de_i, de_t, de0_i, de0_t, ph_i, ph_t, ph0_i,
                       ph0_t, n, data, out)  # fmt: skip
    for k in range(4):
        if math.isnan(out[k, 0] + out[k, 1] + out[k, 2] + out[k, 3]):  # settle NaN corners as the lookup does
            i5, t5 = (de_i, de_t) if k == 0 or k == 2 else (de0_i, de0_t)
            i6, t6 = (ph_i, ph_t) if k < 2 else (ph0_i, ph0_t)
            lift, drag, moment, thrust, _, _, st = _corner_sum(
                i0, i1, i2, i3, i4, i5, i6, t0, t1, t2, t3, t4, t5, t6, n, data
            )
            if st != OK:
                return st
            out[k, 0], out[k, 1], out[k, 2], out[k, 3] = lift, drag, moment, thrust
    return OK


@kernel(contract=True)
def _design_corner_sum(i0, i1, i2, i3, i4, t0, t1, t2, t3, t4, de_i, de_t, de0_i, de0_t, ph_i, ph_t, ph0_i,
                       ph0_t, n, data, out):  # fmt: skip
    """Add the multilinear (L, D, M, T) of the four :func:`design_lookup_kernel` rows into ``out``.

    One pass over the blocks of the first five axes (32, enumerated by the bits of b; zero weights skipped,
    so 8 on the eta = 0 slice) serves all four rows; in each block a row adds its (delta_e, phi) corners of
    non-zero weight (1, 2 or 4: delta_e = 0 and phi = 0 are nodes of the built-in grids). NaN corners are
    not skipped here; the caller settles a NaN row with :func:`_corner_sum`.
    """
    zero = np.uint64(0)
    one = np.uint64(1)
    k0, k1, k2, k3, k4, k5 = _node_strides(n)  # unsigned: no wraparound checks on the offsets
    s0, s1, s2 = np.uint64(k0), np.uint64(k1), np.uint64(k2)
    s3, s4, s5 = np.uint64(k3), np.uint64(k4), np.uint64(k5)
    base = np.uint64(i0) * s0 + np.uint64(i1) * s1 + np.uint64(i2) * s2 + np.uint64(i3) * s3
    base += np.uint64(i4) * s4
    for b in range(32):
        w = (t0 if b & 16 else 1.0 - t0) * (t1 if b & 8 else 1.0 - t1) * (t2 if b & 4 else 1.0 - t2)
        w *= (t3 if b & 2 else 1.0 - t3) * (t4 if b & 1 else 1.0 - t4)
        if w == 0.0:
            continue
        p = base + (s0 if b & 16 else zero) + (s1 if b & 8 else zero) + (s2 if b & 4 else zero)
        p += (s3 if b & 2 else zero) + (s4 if b & 1 else zero)
        for k in range(4):
            with_de = k == 0 or k == 2
            i5, t5 = (de_i, de_t) if with_de else (de0_i, de0_t)
            i6, t6 = (ph_i, ph_t) if k < 2 else (ph0_i, ph0_t)
            q = p + np.uint64(i5) * s5 + np.uint64(i6)
            for c in range(4):
                wc = w * (t5 if c & 2 else 1.0 - t5) * (t6 if c & 1 else 1.0 - t6)
                if wc == 0.0:
                    continue
                r = q + (s5 if c & 2 else zero) + (one if c & 1 else zero)
                out[k, 0] += wc * data[r, 0]
                out[k, 1] += wc * data[r, 1]
                out[k, 2] += wc * data[r, 2]
                out[k, 3] += wc * data[r, 3]


@kernel(contract=True)
def _corner_sum(i0, i1, i2, i3, i4, i5, i6, t0, t1, t2, t3, t4, t5, t6, n, data):
    """Multilinear value of the six outputs in cell (i0 .. i6) at fractions (t0 .. t6), and a status.

    The sum over the 128 corners of prod_k (t_k or 1 - t_k) times the corner's node values, as nested loops
    over the first five axes (32 weights built up level by level, zero weights skipped); each block adds
    its weight times two runs of 12 contiguous floats (nodes (i5, i6), (i5, i6 + 1) and (i5 + 1, i6),
    (i5 + 1, i6 + 1)), and the (delta_e, phi) bilinear weights are applied once at the end. Offsets are
    unsigned, so the compiler drops the negative-index wraparound (it cost ~30 % of the loop); FMA
    contraction is allowed. A NaN in a zero-weight (delta_e, phi) node may poison this sum, so a NaN result
    is settled by :func:`_corner_sum_careful`, which returns ``CHOKED`` only for a NaN corner of non-zero
    weight.
    """
    zero = np.uint64(0)
    one = np.uint64(1)
    k0, k1, k2, k3, k4, k5 = _node_strides(n)  # unsigned: no wraparound checks on the offsets
    s0, s1, s2 = np.uint64(k0), np.uint64(k1), np.uint64(k2)
    s3, s4, s5 = np.uint64(k3), np.uint64(k4), np.uint64(k5)
    base = (
        np.uint64(i0) * s0 + np.uint64(i1) * s1 + np.uint64(i2) * s2 + np.uint64(i3) * s3
        + np.uint64(i4) * s4 + np.uint64(i5) * s5 + np.uint64(i6)
    )  # fmt: skip
    p0 = p1 = p2 = p3 = p4 = p5 = p6 = p7 = p8 = p9 = p10 = p11 = 0.0
    q0 = q1 = q2 = q3 = q4 = q5 = q6 = q7 = q8 = q9 = q10 = q11 = 0.0
    for b0 in range(2):
        w0 = t0 if b0 else 1.0 - t0
        if w0 == 0.0:
            continue
        o0 = base + (s0 if b0 else zero)
        for b1 in range(2):
            w1 = w0 * (t1 if b1 else 1.0 - t1)
            if w1 == 0.0:
                continue
            o1 = o0 + (s1 if b1 else zero)
            for b2 in range(2):
                w2 = w1 * (t2 if b2 else 1.0 - t2)
                if w2 == 0.0:
                    continue
                o2 = o1 + (s2 if b2 else zero)
                for b3 in range(2):
                    w3 = w2 * (t3 if b3 else 1.0 - t3)
                    if w3 == 0.0:
                        continue
                    o3 = o2 + (s3 if b3 else zero)
                    for b4 in range(2):
                        w = w3 * (t4 if b4 else 1.0 - t4)
                        if w == 0.0:
                            continue
                        p = o3 + (s4 if b4 else zero)
                        q = p + s5
                        p0 += w * data[p, 0]
                        p1 += w * data[p, 1]
                        p2 += w * data[p, 2]
                        p3 += w * data[p, 3]
                        p4 += w * data[p, 4]
                        p5 += w * data[p, 5]
                        p6 += w * data[p + one, 0]
                        p7 += w * data[p + one, 1]
                        p8 += w * data[p + one, 2]
                        p9 += w * data[p + one, 3]
                        p10 += w * data[p + one, 4]
                        p11 += w * data[p + one, 5]
                        q0 += w * data[q, 0]
                        q1 += w * data[q, 1]
                        q2 += w * data[q, 2]
                        q3 += w * data[q, 3]
                        q4 += w * data[q, 4]
                        q5 += w * data[q, 5]
                        q6 += w * data[q + one, 0]
                        q7 += w * data[q + one, 1]
                        q8 += w * data[q + one, 2]
                        q9 += w * data[q + one, 3]
                        q10 += w * data[q + one, 4]
                        q11 += w * data[q + one, 5]
    u00 = (1.0 - t5) * (1.0 - t6)
    u01 = (1.0 - t5) * t6
    u10 = t5 * (1.0 - t6)
    u11 = t5 * t6
    lift = u00 * p0 + u01 * p6 + u10 * q0 + u11 * q6
    drag = u00 * p1 + u01 * p7 + u10 * q1 + u11 * q7
    moment = u00 * p2 + u01 * p8 + u10 * q2 + u11 * q8
    thrust = u00 * p3 + u01 * p9 + u10 * q3 + u11 * q9
    n_f = u00 * p4 + u01 * p10 + u10 * q4 + u11 * q10
    n_a = u00 * p5 + u01 * p11 + u10 * q5 + u11 * q11
    if math.isnan(lift + drag + moment + thrust + n_f + n_a):
        k0, k1, k2, k3, k4, k5 = _node_strides(n)
        node = i0 * k0 + i1 * k1 + i2 * k2 + i3 * k3 + i4 * k4 + i5 * k5 + i6
        return _corner_sum_careful(node, k0, k1, k2, k3, k4, k5, t0, t1, t2, t3, t4, t5, t6, data)
    return lift, drag, moment, thrust, n_f, n_a, OK


@kernel
def _corner_sum_careful(base, s0, s1, s2, s3, s4, s5, t0, t1, t2, t3, t4, t5, t6, data):
    """Corner loop that skips zero weights and returns ``CHOKED`` on a NaN corner of non-zero weight.

    Corner c (0 <= c < 128) takes the upper node of axis k where bit 6 - k of c is set.
    """
    nan = np.nan
    lift = drag = moment = thrust = n_f = n_a = 0.0
    for c in range(128):
        w = (t0 if c & 64 else 1.0 - t0) * (t1 if c & 32 else 1.0 - t1) * (t2 if c & 16 else 1.0 - t2)
        w *= (t3 if c & 8 else 1.0 - t3) * (t4 if c & 4 else 1.0 - t4)
        w *= (t5 if c & 2 else 1.0 - t5) * (t6 if c & 1 else 1.0 - t6)
        if w == 0.0:
            continue
        off = base + (s0 if c & 64 else 0) + (s1 if c & 32 else 0) + (s2 if c & 16 else 0)
        off += (s3 if c & 8 else 0) + (s4 if c & 4 else 0) + (s5 if c & 2 else 0) + (c & 1)
        r0 = data[off, 0]
        r1 = data[off, 1]
        r2 = data[off, 2]
        r3 = data[off, 3]
        r4 = data[off, 4]
        r5 = data[off, 5]
        if math.isnan(r0 + r1 + r2 + r3 + r4 + r5):
            return nan, nan, nan, nan, nan, nan, CHOKED
        lift += w * r0
        drag += w * r1
        moment += w * r2
        thrust += w * r3
        n_f += w * r4
        n_a += w * r5
    return lift, drag, moment, thrust, n_f, n_a, OK


# --- the table object ---------------------------------------------------------------------------------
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
        if data.shape != (grid.n_nodes, _N_OUT):
            raise ConfigError(f"ForceTable data has shape {data.shape}, expected ({grid.n_nodes}, {_N_OUT})")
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
        for arr in (self.data, self.status, self.start, self.step, self.n):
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
        data = _rigid_slice_data(self.start, self.step, self.n, self.data, np.array(grid.n, dtype=np.int64))
        sliced = ForceTable(grid, data, attrs=self.attrs | {"derived": "eta_f = eta_a = 0 slice"})
        self._rigid_slice = sliced
        return sliced

    @property
    def kernel_arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(start, step, n, data)``: the arguments of :func:`table_lookup_kernel` after the state."""
        return self.start, self.step, self.n, self.data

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
        flag = _policy_flag(policy)
        state = (altitude_m, velocity_m_s, alpha, eta_f, eta_a, delta_e, phi)
        args = tuple(float(x) for x in state)
        *out, status = table_lookup_kernel(*args, self.start, self.step, self.n, self.data, flag)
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
                _, _, st = _locate(coords[k], self.start[k], self.step[k], self.n[k], flag)
                if st != OK:
                    lo, hi = self.grid.start[k], self.grid.stop[k]
                    side = "below" if st == BELOW_RANGE else "above"
                    unit = "" if AXIS_UNITS[axis] in _DIMENSIONLESS else f" {AXIS_UNITS[axis]}"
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
        cell = [_locate(coords[k], self.start[k], self.step[k], self.n[k], flag) for k in range(_N_AXES)]
        strides = np.array([math.prod(self.grid.n[k + 1 :]) for k in range(_N_AXES)], dtype=np.int64)
        base = sum(int(c[0]) * int(s) for c, s in zip(cell, strides, strict=True))
        found = []
        for c in range(_N_CORNERS):
            bits = [(c >> (_N_AXES - 1 - k)) & 1 for k in range(_N_AXES)]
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
        path.parent.mkdir(parents=True, exist_ok=True)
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


def _policy_flag(policy: str) -> int:
    try:
        return _POLICIES[policy]
    except (KeyError, TypeError):
        raise ConfigError(f"policy={policy!r} must be one of {', '.join(_POLICIES)}") from None


# --- build --------------------------------------------------------------------------------------------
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
    grid = _resolve_grid(grid)
    n_nodes = grid.n_nodes
    data = np.empty((n_nodes, _N_OUT))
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
        x = [grid.start[k] + int(idx[k]) * grid.step[k] for k in range(_N_AXES)]
        v = x[1] * speed_of_sound_kernel(x[0])
        *out, st = forces_kernel(x[0], v, x[2] * DEG, x[3], x[4], x[5] * DEG, x[6], model.params, no_diag)
        if int(status[flat]) != st and not (st == OK and status[flat] == -1):
            return False
        if st == OK and not np.allclose(data[flat], out, rtol=1e-9, atol=0.0, equal_nan=True):
            return False
    return True


# --- load ---------------------------------------------------------------------------------------------
def _uniform_axis(name: str, values: np.ndarray) -> tuple[float, float, int]:
    if values.ndim != 1 or values.size < 2:
        raise ConfigError(f"table axis {name!r} must be 1-D with >= 2 nodes, got shape {values.shape}")
    if not np.isfinite(values).all():
        raise ConfigError(f"table axis {name!r} has non-finite values")
    diffs = np.diff(values)
    n = values.size
    step = (values[-1] - values[0]) / (n - 1)
    if not step > 0.0 or (diffs <= 0.0).any():
        raise ConfigError(f"table axis {name!r} must be strictly increasing")
    worst = float(np.max(np.abs(values - (values[0] + np.arange(n) * step))))
    if worst > _EDGE_TOL * step + 4 * np.finfo(float).eps * float(np.max(np.abs(values))):
        raise ConfigError(
            f"table axis {name!r} is not uniform: a node deviates by {worst:.3g} from start + i * step "
            f"(step {step:.6g}); the lookup needs uniform axes"
        )
    return float(values[0]), float(values[-1]), n


def _check_units(kind: str, name: str, attrs: Mapping[str, Any], expected: str) -> None:
    got = attrs.get("units")
    if got is None:
        raise ConfigError(f"table {kind} {name!r} has no 'units' attribute; expected {expected!r}")
    got = str(got).strip()
    ok = got in _DIMENSIONLESS if expected in _DIMENSIONLESS else got == expected
    if not ok:
        raise ConfigError(f"table {kind} {name!r} has units {got!r}; expected {expected!r}")


def load_table(path: str | os.PathLike[str]) -> ForceTable:
    """Read and validate a force-table file (schema in the module docstring).

    Parameters
    ----------
    path : path
        A netCDF4 file written by :meth:`ForceTable.save` or by another tool in the same schema.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    ConfigError
        If the file is not readable as netCDF4 or breaks the schema (missing dimension, variable or
        attribute, wrong units, non-uniform or non-increasing axis, +-inf data, wrong schema version);
        the message names what is wrong.
    """
    import xarray as xr

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"force table file {str(path)!r} does not exist")
    try:
        ds = xr.open_dataset(path, engine="h5netcdf")
    except Exception as exc:  # noqa: BLE001 - any reader failure means "not a table file"
        raise ConfigError(
            f"{path}: not a readable netCDF4 force table ({type(exc).__name__}: {exc})"
        ) from exc
    with ds:
        try:
            return _from_dataset(ds, path)
        except ConfigError as exc:
            raise ConfigError(f"{path}: {exc}") from exc
        except (OSError, ValueError, KeyError) as exc:
            raise ConfigError(f"{path}: unreadable force table ({type(exc).__name__}: {exc})") from exc


def _from_dataset(ds: Any, path: Path | None) -> ForceTable:
    version = ds.attrs.get("schema_version")
    if version is None:
        raise ConfigError("missing global attribute 'schema_version' (expected '1')")
    if str(version) != SCHEMA_VERSION:
        raise ConfigError(f"schema_version={version!r} is not supported (expected {SCHEMA_VERSION!r})")
    axes = []
    for name in AXIS_NAMES:
        if name not in ds.dims:
            raise ConfigError(f"missing dimension {name!r} (required axes: {', '.join(AXIS_NAMES)})")
        if name not in ds.coords:
            raise ConfigError(f"dimension {name!r} has no coordinate variable")
        coord = ds.coords[name]
        _check_units("axis", name, coord.attrs, AXIS_UNITS[name])
        axes.append(_uniform_axis(name, np.asarray(coord.values, dtype=np.float64)))
    grid = TableGrid(*(tuple(ax[j] for ax in axes) for j in range(3)))
    data = np.empty((grid.n_nodes, _N_OUT))
    for j, name in enumerate(OUTPUT_VARIABLES):
        if name not in ds.data_vars:
            raise ConfigError(f"missing data variable {name!r} (required: {', '.join(OUTPUT_VARIABLES)})")
        var = ds[name]
        if set(var.dims) != set(AXIS_NAMES) or len(var.dims) != _N_AXES:
            raise ConfigError(f"variable {name!r} has dimensions {var.dims}; expected {AXIS_NAMES}")
        _check_units("variable", name, var.attrs, OUTPUT_UNITS[name])
        values = np.asarray(var.transpose(*AXIS_NAMES).values, dtype=np.float64)
        if np.isinf(values).any():
            raise ConfigError(f"variable {name!r} contains +-inf (use NaN for nodes without data)")
        data[:, j] = values.reshape(-1)
    status = None
    if "status" in ds.data_vars:
        var = ds["status"]
        if set(var.dims) != set(AXIS_NAMES) or len(var.dims) != _N_AXES:
            raise ConfigError(f"variable 'status' has dimensions {var.dims}; expected {AXIS_NAMES}")
        status = np.asarray(var.transpose(*AXIS_NAMES).values).reshape(-1).astype(np.int8)
    attrs = {k: str(v) for k, v in ds.attrs.items()}
    return ForceTable(grid, data, status, attrs, path=path)


# --- cache --------------------------------------------------------------------------------------------
def table_cache_key(model: ForceModel, grid: str | TableGrid = "default") -> str:
    """SHA-256 of (vehicle hash, force options, grid, schema version, ahv version): the cache identity."""
    grid = _resolve_grid(grid)
    payload = {
        "vehicle_hash": model.vehicle.hash(),
        "force_options": model.options.to_dict(),
        "grid": grid.to_dict(),
        "schema_version": SCHEMA_VERSION,
        "ahv_version": __version__,
    }
    return hashlib.sha256(json.dumps(payload, sort_keys=True).encode("utf-8")).hexdigest()


def _cache_dir(cache_dir: str | os.PathLike[str] | None) -> Path:
    if cache_dir is not None:
        return Path(cache_dir)
    env = os.environ.get("AHV_CACHE_DIR")
    if env:
        return Path(env)
    import platformdirs

    return Path(platformdirs.user_cache_dir("ahv"))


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
    grid = _resolve_grid(grid)
    key = table_cache_key(model, grid)
    path = _cache_dir(cache_dir) / f"force_table_{key[:32]}.nc"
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
                stacklevel=2,
            )
    table = build_table(model, grid, progress=progress)
    table.attrs["cache_key"] = key
    table.save(path)
    _save_fast(table, fast)
    return table


def _save_fast(table: ForceTable, fast: Path) -> None:
    """Raw copy of a cached table's data and status beside its netCDF file (memory-mapped on load).

    The netCDF file stays the exchange format; reading and decompressing its ~200 MB takes ~2 s, which
    would dominate the start of every simulation, while the raw copy maps in milliseconds.
    """
    for target, array in ((fast, table.data), (fast.with_suffix(".status.npy"), table.status)):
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
    if not (meta.exists() and status_file.exists()) or fast.stat().st_mtime < source.stat().st_mtime:
        return None
    attrs = json.loads(meta.read_text())
    data = np.load(fast, mmap_mode="r")
    status = np.load(status_file)
    shapes_ok = data.shape == (grid.n_nodes, _N_OUT) and status.shape == (grid.n_nodes,)
    if attrs.get("cache_key") != key or not shapes_ok:
        return None
    return ForceTable(grid, data, status, attrs, path=source)
