"""``ahv tune``: determinism (serial = pool), kill and resume, a known optimum, a diverging trial, bad specs,
the aggregations, and ``--controller`` on ``ahv simulate`` / ``ahv campaign``.

The studies are small (2 dispersed runs of 3 s per trial, a handful of trials) so that the module stays
well under a minute once numba's cache is warm.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

pytest.importorskip("optuna")  # the [tune] extra (in [test]); ahv.tune.spec and .objective do not need it

from ahv.campaign import ProcessPoolExecutor, SerialExecutor  # noqa: E402
from ahv.errors import ConfigError
from ahv.tune.objective import aggregate
from ahv.tune.spec import Constraint, Objective, spec_from_toml

SPEC = """
name = "t"
campaign = "fig4-mc"
runs_per_trial = 2
trials = 6
batch = 3
startup_trials = 2
seed = 11
[overrides]
duration_s = 3.0
[[parameter]]
path = "gains.alpha.l1"
low = 0.1
high = 5.0
scale = "log"
[[parameter]]
path = "gains.alpha.k2"
low = 1e-4
high = 1e-2
scale = "log"
[objective]
metric = "alpha_iae_deg_s"
aggregate = "mean"
[[constraint]]
metric = "alpha_overshoot_deg"
aggregate = "worst"
max = 0.3
[holdout]
runs = {holdout}
seed = 3
"""


def spec(holdout: int = 0, text: str = SPEC):
    return spec_from_toml(text.format(holdout=holdout), "t.toml")


def trials_of(result):
    return [(r.number, r.params, r.score.objective, r.score.feasible) for r in result.trials]


@pytest.fixture(scope="module")
def serial_study(tmp_path_factory):
    from ahv.tune import tune

    out = tmp_path_factory.mktemp("serial")
    return tune(spec(holdout=2), out, executor=SerialExecutor(), plots=True)


def test_same_seed_gives_the_same_trials_and_best_serial_and_on_the_pool(serial_study, tmp_path):
    from ahv.sim.scenario import load_controller
    from ahv.tune import tune

    pool = tune(spec(), tmp_path / "pool", executor=ProcessPoolExecutor(2), holdout=False, plots=False)
    a, b = trials_of(serial_study), trials_of(pool)
    assert [t[:2] for t in a] == [t[:2] for t in b]  # the same parameters, bit for bit
    np.testing.assert_allclose([t[2] for t in a], [t[2] for t in b], rtol=1e-9)
    assert serial_study.best.number == pool.best.number
    # trial 0 is the starting point: the paper's alpha gains (Table 3: l1 = 1, k2 = 0.001)
    assert serial_study.trials[0].params == {"gains.alpha.l1": 1.0, "gains.alpha.k2": 0.001}
    # another seed samples other trials (the seed is what fixes them)
    other = tune(spec().replace(seed=12), tmp_path / "other", executor=SerialExecutor(), holdout=False,
                 plots=False)  # fmt: skip
    assert [t[1] for t in trials_of(other)][1:] != [t[1] for t in a][1:]
    # the outputs: best.toml is a complete [controller] table that --controller reads back
    out = serial_study.out
    table = load_controller(out / "best.toml")
    assert table == serial_study.best.table
    assert table["gains"]["alpha"]["l1"] == serial_study.best.params["gains.alpha.l1"]
    assert set(table["gains"]) == {"alpha", "velocity", "pitch"}
    rows = [line for line in (out / "trials.csv").read_text().splitlines() if not line.startswith("#")]
    assert len(rows) == 1 + 6
    hold = json.loads((out / "holdout.json").read_text())
    assert hold["runs"] == 2 and set(hold) >= {"best", "start"}
    assert (out / "holdout" / "best" / "campaign.nc").is_file()
    assert (out / "plots" / "objective.png").is_file() and (out / "summary.html").is_file()
    summary = json.loads((out / "summary.json").read_text())
    assert summary["trials"] == 6 and summary["trials_wall_time_s"] > 0
    import xarray as xr

    with xr.open_dataset(out / "study.nc", engine="h5netcdf") as ds:
        assert ds.sizes["trial"] == 6 and ds.sizes["run"] == 2
        np.testing.assert_array_equal(ds["objective"].values, [t[2] for t in a])


def test_a_study_killed_mid_batch_and_resumed_ends_as_an_uninterrupted_one(serial_study, tmp_path):
    import optuna

    from ahv.tune import tune

    out = tmp_path / "killed"
    stopped = tune(spec(holdout=2), out, executor=SerialExecutor(), stop_after=4)
    assert stopped.stopped and len(stopped.trials) == 4
    storage = optuna.storages.JournalStorage(
        optuna.storages.journal.JournalFileBackend(str(out / "study.journal"))
    )
    states = [t.state.name for t in optuna.load_study(study_name="t", storage=storage).trials]
    assert states == ["COMPLETE"] * 4 + ["RUNNING"] * 2  # trials 4, 5 asked, not told: "killed"
    with pytest.raises(ConfigError, match="--resume"):
        tune(spec(holdout=2), out, executor=SerialExecutor())
    resumed = tune(spec(holdout=2), out, executor=SerialExecutor(), resume=True)
    assert resumed.resumed_trials == 4
    assert trials_of(resumed) == trials_of(serial_study)
    assert [r.batch for r in resumed.trials] == [
        0,
        0,
        0,
        1,
        1,
        1,
    ]  # the cut batch was completed, not a new one
    assert resumed.best.number == serial_study.best.number
    assert resumed.holdout["best"]["objective"] == pytest.approx(serial_study.holdout["best"]["objective"])
    # a resume with another spec is refused (another K; another name)
    with pytest.raises(ConfigError, match="another spec"):
        tune(spec(holdout=2).replace(runs_per_trial=3), out, executor=SerialExecutor(), resume=True)
    with pytest.raises(ConfigError, match="holds the study 't', not 'u'"):
        tune(spec(holdout=2).replace(name="u"), out, executor=SerialExecutor(), resume=True)


LQR_SPEC = """
name = "lqr"
campaign = "fig4-mc"
runs_per_trial = 2
trials = {trials}
batch = 2
startup_trials = 3
seed = 5
[overrides]
duration_s = 3.0
[controller]
type = "lqr"
alpha_error_deg = {start}
[[parameter]]
path = "alpha_error_deg"
low = {low}
high = 5.0
scale = "log"
[objective]
metric = "alpha_iae_deg_s"
aggregate = "mean"
[[constraint]]
metric = "status"
aggregate = "pass_rate"
min_rate = 1.0
[holdout]
runs = 0
"""


def test_a_known_optimum_is_found(tmp_path):
    """The LQR's alpha weight is 1 / alpha_error_deg^2 (Bryson's rule): the smaller the accepted alpha
    error, the heavier the weight and the faster the alpha loop, so the integrated |alpha error| grows
    monotonically with alpha_error_deg and its minimum over [0.5, 5] is the lower bound 0.5 (a bound at
    which this plant still flies every run; below ~0.3 the loop leaves the envelope, next test)."""
    from ahv.campaign.plan import CampaignPlan
    from ahv.sim.metrics import compute_metrics
    from ahv.sim.simulate import simulate
    from ahv.tune import tune

    s = spec_from_toml(LQR_SPEC.format(trials=14, start=1.0, low=0.5), "lqr.toml")
    result = tune(s, tmp_path, executor=SerialExecutor(), plots=False)
    # the value at the bound, by direct simulation of the same two dispersed runs (not through the tuner)
    plan = CampaignPlan.build(s.base_campaign(), runs=2, seed=5)
    at_bound = np.mean([compute_metrics(simulate(plan.scenario(k).with_controller({"alpha_error_deg": 0.5})))
                        ["alpha_iae_deg_s"] for k in range(2)])  # fmt: skip
    at_start = result.trials[0].score.objective
    best = result.best
    assert best.params["alpha_error_deg"] < 0.6
    assert at_bound <= best.score.objective <= at_bound + 0.1 * (at_start - at_bound)
    # the monotone trend the reason predicts, over the trials the study ran
    x = np.array([r.params["alpha_error_deg"] for r in result.trials])
    y = np.array([r.score.objective for r in result.trials])
    from scipy.stats import spearmanr

    assert spearmanr(x, y).statistic > 0.9


def test_a_diverging_trial_is_recorded_as_failed_with_its_reason_and_the_study_goes_on(tmp_path):
    """alpha_error_deg = 0.1 puts so heavy a weight on alpha that the LQR's elevator drives the plant out of
    the force table within 3 s (status envelope): trial 0, the enqueued start, is that run."""
    from ahv.tune import tune

    s = spec_from_toml(LQR_SPEC.format(trials=4, start=0.1, low=0.05), "lqr.toml")
    result = tune(s, tmp_path, executor=SerialExecutor(), plots=False)
    first = result.trials[0]
    assert first.params["alpha_error_deg"] == 0.1
    assert not first.score.feasible and "envelope" in first.status
    assert any(
        "pass rate of status in (ok) >= 1 violated" in r and "envelope" in r for r in first.score.reasons
    )
    assert len(result.trials) == 4  # the study went on
    csv = (tmp_path / "trials.csv").read_text()
    assert "envelope" in csv


# --- bad specs: one line naming the field, exit code 2 ------------------------------------------------------
BAD = [
    ('path = "gains.alpha.l1"', 'path = "gains.alpha.kk"', "parameter[0].path: gains.alpha.kk: not a gain"),
    ('path = "gains.alpha.k2"', 'path = "omega_qq_s"',
     "parameter[1].path: omega_qq_s: no such controller field"),
    ("low = 1e-4\nhigh = 1e-2", "low = 1e-2\nhigh = 1e-4", "parameter[1].high: must be > low = 0.01"),
    ('metric = "alpha_iae_deg_s"', 'metric = "alpha_iae"', "objective.metric: 'alpha_iae' is not a metric"),
    ('metric = "alpha_overshoot_deg"\naggregate = "worst"',
     'metric = "final_V_error_m_s"\naggregate = "cvar"\nalpha = 0.1',
     "constraint[0]: aggregate 'cvar' cannot take 'final_V_error_m_s'"),
    ('metric = "alpha_iae_deg_s"\naggregate = "mean"', 'metric = "status"\naggregate = "mean"',
     "objective: aggregate 'mean' cannot take 'status'"),
    ("low = 0.1\nhigh = 5.0", "low = 0.1\nhigh = 0.5",
     "parameter[0] (gains.alpha.l1): the starting value 1 lies"),
]  # fmt: skip


@pytest.mark.parametrize(("old", "new", "message"), BAD)
def test_a_bad_spec_is_one_line_naming_the_field_and_exit_2(tmp_path, old, new, message):
    text = SPEC.format(holdout=0)
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    r = subprocess.run([sys.executable, "-m", "ahv", "tune", str(path), "--serial"], capture_output=True,
                       text=True, timeout=120)  # fmt: skip
    assert r.returncode == 2, r.stderr
    assert r.stdout == ""
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr
    assert lines[0].startswith("ahv: error: tune bad.toml: ")
    assert message in lines[0]


def test_the_hold_out_seed_must_differ_from_the_training_seed():
    with pytest.raises(ConfigError, match="holdout.seed: must differ from the training seed 11"):
        spec_from_toml(SPEC.format(holdout=10).replace("seed = 3", "seed = 11"), "t.toml")


# --- aggregations ------------------------------------------------------------------------------------------
def runs(values, status="ok"):
    return [(status, {"V_iae": v}) for v in values]


def test_aggregations_follow_their_definitions():
    x = list(range(1, 17))  # 1 .. 16
    # K = 16: p95 is the 16th smallest (16 x 0.95 = 15.2 -> 16), p50 the 8th
    assert aggregate(Objective(metric="V_iae", aggregate="percentile", q=95), runs(x), None) == 16
    assert aggregate(Objective(metric="V_iae", aggregate="percentile", q=50), runs(x), None) == 8
    # CVaR 0.25: mean of the 4 worst, (13 + 14 + 15 + 16) / 4
    assert aggregate(Objective(metric="V_iae", aggregate="cvar", alpha=0.25), runs(x), None) == 14.5
    assert aggregate(Objective(metric="V_iae", aggregate="mean"), runs(x), None) == 8.5
    # a constraint with min: the bad side is low, a NaN is -inf there
    c = Constraint(metric="V_iae", aggregate="worst", min=0.5)
    assert aggregate(c, runs([3.0, 2.0]), None, high_bad=False) == 2.0
    assert aggregate(c, runs([3.0, math.nan]), None, high_bad=False) == -math.inf
    # NaN (undefined, e.g. not settled) is the worst value on a high bad side
    assert aggregate(Objective(metric="V_iae", aggregate="worst"), runs([1.0, math.nan]), None) == math.inf
    band = Objective(metric="V_iae", aggregate="pass_rate", run={"max": 10.0})
    assert aggregate(band, runs([1.0, 11.0, math.nan, 5.0]), None) == 0.5


def test_ahv_simulate_does_not_import_optuna():
    code = ("import sys, ahv.cli.app, ahv.tune.spec, ahv.tune.objective; "
            "print('optuna' in sys.modules)")  # fmt: skip
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.stdout.strip() == "False", r.stderr


# --- --controller on ahv simulate and ahv campaign ----------------------------------------------------------
def ahv(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ahv", *args], capture_output=True, text=True, timeout=300)


def test_controller_option_on_simulate_fig4_and_campaign_fig4_corners(tmp_path):
    from ahv.campaign.store import read_attrs
    from ahv.sim.scenario import load_controller

    robust = load_controller("ptsmc-robust")
    plain = ahv("simulate", "fig4", "--out", str(tmp_path / "a"), "--no-plot", "--json")
    tuned = ahv(
        "simulate",
        "fig4",
        "--out",
        str(tmp_path / "b"),
        "--no-plot",
        "--json",
        "--controller",
        "ptsmc-robust",
    )
    assert plain.returncode in (0, 3) and tuned.returncode in (0, 3), tuned.stderr
    a, b = json.loads(plain.stdout), json.loads(tuned.stdout)
    assert a["V_iae"] != b["V_iae"]  # another controller flew the run
    r = ahv("campaign", "fig4-corners", "--serial", "--no-plots", "--out", str(tmp_path / "c"), "--json",
            "--controller", "ptsmc-robust")  # fmt: skip
    assert r.returncode in (0, 3), r.stderr
    assert json.loads(r.stdout)["runs"] == 8
    base = read_attrs(tmp_path / "c" / "campaign.nc")["base_scenario_toml"]
    k1 = robust["gains"]["velocity"]["k1"]
    assert f"k1 = {k1!r}" in base or f"k1 = {k1}" in base
    bad = ahv("simulate", "fig4", "--controller", "no-such-controller")
    assert bad.returncode == 2 and "controller 'no-such-controller' is neither a built-in" in bad.stderr


def test_the_same_trials_on_dask(serial_study, tmp_path):
    pytest.importorskip("distributed")
    from ahv.campaign import DaskExecutor
    from ahv.tune import tune

    dask = tune(spec(), tmp_path / "dask", executor=DaskExecutor(n_local=1), holdout=False, plots=False)
    assert [t[:2] for t in trials_of(dask)] == [t[:2] for t in trials_of(serial_study)]
    assert dask.best.number == serial_study.best.number


def test_cmaes_is_deterministic_and_resumes(tmp_path):
    """CMA-ES keeps its state in the trials' system attributes: a resumed study restores it and asks the
    same trials (optuna's CmaEsSampler; the sampler per ask is seeded as for TPE)."""
    from ahv.tune import tune

    text = SPEC.replace("startup_trials = 2", 'startup_trials = 1\nsampler = "cmaes"').replace(
        "trials = 6", "trials = 9"
    )
    s = spec_from_toml(text.format(holdout=0), "c.toml")
    full = tune(s, tmp_path / "a", executor=SerialExecutor(), holdout=False, plots=False)
    tune(s, tmp_path / "b", executor=SerialExecutor(), stop_after=5)
    resumed = tune(s, tmp_path / "b", executor=SerialExecutor(), resume=True, holdout=False, plots=False)
    assert trials_of(resumed) == trials_of(full)
    params = [tuple(r.params.values()) for r in full.trials]
    assert len(set(params)) == len(params)  # a batch's trials are distinct samples, not one repeated


def test_the_value_told_for_an_infeasible_trial_is_worse_than_the_reference():
    from ahv.tune.objective import Score, penalised

    feasible = Score(0.4, 0.4)
    infeasible = Score(0.3, 0.3, [0.5, -1.0], [0.0, 0.0], False)
    assert penalised(feasible, 2.0) == 0.4
    assert penalised(infeasible, 2.0) == 2.0 + 1.0 + 0.5  # reference + 1 + the positive violations


PLUS_SPEC = """
name = "plus"
campaign = "fig4-mc-plus"
runs_per_trial = 1
trials = 6
batch = 6
startup_trials = 6
seed = 4
enqueue_start = false
[overrides]
duration_s = 2.0
[[parameter]]
path = "alpha_max_deg"
low = -3.0
high = 8.0
[objective]
metric = "alpha_iae_deg_s"
aggregate = "mean"
[holdout]
runs = 0
"""


def test_parameters_that_make_no_valid_controller_are_an_infeasible_trial_with_the_reason(tmp_path):
    """ptsmc_plus requires alpha_max_deg > alpha_min_deg (default -1): a sampled alpha_max_deg <= -1 makes no
    controller, an infeasible trial without runs; one below the trim alpha (1.79 deg) makes a controller that
    cannot fly the scenario, a run of status error; both carry the message, and the study goes on."""
    from ahv.tune import tune

    result = tune(spec_from_toml(PLUS_SPEC, "plus.toml"), tmp_path, executor=SerialExecutor(), plots=False)
    assert len(result.trials) == 6
    by = {"schema": [], "scenario": [], "ok": []}
    for r in result.trials:
        x = r.params["alpha_max_deg"]
        by["schema" if x <= -1.0 else "scenario" if x < 1.79 else "ok"].append(r)
    assert by["schema"] and by["ok"]
    for r in by["schema"]:
        assert not r.score.feasible and r.status == []
        assert "invalid controller: controller: ptsmc_plus: alpha_max_deg" in r.score.reasons[0]
    for r in by["scenario"]:
        assert not r.score.feasible and r.status == ["error"]
        assert "must contain the trim angle of attack" in r.score.reasons[0]
    assert all(r.score.feasible for r in by["ok"])
