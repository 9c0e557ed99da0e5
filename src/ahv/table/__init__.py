"""The 7-D force table, as the paper does it (paper Sec. 2: forces "calculated by interpolation based on a
seven-dimensional interpolation table", its Ref. 31): build it in parallel from the first-principles
:class:`~ahv.forces.model.ForceModel`, save / load it as netCDF4, look it up with a compiled interpolation
kernel (multilinear, pressure-scaled in altitude) that knows the thermal-choking limit, and cache it per
vehicle and options.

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

The thermal-choking limit
-------------------------
Beyond Phi_choke the combustor's Rayleigh flow reaches Mach 1 and the model has no solution
(:class:`~ahv.errors.ThermalChokingError`). Phi_choke depends on the combustor-entry state only: the flight
condition (h, M), the bow shock of the ramp (alpha and the fore-beam deflection eta_f) and the diffuser;
not on eta_a, delta_e or Phi (:func:`~ahv.forces.model.choking_limit_kernel`). So the table stores it at the
(altitude_m, mach, alpha_deg, eta_f) nodes (``ForceTable.choke``, variable ``phi_choke``), interpolates it
multilinearly (:func:`choke_lookup_kernel`, :meth:`ForceTable.phi_choke`) and refuses a state only when its
Phi is at or above the interpolated limit. The nodes at or above their limit keep status ``CHOKED`` but
hold the force function continued beyond the limit (the force just below the limit plus the secant slope
over one phi step below it), so that a cell straddling the limit interpolates the states below it as
accurately as any other cell.

File schema (schema_version "2")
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
``phi_choke``           variable     ``altitude_m``,         float         required (version "2"); ``units``
                                     ``mach``,                             ``1``; the thermal-choking limit
                                     ``alpha_deg``,                        Phi_choke >= 0 at each node; NaN =
                                     ``eta_f``, any order                  no limit there, +inf = never
                                                                           chokes
``status``              variable     the 7 axes, any order   int8          optional; :mod:`ahv.errors` code
                                                                           per node (0 ok, 4 detached shock,
                                                                           5 choking, ...); default 0 / 5 for
                                                                           finite / NaN
``schema_version``      attribute    -                       str           required, ``"2"`` (or ``"1"``)
provenance              attributes   -                       str           optional: ``source``,
                                                                           ``ahv_version``, ``git_revision``,
                                                                           ``vehicle_hash``,
                                                                           ``vehicle_toml``,
                                                                           ``force_options`` (JSON),
                                                                           ``grid`` (JSON), ``created_utc``,
                                                                           ``build_seconds``,
                                                                           ``build_threads``, ``cache_key``
======================  ===========  ======================  ============  ==================================

Version "1" is the same file without ``phi_choke``. It still loads, with a :class:`TableSchemaWarning`:
choking is then read from its NaN nodes as before (a cell with a NaN corner of non-zero weight is reported
choked, so the usable envelope ends up to one phi step short of the model's). A table without a limit is
written as version "1". The cache key contains the schema version, so cached tables of version "1" are
rebuilt.

Lookup and out-of-range policy
------------------------------
:func:`table_lookup_kernel` finds the cell of each axis in O(1) (uniform axes) and interpolates over its
2^7 = 128 corners: multilinearly in the angles, the beam coordinates and Phi; in altitude with weights
that scale with the free-stream pressure, p ~ exp(-h / H0) (:func:`altitude_weights`,
:data:`ALTITUDE_SCALE_M`; the forces are p times a function of the other coordinates, so F / p is what
varies gently with h), and in Mach with weights that scale with M (:func:`mach_weights`; supersonic loads
~ p M). Node values are reproduced exactly. Built tables hold node values rounded to float32 (their files
store float32), as float64 in memory: the lookup is faster on float64 nodes.

The two beam axes reach half a step beyond their end nodes (:data:`ETA_EXTRAPOLATION_STEPS`,
``ForceTable(eta_extrapolation=...)``; 0 turns it off): there the edge cell's interpolant continues linearly
(the forces and the choking limit), so a survivable aeroelastic transient just past the grid does not end a
run. :meth:`ForceTable.valid_range` gives each axis's accepted range.

By default (``policy="error"``) a coordinate outside that range (beyond a tolerance of 1e-9 of the step)
returns ``BELOW_RANGE`` / ``ABOVE_RANGE`` and :meth:`ForceTable.lookup` raises
:class:`~ahv.errors.EnvelopeError` naming the axis, the value and the range. Phi at or above the
interpolated limit returns ``CHOKED`` (:class:`~ahv.errors.ThermalChokingError`, with the limit in the
message). A cell with a NaN corner of non-zero weight (a node where the model fails for another reason,
e.g. a detached shock; for a version-1 table also the choked nodes) returns ``CHOKED`` too, and the
wrapper raises the class matching the corner nodes' stored status (:class:`~ahv.errors.DetachedShockError`,
...). ``policy="clip"`` clamps each coordinate to that range instead (the table is constant beyond it); it is
never applied unless asked for.
"""

from ahv.forces.model import choking_limit_kernel
from ahv.table.build import build_table
from ahv.table.cache import TableCacheWarning, cached_table, table_cache_key, table_cache_path
from ahv.table.forcetable import CHOKE_AXES, DEFAULT_SOURCE, SCHEMA_VERSION, ForceTable
from ahv.table.grid import (
    AXIS_NAMES,
    AXIS_UNITS,
    ETA_EXTRAPOLATION_STEPS,
    GRIDS,
    OUTPUT_UNITS,
    OUTPUT_VARIABLES,
    POLICY_CLIP,
    POLICY_ERROR,
    TableGrid,
)
from ahv.table.kernels import (
    ALTITUDE_SCALE_M,
    CORNER_CACHE_SIZE,
    DESIGN_CACHE_SIZE,
    TableArrays,
    altitude_weights,
    choke_lookup_kernel,
    design_lookup_kernel,
    mach_ratios,
    mach_weights,
    new_corner_cache,
    new_design_cache,
    table_lookup_kernel,
)
from ahv.table.schema import TableSchemaWarning, load_table

__all__ = [
    "ALTITUDE_SCALE_M",
    "AXIS_NAMES",
    "AXIS_UNITS",
    "CHOKE_AXES",
    "CORNER_CACHE_SIZE",
    "DEFAULT_SOURCE",
    "DESIGN_CACHE_SIZE",
    "ETA_EXTRAPOLATION_STEPS",
    "GRIDS",
    "OUTPUT_UNITS",
    "OUTPUT_VARIABLES",
    "POLICY_CLIP",
    "POLICY_ERROR",
    "SCHEMA_VERSION",
    "ForceTable",
    "TableArrays",
    "TableCacheWarning",
    "TableGrid",
    "TableSchemaWarning",
    "altitude_weights",
    "build_table",
    "cached_table",
    "choke_lookup_kernel",
    "choking_limit_kernel",
    "design_lookup_kernel",
    "load_table",
    "mach_ratios",
    "mach_weights",
    "new_corner_cache",
    "new_design_cache",
    "table_cache_key",
    "table_cache_path",
    "table_lookup_kernel",
]
