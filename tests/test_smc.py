"""Tests of the sliding-mode building blocks (paper Section 3, Eq. (7)-(32); Tables 3-4).

Closed-loop checks use a scalar test system of the paper's form Eq. (6),

    x' = f(x) + g(x) u + d(t),  f = -x + sin x,  g = 2 + cos x (>= 1),  d = 0.3 sin 2t,

so ``|d| <= D1 = 0.3`` and ``|d'| <= D2 = 0.6``, tracking ``x_c = 0.5 sin t`` from ``x(0) = 1.5`` (so
``sigma(0) = e(0) = 1.5``). The gains are chosen for this system (not the AHV ones) and stated in
``SCALAR_GAINS`` / ``ESTIMATION_GAINS`` / ``ADAPTIVE_GAINS``. The loop is integrated by a fixed-step RK4
at dt = 1e-4 s written here (the sig^gamma terms with gamma < 1 are not Lipschitz at 0, which defeats
adaptive step control); the RK4 integrator itself is checked against scipy ``solve_ivp`` (DOP853, tight
tolerance) over the smooth part of the reaching phase.
"""

from __future__ import annotations

import dataclasses
import math

import mpmath
import numba
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from scipy.integrate import quad, solve_ivp

from ahv.control import (
    ALPHA_GAINS,
    GAIN_FIELDS,
    PITCH_GAINS,
    VELOCITY_GAINS,
    SlidingGains,
    gain_adaptation_rate,
    ptsmc_control,
    reaching_law,
    reaching_time,
    sig,
    sliding_time_bound,
    surface,
    surface_rate,
    tsmc_control,
    uncertainty_estimate_rate,
)
from ahv.errors import ConfigError

# --- sig^gamma (paper Eq. (8)) -----------------------------------------------------------------------------
finite_x = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
exponents = st.floats(0.05, 3.0)


@given(finite_x, exponents)
def test_sig_matches_direct_formula(x, gamma):
    """sig^gamma(x) = |x|^gamma sgn(x), paper Eq. (8), including negative x."""
    expected = float(np.sign(x) * np.abs(x) ** gamma)
    assert sig(x, gamma) == pytest.approx(expected, rel=1e-14, abs=0.0)


@pytest.mark.parametrize(
    ("x", "gamma", "expected"),
    [(-8.0, 1.0 / 3.0, -2.0), (-4.0, 0.5, -2.0), (9.0, 0.5, 3.0), (-2.0, 2.0, -4.0), (-3.0, 1.0, -3.0)],
)
def test_sig_values(x, gamma, expected):
    assert sig(x, gamma) == pytest.approx(expected, rel=1e-15)


@given(finite_x, exponents)
def test_sig_is_odd_and_sign_preserving(x, gamma):
    """Odd symmetry, and x sig^gamma(x) = |x|^(gamma+1) >= 0 (the identity behind paper Eq. (13), (26))."""
    assert sig(-x, gamma) == -sig(x, gamma)
    assert x * sig(x, gamma) == pytest.approx(abs(x) ** (gamma + 1.0), rel=1e-12)


@given(st.floats(1e-300, 1e-2), st.floats(0.05, 1.0))
def test_sig_continuous_at_zero(delta, gamma):
    """sig(0) = 0 and |sig(x) - sig(0)| <= delta^gamma for |x| <= delta (-> 0 as delta -> 0)."""
    assert sig(0.0, gamma) == 0.0
    assert sig(-0.0, gamma) == 0.0
    for x in (delta, -delta, 0.5 * delta, -0.25 * delta):
        assert abs(sig(x, gamma) - sig(0.0, gamma)) <= delta**gamma * (1.0 + 1e-15)


def test_sig_edge_cases():
    assert sig(0.0, 0.0) == 0.0  # sgn(0) = 0: the eta -> 0 limit of Eq. (16) is Eq. (15)
    assert sig(-5.0, 0.0) == -1.0
    assert math.isnan(sig(0.0, -0.5))
    assert math.isnan(sig(math.nan, 0.5))


