"""The assembled first-principles force model: (h, V, alpha, eta_f, eta_a, delta_e, Phi) -> forces.

Outputs: lift L, drag D, pitching moment M_y, thrust T and the generalised forces N_f, N_a.

One compiled kernel, :func:`forces_kernel`, evaluates model notes §7 steps 1-10 on a flat parameter vector
built once by :func:`pack_parameters` from a :class:`~ahv.vehicle.Vehicle` and :class:`ForceOptions`.
The Python wrapper :meth:`ForceModel.evaluate` validates inputs, raises named errors and returns a
:class:`Forces` record with optional diagnostics. There is no second NumPy copy of the physics: the kernel
is composed of compiled section functions, and :func:`design_forces_kernel` composes the same sections into
the controller's four rigid design-model evaluations (paper Eq. 43) in one pass. The compiled functions
allocate nothing (numba settings: :mod:`ahv._jit`).

Axes and signs (model notes §1.1, §2.4): nose origin, x aft, z up; relative wind (cos alpha, sin alpha).
Outputs follow the paper's EOM (Eq. 1, 2, 33): T along the body axis (forward +); L, D in wind axes from
every non-axial-thrust force, including the engine's z force (inlet turning, §3.5); M_y about the CG,
nose-up +; N_f, N_a generalised forces of the two cantilever modes (§4.3), pressure loads only.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from ahv._jit import kernel
from ahv.atmosphere import us1976_kernel
from ahv.constants import GAMMA, R_AIR
from ahv.errors import (
    ABOVE_RANGE,
    BELOW_RANGE,
    CHOKED,
    DETACHED,
    NONFINITE,
    OK,
    ConfigError,
    ThermalChokingError,
    raise_for_status,
)
from ahv.forces.geometry import vehicle_geometry
from ahv.forces.panels import (
    aftbody_gauge_pressure,
    aftbody_pressure_integrals,
    eckert_length_factor,
    eckert_shear_scale_kernel,
    turn_from_nu_kernel,
    turn_kernel,
)
from ahv.forces.scramjet import choking_phi_kernel, combustor_entry_kernel, scramjet_kernel
from ahv.forces.structure import beam_modes
from ahv.gasdynamics import oblique_shock_static_kernel, prandtl_meyer_kernel
from ahv.vehicle import Vehicle

N_GAUSS = 6
"""Gauss–Legendre nodes for the aftbody generalised-force integral (non-uniform pressure)."""

P = IntEnum(
    "P",
    [
        # geometry (nose origin, x aft, z up) [m, rad]
        "X_CG", "Z_CG", "TAU1U", "TAU1L", "TAU_AFT", "L_F", "L_TOTAL", "X_EXIT", "Z_RAMP", "H_I",
        "LIP_ANGLE", "R_LIP", "L_AFTBODY", "X_ELEV", "Z_ELEV", "S_CS", "A_E", "AREA_N", "AREA_D",
        # engine constants
        "F_ST", "H_F", "ETA_C", "CP", "GAMMA", "R_GAS",
        # structure: tip slopes [rad per unit eta], elevator-station slope, and modal load integrals
        "SLOPE_F", "SLOPE_A", "SLOPE_A_ELEV",
        "IPHI_UPPER_F", "IPHI_LOWER_F", "IPHI_NAC_F", "IPHI_UPPER_A", "IPHI_NAC_A",
        "PHI_F_INLET", "PHI_A_ELEV",
        # options
        "OPT_INLET_TURNING", "OPT_AFTBODY_MODEL", "OPT_VISCOUS", "T_WALL", "OPT_ELEVATOR_LOCAL_SLOPE",
        "OPT_PISTON",
        # calibration factors (ahv.calibration): load factor, ramp-resultant arm / L_f, elevator
        # effectiveness, upper surface as one panel rotating with the forebody (1) or split at the CG (0)
        "CAL_LOAD", "CAL_FORE_CENTRE", "CAL_ELEVATOR", "CAL_UPPER_FOREBODY",
        # Eckert length factors s1^0.8 - s0^0.8 [m^0.8]: upper fore/aft, ramp, nacelle fore/aft, elevator
        "ECK_UF", "ECK_UA", "ECK_LF", "ECK_NF", "ECK_NA", "ECK_EL",
        # aftbody Gauss nodes: s/l_a and weight * phi_a * dx (N_GAUSS each)
        "GAUSS_S",
    ],
    start=0,
)  # fmt: skip
N_PISTON_PANELS = 6
"""Panels carrying piston-theory loads: upper fore/aft, lower forebody, nacelle fore/aft, aftbody."""
N_PISTON_GAUSS = 4
"""Gauss–Legendre nodes per panel for the piston-theory integrals."""
PISTON_START = P.GAUSS_S + 2 * N_GAUSS
"""Start of the piston node block: per node (x, z, n_x, n_z, phi_mode, w_len, beam, s_over_l, panel)."""
PISTON_STRIDE = 9
N_PARAMS = PISTON_START + N_PISTON_PANELS * N_PISTON_GAUSS * PISTON_STRIDE

D = IntEnum(
    "D",
    [
        "MACH_INF", "P_INF", "T_INF", "RHO_INF", "A_INF", "QBAR",
        "DELTA_TAU_F", "DELTA_TAU_A", "THETA_BOW", "BETA_BOW", "MACH_1", "P_1", "T_1",
        "SPILL", "MDOT",
        "MACH_2", "P_2", "T_2", "MACH_3", "P_3", "T_3", "T03", "PHI_CHOKE", "CHOKE_MARGIN",
        "MACH_E", "P_E", "T_E", "V_E",
        "P_UPPER_F", "P_UPPER_A", "P_NACELLE_F", "P_NACELLE_A", "P_ELEV_LOWER", "P_ELEV_UPPER",
        "ENGINE_FZ", "ENGINE_MOMENT", "ELEVATOR_FORCE", "VISCOUS_DRAG",
    ],
    start=0,
)  # fmt: skip
N_DIAG = len(D)

OUTPUT_NAMES = ("lift", "drag", "moment", "thrust", "N_f", "N_a")
"""Names of the six force-model outputs, in kernel order."""


@kernel
def _panel_force(pg, length, phi_t, lower):
    """Force (F_x, F_z) of a uniform gauge pressure on a straight panel, F = -p_g l n (§2.4)."""
    if lower:  # outward normal (sin phi, -cos phi)
        return -pg * length * math.sin(phi_t), pg * length * math.cos(phi_t)
    return pg * length * math.sin(phi_t), -pg * length * math.cos(phi_t)


@kernel
def _moment(x, z, fx, fz, x_cg, z_cg):
    """Nose-up moment about the CG of force (fx, fz) at (x, z): (z - z_cg) F_x - (x - x_cg) F_z (§2.4)."""
    return (z - z_cg) * fx - (x - x_cg) * fz


@kernel
def forces_kernel(h, v, alpha, eta_f, eta_a, delta_e, phi, p, diag):
    """Quasi-steady forces at one state: :func:`forces_rates_kernel` with q = eta-dots = 0."""
    return forces_rates_kernel(h, v, alpha, eta_f, eta_a, delta_e, phi, 0.0, 0.0, 0.0, p, diag)


@kernel
def _piston_pressure(p_i, rho_i, a_i, v_n, gamma):
    """Local piston theory p = p_i [1 + (g-1)/2 v_n/a_i]^(2g/(g-1)) (model notes §2.7); vacuum floor."""
    if p_i <= 0.0:
        return 0.0
    base = 1.0 + 0.5 * (gamma - 1.0) * v_n / a_i
    if base <= 0.0:
        return 0.0
    return p_i * base ** (2.0 * gamma / (gamma - 1.0))


# --- sections of the force model ----------------------------------------------------------------------------
# Each section adds its loads to the accumulator tuple acc = (F_x, F_z, M_y, N_f, N_a, total shear) in the
# same order as one sequential sum, so that a composition of sections is bit-identical whichever kernel
# composes it (forces_rates_kernel, design_forces_kernel).
_ACC0 = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


@kernel
def _input_status(h, v, alpha, eta_f, eta_a, delta_e, phi):
    """``NONFINITE`` for a NaN/inf input, ``BELOW_RANGE`` for Phi < 0 or V <= 0, else ``OK``."""
    if not (
        math.isfinite(h) and math.isfinite(v) and math.isfinite(alpha) and math.isfinite(eta_f)
        and math.isfinite(eta_a) and math.isfinite(delta_e) and math.isfinite(phi)
    ):  # fmt: skip
        return NONFINITE
    if phi < 0.0 or v <= 0.0:
        return BELOW_RANGE
    return OK


@kernel
def _add_shear(acc, s, ph, x, z, p):
    """acc plus a friction force s [N/m] along the panel tangent at angle ph, acting at (x, z)."""
    fx, fz, my, n_f, n_a, shear = acc
    gx, gz = s * math.cos(ph), s * math.sin(ph)
    return fx + gx, fz + gz, my + _moment(x, z, gx, gz, p[P.X_CG], p[P.Z_CG]), n_f, n_a, shear + s


@kernel
def _add_shear_pair(acc, same, fore, aft, eck_f, eck_a, place_f, place_a, p):
    """Eckert friction (§2.6) of a fore/aft panel pair: flow states ``(M, p, T)``, packed length factors
    ``eck_*`` and places ``(phi, x, z)``; one friction evaluation when both panels see the same flow."""
    gam, r_gas, t_wall = p[P.GAMMA], p[P.R_GAS], p[P.T_WALL]
    c_f = eckert_shear_scale_kernel(fore[0], fore[1], fore[2], t_wall, gam, r_gas)
    c_a = c_f if same else eckert_shear_scale_kernel(aft[0], aft[1], aft[2], t_wall, gam, r_gas)
    acc = _add_shear(acc, c_f * eck_f, place_f[0], place_f[1], place_f[2], p)
    return _add_shear(acc, c_a * eck_a, place_a[0], place_a[1], place_a[2], p)


@kernel
def _upper_surface(mach, nu_inf, p_inf, t_inf, alpha, dtf, dta, p, acc):
    """Section 3a: upper surface, fore (nose -> CG) and aft (CG -> TE) panels, free-stream turns (§2.3).

    Returns ``(acc, p_uf, t_uf, p_ua, t_ua, status)`` (panel pressures [Pa] and temperatures [K]).
    """
    fx, fz, my, n_f, n_a, shear = acc
    gam = p[P.GAMMA]
    x_cg = p[P.X_CG]
    z_cg = p[P.Z_CG]
    tau1u = p[P.TAU1U]
    len_uf = x_cg / math.cos(tau1u)
    len_ua = (p[P.L_TOTAL] - x_cg) / math.cos(tau1u)
    phi_uf = tau1u - dtf
    m_uf, p_uf, t_uf, st = turn_from_nu_kernel(mach, nu_inf, p_inf, t_inf, phi_uf - alpha, gam)
    if st != OK:
        return acc, np.nan, np.nan, np.nan, np.nan, st
    # the aft half turns with the aft beam; as one panel (a calibration reading) with the forebody
    phi_ua = tau1u - dtf if p[P.CAL_UPPER_FOREBODY] > 0.5 else tau1u + dta
    same = phi_ua == phi_uf  # rigid (dtf = dta = 0): one turn for both panels
    if same:
        m_ua, p_ua, t_ua = m_uf, p_uf, t_uf
    else:
        m_ua, p_ua, t_ua, st = turn_from_nu_kernel(mach, nu_inf, p_inf, t_inf, phi_ua - alpha, gam)
        if st != OK:
            return acc, np.nan, np.nan, np.nan, np.nan, st
    gx, gz = _panel_force(p_uf - p_inf, len_uf, phi_uf, False)
    fx += gx
    fz += gz
    my += _moment(0.5 * x_cg, 0.5 * x_cg * math.tan(tau1u), gx, gz, x_cg, z_cg)
    n_f -= (p_uf - p_inf) * p[P.IPHI_UPPER_F]  # upper surface: upward load per unit x is -p_g
    gx, gz = _panel_force(p_ua - p_inf, len_ua, phi_ua, False)
    fx += gx
    fz += gz
    xm = 0.5 * (x_cg + p[P.L_TOTAL])
    my += _moment(xm, xm * math.tan(tau1u), gx, gz, x_cg, z_cg)
    n_a -= (p_ua - p_inf) * p[P.IPHI_UPPER_A]
    acc = (fx, fz, my, n_f, n_a, shear)
    if p[P.OPT_VISCOUS] > 0.5:
        acc = _add_shear_pair(
            acc, same, (m_uf, p_uf, t_uf), (m_ua, p_ua, t_ua), p[P.ECK_UF], p[P.ECK_UA],
            (phi_uf, 0.5 * x_cg, 0.5 * x_cg * math.tan(tau1u)), (phi_ua, xm, xm * math.tan(tau1u)), p,
        )  # fmt: skip
    return acc, p_uf, t_uf, p_ua, t_ua, OK


@kernel
def _region1(mach, p_inf, t_inf, alpha, dtf, p):
    """Region 1 (behind the bow shock, parallel to the deflected ramp), the state that feeds the inlet.

    Returns ``(theta_bow, beta, mach1, p1, t1, status)``: flow turning [rad], shock (or Mach-line) angle
    [rad] and the region-1 Mach number, pressure [Pa] and temperature [K] (§2.3).
    """
    gam = p[P.GAMMA]
    nan = np.nan
    phi_lf = -p[P.TAU1L] - dtf  # ramp angle (nose origin, z up)
    theta_bow = alpha - phi_lf
    if theta_bow > 0.0:
        tan_beta, pr1, _, tr1, mach1, st = oblique_shock_static_kernel(mach, theta_bow, gam)
        beta = math.atan(tan_beta)
        p1 = p_inf * pr1
        t1 = t_inf * tr1
    else:  # the ramp expands the flow (alpha < -tau1l): region 1 behind a fan led by the Mach line
        beta = math.asin(1.0 / mach) if mach >= 1.0 else nan
        mach1, p1, t1, st = turn_kernel(mach, p_inf, t_inf, theta_bow, gam)
    if st != OK:
        return theta_bow, nan, nan, nan, nan, st
    return theta_bow, beta, mach1, p1, t1, OK


@kernel
def _lower_forebody(mach, p_inf, t_inf, alpha, dtf, p, acc):
    """Section 3b: lower forebody (ramp); bow shock -> region 1, flow parallel to the deflected ramp.

    Returns ``(acc, theta_bow, beta, mach1, p1, t1, status)``.
    """
    fx, fz, my, n_f, n_a, shear = acc
    gam = p[P.GAMMA]
    nan = np.nan
    tau1l = p[P.TAU1L]
    l_f = p[P.L_F]
    phi_lf = -tau1l - dtf
    theta_bow, beta, mach1, p1, t1, st = _region1(mach, p_inf, t_inf, alpha, dtf, p)
    if st != OK:
        return acc, theta_bow, nan, nan, nan, nan, st
    len_lf = l_f / math.cos(tau1l)
    gx, gz = _panel_force(p1 - p_inf, len_lf, phi_lf, True)
    fx += gx
    fz += gz
    c = p[P.CAL_FORE_CENTRE]  # the resultant's place along the ramp / L_f: 0.5 for the uniform pressure
    my += _moment(c * l_f, c * p[P.Z_RAMP], gx, gz, p[P.X_CG], p[P.Z_CG])
    n_f += (p1 - p_inf) * p[P.IPHI_LOWER_F]
    acc = (fx, fz, my, n_f, n_a, shear)
    if p[P.OPT_VISCOUS] > 0.5:
        s = eckert_shear_scale_kernel(mach1, p1, t1, p[P.T_WALL], gam, p[P.R_GAS]) * p[P.ECK_LF]
        acc = _add_shear(acc, s, phi_lf, 0.5 * l_f, 0.5 * p[P.Z_RAMP], p)
    return acc, theta_bow, beta, mach1, p1, t1, OK


@kernel
def _capture(v, rho_inf, alpha, dtf, beta, mach1, p1, t1, p):
    """Section 4: inlet capture; a bow shock outside the cowl lip spills (§2.3).

    Returns ``(spill, v1, mdot)``: spillage flag, region-1 speed [m/s], captured mass flow [kg/(s m)].
    """
    gam = p[P.GAMMA]
    r_gas = p[P.R_GAS]
    v1 = mach1 * math.sqrt(gam * r_gas * t1)
    rho1 = p1 / (r_gas * t1)
    spill = beta - alpha >= p[P.LIP_ANGLE] + dtf
    if spill:
        mdot = rho1 * v1 * p[P.H_I] * math.cos(p[P.TAU1L])
    else:
        mdot = rho_inf * v * p[P.R_LIP] * math.sin(p[P.LIP_ANGLE] + alpha + dtf)
    return spill, v1, mdot


@kernel
def _nacelle(mach, nu_inf, p_inf, t_inf, alpha, dtf, dta, spill, mach1, p1, t1, p, acc):
    """Section 4: nacelle bottom (cowl outer surface), fore part to the CG and aft part to the exit.

    Returns ``(acc, p_nf, t_nf, p_na, t_na, status)``.
    """
    fx, fz, my, n_f, n_a, shear = acc
    gam = p[P.GAMMA]
    x_cg = p[P.X_CG]
    z_cg = p[P.Z_CG]
    l_f = p[P.L_F]
    phi_lf = -p[P.TAU1L] - dtf
    z_cowl = p[P.Z_RAMP] - p[P.H_I]
    x_exit = p[P.X_EXIT]
    phi_nf = -dtf
    phi_na = dta
    if spill:  # region-1 flow turns round the lip onto the nacelle
        m_up, nu_up, p_up, t_up, psi = mach1, prandtl_meyer_kernel(mach1, gam)[0], p1, t1, phi_lf
    else:  # free stream meets the nacelle directly
        m_up, nu_up, p_up, t_up, psi = mach, nu_inf, p_inf, t_inf, alpha
    m_nf, p_nf, t_nf, st = turn_from_nu_kernel(m_up, nu_up, p_up, t_up, psi - phi_nf, gam)
    if st != OK:
        return acc, np.nan, np.nan, np.nan, np.nan, st
    same = psi - phi_na == psi - phi_nf  # rigid (dtf = dta = 0): one turn for both panels
    if same:
        m_na, p_na, t_na = m_nf, p_nf, t_nf
    else:
        m_na, p_na, t_na, st = turn_from_nu_kernel(m_up, nu_up, p_up, t_up, psi - phi_na, gam)
        if st != OK:
            return acc, np.nan, np.nan, np.nan, np.nan, st
    len_nf = x_cg - l_f
    len_na = x_exit - x_cg
    gx, gz = _panel_force(p_nf - p_inf, len_nf, phi_nf, True)
    fx += gx
    fz += gz
    my += _moment(0.5 * (l_f + x_cg), z_cowl, gx, gz, x_cg, z_cg)
    n_f += (p_nf - p_inf) * p[P.IPHI_NAC_F]
    gx, gz = _panel_force(p_na - p_inf, len_na, phi_na, True)
    fx += gx
    fz += gz
    my += _moment(0.5 * (x_cg + x_exit), z_cowl, gx, gz, x_cg, z_cg)
    n_a += (p_na - p_inf) * p[P.IPHI_NAC_A]
    acc = (fx, fz, my, n_f, n_a, shear)
    if p[P.OPT_VISCOUS] > 0.5:
        acc = _add_shear_pair(
            acc, same, (m_nf, p_nf, t_nf), (m_na, p_na, t_na), p[P.ECK_NF], p[P.ECK_NA],
            (phi_nf, 0.5 * (l_f + x_cg), z_cowl), (phi_na, 0.5 * (x_cg + x_exit), z_cowl), p,
        )  # fmt: skip
    return acc, p_nf, t_nf, p_na, t_na, OK


@kernel
def _fore_sections(h, v, alpha, eta_f, eta_a, p):
    """Sections 1-4, which depend on neither delta_e nor Phi: free stream, upper surface, lower forebody,
    inlet capture and nacelle.

    Returns
    -------
    acc : tuple
        (F_x, F_z, M_y, N_f, N_a, shear) of these sections.
    free : tuple
        (mach, nu_inf, p_inf, t_inf, rho_inf, a_inf, d_tau_f, d_tau_a); nu_inf = nu(M_inf) [rad].
    inlet : tuple
        (theta_bow, beta, mach1, p1, t1, spill, v1, mdot), the region-1 state feeding the engine.
    panels : tuple
        (p_uf, t_uf, p_ua, t_ua, p_nf, t_nf, p_na, t_na), panel states for the piston terms and diagnostics.
    status : int
    """
    nan = np.nan
    # 1. free stream
    t_inf, p_inf, rho_inf, a_inf, _, st = us1976_kernel(h)
    mach = v / a_inf
    # 2. flexible panel rotations: fore panels nose up by dtf, aft panels tail up by dta (§1.3)
    dtf = p[P.SLOPE_F] * eta_f
    dta = p[P.SLOPE_A] * eta_a
    nu_inf = prandtl_meyer_kernel(mach, p[P.GAMMA])[0]  # shared by the free-stream expansions
    free = (mach, nu_inf, p_inf, t_inf, rho_inf, a_inf, dtf, dta)
    acc = _ACC0
    inlet = (nan, nan, nan, nan, nan, False, nan, nan)
    panels = (nan, nan, nan, nan, nan, nan, nan, nan)
    if st != OK:
        return acc, free, inlet, panels, st
    acc, p_uf, t_uf, p_ua, t_ua, st = _upper_surface(mach, nu_inf, p_inf, t_inf, alpha, dtf, dta, p, acc)
    if st != OK:
        return acc, free, inlet, panels, st
    acc, theta_bow, beta, mach1, p1, t1, st = _lower_forebody(mach, p_inf, t_inf, alpha, dtf, p, acc)
    if st != OK:
        return acc, free, (theta_bow, nan, nan, nan, nan, False, nan, nan), panels, st
    spill, v1, mdot = _capture(v, rho_inf, alpha, dtf, beta, mach1, p1, t1, p)
    inlet = (theta_bow, beta, mach1, p1, t1, spill, v1, mdot)
    acc, p_nf, t_nf, p_na, t_na, st = _nacelle(
        mach, nu_inf, p_inf, t_inf, alpha, dtf, dta, spill, mach1, p1, t1, p, acc
    )
    return acc, free, inlet, (p_uf, t_uf, p_ua, t_ua, p_nf, t_nf, p_na, t_na), st


@kernel
def _engine(mach1, p1, t1, v1, mdot, p_inf, phi, dtf, p, acc):
    """Section 5: the scramjet and its loads on the station-1 control volume (§3.5).

    Returns ``(acc, thrust, engine_fz, engine_moment, stations, status)``, stations = (mach2, p2, t2, mach3,
    p3, t3, t03, mach_e, p_e, t_e, v_e, phi_choke); ``phi_choke`` is valid also when ``status == CHOKED``.
    """
    fx, fz, my, n_f, n_a, shear = acc
    gam = p[P.GAMMA]
    mach2, p2, t2, mach3, p3, t3, t03, mach_e, p_e, t_e, v_e, f, phi_choke, st = scramjet_kernel(
        mach1,
        p1,
        t1,
        phi,
        p[P.AREA_D],
        p[P.AREA_N],
        p[P.F_ST],
        p[P.H_F],
        p[P.ETA_C],
        p[P.CP],
        gam,
        p[P.R_GAS],
    )
    stations = (mach2, p2, t2, mach3, p3, t3, t03, mach_e, p_e, t_e, v_e, phi_choke)
    if st != OK:
        return acc, np.nan, np.nan, np.nan, stations, st
    h_i = p[P.H_I]
    tau1l = p[P.TAU1L]
    ramp = tau1l + dtf
    a1 = h_i * math.cos(tau1l)
    z_engine = p[P.Z_RAMP] - 0.5 * h_i
    g_in = mdot * v1 + (p1 - p_inf) * a1
    g_out = mdot * (1.0 + f) * v_e + (p_e - p_inf) * p[P.A_E]
    thrust = g_out - g_in * math.cos(ramp)
    engine_fz = -g_in * math.sin(ramp) if p[P.OPT_INLET_TURNING] > 0.5 else 0.0
    engine_moment = _moment(p[P.L_F], z_engine, g_in * math.cos(ramp), engine_fz, p[P.X_CG], p[P.Z_CG])
    engine_moment += _moment(p[P.X_EXIT], z_engine, -g_out, 0.0, p[P.X_CG], p[P.Z_CG])
    fz += engine_fz
    my += engine_moment
    n_f += engine_fz * p[P.PHI_F_INLET]
    return (fx, fz, my, n_f, n_a, shear), thrust, engine_fz, engine_moment, stations, OK


@kernel
def choking_limit_kernel(h, v, alpha, eta_f, p):
    """The thermal-choking limit Phi_choke of the combustor at a flight state (compiled; never raises).

    The limit is the Phi at which the Rayleigh combustor's exit reaches Mach 1 (:func:`choking_phi_kernel`,
    model notes §3.2). It depends on the combustor-entry state only: the free stream (h, M = V / a(h)),
    the bow shock of the ramp (alpha and the fore-beam rotation d_tau_f = eta_f * tip slope) and the
    diffuser; not on eta_a, delta_e or Phi. It is the ``PHI_CHOKE`` diagnostic of :func:`forces_kernel`
    at the same state (the same compiled steps: :func:`_region1`, ``combustor_entry_kernel``).

    Parameters
    ----------
    h : float
        Geometric altitude [m].
    v : float
        Airspeed [m/s].
    alpha : float
        Angle of attack [rad].
    eta_f : float
        Fore-beam generalised coordinate [kg^0.5 m^0.5].
    p : ndarray
        Parameter vector from :func:`pack_parameters`.

    Returns
    -------
    phi_choke : float
        Choking equivalence ratio [-] (``inf`` if no heat release can choke the flow); NaN unless OK.
    status : int
        ``OK``; ``NONFINITE`` / ``BELOW_RANGE`` for bad inputs (V <= 0); the failing relation's status
        (altitude range, ``DETACHED`` bow shock, ...).
    """
    nan = np.nan
    st = _input_status(h, v, alpha, eta_f, 0.0, 0.0, 0.0)
    if st != OK:
        return nan, st
    t_inf, p_inf, _, a_inf, _, st = us1976_kernel(h)
    if st != OK:
        return nan, st
    _, _, mach1, p1, t1, st = _region1(v / a_inf, p_inf, t_inf, alpha, p[P.SLOPE_F] * eta_f, p)
    if st != OK:
        return nan, st
    t0, _, _, _, r2, st = combustor_entry_kernel(mach1, p1, t1, p[P.AREA_D], p[P.GAMMA])
    if st != OK:
        return nan, st
    return choking_phi_kernel(r2, t0, p[P.F_ST], p[P.H_F], p[P.ETA_C], p[P.CP]), OK


@kernel
def _aftbody(p_e, p_inf, dta, p, acc):
    """Section 6: aftbody (external nozzle), exit pressure decaying to p_inf (§2.5)."""
    fx, fz, my, n_f, n_a, shear = acc
    x_exit = p[P.X_EXIT]
    phi_ab = p[P.TAU_AFT] + dta
    l_ab = p[P.L_AFTBODY]
    model = int(p[P.OPT_AFTBODY_MODEL])
    f_ab, m1_ab = aftbody_pressure_integrals(p_e, p_inf, l_ab, model)
    gx, gz = _panel_force(f_ab, 1.0, phi_ab, True)
    fx += gx
    fz += gz
    s_c = m1_ab / f_ab if f_ab != 0.0 else 0.5 * l_ab
    x, z = x_exit + s_c * math.cos(phi_ab), p[P.Z_RAMP] + s_c * math.sin(phi_ab)
    my += _moment(x, z, gx, gz, p[P.X_CG], p[P.Z_CG])
    for k in range(N_GAUSS):
        n_a += aftbody_gauge_pressure(p_e, p_inf, p[P.GAUSS_S + k], model) * p[P.GAUSS_S + N_GAUSS + k]
    return fx, fz, my, n_f, n_a, shear


@kernel
def _elevator_loads(mach, nu_inf, p_inf, t_inf, alpha, delta_e, eta_a, p):
    """Section 7: elevator, a flat plate in the free stream, trailing edge down + (§2.3, §2.4).

    Returns ``(loads, de_eff, f_el, faces, status)``: loads = (F_x, F_z, F_x, F_z, shear) of the pressure
    and (when viscous) friction forces for :func:`_add_elevator`, the effective incidence [rad], the normal
    force [N/m] and faces = (m_el, p_el, t_el, m_eu, p_eu, t_eu), lower and upper face states.
    """
    gam = p[P.GAMMA]
    nan = np.nan
    slope_el = p[P.SLOPE_A_ELEV] if p[P.OPT_ELEVATOR_LOCAL_SLOPE] > 0.5 else p[P.SLOPE_A]
    de_eff = delta_e - slope_el * eta_a
    fail = (nan, nan, nan, nan, nan)
    m_el, p_el, t_el, st = turn_from_nu_kernel(mach, nu_inf, p_inf, t_inf, alpha + de_eff, gam)
    if st != OK:
        return fail, de_eff, nan, (nan, nan, nan, nan, nan, nan), st
    m_eu, p_eu, t_eu, st = turn_from_nu_kernel(mach, nu_inf, p_inf, t_inf, -(alpha + de_eff), gam)
    faces = (m_el, p_el, t_el, m_eu, p_eu, t_eu)
    if st != OK:
        return fail, de_eff, nan, faces, st
    s_cs = p[P.S_CS]
    f_el = (p_el - p_eu) * s_cs * p[P.CAL_ELEVATOR]
    gx, gz = f_el * math.sin(de_eff), f_el * math.cos(de_eff)
    s = 0.0
    gxv = 0.0
    gzv = 0.0
    if p[P.OPT_VISCOUS] > 0.5:
        t_wall = p[P.T_WALL]
        r_gas = p[P.R_GAS]
        s = eckert_shear_scale_kernel(m_el, p_el, t_el, t_wall, gam, r_gas) * p[P.ECK_EL]
        s += eckert_shear_scale_kernel(m_eu, p_eu, t_eu, t_wall, gam, r_gas) * p[P.ECK_EL]
        gxv, gzv = s * math.cos(de_eff), -s * math.sin(de_eff)
    return (gx, gz, gxv, gzv, s), de_eff, f_el, faces, OK


@kernel
def _add_elevator(acc, loads, p):
    """acc plus the elevator loads of :func:`_elevator_loads` (pressure, then friction when viscous)."""
    fx, fz, my, n_f, n_a, shear = acc
    gx, gz, gxv, gzv, s = loads
    x_el = p[P.X_ELEV]
    z_el = p[P.Z_ELEV]
    x_cg = p[P.X_CG]
    z_cg = p[P.Z_CG]
    fx += gx
    fz += gz
    my += _moment(x_el, z_el, gx, gz, x_cg, z_cg)
    n_a += gz * p[P.PHI_A_ELEV]
    if p[P.OPT_VISCOUS] > 0.5:
        fx += gxv
        fz += gzv
        my += _moment(x_el, z_el, gxv, gzv, x_cg, z_cg)
        shear += s
    return fx, fz, my, n_f, n_a, shear


@kernel
def _piston_loads(acc, q, eta_f_dot, eta_a_dot, p_inf, panels, p1, t1, p_e, t_e, de_eff, faces, p):
    """Section 8: local piston theory on the panels and the elevator from the rates (model notes §2.7)."""
    fx, fz, my, n_f, n_a, shear = acc
    gam = p[P.GAMMA]
    r_gas = p[P.R_GAS]
    x_cg = p[P.X_CG]
    z_cg = p[P.Z_CG]
    model = int(p[P.OPT_AFTBODY_MODEL])
    p_uf, t_uf, p_ua, t_ua, p_nf, t_nf, p_na, t_na = panels
    _, p_el, t_el, _, p_eu, t_eu = faces
    panel_p = (p_uf, p_ua, p1, p_nf, p_na, 0.0)
    panel_t = (t_uf, t_ua, t1, t_nf, t_na, 0.0)
    for k in range(N_PISTON_PANELS * N_PISTON_GAUSS):
        j = PISTON_START + k * PISTON_STRIDE
        x, z, nx, nz = p[j], p[j + 1], p[j + 2], p[j + 3]
        panel = int(p[j + 8])
        if panel == N_PISTON_PANELS - 1:  # aftbody: local p(s), isentropic from the nozzle exit
            pk = p_inf + aftbody_gauge_pressure(p_e, p_inf, p[j + 7], model)
            tk = t_e * (pk / p_e) ** ((gam - 1.0) / gam)
        else:
            pk = panel_p[panel]
            tk = panel_t[panel]
        if pk <= 0.0 or tk <= 0.0:
            continue
        rate = eta_f_dot if p[j + 6] < 0.5 else eta_a_dot
        vx = q * (z - z_cg)  # rigid pitch (nose up +) in x-aft/z-up axes, plus the beam's modal velocity
        vz = -q * (x - x_cg) + p[j + 4] * rate
        dp = _piston_pressure(pk, pk / (r_gas * tk), math.sqrt(gam * r_gas * tk), vx * nx + vz * nz, gam) - pk
        gx, gz = -dp * p[j + 5] * nx, -dp * p[j + 5] * nz
        fx += gx
        fz += gz
        my += _moment(x, z, gx, gz, x_cg, z_cg)
        if p[j + 6] < 0.5:
            n_f += gz * p[j + 4]
        else:
            n_a += gz * p[j + 4]
    # elevator: both faces of the plate at its centre, moving with the aft beam
    x, z = p[P.X_ELEV], p[P.Z_ELEV]
    vx = q * (z - z_cg)
    vz = -q * (x - x_cg) + p[P.PHI_A_ELEV] * eta_a_dot
    ux, uz = math.sin(de_eff), math.cos(de_eff)  # upper-face outward normal
    v_up = vx * ux + vz * uz
    dpl = 0.0  # a face expanded to vacuum (p = T = 0) carries no piston load
    if p_el > 0.0:
        dpl = _piston_pressure(p_el, p_el / (r_gas * t_el), math.sqrt(gam * r_gas * t_el), -v_up, gam) - p_el
    dpu = 0.0
    if p_eu > 0.0:
        dpu = _piston_pressure(p_eu, p_eu / (r_gas * t_eu), math.sqrt(gam * r_gas * t_eu), v_up, gam) - p_eu
    df = (dpl - dpu) * p[P.S_CS] * p[P.CAL_ELEVATOR]
    gx, gz = df * ux, df * uz
    fx += gx
    fz += gz
    my += _moment(x, z, gx, gz, x_cg, z_cg)
    n_a += gz * p[P.PHI_A_ELEV]
    return fx, fz, my, n_f, n_a, shear


@kernel
def _wind_axes(acc, ca, sa):
    """Section 9: (lift, drag) from (F_x, F_z); D along (cos a, sin a), L along (-sin a, cos a)."""
    fx = acc[0]
    fz = acc[1]
    return -fx * sa + fz * ca, fx * ca + fz * sa


@kernel
def forces_rates_kernel(h, v, alpha, eta_f, eta_a, delta_e, phi, q, eta_f_dot, eta_a_dot, p, diag):
    """Forces, moment and generalised forces at one state (compiled; never raises).

    Parameters
    ----------
    h : float
        Geometric altitude [m].
    v : float
        Airspeed [m/s].
    alpha : float
        Angle of attack [rad].
    eta_f, eta_a : float
        Generalised coordinates of the fore and aft beam modes (mass-normalised) [sqrt(kg) m / sqrt(kg/m)].
    delta_e : float
        Elevator deflection, trailing edge down + [rad].
    phi : float
        Fuel equivalence ratio [-].
    q, eta_f_dot, eta_a_dot : float
        Pitch rate [rad/s] and modal rates; they act only through the optional piston-theory terms.
    p : ndarray
        Parameter vector from :func:`pack_parameters`.
    diag : ndarray
        Length ``N_DIAG`` to receive diagnostics, or length 0 to skip them.

    Returns
    -------
    lift, drag, moment, thrust, n_f, n_a : float
        [N/m], [N/m], [N m/m], [N/m], generalised forces [N/m per unit mode amplitude].
    status : int
        ``OK`` or the first failing relation's status (``DETACHED``, ``CHOKED``, altitude range, ...).

    Notes
    -----
    The sum of the sections of model notes §7: 1-4 (free stream, upper surface, lower forebody, capture,
    nacelle: :func:`_fore_sections`), 5 engine, 6 aftbody, 7 elevator, 8 optional piston theory, 9 wind
    axes. :func:`design_forces_kernel` composes the same sections for the controller's design model.
    The vehicle's calibration factors (:mod:`ahv.calibration`, neutral by default) enter through ``p``: the
    load factor on all six outputs, the ramp resultant's arm, the elevator's pressure force and the upper
    surface's reading; the diagnostics are those of the unscaled flow.
    """
    nan = np.nan
    st = _input_status(h, v, alpha, eta_f, eta_a, delta_e, phi)
    if st != OK:
        return nan, nan, nan, nan, nan, nan, st
    write = diag.size > 0
    acc, free, inlet, panels, st = _fore_sections(h, v, alpha, eta_f, eta_a, p)
    if st != OK:
        return nan, nan, nan, nan, nan, nan, st
    mach, nu_inf, p_inf, t_inf, rho_inf, a_inf, dtf, dta = free
    theta_bow, beta, mach1, p1, t1, spill, v1, mdot = inlet
    acc, thrust, engine_fz, engine_moment, stations, st = _engine(
        mach1, p1, t1, v1, mdot, p_inf, phi, dtf, p, acc
    )
    mach2, p2, t2, mach3, p3, t3, t03, mach_e, p_e, t_e, v_e, phi_choke = stations
    if write:
        diag[D.PHI_CHOKE] = phi_choke
        diag[D.CHOKE_MARGIN] = phi_choke - phi
    if st != OK:
        return nan, nan, nan, nan, nan, nan, st
    acc = _aftbody(p_e, p_inf, dta, p, acc)
    loads, de_eff, f_el, faces, st = _elevator_loads(mach, nu_inf, p_inf, t_inf, alpha, delta_e, eta_a, p)
    if st != OK:
        return nan, nan, nan, nan, nan, nan, st
    acc = _add_elevator(acc, loads, p)
    if p[P.OPT_PISTON] > 0.5 and (q != 0.0 or eta_f_dot != 0.0 or eta_a_dot != 0.0):
        acc = _piston_loads(acc, q, eta_f_dot, eta_a_dot, p_inf, panels, p1, t1, p_e, t_e, de_eff, faces, p)
    lift, drag = _wind_axes(acc, math.cos(alpha), math.sin(alpha))
    _, _, my, n_f, n_a, shear_total = acc

    if write:
        qbar = 0.5 * rho_inf * v * v
        vals = (
            mach, p_inf, t_inf, rho_inf, a_inf, qbar, dtf, dta, theta_bow, beta, mach1, p1, t1,
            1.0 if spill else 0.0, mdot, mach2, p2, t2, mach3, p3, t3, t03,
        )  # fmt: skip
        for i in range(len(vals)):
            diag[i] = vals[i]
        p_uf, _, p_ua, _, p_nf, _, p_na, _ = panels
        diag[D.MACH_E] = mach_e
        diag[D.P_E] = p_e
        diag[D.T_E] = t_e
        diag[D.V_E] = v_e
        diag[D.P_UPPER_F] = p_uf
        diag[D.P_UPPER_A] = p_ua
        diag[D.P_NACELLE_F] = p_nf
        diag[D.P_NACELLE_A] = p_na
        diag[D.P_ELEV_LOWER] = faces[1]
        diag[D.P_ELEV_UPPER] = faces[4]
        diag[D.ENGINE_FZ] = engine_fz
        diag[D.ENGINE_MOMENT] = engine_moment
        diag[D.ELEVATOR_FORCE] = f_el
        diag[D.VISCOUS_DRAG] = shear_total
    k = p[P.CAL_LOAD]  # the load factor (1 uncalibrated); the diagnostics are the unscaled flow
    return k * lift, k * drag, k * my, k * thrust, k * n_f, k * n_a, OK


DESIGN_INPUTS = ("(delta_e, phi)", "(0, phi)", "(delta_e, 0)", "(0, 0)")
"""Rows of :func:`design_forces_kernel`'s output: the (delta_e, Phi) combination of each row."""
DESIGN_OUTPUTS = ("lift", "drag", "moment", "thrust")
"""Columns of :func:`design_forces_kernel`'s output."""


