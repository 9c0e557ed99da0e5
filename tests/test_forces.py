"""The first-principles force model: model notes §12 vectors, independent re-integration, signs, errors."""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import quad

from ahv.atmosphere import us1976
from ahv.errors import DetachedShockError, EnvelopeError, NonFiniteInputError, ThermalChokingError
from ahv.forces.geometry import vehicle_geometry
from ahv.forces.model import ForceModel, ForceOptions, forces_kernel
from ahv.forces.structure import beam_modes
from ahv.vehicle import Vehicle
from compare import assert_ulp

D2R = math.pi / 180.0
A26 = us1976(26_000.0).speed_of_sound
V8 = 8.0 * A26
RIGID_TRIM = (26_000.0, V8, 3.695 * D2R, 0.0, 0.0, 10.087 * D2R, 0.264)  # paper Table 1, rigid


@pytest.fixture(scope="module")
def notes_model():
    # model notes §12 combustor/nozzle vectors: c_p = 1004.5 J/(kg K), eta_c = 1, inviscid.
    v = Vehicle()
    engine = dataclasses.replace(v.engine, cp=1004.5, eta_c=1.0)
    return ForceModel(dataclasses.replace(v, engine=engine), ForceOptions(viscous=False))


@pytest.fixture(scope="module")
def model():
    return ForceModel()


def diag(m, *state):
    return m.evaluate(*state, diagnostics=True).diagnostics


def test_model_notes_vectors_at_rigid_trim(notes_model):
    d = diag(notes_model, *RIGID_TRIM)
    expected = {  # model notes §12 (printed digits -> relative tolerance)
        "QBAR": (98_039, 1e-5),
        "BETA_BOW": (15.4223 * D2R, 1e-5),
        "MACH_1": (5.7849, 2e-5),
        "P_1": (11_190.7, 1e-5),
        "T_1": (399.20, 2e-5),
        "P_UPPER_F": (1905.58, 1e-5),  # expansion of 0.695 deg
        "P_ELEV_LOWER": (17_872, 1e-4),  # elevator theta = 13.782 deg
        "P_ELEV_UPPER": (67.28, 2e-4),
        "P_NACELLE_F": (4290.3, 2e-5),  # region 1 expanded by 6.2 deg
        "T03": (3985.0, 2e-5),
        "MACH_3": (2.5740, 1e-4),
        "P_3": (52_111, 2e-4),
        "T_3": (1713.9, 1e-4),
        "MACH_E": (4.5952, 1e-4),
        "P_E": (3067.1, 2e-4),
        "T_E": (762.9, 1e-4),
        "V_E": (2544.4, 1e-4),
        "PHI_CHOKE": (0.768, 1e-3),
    }
    for key, (value, rtol) in expected.items():
        assert d[key] == pytest.approx(value, rel=rtol), key
    assert d["SPILL"] == 1.0  # model notes §2.3: the vehicle spills at the M8/26 km trim
    assert 228.0 <= d["MDOT"] <= 241.0  # kg/s per m of span, model notes §2.3


def test_combustor_at_flexible_trim_phi(notes_model):
    d = diag(notes_model, *RIGID_TRIM[:6], 0.2935)
    assert d["T03"] == pytest.approx(4086.2, rel=2e-5)
    assert d["MACH_3"] == pytest.approx(2.4424, rel=1e-4)
    assert d["P_3"] == pytest.approx(57_265, rel=2e-4)


def test_generalised_forces_match_independent_quadrature(model):
    """N_f, N_a from the kernel vs scipy.quad of the panel loads times the mode shapes (model notes §4.3)."""
    state = (26_000.0, V8, 2.9 * D2R, 5.0, 2.0, 11.0 * D2R, 0.29)
    f = model.evaluate(*state, diagnostics=True)
    d = f.diagnostics
    g = vehicle_geometry(model.vehicle)
    fore, aft = beam_modes(model.vehicle)
    x_cg, l_f, x_e, length = g.cg[0], g.ramp_end[0], g.aftbody_start[0], g.trailing_edge[0]
    p_inf = d["P_INF"]

    def load_f(xi):  # upward pressure load per unit x on the fore beam, xi from the CG to the nose
        x = x_cg - xi
        up = -(d["P_UPPER_F"] - p_inf)
        low = d["P_1"] - p_inf if x < l_f else d["P_NACELLE_F"] - p_inf
        return up + low

    nf = quad(lambda xi: load_f(xi) * fore.shape(xi), 0, x_cg, points=[x_cg - l_f], epsabs=1e-10)[0]
    nf += d["ENGINE_FZ"] * fore.shape(x_cg - l_f)
    assert f.N_f == pytest.approx(nf, rel=1e-9)

    r = d["P_E"] / p_inf
    l_ab = g.aftbody_length

    def load_a(xi):
        x = x_cg + xi
        up = -(d["P_UPPER_A"] - p_inf)
        if x < x_e:
            return up + d["P_NACELLE_A"] - p_inf
        s = (x - x_e) / math.cos(g.tau_aft)  # Chavez & Schmidt decay along the aftbody
        return up + d["P_E"] / (1.0 + s / l_ab * (r - 1.0)) - p_inf

    na = quad(lambda xi: load_a(xi) * aft.shape(xi), 0, length - x_cg, points=[x_e - x_cg], epsabs=1e-10)[0]
    de_eff = 11.0 * D2R - aft.slope(g.x_cs) * 2.0
    na += d["ELEVATOR_FORCE"] * math.cos(de_eff) * aft.shape(g.x_cs)
    assert f.N_a == pytest.approx(na, rel=1e-6)


