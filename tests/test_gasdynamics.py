"""Gas dynamics (ahv.gasdynamics) against independent oracles.

Oracles, named in each test:

* **mpmath at 40 digits**: the textbook relations (Anderson, *Modern Compressible Flow*; NACA 1135) written
  directly in arbitrary precision, with every inverse solved by ``mpmath.findroot`` on a bracket (the
  oblique-shock angle from the theta-beta-M relation itself, theta_max by maximising theta(beta)) -- never
  the closed forms or seeds used by the kernels. Downstream temperature and total pressure come from energy
  conservation and the isentropic relation, not from the Rankine-Hugoniot forms the kernels use.
* **pygasflow 1.4** (independent code; its inverses are bisections, hence the looser tolerances).
* **model notes §12** unit-test vectors (printed digits set the tolerance).
"""

from __future__ import annotations

import math

import mpmath as mp
import numpy as np
import pygasflow.isentropic as pg_isen
import pygasflow.rayleigh as pg_ray
import pygasflow.shockwave as pg_shock
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pygasflow.solvers import oblique_shockwave_solver

from ahv import errors
from ahv import gasdynamics as gd
from ahv.errors import (
    AhvError,
    DetachedShockError,
    EnvelopeError,
    NonFiniteInputError,
    ThermalChokingError,
)
from compare import assert_ulp

DPS = 40
G = 1.4
RTOL_MP = 1e-12  # against mpmath: the kernels are accurate to a few ulp, the brief's bound is 1e-10
EPS = np.finfo(float).eps


# --- mpmath oracle (40 digits) ------------------------------------------------------------------------------
def _mpg(gamma=G):
    return mp.mpf(gamma)  # the binary value of the float gamma the kernels see


def _mp_solve(f, lo, hi):
    """Root of f on the sign-changing bracket [lo, hi]: bisection (geometric while the bracket spans decades)
    down to a relative width of ~1e-20, then mpmath.findroot (Anderson-Bjorck) on the narrowed bracket."""
    lo, hi = mp.mpf(lo), mp.mpf(hi)
    flo = f(lo)
    for _ in range(400):
        if hi - lo <= mp.mpf(10) ** -20 * abs(hi):
            break
        mid = mp.sqrt(lo * hi) if lo > 0 and hi > 4 * lo else (lo + hi) / 2
        fm = f(mid)
        if fm == 0:
            return mid
        if (fm < 0) == (flo < 0):
            lo, flo = mid, fm
        else:
            hi = mid
    return mp.findroot(f, (lo, hi), solver="anderson")


def mp_theta_of_beta(m, beta, g):
    """theta-beta-M relation (Anderson eq. 4.17; model notes §2.1)."""
    return mp.atan(2 * mp.cot(beta) * (m**2 * mp.sin(beta) ** 2 - 1) / (m**2 * (g + mp.cos(2 * beta)) + 2))


def mp_beta_star(m, g):
    """Shock angle of maximum deflection: root of d(theta)/d(beta) = 0 on (asin(1/M), pi/2)."""
    mu = mp.asin(1 / m)
    if m == 1:
        return mp.pi / 2
    return _mp_solve(lambda b: mp.diff(lambda x: mp_theta_of_beta(m, x, g), b), mu, mp.pi / 2)


def mp_theta_max(mach, gamma=G):
    with mp.workdps(DPS):
        m, g = mp.mpf(mach), _mpg(gamma)
        return mp_theta_of_beta(m, mp_beta_star(m, g), g)


def _mp_static_total(m, g):
    return 1 + (g - 1) / 2 * m**2


def mp_normal(mn1, g):
    """Normal-shock jump in mpmath: M2, p2/p1, rho2/rho1, T2/T1 (energy), p02/p01 (isentropic)."""
    mn2 = mp.sqrt((1 + (g - 1) / 2 * mn1**2) / (g * mn1**2 - (g - 1) / 2))
    pr = 1 + 2 * g / (g + 1) * (mn1**2 - 1)
    rr = (g + 1) * mn1**2 / ((g - 1) * mn1**2 + 2)
    return mn2, pr, rr


def mp_oblique(mach, theta, gamma=G):
    """Weak oblique shock: beta from findroot on theta(beta) = theta over the weak bracket."""
    with mp.workdps(DPS):
        m, th, g = mp.mpf(mach), mp.mpf(theta), _mpg(gamma)
        mu = mp.asin(1 / m)
        bstar = mp_beta_star(m, g)
        beta = _mp_solve(lambda b: mp_theta_of_beta(m, b, g) - th, mu, bstar)
        mn2, pr, rr = mp_normal(m * mp.sin(beta), g)
        m2 = mn2 / mp.sin(beta - th)
        tr = _mp_static_total(m, g) / _mp_static_total(m2, g)  # T0 is conserved across the shock
        p0r = pr * (1 / tr) ** (g / (g - 1))
        return [float(v) for v in (beta, pr, rr, tr, m2, p0r)]


def mp_normal_shock(mach, gamma=G):
    with mp.workdps(DPS):
        m, g = mp.mpf(mach), _mpg(gamma)
        m2, pr, rr = mp_normal(m, g)
        tr = _mp_static_total(m, g) / _mp_static_total(m2, g)
        p0r = pr * (1 / tr) ** (g / (g - 1))
        return [float(v) for v in (m2, pr, rr, tr, p0r)]


def mp_nu(m, g):
    """Prandtl-Meyer function (Anderson eq. 4.44) at working precision."""
    k = mp.sqrt((g + 1) / (g - 1))
    return k * mp.atan(mp.sqrt((m**2 - 1) / k**2)) - mp.atan(mp.sqrt(m**2 - 1))


def mp_prandtl_meyer(mach, gamma=G):
    with mp.workdps(DPS):
        return float(mp_nu(mp.mpf(mach), _mpg(gamma)))


def _mp_mach_of_nu(nu, g):
    # findroot in z = sqrt(M^2-1) on a bracket: z -> nu(z) is monotonic on (0, inf).
    def f(z):
        return mp_nu(mp.sqrt(1 + z**2), g) - nu

    hi = mp.mpf(1)
    while f(hi) < 0:
        hi *= 4
    z = _mp_solve(f, 0, hi)
    return mp.sqrt(1 + z**2)


def mp_mach_from_nu(nu, gamma=G):
    with mp.workdps(DPS):
        return float(_mp_mach_of_nu(mp.mpf(nu), _mpg(gamma)))