@kernel
def _design_row(out, k, st_in, st_engine, acc_engine, thrust, st_elev, loads, ca, sa, p):
    """Row ``k`` of the design-model output from an engine branch and an elevator branch; its status."""
    st = st_in
    if st == OK:
        st = st_engine
    if st == OK:
        st = st_elev
    if st != OK:
        out[k, 0] = out[k, 1] = out[k, 2] = out[k, 3] = np.nan
        return st
    acc = _add_elevator(acc_engine, loads, p)
    lift, drag = _wind_axes(acc, ca, sa)
    c = p[P.CAL_LOAD]
    out[k, 0] = c * lift
    out[k, 1] = c * drag
    out[k, 2] = c * acc[2]
    out[k, 3] = c * thrust
    return OK


@kernel
def design_forces_kernel(h, v, alpha, delta_e, phi, q, p, out):
    """Rigid design-model forces at (delta_e, Phi), (0, Phi), (delta_e, 0), (0, 0) (compiled; never raises).

    The controller's control effectiveness is taken relative to zero input on the rigid design model
    (paper Eq. 43, with Eq. 33): each sample needs L, D, M_y, T at the four input combinations, at
    eta_f = eta_a = 0 and zero modal rates. This kernel evaluates them in one pass, for about the cost of
    1.5 calls of :func:`forces_rates_kernel` at eta = 0 instead of 4 (``benchmarks/bench_forces.py``).

    Parameters
    ----------
    h : float
        Geometric altitude [m].
    v : float
        Airspeed [m/s].
    alpha : float
        Angle of attack [rad].
    delta_e : float
        Elevator deflection, trailing edge down + [rad].
    phi : float
        Fuel equivalence ratio [-].
    q : float
        Pitch rate [rad/s]; it acts only through the optional piston-theory terms.
    p : ndarray
        Parameter vector from :func:`pack_parameters`.
    out : ndarray, shape (4, 4)
        Receives row k = (lift [N/m], drag [N/m], moment [N m/m], thrust [N/m]) at the inputs
        k = 0: (delta_e, phi), 1: (0, phi), 2: (delta_e, 0), 3: (0, 0) (:data:`DESIGN_INPUTS`); NaN in a row
        whose evaluation fails.

    Returns
    -------
    status : int
        ``OK``, or the status of the first row (in row order) whose evaluation fails, which is the status
        :func:`forces_rates_kernel` returns at that row's inputs (``CHOKED``, ``DETACHED``, ...).

    Notes
    -----
    Row k equals ``forces_rates_kernel(h, v, alpha, 0, 0, delta_e_k, phi_k, q, 0, 0, p, ...)[:4]``, to the
    last bit. The additivity it relies on is exact, not a linearisation: the model is a sum of sections
    (model notes §7) whose flow states are computed independently from the free stream or region 1.
    Sections 1-4 (free stream, upper surface, lower forebody and bow shock, inlet capture, nacelle) depend
    on neither delta_e nor Phi; the engine and aftbody (sections 5-6) depend on Phi and the region-1 state
    only; the elevator (section 7) is a flat plate in the free stream that depends on delta_e only. L and D
    are the same rotation of (F_x, F_z) for every row, and the thrust comes from the engine alone. So
    sections 1-4 are evaluated once, the engine + aftbody at Phi and at 0, the elevator at delta_e and at
    0, and each row adds its branches in the order :func:`forces_rates_kernel` does (the same rounding).
    With piston theory on and q != 0 the piston pressures depend on every panel state (and the elevator's
    on delta_e), so the kernel then falls back to four :func:`forces_rates_kernel` calls.
    """
    nan = np.nan
    if p[P.OPT_PISTON] > 0.5 and q != 0.0:
        no_diag = out[0, :0]  # an empty view: no diagnostics, no allocation
        status = OK
        for k in range(4):
            de_k = delta_e if k == 0 or k == 2 else 0.0
            phi_k = phi if k < 2 else 0.0
            lift, drag, my, thrust, _, _, st = forces_rates_kernel(
                h, v, alpha, 0.0, 0.0, de_k, phi_k, q, 0.0, 0.0, p, no_diag
            )
            out[k, 0] = lift
            out[k, 1] = drag
            out[k, 2] = my
            out[k, 3] = thrust
            if status == OK:
                status = st
        return status
    st_in0 = _input_status(h, v, alpha, 0.0, 0.0, delta_e, phi)
    st_in1 = _input_status(h, v, alpha, 0.0, 0.0, 0.0, phi)
    st_in2 = _input_status(h, v, alpha, 0.0, 0.0, delta_e, 0.0)
    st_in3 = _input_status(h, v, alpha, 0.0, 0.0, 0.0, 0.0)
    if st_in3 != OK:  # h, V or alpha invalid: every row fails at its inputs
        out[:, :] = nan
        return st_in0
    acc, free, inlet, _, st = _fore_sections(h, v, alpha, 0.0, 0.0, p)
    if st != OK:
        out[:, :] = nan
        return st_in0 if st_in0 != OK else st  # row 0 fails first: at its inputs or in sections 1-4
    mach, nu_inf, p_inf, t_inf, _, _, dtf, dta = free
    _, _, mach1, p1, t1, _, v1, mdot = inlet
    # engine + aftbody at Phi and at 0
    acc_phi, thrust_phi, _, _, stations, st_phi = _engine(mach1, p1, t1, v1, mdot, p_inf, phi, dtf, p, acc)
    if st_phi == OK:
        acc_phi = _aftbody(stations[8], p_inf, dta, p, acc_phi)
    acc_0, thrust_0, _, _, stations, st_0 = _engine(mach1, p1, t1, v1, mdot, p_inf, 0.0, dtf, p, acc)
    if st_0 == OK:
        acc_0 = _aftbody(stations[8], p_inf, dta, p, acc_0)
    # elevator at delta_e and at 0
    loads_de, _, _, _, st_de = _elevator_loads(mach, nu_inf, p_inf, t_inf, alpha, delta_e, 0.0, p)
    loads_z, _, _, _, st_z = _elevator_loads(mach, nu_inf, p_inf, t_inf, alpha, 0.0, 0.0, p)
    ca = math.cos(alpha)
    sa = math.sin(alpha)
    s0 = _design_row(out, 0, st_in0, st_phi, acc_phi, thrust_phi, st_de, loads_de, ca, sa, p)
    s1 = _design_row(out, 1, st_in1, st_phi, acc_phi, thrust_phi, st_z, loads_z, ca, sa, p)
    s2 = _design_row(out, 2, st_in2, st_0, acc_0, thrust_0, st_de, loads_de, ca, sa, p)
    s3 = _design_row(out, 3, st_in3, st_0, acc_0, thrust_0, st_z, loads_z, ca, sa, p)
    return s0 if s0 != OK else s1 if s1 != OK else s2 if s2 != OK else s3


