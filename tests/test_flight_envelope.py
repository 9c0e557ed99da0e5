"""Off the design point (issue 13): the throttle's thermal-choking limit in the loop, runs on the default
table at other flight conditions and commands, and envelope exits that name what left its range.

References: the direct first-principles forces (``force_source = "direct"``) are the independent oracle of
the table runs; the choking limit is recomputed from the saved states with ``ForceModel.phi_choke``
(``choking_limit_kernel``, tested against an independent Rayleigh root in tests/test_choking_limit.py).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from ahv.dynamics.actuators import N_AP, ActuatorParams
from ahv.errors import ConfigError, EnvelopeError, ThermalChokingError
from ahv.forces.model import ForceModel
from ahv.sim.metrics import compute_metrics
from ahv.sim.scenario import Scenario, load_scenario
from ahv.sim.simulate import simulate
from ahv.table import ForceTable, cached_table
from ahv.units import DEG

MODEL = ForceModel()


def changed(name, **fields):
    """The built-in scenario ``name`` with top-level fields replaced, validated again."""
    return Scenario.model_validate({**load_scenario(name).model_dump(), **fields})


def negative_steps(**fields):
    """fig3 with dV = -50 m/s and dalpha = -1 deg (issue 13: stopped at 57.7 s on the former table)."""
    commands = {
        "velocity": [{"type": "step", "time_s": 0.0, "delta_m_s": -50.0}],
        "alpha": [{"type": "step", "time_s": 0.0, "delta_deg": -1.0}],
    }
    return changed("fig3", commands=commands, **fields)


@pytest.fixture(scope="module")
def table():
    return cached_table(MODEL)


def _max_diff(a, b, channel):
    assert a.t.size == b.t.size
    return float(np.max(np.abs(a.channels[channel] - b.channels[channel])))


VISITED = {"h": (1e-3, "km"), "alpha": (1.0 / DEG, "deg"), "eta_f": (1.0, ""), "eta_a": (1.0, ""),
           "delta_e": (1.0 / DEG, "deg"), "phi": (1.0, "")}  # fmt: skip
"""Channels whose range a direct run prints (scale to the unit, unit): what the table's box must cover."""


def _agreement(tab, direct, label):
    """(max |dV| [m/s], max |dalpha| [deg]) of a table run against its direct twin, printed (``pytest -s``:
    the numbers docs/force-table.md quotes), with the range of each :data:`VISITED` channel in the direct
    run (docs/force-table.md, "Why this box")."""
    assert tab.status == "ok" and direct.status == "ok", (tab.message, direct.message)
    dv, da = _max_diff(tab, direct, "V"), _max_diff(tab, direct, "alpha") / DEG
    print(f"\n{label}: max |dV| = {dv:.3f} m/s, max |dalpha| = {da:.4f} deg")
    ranges = []
    for name, (scale, unit) in VISITED.items():
        x = direct.channels[name] * scale
        ranges.append(f"{name} {x.min():.2f}..{x.max():.2f}{' ' + unit if unit else ''}")
    print("  direct run visits " + ", ".join(ranges))
    return dv, da


# --- the throttle's choking limit ----------------------------------------------------------------------
def test_actuator_params_choke_fields():
    act = ActuatorParams()
    assert act.phi_choke_limit and act.phi_choke_margin == 0.02
    ap = act.to_array()
    assert ap.size == N_AP and ap[10] == 1.0 and ap[11] == 0.02
    assert ActuatorParams(phi_choke_limit=False).to_array()[10] == 0.0
    for bad in (-0.01, 0.5, math.nan):
        with pytest.raises(ConfigError, match="phi_choke_margin"):
            ActuatorParams(phi_choke_margin=bad)


def test_scenario_actuators_section_round_trips():
    s = changed("fig3", actuators={"phi_choke_limit": False, "phi_choke_margin": 0.05})
    assert Scenario.from_toml_string(s.to_toml()) == s
    assert s.actuators.params() == ActuatorParams(phi_choke_limit=False, phi_choke_margin=0.05)
    text = s.to_toml().replace("phi_choke_margin = 0.05", "phi_choke_margin = 0.7")
    with pytest.raises(ConfigError, match="phi_choke_margin"):
        Scenario.from_toml_string(text)