def mp_expansion(mach1, dtheta, gamma=G):
    with mp.workdps(DPS):
        m1, g = mp.mpf(mach1), _mpg(gamma)
        m2 = _mp_mach_of_nu(mp_nu(m1, g) + mp.mpf(dtheta), g)
        tr = _mp_static_total(m1, g) / _mp_static_total(m2, g)
        return [float(m2), float(tr ** (g / (g - 1))), float(tr)]


def mp_isentropic(mach, gamma=G):
    with mp.workdps(DPS):
        m, g = mp.mpf(mach), _mpg(gamma)
        tr = 1 / _mp_static_total(m, g)
        return [float(tr), float(tr ** (g / (g - 1))), float(tr ** (1 / (g - 1)))]


def _mp_area(m, g):
    return (2 / (g + 1) * _mp_static_total(m, g)) ** ((g + 1) / (2 * (g - 1))) / m


def mp_area_ratio(mach, gamma=G):
    with mp.workdps(DPS):
        return float(_mp_area(mp.mpf(mach), _mpg(gamma)))


def mp_mach_from_area(ratio, supersonic, gamma=G):
    with mp.workdps(DPS):
        r, g = mp.mpf(ratio), _mpg(gamma)

        def f(m):
            return mp.log(_mp_area(m, g)) - mp.log(r)

        if supersonic:
            hi = mp.mpf(2)
            while f(hi) < 0:
                hi *= 2
            return float(_mp_solve(f, 1, hi))
        lo = mp.mpf("0.5")
        while f(lo) < 0:
            lo /= 2
        return float(_mp_solve(f, lo, 1))


def mp_rayleigh(mach, gamma=G):
    """Rayleigh flow from momentum + continuity (p/p*, T/T*) and the total-state relations."""
    with mp.workdps(DPS):
        m, g = mp.mpf(mach), _mpg(gamma)
        pr = (1 + g) / (1 + g * m**2)
        tr = m**2 * pr**2
        rr = 1 / (m**2 * pr)
        t0 = tr * _mp_static_total(m, g) / ((g + 1) / 2)
        p0 = pr * (_mp_static_total(m, g) / ((g + 1) / 2)) ** (g / (g - 1))
        return [float(v) for v in (t0, tr, pr, rr, p0)]


def mp_mach_from_rayleigh_t0(ratio, supersonic, gamma=G):
    with mp.workdps(DPS):
        r, g = mp.mpf(ratio), _mpg(gamma)

        def t0(m):
            return (m**2 * ((1 + g) / (1 + g * m**2)) ** 2) * _mp_static_total(m, g) / ((g + 1) / 2)

        if r == 1:
            return 1.0
        if supersonic:
            hi = mp.mpf(2)
            while t0(hi) > r:
                hi *= 2
            return float(_mp_solve(lambda m: t0(m) - r, 1, hi))
        return float(_mp_solve(lambda m: t0(m) - r, 0, 1))


def assert_rel(got, want, rtol, what=""):
    got, want = np.atleast_1d(np.asarray(got, float)), np.atleast_1d(np.asarray(want, float))
    err = np.max(np.abs(got - want) / np.abs(want))
    assert err <= rtol, f"{what}: relative error {err:.3g} > {rtol:g} (got {got}, want {want})"


# --- against mpmath -----------------------------------------------------------------------------------------
MACHS = [1.0 + 1e-6, 1.001, 1.05, 1.3, 1.5, 2.0, 3.0, 5.0, 8.0, 12.0, 20.0]
MACHS_WIDE = [1.0 + 1e-6, 1.0 + 1e-3, 1.02, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.5, 8.0, 10.0, 15.0, 20.0,
              30.0, 50.0, 100.0, 1e3, 1e4]  # fmt: skip


def _oblique_cases():
    # (mach, theta, theta/theta_max); theta -> 0+ is 1e-8 rad, or 1e-3 theta_max where theta_max < 1e-5.
    cases = []
    for m in MACHS:
        tmax = float(mp_theta_max(m))
        for f in (min(1e-8 / tmax, 1e-3), 0.01, 0.3, 0.7, 0.99, 1 - 1e-9):
            cases.append((m, f * tmax, f))
    return cases


OBLIQUE_CASES = _oblique_cases()


def test_oblique_shock_vs_mpmath_findroot():
    # Oracle: mpmath findroot of the theta-beta-M relation on the weak bracket (asin(1/M), beta*), 40 digits.
    # Covers theta -> 0+ (1e-8 or 1e-3 theta_max), theta -> theta_max (1 - 1e-9), M = 1 + 1e-6 ... 20.
    fields = gd.ObliqueShock._fields
    for m, th, frac in OBLIQUE_CASES:
        got = gd.oblique_shock(m, th)
        want = mp_oblique(m, th)
        for name, g, w in zip(fields, got, want, strict=True):
            # Near theta_max, beta moves like sqrt(theta_max - theta): allow 1e-11 there.
            assert_rel(g, w, 1e-11 if frac > 0.98 else RTOL_MP, f"M={m} theta={th} {name}")
    assert len(OBLIQUE_CASES) >= 20


def test_max_deflection_vs_mpmath_maximisation():
    # Oracle: theta_max = theta(beta*), beta* from findroot on d(theta)/d(beta) = 0 (mpmath diff), 40 digits.
    for m in MACHS_WIDE:
        assert_rel(gd.max_deflection(m), float(mp_theta_max(m)), RTOL_MP, f"M={m}")
    assert gd.max_deflection(1.0) == 0.0


def test_max_deflection_limit_and_attached_at_theta_max():
    # M -> inf: theta_max -> asin(1/gamma) (Anderson §4.3, Fig. 4.9); the computed theta_max is attached.
    assert_rel(gd.max_deflection(1e6), math.asin(1 / G), 1e-9, "M -> inf")
    m = np.concatenate([1 + np.logspace(-9, 0, 50), np.linspace(2.0, 60.0, 59)])
    s = gd.oblique_shock(m, gd.max_deflection(m))
    assert np.all(np.isfinite(s.beta))
    # ... and 1e-11 (relative) above it is detached: the rounding allowance on the discriminant is ~1e-13.
    for mi in m[::7]:
        with pytest.raises(DetachedShockError):
            gd.oblique_shock(mi, gd.max_deflection(mi) * (1 + 1e-11))


def test_prandtl_meyer_vs_mpmath():
    # Oracle: Anderson eq. 4.44 at 40 digits (the float form cancels as M -> 1; the kernel sums a series).
    for m in [*MACHS_WIDE, 1 + 1e-12, 1.0 + 1e-9, 1.04, 1.045, 1.05]:
        assert_rel(gd.prandtl_meyer(m), mp_prandtl_meyer(m), RTOL_MP, f"M={m}")
    assert gd.prandtl_meyer(1.0) == 0.0