@dataclass(frozen=True)
class ForceOptions:
    """Modelling options of the force model (the open choices of model notes §13).

    Attributes
    ----------
    inlet_turning : bool
        Include the engine's inlet-turning z force (§3.5). Default True: the Chavez & Schmidt bookkeeping,
        and the station-1 control volume is incomplete without it.
    aftbody_model : str
        ``"chavez-schmidt"`` (default, Chavez & Schmidt 1994) or ``"linear"`` pressure decay (§2.5).
    viscous : bool
        Add Eckert turbulent skin friction on the external panels (§2.6). Default True: BD 2007 is
        inviscid, but friction is real drag (~7 kN/m at trim) and with it (and eta_c = 0.82) the trims need
        the paper's Phi (Table 1) and fig3's velocity settles in ~52 s (paper: 40-50 s); inviscid, Phi is
        33 % low and the velocity settles in 23 s (docs/dynamics.md, calibration).
    wall_temperature : float
        Wall temperature for the Eckert reference temperature [K] (choice: 1000 K, model notes §2.6).
    elevator_local_slope : bool
        Elevator incidence uses the aft-beam slope at x_cs (True) or the tip slope (False) (§1.3).
    piston_theory : bool
        Add local piston-theory pressures from the pitch rate and the modal rates (§2.7, Oppenheimer &
        Doman 2006). Default False: the paper's force table has no q or eta-dot argument.
    """

    inlet_turning: bool = True
    aftbody_model: str = "chavez-schmidt"
    viscous: bool = True
    wall_temperature: float = 1000.0
    elevator_local_slope: bool = True
    piston_theory: bool = False

    def __post_init__(self) -> None:
        if self.aftbody_model not in ("chavez-schmidt", "linear"):
            raise ConfigError(
                f"ForceOptions.aftbody_model={self.aftbody_model!r} must be 'chavez-schmidt' or 'linear'"
            )
        if not (math.isfinite(self.wall_temperature) and self.wall_temperature > 0.0):
            raise ConfigError(
                f"ForceOptions.wall_temperature={self.wall_temperature} K must be finite and > 0"
            )

    def to_dict(self) -> dict:
        """Plain dict (for provenance attributes and cache keys)."""
        return asdict(self)


