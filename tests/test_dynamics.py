"""Equations of motion and actuators: printed-equation residuals, model reductions, analytic responses."""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ahv.atmosphere import us1976
from ahv.dynamics import DynamicModel, DynamicsOptions, S
from ahv.dynamics.actuators import ActuatorParams, actuator_rhs_kernel
from ahv.dynamics.eom import DP, design_forces_at, forces_at
from ahv.errors import ConfigError, NonFiniteInputError, ThermalChokingError

D2R = math.pi / 180
V8 = 8.0 * us1976(26_000.0).speed_of_sound
# A non-equilibrium flexible state: every coupling term of Eq. (2) is non-zero.
X = np.array([V8, 3.0 * D2R, 0.02, 26_000.0, 4.0 * D2R, 5.0, 0.3, 2.5, -0.2])
U = np.array([11.0 * D2R, 0.25])


def test_rigid_rhs_is_paper_eq_33_with_the_cos_correction():
    dyn = DynamicModel("rigid")
    f = dyn.force_model.evaluate(X[S.H], X[S.V], X[S.ALPHA], 0.0, 0.0, *U, q=X[S.Q])
    x = X.copy()
    x[5:] = 0.0
    dx = dyn.rhs(x, U)
    m, iy, g, re = 14364.0, 2.2241e6, 9.80665, 6_356_766.0
    v, a, gam = x[S.V], x[S.ALPHA], x[S.THETA] - x[S.ALPHA]
    assert dx[S.V] == pytest.approx((f.thrust * math.cos(a) - f.drag) / m - g * math.sin(gam), rel=1e-12)
    expected_alpha = (
        x[S.Q]
        - (f.lift + f.thrust * math.sin(a)) / (m * v)
        + g * math.cos(gam) / v
        - v * math.cos(gam) / (re + x[S.H])
    )
    assert dx[S.ALPHA] == pytest.approx(expected_alpha, rel=1e-12)
    assert dx[S.Q] == pytest.approx(f.moment / iy, rel=1e-12)
    assert dx[S.H] == pytest.approx(v * math.sin(gam), rel=1e-12)
    assert np.all(dx[5:] == 0.0)


def test_paper_alpha_gravity_option_uses_sin_gamma():
    a = DynamicModel("rigid").rhs(np.r_[X[:5], np.zeros(4)], U)
    b = DynamicModel("rigid", options=DynamicsOptions(alpha_gravity="paper")).rhs(
        np.r_[X[:5], np.zeros(4)], U
    )
    gam = X[S.THETA] - X[S.ALPHA]
    assert b[S.ALPHA] - a[S.ALPHA] == pytest.approx(9.80665 * (math.sin(gam) - math.cos(gam)) / V8, rel=1e-9)


def test_weak_modal_equations_are_paper_eq_1():
    dyn = DynamicModel("weak")
    f = dyn.force_model.evaluate(X[S.H], X[S.V], X[S.ALPHA], X[S.ETA_F], X[S.ETA_A], *U, q=X[S.Q])
    dx = dyn.rhs(X, U)
    wf, wa, z = dyn.dp[DP.OMEGA_F], dyn.dp[DP.OMEGA_A], 0.02
    assert dx[S.ETA_F_DOT] == pytest.approx(
        -2 * z * wf * X[S.ETA_F_DOT] - wf**2 * X[S.ETA_F] + f.N_f, rel=1e-12
    )
    assert dx[S.ETA_A_DOT] == pytest.approx(
        -2 * z * wa * X[S.ETA_A_DOT] - wa**2 * X[S.ETA_A] + f.N_a, rel=1e-12
    )
    assert dx[S.ETA_F] == X[S.ETA_F_DOT]


@pytest.mark.parametrize("psi_sign", [1, -1])
def test_strong_rhs_satisfies_paper_eq_2_as_printed(psi_sign):
    """Plug the solved accelerations back into Eq. (2) (gravity counted once) and Eq. (3)-(4)."""
    dyn = DynamicModel("strong", options=DynamicsOptions(psi_a_sign=psi_sign))
    dx = dyn.rhs(X, U)
    f = dyn.force_model.evaluate(X[S.H], X[S.V], X[S.ALPHA], X[S.ETA_F], X[S.ETA_A], *U, q=X[S.Q])
    dp = dyn.dp
    m, iy, g, re = dp[DP.M], dp[DP.IY], dp[DP.G], dp[DP.R_E]
    lf, la, pf, pa = dp[DP.LAMBDA_F], dp[DP.LAMBDA_A], dp[DP.PSI_F], dp[DP.PSI_A]
    assert pa == pytest.approx(psi_sign * 693.77, rel=1e-4)
    v, a, q, h, th, ef, efd, ea, ead = X
    uu, ww = v * math.cos(a), v * math.sin(a)
    vd, ad = dx[S.V], dx[S.ALPHA]
    # invert Eq. (3)-(4): U-dot, W-dot from V-dot, alpha-dot
    ud = vd * math.cos(a) - v * math.sin(a) * ad
    wd = vd * math.sin(a) + v * math.cos(a) * ad
    qd, efdd, eadd = dx[S.Q], dx[S.ETA_F_DOT], dx[S.ETA_A_DOT]
    ax = f.lift * math.sin(a) - f.drag * math.cos(a)
    az = -(f.lift * math.cos(a) + f.drag * math.sin(a))
    fx = ax + f.thrust - m * g * math.sin(th) + m * v**2 / (re + h) * math.sin(th)
    fz = az + m * g * math.cos(th) - m * v**2 / (re + h) * math.cos(th)
    lam = la * ea + lf * ef
    wf, wa = dp[DP.OMEGA_F], dp[DP.OMEGA_A]
    eqs = [
        (m * ud + m * q * ww + qd * lam + 2 * q * (la * ead + lf * efd), fx),
        (m * wd - m * q * uu - q**2 * lam + la * eadd + lf * efdd, fz),
        ((iy + ea**2 + ef**2) * qd + (ud + q * ww) * lam + 2 * q * (ea * ead + ef * efd)
         - pa * eadd - pf * efdd, f.moment),
        (efdd + (wd - q * uu) * lf - qd * pf + 2 * 0.02 * wf * efd + (wf**2 - q**2) * ef, f.N_f),
        (eadd + (wd - q * uu) * la - qd * pa + 2 * 0.02 * wa * ead + (wa**2 - q**2) * ea, f.N_a),
    ]  # fmt: skip
    for lhs, rhs in eqs:
        assert lhs == pytest.approx(rhs, rel=1e-9, abs=1e-6 * max(1.0, abs(rhs)))
    assert dx[S.H] == pytest.approx(uu * math.sin(th) - ww * math.cos(th), rel=1e-12)


