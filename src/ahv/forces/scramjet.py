"""1-D scramjet: isentropic diffuser, constant-area Rayleigh combustor burning hydrogen, isentropic nozzle.

Stations (model notes §3): 1 inlet (region 1 behind the bow shock) -> 2 combustor entry -> 3 combustor exit
-> e nozzle exit. Calorically perfect air (gamma, R, c_p constant); the fuel mass is added to the exit
momentum but its enthalpy term f c_p T02 (~24 K) is neglected (model notes §3.2).

Thermal choking: the supersonic Rayleigh branch exists only while T0/T0* at station 3 stays <= 1. Beyond
that the engine would unstart; the kernel returns ``CHOKED`` (never slips to the subsonic branch) and
:func:`choking_phi_kernel` gives the equivalence-ratio limit for callers such as trim and the actuator model.
The limit depends on the combustor-entry state only (:func:`combustor_entry_kernel`: inlet Mach number and
temperature, hence flight condition, alpha and the forebody deflection), not on Phi itself.
"""

from __future__ import annotations

import math

import numpy as np

from ahv._jit import kernel
from ahv.errors import CHOKED, OK
from ahv.gasdynamics import (
    area_ratio_kernel,
    mach_from_area_ratio_kernel,
    mach_from_rayleigh_total_temperature_ratio_kernel,
    rayleigh_total_temperature_ratio_kernel,
)


@kernel
def heat_release_kernel(phi, f_st, heating_value, eta_c, cp):
    """Fuel-air ratio and total-temperature rise of the combustor.

    Parameters
    ----------
    phi : float
        Fuel equivalence ratio Phi [-].
    f_st, heating_value, eta_c, cp : float
        Stoichiometric fuel-air ratio [-], fuel lower heating value H_f [J/kg], combustion efficiency [-],
        specific heat of air [J/(kg K)].

    Returns
    -------
    f, delta_t0 : float
        f = Phi f_st and Delta T0 = eta_c f H_f / (c_p (1 + f)) [K] (model notes §3.2).
    """
    f = phi * f_st
    return f, eta_c * f * heating_value / (cp * (1.0 + f))


@kernel
def choking_phi_kernel(rayleigh_ratio2, t02, f_st, heating_value, eta_c, cp):
    """Equivalence ratio at which the combustor exit reaches Mach 1 (thermal choking).

    From T0/T0*(M2) T03/T02 = 1: Delta T0_max = T02 (1/(T0/T0*(M2)) - 1), and inverting Delta T0(Phi)
    (model notes §3.2) gives Phi_max = Delta T0_max c_p / (f_st (eta_c H_f - Delta T0_max c_p)).

    Parameters
    ----------
    rayleigh_ratio2 : float
        T0/T0* at the combustor entry [-].
    t02 : float
        Combustor-entry total temperature [K].

    Returns
    -------
    float
        Choking equivalence ratio [-] (``inf`` if no heat release can choke the flow).
    """
    dt0_max = t02 * (1.0 / rayleigh_ratio2 - 1.0)
    denom = f_st * (eta_c * heating_value - dt0_max * cp)
    if denom <= 0.0:
        return np.inf
    return dt0_max * cp / denom


@kernel
def isentropic_area_change_kernel(mach_in, p_in, t0, area_ratio, gamma):
    """Supersonic isentropic flow through a duct of exit/entry area ratio ``area_ratio``.

    A/A*(M_out) = (area ratio) A/A*(M_in), supersonic root; p_out from the isentropic relation; T from the
    conserved total temperature ``t0`` (model notes §3.1 diffuser, §3.3 nozzle).

    Returns
    -------
    mach_out, p_out, t_out : float
    status : int
    """
    gm1 = gamma - 1.0
    if area_ratio == 1.0:  # constant area (the paper's A_d = 1): nothing changes
        return mach_in, p_in, t0 / (1.0 + 0.5 * gm1 * mach_in * mach_in), OK
    a_in, st = area_ratio_kernel(mach_in, gamma)
    if st != OK:
        return np.nan, np.nan, np.nan, st
    mach_out, st = mach_from_area_ratio_kernel(area_ratio * a_in, True, gamma)
    if st != OK:
        return np.nan, np.nan, np.nan, st
    k_in = 1.0 + 0.5 * gm1 * mach_in * mach_in
    k_out = 1.0 + 0.5 * gm1 * mach_out * mach_out
    x = k_in / k_out  # T_out / T_in; p_out / p_in = x^(g/(g-1)), x^3 sqrt(x) for g = 1.4 (no pow)
    pr = x * x * x * math.sqrt(x) if gamma == 1.4 else x ** (gamma / gm1)
    return mach_out, p_in * pr, t0 / k_out, OK