def test_mach_from_prandtl_meyer_vs_mpmath_findroot():
    # Oracle: mpmath findroot of nu(M) = nu on a bracket, 40 digits; nu -> 0 (M -> 1) and M up to 1e4.
    # As nu -> nu_max, M ~ 5/(nu_max - nu) is ill-conditioned: the tolerance is then a few ulp of nu times the
    # condition number nu (dM/dnu) / M = nu (1 + (g-1)M^2/2) / sqrt(M^2 - 1) (1e-12 or better up to M ~ 1e3).
    numax = gd.max_prandtl_meyer()
    nus = [1e-15, 1e-12, 1e-9, 1e-6, 1e-3, 0.01, 0.05, 0.1, 0.3, 0.5, 0.8, 1.0, 1.3, 1.6, 1.9, 2.1, 2.2,
           numax - 1e-2, numax - 1e-4, numax * (1 - 1e-9)]  # fmt: skip
    nus += [mp_prandtl_meyer(m) for m in MACHS_WIDE]  # the same, indexed by Mach number
    for nu in nus:
        want = mp_mach_from_nu(nu)
        cond = nu * (1 + 0.2 * want**2) / math.sqrt(want**2 - 1)
        assert_rel(gd.mach_from_prandtl_meyer(nu), want, max(RTOL_MP, 4 * EPS * cond), f"nu={nu}")
    assert gd.mach_from_prandtl_meyer(0.0) == 1.0


@pytest.mark.parametrize("gamma", [1.1, 1.2, 1.3, 5.0 / 3.0])
def test_prandtl_meyer_other_gamma_vs_mpmath(gamma):
    # Oracle: mpmath, 40 digits; other gamma use the generic (asymptotic) seed instead of Hall's fit.
    for m in [1 + 1e-6, 1.1, 1.5, 2.0, 3.0, 5.0, 8.0, 13.0, 20.0, 50.0]:
        nu = mp_prandtl_meyer(m, gamma)
        assert_rel(gd.prandtl_meyer(m, gamma), nu, RTOL_MP, f"g={gamma} M={m}")
        assert_rel(gd.mach_from_prandtl_meyer(nu, gamma), mp_mach_from_nu(nu, gamma), RTOL_MP, f"g={gamma}")


def test_prandtl_meyer_expansion_vs_mpmath():
    # Oracle: nu(M2) = nu(M1) + dtheta solved by mpmath findroot; isentropic ratios at 40 digits.
    numax = gd.max_prandtl_meyer()
    for m, f in [(m, f) for m in (1 + 1e-6, 1.2, 2.0, 5.0, 8.0, 20.0) for f in (1e-8, 1e-3, 0.05, 0.3, 0.8)]:
        d = f if f < 0.01 else f * (numax - mp_prandtl_meyer(m))  # up to 80% of the turn to vacuum
        got = gd.prandtl_meyer_expansion(m, d)
        for name, g, w in zip(gd.PrandtlMeyerExpansion._fields, got, mp_expansion(m, d), strict=True):
            assert_rel(g, w, RTOL_MP, f"M1={m} dtheta={d} {name}")
    assert gd.prandtl_meyer_expansion(3.0, 0.0) == (3.0, 1.0, 1.0)


def test_static_oblique_shock_is_the_full_kernel_without_p0_and_beta():
    # The force model's panel turns use the static kernel (no p02/p01 pow, tan(beta) instead of beta).
    for m in (1.0, 1.5, 3.0, 8.0, 20.0):
        for theta in (0.0, 1e-250, 1e-8, 0.05, 0.3, 0.6, -0.1, math.nan):
            full = gd.oblique_shock_kernel(m, theta, G)
            tb, pr, rr, tr, m2, status = gd.oblique_shock_static_kernel(m, theta, G)
            assert status == full[-1]
            assert_ulp((pr, rr, tr, m2), full[1:5], err_msg=f"M={m} theta={theta}")
            if status == errors.OK:
                assert math.atan(tb) == pytest.approx(full[0], rel=1e-15, abs=0.0)


def test_expansion_from_a_shared_nu_is_the_expansion_kernel():
    # The force model computes nu(M1) once per upstream state and passes it to its turns.
    numax = gd.max_prandtl_meyer()
    for m in (1.0, 1 + 1e-6, 1.2, 2.0, 5.0, 8.0, 20.0):
        nu1, status = gd.prandtl_meyer_kernel(m, G)
        assert status == errors.OK
        for d in (0.0, 1e-8, 1e-3, 0.05, 0.5 * (numax - nu1), numax - nu1, 1.0):
            got = gd.prandtl_meyer_expansion_from_nu_kernel(m, nu1, d, G)
            want = gd.prandtl_meyer_expansion_kernel(m, d, G)
            assert got[-1] == want[-1]
            assert_ulp(got[:-1], want[:-1], err_msg=f"M1={m} dtheta={d}")
    for bad in ((0.5, 0.0, 0.1), (2.0, 0.4, -0.1), (math.nan, 0.4, 0.1), (2.0, 0.4, math.inf)):
        got = gd.prandtl_meyer_expansion_from_nu_kernel(*bad, G)
        assert got[-1] == gd.prandtl_meyer_expansion_kernel(bad[0], bad[2], G)[-1] != errors.OK


def test_isentropic_vs_mpmath():
    # Oracle: Anderson eqs. 3.28-3.31 at 40 digits.
    for m in [0.0, 1e-8, 0.1, 0.5, 0.9, *MACHS_WIDE[:17]]:
        got = gd.isentropic(m)
        for name, g, w in zip(gd.Isentropic._fields, got, mp_isentropic(m), strict=True):
            assert_rel(g, w, RTOL_MP, f"M={m} {name}")


def test_area_ratio_vs_mpmath():
    # Oracle: Anderson eq. 5.20 at 40 digits.
    for m in [1e-6, 0.01, 0.2, 0.5, 0.9, 1.0 - 1e-6, 1.0, *MACHS_WIDE]:
        assert_rel(gd.area_ratio(m), mp_area_ratio(m), RTOL_MP, f"M={m}")