def test_scenario_elevator_limits():
    """``delta_e_min_deg`` / ``delta_e_max_deg`` narrow Table 5's +-30 deg: defaults equal Table 5's, they
    round-trip, reach ``ActuatorParams``, are refused outside +-30 deg or out of order, and bound the plant's
    trim (the strong model's needs 13.08 deg at M 8 / 26 km, measured: outside [-30, 12] deg)."""
    from ahv.errors import TrimError

    assert load_scenario("fig3").actuators.params() == ActuatorParams()
    s = changed("fig3", actuators={"delta_e_min_deg": -10.0, "delta_e_max_deg": 20.0})
    assert Scenario.from_toml_string(s.to_toml()) == s
    act = s.actuators.params()
    assert (act.delta_e_min, act.delta_e_max) == (-10.0 * DEG, 20.0 * DEG)
    text = load_scenario("fig3").to_toml()
    for old, new in (
        ("delta_e_min_deg = -30.0", "delta_e_min_deg = -31.0"),
        ("delta_e_max_deg = 30.0", "delta_e_max_deg = 30.5"),
        ("delta_e_max_deg = 30.0", "delta_e_max_deg = -30.0"),
    ):
        assert old in text
        with pytest.raises(ConfigError, match="actuators.delta_e_m"):
            Scenario.from_toml_string(text.replace(old, new))
    with pytest.raises(TrimError, match=r"delta_e in \[-30, 12\] deg"):
        simulate(changed("fig3", actuators={"delta_e_max_deg": 12.0}))


@pytest.fixture(scope="module")
def m6_direct():
    """fig3's commands from the M 6 / 24 km trim: the controller asks for Phi ~ 0.87, the engine chokes at
    ~0.5 (below the actuator's 0.55)."""
    return simulate(changed("fig3", force_source="direct", flight={"mach": 6.0, "altitude_m": 24_000.0}))


def test_throttle_saturates_at_the_choking_limit_instead_of_stopping(m6_direct):
    r = m6_direct
    assert r.status == "ok", r.message
    c = r.channels
    limit = c["phi_limit"]
    assert np.all(c["phi"] <= limit + 1e-12)  # the position never passes the moving limit
    # the limit is min(0.55, 0.98 Phi_choke(h, V, alpha, eta_f)) of the saved state, recomputed in Python
    for i in range(0, r.t.size, 997):
        pc = MODEL.phi_choke(c["h"][i], c["V"][i], c["alpha"][i], c["eta_f"][i])
        assert limit[i] == pytest.approx(min(0.55, 0.98 * pc), rel=1e-12)
    assert limit.min() < 0.5 and np.max(c["phi_cmd"] - limit) > 0.3  # asked for far more than it can burn
    m = compute_metrics(r)
    assert m["phi_choke_limited_time_s"] == pytest.approx(100.0, abs=0.02)  # Phi_choke < 0.56 throughout
    assert 40.0 < m["phi_saturation_time_s"] < 60.0  # on the limit until V nears its command
    assert m["phi_cmd_excess_time_s"] > 40.0
    assert abs(m["final_V_error_m_s"]) < 1.0  # still tracks (the climb raises the limit to ~0.52)


def test_the_controller_measures_the_design_models_limit(m6_direct):
    """Issue 21: the ``phi_max`` a controller sees is what a flight computer can compute -- the choking limit
    of its nominal design model at the measured h, V, alpha with eta_f = 0 (eta is not measured) -- while
    the actuator stops at the plant's true limit (at its true eta_f). Both are recomputed in Python from the
    saved states (the saved rows fall on the 10-ms evaluations of the limit)."""
    r = m6_direct
    c = r.channels
    est, stop = c["phi_limit_est"], c["phi_limit"]
    for i in range(0, r.t.size, 997):
        limit0 = MODEL.phi_choke(c["h"][i], c["V"][i], c["alpha"][i], 0.0)
        assert est[i] == pytest.approx(min(0.55, 0.98 * limit0), rel=1e-12)
        assert stop[i] == pytest.approx(
            min(0.55, 0.98 * MODEL.phi_choke(c["h"][i], c["V"][i], c["alpha"][i], c["eta_f"][i])), rel=1e-12
        )
    # eta_f > 0 (1 to 6.4 in this run) lowers the limit (dPhi_choke / deta_f < 0): the estimate is the higher
    assert np.all(c["eta_f"] > 0.5) and np.all(est >= stop) and 1e-3 < np.max(est - stop) < 0.02
    assert np.all(c["phi"] <= stop + 1e-12)  # the plant enforces the true limit
    m = compute_metrics(r)  # the command excess is measured against the true limit
    excess = np.max(np.maximum(c["phi_cmd"] - stop, 0.0 - c["phi_cmd"]))
    assert m["phi_cmd_excess_max"] == pytest.approx(excess, rel=1e-12)


def test_without_the_choking_limit_the_run_stops_and_names_phi():
    s = changed(
        "fig3",
        force_source="direct",
        duration_s=10.0,
        flight={"mach": 6.0, "altitude_m": 24_000.0},
        actuators={"phi_choke_limit": False},
    )
    r = simulate(s)
    assert r.status == "envelope"
    assert "thermal-choking limit" in r.message and "run stopped at t = " in r.message
    exit_ = r.info["envelope_exit"]
    assert exit_["variable"] == "phi" and exit_["valid_range"][0] == 0.0
    assert exit_["value"] >= exit_["valid_range"][1]  # Phi at or past the limit
    assert r.t.size > 0  # the rows before the stop are kept


