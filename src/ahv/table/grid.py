"""Axes, outputs and uniform grids of the 7-D force table (the axis and output tables of :mod:`ahv.table`)."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ahv.atmosphere import Z_MAX_M, Z_MIN_M
from ahv.errors import (
    ConfigError,
)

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
DIMENSIONLESS_UNITS = ("1", "-", "")

POLICY_ERROR = 0
"""Kernel flag: a coordinate outside its axis returns ``BELOW_RANGE`` / ``ABOVE_RANGE`` (default)."""
POLICY_CLIP = 1
"""Kernel flag: a coordinate outside its axis is clamped to the axis edge."""
_POLICIES = {"error": POLICY_ERROR, "clip": POLICY_CLIP}

EDGE_TOL = 1e-9
"""Tolerance in units of the step: at the axis edges (out of range) and for snapping onto a node."""
ETA_EXTRAPOLATION_STEPS = 0.5
"""How far [in axis steps] a lookup extrapolates linearly beyond each end of the two beam axes (eta_f,
eta_a); every other axis ends at its last node. Choice (docs/force-table.md, "Beyond the eta axes"): a
survivable aeroelastic transient at high dynamic pressure (``ptsmc_plus`` from M 9 / 22 km: eta_f down to
-6.5, eta_a to -8.1 on the direct forces) leaves the default grid's -5..25 and -8..16; the generalised
forces are smooth in eta, so the edge cell's linear continuation over half a step stays within the
measured error bound of the test, where a wider grid would cost nodes (the cache's 500 MB budget)."""
N_AXES = 7
N_OUT = 6
N_CORNERS = 1 << N_AXES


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
            if len(items) != N_AXES:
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
            i0 = max(0, math.floor((lo - a) / h + EDGE_TOL))
            i1 = min(self.n[k] - 1, math.ceil((hi - a) / h - EDGE_TOL))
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
    # default: steps 6 km, M 1, 0.5 deg, 5, 6, 1.5 deg, 0.15; 7 175 000 nodes (344 MB as float64, values
    # rounded to float32). The box covers what the built-in scenarios and the Table 1 conditions visit, with
    # room (h 20-32 km, M 6.5-8.3, alpha 0.2-3.7 deg, eta_f 0.9-12.3, eta_a 0-9.0, delta_e 8-19 deg,
    # Phi 0-0.55), and the trimmable envelope (h 14-38 km, M 4-11; eta_a twice the former -4..8, which fig3
    # with negative steps left at 8.9). The design point (M 8, 26 km) and the US-1976 layer boundaries (20,
    # 32 km) are nodes. The steps are set by measurement (docs/force-table.md): the pressure- and
    # Mach-scaled weights (kernels.altitude_weights, mach_weights) make altitude and Mach cheap, and the
    # closed-loop agreement with the direct forces while the throttle is saturated (fig3) is set by the
    # convexity of the drag in alpha, eta_f, eta_a and delta_e, so these are finer than before. RMS error
    # near the M 8 / 26 km, M 6.5 / 24 km and M 8 / 20 km trims <= 0.5 % (tests/test_table.py).
    "default": TableGrid.from_axes(
        altitude_m=(14_000.0, 38_000.0, 5),
        mach=(4.0, 11.0, 8),
        alpha_deg=(-3.0, 9.0, 25),
        eta_f=(-5.0, 25.0, 7),
        eta_a=(-8.0, 16.0, 5),
        delta_e_deg=(-30.0, 30.0, 41),
        phi=(0.0, 0.6, 5),
    ),
    # coarse: a few nodes per axis over the same box, for tests and CI (builds in well under a second)
    "coarse": TableGrid.from_axes(
        altitude_m=(14_000.0, 38_000.0, 3),
        mach=(4.0, 11.0, 3),
        alpha_deg=(-3.0, 9.0, 4),
        eta_f=(-5.0, 25.0, 3),
        eta_a=(-8.0, 16.0, 3),
        delta_e_deg=(-30.0, 30.0, 4),
        phi=(0.0, 0.6, 4),
    ),
}
"""Built-in grids; both cover h 14-38 km, M 4-11, alpha -3..9 deg, eta_f -5..25, eta_a -8..16,
delta_e -30..30 deg and phi 0..0.6 (actuator limit 0.55; thermal choking below ~M 7 at high phi)."""


def resolve_grid(grid: str | TableGrid) -> TableGrid:
    if isinstance(grid, TableGrid):
        return grid
    if isinstance(grid, str):
        return TableGrid.builtin(grid)
    raise ConfigError(f"grid must be a TableGrid or a built-in name ({', '.join(GRIDS)}), got {grid!r}")


def policy_flag(policy: str) -> int:
    try:
        return _POLICIES[policy]
    except (KeyError, TypeError):
        raise ConfigError(f"policy={policy!r} must be one of {', '.join(_POLICIES)}") from None