@pytest.mark.parametrize("supersonic", [True, False])
def test_mach_from_area_ratio_vs_mpmath_findroot(supersonic):
    # Oracle: mpmath findroot of ln(A/A*) = ln(ratio) on the branch bracket, 40 digits; ratio -> 1 and 1e4.
    ratios = [1 + 1e-14, 1 + 1e-12, 1 + 1e-9, 1 + 1e-6, 1 + 1e-3, 1.01, 1.05, 1.1, 1.3, 1.6875, 2.0, 3.0, 5.0,
              10.0, 30.0, 100.0, 300.0, 1e3, 3e3, 1e4]  # fmt: skip
    for r in ratios:
        want = mp_mach_from_area(r, supersonic)
        assert_rel(gd.mach_from_area_ratio(r, supersonic), want, RTOL_MP, f"r={r}")
    assert gd.mach_from_area_ratio(1.0, supersonic) == 1.0


def test_gamma_14_area_ratio_fast_paths_vs_mpmath():
    # For g = 1.4 the kernels use the exact exponent 3 of A/A* and, on the supersonic branch with ln r >= 0.5,
    # Halley on (5 + M^2)^3 = 216 r M. The oracle uses the binary g = 1.4 - 8.9e-17, whose exponent differs
    # from 3 by 5.6e-16: a few ulp at these Mach numbers, far inside RTOL_MP; the bound here is 32 ulp.
    for r in np.geomspace(math.exp(0.5), 1e8, 120):
        assert_rel(gd.mach_from_area_ratio(r, True), mp_mach_from_area(r, True), 32 * EPS, f"r={r}")
    for m in np.geomspace(1.0 + 1e-9, 60.0, 120):
        assert_rel(gd.area_ratio(m), mp_area_ratio(m), 32 * EPS, f"M={m}")


def test_normal_shock_vs_mpmath():
    # Oracle: Anderson eqs. 3.51-3.61 at 40 digits; T2/T1 from energy, p02/p01 from the isentropic relation.
    for m in [1.0, *MACHS_WIDE]:
        got = gd.normal_shock(m)
        for name, g, w in zip(gd.NormalShock._fields, got, mp_normal_shock(m), strict=True):
            assert_rel(g, w, RTOL_MP, f"M={m} {name}")


def test_rayleigh_vs_mpmath():
    # Oracle: Rayleigh relations (Anderson eqs. 3.82-3.89) at 40 digits.
    for m in [1e-6, 0.05, 0.3, 0.7, 1.0 - 1e-6, 1.0, *MACHS_WIDE]:
        want = mp_rayleigh(m)
        got = gd.rayleigh(m)
        for name, g, w in zip(gd.Rayleigh._fields, got, want, strict=True):
            assert_rel(g, w, RTOL_MP, f"M={m} {name}")
        assert_rel(gd.rayleigh_total_temperature_ratio(m), want[0], RTOL_MP, f"M={m} T0/T0*")
    assert gd.rayleigh_total_temperature_ratio(0.0) == 0.0


@pytest.mark.parametrize("supersonic", [True, False])
def test_mach_from_rayleigh_total_temperature_ratio_vs_mpmath_findroot(supersonic):
    # Oracle: mpmath findroot of T0/T0*(M) = ratio on the branch bracket, 40 digits (not the quadratic).
    r_inf = (G * G - 1) / (G * G)
    ratios = [1.0, 1 - 1e-14, 1 - 1e-10, 1 - 1e-6, 1 - 1e-3, 0.99, 0.95, 0.9, 0.85, 0.8, 0.75, 0.7, 0.65, 0.6,
              0.55, 0.52, 0.5, r_inf + 1e-3, r_inf + 1e-6, r_inf * (1 + 1e-9)]  # fmt: skip
    if not supersonic:
        ratios += [0.4, 0.2, 0.05, 1e-6, 1e-12]
    for r in ratios:
        want = mp_mach_from_rayleigh_t0(r, supersonic)
        # r -> r_inf: M ~ (r - r_inf)^(-1/2) is ill-conditioned, condition number r / (2 (r - r_inf)): allow
        # a few ulp of r times that (the kernel is backward stable; 1e-12 wherever r - r_inf > 1e-3).
        tol = max(RTOL_MP, 4 * EPS * r / (2 * abs(r - r_inf)))
        assert_rel(gd.mach_from_rayleigh_total_temperature_ratio(r, supersonic), want, tol, f"r={r}")


# --- against pygasflow --------------------------------------------------------------------------------------
def test_oblique_shock_vs_pygasflow():
    # Oracle: pygasflow.solvers.oblique_shockwave_solver (Hartley et al. 1991 cubic; degrees).
    for m, th_deg in [(2.0, 15.0), (3.0, 20.0), (5.0, 10.0), (8.0, 9.895), (8.0, 30.0), (12.0, 40.0)]:
        mu, mnu, md, mnd, beta, theta, pr, dr, tr, tpr = oblique_shockwave_solver("mu", m, "theta", th_deg)
        got = gd.oblique_shock(m, math.radians(th_deg))
        assert_rel(math.degrees(got.beta), beta, 1e-9, f"beta M={m}")
        assert_rel([got.pressure_ratio, got.density_ratio, got.temperature_ratio, got.mach2,
                    got.total_pressure_ratio], [pr, dr, tr, md, tpr], 1e-9, f"ratios M={m}")  # fmt: skip
        weak = pg_shock.beta_from_mach_theta(m, th_deg)["weak"]
        assert_rel(math.degrees(got.beta), weak, 1e-9, f"beta_from_mach_theta M={m}")


def test_max_deflection_vs_pygasflow():
    # Oracle: pygasflow.shockwave.max_theta_from_mach (bounded scalar minimisation; theta is flat at the
    # maximum, so its xatol = 1e-5 on beta still gives theta_max to ~1e-9).
    m = np.array([1.2, 1.5, 2.0, 3.0, 5.0, 8.0, 20.0])
    assert_rel(np.degrees(gd.max_deflection(m)), pg_shock.max_theta_from_mach(m), 1e-8, "theta_max")


def test_normal_shock_vs_pygasflow():
    # Oracle: pygasflow.shockwave normal-shock functions.
    m = np.array([1.0, 1.2, 2.0, 3.0, 5.78, 8.0, 20.0])
    got = gd.normal_shock(m)
    assert_rel(got.mach2, pg_shock.mach_downstream(m), 1e-13, "M2")
    assert_rel(got.pressure_ratio, pg_shock.pressure_ratio(m), 1e-13, "p2/p1")
    assert_rel(got.density_ratio, pg_shock.density_ratio(m), 1e-13, "rho2/rho1")
    assert_rel(got.temperature_ratio, pg_shock.temperature_ratio(m), 1e-13, "T2/T1")
    assert_rel(got.total_pressure_ratio, pg_shock.total_pressure_ratio(m), 1e-13, "p02/p01")


