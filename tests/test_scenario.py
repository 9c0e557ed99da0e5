"""Scenarios: built-ins (paper Figs. 2-4), TOML round trip, validation errors naming the field, CLI."""

import json
import math
import subprocess
import sys

import numpy as np
import pytest
from pydantic import ValidationError

from ahv.control.ptsmc import PTSMCConfig
from ahv.errors import ConfigError
from ahv.sim.commands import RAMP, STEP, command_at
from ahv.sim.scenario import (
    GAIN_RANGES,
    Commands,
    Scenario,
    list_scenarios,
    load_scenario,
)
from ahv.units import DEG

BUILTINS = ("climb-accelerate", "fig2a", "fig2b", "fig2c", "fig3", "fig3-plus", "fig4", "fig4-plus")
PAPER_BUILTINS = ("fig2a", "fig2b", "fig2c", "fig3", "fig4")
"""The paper's Section 5 scenarios (the others fly ptsmc_plus, beyond the paper: tests/test_ptsmc_plus.py)."""


def write(tmp_path, text, name="s.toml"):
    path = tmp_path / name
    path.write_text(text)
    return path


def error_of(tmp_path, text, name="bad.toml"):
    with pytest.raises(ConfigError) as info:
        load_scenario(write(tmp_path, text, name))
    message = str(info.value)
    assert "\n" not in message  # one line
    return message


# --- built-ins ------------------------------------------------------------------------------------------
def test_list_scenarios_names_and_descriptions():
    found = list_scenarios()
    assert tuple(found) == BUILTINS
    assert all(isinstance(d, str) and len(d) > 20 for d in found.values())


@pytest.mark.parametrize("name", BUILTINS)
def test_every_builtin_round_trips_through_toml(name):
    s = load_scenario(name)
    assert s.name == name
    assert Scenario.from_toml_string(s.to_toml()) == s


@pytest.mark.parametrize("name", PAPER_BUILTINS)
def test_builtin_loads_and_round_trips_through_toml(name):
    s = load_scenario(name)
    assert s.name == name
    assert Scenario.from_toml_string(s.to_toml()) == s
    # the paper's Section 5 setting: SCFDM at the Mach 8 / 26 km trim, dV = +50 m/s, dalpha = +1 deg at t = 0
    assert (s.flight.mach, s.flight.altitude_m, s.model) == (8.0, 26000.0, "strong")
    assert (s.duration_s, s.dt_s, s.save_rate_hz) == (100.0, 0.001, 100.0)
    assert s.commands == load_scenario("fig3").commands
    assert float(s.commands.velocity_offset_m_s(0.0)) == 50.0
    assert float(s.commands.alpha_offset_rad(0.0)) == pytest.approx(1.0 * DEG, rel=1e-15)
    assert s.save_every_steps == 10 and s.n_steps == 100_000


def test_fig3_is_nominal_and_fig4_is_the_perturbation_with_disturbances():
    fig3, fig4 = load_scenario("fig3"), load_scenario("fig4")
    assert not fig3.uncertain and not fig3.disturbance.enabled and not fig3.perturbation.active
    assert fig3.controller.alpha_law == "parameter_adaptive"
    # paper Eq. (59) with the upper sign on all three factors (documented choice in fig4.toml)
    p = fig4.perturbation
    assert (p.thrust, p.drag, p.moment) == (1.2, 1.2, 1.2)
    # paper Eq. (57)-(58): 0.02 sin(0.029 pi t) deg/s and sin(0.0286 pi t) deg/s^2
    d = fig4.disturbance
    assert d.enabled and fig4.uncertain
    assert d.alpha_amplitude_deg_s == 0.02 and d.alpha_omega_rad_s == pytest.approx(0.029 * math.pi)
    assert d.q_amplitude_deg_s2 == 1.0 and d.q_omega_rad_s == pytest.approx(0.0286 * math.pi)
    assert d.alpha_amplitude_rad_s == pytest.approx(0.02 * DEG)
    assert (
        fig3.model_copy(
            update={"perturbation": p, "disturbance": d, "name": "fig4", "description": fig4.description}
        )
        == fig4
    )


def test_fig2_variants_differ_only_in_the_alpha_law():
    a, b, c = (load_scenario(n).controller for n in ("fig2a", "fig2b", "fig2c"))
    assert a.alpha_law == "parameter_adaptive"
    assert (b.alpha_law, b.alpha_learning_gain) == ("uncertainty_estimation", 5.0)
    assert (c.alpha_law, c.alpha_learning_gain) == ("uncertainty_estimation", 0.05)
    assert a == load_scenario("fig3").controller.model_copy(update={"alpha_learning_gain": 0.0})


