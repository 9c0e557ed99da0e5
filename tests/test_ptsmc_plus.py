"""ptsmc_plus (beyond the paper): the goals of its issue on its built-in scenarios, the velocity reference
inside the estimated thrust margin, altitude tracking, the alpha-command mode, and bad configurations.

The numeric goals (settling <= 40 s, overshoot <= 1 m/s, Phi command <= limit + 0.02, |h - 26 km| <= 30 m on
fig3-plus; the fig4-*-plus campaign criteria on fig4-plus) are the specification of the controller, not
numbers it was tuned to reproduce; docs/controller.md ("Beyond the paper") has the measured values.
"""

import numpy as np
import pytest

from ahv.campaign.config import load_campaign
from ahv.control.ptsmc_plus import PlusController, PTSMCPlusConfig
from ahv.errors import ConfigError
from ahv.sim.metrics import compute_metrics
from ahv.sim.scenario import Scenario, load_scenario
from ahv.sim.simulate import simulate
from ahv.units import DEG


def changed(name, **fields):
    """The built-in scenario ``name`` with top-level fields replaced, validated again."""
    return Scenario.model_validate({**load_scenario(name).model_dump(), **fields})


@pytest.fixture(scope="module")
def fig3_plus():
    return simulate(load_scenario("fig3-plus"))


def test_fig3_plus_meets_its_goals(fig3_plus):
    r = fig3_plus
    assert r.status == "ok", r.message
    m = compute_metrics(r)
    assert m["V_settling_time_1ms_s"] <= 40.0
    assert m["V_overshoot_percent"] / 100.0 * 50.0 <= 1.0  # overshoot [m/s] of the 50 m/s step
    assert m["phi_cmd_excess_max"] <= 0.02
    assert np.max(np.abs(r["h"] - 26_000.0)) <= 30.0
    assert m["delta_e_cmd_excess_deg"] == 0.0


def test_velocity_reference_stays_inside_the_margin_estimate(fig3_plus):
    margin = PTSMCPlusConfig().acceleration_margin_m_s2
    adverse = simulate(
        changed("fig4-plus", perturbation={"thrust": 0.8, "drag": 1.2, "moment": 1.2}, duration_s=60.0)
    )
    assert adverse.status == "ok", adverse.message
    for r in (fig3_plus, adverse):
        a = r["V_ref_dot"]
        assert np.all(a <= r["a_max_est"] - margin + 1e-12)
        assert np.all(a >= r["a_min_est"] + margin - 1e-12)
    # in the adverse corner the throttle can give ~0.4-0.8 m/s^2: the reference asks for that, not for more
    assert np.max(adverse["V_ref_dot"][adverse.t > 10.0]) < 1.0
    assert compute_metrics(adverse)["phi_cmd_excess_max"] <= 0.05


def test_fig4_plus_meets_the_campaign_criteria():
    campaign = load_campaign("fig4-corners-plus")
    r = simulate(load_scenario("fig4-plus"))
    passed, reasons = campaign.criteria.evaluate(r.status, compute_metrics(r))
    assert passed, reasons


def test_negative_velocity_step_settles_within_40_s():
    s = changed("fig3-plus", commands={"velocity": [{"type": "step", "time_s": 0.0, "delta_m_s": -50.0}]})
    m = compute_metrics(simulate(s))
    assert m["V_settling_time_1ms_s"] <= 40.0
    assert m["phi_cmd_excess_max"] <= 0.02  # never far below Phi = 0 either


def test_altitude_step_is_tracked():
    s = Scenario.model_validate(
        {
            "name": "h-step",
            "duration_s": 80.0,
            "commands": {"altitude": [{"type": "step", "time_s": 5.0, "delta_m": 200.0}]},
            "controller": {"type": "ptsmc_plus"},
        }
    )
    r = simulate(s)
    assert r.status == "ok", r.message
    assert np.all(r["h_cmd"][r.t >= 5.0] == 26_200.0) and np.all(r["h_cmd"][r.t < 5.0] == 26_000.0)
    late = r.t >= 60.0
    assert np.max(np.abs(r["h"][late] - r["h_cmd"][late])) < 10.0
    assert np.max(r["h"]) < 26_200.0 + 20.0  # overshoot below 10 % of the step
    assert np.max(np.abs(r["V"] - r["V_cmd"])) < 2.0  # the speed held through the climb
    assert np.max(np.abs(r["gamma_cmd"])) <= PTSMCPlusConfig().gamma_max_deg * DEG + 1e-15


def test_without_the_altitude_loop_it_tracks_the_scenarios_alpha_command():
    s = changed("fig3", duration_s=30.0, controller={"type": "ptsmc_plus", "altitude_loop": False})
    r = simulate(s)
    assert r.status == "ok", r.message
    assert np.all(np.abs(r["alpha"][r.t > 20.0] - r["alpha_cmd"][r.t > 20.0]) < 0.05 * DEG)
    np.testing.assert_array_equal(r["alpha_ref"], r["alpha_cmd"])


# --- bad configuration: one line naming the field -----------------------------------------------------------
BASE = """name = "bad"
duration_s = 1.0
force_source = "direct"
[controller]
type = "ptsmc_plus"
"""


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        ("alpha_min_deg = 4.0\nalpha_max_deg = 2.0\n", "alpha_max_deg = 2 must be > alpha_min_deg = 4"),
        ("acceleration_margin_m_s2 = -0.1\n",
         "controller.acceleration_margin_m_s2: Input should be greater than or equal to 0"),
        ("gamma_max_deg = 0.0\n", "controller.gamma_max_deg: Input should be greater than 0"),
        ("altitude_min_m = 30000.0\naltitude_max_m = 25000.0\n", "altitude_max_m = 25000 must be >"),
        ("[[commands.altitude]]\ntype = \"step\"\ntime_s = 1.0\ndelta_m = 12000.0\n",
         "commands.altitude: h_cmd = 38000 m at t = 1 s is outside the envelope"),
        ("[[commands.alpha]]\ntype = \"step\"\ntime_s = 0.0\ndelta_deg = 1.0\n",
         "commands.alpha: ptsmc_plus"),
    ],
)  # fmt: skip
def test_bad_configuration_is_one_line_naming_the_field(tmp_path, extra, needle):
    path = tmp_path / "bad.toml"
    path.write_text(
        BASE + extra if not extra.startswith("[[") else BASE.replace("[controller]", extra + "[controller]")
    )
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    message = str(err.value)
    assert "\n" not in message and needle in message, message


def test_alpha_limits_must_contain_the_trim():
    s = Scenario.model_validate(
        {"name": "x", "duration_s": 0.01, "force_source": "direct",
         "controller": {"type": "ptsmc_plus", "alpha_min_deg": 2.5, "alpha_max_deg": 6.0}}
    )  # fmt: skip
    with pytest.raises(
        ConfigError, match=r"alpha_min_deg/alpha_max_deg = \[2.5, 6\] deg must contain the trim"
    ):
        simulate(s)


def test_channels_and_builtins():
    assert PlusController().channels[:2] == ("V_ref", "V_ref_dot")
    for name in ("fig3-plus", "fig4-plus", "climb-accelerate"):
        assert load_scenario(name).controller.type == "ptsmc_plus"
    assert load_campaign("fig4-corners-plus").n_runs == 8
    assert load_campaign("fig4-mc-plus").n_runs == 1000
