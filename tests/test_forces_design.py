"""design_forces_kernel: the controller's four design-model evaluations (paper Eq. 43) in one pass.

Oracle: four separate forces_rates_kernel calls at eta = 0, zero modal rates and the same pitch rate.
"""

import itertools
import math

import numpy as np
import pytest

from ahv.atmosphere import us1976
from ahv.errors import CHOKED, DETACHED, NONFINITE, OK
from ahv.forces.model import ForceModel, ForceOptions, design_forces_kernel, forces_rates_kernel

D2R = math.pi / 180.0
NO_DIAG = np.empty(0)

MODELS = {
    "viscous": ForceModel(),
    "inviscid": ForceModel(options=ForceOptions(viscous=False)),
    "piston": ForceModel(options=ForceOptions(piston_theory=True)),
    "linear-aftbody": ForceModel(options=ForceOptions(aftbody_model="linear", inlet_turning=False)),
}

# 24 states over the envelope: M 6-10, h 22-32 km, alpha -2..6 deg, delta_e -20..20 deg, Phi 0.05-0.5, q != 0.
# The vehicle spills below M ~10.5 (shock-on-lip), so two states at M 11-12 add the no-spill capture.
_RNG = np.random.default_rng(20240611)
STATES = [
    (h, mach, alpha, de, phi, q)
    for h, mach, alpha, de, phi, q in zip(
        _RNG.uniform(22e3, 32e3, 24),
        np.linspace(6.0, 10.0, 24),
        _RNG.permutation(np.linspace(-2.0, 6.0, 24)) * D2R,
        _RNG.uniform(-20.0, 20.0, 24) * D2R,
        _RNG.uniform(0.05, 0.5, 24),
        _RNG.choice([-1.0, 1.0], 24) * _RNG.uniform(0.002, 0.05, 24),
        strict=True,
    )
] + [(24_000.0, 11.0, 1.0 * D2R, -12.0 * D2R, 0.3, 0.02), (30_000.0, 12.0, 3.0 * D2R, 15.0 * D2R, 0.1, -0.03)]


def four_calls(model, h, v, alpha, de, phi, q):
    """(4, 4) rows and first non-OK status of forces_rates_kernel at the four Eq. (43) input combinations."""
    rows, status = [], OK
    for de_k, phi_k in ((de, phi), (0.0, phi), (de, 0.0), (0.0, 0.0)):
        *out, st = forces_rates_kernel(h, v, alpha, 0.0, 0.0, de_k, phi_k, q, 0.0, 0.0, model.params, NO_DIAG)
        rows.append(out[:4])
        status = st if status == OK else status
    return np.array(rows), status


def design(model, h, v, alpha, de, phi, q):
    out = np.full((4, 4), -1.0)
    return out, design_forces_kernel(h, v, alpha, de, phi, q, model.params, out)


def test_states_cover_spill_and_no_spill():
    spills = set()
    for h, mach, alpha, _, phi, _ in STATES:
        v = mach * us1976(h).speed_of_sound
        spills.add(MODELS["viscous"].evaluate(h, v, alpha, phi=phi, diagnostics=True).diagnostics["SPILL"])
    assert spills == {0.0, 1.0}


@pytest.mark.parametrize(("name", "state"), list(itertools.product(MODELS, STATES)))
def test_design_kernel_equals_four_direct_calls(name, state):
    model = MODELS[name]
    h, mach, alpha, de, phi, q = state
    v = mach * us1976(h).speed_of_sound
    want, want_status = four_calls(model, h, v, alpha, de, phi, q)
    got, status = design(model, h, v, alpha, de, phi, q)
    assert status == want_status == OK
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0.0)


@pytest.mark.parametrize("name", MODELS)
def test_pitch_rate_matters_only_with_piston_theory(name):
    model = MODELS[name]
    h, mach, alpha, de, phi, _ = STATES[3]
    v = mach * us1976(h).speed_of_sound
    moved = not np.array_equal(
        design(model, h, v, alpha, de, phi, 0.02)[0], design(model, h, v, alpha, de, phi, 0)[0]
    )
    assert moved == model.options.piston_theory


@pytest.mark.parametrize("name", MODELS)
@pytest.mark.parametrize(
    ("state", "status", "failed_rows"),
    [
        ((26_000.0, 8.0, 3.0 * D2R, 10.0 * D2R, 1.0, 0.01), CHOKED, (0, 1)),  # thermal choking at Phi = 1
        ((26_000.0, 5.0, 40.0 * D2R, 0.0, 0.2, 0.01), DETACHED, (0, 1, 2, 3)),  # bow shock detached
        ((26_000.0, 6.0, 3.0 * D2R, 45.0 * D2R, 0.2, 0.01), DETACHED, (0, 2)),  # elevator shock detached
        ((26_000.0, 8.0, 3.0 * D2R, 10.0 * D2R, math.nan, 0.01), NONFINITE, (0, 1)),  # at the inputs
        ((26_000.0, 8.0, 3.0 * D2R, 50.0 * D2R, 1.0, 0.01), CHOKED, (0, 1, 2)),  # row 0 chokes first
    ],
)
def test_failing_rows_give_the_direct_status_and_nan(name, state, status, failed_rows):
    model = MODELS[name]
    h, mach, alpha, de, phi, q = state
    v = mach * us1976(h).speed_of_sound
    want, want_status = four_calls(model, h, v, alpha, de, phi, q)
    got, got_status = design(model, h, v, alpha, de, phi, q)
    assert got_status == want_status == status
    assert tuple(np.flatnonzero(np.isnan(got).all(axis=1))) == failed_rows
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=0.0)  # NaN exactly where the direct call fails
