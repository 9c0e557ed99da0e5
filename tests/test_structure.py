"""Beam modes (ahv.forces.structure) against model notes §4/§8/§12, mpmath and scipy quadrature."""

import math

import mpmath as mp
import numba
import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from ahv.errors import EnvelopeError
from ahv.forces import structure as st
from ahv.forces.structure import AFT, BETA1, FORE, SIGMA1, B, BeamMode, beam_modes, beams_array
from ahv.vehicle import Vehicle

V = Vehicle()
FORE_MODE, AFT_MODE = beam_modes(V)
MODES = {"fore": FORE_MODE, "aft": AFT_MODE}


# --- nondimensional cantilever constants ------------------------------------------------------------------
def test_beta1_is_first_cantilever_root():
    # Blevins, Formulas for Natural Frequency and Mode Shape, Table 8-1: beta_1 L = 1.87510407;
    # model notes §12: 1.8751041.
    assert BETA1 == pytest.approx(1.87510407, abs=5e-9)
    assert round(BETA1, 7) == 1.8751041
    assert abs(st.cantilever_characteristic(BETA1)) < 1e-14
    # first root: no sign change of 1 + cos x cosh x on (0, beta1)
    xs = np.linspace(1e-6, BETA1 - 1e-6, 2001)
    assert np.all(1.0 + np.cos(xs) * np.cosh(xs) > 0.0)


def test_nondimensional_constants_model_notes_12():
    # model notes §12: sigma = 0.7340955, Phi'(1) = 2.75301, int Phi = 0.78299;
    # §4.2: Phi(1) = 2, int Phi^2 = 1
    assert SIGMA1 == pytest.approx(0.7340955, abs=5e-8)
    assert st.mode_slope(1.0) == pytest.approx(2.75301, abs=5e-6)
    assert st.mode_integral(1.0) == pytest.approx(0.78299, abs=5e-6)
    assert st.mode_shape(1.0) == pytest.approx(2.0, rel=1e-13)
    assert quad(lambda x: st.mode_shape(x) ** 2, 0.0, 1.0, epsabs=0, epsrel=1e-13)[0] == pytest.approx(
        1.0, rel=1e-12
    )


def _mp_mode():
    """Independent high-precision mode: mpmath root, shape; derivatives by mp.diff, integrals by mp.quad."""
    mp.mp.dps = 30
    beta = mp.findroot(lambda x: 1 + mp.cos(x) * mp.cosh(x), 1.875)
    sigma = (mp.sinh(beta) - mp.sin(beta)) / (mp.cosh(beta) + mp.cos(beta))

    def shape(x):
        b = beta * x
        return mp.cosh(b) - mp.cos(b) - sigma * (mp.sinh(b) - mp.sin(b))

    return beta, sigma, shape


def test_kernels_against_mpmath():
    beta, sigma, shape = _mp_mode()
    assert BETA1 == float(beta)  # the literal is the double nearest the root
    brent = brentq(st.cantilever_characteristic, 1.5, 2.5, xtol=1e-15, rtol=4.0 * np.finfo(float).eps)
    assert BETA1 == brent  # and what scipy's brentq finds (how it was computed)
    assert SIGMA1 == pytest.approx(float(sigma), rel=1e-14)
    kernels = [st.mode_shape, st.mode_slope, st.mode_curvature, st.mode_shear]
    for xi in (0.1, 0.37, 0.5, 0.8, 1.0):
        for order, kernel in enumerate(kernels):
            ref = float(mp.diff(shape, mp.mpf(xi), order))
            assert kernel(xi) == pytest.approx(ref, rel=1e-12, abs=1e-14), (order, xi)
        assert st.mode_integral(xi) == pytest.approx(float(mp.quad(shape, [0, xi])), rel=1e-13)
        moment = float(mp.quad(lambda s: s * shape(s), [0, xi]))
        assert st.mode_moment_integral(xi) == pytest.approx(moment, rel=1e-12)


def test_njit_equals_pure_python_and_arrays():
    xi = np.linspace(0.0, 1.0, 11)
    for kernel in (st.mode_shape, st.mode_slope, st.mode_curvature, st.mode_shear, st.mode_integral):
        py_func = getattr(kernel, "py_func", kernel)  # plain function under NUMBA_DISABLE_JIT=1
        np.testing.assert_allclose(kernel(xi), [py_func(float(x)) for x in xi], rtol=1e-13, atol=1e-13)
        assert isinstance(kernel(0.3), float)


