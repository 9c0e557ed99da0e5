"""The controller seam: the paper's controller behind the interface, the plain-Python loop, a user controller
from a file, the LQR baseline, bad controllers, and the plant as a python-control system."""

import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from ahv.analysis.linearize import linearize
from ahv.analysis.trim import trim
from ahv.control.compiled import controller_step
from ahv.control.interface import COMMANDS, MEASUREMENTS, N_Y, ControllerSetup
from ahv.control.lqr import LQRConfig, LQRController
from ahv.control.ptsmc import KIND as PTSMC
from ahv.control.ptsmc import PaperController, PTSMCConfig
from ahv.dynamics import DynamicModel
from ahv.errors import ConfigError
from ahv.sim.closed_loop import BASE_CHANNELS
from ahv.sim.metrics import compute_metrics
from ahv.sim.scenario import Flight, Scenario, load_scenario
from ahv.sim.simulate import simulate
from ahv.units import DEG

N_DESIGN = 5  # the LQR's design states (V, alpha, q, gamma, h)

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "pi_controller.py"


def short(name: str, seconds: float, source: str = "direct"):
    return load_scenario(name).model_copy(update={"duration_s": seconds, "force_source": source})


# --- the paper's controller through the seam ----------------------------------------------------------------
@pytest.mark.parametrize(
    ("source", "t_s", "v", "alpha", "delta_e"),
    [
        # fig3 channels at 10 and 100 s, measured before the controller moved behind the interface
        # (commit 7e0198e, this machine): the seam must not change the paper's controller. The sliding-mode
        # loop amplifies last-bit differences (another CPU's libm), hence 1e-7 and not 1e-12 here; on the
        # machine of the commit the results are identical bit for bit (docs/controller.md). The table rows
        # measured then belonged to the former default grid (replaced by the flight-envelope grid, issue
        # 13); table and direct runs go through the same compiled loop and controller.
        ("direct", 10.0, 2405.9139149643693, 0.04878052181259097, 0.2655422572461945),
        ("direct", 100.0, 2442.840341889808, 0.04873832632477782, 0.2246171721361902),
    ],
)
def test_paper_controller_results_unchanged_by_the_seam(source, t_s, v, alpha, delta_e):
    r = simulate(load_scenario("fig3").model_copy(update={"force_source": source}))
    i = int(round(t_s * 100))
    assert r.status == "ok"
    assert r["V"][i] == pytest.approx(v, rel=1e-7)
    assert r["alpha"][i] == pytest.approx(alpha, rel=1e-7)
    assert r["delta_e"][i] == pytest.approx(delta_e, rel=1e-6)


def test_result_channels_are_the_plants_then_the_controllers():
    r = simulate(short("fig3", 0.05))
    assert r.names == BASE_CHANNELS + PaperController.channels
    assert r.info["controller"] == "ptsmc"
    lqr = simulate(short("fig3", 0.05), controller=LQRConfig())
    assert lqr.names == BASE_CHANNELS + LQRController.channels
    assert "sigma_V" not in lqr.channels


class WrappedPaperController:
    """The compiled paper controller driven from Python through the plain-Python interface: the Python loop
    must reproduce the fused kernel (same arithmetic, sample and hold, forward Euler of the states)."""

    channels = PaperController.channels

    def __init__(self, dt_s):
        self.dt = dt_s

    def reset(self, trim_op):
        self.design = DynamicModel("rigid")
        ctrl = PaperController(PTSMCConfig())
        self.cp, self.c = ctrl.parameters(), ctrl.initial_state()
        self.cdot, self.cmd, self.diag = np.zeros(self.c.size), np.zeros(2), np.zeros(len(self.channels))
        self.first = True

    def step(self, t, y, r):
        if not self.first:
            self.c += 1 * self.dt * self.cdot  # the kernel's forward Euler, in its order of operations
        yv = np.full(N_Y, np.nan)
        for i, name in enumerate(MEASUREMENTS):
            yv[i] = y[name]
        rv = np.array([r[name] for name in COMMANDS])
        st = controller_step(PTSMC, t, yv, rv, self.first, self.cp, self.c, self.cdot, self.cmd, self.diag,
                             self.design.arrays, np.empty((4, 4)))  # fmt: skip
        assert st == 0
        self.first = False
        return self.cmd[0], self.cmd[1]

    def diagnostics(self):
        return self.diag


