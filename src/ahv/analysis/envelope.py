"""The flight envelope: trim and linearise a grid of flight conditions, and say why a point does not trim.

:func:`envelope` trims steady level flight (:func:`ahv.analysis.trim.trim`) at every point of a Mach x
altitude grid, linearises each trim (:func:`ahv.analysis.linearize.linearize`) and labels its modes
(:func:`ahv.analysis.modes.modes`), and returns an ``xarray.Dataset`` with dimensions ``mach`` and
``altitude_m``. A point that does not trim gets a machine-readable reason (:data:`REASONS`) and a sentence
with the numbers behind it.

Why a point does not trim
-------------------------
The trim is solved with the tolerance switched off (``tol=inf``) so that the best point and the bounds it
presses are returned instead of raised, then judged against the default tolerance of
:func:`~ahv.analysis.trim.trim` (:data:`TRIM_TOL`, the same as ``ahv trim``). The bound pressed names the
reason:

* ``throttle_limit`` -- Phi at its actuator limit (0.55, paper Table 5): thrust falls short of drag at full
  throttle. A second trim with that limit lifted (:data:`RELAXED_PHI_MAX`) gives the Phi level flight would
  need (``phi_required``), or shows that the thermal-choking limit would stop it next.
* ``thermal_choking`` -- Phi at the trim's choking bound, ``CHOKE_MARGIN`` x Phi_choke (model notes §3.2;
  the combustor cannot burn more fuel without thermally choking), below the throttle limit.
* ``elevator_limit``, ``alpha_range``, ``eta_range``, ``phi_lower_limit`` -- the elevator at its position
  limit, alpha or the modal coordinates at the edge of the trim's search range, or a trim that would need
  Phi < 0.
* ``table_choking`` -- force table only: the search stopped at a table cell that has a thermally choked
  (NaN) node, below the direct model's choking limit (docs/force-table.md: a cell with a NaN corner of
  non-zero weight reports choking).
* ``outside_force_model`` / ``outside_table`` -- the flight condition or the trim search leaves the force
  model's validity (detached shock, Mach < 1 in a region) or the table's axes.
* ``no_equilibrium`` -- no bound pressed and no equilibrium found; ``error`` -- another ``ahv`` error (the
  text has its message).

Measured on the default grid (docs/dynamics.md, "Flight envelope"): rigid trims fail at 35 km for every Mach
5-10 (thermal choking at Mach 5-6, the throttle limit at Mach 6.5-10) and at 30 km for Mach 5-6 (thermal
choking).

Phi_choke is always that of the direct (first-principles) force model at the trim state, also with
``source="table"``: the direct kernel computes it at the exact state (the table's choked nodes are NaN).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import warnings
from collections.abc import Callable, Sequence
from datetime import UTC, datetime
from typing import Any

import numpy as np

from ahv import __version__
from ahv.analysis.linearize import LinearizationWarning, linearize
from ahv.analysis.modes import FLEX_STATES, modes
from ahv.analysis.trim import ALPHA_BOUNDS, CHOKE_MARGIN, ETA_BOUNDS, trim
from ahv.atmosphere import Z_MAX_M, Z_MIN_M, us1976
from ahv.dynamics.actuators import ActuatorParams
from ahv.dynamics.eom import S
from ahv.errors import CHOKED, AhvError, EnvelopeError, InputError, ThermalChokingError, TrimError
from ahv.provenance import git_revision
from ahv.units import DEG

__all__ = [
    "DEFAULT_ALTITUDE_M",
    "DEFAULT_MACH",
    "MODELS",
    "POINT_KEYS",
    "REASONS",
    "RELAXED_PHI_MAX",
    "TRIM_TOL",
    "EnvelopeInterrupted",
    "envelope",
    "envelope_points",
    "save_envelope",
]

DEFAULT_MACH = tuple(float(m) for m in np.linspace(5.0, 10.0, 11))
"""Default Mach grid, 5 to 10 in steps of 0.5 (the default force table's Mach axis)."""
DEFAULT_ALTITUDE_M = tuple(float(h) for h in np.linspace(20_000.0, 35_000.0, 7))
"""Default altitude grid [m], 20 to 35 km in steps of 2.5 km (the default force table's altitude axis)."""

MODELS = {"rigid": "rigid", "flexible": "weak", "weak": "weak", "strong": "strong"}
"""``model`` argument -> dynamics linearised (``flexible``: the weak model; weak and strong share trims)."""

TRIM_TOL = float(inspect.signature(trim).parameters["tol"].default)
"""A point is trimmed when its scaled trim residual is <= this: the default of :func:`trim` (``ahv trim``)."""
RELAXED_PHI_MAX = 10.0
"""Throttle limit of the diagnostic trim of a ``throttle_limit`` point (choice: far above any choking Phi
of the model, < 2 on the default grid, so that only the choking bound is left)."""

REASONS: dict[str, str] = {
    "trimmed": "steady level flight trims",
    "throttle_limit": "thrust short of drag at the throttle's upper limit (paper Table 5)",
    "thermal_choking": "thrust short of drag at the combustor's thermal-choking limit of Phi",
    "elevator_limit": "the elevator at its position limit (paper Table 5)",
    "alpha_range": "alpha at the edge of the trim's search range",
    "eta_range": "a modal coordinate at the edge of the trim's search range",
    "phi_lower_limit": "level flight would need Phi < 0 (thrust exceeds drag with no fuel)",
    "table_choking": "the force table reports thermal choking (a cell with a choked node) below the limit",
    "outside_force_model": "outside the force model's validity (detached shock, Mach < 1, altitude)",
    "outside_table": "outside the force table's axes",
    "no_equilibrium": "no level-flight equilibrium found and no bound pressed",
    "error": "another error (see the text)",
    "not_run": "not computed: the run was interrupted (EnvelopeInterrupted carries the partial Dataset)",
}
"""Machine-readable reason codes (the ``reason`` variable) and what they mean."""

POINT_KEYS = (
    "mach",
    "altitude_m",
    "trimmed",
    "reason",
    "alpha_deg",
    "delta_e_deg",
    "phi",
    "phi_choke",
    "sp_unstable_root_1_s",
)
"""Keys every point of :func:`envelope_points` (and ``ahv envelope --json``) has, whatever the model."""

# variable -> (units, description); the order of the Dataset, the CSV columns and the JSON points
_VARIABLES: dict[str, tuple[str, str]] = {
    "trimmed": ("1", "steady level flight trims (scaled residual <= TRIM_TOL)"),
    "reason": ("", "why the point does not trim: a code of ahv.analysis.envelope.REASONS, or 'trimmed'"),
    "reason_text": ("", "the reason in words, with its numbers"),
    "velocity_m_s": ("m/s", "flight speed V = Mach a(h), US-1976"),
    "dynamic_pressure_Pa": ("Pa", "free-stream dynamic pressure 0.5 rho V^2"),
    "alpha_deg": ("deg", "trim angle of attack (= pitch angle, gamma = 0)"),
    "delta_e_deg": ("deg", "trim elevator deflection, trailing edge down +"),
    "phi": ("1", "trim fuel equivalence ratio"),
    "eta_f": ("kg^0.5 m^0.5", "trim fore-beam modal coordinate (0 for the rigid model)"),
    "eta_a": ("kg^0.5 m^0.5", "trim aft-beam modal coordinate (0 for the rigid model)"),
    "phi_choke": ("1", "thermal-choking Phi of the combustor at the trim state (direct force model)"),
    "phi_margin": ("1", "phi_choke - phi at the trim"),
    "phi_limit": ("1", "upper bound of Phi in the trim search: min(throttle limit, CHOKE_MARGIN phi_choke)"),
    "phi_required": ("1", "throttle_limit points: trim Phi with the throttle limit lifted (NaN: chokes)"),
    "residual": ("1", "scaled residual norm of the trim equations at the best point"),
    "sp_unstable_root_1_s": ("1/s", "unstable short-period eigenvalue (largest real one > 0; NaN if none)"),
    "sp_stable_root_1_s": ("1/s", "real part of the other (stable) short-period eigenvalue(s), the smallest"),
    "n_unstable_modes": ("1", "number of eigenvalues with a positive real part (pairs counted twice)"),
    "flex_fore_wn_rad_s": ("rad/s", "natural frequency of the fore-beam (eta_f) mode"),
    "flex_fore_zeta": ("1", "damping ratio of the fore-beam (eta_f) mode"),
    "flex_aft_wn_rad_s": ("rad/s", "natural frequency of the aft-beam (eta_a) mode"),
    "flex_aft_zeta": ("1", "damping ratio of the aft-beam (eta_a) mode"),
}  # fmt: skip
_FLEX_VARIABLES = (
    "eta_f",
    "eta_a",
    "flex_fore_wn_rad_s",
    "flex_fore_zeta",
    "flex_aft_wn_rad_s",
    "flex_aft_zeta",
)
_STRINGS = ("reason", "reason_text")


class EnvelopeInterrupted(KeyboardInterrupt):
    """Ctrl-C during :func:`envelope`; ``dataset`` holds the points done so far (the rest ``not_run``)."""

    def __init__(self, dataset, done: int, total: int) -> None:
        super().__init__(f"envelope interrupted after {done} of {total} points")
        self.dataset, self.done, self.total = dataset, done, total


def _grid(values: Any, name: str, lo: float, hi: float, lo_open: bool = False) -> np.ndarray:
    """``values`` as a sorted 1-D array of distinct finite numbers in [lo, hi] (``(lo, hi]`` if lo_open)."""
    arr = np.atleast_1d(np.asarray(values, dtype=float))
    if arr.ndim != 1 or arr.size == 0:
        raise InputError(f"envelope: {name} must be a non-empty 1-D sequence of numbers, got {values!r}")
    if not np.all(np.isfinite(arr)):
        raise InputError(f"envelope: {name} must be finite, got {arr.tolist()}")
    low_ok = arr > lo if lo_open else arr >= lo
    if not np.all(low_ok & (arr <= hi)):
        bad = arr[~(low_ok & (arr <= hi))][0]
        raise InputError(
            f"envelope: {name}={bad:g} is outside the valid range {'(' if lo_open else '['}{lo:g}, {hi:g}]"
        )
    return np.unique(arr)


def _dynamic_model(kind: str, force_model, dynamics_options, source: str, table):
    from ahv.dynamics import DynamicModel

    if source == "table" and table is None:
        from ahv.table import cached_table

        table = cached_table(force_model, progress=False)
    return DynamicModel(kind, force_model, dynamics_options, table=table if source == "table" else None)


def _choke_at(force_model, altitude_m: float, v: float, x: np.ndarray) -> float:
    """Phi_choke of the direct force model at the state ``x``: it depends on the combustor inlet state (flight
    condition, alpha, eta_f), not on Phi or delta_e (model notes §3.2), so both are set to 0 and the
    evaluation itself never chokes."""
    try:
        f = force_model.evaluate(
            altitude_m, v, x[S.ALPHA], x[S.ETA_F], x[S.ETA_A], 0.0, 0.0, diagnostics=True
        )
    except AhvError:
        return math.nan
    return float(f.diagnostics["PHI_CHOKE"])


def _pressed(value: float, bound: float) -> bool:
    """The trim's test for an active bound (relative 1e-9, :func:`ahv.analysis.trim.trim`)."""
    return abs(value - bound) <= 1e-9 * max(1.0, abs(bound))


def _outside_table(table, mach: float, altitude_m: float) -> str:
    from ahv.table.grid import AXIS_NAMES

    for axis, value, label in (("mach", mach, "Mach"), ("altitude_m", altitude_m, "altitude")):
        k = AXIS_NAMES.index(axis)
        lo, hi = table.grid.start[k], table.grid.stop[k]
        if not lo <= value <= hi:
            unit = " m" if axis == "altitude_m" else ""
            return f"{label} {value:g}{unit} is outside the force table's {axis} axis [{lo:g}, {hi:g}]{unit}"
    return ""


def _modal(lin) -> dict[str, float]:
    """Short-period roots, the count of unstable eigenvalues and the beam modes of a linear model."""
    found = modes(lin)
    sp = [m for m in found if m.label == "short period"]
    rest = sorted(m.real for m in sp)  # a complex pair gives its real part once
    unstable = [m.real for m in sp if not m.pair and m.real > 0.0]
    out = {"sp_unstable_root_1_s": max(unstable) if unstable else math.nan}
    if unstable:
        rest.remove(max(unstable))
    out["sp_stable_root_1_s"] = min(rest) if rest else math.nan
    out["n_unstable_modes"] = float(sum(2 if m.pair else 1 for m in found if m.real > 0.0))
    flex = [m for m in found if m.label in ("flex", "aeroelastic")]
    for beam, states in (("fore", FLEX_STATES[:2]), ("aft", FLEX_STATES[2:])):
        if flex:  # the mode whose participation is mostly on this beam's coordinate and rate
            m = max(flex, key=lambda m: sum(m.participation.get(s, 0.0) for s in states))
            out[f"flex_{beam}_wn_rad_s"], out[f"flex_{beam}_zeta"] = m.wn_rad_s, m.zeta
    return out


def _fmt_bounds(act: ActuatorParams) -> str:
    return (
        f"delta_e in [{act.delta_e_min / DEG:g}, {act.delta_e_max / DEG:g}] deg, "
        f"alpha in [{ALPHA_BOUNDS[0] / DEG:g}, {ALPHA_BOUNDS[1] / DEG:g}] deg"
    )


def _point(dyn, force_model, act: ActuatorParams, mach: float, altitude_m: float, source: str,
           linear: bool) -> dict[str, Any]:  # fmt: skip
    """Trim, classify and (when trimmed) linearise one flight condition; the values of :data:`_VARIABLES`."""
    state = us1976(altitude_m)
    v = mach * state.speed_of_sound
    out: dict[str, Any] = {k: math.nan for k in _VARIABLES if k not in _STRINGS and k != "trimmed"}
    out |= {"trimmed": False, "velocity_m_s": v, "dynamic_pressure_Pa": 0.5 * state.density * v * v}
    where = f"M {mach:g}, {altitude_m / 1000:g} km"

    def fail(reason: str, text: str) -> dict[str, Any]:
        return out | {"reason": reason, "reason_text": f"{where}: {' '.join(text.split())}"}

    if source == "table":
        text = _outside_table(dyn.table, mach, altitude_m)
        if text:
            return fail("outside_table", text)
    try:
        op = trim(dyn, mach, altitude_m, actuators=act, tol=math.inf)
    except TrimError as exc:  # with tol=inf only the choking limit below the throttle's lower limit
        return fail("thermal_choking", str(exc))
    except ThermalChokingError as exc:
        return fail("table_choking" if source == "table" else "thermal_choking", str(exc))
    except EnvelopeError as exc:
        return fail("outside_table" if source == "table" else "outside_force_model", str(exc))
    except AhvError as exc:
        return fail("error", f"{type(exc).__name__}: {exc}")
    x, u = op.x, op.u
    phi_hi = float(op.info["phi_upper_bound"])
    out |= {"residual": op.residual, "phi_limit": phi_hi}
    if op.residual <= TRIM_TOL:
        out |= {
            "trimmed": True,
            "alpha_deg": op.alpha_deg,
            "delta_e_deg": op.delta_e_deg,
            "phi": op.phi,
            "eta_f": op.eta_f,
            "eta_a": op.eta_a,
        }
        out["phi_choke"] = _choke_at(force_model, altitude_m, v, x)
        out["phi_margin"] = out["phi_choke"] - op.phi
        text = f"{where}: trims at Phi {op.phi:.4g}, Phi_choke {out['phi_choke']:.4g}"
        text += f" (residual {op.residual:.2g})"
        if linear:
            try:
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore", LinearizationWarning)
                    out |= _modal(linearize(dyn, op))
            except AhvError as exc:  # e.g. a central difference steps off the force table's axis end
                text += f"; not linearised ({type(exc).__name__}): {' '.join(str(exc).split())}"
        return out | {"reason": "trimmed", "reason_text": text}

    best = (
        f"best scaled residual {op.residual:.2g} > {TRIM_TOL:g} at alpha {op.alpha_deg:.3g} deg, "
        f"delta_e {op.delta_e_deg:.3g} deg, Phi {op.phi:.4g}"
    )
    if _pressed(u[1], phi_hi):
        choke = _choke_at(force_model, altitude_m, v, x)
        if phi_hi == act.phi_max:
            relaxed = dataclasses.replace(act, phi_max=RELAXED_PHI_MAX)
            try:
                op2 = trim(dyn, mach, altitude_m, actuators=relaxed, tol=math.inf)
                ok2 = op2.residual <= TRIM_TOL
            except AhvError:
                op2, ok2 = None, False
            if ok2:
                out["phi_required"] = op2.phi
                choke2 = _choke_at(force_model, altitude_m, v, op2.x)
                tail = (
                    f"level flight needs Phi = {op2.phi:.4g} (at alpha {op2.alpha_deg:.3g} deg), below the "
                    f"thermal-choking limit Phi_choke = {choke2:.4g} there"
                )
                if op2.phi > 1.0:  # the heat release grows with Phi past stoichiometric (model notes §3.2)
                    tail += " (fuel-rich: the model's heat release, proportional to Phi, overstates it there)"
            else:
                lim = math.nan if op2 is None else float(op2.info["phi_upper_bound"])
                tail = (
                    "with the throttle limit lifted the thermal-choking bound "
                    f"{CHOKE_MARGIN:g} x Phi_choke = {lim:.4g} still leaves thrust short of drag"
                )
            return fail(
                "throttle_limit",
                f"thrust short of drag at the throttle's upper limit Phi = {act.phi_max:g} (paper Table 5); "
                f"{tail} ({best})",
            )
        return fail(
            "thermal_choking",
            f"thrust short of drag at the thermal-choking bound Phi <= {CHOKE_MARGIN:g} x Phi_choke = "
            f"{phi_hi:.4g} (Phi_choke = {choke:.4g} at the best alpha; throttle limit {act.phi_max:g}) "
            f"({best})",
        )
    bounds = [
        ("elevator_limit", u[0], act.delta_e_min, "delta_e", 1 / DEG, "deg"),
        ("elevator_limit", u[0], act.delta_e_max, "delta_e", 1 / DEG, "deg"),
        ("alpha_range", x[S.ALPHA], ALPHA_BOUNDS[0], "alpha", 1 / DEG, "deg"),
        ("alpha_range", x[S.ALPHA], ALPHA_BOUNDS[1], "alpha", 1 / DEG, "deg"),
        ("phi_lower_limit", u[1], act.phi_min, "Phi", 1.0, ""),
    ]
    if dyn.kind != "rigid":
        for name, i in (("eta_f", S.ETA_F), ("eta_a", S.ETA_A)):
            bounds += [("eta_range", x[i], b, name, 1.0, "") for b in ETA_BOUNDS]
    for reason, value, bound, name, scale, unit in bounds:
        if _pressed(value, bound):
            shown = f"{bound * scale:g} {unit}".strip()
            return fail(reason, f"{name} pressed against its bound {shown} ({_fmt_bounds(act)}; {best})")
    if source == "table":  # did the search stop at a table cell with a choked (NaN) node?
        for name, i, step in (("Phi", None, 1e-6), ("alpha", S.ALPHA, 1e-6), ("alpha", S.ALPHA, -1e-6),
                              ("eta_f", S.ETA_F, 1e-6), ("eta_f", S.ETA_F, -1e-6)):  # fmt: skip
            xp, up = x.copy(), u.copy()
            if i is None:
                up[1] += step
            else:
                xp[i] += step
            if dyn.rhs_status(xp, up)[1] == CHOKED:
                choke = _choke_at(force_model, altitude_m, v, x)
                shown = {"Phi": f"{op.phi:.4g}", "alpha": f"{op.alpha_deg:.4g} deg"}
                value = shown.get(name, f"{x[S.ETA_F]:.4g}")
                return fail(
                    "table_choking",
                    f"the force table reports thermal choking just beyond {name} = {value} (a cell with a "
                    f"choked node), below the direct model's limit Phi_choke = {choke:.4g} there ({best})",
                )
    return fail("no_equilibrium", f"no level-flight equilibrium and no bound pressed ({best})")


def envelope(
    mach: Sequence[float] | np.ndarray | None = None,
    altitude_m: Sequence[float] | np.ndarray | None = None,
    *,
    model: str = "rigid",
    source: str = "direct",
    force_model=None,
    table=None,
    dynamics_options=None,
    actuators: ActuatorParams | None = None,
    linear: bool = True,
    progress: Callable[[int, int], None] | None = None,
):
    """Trim (and linearise) every point of a Mach x altitude grid; why each point does not trim.

    Parameters
    ----------
    mach : sequence of float, optional
        Mach numbers, > 1 (default :data:`DEFAULT_MACH`, 5 to 10 by 0.5); sorted, duplicates dropped.
    altitude_m : sequence of float, optional
        Geometric altitudes [m] in the US-1976 range [-5000, 86000] (default :data:`DEFAULT_ALTITUDE_M`,
        20 to 35 km by 2.5 km).
    model : {"rigid", "flexible", "weak", "strong"}
        Dynamics trimmed and linearised (paper Eq. 33, Eq. 1, Eq. 2-4); ``flexible`` is the weak model
        (the weak and strong models share their trims; their modes differ).
    source : {"direct", "table"}
        Force source of the trims and linearisations. Phi_choke is always the direct model's.
    force_model : ahv.forces.model.ForceModel, optional
        Vehicle and force options (default: the paper vehicle).
    table : ahv.table.ForceTable, optional
        The table for ``source="table"`` (default: the cached default table of ``force_model``).
    dynamics_options : ahv.dynamics.DynamicsOptions, optional
        EOM reading choices.
    actuators : ActuatorParams, optional
        Position limits bounding the trim (default paper Table 5: delta_e +-30 deg, 0 <= Phi <= 0.55).
    linear : bool, default True
        Linearise the trims and label their modes (False: trims only, faster).
    progress : callable, optional
        Called as ``progress(done, total)`` after every point.

    Returns
    -------
    xarray.Dataset
        Dimensions ``mach`` and ``altitude_m``; the variables of the module docstring, each with ``units``
        and ``description`` attributes (``reason``: a code of :data:`REASONS`); attributes ``model``,
        ``dynamics``, ``source``, ``phi_choke_source`` (always direct), ``trim_tol``, ``choke_margin``,
        ``phi_max``, ``reason_codes``, the vehicle hash and the provenance.

    Raises
    ------
    InputError
        An empty or non-finite grid, Mach <= 1, an altitude outside the atmosphere, an unknown model or
        source. A point that does not trim is a result, never an exception.
    EnvelopeInterrupted
        On Ctrl-C (a ``KeyboardInterrupt``): its ``dataset`` has the points done, the rest ``not_run``.

    Examples
    --------
    >>> ds = envelope([8.0], [26_000.0, 35_000.0], linear=False)
    >>> [str(r) for r in ds.reason.sel(mach=8.0).values]
    ['trimmed', 'throttle_limit']
    >>> round(float(ds.phi.sel(mach=8.0, altitude_m=26_000.0)), 4)
    0.2663
    """
    from ahv.forces.model import ForceModel

    if model not in MODELS:
        raise InputError(f"envelope: model={model!r} must be one of {', '.join(map(repr, MODELS))}")
    if source not in ("direct", "table"):
        raise InputError(f"envelope: source={source!r} must be 'direct' or 'table'")
    machs = _grid(DEFAULT_MACH if mach is None else mach, "mach", 1.0, math.inf, lo_open=True)
    alts = _grid(DEFAULT_ALTITUDE_M if altitude_m is None else altitude_m, "altitude_m", Z_MIN_M, Z_MAX_M)
    force_model = force_model or ForceModel()
    act = actuators or ActuatorParams()
    kind = MODELS[model]
    dyn = _dynamic_model(kind, force_model, dynamics_options, source, table)
    shape = (machs.size, alts.size)
    values: dict[str, np.ndarray] = {
        k: np.full(shape, "" if k in _STRINGS else (False if k == "trimmed" else np.nan),
                   dtype=object if k in _STRINGS else (bool if k == "trimmed" else float))
        for k in _VARIABLES
    }  # fmt: skip
    values["reason"][:] = "not_run"
    total, done = machs.size * alts.size, 0
    try:
        for i, m in enumerate(machs):
            for j, h in enumerate(alts):
                point = _point(dyn, force_model, act, float(m), float(h), source, linear)
                for k, val in point.items():
                    values[k][i, j] = val
                done += 1
                if progress is not None:
                    progress(done, total)
    except KeyboardInterrupt:
        ds = _dataset(values, machs, alts, model, kind, source, linear, act, force_model, complete=False)
        raise EnvelopeInterrupted(ds, done, total) from None
    return _dataset(values, machs, alts, model, kind, source, linear, act, force_model, complete=True)


def _dataset(values, machs, alts, model, kind, source, linear, act, force_model, complete: bool):
    """The Dataset of :func:`envelope` from the per-point arrays."""
    import xarray as xr

    names = [k for k in _VARIABLES if kind != "rigid" or k not in _FLEX_VARIABLES]
    dims = ("mach", "altitude_m")
    data_vars = {}
    for k in names:
        units, description = _VARIABLES[k]
        attrs = {"description": description} | ({} if k in _STRINGS else {"units": units})
        data_vars[k] = xr.Variable(dims, values[k].astype(str) if k in _STRINGS else values[k], attrs=attrs)
    coords = {
        "mach": xr.Variable("mach", machs, attrs={"units": "1", "description": "flight Mach number"}),
        "altitude_m": xr.Variable(
            "altitude_m", alts, attrs={"units": "m", "description": "geometric altitude (US-1976)"}
        ),
    }
    attrs = {
        "title": "ahv flight envelope: steady level-flight trims and their modes",
        "model": model,
        "dynamics": kind,
        "source": source,
        "phi_choke_source": "direct",
        "linearised": int(bool(linear)),
        "complete": int(complete),
        "trim_tol": TRIM_TOL,
        "choke_margin": CHOKE_MARGIN,
        "phi_max": act.phi_max,
        "delta_e_limits_deg": f"{act.delta_e_min / DEG:g} {act.delta_e_max / DEG:g}",
        "reason_codes": "; ".join(f"{k}: {v}" for k, v in REASONS.items()),
        "vehicle_hash": force_model.vehicle.hash(),
        "force_options": repr(force_model.options),
        "ahv_version": __version__,
        "git_revision": git_revision(),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    return xr.Dataset(data_vars, coords=coords, attrs=attrs)


def envelope_points(ds) -> list[dict[str, Any]]:
    """One dict per grid point (Mach outer, altitude inner): :data:`POINT_KEYS` first, then every other
    variable of ``ds``; NaN becomes None (JSON ``null``).

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`envelope`.

    Returns
    -------
    list of dict
    """
    names = [k for k in POINT_KEYS if k not in ("mach", "altitude_m")]
    names += [k for k in ds.data_vars if k not in names]
    out = []
    cols = {k: ds[k].values for k in names}
    for i, m in enumerate(ds.mach.values):
        for j, h in enumerate(ds.altitude_m.values):
            row: dict[str, Any] = {"mach": float(m), "altitude_m": float(h)}
            for k in names:
                v = cols[k][i, j]
                if k in _STRINGS:
                    row[k] = str(v)
                elif k == "trimmed":
                    row[k] = bool(v)
                elif k == "n_unstable_modes":
                    row[k] = None if not np.isfinite(v) else int(v)
                else:
                    row[k] = float(v) if np.isfinite(v) else None
            out.append(row)
    return out


def _write_netcdf(ds, path: str) -> None:
    """``ds`` as netCDF4 through h5netcdf, encoded as xarray does it (``xarray.open_dataset`` reads back an
    identical Dataset, tested): booleans as int8 with ``dtype = "bool"``, strings variable-length.

    Choice: not ``ds.to_netcdf`` because that imports dask.distributed to look for a scheduler (~0.4 s, a
    tenth of the 5 s budget of ``ahv envelope``; benchmarks/bench_envelope.py).
    """
    import h5netcdf
    import h5py

    with h5netcdf.File(path, "w") as f:
        f.dimensions = dict(ds.sizes)
        for name, var in {**dict(ds.coords), **dict(ds.data_vars)}.items():
            data, attrs = var.values, dict(var.attrs)
            if data.dtype == bool:
                data, attrs["dtype"] = data.astype(np.int8), "bool"
            if data.dtype.kind == "U":
                v = f.create_variable(name, var.dims, dtype=h5py.string_dtype())
                v[...] = data.astype(object)
            else:
                v = f.create_variable(name, var.dims, data=data)
            v.attrs.update(attrs)
        f.attrs.update(ds.attrs)


def save_envelope(ds, out_dir, stem: str = "envelope") -> dict[str, Any]:
    """Write ``ds`` as ``STEM.nc`` (netCDF4 via h5netcdf) and ``STEM.csv`` into ``out_dir`` (atomically).

    The CSV has ``#`` comment lines (the attributes, then ``units: name [unit], ...``), a header line of
    the variable names (the JSON keys of :func:`envelope_points`) and one row per point; read it with
    ``pandas.read_csv(path, comment="#")``.

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`envelope`.
    out_dir : path-like
        Directory (created if missing).
    stem : str
        File name without suffix.

    Returns
    -------
    dict
        ``{"netcdf": Path, "csv": Path}``.
    """
    import csv
    import io
    from pathlib import Path

    from ahv.fileio import atomic_write

    out = Path(out_dir)
    nc = atomic_write(out / f"{stem}.nc", lambda tmp: _write_netcdf(ds, tmp))
    points = envelope_points(ds)
    keys = list(points[0]) if points else ["mach", "altitude_m"]
    buf = io.StringIO()
    buf.write("# ahv flight envelope (ahv envelope): one row per Mach x altitude point\n")
    for k, v in ds.attrs.items():
        buf.write(f"# {k}: {v}\n")
    units = {"mach": "1", "altitude_m": "m"} | {k: ds[k].attrs.get("units", "") for k in ds.data_vars}
    buf.write("# units: " + ", ".join(f"{k} [{units[k]}]" for k in keys if units.get(k)) + "\n")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(keys)
    for p in points:
        writer.writerow(
            ["" if p[k] is None else (repr(p[k]) if isinstance(p[k], float) else p[k]) for k in keys]
        )
    text = buf.getvalue()
    path = atomic_write(out / f"{stem}.csv", lambda tmp: Path(tmp).write_text(text, encoding="utf-8"))
    return {"netcdf": nc, "csv": path}