def pack_parameters(vehicle: Vehicle | None = None, options: ForceOptions | None = None) -> np.ndarray:
    """Flat float64 parameter vector for :func:`forces_kernel` (layout: :class:`P`).

    The modal load integrals are constants of the geometry, so they are computed here once: over each
    panel's stretch of its beam, Int phi dx (uniform pressure), phi at the point loads (inlet turning force
    at x = L_f, elevator at x_cs), and Gauss–Legendre nodes for the aftbody's non-uniform pressure.
    """
    vehicle = vehicle or Vehicle()
    options = options or ForceOptions()
    g = vehicle_geometry(vehicle)
    fore, aft = beam_modes(vehicle)
    x_cg = g.cg[0]
    l_f = g.ramp_end[0]
    x_exit = g.aftbody_start[0]
    length = g.trailing_edge[0]
    if not l_f < x_cg < x_exit:
        raise ConfigError(
            f"Geometry: the CG (x_cg={x_cg:g} m) must lie over the engine, between L_f={l_f:g} m and "
            f"L_f + L_n={x_exit:g} m, for the panel-to-beam assignment of model notes §4.3"
        )
    p = np.zeros(N_PARAMS)
    p[P.X_CG], p[P.Z_CG] = x_cg, g.cg[1]
    p[P.TAU1U], p[P.TAU1L], p[P.TAU_AFT] = g.tau1u, g.tau1l, g.tau_aft
    p[P.L_F], p[P.L_TOTAL], p[P.X_EXIT] = l_f, length, x_exit
    p[P.Z_RAMP], p[P.H_I] = g.ramp_end[1], g.h_i
    p[P.LIP_ANGLE], p[P.R_LIP] = g.lip_angle, g.r_lip
    p[P.L_AFTBODY] = g.aftbody_length
    p[P.X_ELEV], p[P.Z_ELEV] = g.elevator
    p[P.S_CS], p[P.A_E], p[P.AREA_N], p[P.AREA_D] = g.S_cs, g.A_e, g.A_n, g.A_d
    e = vehicle.engine
    p[P.F_ST], p[P.H_F], p[P.ETA_C], p[P.CP] = e.f_st, e.H_f, e.eta_c, e.cp
    p[P.GAMMA], p[P.R_GAS] = GAMMA, R_AIR
    p[P.SLOPE_F], p[P.SLOPE_A] = fore.tip_slope_per_eta, aft.tip_slope_per_eta
    xi_el = p[P.X_ELEV] - x_cg
    p[P.SLOPE_A_ELEV] = float(aft.slope(xi_el))
    # beam coordinates: fore xi = x_cg - x, aft xi = x - x_cg (both from the clamp at the CG)
    p[P.IPHI_UPPER_F] = fore.segment_integrals(0.0, x_cg)[0]
    p[P.IPHI_LOWER_F] = fore.segment_integrals(x_cg - l_f, x_cg)[0]
    p[P.IPHI_NAC_F] = fore.segment_integrals(0.0, x_cg - l_f)[0]
    p[P.IPHI_UPPER_A] = aft.segment_integrals(0.0, length - x_cg)[0]
    p[P.IPHI_NAC_A] = aft.segment_integrals(0.0, x_exit - x_cg)[0]
    p[P.PHI_F_INLET] = float(fore.shape(x_cg - l_f))
    p[P.PHI_A_ELEV] = float(aft.shape(xi_el))
    nodes, weights = np.polynomial.legendre.leggauss(N_GAUSS)
    s = 0.5 * (nodes + 1.0)  # s / l_a in (0, 1)
    dx = g.aftbody_length * math.cos(
        g.tau_aft
    )  # aftbody's x extent: the load per unit x is the gauge pressure
    xi = x_exit - x_cg + s * dx
    p[P.GAUSS_S : P.GAUSS_S + N_GAUSS] = s
    p[P.GAUSS_S + N_GAUSS : P.GAUSS_S + 2 * N_GAUSS] = 0.5 * weights * dx * np.asarray(aft.shape(xi))
    p[P.OPT_INLET_TURNING] = float(options.inlet_turning)
    p[P.OPT_AFTBODY_MODEL] = 0.0 if options.aftbody_model == "chavez-schmidt" else 1.0
    p[P.OPT_VISCOUS] = float(options.viscous)
    p[P.T_WALL] = options.wall_temperature
    p[P.OPT_ELEVATOR_LOCAL_SLOPE] = float(options.elevator_local_slope)
    p[P.OPT_PISTON] = float(options.piston_theory)
    cal = vehicle.calibration
    p[P.CAL_LOAD], p[P.CAL_FORE_CENTRE] = cal.aero_load, cal.forebody_centre
    p[P.CAL_ELEVATOR] = cal.elevator_effectiveness
    p[P.CAL_UPPER_FOREBODY] = float(cal.upper_surface == "forebody")
    # panel running lengths as the kernel's panels have them (fore and aft parts continue one boundary layer)
    len_uf = float(p[P.X_CG]) / math.cos(float(p[P.TAU1U]))
    len_ua = (float(p[P.L_TOTAL]) - float(p[P.X_CG])) / math.cos(float(p[P.TAU1U]))
    len_nf = float(p[P.X_CG]) - float(p[P.L_F])
    len_na = float(p[P.X_EXIT]) - float(p[P.X_CG])
    p[P.ECK_UF] = eckert_length_factor(0.0, len_uf)
    p[P.ECK_UA] = eckert_length_factor(len_uf, len_uf + len_ua)
    p[P.ECK_LF] = eckert_length_factor(0.0, float(p[P.L_F]) / math.cos(float(p[P.TAU1L])))
    p[P.ECK_NF] = eckert_length_factor(0.0, len_nf)
    p[P.ECK_NA] = eckert_length_factor(len_nf, len_nf + len_na)
    p[P.ECK_EL] = eckert_length_factor(0.0, float(p[P.S_CS]))
    p[PISTON_START:] = _piston_nodes(g, fore, aft).ravel()
    return p