def test_python_loop_reproduces_the_fused_kernel():
    s = short("fig3", 2.0)
    fused = simulate(s)
    looped = simulate(s, controller=WrappedPaperController(s.dt_s))
    assert looped.status == "ok" and looped.info["controller"] == "WrappedPaperController"
    for name in ("V", "alpha", "q", "eta_f", "delta_e", "phi", "delta_e_cmd", "phi_cmd", "sigma_q"):
        np.testing.assert_allclose(looped[name], fused[name], rtol=1e-12, atol=1e-15, err_msg=name)


def test_python_loop_follows_the_moving_throttle_limit():
    """From M 6 / 24 km the throttle's limit is the choking limit (0.49-0.52, re-evaluated every 10 ms):
    the Python loop, called once per sample, must hold the same limit between its evaluations as the fused
    kernel, or the plant runs past choking."""
    s = short("fig3", 8.0).model_copy(update={"flight": Flight(mach=6.0, altitude_m=24_000.0)})
    fused = simulate(s)
    looped = simulate(s, controller=WrappedPaperController(s.dt_s))
    assert fused.status == "ok" and looped.status == "ok", looped.message
    assert fused["phi_limit"].min() < 0.5 and np.max(fused["phi_cmd"] - fused["phi_limit"]) > 0.3
    for name in ("V", "alpha", "phi", "phi_limit", "phi_cmd", "sigma_q"):
        np.testing.assert_allclose(looped[name], fused[name], rtol=1e-12, atol=1e-15, err_msg=name)


# --- a user's controller from a file ------------------------------------------------------------------------
def _pi_scenario(tmp_path, seconds=100.0, extra=""):
    text = (ROOT / "examples" / "fig3-pi.toml").read_text()
    text = text.replace('object = "pi_controller.py:PIController"', f'object = "{EXAMPLE}:PIController"')
    text = text.replace('force_source = "table"', 'force_source = "direct"')
    text = text.replace("duration_s = 100.0", f"duration_s = {seconds}")
    path = tmp_path / "pi.toml"
    path.write_text(text + extra)
    return path


def test_user_controller_from_a_file_and_as_an_object_give_the_same_run(tmp_path):
    s = load_scenario(_pi_scenario(tmp_path))
    from_file = simulate(s)
    assert from_file.status == "ok", from_file.message
    assert from_file.names == BASE_CHANNELS + ("int_e_V", "int_e_alpha")
    # its tracking (whatever it is) and that its throttle never exceeds the limit
    assert abs(from_file["V"][-1] - from_file["V_cmd"][-1]) < 2.0
    assert np.all(from_file["phi"] <= from_file["phi_limit"] + 1e-12)

    sys.path.insert(0, str(EXAMPLE.parent))
    try:
        from pi_controller import PIController
    finally:
        sys.path.pop(0)
    obj = PIController(**s.controller.parameters)
    as_object = simulate(s, controller=obj)
    np.testing.assert_array_equal(as_object["V"], from_file["V"])  # the same Python code run twice
    np.testing.assert_array_equal(as_object["delta_e_cmd"], from_file["delta_e_cmd"])


def test_relative_object_path_is_relative_to_the_scenario_file():
    s = load_scenario(ROOT / "examples" / "fig3-pi.toml")
    assert s.controller.object == f"{EXAMPLE.resolve()}:PIController"


class Sampled:
    """A controller with its own sample time: commands held over 10 ms."""

    dt_s = 0.01

    def __init__(self):
        self.calls = []

    def reset(self, trim_op):
        self.u = tuple(float(u) for u in trim_op.u)

    def step(self, t, y, r):
        self.calls.append(t)
        assert set(y) == set(MEASUREMENTS) and set(r) == set(COMMANDS)  # no eta unless declared
        return self.u


def test_sample_time_and_measured_outputs():
    ctrl = Sampled()
    r = simulate(short("fig3", 0.1), controller=ctrl)
    assert r.status == "ok"
    # samples at 0, 10, ... 100 ms (the last step is a sample too: its saved row holds the commands)
    np.testing.assert_allclose(ctrl.calls, np.arange(11) * 0.01, atol=1e-12)