def test_isentropic_and_area_vs_pygasflow():
    # Oracle: pygasflow.isentropic (closed forms, and a scipy bisection for the area-ratio inverse).
    m = np.array([0.1, 0.5, 1.0, 2.0, 4.6, 8.0, 20.0])
    got = gd.isentropic(m)
    assert_rel(got.temperature_ratio, pg_isen.temperature_ratio(m), 1e-13, "T/T0")
    assert_rel(got.pressure_ratio, pg_isen.pressure_ratio(m), 1e-13, "p/p0")
    assert_rel(got.density_ratio, pg_isen.density_ratio(m), 1e-13, "rho/rho0")
    assert_rel(gd.area_ratio(m), pg_isen.critical_area_ratio(m), 1e-13, "A/A*")
    r = np.array([1.01, 1.5, 2.0, 6.35, 50.0, 500.0])
    assert_rel(gd.mach_from_area_ratio(r, True), pg_isen.m_from_critical_area_ratio(r, "super"), 1e-10, "sup")
    # pygasflow's bisection stops at xtol = 2e-12 (absolute), i.e. 2e-9 relative at its smallest M here.
    assert_rel(gd.mach_from_area_ratio(r, False), pg_isen.m_from_critical_area_ratio(r, "sub"), 4e-9, "sub")


def test_prandtl_meyer_vs_pygasflow():
    # Oracle: pygasflow.isentropic.prandtl_meyer_angle / m_from_prandtl_meyer_angle (degrees; bisection).
    m = np.array([1.0, 1.1, 2.0, 5.0, 8.0, 13.476, 20.0])
    assert_rel(np.degrees(gd.prandtl_meyer(m[1:])), pg_isen.prandtl_meyer_angle(m[1:]), 1e-13, "nu")
    nu_deg = np.array([0.5, 10.0, 26.38, 60.0, 95.0, 110.0])
    assert_rel(gd.mach_from_prandtl_meyer(np.radians(nu_deg)), pg_isen.m_from_prandtl_meyer_angle(nu_deg),
               1e-10, "M(nu)")  # fmt: skip


def test_rayleigh_vs_pygasflow():
    # Oracle: pygasflow.rayleigh critical ratios and its closed-form T0/T0* inverse.
    m = np.array([0.2, 0.5, 1.0, 2.0, 2.574, 5.7849, 10.0])
    got = gd.rayleigh(m)
    assert_rel(got.total_temperature_ratio, pg_ray.critical_total_temperature_ratio(m), 1e-13, "T0/T0*")
    assert_rel(got.temperature_ratio, pg_ray.critical_temperature_ratio(m), 1e-13, "T/T*")
    assert_rel(got.pressure_ratio, pg_ray.critical_pressure_ratio(m), 1e-13, "p/p*")
    assert_rel(got.density_ratio, pg_ray.critical_density_ratio(m), 1e-13, "rho/rho*")
    assert_rel(got.total_pressure_ratio, pg_ray.critical_total_pressure_ratio(m), 1e-13, "p0/p0*")
    r = np.array([0.5, 0.6, 0.8, 0.95, 0.999])
    sup = pg_ray.m_from_critical_total_temperature_ratio(r, flag="super")
    sub = pg_ray.m_from_critical_total_temperature_ratio(r, flag="sub")
    assert_rel(gd.mach_from_rayleigh_total_temperature_ratio(r, True), sup, 1e-10, "sup")
    assert_rel(gd.mach_from_rayleigh_total_temperature_ratio(r, False), sub, 1e-10, "sub")


# --- model notes §12 vectors (gamma = 1.4; freestream US76 26 km: T = 222.544 K, p = 2188.37 Pa) -----------
T_INF, P_INF = 222.544, 2188.37
R_NOTES = 287.05  # model notes §0 / §12 (ahv.constants.R_AIR = 287.0531 differs in the 6th digit)


def _bow():
    return gd.oblique_shock(8.0, math.radians(9.895))


def test_notes_bow_shock():
    # model notes §12 "Bow shock": theta = 9.895 deg -> beta = 15.4223 deg, M1 = 5.7849, p1 = 11,190.7 Pa
    # (5.1137 p_inf), T1 = 399.20 K, T_t1 = 3071.1 K.
    s = _bow()
    assert math.degrees(s.beta) == pytest.approx(15.4223, abs=5e-5)
    assert s.mach2 == pytest.approx(5.7849, abs=5e-5)
    assert s.pressure_ratio == pytest.approx(5.1137, abs=5e-5)
    assert s.pressure_ratio * P_INF == pytest.approx(11_190.7, abs=0.05)
    assert s.temperature_ratio * T_INF == pytest.approx(399.20, abs=5e-3)
    assert T_INF / gd.isentropic(8.0).temperature_ratio == pytest.approx(3071.1, abs=0.05)


def test_notes_cubic_roots():
    # model notes §2.1 / §12: M = 8, theta = 9.9 deg: sin^2(beta) = {0.003353, 0.070764, 0.998516}, the middle
    # one weak; beta = 15.427 deg. The other two roots via numpy on the same cubic (Anderson §4.3 form).
    m, th = 8.0, math.radians(9.9)
    s = gd.oblique_shock(m, th)
    assert math.sin(s.beta) ** 2 == pytest.approx(0.070764, abs=5e-7)
    assert math.degrees(s.beta) == pytest.approx(15.427, abs=5e-4)
    b = -(m**2 + 2) / m**2 - G * math.sin(th) ** 2
    c = (2 * m**2 + 1) / m**4 + ((G + 1) ** 2 / 4 + (G - 1) / m**2) * math.sin(th) ** 2
    d = -(math.cos(th) ** 2) / m**4
    roots = np.sort(np.roots([1.0, b, c, d]).real)
    np.testing.assert_allclose(roots, [0.003353, 0.070764, 0.998516], atol=5e-7)
    assert roots[1] == pytest.approx(math.sin(s.beta) ** 2, rel=1e-9)


def test_notes_upper_surface_expansion():
    # model notes §12 "Upper surface": expansion of 0.695 deg from M 8 -> M = 8.1721, p = 1905.58 Pa,
    # T = 213.92 K.
    e = gd.prandtl_meyer_expansion(8.0, math.radians(0.695))
    assert e.mach2 == pytest.approx(8.1721, abs=5e-5)
    assert e.pressure_ratio * P_INF == pytest.approx(1905.58, abs=5e-3)
    assert e.temperature_ratio * T_INF == pytest.approx(213.92, abs=5e-3)


