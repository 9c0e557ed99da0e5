"""Closed-loop simulation: the paper's Fig. 2-4 behaviour, integrator accuracy, failure handling."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from ahv.analysis.trim import trim
from ahv.dynamics import DynamicModel
from ahv.dynamics.actuators import ActuatorParams
from ahv.sim.closed_loop import N_DIST, N_Z, _derivative, new_scratch, rk4_step
from ahv.sim.metrics import compute_metrics
from ahv.sim.scenario import InitialOffset, Plant, load_scenario
from ahv.sim.simulate import simulate

DEG = math.pi / 180


def direct(name, **update):
    """A built-in scenario on the direct force kernel (no table build needed)."""
    return load_scenario(name).model_copy(update={"force_source": "direct", **update})


@pytest.fixture(scope="module")
def fig3():
    return simulate(direct("fig3"))


def _check_actuator_limits(r):
    ap = ActuatorParams()
    tol = 1e-9
    assert np.all(np.abs(r["delta_e"]) <= ap.delta_e_max + tol)
    assert np.all(np.abs(r["delta_e_dot"]) <= ap.delta_e_rate_max * (1 + 1e-9))
    assert np.all((r["phi"] >= ap.phi_min - tol) & (r["phi"] <= ap.phi_max + tol))
    assert np.all(np.abs(r["phi_dot"]) <= ap.phi_rate_max * (1 + 1e-9))


def _oscillation(r, name, t0, t1):
    """RMS of eta minus its 2-s moving average over [t0, t1): the flexible oscillation left in the signal."""
    x, t = r[name], r.t
    window = int(round(2.0 / (t[1] - t[0])))
    smooth = np.convolve(x, np.ones(window) / window, mode="same")
    sel = (t >= t0) & (t < t1)
    return float(np.sqrt(np.mean((x[sel] - smooth[sel]) ** 2)))


def test_fig3_tracks_as_the_paper_reports(fig3):
    r = fig3
    assert r.status == "ok"
    t = r.t
    e_v = np.abs(r["V"] - r["V_cmd"])
    e_a = np.abs(r["alpha"] - r["alpha_cmd"]) / DEG
    # paper Section 5: V tracks the +50 m/s step within 40-50 s; issue: within 1 m/s by 60 s and staying
    assert np.all(e_v[t >= 60.0] < 1.0)
    # alpha overshoots early, then converges to its command (within 0.05 deg)
    overshoot = np.max(r["alpha"] - r["alpha_cmd"][-1]) / DEG
    assert overshoot > 0.0
    assert np.all(e_a[t >= 10.0] < 0.05)
    # the fuel actuator saturates at the start (paper: "reach the maximum throttle limit at the beginning")
    assert np.max(r["phi"]) == pytest.approx(0.55, abs=1e-9)
    _check_actuator_limits(r)
    # no growing oscillation of the beams: what is left late is smaller than what the steps excite early
    for name in ("eta_f", "eta_a"):
        assert _oscillation(r, name, 70.0, 98.0) <= _oscillation(r, name, 1.0, 29.0)


def test_fig4_still_tracks_under_perturbation_and_disturbance():
    r = simulate(direct("fig4"))
    assert r.status == "ok"
    t, e_v = r.t, np.abs(r["V"] - r["V_cmd"])
    e_a = np.abs(r["alpha"] - r["alpha_cmd"]) / DEG
    assert np.all(e_v[t >= 80.0] < 1.0)
    assert np.all(e_a[t >= 20.0] < 0.05)
    _check_actuator_limits(r)


def test_fig3_through_the_force_table_agrees_with_direct(fig3):
    r = simulate(load_scenario("fig3"))  # built-in: table source (default grid, cached)
    assert r.status == "ok"
    # table interpolation error near trim is 0.2-0.7 % RMS (tests/test_table.py): small tracking differences
    assert np.max(np.abs(r["V"] - fig3["V"])) < 1.0
    assert np.max(np.abs(r["alpha"] - fig3["alpha"])) / DEG < 0.05
    assert abs(r["V"][-1] - fig3["V"][-1]) < 0.1


def test_time_step_convergence():
    # issue: dt = 1 ms against 0.5 ms, max |dV| < 0.05 m/s and |d alpha| < 0.005 deg (40 s of fig3)
    a = simulate(direct("fig3", duration_s=40.0))
    b = simulate(direct("fig3", duration_s=40.0, dt_s=0.0005))
    np.testing.assert_allclose(a.t, b.t)
    assert np.max(np.abs(a["V"] - b["V"])) < 0.05
    assert np.max(np.abs(a["alpha"] - b["alpha"])) / DEG < 0.005


def test_rk4_matches_dop853_on_a_smooth_segment():
    """Plant + actuators with held commands for 2 s from the SCFDM trim: RK4 at 1 ms vs DOP853 at 1e-12."""
    dyn = DynamicModel("strong")
    op = trim(dyn, 8.0, 26_000.0)
    ap = ActuatorParams().to_array()
    z0 = np.zeros(N_Z)
    z0[:9] = op.x
    z0[9], z0[11] = op.u
    cmd = np.array([op.u[0] + 0.5 * DEG, op.u[1] + 0.02])  # small steps: no rate or position limit active
    dist = np.zeros(N_DIST)

    def f(t, z):
        dz = np.empty(N_Z)
        assert _derivative(dyn.arrays, z, cmd, t, ap, dist, dz, np.empty(2)) == 0
        return dz

    ref = solve_ivp(f, (0.0, 2.0), z0, method="DOP853", rtol=1e-12, atol=1e-12, dense_output=True)
    z = z0.copy()
    scratch = new_scratch()
    dt = 1e-3
    for k in range(2000):
        assert rk4_step(dyn.arrays, z, cmd, k * dt, dt, ap, dist, scratch) == 0
    expected = ref.sol(2.0)
    scale = np.maximum(np.abs(expected), [1, DEG, DEG, 1, DEG, 1e-2, 1e-1, 1e-2, 1e-1, DEG, DEG, 1e-2, 1e-2])
    assert np.max(np.abs(z - expected) / scale) < 1e-6


def test_parameter_adaptive_alpha_law_against_uncertainty_estimation_fig2():
    """Paper Fig. 2: UE with a large learning gain overshoots more, with a small one converges slower."""
    runs = {name: simulate(direct(name, duration_s=40.0)) for name in ("fig2a", "fig2b", "fig2c")}
    report = {}
    for name, r in runs.items():
        assert r.status == "ok"
        e = np.abs(r["alpha"] - r["alpha_cmd"]) / DEG
        late = np.nonzero(e > 0.01)[0]
        report[name] = {
            "overshoot_deg": float(np.max(r["alpha"] - r["alpha_cmd"][-1]) / DEG),
            "within_0.01deg_after_s": float(r.t[late[-1]]) if late.size else 0.0,
        }
    print("\nFig. 2 (alpha loop):", json.dumps(report, indent=1))
    pa, ue_large, ue_small = report["fig2a"], report["fig2b"], report["fig2c"]
    assert ue_large["overshoot_deg"] > 2 * pa["overshoot_deg"]
    assert ue_small["within_0.01deg_after_s"] > 2 * pa["within_0.01deg_after_s"]


def test_unstable_gains_end_diverged_with_the_partial_result_kept(tmp_path):
    s = direct("fig3", duration_s=10.0)
    s = s.model_copy(
        update={"controller": s.controller.model_copy(update={"gains": {"pitch": {"lam": 2000.0}}})}
    )
    r = simulate(s)
    assert r.status == "diverged"
    assert "divergence bounds" in r.message and "t = " in r.message
    assert 10 < len(r.t) < 1001 and np.all(np.isfinite(r["V"]))
    paths = r.save(tmp_path, formats=("csv", "netcdf"))
    assert all(p.exists() and p.stat().st_size > 0 for p in paths.values())


def test_cli_simulate_exit_code_and_files_for_a_diverging_scenario(tmp_path):
    toml = tmp_path / "unstable.toml"
    toml.write_text(
        'name = "unstable"\nforce_source = "direct"\nduration_s = 10.0\n'
        '[[commands.velocity]]\ntype = "step"\ntime_s = 0.0\ndelta_m_s = 50.0\n'
        '[[commands.alpha]]\ntype = "step"\ntime_s = 0.0\ndelta_deg = 1.0\n'
        "[controller.gains.pitch]\nlam = 2000.0\n"
    )
    out = tmp_path / "out"
    r = subprocess.run(
        [sys.executable, "-m", "ahv", "simulate", str(toml), "--out", str(out), "--json", "--no-plot"],
        capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 3, r.stderr
    assert r.stderr.strip().count("\n") == 0 and "diverged" in r.stderr
    data = json.loads(r.stdout)
    assert data["status"] == "diverged"
    assert any(out.iterdir())


def test_metrics_of_fig3(fig3):
    m = compute_metrics(fig3)
    assert m["status"] == "ok"
    assert m["V_settling_time_1ms_s"] <= 60.0
    assert abs(m["final_V_error_m_s"]) < 1.0 and abs(m["final_alpha_error_deg"]) < 0.05
    assert m["phi_saturation_time_s"] > 0.0  # Phi at its 0.55 limit early on (paper Section 5)


def test_plant_dispersions_and_initial_offsets_reach_the_plant():
    base = direct("fig3", duration_s=2.0)
    nominal = simulate(base)
    off = simulate(base.model_copy(update={"initial_offset": InitialOffset(V_m_s=10.0, alpha_deg=0.5)}))
    assert off["V"][0] == pytest.approx(nominal["V"][0] + 10.0)
    assert off["alpha"][0] == pytest.approx(nominal["alpha"][0] + 0.5 * DEG)
    assert off["V_cmd"][0] == nominal["V_cmd"][0]  # commands stay relative to the trim
    heavy = simulate(base.model_copy(update={"plant": Plant(mass_factor=1.1, density_factor=1.05)}))
    # density factor scales every force output at the same state (row 0 is the common trimmed state)
    assert heavy["lift"][0] == pytest.approx(1.05 * nominal["lift"][0], rel=1e-12)
    assert heavy["thrust"][0] == pytest.approx(1.05 * nominal["thrust"][0], rel=1e-12)
    assert heavy.status == "ok" and not np.allclose(heavy["V"], nominal["V"])


def test_plant_trim_is_computed_once_per_force_model_and_condition(monkeypatch):
    """Campaign workers (and repeated simulate() calls without a force model) reuse the deterministic plant
    trim; a force model of other content (vehicle, calibration, options), another condition or other
    elevator limits trims again."""
    import ahv.sim.engine as sim_mod
    from ahv.forces.model import ForceModel, ForceOptions

    calls = []
    real_trim = sim_mod.trim
    monkeypatch.setattr(sim_mod, "trim", lambda *a, **k: calls.append(a[1:]) or real_trim(*a, **k))
    monkeypatch.setattr(sim_mod, "_TRIMS", {})
    monkeypatch.setenv("AHV_TRIM_CACHE", "0")  # this process's memo alone (disk: tests/test_trim_store.py)
    fm = ForceModel()
    base = direct("fig3", duration_s=0.05)
    first = simulate(base, force_model=fm)
    again = simulate(base, force_model=fm)
    assert len(calls) == 1
    np.testing.assert_array_equal(first["V"], again["V"])
    simulate(base, force_model=ForceModel())  # the same content: the same trim
    simulate(base)  # (simulate's own default force model)
    assert len(calls) == 1
    simulate(base, force_model=ForceModel(options=ForceOptions(piston_theory=True)))
    assert len(calls) == 2
    matched = base.model_copy(update={"calibration": "chen2020-matched"})
    assert simulate(matched, force_model=fm)["alpha"][0] != first["alpha"][0]
    assert len(calls) == 3
    faster = base.model_copy(update={"flight": base.flight.model_copy(update={"mach": 8.2})})
    assert simulate(faster, force_model=fm)["V"][0] > first["V"][0]
    assert len(calls) == 4
    narrow = base.model_copy(
        update={"actuators": base.actuators.model_copy(update={"delta_e_min_deg": 10.0})}
    )
    simulate(narrow, force_model=fm)  # the elevator limits bound the trim
    assert len(calls) == 5


@pytest.mark.parametrize("source", ["table", "direct"])
def test_the_closed_loop_allocates_nothing_per_step(source):
    """What lets the per-step kernels compile without numba's runtime (ahv.sim.closed_loop): a run's number of
    runtime allocations does not grow with its length (counted by numba's own allocation statistics)."""
    from numba.core.runtime import _nrt_python, rtsys

    short = load_scenario("fig3").model_copy(update={"force_source": source, "duration_s": 0.05})
    long = short.model_copy(update={"duration_s": 0.5})
    simulate(short)  # warm: compilation, trim and table loading allocate once
    _nrt_python.memsys_enable_stats()
    try:
        counts = []
        for scenario in (short, long):
            before = rtsys.get_allocation_stats().alloc
            r = simulate(scenario)
            counts.append(rtsys.get_allocation_stats().alloc - before)
            assert r.status == "ok"
    finally:
        _nrt_python.memsys_disable_stats()
    assert counts[0] == counts[1] > 0  # the run allocates its work arrays, once


def test_a_first_run_says_that_numba_is_compiling(monkeypatch, capsys):
    """The ~30 s first run after an install is explained on stderr; a run done in time says nothing."""
    import time
    import types

    import ahv.sim.engine as sim_mod

    monkeypatch.setattr(sim_mod, "run_steps", types.SimpleNamespace(overloads={}))  # not compiled yet
    with sim_mod._compile_notice(True, delay_s=0.0):
        time.sleep(0.3)
    assert "compiling the closed-loop kernels" in capsys.readouterr().err
    with sim_mod._compile_notice(True, delay_s=5.0):  # finished before the delay
        pass
    with sim_mod._compile_notice(False, delay_s=0.0):  # progress off
        time.sleep(0.3)
    time.sleep(0.1)
    assert capsys.readouterr().err == ""