class Raising:
    def reset(self, trim_op):
        self.u = tuple(float(u) for u in trim_op.u)

    def step(self, t, y, r):
        if t > 0.0499:
            raise RuntimeError("deliberate failure")
        return self.u


def test_a_controller_that_raises_ends_the_run_with_status_error_and_keeps_the_rows():
    r = simulate(short("fig3", 1.0), controller=Raising())
    assert r.status == "error"
    assert "Raising.step raised at t = 0.050 s: RuntimeError: deliberate failure" in r.message
    assert 4 <= len(r.t) <= 6  # rows up to the failing sample (100 Hz) are kept


# --- bad controllers: one line, exit code != 0, no traceback ------------------------------------------------
BAD = {
    "missing file": ('object = "no_such_file.py:X"', "does not exist"),
    "missing class": (f'object = "{EXAMPLE}:NoSuchClass"', "has no attribute 'NoSuchClass'"),
    "missing module": ('object = "no_such_module_xyz:Ctrl"', "cannot import module 'no_such_module_xyz'"),
    "bad parameters": (
        f'object = "{EXAMPLE}:PIController"\n[controller.parameters]\nkp = 1',
        "constructing it",
    ),
}


def _bad_scenario(tmp_path, body):
    path = tmp_path / "bad.toml"
    path.write_text(
        f'name = "bad"\nduration_s = 0.1\nforce_source = "direct"\n[controller]\ntype = "python"\n{body}\n'
    )
    return path


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_controller_objects_are_one_line_errors(tmp_path, case):
    body, needle = BAD[case]
    r = subprocess.run([sys.executable, "-m", "ahv", "simulate", str(_bad_scenario(tmp_path, body)), "--out",
                        str(tmp_path / "o")], capture_output=True, text=True, timeout=300)  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert "Traceback" not in r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("ahv: error: ") and needle in lines[0], r.stderr


def test_wrong_method_signature_is_named(tmp_path):
    code = tmp_path / "c.py"
    code.write_text(
        "class C:\n    def reset(self, trim):\n        pass\n    def step(self, t, y):\n        return 0, 0\n"
    )
    with pytest.raises(ConfigError, match=r"step\(\) takes 2 argument\(s\), expected 3 \(t, y, r\)"):
        load_scenario(_bad_scenario(tmp_path, f'object = "{code}:C"')).controller.build()