# --- dimensional modes, model notes §8 / §4.2 ------------------------------------------------------------
@pytest.mark.parametrize(
    ("name", "omega", "tip", "tip_slope", "lam", "psi"),
    [
        # model notes §8 (derived there from the paper appendix; SI per unit span)
        ("fore", 16.0292, 0.0248795, 2.04336e-3, 62.943, 766.38),
        ("aft", 19.5703, 0.0224981, 2.25720e-3, 69.605, 693.77),
    ],
)
def test_modes_model_notes_8(name, omega, tip, tip_slope, lam, psi):
    m = MODES[name]
    assert m.omega == pytest.approx(omega, rel=1e-4)
    assert m.tip_deflection_per_eta == pytest.approx(tip, rel=1e-4)
    assert m.tip_slope_per_eta == pytest.approx(tip_slope, rel=1e-4)
    assert m.lam == pytest.approx(lam, rel=1e-4)
    assert m.psi == pytest.approx(psi, rel=1e-4)
    assert m.zeta == 0.02


def test_frequencies_hz_and_damping_model_notes_4_2():
    # model notes §4.2 table: 2.551 Hz, 3.115 Hz; -zeta omega = -0.321 / -0.391 vs paper Table 2 WCFDM
    # real parts -0.32 (14.93 rad/s mode) and -0.39 (19.96 rad/s mode).
    assert FORE_MODE.frequency_hz == pytest.approx(2.551, abs=5e-4)
    assert AFT_MODE.frequency_hz == pytest.approx(3.115, abs=5e-4)
    assert FORE_MODE.zeta * FORE_MODE.omega == pytest.approx(0.32, abs=0.005)
    assert AFT_MODE.zeta * AFT_MODE.omega == pytest.approx(0.39, abs=0.005)


def test_beam_lengths_and_mass_check_model_notes_4_1():
    # model notes §4.1: beams are CG-to-nose and CG-to-tail; 6462 + 7903 = 14,365 kg/m = m (0.01 %)
    assert FORE_MODE.length == 16.76
    assert AFT_MODE.length == pytest.approx(13.72, abs=1e-12)
    m_beams = V.mass.mhat_f * FORE_MODE.length + V.mass.mhat_a * AFT_MODE.length
    assert V.mass.mhat_f * FORE_MODE.length == pytest.approx(6462, abs=0.5)
    assert V.mass.mhat_a * AFT_MODE.length == pytest.approx(7903, abs=0.5)
    assert m_beams == pytest.approx(V.mass.m, rel=1e-4)


@pytest.mark.parametrize("name", ["fore", "aft"])
def test_quadrature_mass_normalisation_lambda_psi(name):
    m = MODES[name]
    kw = {"epsabs": 0.0, "epsrel": 1e-13, "limit": 200}
    gen_mass = quad(lambda x: m.mhat * m.shape(x) ** 2, 0.0, m.length, **kw)[0]
    assert gen_mass == pytest.approx(1.0, rel=1e-10)
    assert m.mhat * quad(m.shape, 0.0, m.length, **kw)[0] == pytest.approx(m.lam, rel=1e-10)
    assert m.mhat * quad(lambda x: x * m.shape(x), 0.0, m.length, **kw)[0] == pytest.approx(m.psi, rel=1e-10)


@pytest.mark.parametrize("name", ["fore", "aft"])
def test_segment_integrals_against_quad(name):
    m = MODES[name]
    rng = np.random.default_rng(7)
    for _ in range(20):
        x0, x1 = sorted(rng.uniform(0.0, m.length, 2))
        i0, i1 = m.segment_integrals(x0, x1)
        assert i0 == pytest.approx(quad(m.shape, x0, x1, epsabs=0, epsrel=1e-13)[0], rel=1e-10)
        assert i1 == pytest.approx(
            quad(lambda x: x * m.shape(x), x0, x1, epsabs=0, epsrel=1e-13)[0], rel=1e-10
        )
    # additive over adjacent segments; whole beam gives lambda / psi
    a, b = m.segment_integrals(0.0, 0.3 * m.length), m.segment_integrals(0.3 * m.length, m.length)
    assert a[0] + b[0] == pytest.approx(m.lam / m.mhat, rel=1e-13)
    assert a[1] + b[1] == pytest.approx(m.psi / m.mhat, rel=1e-13)
    assert m.generalized_force_uniform(1000.0, 0.0, m.length) == pytest.approx(1000.0 * m.lam / m.mhat)


@pytest.mark.parametrize("name", ["fore", "aft"])
def test_beam_ode_by_finite_differences(name):
    # EI phi'''' = omega^2 mhat phi (Euler-Bernoulli free vibration); 7-point O(h^4) 4th difference of phi
    m = MODES[name]
    h = 0.01 * m.length
    coef = np.array([-1.0, 12.0, -39.0, 56.0, -39.0, 12.0, -1.0]) / 6.0
    for xi in (0.2, 0.5, 0.8):
        x = xi * m.length
        d4 = coef @ m.shape(x + h * np.arange(-3, 4)) / h**4
        assert m.EI * d4 == pytest.approx(m.omega**2 * m.mhat * m.shape(x), rel=1e-5)