def test_throttle_limit_on_the_table_is_the_tables_limit(table):
    r = simulate(changed("fig3", duration_s=20.0, flight={"mach": 6.0, "altitude_m": 24_000.0}), table=table)
    assert r.status == "ok", r.message
    c = r.channels
    for i in range(0, r.t.size, 199):
        pc = table.phi_choke(c["h"][i], c["V"][i], c["alpha"][i], c["eta_f"][i])
        assert c["phi_limit"][i] == pytest.approx(min(0.55, 0.98 * pc), rel=1e-12)
        pc0 = table.phi_choke(c["h"][i], c["V"][i], c["alpha"][i], 0.0)  # the design model: the eta = 0 slice
        assert c["phi_limit_est"][i] == pytest.approx(min(0.55, 0.98 * pc0), rel=1e-12)
    assert np.all(c["phi"] <= c["phi_limit"] + 1e-12)


def test_design_point_keeps_the_constant_limit(table):
    """At M 8 / 26 km Phi_choke > 0.7, so the limit stays 0.55 and fig3 is unchanged by the choking limit."""
    short = changed("fig3", duration_s=5.0)
    on = simulate(short, table=table)
    off = simulate(short.model_copy(update={"actuators": short.actuators.model_copy(
        update={"phi_choke_limit": False})}), table=table)  # fmt: skip
    assert np.all(on.channels["phi_limit"] == 0.55)
    # Not bit for bit: with the limit on, the flight computer's estimate of it comes from the table's
    # lookup, whose last bit depends on the compile order (tests/compare.py); a CI run saw V differ by
    # 2 ulps. 1e-12 of each channel's scale is a thousand times that and far below any physical change.
    for name in ("V", "alpha", "phi", "eta_f"):
        a, b = on.channels[name], off.channels[name]
        np.testing.assert_allclose(a, b, rtol=0.0, atol=1e-12 * np.abs(b).max(), err_msg=name)


# --- the default table off the design point, against the direct forces -----------------------------------
def test_table1_second_condition_runs_on_the_table(table):
    """Issue 13: fig3's commands from M 6.5 / 24 km stopped after 0.34 s on the former table ("thermal
    choking"); within 1 m/s and 0.05 deg of the direct forces now."""
    s = changed("fig3", flight={"mach": 6.5, "altitude_m": 24_000.0})
    tab, direct = simulate(s, table=table), simulate(s.model_copy(update={"force_source": "direct"}))
    dv, da = _agreement(tab, direct, "fig3 from M 6.5 / 24 km")
    assert dv < 1.0 and da < 0.05


def test_negative_steps_run_on_the_table(table):
    """Issue 13: dV = -50 m/s, dalpha = -1 deg stopped at t = 57.7 s (eta_a = 8, the former axis end)."""
    s = negative_steps()
    tab, direct = simulate(s, table=table), simulate(s.model_copy(update={"force_source": "direct"}))
    dv, da = _agreement(tab, direct, "fig3, dV = -50 m/s, dalpha = -1 deg")
    assert tab.channels["eta_a"].max() > 8.0 and tab.channels["h"].min() < 20_500.0  # beyond the former box
    assert dv < 1.0 and da < 0.05


@pytest.mark.parametrize("name", ["fig2a", "fig2b", "fig2c"])
def test_fig2_runs_on_the_table(table, name):
    s = load_scenario(name)
    assert s.force_source == "table"
    tab, direct = simulate(s, table=table), simulate(s.model_copy(update={"force_source": "direct"}))
    dv, da = _agreement(tab, direct, name)
    assert dv < 1.0 and da < 0.05


@pytest.mark.parametrize(
    ("name", "fields"),
    [
        ("fig3", {}),
        ("fig4", {}),  # Eq. (57)-(58) disturbances, T, D, M x 1.2
        ("fig3", {"flight": {"mach": 6.0, "altitude_m": 24_000.0}}),  # Phi on its choking limit for ~52 s
    ],
    ids=["fig3", "fig4", "fig3-M6-24km"],
)
def test_closed_loop_on_the_table_follows_the_direct_forces(table, name, fields):
    """docs/force-table.md's closed-loop agreement: max |dV| < 1 m/s and |dalpha| < 0.05 deg over the run
    between the default table and the direct forces (the other runs it lists: the tests above)."""
    s = changed(name, **fields)
    tab, direct = simulate(s, table=table), simulate(s.model_copy(update={"force_source": "direct"}))
    dv, da = _agreement(tab, direct, f"{name} {fields}")
    assert dv < 1.0 and da < 0.05


