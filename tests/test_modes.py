"""Modal analysis (ahv.analysis.modes) at M 8 / 26 km: structure of paper Table 2 and model cross-checks.

Our force model is not yet calibrated to the paper's trim (rigid alpha 2.13 deg vs the paper's 3.695 deg), so
the paper's Table 2 numbers are printed next to ours (``pytest -s``), not asserted. Asserted: the modal
structure, the in-vacuo flex frequencies, and two limits of the models -- the strong model with
lambda = psi = 0 reproduces the weak model, and the weak model with very stiff beams the rigid one.
"""

from __future__ import annotations

import dataclasses
from types import SimpleNamespace

import control
import numpy as np
import pytest

from ahv.analysis.linearize import linearize
from ahv.analysis.modes import LABEL_ORDER, PAPER_TABLE_2, Mode, modes, modes_table
from ahv.analysis.trim import trim
from ahv.dynamics import DynamicModel, DynamicsOptions
from ahv.dynamics.eom import DP
from ahv.forces.model import ForceModel
from ahv.forces.structure import beam_modes
from ahv.vehicle import Vehicle

MACH, ALT = 8.0, 26_000.0
KINDS = ("rigid", "weak", "strong")


# --- fixtures: trimmed operating points (ahv.analysis.trim) and their modes ---------------------------------
@pytest.fixture(scope="module")
def systems():
    """{kind: (DynamicModel, OperatingPoint, LinearModel, list[Mode])} at M 8 / 26 km, default options."""
    out = {}
    for kind in KINDS:
        dyn = DynamicModel(kind)
        op = trim(dyn, MACH, ALT)
        lin = linearize(dyn, op)
        out[kind] = (dyn, op, lin, modes(lin))
    return out


def _by_label(mode_list, label):
    return [m for m in mode_list if m.label == label]


def _multiplicity(mode_list):
    return sum(2 if m.pair else 1 for m in mode_list)


def _fmt(lam: complex) -> str:
    lam = complex(lam)
    return f"{lam.real:.4g} ± {abs(lam.imag):.4g}i" if lam.imag else f"{lam.real:.4g}"


# --- representation -----------------------------------------------------------------------------------------
@pytest.mark.parametrize("kind", KINDS)
def test_every_eigenvalue_once(systems, kind):
    _, _, lin, ms = systems[kind]
    assert all(isinstance(m, Mode) for m in ms)
    assert _multiplicity(ms) == lin.n_states
    listed = []
    for m in ms:
        listed.append(m.eigenvalue)
        if m.pair:
            assert m.imag > 0 and m.eigenvalue.imag == m.imag
            assert m.time_constant_s is None and m.period_s == pytest.approx(2 * np.pi / m.imag)
            listed.append(m.eigenvalue.conjugate())
        else:
            assert m.imag == 0.0 and m.period_s is None
            assert m.time_constant_s == pytest.approx(-1.0 / m.real)
            assert m.zeta == pytest.approx(-np.sign(m.real))
        assert m.wn_rad_s == pytest.approx(abs(m.eigenvalue))
        assert sum(m.participation.values()) == pytest.approx(1.0)
        assert set(m.participation) == set(lin.state_names)
        assert m.dominant_state == max(m.participation, key=m.participation.get)
        np.testing.assert_allclose(lin.A @ m.eigenvector, m.eigenvalue * m.eigenvector,
                                   atol=1e-8 * np.abs(lin.A).max())  # fmt: skip
    np.testing.assert_allclose(
        np.sort_complex(np.array(listed)), np.sort_complex(lin.eigenvalues()), rtol=1e-10
    )
    order = [LABEL_ORDER.index(m.label) for m in ms]
    assert order == sorted(order)


@pytest.mark.parametrize("kind", KINDS)
def test_matches_control_damp(systems, kind):
    _, _, lin, ms = systems[kind]
    wn, zeta, poles = control.damp(lin.to_control(), doprint=False)
    for m in ms:
        k = int(np.argmin(np.abs(poles - m.eigenvalue)))
        assert abs(poles[k] - m.eigenvalue) <= 1e-9 * max(1.0, abs(m.eigenvalue))
        assert m.wn_rad_s == pytest.approx(wn[k], rel=1e-9)
        assert m.zeta == pytest.approx(zeta[k], rel=1e-7, abs=1e-12)


