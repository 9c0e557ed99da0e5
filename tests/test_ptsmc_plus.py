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
    """The reference's clipping: its rate inside the controller's own estimates (not the truth: see
    test_margin_estimate_against_the_plants_true_full_throttle_acceleration)."""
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


OBSERVER_SETTLED_S = 5.0
"""Both observer poles at -1/s (``observer_bandwidth_rad_s`` = 1): after 5 s its start from steady flight
has decayed to < 5 % (t e^-t)."""
OPTIMISTIC_ERROR_M_S2 = 0.25
"""Bound on ``a_max_est - a_true`` once the observer has settled. Measured: 0.19 m/s^2 at T x 0.8, D x 1.2
(the nominal design model's G_V overrates the thrust slope by 1 / 0.8 between the throttle's position and
its limit; the observer's d_hat corrects only the acceleration at the position), 0.22 m/s^2 at M 9 / 22 km
5 s after the start (the observer still following the aeroelastic transient; 0.19 after 10 s), 0.01-0.04
at the nominal and T x 1.2 conditions."""
PESSIMISTIC_ERROR_M_S2 = 0.7
"""Bound on ``a_true - a_max_est`` once settled (measured 0.63 at T x 1.2, D x 0.8: the slope underrated by
1 / 1.2; the reference is then slower than it could be, never beyond the margin)."""


@pytest.mark.parametrize(
    ("scenario", "updates"),
    [
        ("fig4-plus", {"perturbation": {"thrust": 0.8, "drag": 1.2, "moment": 0.8}}),  # the adverse corner
        ("fig4-plus", {"perturbation": {"thrust": 0.8, "drag": 1.2, "moment": 1.2}}),
        ("fig4-plus", {"perturbation": {"thrust": 1.2, "drag": 0.8, "moment": 0.8}}),
        ("fig4-plus", {}),  # T, D, M x 1.2
        ("fig3-plus", {"flight": {"mach": 6.0, "altitude_m": 24_000.0}}),  # the choking limit binds
        ("fig3-plus", {"flight": {"mach": 9.0, "altitude_m": 22_000.0}}),  # the aeroelastic transient
    ],
)
def test_margin_estimate_against_the_plants_true_full_throttle_acceleration(scenario, updates):
    """``a_max_est`` against the truth: the perturbed plant's V-dot (``DynamicModel.rhs``, the Eq. (59)
    factors, the true eta and the actuator's true stop ``phi_limit``) at full throttle from the saved
    state, every 10 ms. Once the observer has settled the estimate is within the stated errors, and the
    velocity reference never demands more than the true full-throttle acceleration less the margin plus
    the optimistic error. In the first seconds the observer starts from steady flight while the perturbed
    plant is not in it (and at M 9 / 22 km the beams swing through eta_f -6.5 .. 16): there the estimate is
    off by up to 1.8 m/s^2 (fig4-plus corners) and 2.5 m/s^2 (M 9 / 22 km), and the demand exceeds the true
    margin by up to 0.85 m/s^2 (asserted <= 1; the reference's lead limit keeps V_ref within 1 m/s of V)."""
    from ahv.dynamics import DynamicModel
    from ahv.dynamics.eom import STATE_NAMES, S
    from ahv.forces.model import ForceModel
    from ahv.table import cached_table

    s = changed(scenario, **updates)
    r = simulate(s)
    assert r.status == "ok", r.message
    p = s.perturbation
    plant = DynamicModel(s.model, table=cached_table(ForceModel()), perturbation=(p.thrust, p.drag, p.moment))
    c = r.channels
    x = np.column_stack([c[n] for n in STATE_NAMES])  # every saved row (100 Hz)
    u = np.column_stack([c["delta_e"], c["phi_limit"]])
    a_true = np.array([plant.rhs(xi, ui)[S.V] for xi, ui in zip(x, u, strict=True)])
    settled = r.t >= OBSERVER_SETTLED_S
    err = c["a_max_est"] - a_true
    assert np.max(err[settled]) <= OPTIMISTIC_ERROR_M_S2
    assert np.max(-err[settled]) <= PESSIMISTIC_ERROR_M_S2
    demand = c["V_ref_dot"] - (a_true - s.controller.acceleration_margin_m_s2)
    assert np.max(demand[settled]) <= OPTIMISTIC_ERROR_M_S2
    assert np.max(demand) <= 1.0  # the start (docstring)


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
