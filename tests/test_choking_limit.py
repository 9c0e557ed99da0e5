"""The combustor's thermal-choking limit Phi_choke of the direct model (ahv.forces.model.choking_limit_kernel,
ForceModel.phi_choke): the model notes value, an independent Rayleigh-flow root, where the model starts to
choke, and what the limit depends on (the axes of the table's phi_choke variable)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from scipy.optimize import brentq

from ahv.atmosphere import us1976
from ahv.constants import GAMMA
from ahv.errors import CHOKED, OK, EnvelopeError, NonFiniteInputError
from ahv.forces.model import N_DIAG, D, ForceModel, ForceOptions, choking_limit_kernel, forces_kernel
from ahv.vehicle import Vehicle

D2R = math.pi / 180.0
V8 = 8.0 * us1976(26_000.0).speed_of_sound
RIGID_TRIM = (26_000.0, V8, 3.695 * D2R, 0.0, 0.0, 10.087 * D2R, 0.264)  # paper Table 1, rigid


@pytest.fixture(scope="module")
def model():
    return ForceModel()


def _ulps(a: float, b: float) -> float:
    return abs(a - b) / np.spacing(max(abs(a), abs(b)))


def test_model_notes_limit_at_the_rigid_trim():
    # model notes §3.2: Phi_max = 0.768 at the rigid trim with eta_c = 1 (c_p = 1004.5 J/(kg K), inviscid)
    v = Vehicle()
    notes = ForceModel(
        dataclasses.replace(v, engine=dataclasses.replace(v.engine, cp=1004.5, eta_c=1.0)),
        ForceOptions(viscous=False),
    )
    assert notes.phi_choke(*RIGID_TRIM[:4]) == pytest.approx(0.768, abs=5e-4)


def test_limit_is_the_root_of_the_rayleigh_relation(model):
    """Independent: T0/T0*(M2) (T02 + Delta T0(Phi)) / T02 = 1 (Anderson, Modern Compressible Flow, Rayleigh
    flow, T0/T0* = (g+1) M^2 (2 + (g-1) M^2) / (1 + g M^2)^2), Delta T0 = eta_c f H_f / (c_p (1 + f)),
    f = Phi f_st (model notes §3.2), solved by scipy's brentq from the model's station-2 diagnostics."""
    e = model.vehicle.engine
    for state in (
        RIGID_TRIM,
        (24_000.0, 6.5 * us1976(24_000.0).speed_of_sound, 1.6 * D2R, 3.8, 2.9, 0.24, 0.26),
    ):
        d = model.evaluate(*state, diagnostics=True).diagnostics
        m2, t02 = d["MACH_2"], d["T_2"] * (1.0 + 0.5 * (GAMMA - 1.0) * d["MACH_2"] ** 2)
        r2 = (GAMMA + 1.0) * m2**2 * (2.0 + (GAMMA - 1.0) * m2**2) / (1.0 + GAMMA * m2**2) ** 2

        def excess(phi, r2=r2, t02=t02):
            f = phi * e.f_st
            return r2 * (t02 + e.eta_c * f * e.H_f / (e.cp * (1.0 + f))) / t02 - 1.0

        root = brentq(excess, 0.0, 5.0, xtol=1e-15, rtol=1e-15)
        assert model.phi_choke(*state[:4]) == pytest.approx(root, rel=1e-11)


def test_the_model_chokes_just_above_the_limit(model):
    no_diag = np.empty(0)
    rng = np.random.default_rng(1)
    for _ in range(50):
        h = rng.uniform(15e3, 40e3)
        v = rng.uniform(4.5, 11.0) * us1976(h).speed_of_sound
        alpha, eta_f = rng.uniform(-5, 10) * D2R, rng.uniform(-20, 40)
        eta_a, de = rng.uniform(-8, 16), rng.uniform(-20, 20) * D2R
        limit, st = choking_limit_kernel(h, v, alpha, eta_f, model.params)
        assert st == OK
        assert (
            forces_kernel(h, v, alpha, eta_f, eta_a, de, limit * (1 - 1e-9), model.params, no_diag)[6] == OK
        )
        assert (
            forces_kernel(h, v, alpha, eta_f, eta_a, de, limit * (1 + 1e-9), model.params, no_diag)[6]
            == CHOKED
        )


def test_limit_depends_on_h_mach_alpha_eta_f_only(model):
    """The PHI_CHOKE diagnostic of the force kernel at any eta_a, delta_e and Phi (also beyond the limit)
    equals the limit kernel (4 ulps: separately compiled), and the limit moves with each of the four
    flight-condition axes of the table's phi_choke variable."""
    h, v, alpha, eta_f = 24_000.0, 6.5 * us1976(24_000.0).speed_of_sound, 2.0 * D2R, 4.0
    limit = model.phi_choke(h, v, alpha, eta_f)
    diag = np.full(N_DIAG, np.nan)
    for eta_a, de, phi in ((-8.0, -0.5, 0.0), (0.0, 0.0, 0.3), (16.0, 0.5, 0.59), (4.0, 0.2, 0.9)):
        forces_kernel(h, v, alpha, eta_f, eta_a, de, phi, model.params, diag)
        assert _ulps(diag[D.PHI_CHOKE], limit) <= 4
    assert limit == pytest.approx(0.60, abs=0.01)  # issue 13: Phi_choke ~ 0.6 at the M 6.5 / 24 km trim
    for changed in ((30_000.0, v, alpha, eta_f), (h, 1.1 * v, alpha, eta_f), (h, v, 4.0 * D2R, eta_f),
                    (h, v, alpha, 20.0)):  # fmt: skip
        assert abs(model.phi_choke(*changed) - limit) > 1e-3


@pytest.mark.parametrize(
    ("state", "error", "match"),
    [
        ((26_000.0, math.nan, 0.05, 0.0), NonFiniteInputError, "finite"),
        ((26_000.0, -10.0, 0.05, 0.0), EnvelopeError, "V > 0"),
        ((90_000.0, V8, 0.05, 0.0), EnvelopeError, "altitude <= 86000"),
        ((26_000.0, 1.5 * us1976(26_000.0).speed_of_sound, 40.0 * D2R, 0.0), EnvelopeError, "theta_max"),
    ],
)
def test_bad_inputs_raise_named_errors(model, state, error, match):
    with pytest.raises(error, match=match):
        model.phi_choke(*state)