def test_static_beam_deflection_near_paper_trim(model):
    # omega^2 eta = N at trim (paper Eq. 2 modal equations); paper Table 1 eta_f = 6.3035, eta_a = 2.290.
    fore, aft = beam_modes(model.vehicle)
    f = model.evaluate(26_000.0, V8, 2.967 * D2R, 6.3035, 2.290, 10.946 * D2R, 0.2935)
    assert 0.5 * 6.3035 < f.N_f / fore.omega**2 < 1.5 * 6.3035
    assert 0.5 * 2.290 < f.N_a / aft.omega**2 < 1.5 * 2.290


@pytest.mark.parametrize("mach", [5.5, 8.0, 10.0])
@pytest.mark.parametrize("h", [20_000.0, 30_000.0])
def test_lift_slope_positive_and_thrust_increases_with_phi(model, mach, h):
    v = mach * us1976(h).speed_of_sound
    lifts = [model.evaluate(h, v, a * D2R, 0, 0, 5 * D2R, 0.2).lift for a in (-4, 0, 4, 8)]
    assert np.all(np.diff(lifts) > 0)
    thrusts = [model.evaluate(h, v, 2 * D2R, 0, 0, 5 * D2R, ph).thrust for ph in (0.0, 0.1, 0.15, 0.2)]
    assert np.all(np.diff(thrusts) > 0)


def test_elevator_trailing_edge_down_pitches_nose_down(model):
    # Elevator aft of the CG (model notes §1.2 choice): more TE-down -> more lift, nose-down moment.
    lo, hi = (model.evaluate(*RIGID_TRIM[:5], de * D2R, 0.264) for de in (8.0, 12.0))
    assert hi.moment < lo.moment
    assert hi.lift > lo.lift


def test_flexible_forebody_deflection_turns_the_bow_shock(model):
    # eta_f > 0 rotates the forebody nose up by slope * eta_f: the bow turning grows by exactly that.
    fore, _ = beam_modes(model.vehicle)
    d0 = diag(model, *RIGID_TRIM)
    d1 = diag(model, 26_000.0, V8, 3.695 * D2R, 6.3035, 0.0, 10.087 * D2R, 0.264)
    assert d1["THETA_BOW"] - d0["THETA_BOW"] == pytest.approx(fore.tip_slope_per_eta * 6.3035, rel=1e-12)
    assert d1["BETA_BOW"] > d0["BETA_BOW"]
    # model notes §1.3: the paper's flexible trim keeps the bow turning of the rigid trim (9.905 vs 9.895 deg)
    d_flex = diag(model, 26_000.0, V8, 2.967 * D2R, 6.3035, 2.290, 10.946 * D2R, 0.2935)
    assert d_flex["THETA_BOW"] / D2R == pytest.approx(9.905, abs=0.002)


def test_viscous_option_adds_drag_only(model):
    inviscid = ForceModel(options=ForceOptions(viscous=False))
    assert model.options.viscous  # the default (calibration, docs/dynamics.md)
    a, b = inviscid.evaluate(*RIGID_TRIM), model.evaluate(*RIGID_TRIM, diagnostics=True)
    assert b.drag > a.drag
    assert b.thrust == a.thrust
    assert b.drag - a.drag == pytest.approx(b.diagnostics["VISCOUS_DRAG"], rel=0.05)


def test_kernel_and_wrapper_agree(model):
    out = forces_kernel(*RIGID_TRIM, model.params, np.empty(0))
    f = model.evaluate(*RIGID_TRIM)
    assert_ulp(out[:6], (f.lift, f.drag, f.moment, f.thrust, f.N_f, f.N_a))
    assert out[6] == 0


def test_choking_phi_raises_with_the_limit(model):
    # Phi_max = 0.768 at eta_c = 1 (model notes §3.2) scales as 1/eta_c: 0.94 at the default eta_c = 0.82
    with pytest.raises(ThermalChokingError, match=r"phi=1 exceeds the thermal-choking limit phi_max=0.94"):
        model.evaluate(*RIGID_TRIM[:6], 1.0)


def test_detached_shock_raises(model):
    v = 5.0 * us1976(26_000.0).speed_of_sound
    with pytest.raises(DetachedShockError, match="attached-shock limit"):
        model.evaluate(26_000.0, v, 40.0 * D2R, 0, 0, 0, 0.2)


