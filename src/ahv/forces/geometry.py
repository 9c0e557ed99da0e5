"""Derived vehicle geometry: key points, panel angles, lengths and normals, and the kernel parameter array.

Axes (model notes §1.1): origin at the nose, x along the body axis **pointing aft**, z **up**; metres and
radians. The contour is (model notes §1.1-§1.2):

* upper surface: nose -> trailing edge, at +tau1u;
* lower forebody (ramp): nose -> ramp end (= inlet top) at x = L_f, at -tau1l;
* engine: top wall at z = -L_f tan tau1l from x = L_f to L_f + L_n, cowl h_i below it;
* aftbody (external nozzle): engine-exit top (x = L_f + L_n) -> trailing edge.

Choice: the aftbody panel joins the engine-exit top and the trailing edge, so the external contour closes
exactly (the basis of gauge-pressure integration, model notes §2.4). Its angle ``tau_aft`` therefore uses
the horizontal extent L - L_f - L_n = 10.064 m, not L_a = 10.06 m: tau_aft - tau1u = 14.3957 deg, against
14.4022 deg from the L_a closure (:func:`closure_check`) and the paper's 14.41 deg. The paper's SI lengths
are roundings of 47 + 20 + 33 = 100 ft; with the feet values all three agree to 0.002 deg.

:func:`vehicle_geometry` returns a frozen :class:`VehicleGeometry`; :func:`geometry_array` packs the numbers
the njit force kernels need into a flat float64 array indexed by :class:`G`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from ahv._jit import kernel
from ahv.vehicle import Vehicle

__all__ = [
    "G",
    "ClosureCheck",
    "VehicleGeometry",
    "beam_segments",
    "closure_check",
    "geometry_array",
    "tau2_closure",
    "vehicle_geometry",
]

Point = tuple[float, float]


class ClosureCheck(NamedTuple):
    """Result of :func:`closure_check` (radians)."""

    tau2_derived: float
    """tau2 from tan(tau1u + tau2) = (L_f tan tau1l + L tan tau1u) / L_a [rad] (model notes §1.1)."""
    difference: float
    """tau2_derived - tau2_stated [rad]."""
    tau2_stated: float
    """The vehicle's stated tau2 (paper appendix 14.41 deg) [rad]."""
    tau2_contour: float
    """tau_aft - tau1u of the closed contour, horizontal extent L - L_f - L_n [rad] (used by the forces)."""


def tau2_closure(vehicle: Vehicle) -> float:
    """tau2 [rad] from tan(tau1u + tau2) = (L_f tan tau1l + L tan tau1u) / L_a (model notes §1.1)."""
    g = vehicle.geometry
    return math.atan((g.L_f * math.tan(g.tau1l) + g.L * math.tan(g.tau1u)) / g.L_a) - g.tau1u


def closure_check(vehicle: Vehicle) -> ClosureCheck:
    """Compare the trailing-edge angle tau2 implied by the geometry with the stated one.

    Returns
    -------
    ClosureCheck
        ``(tau2_derived, difference, tau2_stated, tau2_contour)`` in radians. For the paper's vehicle
        tau2_derived = 14.4022 deg, difference = -0.0078 deg, tau2_contour = 14.3957 deg.
    """
    g = vehicle.geometry
    derived = tau2_closure(vehicle)
    contour = _tau_aft(vehicle) - g.tau1u
    return ClosureCheck(derived, derived - g.tau2, g.tau2, contour)


def _tau_aft(vehicle: Vehicle) -> float:
    g = vehicle.geometry
    rise = g.L * math.tan(g.tau1u) + g.L_f * math.tan(g.tau1l)
    return math.atan2(rise, g.L - g.L_f - g.L_n)