def test_defaults_follow_the_contract():
    s = Scenario(name="x")
    assert (s.model, s.force_source, s.duration_s, s.dt_s, s.save_rate_hz) == (
        "strong",
        "table",
        100,
        1e-3,
        100,
    )
    c = s.controller
    assert (c.alpha_law, c.error_units, c.omega_q_s, c.l2_hat_alpha0, c.d_hat_q0) == (
        "parameter_adaptive",
        "rad",
        0.05,
        0.0,
        0.0,
    )
    assert s.commands.velocity == () and s.commands.alpha == ()
    assert not s.uncertain


def test_scenario_is_frozen():
    s = load_scenario("fig3")
    with pytest.raises(ValidationError):
        s.duration_s = 5.0
    with pytest.raises(ValidationError):
        s.flight.mach = 6.0


# --- commands ---------------------------------------------------------------------------------------------
def test_command_segments_add_steps_and_ramps():
    c = Commands(
        velocity=[
            {"type": "step", "time_s": 1.0, "delta_m_s": 10.0},
            {"type": "ramp", "start_s": 2.0, "end_s": 4.0, "delta_m_s": -20.0},
        ],
        alpha=[{"type": "ramp", "start_s": 0.0, "end_s": 10.0, "delta_deg": 2.0}],
    )
    t = np.array([0.0, 0.999, 1.0, 2.0, 3.0, 4.0, 50.0])
    np.testing.assert_allclose(c.velocity_offset_m_s(t), [0, 0, 10, 10, 0, -10, -10], atol=1e-12)
    np.testing.assert_allclose(c.alpha_offset_rad(5.0), 1.0 * DEG, rtol=1e-14)
    # the one encoding the kernel evaluates too (ahv.sim.commands): rows (kind, t0, t1, delta), SI
    table = c.profile("velocity")
    assert table.shape == (2, 4)
    np.testing.assert_array_equal(table[0], [STEP, 1.0, 1.0, 10.0])
    np.testing.assert_array_equal(table[1], [RAMP, 2.0, 4.0, -20.0])
    assert c.profile("alpha")[0, 3] == pytest.approx(2.0 * DEG)
    assert Commands().profile("alpha").shape == (0, 4)
    with pytest.raises(ConfigError, match="channel"):
        c.profile("q")
    # value and rate from the kernel: the ramp's rate is its slope
    assert command_at(3.0, 100.0, table) == (100.0, -10.0)


def test_toml_round_trip_with_ramps_gains_and_options():
    s = Scenario(
        name="custom",
        model="weak",
        force_source="direct",
        duration_s=12.5,
        dt_s=0.0005,
        save_rate_hz=200.0,
        commands={
            "velocity": [{"type": "ramp", "start_s": 1.0, "end_s": 5.0, "delta_m_s": 30.0}],
            "alpha": [{"type": "step", "time_s": 2.0, "delta_deg": -0.5}],
            "prefilter_time_constant_s": 0.5,
        },
        controller={
            "alpha_law": "uncertainty_estimation",
            "alpha_learning_gain": 2.0,
            "error_units": "deg",
            "gains": {"pitch": {"k1": 0.4, "gamma2": 0.8}, "alpha": {"mu": 10.0}},
        },
        perturbation={"thrust": 1.2, "drag": 0.8, "moment": 0.8},
    )
    assert Scenario.from_toml_string(s.to_toml()) == s
    assert s.save_every_steps == 10 and s.n_steps == 25_000


def test_resolved_gains_apply_overrides_to_tables_3_and_4():
    g = PTSMCConfig(gains={"pitch": {"k1": 0.4}}).resolved_gains()
    assert g["pitch"].k1 == 0.4 and g["pitch"].k2 == 0.25  # Table 4 k_q2
    assert g["alpha"].mu == 55.0 and g["velocity"].gamma2 == 0.2  # Tables 3, 4


# --- loading and validation errors ------------------------------------------------------------------------
def test_file_without_name_gets_the_file_stem(tmp_path):
    s = load_scenario(write(tmp_path, "duration_s = 5.0\n", "my_run.toml"))
    assert s.name == "my_run" and s.duration_s == 5.0
    assert load_scenario(str(tmp_path / "my_run.toml")) == s