def test_labels_follow_eigenvectors_not_positions(systems):
    """Reordering the states (a permutation similarity) changes no label, eigenvalue or participation."""
    _, _, lin, ms = systems["weak"]
    perm = np.array([8, 3, 0, 6, 2, 5, 1, 7, 4])
    names = tuple(lin.state_names[i] for i in perm)
    shuffled = modes(SimpleNamespace(A=lin.A[np.ix_(perm, perm)], state_names=names, model="weak"))
    assert [m.label for m in shuffled] == [m.label for m in ms]
    for a, b in zip(shuffled, ms, strict=True):
        assert a.eigenvalue == pytest.approx(b.eigenvalue, rel=1e-8)
        for n in lin.state_names:
            assert a.participation[n] == pytest.approx(b.participation[n], abs=1e-8)


def test_participation_is_scale_invariant(systems):
    """Participation factors do not depend on the units of the states (diagonal similarity)."""
    _, _, lin, ms = systems["rigid"]
    s = np.array([1e-3, 57.3, 57.3, 3.28, 57.3])  # km/s, deg, deg/s, ft, deg
    scaled = modes(SimpleNamespace(A=(s[:, None] * lin.A) / s[None, :], state_names=lin.state_names,
                                   model="rigid"))  # fmt: skip
    for a, b in zip(scaled, ms, strict=True):
        assert a.label == b.label
        for n in lin.state_names:
            assert a.participation[n] == pytest.approx(b.participation[n], abs=1e-7)


def test_other_label_for_mixed_modes():
    """A mode spread evenly over a short-period, a trajectory and a flex state (no group >= 1/2): "other"."""
    q = np.linalg.qr(np.column_stack([np.ones(3), [1.0, 0.0, -1.0], [1.0, -2.0, 1.0]]))[0]
    a = q @ np.diag([-3.0, -1.0, -2.0]) @ q.T  # symmetric: participation = squared eigenvector entries
    ms = modes(SimpleNamespace(A=a, state_names=("alpha", "V", "eta_f"), model="weak"))
    (mixed,) = [m for m in ms if m.real == pytest.approx(-3.0)]
    assert mixed.label == "other"
    assert all(v == pytest.approx(1 / 3) for v in mixed.participation.values())
    assert ms[-1] is mixed  # "other" sorts last


def test_modes_table(systems):
    text = modes_table(systems["weak"][3])
    lines = text.splitlines()
    assert lines[0].split()[0] == "mode" and "zeta" in lines[0] and "wn [rad/s]" in lines[0]
    assert len(lines) == 2 + len(systems["weak"][3])
    assert "±" in text and "flex" in text and "short period" in text and "phugoid" in text
    assert modes_table([]).count("\n") == 1
    d = systems["weak"][3][0].to_dict()
    assert set(d) >= {"label", "real", "imag", "wn_rad_s", "zeta", "pair", "participation"}


# --- structure at M 8 / 26 km (paper Table 2 rows) ---------------------------------------------------------
def test_rigid_structure(systems):
    _, _, lin, ms = systems["rigid"]
    assert [m.label for m in ms] == ["short period", "short period", "phugoid", "altitude"]
    sp = _by_label(ms, "short period")
    assert all(not m.pair for m in sp)
    unstable = [m for m in sp if m.real > 0]
    stable = [m for m in sp if m.real < 0]
    assert len(unstable) == 1 and len(stable) == 1
    ratio = unstable[0].real / -stable[0].real
    assert 0.7 < ratio < 1.3  # similar magnitude (paper: 1.20 / 1.25)
    assert 0.5 < stable[0].wn_rad_s < 5.0
    (ph,) = _by_label(ms, "phugoid")
    assert ph.pair and ph.wn_rad_s < 0.1 and abs(ph.zeta) < 0.1
    (alt,) = _by_label(ms, "altitude")
    assert not alt.pair and abs(alt.real) < 1e-2
    # the short period is alpha/q; the slow modes live on V, h, theta
    assert sp[0].participation["alpha"] + sp[0].participation["q"] > 0.9
    assert ph.participation["h"] + ph.participation["theta"] + ph.participation["V"] > 0.9