@dataclass(frozen=True)
class VehicleGeometry:
    """Key points, panel angles, lengths and outward normals of the undeformed vehicle.

    Points are ``(x, z)`` tuples [m] in nose-origin, x-aft, z-up axes; angles [rad]; normals are outward
    (into the fluid) unit vectors ``(n_x, n_z)`` (model notes §2.4). The forces on a panel with gauge
    pressure p_g are F = -p_g * length * n.
    """

    nose: Point
    """Nose (0, 0)."""
    trailing_edge: Point
    """Trailing edge (L, L tan tau1u)."""
    ramp_end: Point
    """End of the ramp = top of the inlet (L_f, -L_f tan tau1l)."""
    cowl_lip: Point
    """Cowl lip (L_f, -L_f tan tau1l - h_i)."""
    aftbody_start: Point
    """Top of the engine exit = start of the aftbody (L_f + L_n, -L_f tan tau1l)."""
    cowl_trailing_edge: Point
    """Cowl trailing edge (L_f + L_n, -L_f tan tau1l - h_i)."""
    cg: Point
    """Centre of gravity (x_cg, z_cg); both beams are clamped here."""
    elevator: Point
    """Elevator centre (x_cg + x_cs, z_cg - z_cs) [choice: aft of and below the CG, model notes §1.2]."""
    upper_at_cg: Point
    """Upper surface at the CG station (x_cg, x_cg tan tau1u), where it splits between the beams."""
    z_engine_centreline: float
    """Engine centreline height -L_f tan tau1l - h_i / 2 [m] (2.089 m below the CG, model notes §1.2)."""

    tau1u: float
    """Upper-surface angle [rad]."""
    tau1l: float
    """Lower-forebody angle [rad]."""
    tau_aft: float
    """Aftbody angle to the body axis from the closed contour [rad] (17.3957 deg)."""
    tau2_closure: float
    """tau2 from the L_a closure [rad] (14.4022 deg; :func:`closure_check`)."""
    lip_angle: float
    """Cowl-lip angle below the body axis seen from the nose, atan((L_f tan tau1l + h_i)/L_f) [rad]
    (10.378 deg, model notes §2.3)."""
    r_lip: float
    """Nose-to-cowl-lip distance sqrt(L_f^2 + (L_f tan tau1l + h_i)^2) [m] (model notes §2.3)."""

    upper_length: float
    """Upper-surface panel length L / cos tau1u [m] (30.522)."""
    lower_forebody_length: float
    """Lower-forebody panel length L_f / cos tau1l [m] (14.404)."""
    nacelle_length: float
    """Nacelle-bottom (cowl) panel length L_n [m] (6.096)."""
    aftbody_length: float
    """Aftbody panel length, engine-exit top to trailing edge [m] (10.5464; the model notes print 10.545)."""

    n_upper: Point
    """Outward normal of the upper surface (-sin tau1u, cos tau1u)."""
    n_lower_forebody: Point
    """Outward normal of the lower forebody (-sin tau1l, -cos tau1l)."""
    n_nacelle: Point
    """Outward normal of the nacelle bottom (0, -1)."""
    n_aftbody: Point
    """Outward normal of the aftbody (sin tau_aft, -cos tau_aft)."""

    beam_length_fore: float
    """Fore-beam length x_cg [m] (model notes §4.1)."""
    beam_length_aft: float
    """Aft-beam length L - x_cg [m] (model notes §4.1)."""
    x_cs: float
    """Elevator distance aft of the CG = its aft-beam coordinate [m]."""
    z_cs: float
    """Elevator distance below the CG [m]."""
    h_i: float
    """Inlet height [m]."""
    S_cs: float
    """Elevator area per span [m^2/m]."""
    A_e: float
    """Engine exit area per span [m^2/m]."""
    A_n: float
    """Nozzle area ratio [-]."""
    A_d: float
    """Diffuser area ratio [-]."""

    def to_array(self) -> np.ndarray:
        """The flat float64 kernel parameter array, indexed by :class:`G`."""
        a = np.full(len(G), np.nan)  # every index is filled below; a NaN left over is a layout bug
        xte, zte = self.trailing_edge
        xr, zr = self.ramp_end
        xl, zl = self.cowl_lip
        xa, za = self.aftbody_start
        xc, zc = self.cowl_trailing_edge
        xg, zg = self.cg
        xe, ze = self.elevator
        values = {
            G.L: xte, G.L_F: xr, G.L_N: xa - xr, G.H_I: self.h_i, G.X_CG: xg, G.Z_CG: zg,
            G.TAU1U: self.tau1u, G.TAU1L: self.tau1l, G.TAU_AFT: self.tau_aft,
            G.TAU2_CLOSURE: self.tau2_closure, G.LIP_ANGLE: self.lip_angle, G.R_LIP: self.r_lip,
            G.X_TE: xte, G.Z_TE: zte, G.X_RAMP: xr, G.Z_RAMP: zr, G.X_LIP: xl, G.Z_LIP: zl,
            G.X_AFT: xa, G.Z_AFT: za, G.X_COWL_TE: xc, G.Z_COWL_TE: zc,
            G.Z_ENGINE: self.z_engine_centreline, G.X_EL: xe, G.Z_EL: ze,
            G.LEN_UPPER: self.upper_length, G.LEN_LOWER: self.lower_forebody_length,
            G.LEN_NACELLE: self.nacelle_length, G.LEN_AFTBODY: self.aftbody_length,
            G.NX_UPPER: self.n_upper[0], G.NZ_UPPER: self.n_upper[1],
            G.NX_LOWER: self.n_lower_forebody[0], G.NZ_LOWER: self.n_lower_forebody[1],
            G.NX_NACELLE: self.n_nacelle[0], G.NZ_NACELLE: self.n_nacelle[1],
            G.NX_AFTBODY: self.n_aftbody[0], G.NZ_AFTBODY: self.n_aftbody[1],
            G.BEAM_FORE: self.beam_length_fore, G.BEAM_AFT: self.beam_length_aft,
            G.X_CS: self.x_cs, G.Z_CS: self.z_cs, G.S_CS: self.S_cs,
            G.A_E: self.A_e, G.A_N: self.A_n, G.A_D: self.A_d,
        }  # fmt: skip
        for k, v in values.items():
            a[k] = v
        return a