def test_controller_raising_in_the_cli_exits_3_and_saves_the_partial_result(tmp_path):
    code = tmp_path / "boom.py"
    code.write_text(
        "class Boom:\n    def reset(self, trim):\n        self.u = tuple(trim.u)\n"
        "    def step(self, t, y, r):\n        if t > 0.02:\n            raise ValueError('boom')\n"
        "        return self.u\n"
    )
    out = tmp_path / "o"
    scenario = _bad_scenario(tmp_path, f'object = "{code}:Boom"')
    cmd = [sys.executable, "-m", "ahv", "simulate", str(scenario), "--out", str(out), "--no-plot"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode != 0 and "Traceback" not in r.stderr
    assert "Boom.step raised at t = 0.021 s: ValueError: boom" in r.stderr
    assert (out / "bad.csv").is_file()


# --- the LQR baseline ---------------------------------------------------------------------------------------
@pytest.mark.parametrize("source", ["direct", "table"])
@pytest.mark.parametrize("name", ["fig3", "fig4"])
def test_lqr_runs_and_tracks(name, source):
    r = simulate(load_scenario(name).model_copy(update={"force_source": source}), controller=LQRConfig())
    assert r.status == "ok", r.message
    m = compute_metrics(r)
    assert abs(r["V"][-1] - r["V_cmd"][-1]) < 1.0
    assert abs(r["alpha"][-1] - r["alpha_cmd"][-1]) / DEG < 0.05
    assert math.isfinite(m["V_settling_time_1ms_s"])
    assert np.all(r["phi"] <= r["phi_limit"] + 1e-12)
    # the elevator command stays inside Table 5's +-30 deg (measured 4.0 to 17.0 deg), so its clip to the
    # position limits never acts on these runs
    assert np.max(np.abs(r["delta_e_unsat"])) < 30.0 * DEG
    np.testing.assert_array_equal(r["delta_e_cmd"], r["delta_e_unsat"])


class _Table5LimitsLQR(LQRController):
    """The LQR with paper Table 5's elevator limits whatever the scenario's (the behaviour before the
    scenario's ``[actuators]`` reached the controller)."""

    def parameters(self, setup):
        import dataclasses

        from ahv.dynamics.actuators import ActuatorParams

        return super().parameters(dataclasses.replace(setup, actuators=ActuatorParams()))


@pytest.mark.parametrize("source", ["direct", "table"])
def test_lqr_takes_the_elevator_limits_from_the_scenario(source):
    """fig3's alpha step (+1 deg, V held, so the throttle stays inside its limits and leaves the integrals
    alone) with the elevator's lower limit raised to 10 deg in ``[actuators]``. Measured 2026-12-25 (table
    / direct): the LQR's first command, -1.05 / -0.98 deg (unclipped, ``delta_e_unsat``), is clipped to the
    scenario's 10 deg, not to Table 5's -30; the elevator sits on 10 deg for 0.10 / 0.11 s and never goes
    below; while the command is below 10 deg (the first 0.26 s) the anti-windup holds both integrals at
    exactly zero; the alpha overshoot is 0.187 / 0.189 deg, against 0.344 / 0.347 deg with Table 5's limits
    in the anti-windup (:class:`_Table5LimitsLQR`, whose alpha integral winds up to -0.0042 rad s there)."""
    s = load_scenario("fig3")
    data = s.model_dump()
    data["commands"] = {**data["commands"], "velocity": []}
    s = Scenario.model_validate(
        {**data, "force_source": source, "actuators": {"delta_e_min_deg": 10.0, "delta_e_max_deg": 30.0}}
    )
    lo, hi = 10.0 * DEG, 30.0 * DEG
    r = simulate(s, controller=LQRController(LQRConfig()))
    assert r.status == "ok", r.message
    m = compute_metrics(r)  # against the scenario's limits
    # the position: on the scenario's limit, never beyond it
    assert np.all(r["delta_e"] >= lo - 1e-12)
    assert 0.05 < m["delta_e_saturation_time_s"] < 0.2
    # the command: the unclipped law clipped to the scenario's limits
    assert r["delta_e_unsat"][0] < 0.0
    np.testing.assert_array_equal(r["delta_e_cmd"], np.clip(r["delta_e_unsat"], lo, hi))
    # the anti-windup: frozen integrals while the command is below the scenario's lower limit
    below = np.flatnonzero(r["delta_e_unsat"] > lo)[0]
    assert below > 10 and np.all(r["alpha"][:below] < r["alpha_cmd"][:below])  # integrating would move them
    assert np.all(r["int_e_alpha"][:below] == 0.0) and np.all(r["int_e_V"][:below] == 0.0)
    assert m["alpha_overshoot_deg"] < 0.25
    assert abs(r["V"][-1] - r["V_cmd"][-1]) < 0.1
    assert abs(r["alpha"][-1] - r["alpha_cmd"][-1]) / DEG < 0.1
    # the former behaviour winds the alpha integral up and overshoots more
    old = simulate(s, controller=_Table5LimitsLQR(LQRConfig()))
    assert np.any(old["int_e_alpha"][:below] < 0.0)
    assert compute_metrics(old)["alpha_overshoot_deg"] > m["alpha_overshoot_deg"] + 0.1


def test_lqr_gain_is_control_lqr_of_the_augmented_rigid_model():
    """Oracle: K solves the continuous algebraic Riccati equation of the design (scipy), and the closed loop
    on the linearised rigid, weak and strong models at M 8 / 26 km is stable."""
    import scipy.linalg

    from ahv.control.lqr import N_I, N_X, design_matrices

    plant = DynamicModel("strong")
    setup = ControllerSetup(trim=trim(plant, 8.0, 26_000.0), design=DynamicModel("rigid"), dt_s=1e-3)
    ctrl = LQRController(LQRConfig())
    k = ctrl.design(setup)
    a, b = design_matrices(setup)
    n = N_X + N_I
    a_aug = np.zeros((n, n))
    a_aug[:N_X, :N_X] = a
    a_aug[N_X, 0] = a_aug[N_X + 1, 1] = 1.0
    b_aug = np.vstack([b, np.zeros((N_I, 2))])
    q, r = LQRConfig().weights()
    p = scipy.linalg.solve_continuous_are(a_aug, b_aug, q, r)
    np.testing.assert_allclose(k, np.linalg.solve(r, b_aug.T @ p), rtol=1e-6)
    for kind in ("rigid", "weak", "strong"):
        dyn = DynamicModel(kind)
        lin = linearize(dyn, trim(dyn, 8.0, 26_000.0))
        names = list(lin.state_names)
        m = lin.A.shape[0]
        c = np.zeros((N_X, m))
        for i, s in enumerate(("V", "alpha", "q")):
            c[i, names.index(s)] = 1.0
        c[3, names.index("theta")], c[3, names.index("alpha")] = 1.0, -1.0  # gamma
        c[4, names.index("h")] = 1.0
        acl = np.zeros((m + N_I, m + N_I))
        acl[:m, :m] = lin.A
        acl[m, :m], acl[m + 1, :m] = c[0], c[1]
        cc = np.zeros((n, m + N_I))
        cc[:N_X, :m] = c
        cc[N_X:, m:] = np.eye(N_I)
        bb = np.vstack([lin.B, np.zeros((N_I, 2))])
        assert np.linalg.eigvals(acl - bb @ k @ cc).real.max() < 0.0, kind


def _oracle_gain(dyn, mach, altitude_m, with_h=True):
    """The LQR gain designed here without ``ahv.control.lqr``: trim and linearise ``dyn``, change theta to
    gamma = theta - alpha, augment with the V and alpha error integrals, K = R^-1 B' P with P from scipy's
    continuous algebraic Riccati solver, and ``LQRConfig()``'s Bryson weights. ``with_h=False``: the design
    states without h (its row, column and weight dropped); K is then 2 x 6."""
    import scipy.linalg

    lin = linearize(dyn, trim(dyn, mach, altitude_m))
    names = list(lin.state_names)
    t = np.zeros((5, len(names)))  # rows: V, alpha, q, gamma, h
    for i, s in enumerate(("V", "alpha", "q", "theta", "h")):
        t[i, names.index(s)] = 1.0
    t[3, names.index("alpha")] = -1.0
    keep = [0, 1, 2, 3, 4] if with_h else [0, 1, 2, 3]
    n = len(keep)
    a_aug = np.zeros((n + 2, n + 2))
    a_aug[:n, :n] = (t @ lin.A @ np.linalg.inv(t))[np.ix_(keep, keep)]
    a_aug[n, 0] = a_aug[n + 1, 1] = 1.0
    b_aug = np.vstack([(t @ lin.B)[keep], np.zeros((2, 2))])
    q, r = LQRConfig().weights()
    q = q[np.ix_(keep + [5, 6], keep + [5, 6])]
    return np.linalg.solve(r, b_aug.T @ scipy.linalg.solve_continuous_are(a_aug, b_aug, q, r))


@pytest.mark.parametrize("source", ["direct", "table"])
@pytest.mark.parametrize(("mach", "altitude_m"), [(6.5, 24_000.0), (6.0, 22_000.0)])
def test_lqr_through_simulate_off_the_design_point_uses_the_gain_of_its_trim(mach, altitude_m, source):
    """fig3's commands from M 6.5 / 24 km and M 6 / 22 km: the gain the run used is the design at the
    scenario's trim (oracle: :func:`_oracle_gain` on the run's rigid design model, the direct forces or the
    default table's eta = 0 slice), not the M 8 / 26 km one, and the run tracks.

    Measured (2026-12-25, both sources): the run's gain equals the oracle's bit for bit (python-control
    0.10 without slycot solves the Riccati equation with the same scipy routine); the M 8 / 26 km gain of
    the same source differs from it by 1.2 to 47 element-wise at most (the alpha -> Phi gain; 11 or 12 of
    the 14 entries by more than 1 %), by 3.0 % to 7.7 % in Frobenius norm. After 100 s: V error -0.06 /
    -0.03 m/s, alpha error +0.062 / +0.081 deg (M 6.5 / M 6; still drifting with the slow altitude mode),
    V within 1 m/s from 24 / 21 s; the elevator command stays below 19.0 deg (never near +-30 deg)."""
    from ahv.forces.model import ForceModel
    from ahv.table import cached_table

    s = load_scenario("fig3")
    s = Scenario.model_validate(
        {**s.model_dump(), "flight": {"mach": mach, "altitude_m": altitude_m}, "force_source": source}
    )
    ctrl = LQRController(LQRConfig())
    r = simulate(s, controller=ctrl)
    assert r.status == "ok", r.message
    tab = cached_table(ForceModel()).rigid_slice() if source == "table" else None
    k = _oracle_gain(DynamicModel("rigid", table=tab), mach, altitude_m)
    np.testing.assert_allclose(ctrl.gain, k, rtol=1e-6)  # room for another Riccati solver (slycot)
    k_8 = _oracle_gain(DynamicModel("rigid", table=tab), 8.0, 26_000.0)
    assert np.max(np.abs(k - k_8) / np.abs(k_8)) > 1.0  # 1e6 times the tolerance above
    assert np.linalg.norm(k - k_8) / np.linalg.norm(k_8) > 0.02
    assert abs(r["V"][-1] - r["V_cmd"][-1]) < 0.1
    last = r.t >= r.t[-1] - 10.0
    assert np.max(np.abs(r["alpha"][last] - r["alpha_cmd"][last])) / DEG < 0.1
    assert compute_metrics(r)["V_settling_time_1ms_s"] < 30.0
    assert np.all(r["phi"] <= r["phi_limit"] + 1e-12)
    assert np.max(np.abs(r["delta_e_unsat"])) < 20.0 * DEG


def _closed_loop_eigenvalues(a, b, c, gain):
    """Eigenvalues of ``dx/dt = a x + b u`` with the two error integrals ``d/dt (int e_V, int e_alpha) = (c[0]
    x, c[1] x)`` and ``u = -gain [c x, int e_V, int e_alpha]`` (``c``: the measured design states)."""
    n_x, m = c.shape
    acl = np.zeros((m + 2, m + 2))
    acl[:m, :m] = a
    acl[m, :m], acl[m + 1, :m] = c[0], c[1]
    cc = np.zeros((n_x + 2, m + 2))
    cc[:n_x, :m] = c
    cc[n_x:, m:] = np.eye(2)
    return np.linalg.eigvals(acl - np.vstack([b, np.zeros((2, 2))]) @ gain @ cc)


@pytest.mark.parametrize(
    ("mach", "altitude_m", "roots"),
    [
        # the unstable root [1/s] on the rigid, weak and strong models, measured with this test 2026-12-25
        (8.0, 26_000.0, (0.03478, 0.03452, 0.03353)),
        (6.5, 24_000.0, (0.03544, 0.03502, 0.03395)),
        (6.0, 22_000.0, (0.03572, 0.03531, 0.03400)),
    ],
)
def test_lqr_without_h_in_the_design_leaves_one_real_unstable_root(mach, altitude_m, roots):
    """The reason h is in the design (module docstring): the same design without h, closed on the full
    linearised models (h included; the flexible states of the weak and strong models get no feedback),
    has one real root in the right half plane, of the value measured here (rel 1 %); it comes from the
    altitude's effect on the forces (the h column of A, the density gradient): without that column it is
    gone. The design with h (the shipped one) is stable on all three, slowly (its slowest root)."""
    k_no_h = _oracle_gain(DynamicModel("rigid"), mach, altitude_m, with_h=False)
    k = _oracle_gain(DynamicModel("rigid"), mach, altitude_m)
    for kind, root in zip(("rigid", "weak", "strong"), roots, strict=True):
        dyn = DynamicModel(kind)
        lin = linearize(dyn, trim(dyn, mach, altitude_m))
        names = list(lin.state_names)
        c = np.zeros((N_DESIGN, lin.A.shape[0]))  # the measured design states V, alpha, q, gamma, h
        for i, s in enumerate(("V", "alpha", "q", "theta", "h")):
            c[i, names.index(s)] = 1.0
        c[3, names.index("alpha")] = -1.0
        ev = _closed_loop_eigenvalues(lin.A, lin.B, c[:4], k_no_h)
        unstable = ev[ev.real > 0.0]
        assert unstable.size == 1 and unstable[0].imag == 0.0, (kind, unstable)
        assert unstable[0].real == pytest.approx(root, rel=0.01), kind
        a_no_h = lin.A.copy()
        a_no_h[:, names.index("h")] = 0.0
        assert _closed_loop_eigenvalues(a_no_h, lin.B, c[:4], k_no_h).real.max() < 1e-9, kind
        slowest = _closed_loop_eigenvalues(lin.A, lin.B, c, k).real.max()
        assert slowest < 0.0, kind
        if kind == "rigid":  # the design's own loop: -0.00126, -0.00150, -0.00184 1/s measured
            assert -0.002 < slowest < -0.001


def test_a_tighter_lqr_design_saturates_the_elevator_and_diverges():
    """Why the Bryson weights are not tighter (docs/controller.md): alpha error 0.1 deg and delta_e 5 deg
    instead of 1 and 10 deg. On fig3 (direct forces) the unclipped elevator law asks for hundreds of degrees,
    the elevator sits on its limit and the run leaves the divergence bounds (measured 2026-12-25: 1.3 s on
    the limit, diverged at 4.2 s; on the table it leaves the force envelope's eta_a axis at 1.7 s)."""
    r = simulate(short("fig3", 10.0), controller=LQRConfig(alpha_error_deg=0.1, delta_e_deg=5.0))
    assert r.status == "diverged", r.message
    assert compute_metrics(r)["delta_e_saturation_time_s"] > 1.0
    assert np.max(np.abs(r["delta_e_unsat"])) > 100.0 * DEG


# --- the plant for python-control ---------------------------------------------------------------------------
@pytest.mark.parametrize("kind", ["rigid", "strong"])
def test_to_nlsys_linearises_like_ahv(kind):
    import control

    dyn = DynamicModel(kind)
    op = trim(dyn, 8.0, 26_000.0)
    sys_ = dyn.to_nlsys(op)
    assert sys_.state_labels == list(dyn.state_names) and sys_.input_labels == ["delta_e", "phi"]
    x0 = np.array([op.state_dict[s] for s in dyn.state_names])
    lin_pc = control.linearize(sys_, x0, op.u)
    ours = linearize(dyn, op)
    for got, want in ((lin_pc.A, ours.A), (lin_pc.B, ours.B)):
        np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5 * np.abs(want).max())