def test_weak_flex_modes(systems):
    dyn, _, _, ms = systems["weak"]
    fore, aft = beam_modes(dyn.force_model.vehicle)
    assert fore.omega == pytest.approx(16.03, rel=1e-3) and aft.omega == pytest.approx(19.57, rel=1e-3)
    flex = sorted(_by_label(ms, "flex"), key=lambda m: m.wn_rad_s)
    assert len(flex) == 2 and all(m.pair for m in flex)
    for m, beam, state in ((flex[0], fore, "eta_f"), (flex[1], aft, "eta_a")):
        assert abs(m.wn_rad_s / beam.omega - 1) < 0.10
        assert 0 < m.zeta < 0.1
        assert m.participation[state] + m.participation[state + "_dot"] > 0.9
    assert len(_by_label(ms, "short period")) == 2
    assert not _by_label(ms, "aeroelastic")


def test_strong_flex_differs_from_weak(systems):
    weak = sorted(_by_label(systems["weak"][3], "flex"), key=lambda m: m.wn_rad_s)
    strong = sorted(_by_label(systems["strong"][3], "aeroelastic"), key=lambda m: m.wn_rad_s)
    assert not _by_label(systems["strong"][3], "flex")
    assert _multiplicity(strong) == 4  # the four modal states
    print("\nflex modes, weak -> strong (default options):")
    for name, group in (("weak", weak), ("strong", strong)):
        for m in group:
            print(f"  {name:6s} {m.eigenvalue_str():18s} wn {m.wn_rad_s:7.3f} rad/s  zeta {m.zeta:+.4f}  "
                  f"({m.dominant_state})")  # fmt: skip
    w_weak = np.array([m.wn_rad_s for m in weak])
    for m in strong:
        nearest = np.min(np.abs(w_weak / m.wn_rad_s - 1))
        print(f"  strong wn {m.wn_rad_s:.3f}: nearest weak flex frequency differs by {100 * nearest:.1f} %")
        assert nearest > 0.01


# --- model cross-checks -------------------------------------------------------------------------------------
def test_strong_with_zero_coupling_is_weak():
    """Strong model with lambda = psi = 0 == weak model with the centripetal V-dot term (which the strong
    model's F_x contains). The one remaining difference is the eta^2 inertia of Eq. (2)'s pitch equation
    (I_y + eta_f^2 + eta_a^2, ~1e-5 I_y): compensating I_y makes the match exact."""
    weak = DynamicModel("weak", options=DynamicsOptions(v_centripetal=True))
    op = trim(weak, MACH, ALT)
    strong = DynamicModel("strong").with_parameters(
        {k: 0.0 for k in (DP.LAMBDA_F, DP.LAMBDA_A, DP.PSI_F, DP.PSI_A)}
    )
    op_s = trim(strong, MACH, ALT)
    np.testing.assert_allclose(op_s.x, op.x, rtol=1e-7, atol=1e-10)
    np.testing.assert_allclose(op_s.u, op.u, rtol=1e-7)
    e_weak = linearize(weak, op).eigenvalues()
    e_strong = linearize(strong, op).eigenvalues()
    rel = np.max(np.abs(e_strong - e_weak) / np.abs(e_weak))
    strong = strong.with_parameters({DP.IY: strong.dp[DP.IY] - (op.x[5] ** 2 + op.x[7] ** 2)})
    e_comp = linearize(strong, op).eigenvalues()
    rel_comp = np.max(np.abs(e_comp - e_weak) / np.abs(e_weak))
    print(f"\nstrong(lambda=psi=0) vs weak(v_centripetal): max rel. eigenvalue difference {rel:.2e}, "
          f"with I_y - eta^2 compensation {rel_comp:.2e}")  # fmt: skip
    assert rel < 1e-4
    assert rel_comp < 1e-7
    labels_w = [m.label for m in modes(linearize(weak, op))]
    assert labels_w.count("flex") == 2