class G(IntEnum):
    """Index layout of :func:`geometry_array` (units as in :class:`VehicleGeometry`).

    Usable inside njit code (``g[G.X_CG]``); numba treats IntEnum members as integer constants.

    ====  ==============  ===========================================================
    idx   name            meaning [unit]
    ====  ==============  ===========================================================
    0     L               vehicle length [m]
    1     L_F             forebody length, nose to inlet [m]
    2     L_N             engine length [m]
    3     H_I             inlet height [m]
    4-5   X_CG, Z_CG      CG [m]
    6     TAU1U           upper-surface angle [rad]
    7     TAU1L           lower-forebody angle [rad]
    8     TAU_AFT         aftbody angle (closed contour) [rad]
    9     TAU2_CLOSURE    tau2 from the L_a closure [rad]
    10    LIP_ANGLE       cowl-lip angle seen from the nose [rad]
    11    R_LIP           nose-to-lip distance [m]
    12-13 X_TE, Z_TE      trailing edge [m]
    14-15 X_RAMP, Z_RAMP  ramp end = inlet top [m]
    16-17 X_LIP, Z_LIP    cowl lip [m]
    18-19 X_AFT, Z_AFT    engine-exit top = aftbody start [m]
    20-21 X_COWL_TE, ...  cowl trailing edge [m]
    22    Z_ENGINE        engine centreline height [m]
    23-24 X_EL, Z_EL      elevator centre [m]
    25-28 LEN_*           panel lengths: UPPER, LOWER (forebody), NACELLE, AFTBODY [m]
    29-36 NX_*, NZ_*      outward unit normals: UPPER, LOWER, NACELLE, AFTBODY [-]
    37-38 BEAM_FORE/AFT   beam lengths x_cg, L - x_cg [m]
    39-40 X_CS, Z_CS      elevator offset aft of / below the CG [m]
    41    S_CS            elevator area per span [m^2/m]
    42    A_E             engine exit area per span [m^2/m]
    43-44 A_N, A_D        nozzle, diffuser area ratios [-]
    ====  ==============  ===========================================================
    """

    L = 0
    L_F = 1
    L_N = 2
    H_I = 3
    X_CG = 4
    Z_CG = 5
    TAU1U = 6
    TAU1L = 7
    TAU_AFT = 8
    TAU2_CLOSURE = 9
    LIP_ANGLE = 10
    R_LIP = 11
    X_TE = 12
    Z_TE = 13
    X_RAMP = 14
    Z_RAMP = 15
    X_LIP = 16
    Z_LIP = 17
    X_AFT = 18
    Z_AFT = 19
    X_COWL_TE = 20
    Z_COWL_TE = 21
    Z_ENGINE = 22
    X_EL = 23
    Z_EL = 24
    LEN_UPPER = 25
    LEN_LOWER = 26
    LEN_NACELLE = 27
    LEN_AFTBODY = 28
    NX_UPPER = 29
    NZ_UPPER = 30
    NX_LOWER = 31
    NZ_LOWER = 32
    NX_NACELLE = 33
    NZ_NACELLE = 34
    NX_AFTBODY = 35
    NZ_AFTBODY = 36
    BEAM_FORE = 37
    BEAM_AFT = 38
    X_CS = 39
    Z_CS = 40
    S_CS = 41
    A_E = 42
    A_N = 43
    A_D = 44


