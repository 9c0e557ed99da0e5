"""Compressible-flow relations for a calorically perfect gas (gamma = 1.4 by default), angles in radians.

Oblique shock (weak solution), maximum deflection, normal shock, Prandtl-Meyer function, its inverse and
the Prandtl-Meyer expansion, isentropic ratios, area ratio and its inverse, Rayleigh flow and the inverse of
its total-temperature ratio (model notes §2.1, §2.2, §3.1-3.3; Anderson, *Modern Compressible Flow*, 3rd ed.,
chapters 3-5; NACA Report 1135).

Each relation has a numba scalar kernel ``<name>_kernel(x..., [flags,] gamma) -> (results..., status)``
that never raises (NaN results with a non-zero status from :mod:`ahv.errors`) and a public vectorised
function (scalars or arrays in; floats for scalar input, arrays otherwise) that raises the named exception.
The kernels are closed forms, or Newton/Halley iterations from near-exact seeds, without allocation.

Status codes and exceptions:

* ``NONFINITE`` -> :class:`~ahv.errors.NonFiniteInputError` (NaN or infinite input);
* ``BELOW_RANGE`` / ``ABOVE_RANGE`` / ``NO_SOLUTION`` -> :class:`~ahv.errors.EnvelopeError`;
* ``DETACHED`` -> :class:`~ahv.errors.DetachedShockError` (theta > theta_max);
* ``CHOKED`` -> :class:`~ahv.errors.ThermalChokingError` (Rayleigh T0/T0* > 1);
* ``NOT_CONVERGED`` -> :class:`~ahv.errors.ConvergenceError` (never expected inside the documented range).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

from ahv import _vectorize
from ahv._jit import kernel
from ahv.constants import GAMMA
from ahv.errors import (
    ABOVE_RANGE,
    BELOW_RANGE,
    CHOKED,
    DETACHED,
    NO_SOLUTION,
    NONFINITE,
    NOT_CONVERGED,
    OK,
    EnvelopeError,
    NonFiniteInputError,
)

__all__ = [
    "Isentropic",
    "NormalShock",
    "ObliqueShock",
    "PrandtlMeyerExpansion",
    "Rayleigh",
    "area_ratio",
    "area_ratio_kernel",
    "isentropic",
    "isentropic_kernel",
    "mach_from_area_ratio",
    "mach_from_area_ratio_kernel",
    "mach_from_prandtl_meyer",
    "mach_from_prandtl_meyer_kernel",
    "mach_from_rayleigh_total_temperature_ratio",
    "mach_from_rayleigh_total_temperature_ratio_kernel",
    "max_deflection",
    "max_deflection_kernel",
    "max_prandtl_meyer",
    "normal_shock",
    "normal_shock_kernel",
    "oblique_shock",
    "oblique_shock_kernel",
    "oblique_shock_static_kernel",
    "prandtl_meyer",
    "prandtl_meyer_expansion",
    "prandtl_meyer_expansion_from_nu_kernel",
    "prandtl_meyer_expansion_kernel",
    "prandtl_meyer_kernel",
    "rayleigh",
    "rayleigh_kernel",
    "rayleigh_total_temperature_ratio",
    "rayleigh_total_temperature_ratio_kernel",
]

_NAN = math.nan
_SQRT3 = math.sqrt(3.0)
# Below this deflection tan(theta)^2 underflows; beta - asin(1/M) = O(theta) is then far below rounding.
_THETA_TINY = 1e-200
# Relative rounding allowance on the detachment discriminant (see oblique_shock_kernel): a deflection within
# ~1e-13 (relative) of theta_max is indistinguishable from theta_max in double precision.
_DISC_RTOL = 1e-13
# Prandtl-Meyer: below z^2 = M^2 - 1 = 0.09 use the series; the closed form cancels as z^3 / z.
_PM_SERIES_Z2 = 0.09
_PM_SERIES_TERMS = 17  # 0.09^17 < 2e-18
_MAX_ITER = 60


# --- result types -------------------------------------------------------------------------------------------
class ObliqueShock(NamedTuple):
    """Weak oblique shock; fields are floats for scalar input, arrays otherwise.

    Attributes
    ----------
    beta : shock angle from the upstream flow direction [rad]
    pressure_ratio : p2/p1
    density_ratio : rho2/rho1
    temperature_ratio : T2/T1
    mach2 : downstream Mach number M2
    total_pressure_ratio : p02/p01
    """

    beta: float | np.ndarray
    pressure_ratio: float | np.ndarray
    density_ratio: float | np.ndarray
    temperature_ratio: float | np.ndarray
    mach2: float | np.ndarray
    total_pressure_ratio: float | np.ndarray


class NormalShock(NamedTuple):
    """Normal shock; fields are floats for scalar input, arrays otherwise.

    Attributes
    ----------
    mach2 : downstream Mach number M2
    pressure_ratio : p2/p1
    density_ratio : rho2/rho1
    temperature_ratio : T2/T1
    total_pressure_ratio : p02/p01
    """

    mach2: float | np.ndarray
    pressure_ratio: float | np.ndarray
    density_ratio: float | np.ndarray
    temperature_ratio: float | np.ndarray
    total_pressure_ratio: float | np.ndarray


class PrandtlMeyerExpansion(NamedTuple):
    """Isentropic Prandtl-Meyer expansion; fields are floats for scalar input, arrays otherwise.

    Attributes
    ----------
    mach2 : Mach number after the turn
    pressure_ratio : p2/p1
    temperature_ratio : T2/T1
    """

    mach2: float | np.ndarray
    pressure_ratio: float | np.ndarray
    temperature_ratio: float | np.ndarray


class Isentropic(NamedTuple):
    """Static-to-total ratios of isentropic flow; fields are floats for scalar input, arrays otherwise.

    Attributes
    ----------
    temperature_ratio : T/T0
    pressure_ratio : p/p0
    density_ratio : rho/rho0
    """

    temperature_ratio: float | np.ndarray
    pressure_ratio: float | np.ndarray
    density_ratio: float | np.ndarray


class Rayleigh(NamedTuple):
    """Rayleigh-flow ratios to the sonic (M = 1) state; floats for scalar input, arrays otherwise.

    Attributes
    ----------
    total_temperature_ratio : T0/T0*
    temperature_ratio : T/T*
    pressure_ratio : p/p*
    density_ratio : rho/rho*
    total_pressure_ratio : p0/p0*
    """

    total_temperature_ratio: float | np.ndarray
    temperature_ratio: float | np.ndarray
    pressure_ratio: float | np.ndarray
    density_ratio: float | np.ndarray
    total_pressure_ratio: float | np.ndarray


# --- shared compiled helpers --------------------------------------------------------------------------------
@kernel
def _gamma_status(gamma):
    """Status of the ratio of specific heats: it must be finite and > 1 (calorically perfect gas)."""
    if not math.isfinite(gamma):
        return NONFINITE
    if gamma <= 1.0:
        return BELOW_RANGE
    return OK


@kernel
def _normal_jump_static(mn2, mn2m1, gamma):
    """:func:`_normal_jump` without p02/p01: ``(Mn2^2 downstream, p2/p1, rho2/rho1, T2/T1)``."""
    gm1 = gamma - 1.0
    pr = 1.0 + 2.0 * gamma / (gamma + 1.0) * mn2m1
    rr = (gamma + 1.0) * mn2 / (gm1 * mn2 + 2.0)
    mn2_down = (1.0 + 0.5 * gm1 * mn2) / (gamma * mn2 - 0.5 * gm1)
    return mn2_down, pr, rr, pr / rr


@kernel
def _normal_jump(mn2, mn2m1, gamma):
    """Rankine-Hugoniot jump for upstream normal Mach^2 ``mn2`` (``mn2m1`` = mn2 - 1 computed accurately).

    Returns ``(Mn2^2 downstream, p2/p1, rho2/rho1, T2/T1, p02/p01)`` (Anderson eqs. 3.57, 3.59-3.61; NACA 1135
    eqs. 93-97; model notes §2.1).
    """
    mn2_down, pr, rr, tr = _normal_jump_static(mn2, mn2m1, gamma)
    return mn2_down, pr, rr, tr, _total_pressure_ratio(pr, rr, gamma)


@kernel
def _total_pressure_ratio(pr, rr, gamma):
    """p02/p01 across a shock from p2/p1 and rho2/rho1 (Anderson eq. 3.63)."""
    # p02/p01 = (rho2/rho1)^(g/(g-1)) (p1/p2)^(1/(g-1)) = rr (rr/pr)^(1/(g-1)): one pow instead of two.
    return rr * (rr / pr) ** (1.0 / (gamma - 1.0))


@kernel
def _nu_of_z(z, k):
    """Prandtl-Meyer function of z = sqrt(M^2 - 1), with k = sqrt((g-1)/(g+1)) (Anderson eq. 4.44).

    nu = atan(k z)/k - atan(z). Near z = 0 the two terms cancel to (1 - k^2) z^3 / 3, so below z^2 = 0.09 the
    alternating Taylor series sum_n (-1)^(n+1) (1 - k^(2n)) z^(2n+1) / (2n+1) is summed instead.
    """
    z2 = z * z
    if z2 < _PM_SERIES_Z2:
        k2 = k * k
        k2n = k2
        zp = z * z2
        s = 0.0
        sign = 1.0
        for n in range(1, _PM_SERIES_TERMS + 1):
            s += sign * (1.0 - k2n) * zp / (2 * n + 1)
            sign = -sign
            k2n *= k2
            zp *= z2
        return s
    return math.atan(k * z) / k - math.atan(z)


@kernel
def _z_of_nu(nu, gamma, k, nu_max):
    """Invert the Prandtl-Meyer function for z = sqrt(M^2 - 1), 0 < nu < nu_max. Returns ``(z, status)``.

    Halley iteration on nu(z) - nu, using dnu/dz = (1 - k^2) z^2 / ((1 + k^2 z^2)(1 + z^2)) and its
    logarithmic derivative (both algebraic, so an iteration costs two atan calls). In z the problem stays
    well scaled at both ends (nu ~ z^3 as M -> 1, nu_max - nu ~ 1/z as M -> inf), where dnu/dM -> 0 would
    stall Newton in M. Seed: Hall's (1975) rational fit for gamma = 1.4 (|dz/z| <= 5.5e-4 for all M, exact
    asymptotes at both ends, so two Halley steps reach rounding); for other gamma the two asymptotes. A
    bracket guards against an overshoot.
    """
    k2 = k * k
    if gamma == 1.4:
        y = (nu / nu_max) ** (2.0 / 3.0)
        den = 1.0 - 0.6722 * y - 0.3278 * y * y
        # M - 1 from Hall's fit with the constant 1 cancelled analytically (no cancellation as M -> 1).
        mm1 = y * (2.0326 + 0.424 * y - 0.5127 * y * y) / den
        z = math.sqrt(mm1 * (mm1 + 2.0)) if den > 0.0 else math.inf
    else:
        z = math.inf
    if not (z > 0.0 and z < math.inf):
        c1 = 1.0 / k2 - 1.0  # nu_max - nu ~ c1/z - c3/z^3 as z -> inf
        w = nu_max - nu
        if nu < 0.5 * nu_max:
            z = (3.0 * nu / (1.0 - k2)) ** (1.0 / 3.0)  # nu ~ (1 - k^2) z^3 / 3 as z -> 0
        else:
            z = c1 / w - (1.0 / (k2 * k2) - 1.0) / 3.0 * w / (c1 * c1)
            if z <= 0.0:
                z = c1 / w
    lo = 0.0
    hi = math.inf
    c = 1.0 - k2
    for _ in range(_MAX_ITER):
        f = _nu_of_z(z, k) - nu
        if f == 0.0:
            return z, OK
        if f > 0.0:
            hi = z
        else:
            lo = z
        z2 = z * z
        # Halley step h / (1 - h dlog / 2) with the Newton step h = f / nu'(z), nu'(z) = c z^2 / w,
        # w = (1 + k^2 z^2)(1 + z^2), and dlog = nu''/nu' = 2 (1 - k^2 z^4) / (z w): in one division,
        # step = f z w / (c z^3 - f (1 - k^2 z^4)).
        w = (1.0 + k2 * z2) * (1.0 + z2)
        step = f * z * w / (c * z2 * z - f * (1.0 - k2 * z2 * z2))
        z_new = z - step
        if abs(step) <= 1e-7 * z:
            # Cubic convergence: the error after a step of relative size 1e-7 is ~1e-21. (Tested before the
            # bracket, which a sub-ulp final step may touch.)
            return z_new, OK
        if not (z_new > lo and z_new < hi):
            # Out of the bracket (a poor seed): bisect, or grow the bracket while it is still open.
            z_new = 0.5 * (lo + hi) if hi < math.inf else 2.0 * z
        z = z_new
    return z, NOT_CONVERGED


@kernel
def _nu_max(gamma):
    """Maximum Prandtl-Meyer angle nu_max = (pi/2)(sqrt((g+1)/(g-1)) - 1) [rad] (M -> infinity)."""
    return 0.5 * math.pi * (math.sqrt((gamma + 1.0) / (gamma - 1.0)) - 1.0)


@kernel
def _isentropic_power(x, gamma):
    """x^(g/(g-1)) (isentropic p ratio from a T ratio) as x * x^(1/(g-1)); x^3 sqrt(x) for g = 1.4, no pow."""
    if gamma == 1.4:
        return x * x * x * math.sqrt(x)
    return x * x ** (1.0 / (gamma - 1.0))


@kernel
def _supersonic_mach_from_area_ratio_14(ratio):
    """Supersonic M with A/A* = ``ratio`` >= e^0.5 for gamma = 1.4 (M >= 1.97). Returns ``(mach, status)``.

    For gamma = 7/5, A/A* = (5 + M^2)^3 / (216 M) exactly, so M is the larger root of the polynomial
    P(M) = (5 + M^2)^3 - 216 r M, P' = 6 M (5 + M^2)^2 - 216 r, P'' = 30 (5 + M^2)(1 + M^2) > 0. Halley
    from M0 = (216 r)^(1/5) (>= the root, since (5 + M^2)^3 > M^6), inside the bracket (1, M0): two to five
    iterations of arithmetic only, instead of Newton steps that each cost a log and a log1p. The root is
    simple and well conditioned here: a relative rounding eps in P moves M by eps (5 + M^2) / (5 (M^2 - 1))
    relative, <= 0.6 eps.
    """
    c = 216.0 * ratio
    m = c**0.2
    lo = 1.0
    hi = m
    for _ in range(_MAX_ITER):
        m2 = m * m
        a = 5.0 + m2
        f = a * a * a - c * m
        if f == 0.0:
            return m, OK
        if f > 0.0:
            hi = m
        else:
            lo = m
        d1 = 6.0 * m * a * a - c
        d2 = 30.0 * a * (1.0 + m2)
        step = 2.0 * f * d1 / (2.0 * d1 * d1 - f * d2)
        m_new = m - step
        if abs(step) <= 1e-7 * m:
            return m_new, OK  # cubic convergence: the error after a step of relative size 1e-7 is ~1e-21
        if not (m_new > lo and m_new < hi):
            m_new = 0.5 * (lo + hi)
        m = m_new
    return m, NOT_CONVERGED


# --- kernels ------------------------------------------------------------------------------------------------
@kernel
def oblique_shock_kernel(mach, theta, gamma):
    """Weak oblique shock for upstream Mach ``mach`` and flow deflection ``theta`` (compiled; never raises).

    Parameters
    ----------
    mach : float
        Upstream Mach number M1 >= 1.
    theta : float
        Flow deflection (wedge) angle [rad], 0 <= theta <= theta_max(M1). Negative deflections are
        expansions: use :func:`prandtl_meyer_expansion_kernel` (status ``BELOW_RANGE`` here).
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    beta, pressure_ratio, density_ratio, temperature_ratio, mach2, total_pressure_ratio : float
        Shock angle [rad], p2/p1, rho2/rho1, T2/T1, M2, p02/p01; NaN unless ``status == OK``.
    status : int
        ``OK``, ``NONFINITE``, ``BELOW_RANGE`` (mach < 1 or theta < 0), ``DETACHED`` (theta > theta_max) or
        ``ABOVE_RANGE`` (mach so large that the discriminant overflows, M >~ 1e38).

    Notes
    -----
    Trigonometric closed form of the weak root of the theta-beta-M cubic (model notes §2.1, delta = 1;
    Anderson §4.3), rearranged so that it has no cancellation at either end:

    * with phi = arccos(chi), the numerator M^2 - 1 + 2 lambda cos((4 pi + phi)/3) is rewritten as
      3 P Q tan^2(theta) / (M^2 - 1 + lambda) + 2 lambda sin(phi/6) (sin(phi/6) + sqrt(3) cos(phi/6)),
      a sum of positive terms (the direct form loses all digits as theta -> 0, where it is 0/0);
    * phi = atan2(sqrt(lambda^6 - N^2), N) with N = lambda^3 chi and the exact factorisation
      lambda^6 - N^2 = 27 P^2 tan^2(theta) D, D = A^3 + (A^2 Q^2 - 3 R^2) tan^2(theta) - P Q^3 tan^4(theta),
      A = M^2 - 1, P = 1 + (g-1)M^2/2, Q = 1 + (g+1)M^2/2, R = P + (g+1)M^4/4 (arccos(chi) loses half the
      digits as chi -> 1).

    D is the discriminant of the cubic: the weak and strong roots merge where D = 0 (chi = -1; lambda^2 is
    still positive there), so D < 0 is the detachment test. D is rounded to 0 when it is negative by less than
    1e-13 of the size of its terms, so that theta = theta_max from :func:`max_deflection_kernel` is attached.
    theta = 0 (and theta < 1e-200) is a Mach wave: beta = asin(1/M), unit ratios, M2 = M, continuous with
    theta -> 0+. Jump relations from :func:`_normal_jump` with M_n1 = M sin(beta);
    M2 = M_n2 / sin(beta - theta).
    """
    tb, pr, rr, tr, mach2, st = oblique_shock_static_kernel(mach, theta, gamma)
    if st != OK:
        return _NAN, _NAN, _NAN, _NAN, _NAN, _NAN, st
    beta = math.asin(1.0 / mach) if theta < _THETA_TINY else math.atan(tb)  # a Mach wave: exactly asin(1/M)
    return beta, pr, rr, tr, mach2, _total_pressure_ratio(pr, rr, gamma), OK


@kernel
def oblique_shock_static_kernel(mach, theta, gamma):
    """Weak oblique shock without the total-pressure ratio: what a panel turn needs (compiled; never raises).

    Parameters
    ----------
    mach, theta, gamma : float
        As :func:`oblique_shock_kernel`.

    Returns
    -------
    tan_beta, pressure_ratio, density_ratio, temperature_ratio, mach2 : float
        tan of the shock angle, p2/p1, rho2/rho1, T2/T1, M2; NaN unless ``status == OK``.
    status : int
        As :func:`oblique_shock_kernel`, which is this kernel plus beta = atan(tan_beta) and p02/p01 (the
        same ratios to the bit). Skipping the two saves an atan and a pow per panel turn.
    """
    nan = _NAN
    if not (math.isfinite(mach) and math.isfinite(theta)):
        return nan, nan, nan, nan, nan, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return nan, nan, nan, nan, nan, gs
    if mach < 1.0 or theta < 0.0:
        return nan, nan, nan, nan, nan, BELOW_RANGE
    if theta < _THETA_TINY:  # Mach wave: tan(asin(1/M)) = 1/sqrt(M^2 - 1)
        z = math.sqrt((mach - 1.0) * (mach + 1.0))
        return 1.0 / z if z > 0.0 else math.inf, 1.0, 1.0, 1.0, mach, OK
    if theta >= 0.5 * math.pi:
        return nan, nan, nan, nan, nan, DETACHED
    m2 = mach * mach
    a = (mach - 1.0) * (mach + 1.0)  # M^2 - 1, exact-ish as M -> 1
    p = 1.0 + 0.5 * (gamma - 1.0) * m2
    q = 1.0 + 0.5 * (gamma + 1.0) * m2
    r = p + 0.25 * (gamma + 1.0) * m2 * m2
    t = math.tan(theta)
    t2 = t * t
    a3 = a * a * a
    d1 = (a * a * q * q - 3.0 * r * r) * t2
    d2 = p * q * q * q * t2 * t2
    disc = a3 + d1 - d2
    if not math.isfinite(disc):
        return nan, nan, nan, nan, nan, ABOVE_RANGE
    if disc < 0.0:
        if disc < -_DISC_RTOL * (a3 + abs(d1) + d2):
            return nan, nan, nan, nan, nan, DETACHED
        disc = 0.0  # theta = theta_max to rounding: the weak and strong roots coincide
    lam = math.sqrt(max(a * a - 3.0 * p * q * t2, 0.0))
    n = a3 - 9.0 * p * r * t2  # lambda^3 chi
    phi = math.atan2(3.0 * _SQRT3 * p * t * math.sqrt(disc), n)
    s = math.sin(phi / 6.0)
    c = math.cos(phi / 6.0)
    tb = q * t / (a + lam) + 2.0 * lam * s * (s + _SQRT3 * c) / (3.0 * p * t)  # tan(beta)
    tb2 = tb * tb
    mn2 = m2 * tb2 / (1.0 + tb2)  # (M sin beta)^2
    mn2_down, pr, rr, tr = _normal_jump_static(mn2, (a * tb2 - 1.0) / (1.0 + tb2), gamma)
    # sin(beta - theta) = (tan b - tan t) cos b cos t; beta - theta > beta/6 (g = 1.4), so tb - t is benign.
    mach2 = math.sqrt(mn2_down * (1.0 + tb2) * (1.0 + t2)) / (tb - t)
    return tb, pr, rr, tr, mach2, OK


@kernel
def max_deflection_kernel(mach, gamma):
    """Maximum flow deflection theta_max(M) of an attached oblique shock (compiled; never raises).

    Parameters
    ----------
    mach : float
        Upstream Mach number M >= 1.
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    theta_max : float
        [rad]; 0 at M = 1, tending to asin(1/gamma) as M -> infinity. NaN unless ``status == OK``.
    status : int
        ``OK``, ``NONFINITE`` or ``BELOW_RANGE`` (mach < 1).

    Notes
    -----
    Closed form of d(theta)/d(beta) = 0 (Anderson §4.3; NACA 1135 eq. 168):
    sin^2(beta*) = [(g+1)M^2 - 4 + S] / (4 g M^2), S = sqrt((g+1)((g+1)M^4 + 8(g-1)M^2 + 16)),
    then theta from the theta-beta-M relation. 1 - sin^2(beta*) and M^2 sin^2(beta*) - 1 both vanish as
    M -> 1 and are evaluated in rationalised forms:
    1 - sin^2 = 2(M^2 - 1)((g-1)M^2 + 2) / (M^2 ((3g-1)M^2 + 4 + S)) and, for M^2 <= 4,
    M^2 sin^2 - 1 = 4(g+1)(M^2 - 1) / (S + (g+1)(4 - M^2)).
    """
    if not math.isfinite(mach):
        return _NAN, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return _NAN, gs
    if mach < 1.0:
        return _NAN, BELOW_RANGE
    m2 = mach * mach
    a = (mach - 1.0) * (mach + 1.0)
    gp1 = gamma + 1.0
    gm1 = gamma - 1.0
    s = math.sqrt(gp1 * (gp1 * m2 * m2 + 8.0 * gm1 * m2 + 16.0))
    x = (gp1 * m2 - 4.0 + s) / (4.0 * gamma * m2)  # sin^2(beta*)
    omx = 2.0 * a * (gm1 * m2 + 2.0) / (m2 * ((3.0 * gamma - 1.0) * m2 + 4.0 + s))  # cos^2(beta*)
    if m2 <= 4.0:
        mx1 = 4.0 * gp1 * a / (s + gp1 * (4.0 - m2))
    else:
        mx1 = (gp1 * m2 - 4.0 - 4.0 * gamma + s) / (4.0 * gamma)
    # tan(theta) = 2 cot(beta) (M^2 sin^2 - 1) / (M^2 (g + cos 2 beta) + 2), g + cos 2beta = g - 1 + 2 cos^2
    tt = 2.0 * math.sqrt(omx / x) * mx1 / (m2 * (gm1 + 2.0 * omx) + 2.0)
    if not math.isfinite(tt):
        return _NAN, ABOVE_RANGE
    return math.atan(tt), OK


@kernel
def normal_shock_kernel(mach, gamma):
    """Normal shock for upstream Mach ``mach`` (compiled; never raises).

    Parameters
    ----------
    mach : float
        Upstream Mach number M1 >= 1.
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    mach2, pressure_ratio, density_ratio, temperature_ratio, total_pressure_ratio : float
        M2, p2/p1, rho2/rho1, T2/T1, p02/p01; NaN unless ``status == OK``.
    status : int
        ``OK``, ``NONFINITE``, ``BELOW_RANGE`` (mach < 1) or ``ABOVE_RANGE`` (M^2 overflows).

    Notes
    -----
    Anderson eqs. 3.51, 3.57, 3.59-3.61; NACA 1135 eqs. 93-97.
    """
    nan = _NAN
    if not math.isfinite(mach):
        return nan, nan, nan, nan, nan, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return nan, nan, nan, nan, nan, gs
    if mach < 1.0:
        return nan, nan, nan, nan, nan, BELOW_RANGE
    m2 = mach * mach
    if not math.isfinite(m2):
        return nan, nan, nan, nan, nan, ABOVE_RANGE
    mn2_down, pr, rr, tr, p0r = _normal_jump(m2, (mach - 1.0) * (mach + 1.0), gamma)
    return math.sqrt(mn2_down), pr, rr, tr, p0r, OK


@kernel
def prandtl_meyer_kernel(mach, gamma):
    """Prandtl-Meyer function nu(M) (compiled; never raises).

    Parameters
    ----------
    mach : float
        Mach number M >= 1.
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    nu : float
        [rad], 0 at M = 1, nu_max = (pi/2)(sqrt((g+1)/(g-1)) - 1) as M -> infinity; NaN unless ``OK``.
    status : int
        ``OK``, ``NONFINITE`` or ``BELOW_RANGE`` (mach < 1).

    Notes
    -----
    nu = sqrt((g+1)/(g-1)) atan(sqrt((g-1)(M^2-1)/(g+1))) - atan(sqrt(M^2-1)) (Anderson eq. 4.44; NACA 1135
    eq. 171; model notes §2.2); a Taylor series in sqrt(M^2 - 1) for M < 1.044, where the closed form cancels.
    """
    if not math.isfinite(mach):
        return _NAN, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return _NAN, gs
    if mach < 1.0:
        return _NAN, BELOW_RANGE
    k = math.sqrt((gamma - 1.0) / (gamma + 1.0))
    return _nu_of_z(math.sqrt((mach - 1.0) * (mach + 1.0)), k), OK


@kernel
def mach_from_prandtl_meyer_kernel(nu, gamma):
    """Mach number with Prandtl-Meyer angle ``nu`` (compiled; never raises).

    Parameters
    ----------
    nu : float
        Prandtl-Meyer angle [rad], 0 <= nu < nu_max = (pi/2)(sqrt((g+1)/(g-1)) - 1) (2.2769 for g = 1.4).
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    mach : float
        M >= 1 (relative accuracy ~1e-15); NaN unless ``status == OK``.
    status : int
        ``OK``, ``NONFINITE``, ``BELOW_RANGE`` (nu < 0), ``ABOVE_RANGE`` (nu >= nu_max) or
        ``NOT_CONVERGED``.

    Notes
    -----
    Halley iteration on nu(z), z = sqrt(M^2 - 1), seeded with Hall's (1975) fit for g = 1.4
    (model notes §2.2); see :func:`_z_of_nu`. Typically two iterations.
    """
    if not math.isfinite(nu):
        return _NAN, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return _NAN, gs
    if nu < 0.0:
        return _NAN, BELOW_RANGE
    nu_max = _nu_max(gamma)
    if nu >= nu_max:
        return _NAN, ABOVE_RANGE
    if nu == 0.0:
        return 1.0, OK
    k = math.sqrt((gamma - 1.0) / (gamma + 1.0))
    z, status = _z_of_nu(nu, gamma, k, nu_max)
    if status != OK:
        return _NAN, status
    return math.sqrt(1.0 + z * z), OK


@kernel
def prandtl_meyer_expansion_kernel(mach1, dtheta, gamma):
    """Isentropic expansion of a supersonic stream by the turning angle ``dtheta`` (compiled; never raises).

    Parameters
    ----------
    mach1 : float
        Upstream Mach number M1 >= 1.
    dtheta : float
        Expansion (turning) angle [rad], 0 <= dtheta < nu_max - nu(M1). Compression turns (dtheta < 0) are
        oblique shocks: use :func:`oblique_shock_kernel` (status ``BELOW_RANGE`` here).
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    mach2, pressure_ratio, temperature_ratio : float
        M2, p2/p1, T2/T1; NaN unless ``status == OK``.
    status : int
        ``OK``, ``NONFINITE``, ``BELOW_RANGE`` (mach1 < 1 or dtheta < 0), ``ABOVE_RANGE`` (nu(M1) + dtheta
        >= nu_max: expansion to vacuum) or ``NOT_CONVERGED``.

    Notes
    -----
    nu(M2) = nu(M1) + dtheta; T2/T1 = P1/P2 and p2/p1 = (P1/P2)^(g/(g-1)), P = 1 + (g-1)M^2/2 (Anderson
    §4.14; model notes §2.2). dtheta = 0 returns M2 = M1 exactly.
    """
    nu1 = _NAN  # invalid inputs are reported by the checks of the nu1 variant
    if _gamma_status(gamma) == OK and mach1 >= 1.0 and math.isfinite(mach1):
        nu1 = _nu_of_z(math.sqrt((mach1 - 1.0) * (mach1 + 1.0)), math.sqrt((gamma - 1.0) / (gamma + 1.0)))
    return prandtl_meyer_expansion_from_nu_kernel(mach1, nu1, dtheta, gamma)


@kernel
def prandtl_meyer_expansion_from_nu_kernel(mach1, nu1, dtheta, gamma):
    """:func:`prandtl_meyer_expansion_kernel` with the upstream angle nu1 = nu(mach1) [rad] given.

    Several turns of one upstream state (the panels of a force model) share nu1 instead of recomputing it;
    with nu1 from :func:`prandtl_meyer_kernel` the results are bit-identical to
    :func:`prandtl_meyer_expansion_kernel`. nu1 is trusted (not checked against mach1).
    """
    nan = _NAN
    if not (math.isfinite(mach1) and math.isfinite(dtheta)):
        return nan, nan, nan, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return nan, nan, nan, gs
    if mach1 < 1.0 or dtheta < 0.0:
        return nan, nan, nan, BELOW_RANGE
    if dtheta == 0.0:
        return mach1, 1.0, 1.0, OK
    return _expand_from_nu(mach1, nu1, dtheta, gamma, math.sqrt((gamma - 1.0) / (gamma + 1.0)))


@kernel
def _expand_from_nu(mach1, nu1, dtheta, gamma, k):
    """Core of the Prandtl-Meyer expansion from a valid state: nu2 = nu1 + dtheta, then M2, p2/p1, T2/T1."""
    nan = _NAN
    nu_max = _nu_max(gamma)
    nu2 = nu1 + dtheta
    if nu2 >= nu_max:
        return nan, nan, nan, ABOVE_RANGE
    z, status = _z_of_nu(nu2, gamma, k, nu_max)
    if status != OK:
        return nan, nan, nan, status
    gm1 = gamma - 1.0
    tr = (1.0 + 0.5 * gm1 * mach1 * mach1) / (1.0 + 0.5 * gm1 * (1.0 + z * z))
    return math.sqrt(1.0 + z * z), _isentropic_power(tr, gamma), tr, OK


@kernel
def isentropic_kernel(mach, gamma):
    """Static-to-total ratios T/T0, p/p0, rho/rho0 of isentropic flow (compiled; never raises).

    Parameters
    ----------
    mach : float
        Mach number M >= 0.
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    temperature_ratio, pressure_ratio, density_ratio : float
        T/T0 = 1/P, p/p0 = P^(-g/(g-1)), rho/rho0 = P^(-1/(g-1)), P = 1 + (g-1)M^2/2; NaN unless ``OK``.
    status : int
        ``OK``, ``NONFINITE`` or ``BELOW_RANGE`` (mach < 0).

    Notes
    -----
    Anderson eqs. 3.28, 3.30, 3.31; NACA 1135 eqs. 43-45.
    """
    nan = _NAN
    if not math.isfinite(mach):
        return nan, nan, nan, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return nan, nan, nan, gs
    if mach < 0.0:
        return nan, nan, nan, BELOW_RANGE
    tr = 1.0 / (1.0 + 0.5 * (gamma - 1.0) * mach * mach)
    rr = tr ** (1.0 / (gamma - 1.0))
    return tr, tr * rr, rr, OK  # p/p0 = (T/T0)(rho/rho0): one pow


@kernel
def area_ratio_kernel(mach, gamma):
    """Isentropic area ratio A/A* (compiled; never raises).

    Parameters
    ----------
    mach : float
        Mach number M > 0.
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    ratio : float
        A/A* = (1/M) [(2/(g+1))(1 + (g-1)M^2/2)]^((g+1)/(2(g-1))) >= 1; NaN unless ``status == OK``.
    status : int
        ``OK``, ``NONFINITE``, ``BELOW_RANGE`` (mach <= 0) or ``ABOVE_RANGE`` (A/A* overflows).

    Notes
    -----
    Anderson eq. 5.20; NACA 1135 eq. 80; model notes §3.1. For g = 1.4 the exponent is 3 (a cube, not a pow).
    """
    if not math.isfinite(mach):
        return _NAN, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return _NAN, gs
    if mach <= 0.0:
        return _NAN, BELOW_RANGE
    gm1 = gamma - 1.0
    base = 1.0 + gm1 * (mach - 1.0) * (mach + 1.0) / (gamma + 1.0)  # (2/(g+1)) (1 + (g-1)M^2/2)
    if gamma == 1.4:
        ratio = base * base * base / mach  # exponent (g+1)/(2(g-1)) = 3
    else:
        ratio = base ** (0.5 * (gamma + 1.0) / gm1) / mach
    if not math.isfinite(ratio):
        return _NAN, ABOVE_RANGE
    return ratio, OK


@kernel
def _log_area_ratio(mach, gamma):
    """ln(A/A*) with log1p near M = 1, where it is 2(M-1)^2/(g+1) + O((M-1)^3)."""
    gm1 = gamma - 1.0
    dm = mach - 1.0
    lm = math.log1p(dm) if abs(dm) < 0.5 else math.log(mach)
    return 0.5 * (gamma + 1.0) / gm1 * math.log1p(gm1 * dm * (mach + 1.0) / (gamma + 1.0)) - lm


@kernel
def mach_from_area_ratio_kernel(ratio, supersonic, gamma):
    """Mach number with isentropic area ratio ``ratio`` = A/A* (compiled; never raises).

    Parameters
    ----------
    ratio : float
        A/A* >= 1.
    supersonic : bool
        True for the supersonic root (M >= 1), False for the subsonic one (0 < M <= 1).
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    mach : float
        Relative accuracy ~1e-15; NaN unless ``status == OK``.
    status : int
        ``OK``, ``NONFINITE``, ``NO_SOLUTION`` (ratio < 1) or ``NOT_CONVERGED``.

    Notes
    -----
    A/A* has a double root at M = 1, so Newton on A/A* - r loses half the digits as r -> 1. Instead Newton
    runs on G(M) = sign(M - 1) sqrt(ln(A/A*)) - sign(M - 1) sqrt(ln r), which is smooth and monotonic through
    M = 1, with d ln(A/A*)/dM = (M^2 - 1) / (M (1 + (g-1)M^2/2)) (Anderson eq. 5.20). Seeds:
    M - 1 = +-s + c s^2 / 3, s = sqrt((g+1) ln(r) / 2), c = 1/2 + 2(g-1)/(g+1) near r = 1; the M -> inf
    (supersonic) or M -> 0 (subsonic) asymptote, with one fixed-point correction, for larger r. Steps that
    leave the branch are bisected towards M = 1. Two to five iterations for 1 < r < 1e4. For g = 1.4 on the
    supersonic branch with ln r >= 0.5, Halley on the exact polynomial form instead (no logarithms; see
    :func:`_supersonic_mach_from_area_ratio_14`).
    """
    if not math.isfinite(ratio):
        return _NAN, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return _NAN, gs
    if ratio < 1.0:
        return _NAN, NO_SOLUTION
    if ratio == 1.0:
        return 1.0, OK
    gm1 = gamma - 1.0
    gp1 = gamma + 1.0
    e = 0.5 * gp1 / gm1
    big_l = math.log1p(ratio - 1.0) if ratio < 2.0 else math.log(ratio)
    sl = math.sqrt(big_l)
    sig = math.sqrt(0.5 * gp1 * big_l)
    cq = (0.5 + 2.0 * gm1 / gp1) / 3.0
    if supersonic:
        if big_l < 0.5:
            m = 1.0 + sig + cq * sig * sig
        elif gamma == 1.4:
            return _supersonic_mach_from_area_ratio_14(ratio)
        else:
            # A/A* -> M^(2/(g-1)) ((g-1)/(g+1))^e (1 + 2/((g-1)M^2))^e as M -> inf; one fixed-point pass.
            m = (ratio * (gp1 / gm1) ** e) ** (0.5 * gm1)
            m = m / (1.0 + 2.0 / (gm1 * m * m)) ** (0.5 * gm1 * e)
    else:
        if big_l < 0.3:
            m = 1.0 - sig + cq * sig * sig
        else:
            # A/A* -> (1/M) (2/(g+1))^e (1 + (g-1)M^2/2)^e as M -> 0; one fixed-point pass.
            m = (2.0 / gp1) ** e / ratio
            m = m * (1.0 + 0.5 * gm1 * m * m) ** e
    for _ in range(_MAX_ITER):
        f = _log_area_ratio(m, gamma)
        sf = math.sqrt(max(f, 0.0))
        fp = (m - 1.0) * (m + 1.0) / (m * (1.0 + 0.5 * gm1 * m * m))
        if fp == 0.0:
            return m, NOT_CONVERGED
        dm = -(sf - sl) * 2.0 * sf / fp
        m_new = m + dm
        if supersonic and m_new <= 1.0:
            m_new = 0.5 * (m + 1.0)
        elif not supersonic and (m_new >= 1.0 or m_new <= 0.0):
            m_new = 0.5 * (m + 1.0) if m_new >= 1.0 else 0.5 * m
        elif abs(dm) <= 1e-8 * m_new:
            # Quadratic convergence: the error after a step of relative size 1e-8 is ~1e-16.
            return m_new, OK
        m = m_new
    return m, NOT_CONVERGED


@kernel
def rayleigh_total_temperature_ratio_kernel(mach, gamma):
    """Rayleigh-flow total-temperature ratio T0/T0* (compiled; never raises).

    Parameters
    ----------
    mach : float
        Mach number M >= 0.
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    ratio : float
        T0/T0* = 2(g+1)M^2 (1 + (g-1)M^2/2) / (1 + g M^2)^2 in [0, 1]; NaN unless ``status == OK``.
    status : int
        ``OK``, ``NONFINITE``, ``BELOW_RANGE`` (mach < 0) or ``ABOVE_RANGE`` (M^2 overflows).

    Notes
    -----
    Anderson eq. 3.89; NACA 1135 eq. 117. model notes §3.2 writes F(M) = (T0/T0*) / (2(g+1)).
    """
    if not math.isfinite(mach):
        return _NAN, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return _NAN, gs
    if mach < 0.0:
        return _NAN, BELOW_RANGE
    x = mach * mach
    d = 1.0 + gamma * x
    ratio = 2.0 * (gamma + 1.0) * x * (1.0 + 0.5 * (gamma - 1.0) * x) / (d * d)
    if not math.isfinite(ratio):
        return _NAN, ABOVE_RANGE
    return ratio, OK


@kernel
def rayleigh_kernel(mach, gamma):
    """Rayleigh-flow ratios to the sonic state (compiled; never raises).

    Parameters
    ----------
    mach : float
        Mach number M > 0.
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    total_temperature_ratio, temperature_ratio, pressure_ratio, density_ratio, total_pressure_ratio : float
        T0/T0*, T/T*, p/p*, rho/rho*, p0/p0*; NaN unless ``status == OK``.
    status : int
        ``OK``, ``NONFINITE``, ``BELOW_RANGE`` (mach <= 0: rho/rho* is infinite at M = 0) or ``ABOVE_RANGE``
        (M^2 overflows).

    Notes
    -----
    p/p* = (g+1)/(1 + g M^2), T/T* = M^2 (p/p*)^2, rho/rho* = (1 + g M^2)/((g+1) M^2),
    T0/T0* = (T/T*)(1 + (g-1)M^2/2)/((g+1)/2), p0/p0* = (p/p*)[(2 + (g-1)M^2)/(g+1)]^(g/(g-1))
    (Anderson eqs. 3.82-3.89; NACA 1135 eqs. 112-117).
    """
    nan = _NAN
    if not math.isfinite(mach):
        return nan, nan, nan, nan, nan, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return nan, nan, nan, nan, nan, gs
    if mach <= 0.0:
        return nan, nan, nan, nan, nan, BELOW_RANGE
    x = mach * mach
    if not math.isfinite(x):
        return nan, nan, nan, nan, nan, ABOVE_RANGE
    gm1 = gamma - 1.0
    gp1 = gamma + 1.0
    pr = gp1 / (1.0 + gamma * x)
    tr = x * pr * pr
    w = 1.0 + gm1 * (mach - 1.0) * (mach + 1.0) / gp1  # (2 + (g-1)M^2)/(g+1)
    return tr * w, tr, pr, 1.0 / (x * pr), pr * w * w ** (1.0 / gm1), OK


@kernel
def mach_from_rayleigh_total_temperature_ratio_kernel(ratio, supersonic, gamma):
    """Mach number with Rayleigh total-temperature ratio ``ratio`` = T0/T0* (compiled; never raises).

    Parameters
    ----------
    ratio : float
        T0/T0*: in [0, 1] on the subsonic branch, in ((g^2-1)/g^2, 1] on the supersonic branch
        ((g^2-1)/g^2 = 0.4898 for g = 1.4, the M -> infinity limit).
    supersonic : bool
        True for the supersonic root (M >= 1), False for the subsonic one (0 <= M <= 1).
    gamma : float
        Ratio of specific heats (> 1).

    Returns
    -------
    mach : float
        NaN unless ``status == OK``.
    status : int
        ``OK``, ``NONFINITE``, ``CHOKED`` (ratio > 1: heat addition beyond thermal choking) or ``NO_SOLUTION``
        (ratio < 0, or ratio <= (g^2-1)/g^2 on the supersonic branch).

    Notes
    -----
    T0/T0* = r is a quadratic in X = M^2, (g^2 (r - 1) + 1) X^2 - 2(g(1 - r) + 1) X + r = 0, whose
    discriminant is 4 (g+1)^2 (1 - r); with s = sqrt(1 - r) the roots factor exactly into
    M^2 = (1 - s)/(1 + g s) = r/((1 + s)(1 + g s)) (subsonic) and M^2 = (1 + s)/(1 - g s) (supersonic), free
    of cancellation as r -> 1 and r -> 0 (derived here from Anderson eq. 3.89). As r -> (g^2-1)/g^2 the
    supersonic M ~ (r - (g^2-1)/g^2)^(-1/2) is ill-conditioned; the error stays within a few ulp of r.
    """
    if not math.isfinite(ratio):
        return _NAN, NONFINITE
    gs = _gamma_status(gamma)
    if gs != OK:
        return _NAN, gs
    if ratio > 1.0:
        return _NAN, CHOKED
    if ratio < 0.0:
        return _NAN, NO_SOLUTION
    s = math.sqrt(1.0 - ratio)
    if supersonic:
        den = 1.0 - gamma * s
        if den <= 0.0:
            return _NAN, NO_SOLUTION
        return math.sqrt((1.0 + s) / den), OK
    # 1 - s = r / (1 + s): the direct difference loses all digits as r -> 0 (M -> 0).
    return math.sqrt(ratio / ((1.0 + s) * (1.0 + gamma * s))), OK


# --- public vectorised functions ----------------------------------------------------------------------------
def _fmt(value) -> str:
    return f"{float(value):.10g}"


def _check_gamma(gamma: float, function: str) -> float:
    """Validate the ratio of specific heats (a scalar parameter, not broadcast)."""
    g = float(gamma)
    if not math.isfinite(g):
        raise NonFiniteInputError(f"{function}: gamma={_fmt(g)} must be finite and > 1")
    if g <= 1.0:
        raise EnvelopeError(f"{function}: gamma={_fmt(g)} must be > 1 (calorically perfect gas)")
    return g


def _mach_message(values, lower="must be >= 1"):
    return f"mach={_fmt(values['mach'])} {lower}"


def _oblique_below(v):
    if v["mach"] < 1.0:
        return _mach_message(v, "must be >= 1 for an oblique shock")
    return (
        f"theta={_fmt(v['theta'])} rad must be >= 0 "
        "(a negative deflection is an expansion: use prandtl_meyer_expansion)"
    )


def _oblique_detached(v):
    theta_max = max_deflection_kernel(float(v["mach"]), float(v["gamma"]))[0]
    return (
        f"theta={_fmt(v['theta'])} rad exceeds the maximum deflection theta_max={_fmt(theta_max)} rad "
        f"for mach={_fmt(v['mach'])} (detached shock)"
    )


def oblique_shock(mach, theta, gamma: float = GAMMA) -> ObliqueShock:
    """Weak oblique shock: shock angle and jump ratios for upstream Mach ``mach`` turned by ``theta``.

    Parameters
    ----------
    mach : float or array_like
        Upstream Mach number M1 >= 1.
    theta : float or array_like
        Flow deflection [rad], 0 <= theta <= theta_max(M1) (see :func:`max_deflection`). theta = 0 gives the
        Mach wave beta = asin(1/M1) with unit ratios. A negative theta (an expansion) is rejected: use
        :func:`prandtl_meyer_expansion`.
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    ObliqueShock
        ``beta`` [rad], ``pressure_ratio``, ``density_ratio``, ``temperature_ratio``, ``mach2``,
        ``total_pressure_ratio``.

    Raises
    ------
    ahv.errors.DetachedShockError
        theta > theta_max(M1).
    ahv.errors.EnvelopeError
        M1 < 1 or theta < 0.
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    Closed-form weak root of the theta-beta-M relation (model notes §2.1; Anderson eq. 4.17 and §4.3; NACA
    1135 eqs. 139, 148-152), cancellation-free at theta -> 0 and theta -> theta_max; see
    :func:`oblique_shock_kernel`.

    Examples
    --------
    >>> s = oblique_shock(8.0, math.radians(9.9))
    >>> round(math.degrees(s.beta), 3), round(s.pressure_ratio, 4)
    (15.427, 5.1171)
    """
    g = _check_gamma(gamma, "oblique_shock")
    res = _vectorize.evaluate(
        oblique_shock_kernel,
        "oblique_shock",
        {"mach": mach, "theta": theta},
        (g,),
        6,
        {
            NONFINITE: "inputs must be finite, got mach={mach}, theta={theta}",
            BELOW_RANGE: _oblique_below,
            DETACHED: _oblique_detached,
            ABOVE_RANGE: "mach={mach} is too large: the theta-beta-M discriminant overflows",
        },
        {"gamma": g},
    )
    return ObliqueShock(*res)


def max_deflection(mach, gamma: float = GAMMA):
    """Maximum flow deflection theta_max [rad] of an attached oblique shock at upstream Mach ``mach``.

    Parameters
    ----------
    mach : float or array_like
        Upstream Mach number M >= 1.
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    float or ndarray
        theta_max [rad]: 0 at M = 1, tending to asin(1/gamma) (45.58 deg) as M -> infinity.

    Raises
    ------
    ahv.errors.EnvelopeError
        M < 1.
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    Closed form of d(theta)/d(beta) = 0 (Anderson §4.3; NACA 1135 eq. 168); see :func:`max_deflection_kernel`.

    Examples
    --------
    >>> round(math.degrees(max_deflection(3.0)), 4)
    34.0734
    """
    g = _check_gamma(gamma, "max_deflection")
    (res,) = _vectorize.evaluate(
        max_deflection_kernel,
        "max_deflection",
        {"mach": mach},
        (g,),
        1,
        {
            NONFINITE: "mach={mach} must be finite",
            BELOW_RANGE: "mach={mach} must be >= 1",
            ABOVE_RANGE: "mach={mach} is too large (overflow)",
        },
    )
    return res


def normal_shock(mach, gamma: float = GAMMA) -> NormalShock:
    """Normal-shock jump for upstream Mach ``mach``.

    Parameters
    ----------
    mach : float or array_like
        Upstream Mach number M1 >= 1.
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    NormalShock
        ``mach2``, ``pressure_ratio``, ``density_ratio``, ``temperature_ratio``, ``total_pressure_ratio``.

    Raises
    ------
    ahv.errors.EnvelopeError
        M1 < 1.
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    Anderson eqs. 3.51, 3.57, 3.59-3.61; NACA 1135 eqs. 93-97.

    Examples
    --------
    >>> round(normal_shock(2.0).mach2, 5), round(normal_shock(2.0).pressure_ratio, 4)
    (0.57735, 4.5)
    """
    g = _check_gamma(gamma, "normal_shock")
    res = _vectorize.evaluate(
        normal_shock_kernel,
        "normal_shock",
        {"mach": mach},
        (g,),
        5,
        {
            NONFINITE: "mach={mach} must be finite",
            BELOW_RANGE: "mach={mach} must be >= 1 for a normal shock",
            ABOVE_RANGE: "mach={mach} is too large (M^2 overflows)",
        },
    )
    return NormalShock(*res)


def max_prandtl_meyer(gamma: float = GAMMA) -> float:
    """Maximum Prandtl-Meyer angle nu_max = (pi/2)(sqrt((g+1)/(g-1)) - 1) [rad], reached as M -> infinity.

    Examples
    --------
    >>> round(math.degrees(max_prandtl_meyer()), 4)
    130.4541
    """
    return float(_nu_max(_check_gamma(gamma, "max_prandtl_meyer")))


def prandtl_meyer(mach, gamma: float = GAMMA):
    """Prandtl-Meyer function nu(M) [rad].

    Parameters
    ----------
    mach : float or array_like
        Mach number M >= 1.
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    float or ndarray
        nu [rad], in [0, nu_max).

    Raises
    ------
    ahv.errors.EnvelopeError
        M < 1.
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    Anderson eq. 4.44; NACA 1135 eq. 171; model notes §2.2.

    Examples
    --------
    >>> round(math.degrees(prandtl_meyer(2.0)), 4)
    26.3798
    """
    g = _check_gamma(gamma, "prandtl_meyer")
    (res,) = _vectorize.evaluate(
        prandtl_meyer_kernel,
        "prandtl_meyer",
        {"mach": mach},
        (g,),
        1,
        {NONFINITE: "mach={mach} must be finite", BELOW_RANGE: "mach={mach} must be >= 1"},
    )
    return res


def mach_from_prandtl_meyer(nu, gamma: float = GAMMA):
    """Mach number with Prandtl-Meyer angle ``nu`` (the inverse of :func:`prandtl_meyer`).

    Parameters
    ----------
    nu : float or array_like
        Prandtl-Meyer angle [rad], 0 <= nu < nu_max (2.2769 rad = 130.45 deg for gamma = 1.4).
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    float or ndarray
        M >= 1.

    Raises
    ------
    ahv.errors.EnvelopeError
        nu < 0 or nu >= nu_max.
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    Halley iteration seeded with Hall's (1975) fit (model notes §2.2); see
    :func:`mach_from_prandtl_meyer_kernel`.

    Examples
    --------
    >>> round(mach_from_prandtl_meyer(prandtl_meyer(2.0)), 12)
    2.0
    """
    g = _check_gamma(gamma, "mach_from_prandtl_meyer")
    nu_max = _fmt(_nu_max(g))
    valid = "[0, " + nu_max + ") rad"
    (res,) = _vectorize.evaluate(
        mach_from_prandtl_meyer_kernel,
        "mach_from_prandtl_meyer",
        {"nu": nu},
        (g,),
        1,
        {
            NONFINITE: "nu={nu} must be finite",
            BELOW_RANGE: "nu={nu} rad must be >= 0 (valid range " + valid + ")",
            ABOVE_RANGE: "nu={nu} rad must be < nu_max=" + nu_max + " rad (valid range " + valid + ")",
        },
    )
    return res


def _expansion_above(v):
    g = float(v["gamma"])
    nu1 = prandtl_meyer_kernel(float(v["mach1"]), g)[0]
    return (
        f"dtheta={_fmt(v['dtheta'])} rad must be < nu_max - nu(mach1)={_fmt(_nu_max(g) - nu1)} rad "
        f"for mach1={_fmt(v['mach1'])} (expansion to vacuum)"
    )


def _expansion_below(v):
    if v["mach1"] < 1.0:
        return f"mach1={_fmt(v['mach1'])} must be >= 1"
    return f"dtheta={_fmt(v['dtheta'])} rad must be >= 0 (a compression turn is a shock: use oblique_shock)"


def prandtl_meyer_expansion(mach1, dtheta, gamma: float = GAMMA) -> PrandtlMeyerExpansion:
    """Isentropic Prandtl-Meyer expansion of a supersonic stream by the turning angle ``dtheta``.

    Parameters
    ----------
    mach1 : float or array_like
        Upstream Mach number M1 >= 1.
    dtheta : float or array_like
        Expansion angle [rad], 0 <= dtheta < nu_max - nu(M1). A compression (dtheta < 0) is rejected: use
        :func:`oblique_shock`.
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    PrandtlMeyerExpansion
        ``mach2``, ``pressure_ratio`` p2/p1, ``temperature_ratio`` T2/T1.

    Raises
    ------
    ahv.errors.EnvelopeError
        M1 < 1, dtheta < 0, or nu(M1) + dtheta >= nu_max.
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    nu(M2) = nu(M1) + dtheta; isentropic p and T ratios across the fan (Anderson §4.14; model notes §2.2).

    Examples
    --------
    >>> round(prandtl_meyer_expansion(8.0, math.radians(0.695)).mach2, 4)
    8.1721
    """
    g = _check_gamma(gamma, "prandtl_meyer_expansion")
    res = _vectorize.evaluate(
        prandtl_meyer_expansion_kernel,
        "prandtl_meyer_expansion",
        {"mach1": mach1, "dtheta": dtheta},
        (g,),
        3,
        {
            NONFINITE: "inputs must be finite, got mach1={mach1}, dtheta={dtheta}",
            BELOW_RANGE: _expansion_below,
            ABOVE_RANGE: _expansion_above,
        },
        {"gamma": g},
    )
    return PrandtlMeyerExpansion(*res)


def isentropic(mach, gamma: float = GAMMA) -> Isentropic:
    """Isentropic static-to-total ratios T/T0, p/p0, rho/rho0.

    Parameters
    ----------
    mach : float or array_like
        Mach number M >= 0.
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    Isentropic
        ``temperature_ratio``, ``pressure_ratio``, ``density_ratio``.

    Raises
    ------
    ahv.errors.EnvelopeError
        M < 0.
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    Anderson eqs. 3.28, 3.30, 3.31; NACA 1135 eqs. 43-45.

    Examples
    --------
    >>> round(isentropic(2.0).pressure_ratio, 6)
    0.127805
    """
    g = _check_gamma(gamma, "isentropic")
    res = _vectorize.evaluate(
        isentropic_kernel,
        "isentropic",
        {"mach": mach},
        (g,),
        3,
        {NONFINITE: "mach={mach} must be finite", BELOW_RANGE: "mach={mach} must be >= 0"},
    )
    return Isentropic(*res)


def area_ratio(mach, gamma: float = GAMMA):
    """Isentropic area ratio A/A* at Mach ``mach``.

    Parameters
    ----------
    mach : float or array_like
        Mach number M > 0.
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    float or ndarray
        A/A* >= 1.

    Raises
    ------
    ahv.errors.EnvelopeError
        M <= 0, or A/A* overflows (M >~ 1e61 for gamma = 1.4).
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    Anderson eq. 5.20; NACA 1135 eq. 80; model notes §3.1.

    Examples
    --------
    >>> round(area_ratio(2.0), 5)
    1.6875
    """
    g = _check_gamma(gamma, "area_ratio")
    (res,) = _vectorize.evaluate(
        area_ratio_kernel,
        "area_ratio",
        {"mach": mach},
        (g,),
        1,
        {
            NONFINITE: "mach={mach} must be finite",
            BELOW_RANGE: "mach={mach} must be > 0",
            ABOVE_RANGE: "mach={mach} is too large: A/A* overflows",
        },
    )
    return res


def mach_from_area_ratio(ratio, supersonic: bool = True, gamma: float = GAMMA):
    """Mach number with isentropic area ratio A/A* = ``ratio`` (the inverse of :func:`area_ratio`).

    Parameters
    ----------
    ratio : float or array_like
        A/A* >= 1.
    supersonic : bool, optional
        True (default) for the supersonic root M >= 1, False for the subsonic root 0 < M <= 1.
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    float or ndarray
        Mach number.

    Raises
    ------
    ahv.errors.EnvelopeError
        ratio < 1 (no isentropic solution).
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    Newton on a form that is regular at the double root M = 1; see :func:`mach_from_area_ratio_kernel`.

    Examples
    --------
    >>> round(mach_from_area_ratio(1.6875), 12), round(mach_from_area_ratio(1.6875, supersonic=False), 6)
    (2.0, 0.372244)
    """
    g = _check_gamma(gamma, "mach_from_area_ratio")
    (res,) = _vectorize.evaluate(
        mach_from_area_ratio_kernel,
        "mach_from_area_ratio",
        {"ratio": ratio},
        (bool(supersonic), g),
        1,
        {
            NONFINITE: "ratio={ratio} must be finite",
            NO_SOLUTION: "ratio={ratio} must be >= 1 (A/A* has its minimum 1 at M = 1)",
        },
    )
    return res


def rayleigh(mach, gamma: float = GAMMA) -> Rayleigh:
    """Rayleigh-flow (constant-area, frictionless heat addition) ratios to the sonic state * (M = 1).

    Parameters
    ----------
    mach : float or array_like
        Mach number M > 0.
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    Rayleigh
        ``total_temperature_ratio`` T0/T0*, ``temperature_ratio`` T/T*, ``pressure_ratio`` p/p*,
        ``density_ratio`` rho/rho*, ``total_pressure_ratio`` p0/p0*.

    Raises
    ------
    ahv.errors.EnvelopeError
        M <= 0.
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    Anderson eqs. 3.82-3.89; NACA 1135 eqs. 112-117; model notes §3.2.

    Examples
    --------
    >>> round(rayleigh(2.0).total_temperature_ratio, 5), round(rayleigh(2.0).pressure_ratio, 5)
    (0.79339, 0.36364)
    """
    g = _check_gamma(gamma, "rayleigh")
    res = _vectorize.evaluate(
        rayleigh_kernel,
        "rayleigh",
        {"mach": mach},
        (g,),
        5,
        {
            NONFINITE: "mach={mach} must be finite",
            BELOW_RANGE: "mach={mach} must be > 0 (rho/rho* is infinite at M = 0)",
            ABOVE_RANGE: "mach={mach} is too large (M^2 overflows)",
        },
    )
    return Rayleigh(*res)


def rayleigh_total_temperature_ratio(mach, gamma: float = GAMMA):
    """Rayleigh-flow total-temperature ratio T0/T0* at Mach ``mach``.

    Parameters
    ----------
    mach : float or array_like
        Mach number M >= 0.
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    float or ndarray
        T0/T0* in [0, 1]; 1 at M = 1 (thermal choking), (g^2-1)/g^2 as M -> infinity.

    Raises
    ------
    ahv.errors.EnvelopeError
        M < 0.
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    Anderson eq. 3.89; NACA 1135 eq. 117. model notes §3.2's F(M) is this ratio divided by 2(g+1).

    Examples
    --------
    >>> rayleigh_total_temperature_ratio(1.0)
    1.0
    """
    g = _check_gamma(gamma, "rayleigh_total_temperature_ratio")
    (res,) = _vectorize.evaluate(
        rayleigh_total_temperature_ratio_kernel,
        "rayleigh_total_temperature_ratio",
        {"mach": mach},
        (g,),
        1,
        {
            NONFINITE: "mach={mach} must be finite",
            BELOW_RANGE: "mach={mach} must be >= 0",
            ABOVE_RANGE: "mach={mach} is too large (M^2 overflows)",
        },
    )
    return res


def mach_from_rayleigh_total_temperature_ratio(ratio, supersonic: bool = True, gamma: float = GAMMA):
    """Mach number with Rayleigh total-temperature ratio T0/T0* = ``ratio``.

    Used for the combustor exit: F(M3) = F(M2) T03/T02 (model notes §3.2), i.e.
    T0/T0*(M3) = T0/T0*(M2) T03/T02.

    Parameters
    ----------
    ratio : float or array_like
        T0/T0*: in ((g^2-1)/g^2, 1] on the supersonic branch ((0.4898, 1] for g = 1.4), in [0, 1] on the
        subsonic branch.
    supersonic : bool, optional
        True (default) for the supersonic root, False for the subsonic root.
    gamma : float, optional
        Ratio of specific heats, default 1.4.

    Returns
    -------
    float or ndarray
        Mach number.

    Raises
    ------
    ahv.errors.ThermalChokingError
        ratio > 1: heat addition beyond thermal choking.
    ahv.errors.EnvelopeError
        ratio < 0, or ratio <= (g^2-1)/g^2 on the supersonic branch (no solution).
    ahv.errors.NonFiniteInputError
        NaN or infinite input.

    Notes
    -----
    Closed-form roots of the quadratic in M^2; see :func:`mach_from_rayleigh_total_temperature_ratio_kernel`.

    Examples
    --------
    >>> round(mach_from_rayleigh_total_temperature_ratio(96.0 / 121.0), 12)  # T0/T0*(2) = 96/121
    2.0
    """
    g = _check_gamma(gamma, "mach_from_rayleigh_total_temperature_ratio")
    r_inf = _fmt((g * g - 1.0) / (g * g))
    if supersonic:
        valid = "T0/T0* must lie in (" + r_inf + ", 1] on the supersonic branch"
        low = "ratio={ratio} is at or below the M -> infinity limit (gamma^2-1)/gamma^2=" + r_inf
        low += "; " + valid
    else:
        valid = "T0/T0* must lie in [0, 1] on the subsonic branch"
        low = "ratio={ratio} must be >= 0; " + valid
    (res,) = _vectorize.evaluate(
        mach_from_rayleigh_total_temperature_ratio_kernel,
        "mach_from_rayleigh_total_temperature_ratio",
        {"ratio": ratio},
        (bool(supersonic), g),
        1,
        {
            NONFINITE: "ratio={ratio} must be finite",
            CHOKED: "ratio={ratio} exceeds 1: heat addition beyond thermal choking; " + valid,
            NO_SOLUTION: low,
        },
    )
    return res