# --- algebraic building blocks -----------------------------------------------------------------------------
def test_surface_rate_reaching_law_and_adaptive_laws():
    e, k1, g1, k2, g2 = -0.7, 1.3, 1.4, 0.6, 0.3
    assert surface_rate(e, k1, g1, k2, g2) == pytest.approx(
        -(k1 * 0.7**g1 + k2 * 0.7**g2), rel=1e-15
    )  # Eq. (7) integrand
    assert surface(0.25, -0.1) == pytest.approx(0.15)  # Eq. (7)
    assert reaching_law(-0.49, 2.0, 3.0, 0.5) == pytest.approx(0.98 + 3.0 * 0.7, rel=1e-15)  # Eq. (16)
    assert uncertainty_estimate_rate(-0.2, 10.0) == pytest.approx(-2.0)  # Eq. (20)
    assert gain_adaptation_rate(-0.2, 55.0) == pytest.approx(11.0)  # Eq. (23)
    assert gain_adaptation_rate(0.2, 55.0) == gain_adaptation_rate(-0.2, 55.0)


def test_control_laws_make_surface_follow_reaching_law():
    """With u of Eq. (19)/(21)/(22), Eq. (18) gives sigma' = reaching law + (d - d_hat)."""
    f, g, xc_dot, e, sigma = 0.8, -1.7, 0.3, -0.4, 0.2
    k1, g1, k2, g2, l1, l2, eta = 1.0, 1.5, 1.0, 0.5, 2.0, 1.0, 0.5
    d, d_hat = 0.13, 0.05
    u = tsmc_control(f, g, xc_dot, e, sigma, k1, g1, k2, g2, l1, l2, eta, d_hat)
    sigma_dot = f + g * u + d - xc_dot + surface_rate(e, k1, g1, k2, g2)  # Eq. (18)
    assert sigma_dot == pytest.approx(reaching_law(sigma, l1, l2, eta) + d - d_hat, rel=1e-13)
    u_p = ptsmc_control(f, g, xc_dot, e, sigma, k1, g1, k2, g2, l1, 3.0, eta)  # Eq. (22)
    assert u_p == tsmc_control(f, g, xc_dot, e, sigma, k1, g1, k2, g2, l1, 3.0, eta, 0.0)


def test_control_laws_nan_for_singular_g():
    args = (0.0, 0.0, 0.0, 0.1, 0.1, 1.0, 1.5, 1.0, 0.5, 1.0, 1.0, 0.5)
    assert math.isnan(tsmc_control(1.0, 0.0, *args[2:], 0.0))
    assert math.isnan(tsmc_control(1.0, 1e-300, *args[2:], 0.0))
    assert math.isnan(ptsmc_control(1.0, -1e-13, *args[2:]))
    assert math.isnan(ptsmc_control(1.0, math.nan, *args[2:]))


def test_reaching_time_closed_form_and_limits():
    """Eq. (17) (corrected ratio l1/l2, see smc.reaching_time) and its limits."""
    s0, l1, l2, eta = 1.5, 2.0, 1.0, 0.5
    assert reaching_time(s0, l1, l2, eta) == pytest.approx(math.log(1 + 2.0 * 1.5**0.5), rel=1e-15)
    assert reaching_time(-s0, l1, l2, eta) == reaching_time(s0, l1, l2, eta)
    assert reaching_time(0.0, l1, l2, eta) == 0.0
    assert reaching_time(s0, l1, 0.0, eta) == math.inf
    # l1 -> 0: the pure power law reaches in |s0|^(1-eta) / (l2 (1-eta))
    assert reaching_time(s0, 1e-9, l2, eta) == pytest.approx(reaching_time(s0, 0.0, l2, eta), rel=1e-8)
    assert reaching_time(s0, 0.0, l2, eta) == pytest.approx(2.0 * 1.5**0.5, rel=1e-15)
    for bad in ((s0, -1.0, l2, eta), (s0, l1, -1.0, eta), (s0, l1, l2, 1.0), (math.nan, l1, l2, eta)):
        assert math.isnan(reaching_time(*bad))