def vehicle_geometry(vehicle: Vehicle) -> VehicleGeometry:
    """Key points, panels and normals of ``vehicle`` (model notes §1.2, §2.3, §2.4).

    Examples
    --------
    >>> from ahv.vehicle import Vehicle
    >>> vg = vehicle_geometry(Vehicle())
    >>> [round(c, 4) for c in vg.cowl_lip]
    [14.32, -2.6226]
    """
    g = vehicle.geometry
    z_ramp = -g.L_f * math.tan(g.tau1l)  # engine top wall = lower body line between inlet and exit
    z_cowl = z_ramp - g.h_i
    x_aft = g.L_f + g.L_n
    trailing_edge = (g.L, g.L * math.tan(g.tau1u))
    tau_aft = _tau_aft(vehicle)
    return VehicleGeometry(
        nose=(0.0, 0.0),
        trailing_edge=trailing_edge,
        ramp_end=(g.L_f, z_ramp),
        cowl_lip=(g.L_f, z_cowl),
        aftbody_start=(x_aft, z_ramp),
        cowl_trailing_edge=(x_aft, z_cowl),
        cg=(g.x_cg, g.z_cg),
        elevator=(g.x_cg + g.x_cs, g.z_cg - g.z_cs),
        upper_at_cg=(g.x_cg, g.x_cg * math.tan(g.tau1u)),
        z_engine_centreline=z_ramp - 0.5 * g.h_i,
        tau1u=g.tau1u,
        tau1l=g.tau1l,
        tau_aft=tau_aft,
        tau2_closure=tau2_closure(vehicle),
        lip_angle=math.atan2(-z_cowl, g.L_f),
        r_lip=math.hypot(g.L_f, z_cowl),
        upper_length=g.L / math.cos(g.tau1u),
        lower_forebody_length=g.L_f / math.cos(g.tau1l),
        nacelle_length=g.L_n,
        aftbody_length=math.hypot(g.L - x_aft, trailing_edge[1] - z_ramp),
        n_upper=(-math.sin(g.tau1u), math.cos(g.tau1u)),
        n_lower_forebody=(-math.sin(g.tau1l), -math.cos(g.tau1l)),
        n_nacelle=(0.0, -1.0),
        n_aftbody=(math.sin(tau_aft), -math.cos(tau_aft)),
        beam_length_fore=vehicle.beam_length_fore,
        beam_length_aft=vehicle.beam_length_aft,
        x_cs=g.x_cs,
        z_cs=g.z_cs,
        h_i=g.h_i,
        S_cs=g.S_cs,
        A_e=g.A_e,
        A_n=g.A_n,
        A_d=g.A_d,
    )


def geometry_array(vehicle: Vehicle) -> np.ndarray:
    """Flat float64 array of geometry parameters for njit kernels; index with :class:`G`."""
    return vehicle_geometry(vehicle).to_array()


@kernel
def beam_segments(x0, x1, x_cg, length):
    """Split the body station range [x0, x1] (nose axes, x aft) between the two beams.

    Parameters
    ----------
    x0, x1 : float
        Start and end of a panel's horizontal extent, x0 <= x1 [m from the nose].
    x_cg : float
        CG station, where both beams are clamped [m].
    length : float
        Vehicle length L [m].

    Returns
    -------
    f0, f1, a0, a1 : float
        The overlap with the fore beam as beam coordinates [f0, f1] (distance forward of the CG) and
        with the aft beam as [a0, a1] (distance aft of the CG) [m]; an empty overlap gives f0 == f1 (or
        a0 == a1) == 0. The beam coordinate is the ``x`` of :mod:`ahv.forces.structure`.
    """
    lo = max(x0, 0.0)
    hi = min(x1, x_cg)
    f0 = 0.0
    f1 = 0.0
    if hi > lo:
        f0 = x_cg - hi
        f1 = x_cg - lo
    lo = max(x0, x_cg)
    hi = min(x1, length)
    a0 = 0.0
    a1 = 0.0
    if hi > lo:
        a0 = lo - x_cg
        a1 = hi - x_cg
    return f0, f1, a0, a1