def test_notes_elevator():
    # model notes §12 "Elevator", theta = 13.782 deg: lower side beta = 19.517 deg, p = 17,872 Pa; upper side
    # expansion M = 13.476, p = 67.28 Pa.
    th = math.radians(13.782)
    lower = gd.oblique_shock(8.0, th)
    assert math.degrees(lower.beta) == pytest.approx(19.517, abs=5e-4)
    assert lower.pressure_ratio * P_INF == pytest.approx(17_872, abs=0.5)
    upper = gd.prandtl_meyer_expansion(8.0, th)
    assert upper.mach2 == pytest.approx(13.476, abs=5e-4)
    assert upper.pressure_ratio * P_INF == pytest.approx(67.28, abs=5e-3)


def test_notes_nacelle_expansion():
    # model notes §12 "Nacelle": region 1 (from the bow shock) expanded by tau_1l = 6.2 deg -> M = 6.7518,
    # p = 4290.3 Pa.
    s = _bow()
    e = gd.prandtl_meyer_expansion(s.mach2, math.radians(6.2))
    assert e.mach2 == pytest.approx(6.7518, abs=5e-5)
    assert e.pressure_ratio * s.pressure_ratio * P_INF == pytest.approx(4290.3, abs=0.05)
    # From the printed (rounded) M1 = 5.7849 the same within the rounding of M1.
    assert gd.prandtl_meyer_expansion(5.7849, math.radians(6.2)).mach2 == pytest.approx(6.7518, abs=1e-4)


def test_notes_choking_ratio():
    # model notes §3.2 / §12: F(M) = M^2 (1 + (g-1)M^2/2)/(1 + g M^2)^2 = (T0/T0*) / (2(g+1));
    # F(1) = 1/(2(g+1)) = 0.208333; choking at T03/T02 = 1/(T0/T0*(M2)) = 1.8529 with M2 = M1 (A_d = 1).
    assert gd.rayleigh_total_temperature_ratio(1.0) / (2 * (G + 1)) == pytest.approx(0.208333, abs=5e-7)
    m1 = _bow().mach2
    assert 1.0 / gd.rayleigh_total_temperature_ratio(m1) == pytest.approx(1.8529, abs=5e-5)
    with pytest.raises(ThermalChokingError):
        gd.mach_from_rayleigh_total_temperature_ratio(gd.rayleigh_total_temperature_ratio(m1) * 1.8530)


def test_notes_combustor_and_nozzle():
    # model notes §12 "Combustor"/"Nozzle" (A_d = 1, H_f = 1.2e8, f_st = 0.0292, c_p = 1004.5, eta_c = 1):
    # Phi = 0.264: T03 = 3985.0 K, M3 = 2.5740, p3 = 52,111 Pa, T3 = 1713.9 K; A_n = 6.35: M_e = 4.5952,
    # p_e = 3067.1 Pa, T_e = 762.9 K, V_e = 2544.4 m/s. Phi = 0.2935: T03 = 4086.2 K, M3 = 2.4424,
    # p3 = 57,265 Pa.
    # Only the gas dynamics is under test: T02 = T_t1 (adiabatic shock; station 2 = station 1) and
    # T03 = T02 + Phi f_st H_f / (c_p (1 + Phi f_st)) (model notes §3.2). The printed T03 is rounded: p3 moves
    # by ~50 Pa/K, so the chain starts from the unrounded T03.
    s = _bow()
    m2, p2 = s.mach2, s.pressure_ratio * P_INF
    t02 = T_INF / gd.isentropic(8.0).temperature_ratio

    def station3(phi):
        f = phi * 0.0292
        t03 = t02 + f * 1.2e8 / (1004.5 * (1 + f))
        ratio = gd.rayleigh_total_temperature_ratio(m2) * t03 / t02  # F(M3) = F(M2) T03/T02
        m3 = gd.mach_from_rayleigh_total_temperature_ratio(ratio)
        # p3 = p2 (1 + g M2^2)/(1 + g M3^2) = p2 (p/p*)(M3) / (p/p*)(M2)
        return t03, m3, p2 * gd.rayleigh(m3).pressure_ratio / gd.rayleigh(m2).pressure_ratio

    t03, m3, p3 = station3(0.2935)
    assert (t03, m3, p3) == pytest.approx((4086.2, 2.4424, 57_265), abs=5e-5, rel=1e-5)
    t03, m3, p3 = station3(0.264)
    assert t03 == pytest.approx(3985.0, abs=0.05)
    assert m3 == pytest.approx(2.5740, abs=5e-5)
    assert p3 == pytest.approx(52_111, abs=0.5)
    assert t03 * gd.isentropic(m3).temperature_ratio == pytest.approx(1713.9, abs=0.05)
    me = gd.mach_from_area_ratio(6.35 * gd.area_ratio(m3))
    assert me == pytest.approx(4.5952, abs=5e-5)
    pe = p3 * gd.isentropic(me).pressure_ratio / gd.isentropic(m3).pressure_ratio
    assert pe == pytest.approx(3067.1, abs=0.05)
    te = t03 * gd.isentropic(me).temperature_ratio
    assert te == pytest.approx(762.9, abs=0.05)
    assert me * math.sqrt(G * R_NOTES * te) == pytest.approx(2544.4, abs=0.05)


# --- vectorised path == kernel path -------------------------------------------------------------------------
KERNEL_CASES = [
    (gd.oblique_shock_kernel, gd.oblique_shock,
     [np.array([1.5, 3.0, 8.0, 20.0]), np.array([0.1, 0.3, 0.17, 0.0])]),
    (gd.max_deflection_kernel, gd.max_deflection, [np.array([1.0, 1.5, 8.0, 50.0])]),
    (gd.prandtl_meyer_kernel, gd.prandtl_meyer, [np.array([1.0, 1.01, 2.0, 30.0])]),
    (gd.mach_from_prandtl_meyer_kernel, gd.mach_from_prandtl_meyer, [np.array([0.0, 1e-9, 0.5, 2.2])]),
    (gd.prandtl_meyer_expansion_kernel, gd.prandtl_meyer_expansion,
     [np.array([1.0, 2.0, 8.0, 5.78]), np.array([0.1, 0.0, 0.0121, 0.108])]),
    (gd.isentropic_kernel, gd.isentropic, [np.array([0.0, 0.5, 1.0, 8.0])]),
    (gd.area_ratio_kernel, gd.area_ratio, [np.array([0.1, 1.0, 2.57, 4.6])]),
    (gd.normal_shock_kernel, gd.normal_shock, [np.array([1.0, 1.5, 5.78, 20.0])]),
    (gd.rayleigh_kernel, gd.rayleigh, [np.array([0.3, 1.0, 2.57, 5.78])]),
    (gd.rayleigh_total_temperature_ratio_kernel, gd.rayleigh_total_temperature_ratio,
     [np.array([0.0, 1.0, 2.57, 5.78])]),
]  # fmt: skip


