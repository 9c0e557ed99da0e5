"""Linearisation (ahv.analysis.linearize): cross-checks against python-control and Richardson, files.

Operating points: :func:`ahv.analysis.trim.trim` at M 8 / 26 km (paper Tables 1-2 flight condition).
"""

from __future__ import annotations

import math

import control
import numpy as np
import pytest
import scipy.io

from ahv.analysis.linearize import (
    INPUT_STEP_SCALES,
    STATE_STEP_SCALES,
    LinearizationWarning,
    LinearModel,
    linearize,
)
from ahv.analysis.trim import trim
from ahv.calibration import Calibration
from ahv.dynamics import DynamicModel
from ahv.dynamics.eom import DP, INPUT_NAMES, STATE_NAMES, STATE_UNITS
from ahv.errors import ConfigError
from ahv.forces.model import ForceModel
from ahv.vehicle import Vehicle

MACH, ALT = 8.0, 26_000.0
KINDS = ("rigid", "weak", "strong")


# --- fixtures: trimmed operating points (ahv.analysis.trim) and their linear models ------------------------
@pytest.fixture(scope="module")
def systems():
    """{kind: (DynamicModel, OperatingPoint, LinearModel)} at M 8 / 26 km, default options."""
    out = {}
    for kind in KINDS:
        dyn = DynamicModel(kind)
        op = trim(dyn, MACH, ALT)
        out[kind] = (dyn, op, linearize(dyn, op))
    return out


def _scales(lin: LinearModel) -> np.ndarray:
    """Per-state magnitude scale max(|x_i|, floor_i), used to judge entries in consistent units."""
    idx = [STATE_NAMES.index(n) for n in lin.state_names]
    return np.array([max(abs(lin.op.x[i]), STATE_STEP_SCALES[STATE_NAMES[i]]) for i in idx])


def _significant_rel_error(a_test, a_ref, s_rows, s_cols, floor=1e-7):
    """Largest relative error over the entries whose scaled size |a_ij| s_j / s_i exceeds ``floor`` times
    the largest scaled entry (other entries are compared absolutely against that threshold)."""
    scaled_ref = np.abs(a_ref) * s_cols[None, :] / s_rows[:, None]
    scaled_err = np.abs(a_test - a_ref) * s_cols[None, :] / s_rows[:, None]
    thresh = floor * scaled_ref.max()
    big = scaled_ref > thresh
    rel = np.max(scaled_err[big] / scaled_ref[big])
    small_ok = bool(np.all(scaled_err[~big] <= thresh))
    return float(rel), small_ok


# --- structure ----------------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind, n", [("rigid", 5), ("weak", 9), ("strong", 9)])
def test_layout_names_units(systems, kind, n):
    dyn, op, lin = systems[kind]
    assert lin.state_names == tuple(dyn.state_names) == STATE_NAMES[:n]
    assert lin.state_units == STATE_UNITS[:n]
    assert lin.input_names == INPUT_NAMES == ("delta_e", "phi")
    assert lin.input_units == ("rad", "-")
    assert lin.output_names == lin.state_names
    assert lin.A.shape == (n, n) and lin.B.shape == (n, 2)
    np.testing.assert_array_equal(lin.C, np.eye(n))
    np.testing.assert_array_equal(lin.D, np.zeros((n, 2)))
    assert lin.model == kind and lin.op is op
    assert not lin.A.flags.writeable
    # kinematics are exact: h-dot = V sin(theta - alpha), theta-dot = q
    v = op.x[0]
    assert lin.A[3, 4] == pytest.approx(v * math.cos(0.0), rel=1e-9)
    assert lin.A[3, 1] == pytest.approx(-v, rel=1e-9)
    assert lin.A[4, 2] == pytest.approx(1.0, rel=1e-12)
    if n == 9:  # modal kinematics eta-dot = eta_dot, stiffness -omega^2 in the weak model
        assert lin.A[5, 6] == pytest.approx(1.0) and lin.A[7, 8] == pytest.approx(1.0)
    if kind == "weak":  # modal damping -2 zeta omega (the quasi-steady forces have no eta-dot term)
        assert lin.A[6, 6] == pytest.approx(-2 * dyn.dp[DP.ZETA_F] * dyn.dp[DP.OMEGA_F], rel=1e-6)
        assert lin.A[8, 8] == pytest.approx(-2 * dyn.dp[DP.ZETA_A] * dyn.dp[DP.OMEGA_A], rel=1e-6)
    assert set(lin.info["state_steps"]) == set(lin.state_names)
    assert "LinearModel(" in repr(lin)