@pytest.mark.parametrize(
    ("s0", "l1", "l2", "eta"),
    [(1.5, 2.0, 1.0, 0.5), (0.3, 0.3, 4.5, 0.75), (0.3, 1.0, 0.01, 0.75), (10.0, 0.1, 0.1, 0.5)],
)
def test_reaching_time_matches_quadrature_of_reaching_law(s0, l1, l2, eta):
    """T = int_0^|s0| ds / (l1 s + l2 s^eta), the exact solution time of Eq. (16) (mpmath tanh-sinh)."""
    with mpmath.workdps(30):
        exact = mpmath.quad(lambda s: 1 / (l1 * s + l2 * s**eta), [0, 1e-12, 1e-6, 1e-3, s0])
    assert reaching_time(s0, l1, l2, eta) == pytest.approx(float(exact), rel=1e-9)


def test_sliding_time_bound_closed_form():
    """Eq. (12)/(14): T <= |e0|^(1-gamma2) / ((1-gamma2) k2); it bounds the exact time of Eq. (10)."""
    assert sliding_time_bound(-0.25, 2.0, 0.5) == pytest.approx(0.5, rel=1e-15)
    assert sliding_time_bound(0.0, 2.0, 0.5) == 0.0
    assert sliding_time_bound(1.0, 0.0, 0.5) == math.inf
    assert math.isnan(sliding_time_bound(1.0, -1.0, 0.5))
    assert math.isnan(sliding_time_bound(1.0, 1.0, 1.0))
    k1, g1, k2, g2 = 1.0, 1.5, 1.0, 0.5
    for e0 in (1e-3, 0.1, 1.0, 30.0):
        exact, _ = quad(lambda s: 1.0 / (k1 * s**g1 + k2 * s**g2), 0.0, e0, limit=200)
        assert exact <= sliding_time_bound(e0, k2, g2)
        # k1 = 0 makes the bound exact
        exact0, _ = quad(lambda s: 1.0 / (k2 * s**g2), 0.0, e0, limit=200)
        assert exact0 == pytest.approx(sliding_time_bound(e0, k2, g2), rel=1e-8)


# --- closed loop on the scalar test system -----------------------------------------------------------------
DT = 1e-4  # RK4 step [s]
X0 = 1.5  # initial state; x_c(0) = 0, so e(0) = sigma(0) = 1.5
D1, D2 = 0.3, 0.6  # bounds of |d| and |d'|

# Ideal TSMC, Eq. (19): surface k1 sig^1.5 + k2 sig^0.5, reaching law 2 sigma + 1 sig^0.5 (l1 != l2 so the
# printed and the corrected Eq. (17) differ by a factor 2.6: 1.238 s vs 0.478 s).
SCALAR_GAINS = SlidingGains(k1=1.0, gamma1=1.5, k2=1.0, gamma2=0.5, l1=2.0, l2=1.0, eta=0.5)
# Uncertainty estimation, Eq. (20)-(21): lambda = 100 /s^2 with l1 = 5 /s gives the linearised sigma loop
# s^2 + l1 s + lambda (omega = 10 rad/s, zeta = 0.25), well above the 2 rad/s disturbance; a small l2 = 0.5
# because the l2 sig^eta(sigma) term is what d_hat does not learn (sigma' = -l1 sigma - l2 sig^eta - d_tilde).
ESTIMATION_GAINS = SlidingGains(k1=1.0, gamma1=1.5, k2=1.0, gamma2=0.5, l1=5.0, l2=0.5, eta=0.5, lam=100.0)
# Parameter adaptive, Eq. (22)-(23): l2_hat(0) = 0.1 < D1, mu = 20.
ADAPTIVE_GAINS = SlidingGains(k1=1.0, gamma1=1.5, k2=1.0, gamma2=0.5, l1=2.0, l2=0.1, eta=0.5, mu=20.0)

