"""Campaign files and sampling: validation errors naming the field, seeds, Latin hypercube, factorial levels.

No simulation runs here (fast).
"""

import math
import textwrap

import numpy as np
import pytest

from ahv.campaign.config import Campaign, campaign_from_toml, load_campaign, parse_path
from ahv.campaign.plan import CampaignPlan, run_seeds, sample_values
from ahv.errors import ConfigError

BASE = """
name = "t"
scenario = "fig4"
runs = 4
"""


def parse(extra: str, base: str = BASE) -> Campaign:
    return campaign_from_toml(textwrap.dedent(base) + textwrap.dedent(extra), "bad.toml")


def error_of(extra: str, base: str = BASE) -> str:
    with pytest.raises(ConfigError) as info:
        parse(extra, base)
    return str(info.value)


# --- bad campaign files: clear errors naming the field ------------------------------------------------------
@pytest.mark.parametrize(
    ("extra", "needles"),
    [
        # unknown keys, at the top level and inside a dispersion
        ("colour = 'red'\n", ["campaign bad.toml", "colour", "Extra inputs are not permitted"]),
        (
            "[[dispersion]]\nparam = 'perturbation.thrust'\ntype = 'uniform'\nlow = 0.8\nhigh = 1.2\n"
            "lo = 1\n",
            ["dispersion[0].lo", "Extra inputs are not permitted"],
        ),
        # impossible distributions
        (
            "[[dispersion]]\nparam = 'perturbation.thrust'\ntype = 'uniform'\nlow = 1.2\nhigh = 0.8\n",
            ["dispersion[0].high", "must be > low = 1.2", "got 0.8"],
        ),
        (
            "[[dispersion]]\nparam = 'disturbance.q_phase_rad'\ntype = 'normal'\nmean = 0\nsigma = 0\n",
            ["dispersion[0].sigma", "greater than 0"],
        ),
        (
            "[[dispersion]]\nparam = 'plant.mass_factor'\ntype = 'truncated_normal'\nmean = 1\nsigma = -0.1\n"
            "low = 0.9\nhigh = 1.1\n",
            ["dispersion[0].sigma", "greater than 0"],
        ),
        (
            "[[dispersion]]\nparam = 'plant.mass_factor'\ntype = 'truncated_normal'\nmean = 1\nsigma = 1e-3\n"
            "low = 1.3\nhigh = 1.4\n",
            ["dispersion[0]", "holds no probability", "impossible"],
        ),
        (
            "[[dispersion]]\nparam = 'plant.mass_factor'\ntype = 'choice'\nvalues = [1.0, 1.1]\n"
            "weights = [1]\n",
            ["dispersion[0].weights", "one weight per value"],
        ),
        (
            "[[dispersion]]\nparam = 'plant.mass_factor'\ntype = 'levels'\nvalues = [1.0, 1.0]\n",
            ["dispersion[0].values", "must not repeat"],
        ),
        (
            "[[dispersion]]\nparam = 'plant.mass_factor'\ntype = 'gamma'\n",
            ["dispersion[0]", "gamma", "uniform"],
        ),
        # distributions that leave the field's valid range, or do not fit the field
        (
            "[[dispersion]]\nparam = 'perturbation.thrust'\ntype = 'uniform'\nlow = 0.3\nhigh = 1.2\n",
            ["dispersion[0] (perturbation.thrust)", "[0.3, 1.2]", "valid range [0.5, 1.5]"],
        ),
        (
            "[[dispersion]]\nparam = 'perturbation.drag'\ntype = 'normal'\nmean = 1\nsigma = 0.1\n",
            ["dispersion[0] (perturbation.drag)", "normal is unbounded", "truncated_normal"],
        ),
        (
            "[[dispersion]]\nparam = 'perturbation.thrist'\ntype = 'uniform'\nlow = 0.8\nhigh = 1.2\n",
            ["dispersion[0].param", "perturbation.thrist", "no such scenario field", "thrust"],
        ),
        (
            "[[dispersion]]\nparam = 'commands.velocity[3].delta_m_s'\ntype = 'uniform'\nlow = 1\nhigh = 2\n",
            ["dispersion[0].param", "index 3 is out of range"],
        ),
        (
            "[[dispersion]]\nparam = 'disturbance.enabled'\ntype = 'uniform'\nlow = 0\nhigh = 1\n",
            ["dispersion[0] (disturbance.enabled)", "boolean field", "choice or levels"],
        ),
        (
            "[[dispersion]]\nparam = 'duration_s'\ntype = 'uniform'\nlow = 1\nhigh = 2\n",
            ["dispersion[0].param", "time grid"],
        ),
        (
            "[[dispersion]]\nparam = 'plant.mass_factor'\ntype = 'uniform'\nlow = 0.9\nhigh = 1.1\n"
            "[[dispersion]]\nparam = 'plant.mass_factor'\ntype = 'uniform'\nlow = 0.9\nhigh = 1.1\n",
            ["dispersion[1].param", "already dispersed by dispersion[0]"],
        ),
        # criteria and output
        ("[criteria.metrics]\nV_settle = { max = 1 }\n", ["criteria.metrics", "'V_settle' is not a metric"]),
        (
            "[criteria.metrics]\nV_iae = { }\n",
            ["criteria.metrics.V_iae", "at least one of min, max, abs_max"],
        ),
        ("[criteria.metrics]\nV_iae = { min = 2, max = 1 }\n", ["criteria.metrics.V_iae", "min = 2"]),
        ("[criteria]\nmin_pass_rate = 1.5\n", ["criteria.min_pass_rate", "less than or equal to 1"]),
        ("[output]\nchannels = ['V', 'speed']\n", ["output.channels", "'speed' is not a channel"]),
        ("[output]\nsave_rate_hz = 30.0\n", ["output.save_rate_hz", "must divide", "100 Hz"]),
        ("[overrides]\nduration_z = 3.0\n", ["overrides.duration_z", "no such scenario field"]),
        ("[overrides]\ndt_s = 0.5\n", ["overrides", "dt_s", "less than or equal to 0.01"]),
    ],
)
def test_bad_campaign_files_name_the_field(extra, needles):
    message = error_of(extra)
    assert "\n" not in message
    for needle in needles:
        assert needle in message, message