# --- cross-check: python-control's numerical linearisation ------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_matches_control_linearize(systems, kind):
    """control.linearize (forward differences, absolute step) of a NonlinearIOSystem wrapping dyn.rhs.

    python-control uses one absolute step for every variable; in physical units that step is far too small
    for h (26 km) and the result loses ~1e-3 there, so the wrapped system uses the states x_i / s_i (s_i the
    documented step scales) -- the comparison then checks our differencing, index mapping and embedding of
    the reduced state into the 9-state layout against an independent implementation.
    """
    dyn, op, lin = systems[kind]
    idx = [STATE_NAMES.index(n) for n in lin.state_names]
    s = _scales(lin)
    su = np.array([max(abs(u), INPUT_STEP_SCALES[n]) for u, n in zip(op.u, INPUT_NAMES, strict=True)])

    def update(t, z, v, params):
        x = np.array(op.x)
        x[idx] = z * s
        return dyn.rhs(x, v * su)[idx] / s

    nl = control.nlsys(update, None, states=len(idx), inputs=2, outputs=len(idx), name=f"ahv_{kind}_nl")
    ref = control.linearize(nl, op.x[idx] / s, op.u / su, eps=1e-7)
    a_ref = ref.A * s[:, None] / s[None, :]
    b_ref = ref.B * s[:, None] / su[None, :]
    rel_a, small_a = _significant_rel_error(lin.A, a_ref, s, s)
    rel_b, small_b = _significant_rel_error(lin.B, b_ref, s, su)

    # the same comparison in physical units, for the record (not asserted)
    def update_physical(t, z, v, params):
        x = np.array(op.x)
        x[idx] = z
        return dyn.rhs(x, v)[idx]

    nl_phys = control.nlsys(update_physical, None, states=len(idx), inputs=2, outputs=len(idx))
    ref_phys = control.linearize(nl_phys, op.x[idx], op.u)
    rel_phys, _ = _significant_rel_error(lin.A, ref_phys.A, s, s)
    print(
        f"\n{kind}: max rel. difference vs control.linearize: A {rel_a:.2e}, B {rel_b:.2e} "
        f"(scaled states, eps 1e-7); physical states, default eps 1e-6: A {rel_phys:.2e}"
    )
    assert rel_a < 2e-5 and small_a
    assert rel_b < 2e-5 and small_b


@pytest.mark.parametrize("kind", KINDS)
def test_matches_richardson_and_step_sweep(systems, kind):
    """The default central differences agree with a Richardson estimate at a coarser step (truncation
    O(h^4), round-off small), and Richardson removes the O(h^2) truncation error of a coarse step."""
    dyn, op, lin = systems[kind]
    ref = linearize(dyn, op, rel_step=1e-4, richardson=True)
    assert ref.info["richardson"] is True
    s = _scales(lin)
    su = np.array([max(abs(u), INPUT_STEP_SCALES[n]) for u, n in zip(op.u, INPUT_NAMES, strict=True)])
    rel_a, small_a = _significant_rel_error(lin.A, ref.A, s, s)
    rel_b, small_b = _significant_rel_error(lin.B, ref.B, s, su)
    coarse, _ = _significant_rel_error(linearize(dyn, op, rel_step=1e-3).A, ref.A, s, s)
    coarse_rich, _ = _significant_rel_error(linearize(dyn, op, rel_step=1e-3, richardson=True).A, ref.A, s, s)
    fine, fine_ok = _significant_rel_error(linearize(dyn, op, rel_step=1e-7).A, ref.A, s, s)
    print(
        f"\n{kind}: max rel. difference vs Richardson(rel_step 1e-4): default A {rel_a:.2e}, B {rel_b:.2e}; "
        f"rel_step 1e-3 {coarse:.2e} -> with Richardson {coarse_rich:.2e}; rel_step 1e-7 {fine:.2e}"
    )
    assert rel_a < 1e-6 and small_a
    assert rel_b < 1e-6 and small_b
    assert fine < 1e-5 and fine_ok
    assert coarse_rich < coarse / 100
    np.testing.assert_allclose(ref.eigenvalues(), lin.eigenvalues(), rtol=1e-6)


# --- python-control interface ------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_to_control(systems, kind):
    _, _, lin = systems[kind]
    sys = lin.to_control()
    assert isinstance(sys, control.StateSpace)
    assert list(sys.state_labels) == list(lin.state_names)
    assert list(sys.input_labels) == ["delta_e", "phi"]
    assert list(sys.output_labels) == list(lin.output_names)
    assert sys.nstates == lin.n_states  # nothing removed
    ours = lin.eigenvalues()
    poles = control.poles(sys)
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(ours), rtol=1e-9, atol=1e-12)
    wn, zeta, p = control.damp(sys, doprint=False)
    np.testing.assert_allclose(np.sort(wn), np.sort(np.abs(ours)), rtol=1e-9)
    np.testing.assert_allclose(np.sort(np.abs(p)), np.sort(np.abs(ours)), rtol=1e-9)


def test_eigenvalues_sorted(systems):
    w = systems["weak"][2].eigenvalues()
    assert w.dtype == complex and w.shape == (9,)
    assert np.all(np.diff(w.real) >= 0)