def test_negative_duration_names_the_field(tmp_path):
    msg = error_of(tmp_path, "duration_s = -5\n", "fig3.toml")
    assert msg.startswith("scenario fig3.toml: duration_s: Input should be greater than 0")


def test_unknown_keys_are_rejected_with_their_path(tmp_path):
    assert "bogus: Extra inputs are not permitted" in error_of(tmp_path, "bogus = 1\n")
    assert "flight.speed_m_s: Extra inputs" in error_of(tmp_path, "[flight]\nspeed_m_s = 2400\n")
    text = '[[commands.alpha]]\ntype = "step"\ntime_s = 0\ndelta_deg = 1\ndelta_rad = 0.1\n'
    assert "commands.alpha[0].delta_rad: Extra inputs" in error_of(tmp_path, text)


@pytest.mark.parametrize(
    ("loop", "gain", "value"),
    [
        ("alpha", "gamma2", 1.2),
        ("alpha", "gamma2", 1.0),
        ("pitch", "gamma2", 0.0),
        ("velocity", "eta", 1.0),
        ("alpha", "eta", 0.0),
        ("pitch", "gamma1", 0.9),
        ("velocity", "k1", 0.0),
        ("alpha", "k2", -1.0),
        ("pitch", "l1", 0.0),
        ("alpha", "l2", -0.1),
        ("pitch", "lam", -1.0),
        ("alpha", "mu", -1.0),
    ],
)
def test_gains_outside_the_theory_ranges_name_the_field(tmp_path, loop, gain, value):
    msg = error_of(tmp_path, f"[controller.gains.{loop}]\n{gain} = {value}\n")
    assert f"controller.gains.{loop}.{gain} = {value:g} is outside" in msg
    assert GAIN_RANGES[gain][4] in msg  # the paper equation that sets the range


def test_gains_on_range_boundaries_that_the_theory_allows():
    g = {"alpha": {"gamma1": 1.0, "l2": 0.0, "lam": 0.0, "mu": 0.0}, "pitch": {"gamma2": 0.999, "eta": 0.001}}
    assert PTSMCConfig(gains=g).gains == g


def test_unknown_loop_or_gain_name_is_rejected(tmp_path):
    assert "controller.gains.alphx is not a controller loop" in error_of(
        tmp_path, "[controller.gains.alphx]\nk1 = 1\n"
    )
    assert "controller.gains.alpha.k3 is not a gain" in error_of(
        tmp_path, "[controller.gains.alpha]\nk3 = 1\n"
    )
    assert "controller.gains.alpha.k1: Input should be a valid number" in error_of(
        tmp_path, '[controller.gains.alpha]\nk1 = "big"\n'
    )


@pytest.mark.parametrize(
    ("text", "expected"),
    [
        ("dt_s = 0.02\n", "dt_s: Input should be less than or equal to 0.01"),
        ("dt_s = 0\n", "dt_s: Input should be greater than 0"),
        ("save_rate_hz = 300\n", "save_rate_hz=300 must give an integer number of dt_s=0.001 steps"),
        ("save_rate_hz = 2000\n", "save_rate_hz=2000 must give an integer number"),
        ("duration_s = 0.0001\n", "duration_s=0.0001 must be >= dt_s=0.001"),
        ("[flight]\nmach = 0.9\n", "flight.mach: Input should be greater than 1"),
        ("[flight]\naltitude_m = 90000\n", "flight.altitude_m: Input should be less than or equal to 86000"),
        (
            "[perturbation]\nthrust = 0.4\n",
            "perturbation.thrust: Input should be greater than or equal to 0.5",
        ),
        ("[perturbation]\ndrag = 1.6\n", "perturbation.drag: Input should be less than or equal to 1.5"),
        ('model = "elastic"\n', "model: Input should be 'rigid', 'weak' or 'strong'"),
        ('[controller]\nerror_units = "grad"\n', "controller.error_units: Input should be 'rad' or 'deg'"),
        ("[controller]\nomega_q_s = 0\n", "controller.omega_q_s: Input should be greater than 0"),
        (
            "[controller]\nalpha_learning_gain = -1\n",
            "controller.alpha_learning_gain: Input should be greater",
        ),
        (
            "[disturbance]\nq_amplitude_deg_s2 = nan\n",
            "disturbance.q_amplitude_deg_s2: Input should be a finite",
        ),
        (
            '[[commands.velocity]]\ntype = "ramp"\nstart_s = 5\nend_s = 2\ndelta_m_s = 3\n',
            "commands.velocity[0].end_s: must be > start_s = 5, got 2",
        ),
        (
            '[[commands.alpha]]\ntype = "jump"\ndelta_deg = 1\n',
            "commands.alpha[0]: Input tag 'jump' found using 'type' does not match",
        ),
        ('[[commands.alpha]]\ntype = "step"\ntime_s = -1\ndelta_deg = 1\n', "commands.alpha[0].time_s"),
        ('[[commands.alpha]]\ntype = "step"\n', "commands.alpha[0].delta_deg: Field required"),
    ],
)
def test_invalid_values_give_one_line_naming_the_field(tmp_path, text, expected):
    assert expected in error_of(tmp_path, text)