@pytest.mark.parametrize(("kernel", "public", "args"), KERNEL_CASES, ids=lambda x: getattr(x, "__name__", ""))
def test_vectorised_equals_kernel(kernel, public, args):
    # Oracle: the numba kernel called directly from Python; the array loop (a separate compilation that
    # inlines it) must agree within ulps.
    out = public(*args)
    cols = out if isinstance(out, tuple) else (out,)
    for i in range(args[0].size):
        res = kernel(*(float(a[i]) for a in args), G)
        assert res[-1] == 0
        assert_ulp(tuple(float(c[i]) for c in cols), res[:-1])
    scalar = public(*(float(a[1]) for a in args))  # scalar input gives floats
    assert all(type(v) is float for v in (scalar if isinstance(scalar, tuple) else (scalar,)))


@pytest.mark.parametrize("supersonic", [True, False])
def test_vectorised_equals_kernel_inverses(supersonic):
    r = np.array([1.0, 1.001, 2.0, 6.35, 1e3])
    got = gd.mach_from_area_ratio(r, supersonic)
    assert_ulp([gd.mach_from_area_ratio_kernel(float(x), supersonic, G)[0] for x in r], got)
    t = np.array([1.0, 0.999, 0.8, 0.6, 0.5])
    got = gd.mach_from_rayleigh_total_temperature_ratio(t, supersonic)
    kern = gd.mach_from_rayleigh_total_temperature_ratio_kernel
    assert_ulp([kern(float(x), supersonic, G)[0] for x in t], got)
    assert gd.mach_from_area_ratio(r.reshape(5, 1), supersonic).shape == (5, 1)


def test_kernels_return_status_not_raise():
    nan = float("nan")
    res = gd.oblique_shock_kernel(3.0, 1.0, G)
    assert res[-1] == errors.DETACHED and all(math.isnan(v) for v in res[:-1])
    assert gd.oblique_shock_kernel(3.0, -0.1, G)[-1] == errors.BELOW_RANGE
    assert gd.oblique_shock_kernel(nan, 0.1, G)[-1] == errors.NONFINITE
    assert gd.mach_from_rayleigh_total_temperature_ratio_kernel(1.1, True, G)[-1] == errors.CHOKED
    assert gd.mach_from_rayleigh_total_temperature_ratio_kernel(0.4, True, G)[-1] == errors.NO_SOLUTION
    assert gd.mach_from_area_ratio_kernel(0.5, True, G)[-1] == errors.NO_SOLUTION
    assert gd.mach_from_prandtl_meyer_kernel(3.0, G)[-1] == errors.ABOVE_RANGE
    assert gd.prandtl_meyer_expansion_kernel(8.0, 1.0, G)[-1] == errors.ABOVE_RANGE
    assert gd.isentropic_kernel(-1.0, G)[-1] == errors.BELOW_RANGE
    assert gd.normal_shock_kernel(2.0, 1.0)[-1] == errors.BELOW_RANGE  # gamma <= 1


# --- errors -------------------------------------------------------------------------------------------------
def test_oblique_shock_errors():
    tmax3 = gd.max_deflection(3.0)
    with pytest.raises(DetachedShockError, match=r"theta=0\.6 rad exceeds the maximum deflection "
                       rf"theta_max={tmax3:.10g} rad for mach=3 \(detached shock\)"):  # fmt: skip
        gd.oblique_shock(3.0, 0.6)
    with pytest.raises(DetachedShockError, match=r"theta=1\.6 rad"):
        gd.oblique_shock(3.0, 1.6)  # beyond pi/2 as well
    with pytest.raises(DetachedShockError, match=r"theta_max=0 rad for mach=1 "):
        gd.oblique_shock(1.0, 1e-6)
    with pytest.raises(EnvelopeError, match=r"mach=0\.8 must be >= 1"):
        gd.oblique_shock(0.8, 0.1)
    with pytest.raises(EnvelopeError, match=r"theta=-0\.1 rad must be >= 0 .*prandtl_meyer_expansion"):
        gd.oblique_shock(3.0, -0.1)
    with pytest.raises(NonFiniteInputError, match=r"mach=nan"):
        gd.oblique_shock(float("nan"), 0.1)
    with pytest.raises(NonFiniteInputError, match=r"theta=inf"):
        gd.oblique_shock(3.0, float("inf"))
    # one bad element of an array raises, and names the element
    with pytest.raises(DetachedShockError, match=r"theta=0\.7 rad .*mach=3 .*\(element 2 of 3\)"):
        gd.oblique_shock([3.0, 3.0, 3.0], [0.1, 0.2, 0.7])
    with pytest.raises(EnvelopeError, match=r"too large"):
        gd.oblique_shock(1e200, 0.1)
    # the family and the built-in can both be caught
    assert issubclass(DetachedShockError, AhvError) and issubclass(DetachedShockError, ValueError)


def test_prandtl_meyer_errors():
    numax = gd.max_prandtl_meyer()
    with pytest.raises(EnvelopeError, match=r"mach=0\.9 must be >= 1"):
        gd.prandtl_meyer(np.array([2.0, 0.9]))
    with pytest.raises(NonFiniteInputError, match=r"mach=nan must be finite"):
        gd.prandtl_meyer(float("nan"))
    with pytest.raises(EnvelopeError, match=r"nu=-0\.1 rad must be >= 0 \(valid range \[0, 2\.27685"):
        gd.mach_from_prandtl_meyer(-0.1)
    with pytest.raises(EnvelopeError, match=rf"nu=2\.5 rad must be < nu_max={numax:.10g} rad"):
        gd.mach_from_prandtl_meyer([0.1, 2.5])
    with pytest.raises(NonFiniteInputError, match=r"nu=inf"):
        gd.mach_from_prandtl_meyer(float("inf"))
    lim = numax - gd.prandtl_meyer(8.0)
    with pytest.raises(EnvelopeError, match=rf"dtheta=1\.5 rad must be < nu_max - nu\(mach1\)={lim:.10g} rad "
                       r"for mach1=8 \(expansion to vacuum\)"):  # fmt: skip
        gd.prandtl_meyer_expansion(8.0, 1.5)
    with pytest.raises(EnvelopeError, match=r"dtheta=-0\.1 rad must be >= 0 .*oblique_shock"):
        gd.prandtl_meyer_expansion(8.0, -0.1)
    with pytest.raises(EnvelopeError, match=r"mach1=0\.5 must be >= 1"):
        gd.prandtl_meyer_expansion(0.5, 0.1)
    with pytest.raises(NonFiniteInputError, match=r"dtheta=nan"):
        gd.prandtl_meyer_expansion(8.0, float("nan"))