def _piston_nodes(g, fore, aft) -> np.ndarray:
    """Gauss nodes of the piston-theory panels, rows (x, z, n_x, n_z, phi, w*len, beam, s/l, panel)."""
    x_cg = g.cg[0]
    z_cowl = g.cowl_lip[1]
    panels = (  # (start, end, outward normal, beam: 0 fore / 1 aft), in the kernel's panel order
        (g.nose, g.upper_at_cg, g.n_upper, 0),
        (g.upper_at_cg, g.trailing_edge, g.n_upper, 1),
        (g.nose, g.ramp_end, g.n_lower_forebody, 0),
        (g.cowl_lip, (x_cg, z_cowl), g.n_nacelle, 0),
        ((x_cg, z_cowl), g.cowl_trailing_edge, g.n_nacelle, 1),
        (g.aftbody_start, g.trailing_edge, g.n_aftbody, 1),
    )
    t, w = np.polynomial.legendre.leggauss(N_PISTON_GAUSS)
    t = 0.5 * (t + 1.0)
    rows = []
    for i, (a, b, n, beam) in enumerate(panels):
        a, b = np.asarray(a, float), np.asarray(b, float)
        length = float(np.hypot(*(b - a)))
        for tk, wk in zip(t, w, strict=True):
            x, z = a + tk * (b - a)
            mode = fore.shape(x_cg - x) if beam == 0 else aft.shape(x - x_cg)
            rows.append((x, z, n[0], n[1], mode, 0.5 * wk * length, beam, tk, i))
    return np.array(rows, dtype=np.float64)