def test_strong_without_inertial_coupling_reduces_to_weak():
    strong = DynamicModel("strong")
    uncoupled = strong.with_parameters({k: 0.0 for k in (DP.LAMBDA_F, DP.LAMBDA_A, DP.PSI_F, DP.PSI_A)})
    assert strong.dp[DP.LAMBDA_F] != 0.0  # the original is unchanged
    x = X.copy()
    x[S.ETA_F] = x[S.ETA_A] = 0.0  # the eta^2 inertia and Lambda terms vanish too
    weak = DynamicModel("weak", options=DynamicsOptions(v_centripetal=True))
    np.testing.assert_allclose(uncoupled.rhs(x, U), weak.rhs(x, U), rtol=1e-10, atol=1e-12)


def test_rhs_errors_are_named():
    with pytest.raises(NonFiniteInputError):
        DynamicModel("weak").rhs(np.r_[np.nan, X[1:]], U)
    with pytest.raises(ThermalChokingError):
        DynamicModel("rigid").rhs(X, np.array([0.1, 0.95]))
    with pytest.raises(ConfigError, match="'rigid', 'weak' or 'strong'"):
        DynamicModel("elastic")
    with pytest.raises(ConfigError, match="psi_a_sign"):
        DynamicsOptions(psi_a_sign=2)


def _integrate_actuator(cmd, t_end, ap=None):
    ap = (ap or ActuatorParams()).to_array()

    def f(t, xa):
        out = np.empty(4)
        actuator_rhs_kernel(xa, np.asarray(cmd, float), ap, out)
        return out

    return solve_ivp(f, (0, t_end), np.zeros(4), method="LSODA", rtol=1e-10, atol=1e-12, max_step=1e-3,
                     dense_output=True)  # fmt: skip


def test_actuator_small_step_is_critically_damped_second_order():
    # zeta = 1 (paper Table 5): delta(t) = c (1 - (1 + w t) e^{-w t}); small enough for no rate limit
    c = 0.1 * D2R
    sol = _integrate_actuator([c, 0.01], 0.5)
    for t in (0.01, 0.03, 0.1, 0.3):
        assert sol.sol(t)[0] == pytest.approx(c * (1 - (1 + 80 * t) * math.exp(-80 * t)), rel=1e-6)
        assert sol.sol(t)[2] == pytest.approx(0.01 * (1 - (1 + 6.2 * t) * math.exp(-6.2 * t)), rel=1e-6)


def test_actuator_rate_and_position_limits_hold():
    sol = _integrate_actuator([60.0 * D2R, 1.0], 2.0)
    t = np.linspace(0, 2, 4001)
    y = sol.sol(t)
    ap = ActuatorParams()
    rates = np.gradient(y[0], t)
    assert np.max(np.abs(rates)) <= ap.delta_e_rate_max * (1 + 1e-3)
    assert np.max(y[0]) <= ap.delta_e_max + 1e-9
    assert y[0, -1] == pytest.approx(ap.delta_e_max, rel=1e-6)  # command clipped to +30 deg
    assert np.max(y[2]) <= ap.phi_max + 1e-9
    assert np.max(np.abs(np.gradient(y[2], t))) <= ap.phi_rate_max * (1 + 1e-3)


def test_actuator_params_validation():
    with pytest.raises(ConfigError, match="phi_min"):
        ActuatorParams(phi_min=0.6)
    with pytest.raises(ConfigError, match="omega_e"):
        ActuatorParams(omega_e=-1.0)


def test_design_forces_are_four_evaluations_at_eta_zero():
    """The controller's design-model forces (paper Eq. 43 rows (de, phi), (0, phi), (de, 0), (0, 0)) equal
    four force evaluations of the rigid model at eta = eta-dot = 0, with the Eq. (59) factors applied."""
    design = DynamicModel("rigid", perturbation=(0.8, 1.2, 1.1))
    out = np.empty((4, 4))
    rng = np.random.default_rng(5)
    for _ in range(20):
        x = X.copy()
        x[S.V] = rng.uniform(7.0, 9.0) * us1976(26_000.0).speed_of_sound
        x[S.ALPHA] = rng.uniform(-1.0, 5.0) * D2R
        x[S.Q] = rng.uniform(-0.05, 0.05)
        de, phi = rng.uniform(-15.0, 15.0) * D2R, rng.uniform(0.05, 0.5)
        assert design_forces_at(x, de, phi, design.arrays, out) == 0
        xr = x.copy()
        xr[S.ETA_F :] = 0.0
        for k, u in enumerate(((de, phi), (0.0, phi), (de, 0.0), (0.0, 0.0))):
            ref = forces_at(xr, np.array(u), design.arrays, np.empty(0))
            np.testing.assert_allclose(out[k], ref[:4], rtol=1e-12)