def test_isentropic_area_normal_errors():
    with pytest.raises(EnvelopeError, match=r"mach=-0\.5 must be >= 0"):
        gd.isentropic(-0.5)
    with pytest.raises(EnvelopeError, match=r"mach=0 must be > 0"):
        gd.area_ratio(np.array([1.0, 0.0]))
    with pytest.raises(EnvelopeError, match=r"too large: A/A\* overflows"):
        gd.area_ratio(1e70)
    with pytest.raises(EnvelopeError, match=r"ratio=0\.9 must be >= 1 \(A/A\* has its minimum 1 at M = 1\)"):
        gd.mach_from_area_ratio(0.9)
    with pytest.raises(NonFiniteInputError, match=r"ratio=nan must be finite"):
        gd.mach_from_area_ratio(float("nan"), supersonic=False)
    with pytest.raises(EnvelopeError, match=r"mach=0\.99 must be >= 1 for a normal shock"):
        gd.normal_shock([2.0, 0.99])
    with pytest.raises(NonFiniteInputError, match=r"mach=-inf must be finite"):
        gd.normal_shock(float("-inf"))
    with pytest.raises(EnvelopeError, match=r"mach=0\.5 must be >= 1"):
        gd.max_deflection(0.5)
    with pytest.raises(EnvelopeError, match=r"gamma=1 must be > 1"):
        gd.isentropic(2.0, gamma=1.0)
    with pytest.raises(NonFiniteInputError, match=r"gamma=nan must be finite"):
        gd.oblique_shock(2.0, 0.1, gamma=float("nan"))


def test_rayleigh_errors():
    r_inf = f"{(G * G - 1) / (G * G):.10g}"
    msg = r"ratio=1\.2 exceeds 1: heat addition beyond thermal choking; "
    msg += rf"T0/T0\* must lie in \({r_inf}, 1\] on the supersonic branch"
    with pytest.raises(ThermalChokingError, match=msg):
        gd.mach_from_rayleigh_total_temperature_ratio(1.2)
    with pytest.raises(ThermalChokingError, match=r"ratio=1\.0001 .*\[0, 1\] on the subsonic branch"):
        gd.mach_from_rayleigh_total_temperature_ratio([0.5, 1.0001], supersonic=False)
    with pytest.raises(EnvelopeError, match=rf"ratio=0\.3 is at or below the M -> infinity limit .*={r_inf}"):
        gd.mach_from_rayleigh_total_temperature_ratio(0.3)
    with pytest.raises(EnvelopeError, match=r"ratio=-0\.1 must be >= 0; T0/T0\* must lie in \[0, 1\]"):
        gd.mach_from_rayleigh_total_temperature_ratio(-0.1, supersonic=False)
    with pytest.raises(NonFiniteInputError, match=r"ratio=nan must be finite"):
        gd.mach_from_rayleigh_total_temperature_ratio(float("nan"))
    with pytest.raises(EnvelopeError, match=r"mach=0 must be > 0"):
        gd.rayleigh(0.0)
    with pytest.raises(EnvelopeError, match=r"mach=-1 must be >= 0"):
        gd.rayleigh_total_temperature_ratio(-1.0)
    assert not issubclass(ThermalChokingError, DetachedShockError)


# --- properties ---------------------------------------------------------------------------------------------
@settings(max_examples=300, deadline=None)
@given(st.floats(1.0, 30.0))
def test_prandtl_meyer_round_trip(m):
    # Property: mach_from_prandtl_meyer inverts prandtl_meyer to rounding over M in [1, 30].
    assert gd.mach_from_prandtl_meyer(gd.prandtl_meyer(m)) == pytest.approx(m, rel=1e-14)


@settings(max_examples=200, deadline=None)
@given(st.floats(1.05, 25.0), st.floats(0.0, 1.0), st.floats(0.0, 1.0))
def test_oblique_shock_monotonic_in_theta(m, f1, f2):
    # Property: beta, p2/p1, T2/T1 increase and M2, p02/p01 decrease with theta on the weak branch (to a few
    # ulp: the closed form is not monotonic in the last bit).
    lo, hi = sorted((f1, f2))
    tmax = gd.max_deflection(m)
    a, b = gd.oblique_shock(m, lo * tmax), gd.oblique_shock(m, hi * tmax)
    up = 1 + 8 * EPS
    assert a.beta <= b.beta * up and a.pressure_ratio <= b.pressure_ratio * up
    assert a.temperature_ratio <= b.temperature_ratio * up and a.density_ratio <= b.density_ratio * up
    assert a.mach2 * up >= b.mach2 and a.total_pressure_ratio * up >= b.total_pressure_ratio


@settings(max_examples=200, deadline=None)
@given(st.floats(1.0, 1e4), st.booleans())
def test_area_and_rayleigh_round_trip(r, supersonic):
    # Property: the inverses return a Mach number whose forward value reproduces the input.
    m = gd.mach_from_area_ratio(r, supersonic)
    assert (m >= 1.0) == supersonic or m == 1.0
    assert gd.area_ratio(m) == pytest.approx(r, rel=1e-14)


def test_mach_wave_limits_continuous():
    # theta = 0 is the Mach wave; theta -> 0+ tends to it continuously.
    for m in (1.0, 1.5, 8.0):
        s0 = gd.oblique_shock(m, 0.0)
        assert s0 == (math.asin(1 / m), 1.0, 1.0, 1.0, m, 1.0)
        s = gd.oblique_shock(m, 1e-12) if m > 1 else s0
        assert s.beta == pytest.approx(s0.beta, rel=1e-9)
        assert s.pressure_ratio == pytest.approx(1.0, rel=1e-9)
        assert s.mach2 == pytest.approx(m, rel=1e-9)
