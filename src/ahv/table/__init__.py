"""The 7-D force table, as the paper does it (paper Sec. 2: forces "calculated by interpolation based on a
seven-dimensional interpolation table", its Ref. 31): build it in parallel from the first-principles
:class:`~ahv.forces.model.ForceModel`, save / load it as netCDF4, look it up with a compiled multilinear
kernel, and cache it per vehicle and options.

Modules, from the bottom up: :mod:`~ahv.table.grid` (axes, outputs, uniform grids), :mod:`~ahv.table.kernels`
(the compiled lookup), :mod:`~ahv.table.forcetable` (the :class:`ForceTable` object, export and save),
:mod:`~ahv.table.schema` (reading and validating a file), :mod:`~ahv.table.build` (the parallel build) and
:mod:`~ahv.table.cache` (the per-user cache). Everything public is importable from ``ahv.table``.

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

from ahv.table.build import build_table
from ahv.table.cache import TableCacheWarning, cached_table, table_cache_key
from ahv.table.forcetable import DEFAULT_SOURCE, SCHEMA_VERSION, ForceTable
from ahv.table.grid import (
    AXIS_NAMES,
    AXIS_UNITS,
    GRIDS,
    OUTPUT_UNITS,
    OUTPUT_VARIABLES,
    POLICY_CLIP,
    POLICY_ERROR,
    TableGrid,
)
from ahv.table.kernels import CORNER_CACHE_SIZE, design_lookup_kernel, new_corner_cache, table_lookup_kernel
from ahv.table.schema import load_table

__all__ = [
    "AXIS_NAMES",
    "AXIS_UNITS",
    "CORNER_CACHE_SIZE",
    "DEFAULT_SOURCE",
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
    "design_lookup_kernel",
    "load_table",
    "new_corner_cache",
    "table_cache_key",
    "table_lookup_kernel",
]