# --- files -------------------------------------------------------------------------------------------------
def _assert_same(a: LinearModel, b: LinearModel):
    for name in ("A", "B", "C", "D"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    for name in ("state_names", "state_units", "input_names", "input_units", "output_names", "model"):
        assert getattr(a, name) == getattr(b, name)
    np.testing.assert_array_equal(a.op.x, b.op.x)
    np.testing.assert_array_equal(a.op.u, b.op.u)
    assert (a.op.model, a.op.mach, a.op.altitude_m, a.op.converged) == (
        b.op.model, b.op.mach, b.op.altitude_m, b.op.converged,
    )  # fmt: skip
    assert a.op.residual == b.op.residual
    assert a.info["rel_step"] == b.info["rel_step"]
    assert (a.calibration, a.calibration_factors) == (b.calibration, b.calibration_factors)


@pytest.mark.parametrize("kind", ["rigid", "strong"])
def test_mat_round_trip(systems, tmp_path, kind):
    _, op, lin = systems[kind]
    path = lin.save(tmp_path / f"{kind}.mat")
    raw = scipy.io.loadmat(path)  # what MATLAB/Octave would see: cell arrays of char
    names = [str(c[0]) for c in raw["state_names"].ravel()]
    assert names == list(lin.state_names)
    assert [str(c[0]) for c in raw["input_names"].ravel()] == ["delta_e", "phi"]
    assert [str(c[0]) for c in raw["state_units"].ravel()] == list(lin.state_units)
    assert raw["A"].shape == lin.A.shape
    np.testing.assert_array_equal(raw["A"], lin.A)
    np.testing.assert_array_equal(raw["op_x"].ravel(), op.x)
    assert float(raw["mach"].item()) == MACH and float(raw["altitude_m"].item()) == ALT
    assert str(raw["model"].item()) == kind
    back = LinearModel.load(path)
    _assert_same(lin, back)


def test_npz_round_trip(systems, tmp_path):
    _, _, lin = systems["weak"]
    path = lin.save(tmp_path / "weak.npz")
    with np.load(path, allow_pickle=False) as f:  # plain arrays, no pickles
        assert tuple(f["state_names"]) == lin.state_names
    _assert_same(lin, LinearModel.load(path))


def test_calibration_is_recorded_and_an_older_file_loads_as_unknown(systems, tmp_path):
    _, _, lin = systems["rigid"]
    assert (lin.calibration, lin.calibration_factors) == ("none", {})
    cal = DynamicModel("rigid", ForceModel(Vehicle().with_calibration(Calibration(aero_load=0.95))))
    op = trim(cal, MACH, ALT)
    named = linearize(cal, op, calibration_name="mine.toml")
    assert (named.calibration, named.calibration_factors) == ("mine.toml", {"aero_load": 0.95})
    assert linearize(cal, op).calibration == "unnamed"
    _assert_same(named, LinearModel.load(named.save(tmp_path / "named.npz")))
    path = lin.save(tmp_path / "old.npz")
    with np.load(path, allow_pickle=False) as f:
        old = {k: f[k] for k in f.files if not k.startswith("calibration")}
    np.savez(path, **old)  # as written before the calibration was recorded
    back = LinearModel.load(path)
    assert (back.calibration, back.calibration_factors) == ("unknown", None)


def test_bad_suffix(systems, tmp_path):
    _, _, lin = systems["rigid"]
    with pytest.raises(ConfigError, match=r"'\.csv'.*'\.mat' or '\.npz'"):
        lin.save(tmp_path / "model.csv")
    with pytest.raises(ConfigError, match="suffix"):
        LinearModel.load(tmp_path / "model.txt")
    assert not (tmp_path / "model.csv").exists()


def test_load_missing_variable(tmp_path):
    scipy.io.savemat(tmp_path / "bad.mat", {"A": np.eye(2)})
    with pytest.raises(ConfigError, match="no variable"):
        LinearModel.load(tmp_path / "bad.mat")


# --- argument checks ---------------------------------------------------------------------------------------
def test_bad_rel_step(systems):
    dyn, op, _ = systems["rigid"]
    for bad in (0.0, -1e-6, math.nan, 0.5):
        with pytest.raises(ConfigError, match="rel_step"):
            linearize(dyn, op, rel_step=bad)


def test_warns_off_equilibrium(systems):
    """The rigid trim (eta = 0) is not an equilibrium of the weak model: linearising there warns."""
    _, op_rigid, _ = systems["rigid"]
    weak = systems["weak"][0]
    with pytest.warns(LinearizationWarning, match="not an equilibrium of the weak model"):
        lin = linearize(weak, op_rigid)
    assert lin.model == "weak" and lin.op.model == "rigid"


def test_strong_about_shared_flexible_trim(systems):
    """Weak and strong models share their trim (paper remark under Table 1): no warning either way."""
    import warnings

    strong = systems["strong"][0]
    _, op_weak, _ = systems["weak"]
    with warnings.catch_warnings():
        warnings.simplefilter("error", LinearizationWarning)
        lin = linearize(strong, op_weak)
    np.testing.assert_allclose(lin.A, systems["strong"][2].A, rtol=1e-5, atol=1e-9 * np.abs(lin.A).max())