@pytest.mark.parametrize(
    ("base", "needles"),
    [
        ('name = "t"\nscenario = "fig4"\nruns = 0\n', ["runs", "greater than or equal to 1", "got 0"]),
        ('name = "t"\nscenario = "fig4"\n', ["runs: required", "levels"]),
        ('name = "t"\nscenario = "fig9"\nruns = 2\n', ["scenario", "fig9", "neither a built-in"]),
        ('name = "t"\nruns = 2\n', ["scenario", "Field required"]),
        ('name = "t"\nscenario = "fig4"\nruns = 2\nseed = -1\n', ["seed", "greater than or equal to 0"]),
        ('name = "t"\nscenario = "fig4"\nruns = 2\nsampling = "sobol"\n', ["sampling", "'random' or 'lhs'"]),
    ],
)
def test_bad_top_level(base, needles):
    message = error_of("", base)
    for needle in needles:
        assert needle in message, message


def test_invalid_toml_and_missing_file(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("name = [\n")
    with pytest.raises(ConfigError, match="campaign broken.toml: invalid TOML"):
        load_campaign(bad)
    with pytest.raises(ConfigError, match="no such file"):
        load_campaign(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match="neither a built-in"):
        load_campaign("fig5-corners")


def test_runs_override_is_validated():
    with pytest.raises(ConfigError, match="runs"):
        CampaignPlan.build(load_campaign("fig4-corners"), runs=0)


def test_relative_scenario_path_and_default_name(tmp_path):
    (tmp_path / "my_scenario.toml").write_text(load_campaign("fig4-corners").base_scenario().to_toml())
    (tmp_path / "c.toml").write_text('scenario = "my_scenario.toml"\nruns = 2\n')
    c = load_campaign(tmp_path / "c.toml")
    assert c.name == "c"
    assert c.base_scenario().name == "fig4"


def test_parse_path():
    assert parse_path("commands.alpha[0].delta_deg") == ("commands", "alpha", 0, "delta_deg")
    with pytest.raises(ConfigError, match="not a dotted field path"):
        parse_path("commands..alpha")


# --- the built-in campaigns ---------------------------------------------------------------------------------
def test_fig4_corners_is_the_eight_sign_combinations_of_eq59():
    plan = CampaignPlan.build(load_campaign("fig4-corners"))
    assert plan.n_runs == 8
    assert plan.params == ("perturbation.thrust", "perturbation.drag", "perturbation.moment")
    corners = {tuple(row) for row in plan.values}
    assert corners == {(t, d, m) for t in (0.8, 1.2) for d in (0.8, 1.2) for m in (0.8, 1.2)}
    s = plan.scenario(3)
    assert (s.perturbation.thrust, s.perturbation.drag, s.perturbation.moment) == (0.8, 1.2, 1.2)
    assert s.disturbance.enabled and s.duration_s == 100.0  # the fig4 scenario otherwise
    crit = plan.campaign.criteria
    assert crit.statuses == ("ok",) and crit.min_pass_rate == 1.0
    assert plan.decimation == 10 and plan.time.size == 1001


def test_fig4_mc_loads_and_samples_inside_the_valid_ranges():
    plan = CampaignPlan.build(load_campaign("fig4-mc"), runs=200)
    assert plan.n_runs == 200 and len(plan.params) == 13
    for j, p in enumerate(plan.params):
        d = plan.campaign.dispersion[j]
        lo, hi = d.support()
        assert np.all((plan.values[:, j] >= lo) & (plan.values[:, j] <= hi)), p
    for i in (0, 57, 199):
        plan.scenario(i)  # every run is a valid scenario


def test_to_toml_round_trip():
    c = load_campaign("fig4-mc")
    assert campaign_from_toml(c.to_toml(), "x") == c


# --- seeds and sampling -------------------------------------------------------------------------------------
def _random_campaign(sampling: str = "random") -> Campaign:
    return parse(
        f"""
        sampling = "{sampling}"
        [[dispersion]]
        param = "perturbation.thrust"
        type = "uniform"
        low = 0.8
        high = 1.2
        [[dispersion]]
        param = "plant.mass_factor"
        type = "truncated_normal"
        mean = 1.0
        sigma = 0.05
        low = 0.9
        high = 1.1
        [[dispersion]]
        param = "disturbance.q_phase_rad"
        type = "normal"
        mean = 0.0
        sigma = 1.0
        [[dispersion]]
        param = "disturbance.enabled"
        type = "choice"
        values = [true, false]
        weights = [3, 1]
        """
    )


def test_run_i_draws_from_seedsequence_spawn():
    c = _random_campaign()
    values = sample_values(c, 50, seed=7)
    u = np.random.default_rng(np.random.SeedSequence(7).spawn(50)[13]).random(4)
    assert values[13, 0] == 0.8 + 0.4 * u[0]
    assert [s.spawn_key for s in run_seeds(7, 3)] == [(0,), (1,), (2,)]
    # run i does not depend on the number of runs, and another seed gives other runs
    np.testing.assert_array_equal(sample_values(c, 20, seed=7), values[:20])
    assert not np.array_equal(sample_values(c, 20, seed=8), values[:20])


def test_distributions_have_the_right_statistics():
    c = _random_campaign()
    v = sample_values(c, 4000, seed=1)
    assert v[:, 0].min() >= 0.8 and v[:, 0].max() < 1.2
    assert abs(v[:, 0].mean() - 1.0) < 0.01
    assert v[:, 1].min() >= 0.9 and v[:, 1].max() <= 1.1
    # truncated at +-2 sigma: std = sigma * sqrt(1 - 2 * 2 phi(2) / (2 Phi(2) - 1)) = 0.8796 sigma
    assert v[:, 1].std() == pytest.approx(0.05 * 0.8796, rel=0.05)
    assert abs(v[:, 2].mean()) < 0.06 and v[:, 2].std() == pytest.approx(1.0, rel=0.05)
    assert v[:, 3].mean() == pytest.approx(0.75, abs=0.03)  # weights 3:1 for true
    assert set(np.unique(v[:, 3])) == {0.0, 1.0}


def test_latin_hypercube_fills_every_stratum_once():
    n = 64
    v = sample_values(_random_campaign("lhs"), n, seed=3)
    strata = np.floor((v[:, 0] - 0.8) / 0.4 * n).astype(int)
    assert sorted(strata) == list(range(n))
    from scipy.special import ndtr

    strata = np.floor(ndtr(v[:, 2]) * n).astype(int)
    assert sorted(strata) == list(range(n))
    np.testing.assert_array_equal(v, sample_values(_random_campaign("lhs"), n, seed=3))


def test_levels_enumerate_the_full_factorial_with_random_dispersions_beside():
    c = parse(
        """
        [[dispersion]]
        param = "perturbation.thrust"
        type = "levels"
        values = [0.8, 1.2]
        [[dispersion]]
        param = "flight.mach"
        type = "levels"
        values = [7.5, 8.0, 8.5]
        [[dispersion]]
        param = "initial_offset.h_m"
        type = "uniform"
        low = -10
        high = 10
        """,
        BASE.replace("runs = 4", "runs = 12"),
    )
    assert c.n_levels == 6
    v = sample_values(c, 12, seed=0)
    expected = [(t, m) for t in (0.8, 1.2) for m in (7.5, 8.0, 8.5)] * 2
    assert [tuple(r) for r in v[:, :2]] == expected
    assert len(np.unique(v[:, 2])) == 12  # the random one differs per run, also between repeats


def test_bool_dispersions_become_booleans_in_the_scenario():
    plan = CampaignPlan.build(_random_campaign(), runs=8, seed=5)
    for i in range(8):
        s = plan.scenario(i)
        assert s.disturbance.enabled is bool(plan.values[i, 3])
        assert s.perturbation.thrust == plan.values[i, 0]


def test_fingerprint_changes_with_runs_seed_and_campaign():
    c = _random_campaign()
    fp = CampaignPlan.build(c).fingerprint
    assert CampaignPlan.build(c).fingerprint == fp
    assert CampaignPlan.build(c, runs=5).fingerprint != fp
    assert CampaignPlan.build(c, seed=1).fingerprint != fp
    assert CampaignPlan.build(c.replace(description="x")).fingerprint != fp


def test_criteria_evaluation():
    crit = parse(
        """
        [criteria]
        statuses = ["ok"]
        [criteria.metrics]
        V_settling_time_1ms_s = { max = 90 }
        final_V_error_m_s = { abs_max = 1 }
        alpha_overshoot_deg = { min = 0, max = 0.5, nan_ok = true }
        """
    ).criteria
    good = {"V_settling_time_1ms_s": 50.0, "final_V_error_m_s": -0.5, "alpha_overshoot_deg": math.nan}
    assert crit.evaluate("ok", good) == (True, [])
    ok, why = crit.evaluate("diverged", good | {"V_settling_time_1ms_s": math.nan, "final_V_error_m_s": 3.0})
    assert not ok
    assert why == [
        "status diverged",
        "V_settling_time_1ms_s is NaN",
        "final_V_error_m_s = 3, |x| > abs_max 1",
    ]