@kernel
def combustor_entry_kernel(mach1, p1, t1, diffuser_ratio, gamma):
    """Station 2 (combustor entry) from the inlet state: the diffuser and the Rayleigh reference ratio.

    The combustor entry is all that the thermal-choking limit depends on (:func:`choking_phi_kernel`), so
    :func:`scramjet_kernel` and the force model's choking-limit kernel share this step.

    Parameters
    ----------
    mach1, p1, t1 : float
        Inlet (station 1) Mach number [-], static pressure [Pa] and temperature [K].
    diffuser_ratio : float
        Area ratio A2/A1 (paper A_d) [-].
    gamma : float
        Ratio of specific heats [-].

    Returns
    -------
    t0, mach2, p2, t2, rayleigh_ratio2 : float
        Total temperature (conserved to station 2) [K], station-2 Mach number [-], pressure [Pa],
        temperature [K] and T0/T0*(M2) [-] (model notes §3.1, §3.2).
    status : int
        ``OK`` or the failing relation's status.
    """
    nan = np.nan
    t0 = t1 * (1.0 + 0.5 * (gamma - 1.0) * mach1 * mach1)
    mach2, p2, t2, st = isentropic_area_change_kernel(mach1, p1, t0, diffuser_ratio, gamma)
    if st != OK:
        return t0, nan, nan, nan, nan, st
    r2, st = rayleigh_total_temperature_ratio_kernel(mach2, gamma)
    if st != OK:
        return t0, mach2, p2, t2, nan, st
    return t0, mach2, p2, t2, r2, OK


@kernel
def scramjet_kernel(
    mach1, p1, t1, phi, diffuser_ratio, nozzle_ratio, f_st, heating_value, eta_c, cp, gamma, r_gas
):
    """Flow through the scramjet from the inlet state to the nozzle exit.

    Parameters
    ----------
    mach1, p1, t1 : float
        Inlet (station 1) Mach number [-], static pressure [Pa] and temperature [K].
    phi : float
        Fuel equivalence ratio [-], >= 0.
    diffuser_ratio, nozzle_ratio : float
        Area ratios A2/A1 (paper A_d) and A_e/A3 (paper A_n) [-].
    f_st, heating_value, eta_c, cp, gamma, r_gas : float
        Fuel and gas constants (see :func:`heat_release_kernel`).

    Returns
    -------
    mach2, p2, t2, mach3, p3, t3, t03, mach_e, p_e, t_e, v_e, f : float
        Station states [-, Pa, K], combustor-exit total temperature [K], exit velocity [m/s], fuel-air ratio.
    phi_choke : float
        Thermal-choking equivalence ratio at this inlet state (valid also when ``status == CHOKED``).
    status : int
        ``OK``; ``CHOKED`` beyond thermal choking; otherwise the failing relation's status.

    Notes
    -----
    Diffuser and nozzle: A/A*(M_out) = (area ratio) A/A*(M_in), supersonic root, isentropic (§3.1, §3.3).
    Combustor: constant-area Rayleigh flow, T0/T0*(M3) = T0/T0*(M2) T03/T02, supersonic branch;
    p3 = p2 (1 + gamma M2^2)/(1 + gamma M3^2) (§3.2).
    """
    nan = np.nan
    gm1 = gamma - 1.0
    fail = (nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan)
    t0, mach2, p2, t2, r2, st = combustor_entry_kernel(mach1, p1, t1, diffuser_ratio, gamma)
    if st != OK:
        return (*fail, st)
    # Combustor (Rayleigh).
    f, dt0 = heat_release_kernel(phi, f_st, heating_value, eta_c, cp)
    t03 = t0 + dt0
    phi_choke = choking_phi_kernel(r2, t0, f_st, heating_value, eta_c, cp)
    r3 = r2 * t03 / t0
    if r3 > 1.0:
        return nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, nan, phi_choke, CHOKED
    mach3, st = mach_from_rayleigh_total_temperature_ratio_kernel(r3, True, gamma)
    if st != OK:
        return (*fail, st)
    p3 = p2 * (1.0 + gamma * mach2 * mach2) / (1.0 + gamma * mach3 * mach3)
    t3 = t03 / (1.0 + 0.5 * gm1 * mach3 * mach3)
    mach_e, p_e, t_e, st = isentropic_area_change_kernel(mach3, p3, t03, nozzle_ratio, gamma)
    if st != OK:
        return (*fail, st)
    v_e = mach_e * math.sqrt(gamma * r_gas * t_e)
    return mach2, p2, t2, mach3, p3, t3, t03, mach_e, p_e, t_e, v_e, f, phi_choke, OK