def test_several_errors_are_joined_on_one_line(tmp_path):
    msg = error_of(tmp_path, "duration_s = -1\n[flight]\nmach = 0.5\n")
    assert "duration_s: Input should be greater than 0" in msg and "flight.mach: Input should be" in msg
    assert msg.count("; ") == 1


def test_unknown_name_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="neither a built-in .*fig3.* nor a file"):
        load_scenario("fig9")
    with pytest.raises(ConfigError, match="no such file"):
        load_scenario(tmp_path / "missing.toml")
    with pytest.raises(ConfigError, match="invalid TOML"):
        load_scenario(write(tmp_path, "name = \n"))
    assert issubclass(ConfigError, ValueError)


# --- CLI ------------------------------------------------------------------------------------------------
def run(*args, cwd=None):
    return subprocess.run(
        [sys.executable, "-m", "ahv", *args], capture_output=True, text=True, timeout=120, cwd=cwd
    )


def test_cli_scenarios_json_and_text():
    r = run("scenarios", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert tuple(data["scenarios"]) == BUILTINS
    assert "x 1.2" in data["scenarios"]["fig4"]
    r = run("scenarios")
    assert r.returncode == 0, r.stderr
    assert all(name in r.stdout for name in BUILTINS)


def test_cli_simulate_rejects_a_bad_scenario_with_one_line_and_exit_2(tmp_path):
    bad = write(tmp_path, "[controller.gains.alpha]\ngamma2 = 1.5\n", "bad.toml")
    r = run("simulate", str(bad), "--out", str(tmp_path / "out"))
    assert r.returncode == 2
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1
    assert lines[0].startswith("ahv: error: scenario bad.toml: controller.gains.alpha.gamma2 = 1.5")
    assert not (tmp_path / "out").exists()
    r = run("simulate", "fig9")
    assert r.returncode == 2 and "neither a built-in" in r.stderr
    r = run("simulate", "fig3", "--format", "xlsx")
    assert r.returncode == 2 and "--format='xlsx'" in r.stderr


@pytest.mark.parametrize(("status", "code"), [("ok", 0), ("diverged", 3), ("envelope", 3), ("error", 1)])
def test_cli_simulate_saves_prints_metrics_and_maps_status_to_exit_code(tmp_path, monkeypatch, status, code):
    """The kernel is replaced by a stub returning a synthetic (possibly partial) result."""
    import types

    from typer.testing import CliRunner

    from ahv.cli import app
    from ahv.sim.results import SimResult

    def fake_simulate(scenario, progress=False):
        t = np.linspace(0.0, 10.0, 1001)
        ch = {"V": 2400.0 + 50.0 * (1.0 - np.exp(-t)), "V_cmd": np.full_like(t, 2450.0)}
        message = "" if status == "ok" else "run stopped at t = 10.000 s (non-finite input)"
        return SimResult(t, ch, status=status, message=message, scenario=scenario, info={"steps": 10_000})

    monkeypatch.setitem(sys.modules, "ahv.sim.simulate", types.SimpleNamespace(simulate=fake_simulate))
    out = tmp_path / "out"
    r = CliRunner().invoke(
        app, ["simulate", "fig4", "--out", str(out), "--format", "csv", "--format", "mat", "--json"]
    )
    assert r.exit_code == code, r.output
    data = json.loads(r.stdout.splitlines()[0])
    assert data["status"] == status and data["scenario"] == "fig4"
    assert data["V_rise_time_s"] == pytest.approx(math.log(9.0), rel=1e-3)
    assert data["alpha_overshoot_deg"] is None  # no alpha channel: NaN -> null
    for key, name in (("csv_file", "fig4.csv"), ("mat_file", "fig4.mat"), ("png_file", "fig4.png")):
        assert data[key] == str(out / name) and (out / name).is_file()
    if code:
        assert r.stderr.strip() == f"ahv: simulate: {status}: {data['message']}"