@pytest.mark.parametrize("name", ["fore", "aft"])
def test_boundary_conditions(name):
    # clamped at the CG: phi(0) = phi'(0) = 0; free end: phi''(L') = phi'''(L') = 0 (no moment, no shear)
    m = MODES[name]
    assert m.shape(0.0) == 0.0
    assert m.slope(0.0) == 0.0
    assert abs(m.curvature(m.length)) < 1e-13 * abs(m.curvature(0.0))
    assert abs(m.shear(m.length)) < 1e-13 * abs(m.shear(0.0))
    # and the slope/curvature are consistent with finite differences of the shape
    h, x = 1e-4 * m.length, 0.6 * m.length
    assert (m.shape(x + h) - m.shape(x - h)) / (2 * h) == pytest.approx(m.slope(x), rel=1e-7)
    d2 = (m.shape(x + h) - 2 * m.shape(x) + m.shape(x - h)) / h**2
    assert d2 == pytest.approx(m.curvature(x), rel=1e-5)


def test_flexible_trim_deflections_model_notes_8():
    # model notes §8 at paper Table 1 flexible trim eta_f = 6.3035, eta_a = 2.290:
    # tip 0.157 m, slope 0.738 deg (fore); tip 0.0515 m, slope 0.296 deg (aft)
    assert FORE_MODE.tip_deflection(6.3035) == pytest.approx(0.157, abs=5e-4)
    assert math.degrees(FORE_MODE.delta_tau(6.3035)) == pytest.approx(0.738, abs=5e-4)
    assert AFT_MODE.tip_deflection(2.290) == pytest.approx(0.0515, abs=5e-5)
    assert math.degrees(AFT_MODE.delta_tau(2.290)) == pytest.approx(0.296, abs=5e-4)
    # paper Table 1: alpha_rigid - alpha_flex = 3.695 - 2.967 = 0.728 deg ~ delta_tau_f (model notes §1.3)
    assert math.degrees(FORE_MODE.delta_tau(6.3035)) == pytest.approx(3.695 - 2.967, abs=0.011)
    np.testing.assert_allclose(FORE_MODE.delta_tau(np.array([1.0, 2.0])), [2.04336e-3, 4.08672e-3], 1e-4)
    assert st.panel_angle_change(AFT_MODE.tip_slope_per_eta, 2.0) == 2.0 * AFT_MODE.tip_slope_per_eta


def test_elevator_local_slope_model_notes_1_3():
    # model notes §1.3: aft-beam slope at x_cs = 0.951 x tip slope
    ratio = AFT_MODE.slope(V.geometry.x_cs) / AFT_MODE.tip_slope_per_eta
    assert ratio == pytest.approx(0.951, abs=5e-4)


def test_dimensional_kernels_match_methods():
    m = AFT_MODE
    x = 0.4 * m.length
    assert st.phi(x, m.length, m.mhat) == m.shape(x)
    assert st.phi_slope(x, m.length, m.mhat) == pytest.approx(m.slope(x), rel=1e-15)
    xs = np.linspace(0, m.length, 5)
    assert m.shape(xs).shape == (5,)


def test_outside_beam_raises():
    with pytest.raises(EnvelopeError, match=r"x=-0\.1 m is outside the beam \[0, 16\.76\] m"):
        FORE_MODE.shape(-0.1)
    with pytest.raises(EnvelopeError, match="aft"):
        AFT_MODE.segment_integrals(0.0, 14.0)


def test_pack_layout():
    arr = beams_array(V)
    assert arr.shape == (2, len(B)) and arr.dtype == np.float64 and arr.flags.c_contiguous
    for row, m in ((FORE, FORE_MODE), (AFT, AFT_MODE)):
        assert arr[row, B.OMEGA] == m.omega
        assert arr[row, B.TIP_SLOPE] == m.tip_slope_per_eta
        assert arr[row, B.LAMBDA] == m.lam and arr[row, B.PSI] == m.psi
        assert arr[row, B.LENGTH] == m.length and arr[row, B.SCALE] == m.scale

    @numba.njit
    def generalised_force(beams, load):  # how a force kernel reads the pack
        out = np.empty(2)
        for r in range(2):
            length = beams[r, B.LENGTH]
            i0, _ = st.segment_integrals(0.0, length, length, beams[r, B.MHAT])
            out[r] = load * i0
        return out

    np.testing.assert_allclose(generalised_force(arr, 1.0), [FORE_MODE.lam / 385.57, AFT_MODE.lam / 575.99])


def test_stiffer_beam_scales_frequency():
    stiff = BeamMode.from_beam("fore", 16.76, 385.57, 4 * 6.323e8, 0.02)
    assert stiff.omega == pytest.approx(2 * FORE_MODE.omega, rel=1e-14)
    assert stiff.lam == FORE_MODE.lam  # the shape does not depend on EI