def test_stiff_beams_give_rigid(systems):
    """Weak model with EI x 1e6: the rigid model's 5 eigenvalues plus two very fast flex pairs."""
    veh = Vehicle()
    stiff = dataclasses.replace(veh, structure=dataclasses.replace(veh.structure, EI=veh.structure.EI * 1e6))
    dyn = DynamicModel("weak", force_model=ForceModel(stiff))
    op = trim(dyn, MACH, ALT)
    assert abs(op.eta_f) < 1e-4 and abs(op.eta_a) < 1e-4
    np.testing.assert_allclose(op.u, systems["rigid"][1].u, rtol=1e-4)
    ms = modes(linearize(dyn, op))
    rigid = systems["rigid"][3]
    flex = _by_label(ms, "flex")
    assert len(flex) == 2 and all(m.pair and m.wn_rad_s > 1e4 for m in flex)
    rest = [m for m in ms if m.label != "flex"]
    assert [m.label for m in rest] == [m.label for m in rigid]
    for a, b in zip(rest, rigid, strict=True):
        assert abs(a.eigenvalue - b.eigenvalue) <= 1e-4 * abs(b.eigenvalue)
    err = max(abs(a.eigenvalue - b.eigenvalue) / abs(b.eigenvalue) for a, b in zip(rest, rigid, strict=True))
    print(f"\nweak with EI x 1e6 vs rigid: max rel. eigenvalue difference {err:.2e}; flex wn "
          f"{', '.join(f'{m.wn_rad_s:.4g}' for m in flex)} rad/s")  # fmt: skip


def test_strong_reading_options(systems):
    """Report the SCFDM aeroelastic modes for each documented reading (model notes §5.3). With psi_a of the
    opposite sign to psi_f (psi_a_sign=-1, the kinetic-energy form) both aeroelastic modes are oscillatory;
    the printed same-sign form is reported only."""
    print("\nSCFDM aeroelastic modes by reading option (paper: -2.344 ± 44.9i, -1.112 ± 26.045i):")
    for sign in (1, -1):
        for gravity in ("once", "printed"):
            dyn = DynamicModel("strong", options=DynamicsOptions(psi_a_sign=sign, strong_gravity=gravity))
            op = trim(dyn, MACH, ALT)
            ms = modes(linearize(dyn, op))
            ae = _by_label(ms, "aeroelastic")
            sp = _by_label(ms, "short period")
            print(f"  psi_a_sign={sign:+d} strong_gravity={gravity!r:9s}: alpha {op.alpha_deg:.3f} deg; "
                  f"aeroelastic {', '.join(m.eigenvalue_str() for m in ae)}; "
                  f"short period {', '.join(m.eigenvalue_str() for m in sp)}")  # fmt: skip
            assert _multiplicity(ae) == 4
            if sign == -1:
                assert len(ae) == 2 and all(m.pair and 0 < m.zeta < 0.2 for m in ae)


# --- report against paper Table 2 (printed, not asserted) --------------------------------------------------
def test_report_against_paper_table_2(systems):
    lines = ["", f"eigenvalues at M {MACH:g}, {ALT / 1e3:g} km: ours vs paper Table 2"]
    for kind in KINDS:
        _, op, _, ms = systems[kind]
        lines.append(f"--- {kind} ({op!r})")
        lines.append(modes_table(ms))
        for label, paper in PAPER_TABLE_2[kind].items():
            ours = ", ".join(m.eigenvalue_str() for m in _by_label(ms, label)) or "(none)"
            lines.append(f"  {label:13s} ours: {ours:40s} paper: {', '.join(_fmt(p) for p in paper)}")
    print("\n".join(lines))
    assert set(PAPER_TABLE_2) == set(KINDS)