IDEAL, ESTIMATION, ADAPTIVE = 0, 1, 2


@numba.njit
def _plant(x):
    return -x + math.sin(x), 2.0 + math.cos(x)


@numba.njit
def _disturbance(t):
    return 0.3 * math.sin(2.0 * t)


@numba.njit
def _reference(t):
    return 0.5 * math.sin(t), 0.5 * math.cos(t)


@numba.njit
def _control(mode, t, y, p):
    """Control u and the state derivative of y = [x, integral, d_hat, l2_hat]; p = SlidingGains.to_array()."""
    k1, g1, k2, g2, l1, l2, eta, lam, mu = p[0], p[1], p[2], p[3], p[4], p[5], p[6], p[7], p[8]
    x, integral, d_hat, l2_hat = y[0], y[1], y[2], y[3]
    f, g = _plant(x)
    xc, xc_dot = _reference(t)
    d = _disturbance(t)
    e = x - xc
    sigma = surface(e, integral)
    if mode == IDEAL:  # Eq. (19) with the true d
        u = tsmc_control(f, g, xc_dot, e, sigma, k1, g1, k2, g2, l1, l2, eta, d)
    elif mode == ESTIMATION:  # Eq. (21) with d_hat of Eq. (20)
        u = tsmc_control(f, g, xc_dot, e, sigma, k1, g1, k2, g2, l1, l2, eta, d_hat)
    else:  # Eq. (22) with l2_hat of Eq. (23)
        u = ptsmc_control(f, g, xc_dot, e, sigma, k1, g1, k2, g2, l1, l2_hat, eta)
    dy = np.empty(4)
    dy[0] = f + g * u + d  # Eq. (6)
    dy[1] = surface_rate(e, k1, g1, k2, g2)  # Eq. (7)
    dy[2] = uncertainty_estimate_rate(sigma, lam) if mode == ESTIMATION else 0.0
    dy[3] = gain_adaptation_rate(sigma, mu) if mode == ADAPTIVE else 0.0
    return u, dy


@numba.njit
def _simulate(mode, p, x0, t_end, dt):
    """Fixed-step RK4; returns t, and columns [x, integral, d_hat, l2_hat, e, sigma, d, u] at every step."""
    n = int(round(t_end / dt))
    t = np.empty(n + 1)
    out = np.empty((n + 1, 8))
    y = np.array([x0, 0.0, 0.0, p[5]])
    for i in range(n + 1):
        ti = i * dt
        u, k_1 = _control(mode, ti, y, p)
        xc, _ = _reference(ti)
        t[i] = ti
        out[i, :4] = y
        out[i, 4] = y[0] - xc
        out[i, 5] = y[0] - xc + y[1]
        out[i, 6] = _disturbance(ti)
        out[i, 7] = u
        if i == n:
            break
        _, k_2 = _control(mode, ti + 0.5 * dt, y + 0.5 * dt * k_1, p)
        _, k_3 = _control(mode, ti + 0.5 * dt, y + 0.5 * dt * k_2, p)
        _, k_4 = _control(mode, ti + dt, y + dt * k_3, p)
        y = y + dt / 6.0 * (k_1 + 2.0 * k_2 + 2.0 * k_3 + k_4)
    return t, out


def _first_time(t, mask):
    idx = np.flatnonzero(mask)
    assert idx.size, "threshold never reached"
    return float(t[idx[0]]), int(idx[0])


