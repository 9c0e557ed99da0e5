"""Per-panel flow and load relations: the state behind a turn, friction, the aftbody pressure decay.

Axes: nose origin, x aft, z up (model notes §1.1). A straight panel has an aft-going tangent at angle phi
to the body x axis (z up positive). A flow arriving at angle psi is turned by the panel into a compression
of angle ``psi - phi`` on a lower surface and ``phi - psi`` on an upper surface (model notes §2.3).
"""

from __future__ import annotations

import math

import numpy as np

from ahv._jit import kernel
from ahv.errors import ABOVE_RANGE, OK
from ahv.gasdynamics import (
    oblique_shock_static_kernel,
    prandtl_meyer_expansion_from_nu_kernel,
    prandtl_meyer_expansion_kernel,
)


@kernel
def turn_kernel(mach, p, t, theta, gamma):
    """State behind a compression (theta > 0, weak oblique shock) or expansion (theta < 0, Prandtl–Meyer).

    Parameters
    ----------
    mach, p, t : float
        Upstream Mach number [-], static pressure [Pa], static temperature [K].
    theta : float
        Compression angle [rad]; negative for an expansion.
    gamma : float

    Returns
    -------
    mach2, p2, t2 : float
        Downstream state. An expansion beyond the Prandtl–Meyer limit nu_max is a turn into vacuum:
        p2 = t2 = 0, mach2 = inf (the physical limit, not an error).
    status : int
        ``OK`` or the shock kernel's status (``DETACHED`` for theta > theta_max).

    Notes
    -----
    Oblique shock: model notes §2.1; Prandtl–Meyer: §2.2 (Anderson, Modern Compressible Flow, ch. 4).
    """
    if theta > 0.0:
        _, pr, _, tr, m2, st = oblique_shock_static_kernel(mach, theta, gamma)
        return m2, p * pr, t * tr, st
    if theta == 0.0:
        return mach, p, t, OK
    m2, pr, tr, st = prandtl_meyer_expansion_kernel(mach, -theta, gamma)
    if st == ABOVE_RANGE:
        return np.inf, 0.0, 0.0, OK
    return m2, p * pr, t * tr, st


@kernel
def turn_from_nu_kernel(mach, nu, p, t, theta, gamma):
    """:func:`turn_kernel` with the upstream Prandtl–Meyer angle nu = nu(mach) [rad] given.

    The turns of one upstream state share nu (see
    :func:`~ahv.gasdynamics.prandtl_meyer_expansion_from_nu_kernel`); bit-identical to :func:`turn_kernel`
    when nu comes from :func:`~ahv.gasdynamics.prandtl_meyer_kernel`.
    """
    if theta > 0.0:
        _, pr, _, tr, m2, st = oblique_shock_static_kernel(mach, theta, gamma)
        return m2, p * pr, t * tr, st
    if theta == 0.0:
        return mach, p, t, OK
    m2, pr, tr, st = prandtl_meyer_expansion_from_nu_kernel(mach, nu, -theta, gamma)
    if st == ABOVE_RANGE:
        return np.inf, 0.0, 0.0, OK
    return m2, p * pr, t * tr, st


@kernel
def aftbody_pressure_integrals(p_exit, p_inf, length, model):
    """Gauge pressure integrals along the aftbody (external nozzle), s from the exit to the trailing edge.

    Parameters
    ----------
    p_exit, p_inf : float
        Nozzle-exit and free-stream pressure [Pa].
    length : float
        Aftbody panel length l_a [m].
    model : int
        0: Chavez & Schmidt (1994) p(s) = p_e / (1 + (s/l_a)(r - 1)), r = p_e/p_inf;
        1: linear decay p(s) = p_e + (p_inf - p_e) s / l_a (model notes §2.5).

    Returns
    -------
    force, first_moment : float
        Int (p - p_inf) ds [N/m per m of span] and Int (p - p_inf) s ds [N].
    """
    if model == 1:
        return 0.5 * (p_exit - p_inf) * length, (p_exit - p_inf) * length * length / 6.0
    r = p_exit / p_inf
    if abs(r - 1.0) < 1e-6:  # series limit of the closed form as r -> 1
        e = r - 1.0
        return p_inf * length * 0.5 * e, p_inf * length * length * e / 6.0
    lnr = math.log(r)
    f = p_inf * length * r * lnr / (r - 1.0)
    m = p_inf * length * length * r * ((r - 1.0) - lnr) / ((r - 1.0) * (r - 1.0))
    return f - p_inf * length, m - 0.5 * p_inf * length * length


@kernel
def aftbody_gauge_pressure(p_exit, p_inf, s_over_l, model):
    """Gauge pressure p(s) - p_inf on the aftbody at s/l_a (models of :func:`aftbody_pressure_integrals`)."""
    if model == 1:
        return (p_exit - p_inf) * (1.0 - s_over_l)
    r = p_exit / p_inf
    return p_exit / (1.0 + s_over_l * (r - 1.0)) - p_inf


@kernel
def eckert_shear_kernel(mach, p, t, s0, s1, t_wall, gamma, r_gas):
    """Turbulent skin-friction force on a panel spanning running lengths s0..s1 from its leading edge.

    Eckert reference temperature T*/T_e = 1 + 0.032 M_e^2 + 0.58 (T_w/T_e - 1), rho* = p_e/(R T*),
    Sutherland mu*, local c_f* = 0.0592 Re*_x^-0.2, integrated in closed form:
    F = 0.5 rho* u_e^2 * 0.074 (rho* u_e/mu*)^-0.2 (s1^0.8 - s0^0.8) (model notes §2.6).

    Returns
    -------
    float
        Shear force per unit span [N/m], along the panel tangent in the flow direction; 0 for vacuum.
    """
    return eckert_shear_scale_kernel(mach, p, t, t_wall, gamma, r_gas) * eckert_length_factor(s0, s1)


@kernel
def eckert_length_factor(s0, s1):
    """s1^0.8 - s0^0.8 [m^0.8]: the length dependence of :func:`eckert_shear_kernel` (a geometry constant)."""
    return s1**0.8 - s0**0.8


@kernel
def eckert_shear_scale_kernel(mach, p, t, t_wall, gamma, r_gas):
    """Friction force of :func:`eckert_shear_kernel` per unit length factor (s1^0.8 - s0^0.8).

    F / (s1^0.8 - s0^0.8) = 0.5 rho* u_e^2 * 0.074 (rho* u_e/mu*)^-0.2 [N/m per m^0.8] depends on the edge
    state only, so the force kernel takes the length factors from the parameter vector and evaluates this
    once for panels that share a state (model notes §2.6). 0 for vacuum.
    """
    if p <= 0.0 or t <= 0.0 or not math.isfinite(mach):
        return 0.0
    t_star = t * (1.0 + 0.032 * mach * mach + 0.58 * (t_wall / t - 1.0))
    rho_star = p / (r_gas * t_star)
    mu_star = 1.458e-6 * t_star * math.sqrt(t_star) / (t_star + 110.4)  # Sutherland; T^1.5 without a pow
    u = mach * math.sqrt(gamma * r_gas * t)
    unit_re = rho_star * u / mu_star
    return 0.5 * rho_star * u * u * 0.074 * unit_re**-0.2