def test_to_nlsys_stays_at_trim_and_agrees_with_ahvs_integration():
    import control
    from scipy.integrate import solve_ivp

    dyn = DynamicModel("strong")
    op = trim(dyn, 8.0, 26_000.0)
    sys_ = dyn.to_nlsys(op)
    x0 = np.array([op.state_dict[s] for s in dyn.state_names])
    t = np.linspace(0.0, 2.0, 21)
    res = control.input_output_response(sys_, t, np.tile(op.u[:, None], (1, t.size)), x0,
                                        solve_ivp_kwargs={"rtol": 1e-10, "atol": 1e-12})  # fmt: skip
    scale = np.maximum(np.abs(x0), 1.0)
    assert np.max(np.abs(res.states[:, -1] - x0) / scale) < 1e-6  # stays at the trim
    ref = solve_ivp(lambda _t, x: dyn.rhs(x, op.u), (0.0, 2.0), op.x, rtol=1e-10, atol=1e-12, t_eval=t)
    np.testing.assert_allclose(res.states, ref.y, rtol=1e-6, atol=1e-9)


def test_to_nlsys_with_actuators():
    import control

    dyn = DynamicModel("rigid")
    op = trim(dyn, 8.0, 26_000.0)
    sys_ = dyn.to_nlsys(op, actuators=True)
    assert sys_.input_labels == ["delta_e_cmd", "phi_cmd"] and sys_.nstates == 9
    x0 = np.concatenate([op.x[:5], [op.u[0], 0.0, op.u[1], 0.0]])
    np.testing.assert_allclose(sys_._rhs(0.0, x0, op.u), 0.0, atol=1e-9)  # the trim is an equilibrium
    eq = control.find_operating_point(sys_, x0 * (1.0 + 1e-6), op.u, return_result=True)  # find_eqpt
    assert eq.result.success
    np.testing.assert_allclose(eq.states, x0, rtol=1e-6, atol=1e-9)