def test_rk4_loop_matches_solve_ivp_in_reaching_phase():
    """The test integrator vs scipy DOP853 (rtol 1e-11) while sigma and e are far from 0 (smooth RHS)."""
    p = SCALAR_GAINS.to_array()
    t_end = 0.3  # sigma(0.3) = 0.60, e(0.3) = 0.16 (e crosses 0 at t = 0.38 s): sig^gamma stays smooth
    t, out = _simulate(IDEAL, p, X0, t_end, DT)
    ref = solve_ivp(
        lambda ti, y: _control(IDEAL, ti, y, p)[1], (0.0, t_end), [X0, 0.0, 0.0, p[5]],
        method="DOP853", rtol=1e-11, atol=1e-13,
    )  # fmt: skip
    assert ref.success
    assert out[-1, 5] > 0.5 and out[-1, 4] > 0.1
    np.testing.assert_allclose(out[-1, :2], ref.y[:2, -1], rtol=0, atol=1e-10)


@pytest.fixture(scope="module")
def ideal_run():
    return _simulate(IDEAL, SCALAR_GAINS.to_array(), X0, 6.0, DT)


def test_ideal_tsmc_reaching_time_eq17(ideal_run):
    """Eq. (19) with the true d: sigma follows Eq. (16) and crosses eps at T(sigma0) - T(eps) (Eq. (17)).

    Eq. (17) (corrected) gives the time to reach sigma = 0 exactly; the time from sigma0 down to a small
    threshold eps is then T(sigma0) - T(eps), which the simulation must match to a few steps. The formula
    as printed in the paper (ratio l2/l1) is off by far more than that.
    """
    t, out = ideal_run
    gains = SCALAR_GAINS
    sigma0 = out[0, 5]
    assert sigma0 == pytest.approx(X0)
    t_reach = reaching_time(sigma0, gains.l1, gains.l2, gains.eta)  # ln(1 + 2 sqrt(1.5)) = 1.2382 s
    eps = 1e-6
    t_eps, _ = _first_time(t, np.abs(out[:, 5]) <= eps)
    predicted = t_reach - reaching_time(eps, gains.l1, gains.l2, gains.eta)
    assert abs(t_eps - predicted) <= 3 * DT, (t_eps, predicted, t_reach)
    assert t_eps <= 1.05 * t_reach + 3 * DT
    printed = math.log1p(gains.l2 / gains.l1 * sigma0 ** (1 - gains.eta)) / (gains.l1 * (1 - gains.eta))
    assert abs(t_eps - printed) > 0.5  # the paper's printed Eq. (17) (0.4777 s) is not the reaching time
    # and sigma stays on the surface afterwards (RK4 chatter of the non-Lipschitz term is ~ (l2 dt)^2)
    i_eps = np.searchsorted(t, t_eps)
    assert np.max(np.abs(out[i_eps:, 5])) <= eps


def test_ideal_tsmc_sliding_phase_eq12_14(ideal_run):
    """After the reaching instant t_r, e obeys Eq. (10) and vanishes within Eq. (12)/(14) from e(t_r)."""
    t, out = ideal_run
    g = SCALAR_GAINS
    t_r, i_r = _first_time(t, np.abs(out[:, 5]) <= 1e-6)
    e_r = out[i_r, 4]
    bound = sliding_time_bound(e_r, g.k2, g.gamma2)
    # exact time of Eq. (10) from e_r (quadrature), which Eq. (14) bounds from above since k1 > 0
    exact, _ = quad(lambda s: 1.0 / (g.k1 * s**g.gamma1 + g.k2 * s**g.gamma2), 0.0, abs(e_r), limit=200)
    e_tol = 1e-5
    t_conv, i_conv = _first_time(t[i_r:], np.abs(out[i_r:, 4]) <= e_tol)
    measured = t_conv - t_r
    assert measured <= 1.05 * bound + 3 * DT, (measured, bound)
    # the last e_tol of the way takes at most the Eq. (14) time from e_tol (2 sqrt(e_tol) = 6.3 ms)
    assert exact - sliding_time_bound(e_tol, g.k2, g.gamma2) - 0.01 <= measured <= exact + 0.01
    assert np.max(np.abs(out[i_r + i_conv :, 4])) <= e_tol  # stays converged