def test_ptsmc_plus_from_m9_22km_flies_beyond_the_eta_nodes_on_the_table(table):
    """envelope-sweep-plus at M 9 / 22 km: on the direct forces the beams swing below the default grid's
    first eta nodes (-5, -8) during the first seconds; the table's half step of linear extrapolation
    (``valid_range``: -7.5, -11) holds the same run to the end. Without it (the same table with
    ``eta_extrapolation=0``) the run leaves the table at 1.63 s, eta_f = -5.0087, as it did before. ``pytest
    -s`` prints the lowest eta of both runs and the stop (docs/force-table.md, "Beyond the eta axes")."""
    s = changed("fig3-plus", flight={"mach": 9.0, "altitude_m": 22_000.0})
    tab, direct = simulate(s, table=table), simulate(s.model_copy(update={"force_source": "direct"}))
    assert tab.status == "ok" and direct.status == "ok", (tab.message, direct.message)
    low = {n: (float(direct.channels[n].min()), float(tab.channels[n].min())) for n in ("eta_f", "eta_a")}
    print(
        f"\nptsmc_plus from M 9 / 22 km: lowest eta_f {low['eta_f'][0]:.2f} (direct) / {low['eta_f'][1]:.2f} "
        f"(table), eta_a {low['eta_a'][0]:.2f} / {low['eta_a'][1]:.2f}"
    )
    for name, node in (("eta_f", -5.0), ("eta_a", -8.0)):
        assert low[name][0] < node  # beyond the first node on the direct forces
        assert table.valid_range(name)[0] < min(low[name])  # inside the accepted range on both
    t = table
    plain = ForceTable(t.grid, t.data, t.status, t.attrs, choke=t.choke, eta_extrapolation=0.0)
    stopped = simulate(s, table=plain)
    stop = stopped.info["envelope_exit"]
    print(f"  without the extrapolation: {stopped.status} at {stop['t_s']:.2f} s, eta_f {stop['value']:.4f}")
    assert stopped.status == "envelope" and stop["variable"] == "eta_f" and stop["valid_range"][0] == -5.0
    assert 1.5 < stop["t_s"] < 1.8 and -5.01 < stop["value"] < -5.0


# --- envelope exits that say what left which range ------------------------------------------------------
def _too_fast(**fields):
    """M 10.8 / 30 km plus 100 m/s: Mach 11.13, past the table's Mach axis (4-11) at t = 0."""
    return changed(
        "fig3", flight={"mach": 10.8, "altitude_m": 30_000.0}, initial_offset={"V_m_s": 100.0},
        duration_s=2.0, **fields,
    )  # fmt: skip


def test_envelope_exit_names_the_axis_value_and_range(table):
    r = simulate(_too_fast(), table=table)
    assert r.status == "envelope"
    assert "mach=11.13" in r.message and "'mach' range [4, 11]" in r.message and "t = 0.000 s" in r.message
    exit_ = r.info["envelope_exit"]
    assert exit_["variable"] == "mach" and exit_["valid_range"] == [4.0, 11.0] and exit_["t_s"] == 0.0
    assert exit_["value"] == pytest.approx((10.8 * 301.7089 + 100.0) / 301.7089, rel=1e-4)


def test_table_errors_carry_the_detail(table):
    a = 301.7089  # US-1976 speed of sound at 30 km [m/s] (Table I of NOAA-S/T 76-1562: 301.71)
    with pytest.raises(EnvelopeError) as info:
        table.lookup(30_000.0, 11.5 * a, 2.0 * DEG, 0.0, 0.0, 0.0, 0.2)
    assert info.value.detail()["variable"] == "mach" and info.value.detail()["valid_range"] == [4.0, 11.0]
    with pytest.raises(ThermalChokingError) as info:
        MODEL.evaluate(24_000.0, 6.0 * 297.6, 2.0 * DEG, 0.0, 0.0, 0.0, 0.9)
    d = info.value.detail()
    assert d["variable"] == "phi" and d["value"] == 0.9 and 0.4 < d["valid_range"][1] < 0.9


def test_cli_simulate_json_reports_the_envelope_exit(tmp_path):
    path = tmp_path / "too-fast.toml"
    path.write_text(_too_fast().to_toml())
    cmd = [sys.executable, "-m", "ahv", "simulate", str(path), "--json", "--out", str(tmp_path / "out")]
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 3, res.stderr
    assert "Traceback" not in res.stderr and "mach=11.13" in res.stderr
    data = json.loads(res.stdout)
    assert data["status"] == "envelope"
    assert data["envelope_exit"]["variable"] == "mach" and data["envelope_exit"]["valid_range"] == [4.0, 11.0]