@pytest.mark.parametrize(
    ("state", "error", "match"),
    [
        ((26_000.0, float("nan"), 0.05, 0, 0, 0.1, 0.2), NonFiniteInputError, "finite"),
        ((90_000.0, V8, 0.05, 0, 0, 0.1, 0.2), EnvelopeError, "altitude"),
        ((26_000.0, 200.0, 0.05, 0, 0, 0.1, 0.2), EnvelopeError, "Mach >= 1"),
        ((26_000.0, V8, 0.05, 0, 0, 0.1, -0.1), EnvelopeError, "phi >= 0"),
    ],
)
def test_bad_inputs_raise_named_errors(model, state, error, match):
    with pytest.raises(error, match=match):
        model.evaluate(*state)


@settings(max_examples=300, deadline=None)
@given(
    h=st.floats(20_000, 35_000),
    mach=st.floats(5.0, 10.0),
    alpha=st.floats(-5.0, 10.0),
    eta_f=st.floats(-10.0, 20.0),
    eta_a=st.floats(-4.0, 8.0),
    de=st.floats(-30.0, 30.0),
    phi=st.floats(0.0, 0.55),
)
def test_in_envelope_inputs_never_give_nan(model, h, mach, alpha, eta_f, eta_a, de, phi):
    v = mach * us1976(h).speed_of_sound
    try:
        f = model.evaluate(h, v, alpha * D2R, eta_f, eta_a, de * D2R, phi)
    except ThermalChokingError:
        return  # low Mach with high phi chokes the combustor: a named error, not a NaN
    assert all(math.isfinite(x) for x in (f.lift, f.drag, f.moment, f.thrust, f.N_f, f.N_a))


def test_piston_theory_is_inactive_without_rates_and_damps_with_them():
    piston = ForceModel(options=ForceOptions(piston_theory=True))
    base = ForceModel()
    assert piston.evaluate(*RIGID_TRIM) == base.evaluate(*RIGID_TRIM)
    f0 = piston.evaluate(*RIGID_TRIM)
    # pitch damping: a nose-up rate gives a nose-down moment increment (M_q < 0)
    assert piston.evaluate(*RIGID_TRIM, q=0.01).moment < f0.moment
    # aeroelastic damping: a mode moving up loses generalised force
    assert piston.evaluate(*RIGID_TRIM, eta_f_dot=0.1).N_f < f0.N_f
    assert piston.evaluate(*RIGID_TRIM, eta_a_dot=0.1).N_a < f0.N_a


def test_piston_modal_damping_matches_first_order_quadrature():
    """dN_f/d(eta_f_dot) against -Int rho_i a_i (n_z phi_f)^2 ds over the fore-beam panels (piston theory)."""
    piston = ForceModel(options=ForceOptions(piston_theory=True))
    d = diag(piston, *RIGID_TRIM)
    g = vehicle_geometry(piston.vehicle)
    fore, _ = beam_modes(piston.vehicle)
    x_cg, l_f = g.cg[0], g.ramp_end[0]
    r = 8314.32 / 28.9644

    def impedance(p, t):  # rho a of a panel's local state
        return p / (r * t) * math.sqrt(1.4 * r * t)

    t_upper = d["T_INF"] * (d["P_UPPER_F"] / d["P_INF"]) ** (
        0.4 / 1.4
    )  # isentropic expansion from the free stream
    t_nac = d["T_1"] * (d["P_NACELLE_F"] / d["P_1"]) ** (0.4 / 1.4)
    segments = [  # (x0, x1, rho a, n_z, ds/dx)
        (0.0, x_cg, impedance(d["P_UPPER_F"], t_upper), math.cos(g.tau1u), 1 / math.cos(g.tau1u)),
        (0.0, l_f, impedance(d["P_1"], d["T_1"]), -math.cos(g.tau1l), 1 / math.cos(g.tau1l)),
        (l_f, x_cg, impedance(d["P_NACELLE_F"], t_nac), -1.0, 1.0),
    ]
    expected = 0.0
    for x0, x1, z_imp, nz, dsdx in segments:
        expected -= (
            quad(lambda x, z_imp=z_imp, nz=nz: z_imp * (nz * fore.shape(x_cg - x)) ** 2, x0, x1)[0] * dsdx
        )
    eps = 1e-3
    slope = (
        piston.evaluate(*RIGID_TRIM, eta_f_dot=eps).N_f - piston.evaluate(*RIGID_TRIM, eta_f_dot=-eps).N_f
    ) / (2 * eps)
    assert slope == pytest.approx(expected, rel=2e-3)


def test_piston_theory_on_an_elevator_face_expanded_to_vacuum():
    # delta_e = -40 deg at M 8 turns the lower face beyond nu_max - nu(8) = 32.8 deg: p = T = 0 there, no load
    piston = ForceModel(options=ForceOptions(piston_theory=True))
    state = (26_000.0, V8, 0.0, 0.0, 0.0, -40.0 * D2R, 0.2)
    assert diag(piston, *state)["P_ELEV_LOWER"] == 0.0
    f = piston.evaluate(*state, q=0.01)
    assert all(math.isfinite(x) for x in (f.lift, f.drag, f.moment, f.thrust, f.N_f, f.N_a))
    assert f.moment < piston.evaluate(*state).moment  # pitch damping from the other panels remains