@pytest.fixture(scope="module")
def estimation_run():
    return _simulate(ESTIMATION, ESTIMATION_GAINS.to_array(), X0, 20.0, DT)


def test_uncertainty_estimation_eq20_21(estimation_run):
    """Eq. (21) + (20): sigma enters and stays in a small neighbourhood of 0; d_hat tracks d."""
    t, out = estimation_run
    g = ESTIMATION_GAINS
    settle = t >= 5.0
    sigma, e, d_hat, d = out[settle, 5], out[settle, 4], out[settle, 2], out[settle, 6]
    d_tilde = d_hat - d
    # Linear estimate of the forced response sigma = d'/(s^2 + l1 s + lambda) at 2 rad/s: 0.6/96.5 = 0.0062
    # (measured 0.0062); the extra l2 sig^eta damping only shrinks it.
    assert np.max(np.abs(sigma)) < 0.008
    assert np.max(np.abs(d_tilde)) < D1 / 3.0
    assert np.corrcoef(d_hat, d)[0, 1] > 0.95
    assert np.max(np.abs(e)) < 1e-3
    # Eq. (24) with kappa = max |d_tilde d'| / lambda, measured a posteriori
    d_dot = D2 * np.cos(2.0 * t[settle])
    kappa = np.max(np.abs(d_tilde * d_dot)) / g.lam
    region = min((kappa / g.l2) ** (1 / (g.eta + 1)), (kappa / g.l1) ** 0.5)
    assert np.max(np.abs(sigma)) <= region


@pytest.fixture(scope="module")
def adaptive_run():
    return _simulate(ADAPTIVE, ADAPTIVE_GAINS.to_array(), X0, 20.0, DT)


def test_parameter_adaptive_eq22_23(adaptive_run):
    """Eq. (22) + (23): sigma to a neighbourhood of 0, l2_hat non-decreasing and bounded, e converges."""
    t, out = adaptive_run
    l2_hat, sigma, e = out[:, 3], out[:, 5], out[:, 4]
    assert l2_hat[0] == ADAPTIVE_GAINS.l2
    assert np.all(np.diff(l2_hat) >= 0.0)  # mu |sigma| >= 0
    # l2_hat(T) - l2_hat(0) = mu int |sigma| dt (Eq. (23)); measured 0.1 -> 5.57 at 5 s -> 5.98 at 20 s
    integral = np.sum(0.5 * (np.abs(sigma[1:]) + np.abs(sigma[:-1])) * np.diff(t))
    assert l2_hat[-1] - l2_hat[0] == pytest.approx(ADAPTIVE_GAINS.mu * integral, rel=1e-6)
    assert np.all(np.isfinite(l2_hat))
    assert l2_hat[-1] < 10.0  # bounded on the horizon
    # Eq. (23) has no leakage: the disturbance keeps |sigma| > 0, so l2_hat drifts up without end, but the
    # drift slows as l2_hat grows (|sigma| ~ (D1 / l2_hat)^(1/eta))
    growth_early = l2_hat[np.searchsorted(t, 10.0)] - l2_hat[np.searchsorted(t, 5.0)]
    growth_late = l2_hat[-1] - l2_hat[np.searchsorted(t, 15.0)]
    assert 0.0 < growth_late <= growth_early
    settle = t >= 5.0
    assert np.max(np.abs(sigma[settle])) < 0.004  # measured 0.0028
    assert np.max(np.abs(e[settle])) < 1e-4  # measured 3.2e-5
    assert np.max(np.abs(e[t >= 15.0])) <= np.max(np.abs(e[(t >= 5.0) & (t < 10.0)]))


# --- gains -------------------------------------------------------------------------------------------------
GOOD = dict(k1=1.0, gamma1=1.5, k2=1.0, gamma2=0.5, l1=2.0, l2=1.0, eta=0.5, lam=0.0, mu=0.0)