@dataclass(frozen=True)
class Forces:
    """Forces at one state (SI, per unit span). ``diagnostics`` maps :class:`D` names to values."""

    lift: float
    drag: float
    moment: float
    thrust: float
    N_f: float
    N_a: float
    diagnostics: dict[str, float] | None = None

    def to_json_dict(self) -> dict[str, float]:
        """Unit-named keys as used by ``ahv forces --json``."""
        out = {
            "lift_N_per_m": self.lift,
            "drag_N_per_m": self.drag,
            "moment_Nm_per_m": self.moment,
            "thrust_N_per_m": self.thrust,
            "N_f": self.N_f,
            "N_a": self.N_a,
        }
        if self.diagnostics:
            out |= {k.lower(): v for k, v in self.diagnostics.items()}
        return out


class DirectForces(NamedTuple):
    """The direct first-principles force source as compiled code takes it (:attr:`ForceModel.arrays`): the
    packed parameters (:func:`pack_parameters`). Its type, against :class:`ahv.table.TableArrays`, selects
    the source when a kernel is compiled (:mod:`ahv.dynamics.eom`), so a run compiles only its own."""

    fp: np.ndarray


class ForceModel:
    """A vehicle + options bound to a packed parameter vector; evaluates :func:`forces_kernel`.

    Parameters
    ----------
    vehicle : Vehicle, optional
        Defaults to the paper's appendix vehicle.
    options : ForceOptions, optional
        Modelling choices (model notes §13); defaults documented on :class:`ForceOptions`.
    """

    def __init__(self, vehicle: Vehicle | None = None, options: ForceOptions | None = None) -> None:
        self.vehicle = vehicle or Vehicle()
        self.options = options or ForceOptions()
        self.params = pack_parameters(self.vehicle, self.options)
        self.params.setflags(write=False)
        self.arrays = DirectForces(self.params)
        """This model as a force source of compiled code (:class:`DirectForces`)."""

    def __repr__(self) -> str:
        return f"ForceModel(vehicle={self.vehicle.hash()[:12]}, options={self.options})"

    def with_calibration(self, calibration) -> ForceModel:
        """This model with the vehicle's calibration factors replaced (:mod:`ahv.calibration`); ``self``
        when they are already these."""
        if calibration == self.vehicle.calibration:
            return self
        return ForceModel(self.vehicle.with_calibration(calibration), self.options)

    def evaluate(
        self,
        altitude_m: float,
        velocity_m_s: float,
        alpha: float,
        eta_f: float = 0.0,
        eta_a: float = 0.0,
        delta_e: float = 0.0,
        phi: float = 0.0,
        diagnostics: bool = False,
        q: float = 0.0,
        eta_f_dot: float = 0.0,
        eta_a_dot: float = 0.0,
    ) -> Forces:
        """L, D, M_y, T, N_f, N_a at one state (angles in radians).

        The rates ``q`` [rad/s], ``eta_f_dot``, ``eta_a_dot`` matter only with ``piston_theory`` on.

        Raises
        ------
        ahv.errors.EnvelopeError
            Altitude out of range, detached bow/panel shock, Mach < 1 somewhere.
        ahv.errors.ThermalChokingError
            Phi beyond the thermal-choking limit of this inlet state (the message gives the limit).
        ahv.errors.NonFiniteInputError
            NaN or infinite input.
        """
        args = (altitude_m, velocity_m_s, alpha, eta_f, eta_a, delta_e, phi)
        diag = np.full(N_DIAG, np.nan)
        rates = (float(q), float(eta_f_dot), float(eta_a_dot))
        *out, status = forces_rates_kernel(*(float(a) for a in args), *rates, self.params, diag)
        if status != OK:
            names = ("altitude_m", "velocity_m_s", "alpha", "eta_f", "eta_a", "delta_e", "phi")
            state = ", ".join(f"{n}={a:.6g}" for n, a in zip(names, args, strict=True))
            messages = {
                CHOKED: f"phi={phi:.6g} exceeds the thermal-choking limit "
                f"phi_max={diag[D.PHI_CHOKE]:.6g} of the combustor at this flight state "
                f"(valid range 0 <= phi < phi_max; {state})",
                DETACHED: f"a panel deflection exceeds the attached-shock limit theta_max at {state} "
                f"(valid: bow-shock turning alpha + tau1l + d_tau_f below theta_max(Mach))",
                BELOW_RANGE: f"input below the model's range at {state} (Mach >= 1 everywhere, altitude >= "
                f"-5000 m, phi >= 0)",
                ABOVE_RANGE: f"input above the model's range at {state} (altitude <= 86000 m)",
            }
            try:
                raise_for_status(status, "forces", {}, messages)
            except ThermalChokingError as exc:  # name what left its range (EnvelopeError.detail)
                exc.variable, exc.value, exc.valid_range = "phi", float(phi), (0.0, float(diag[D.PHI_CHOKE]))
                raise
        detail = (
            {name: float(diag[member]) for name, member in D.__members__.items()} if diagnostics else None
        )
        return Forces(*out, diagnostics=detail)

    def phi_choke(self, altitude_m: float, velocity_m_s: float, alpha: float, eta_f: float = 0.0) -> float:
        """The combustor's thermal-choking limit Phi_choke at a flight state (:func:`choking_limit_kernel`).

        Parameters
        ----------
        altitude_m : float
            Geometric altitude [m].
        velocity_m_s : float
            Airspeed [m/s].
        alpha : float
            Angle of attack [rad].
        eta_f : float
            Fore-beam generalised coordinate [kg^0.5 m^0.5] (it rotates the ramp and so the bow shock).

        Returns
        -------
        float
            Phi_choke [-]: the model chokes (:class:`~ahv.errors.ThermalChokingError`) for Phi above it.

        Raises
        ------
        ahv.errors.EnvelopeError
            Altitude out of range, V <= 0, detached bow shock.
        ahv.errors.NonFiniteInputError
            NaN or infinite input.
        """
        args = tuple(float(a) for a in (altitude_m, velocity_m_s, alpha, eta_f))
        phi_choke, status = choking_limit_kernel(*args, self.params)
        if status != OK:
            names = ("altitude_m", "velocity_m_s", "alpha", "eta_f")
            state = ", ".join(f"{n}={a:.6g}" for n, a in zip(names, args, strict=True))
            messages = {
                DETACHED: f"the bow-shock turning alpha + tau1l + d_tau_f exceeds theta_max(Mach) at {state}",
                BELOW_RANGE: f"input below the model's range at {state} (V > 0, Mach >= 1, altitude >= "
                f"-5000 m)",
                ABOVE_RANGE: f"input above the model's range at {state} (altitude <= 86000 m)",
            }
            raise_for_status(status, "phi_choke", dict(zip(names, args, strict=True)), messages)
        return float(phi_choke)