@pytest.mark.parametrize(
    ("field", "value", "valid"),
    [
        ("k1", 0.0, "(0, inf)"),
        ("k1", -1.0, "(0, inf)"),
        ("k2", 0.0, "(0, inf)"),
        ("gamma1", 0.99, "[1, inf)"),
        ("gamma2", 1.2, "(0, 1)"),
        ("gamma2", 1.0, "(0, 1)"),
        ("gamma2", 0.0, "(0, 1)"),
        ("l1", 0.0, "(0, inf)"),
        ("l2", -0.1, "[0, inf)"),
        ("eta", 1.0, "(0, 1)"),
        ("eta", 0.0, "(0, 1)"),
        ("lam", -1.0, "[0, inf)"),
        ("mu", -55.0, "[0, inf)"),
        ("k1", math.nan, "(0, inf)"),
        ("l2", math.inf, "[0, inf)"),
    ],
)
def test_gains_range_violation_raises(field, value, valid):
    with pytest.raises(ConfigError) as info:
        SlidingGains(**{**GOOD, field: value})
    msg = str(info.value)
    assert f"SlidingGains.{field}" in msg
    assert valid in msg
    assert (f"{value:.10g}" if math.isfinite(value) else str(value)) in msg


@pytest.mark.parametrize("value", ["1.0", None, True])
def test_gains_type_violation_raises(value):
    with pytest.raises(ConfigError, match=r"SlidingGains\.k1 must be a real number"):
        SlidingGains(**{**GOOD, "k1": value})


def test_gains_frozen_coerced_and_replace_validates():
    g = SlidingGains(**{**GOOD, "k1": 2})
    assert isinstance(g.k1, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        g.k1 = 3.0
    with pytest.raises(ConfigError, match="eta"):
        dataclasses.replace(g, eta=1.5)
    arr = g.to_array()
    assert arr.dtype == np.float64 and arr.shape == (9,)
    assert arr.tolist() == [getattr(g, name) for name in GAIN_FIELDS]


def test_paper_gain_tables():
    """Paper Table 3 (alpha loop) and Table 4 (velocity and pitch-rate loops)."""
    a = ALPHA_GAINS
    assert (a.k1, a.k2, a.gamma1, a.gamma2, a.l1, a.eta, a.mu) == (0.001, 0.001, 1.01, 0.65, 1.0, 0.75, 55.0)
    assert a.lam == 0.0 and a.l2 == 0.0  # l_alpha2 is adaptive (Eq. (40)); l2_hat(0) = 0 is our choice
    v = VELOCITY_GAINS
    assert (v.k1, v.k2, v.gamma1, v.gamma2, v.l1, v.l2, v.eta) == (0.0001, 0.005, 1.001, 0.2, 0.1, 0.1, 0.5)
    assert v.lam == 0.0 and v.mu == 0.0
    q = PITCH_GAINS
    assert (q.k1, q.k2, q.gamma1, q.gamma2, q.l1, q.l2, q.eta, q.lam) == (
        0.5,
        0.25,
        1.6,
        0.85,
        0.3,
        4.5,
        0.95,
        10.0,
    )
    assert q.mu == 0.0
    for gains in (a, v, q):
        assert SlidingGains(**dataclasses.asdict(gains)) == gains


def test_adaptive_overshoots_less_than_estimation(estimation_run, adaptive_run):
    """Paper Section 5 / Fig. 2 (qualitative): the estimate's integral action (Eq. (20)) overshoots more
    than the parameter-adaptive law (Eq. (23)). Measured here: min e = -0.73 vs -0.26 (from e(0) = 1.5)."""
    e_est = estimation_run[1][:, 4]
    e_ada = adaptive_run[1][:, 4]
    assert -np.min(e_est) > 2.0 * -np.min(e_ada) > 0.0
