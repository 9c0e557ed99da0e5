"""``ahv campaign`` as a real subprocess: exit codes, errors, progress, and a driver killed then resumed."""

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import psutil
import pytest
import xarray as xr

from ahv.campaign import SerialExecutor, open_results, run_campaign

CAMPAIGN = """
name = "cli"
scenario = "fig4"
runs = {runs}
seed = 5
[overrides]
duration_s = 3.0
force_source = "direct"
[[dispersion]]
param = "perturbation.thrust"
type = "uniform"
low = 0.8
high = 1.2
[[dispersion]]
param = "disturbance.alpha_phase_rad"
type = "uniform"
low = 0.0
high = 3.0
[criteria.metrics]
alpha_overshoot_deg = {{ max = {limit} }}
"""

VOLATILE = {"created_utc", "executor", "wall_time_s", "driver_host", "resumed_runs", "python_version"}


def ahv(*args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ahv", "campaign", *args], capture_output=True, text=True,
                          timeout=timeout)  # fmt: skip


def write(path: Path, runs: int = 4, limit: float = 0.5) -> Path:
    path.write_text(CAMPAIGN.format(runs=runs, limit=limit))
    return path


def test_bad_campaign_file_exits_2_with_one_line_naming_the_field(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text('name = "b"\nscenario = "fig4"\nruns = 2\n[[dispersion]]\nparam = "plant.mass_factor"\n'
                   'type = "uniform"\nlow = 1.1\nhigh = 0.9\n')  # fmt: skip
    r = ahv(str(bad))
    assert r.returncode == 2
    assert r.stdout == ""
    assert r.stderr.strip() == (
        "ahv: error: campaign bad.toml: dispersion[0].high: must be > low = 1.1, got 0.9"
    )
    zero = tmp_path / "zero.toml"
    zero.write_text('scenario = "fig4"\nruns = 0\n')
    r = ahv(str(zero))
    assert r.returncode == 2 and "runs: Input should be greater than or equal to 1, got 0" in r.stderr


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (
            ("--workers", "2", "--dask-local", "2"),
            "choose one executor option, got --workers and --dask-local",
        ),
        (("--runs", "0"), "--runs=0 must be >= 1"),
        (("--scheduler", "nonsense"), "must look like tcp://HOST:PORT"),
    ],
)
def test_bad_options_exit_2(tmp_path, args, needle):
    r = ahv(str(write(tmp_path / "c.toml")), *args)
    assert r.returncode == 2 and needle in r.stderr, r.stderr


def test_list_shows_the_builtin_campaigns():
    r = ahv("--list")
    assert r.returncode == 0 and "fig4-corners" in r.stdout and "fig4-mc" in r.stdout


def test_exit_code_0_when_criteria_pass_and_3_when_they_fail(tmp_path):
    out = tmp_path / "pass"
    r = ahv(str(write(tmp_path / "ok.toml")), "--out", str(out), "--workers", "2", "--progress")
    assert r.returncode == 0, r.stderr
    assert "Campaign cli: passed" in r.stdout and "4 of 4" in r.stdout
    assert "4/4" in r.stderr and "failing" in r.stderr  # the progress bar: runs done, failures
    assert (out / "campaign.nc").is_file() and (out / "summary.html").is_file()
    # the same campaign with an unreachable criterion: results written, verdict FAILED, exit code 3
    out = tmp_path / "fail"
    r = ahv(str(write(tmp_path / "strict.toml", limit=0.001)), "--out", str(out), "--serial", "--json",
            "--no-plots")  # fmt: skip
    assert r.returncode == 3, r.stderr
    payload = json.loads(r.stdout)
    assert payload["passed"] is False and payload["n_passed"] == 0 and payload["runs"] == 4
    assert payload["failed_runs"][0]["failed"].startswith("alpha_overshoot_deg = ")
    assert (out / "metrics.csv").read_text().count("\n") == 5


def test_driver_killed_then_resume_is_identical_to_an_uninterrupted_campaign(tmp_path):
    runs = 30
    spec = write(tmp_path / "c.toml", runs=runs)
    reference = tmp_path / "reference"
    run_campaign(spec, reference, executor=SerialExecutor(), plots=False)

    out = tmp_path / "out"
    journal = out / ".journal"
    cmd = [
        sys.executable,
        "-m",
        "ahv",
        "campaign",
        str(spec),
        "--out",
        str(out),
        "--workers",
        "2",
        "--no-progress",
    ]
    driver = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    workers: list[psutil.Process] = []
    try:
        deadline = time.monotonic() + 120
        while len(list(journal.glob("run_*.npz"))) < 4:
            assert driver.poll() is None, driver.stderr.read().decode()
            assert time.monotonic() < deadline, "no runs journalled within 120 s"
            time.sleep(0.01)
        workers = psutil.Process(driver.pid).children(recursive=True)
        os.kill(driver.pid, signal.SIGKILL)
        driver.wait(timeout=30)
        # the pool workers notice that the driver is gone and exit (no orphans)
        _, alive = psutil.wait_procs(workers, timeout=20)
        assert not alive, f"orphaned pool workers: {alive}"
    finally:
        if driver.poll() is None:
            driver.kill()
            driver.wait(timeout=30)
        for proc in workers:
            if proc.is_running():
                proc.kill()
        driver.stderr.close()
    done = len(list(journal.glob("run_*.npz")))
    assert 4 <= done < runs, "the driver finished before it was killed"
    assert not (out / "campaign.nc").exists()
    assert not list(journal.glob("*.tmp"))

    r = ahv(str(spec), "--out", str(out))  # forgetting --resume does not throw the runs away
    assert r.returncode == 2 and "pass --resume to continue it" in r.stderr

    r = ahv(str(spec), "--out", str(out), "--resume", "--workers", "2", "--json", "--no-plots")
    assert r.returncode == 0, r.stderr
    payload = json.loads(r.stdout)
    assert payload["resumed_runs"] == done and payload["n_passed"] == runs
    assert not journal.exists()
    with open_results(out) as a, open_results(reference) as b:
        assert a.attrs["resumed_runs"] == done
        for ds in (a, b):
            ds.attrs = {k: v for k, v in ds.attrs.items() if k not in VOLATILE}
        xr.testing.assert_identical(a.load(), b.load())
        np.testing.assert_array_equal(a.trajectory.values, b.trajectory.values)
    assert (out / "metrics.csv").read_bytes() == (reference / "metrics.csv").read_bytes()


def test_resume_of_a_finished_campaign_only_resummarises(tmp_path):
    spec = write(tmp_path / "c.toml", runs=2)
    out = tmp_path / "out"
    assert ahv(str(spec), "--out", str(out), "--serial", "--no-plots").returncode == 0
    before = (out / "campaign.nc").read_bytes()
    r = ahv(str(spec), "--out", str(out), "--resume", "--json", "--no-plots")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["executor"] == "none (already complete)"
    assert (out / "campaign.nc").read_bytes() == before


def test_relative_scenario_file(tmp_path):
    from ahv.sim.scenario import load_scenario

    sub = tmp_path / "cfg"
    sub.mkdir()
    base = load_scenario("fig4").model_copy(update={"duration_s": 2.0, "force_source": "direct"})
    (sub / "short.toml").write_text(base.to_toml())
    (sub / "c.toml").write_text(textwrap.dedent("""
        scenario = "short.toml"
        runs = 2
        [[dispersion]]
        param = "perturbation.drag"
        type = "choice"
        values = [0.9, 1.1]
        """))  # fmt: skip
    r = ahv(str(sub / "c.toml"), "--out", str(tmp_path / "out"), "--serial", "--no-plots", "--json",
            "--seed", "9", "--runs", "3")  # fmt: skip
    assert r.returncode == 0, r.stderr
    with open_results(tmp_path / "out") as ds:
        assert ds.sizes["time"] == 21 and ds.attrs["campaign_name"] == "c"
        assert ds.attrs["seed"] == 9 and ds.sizes["run"] == 3


def test_campaign_outputs_name_the_calibration(tmp_path):
    from ahv.calibration import load_calibration

    spec = tmp_path / "c.toml"
    spec.write_text(textwrap.dedent("""
        name = "cal"
        scenario = "fig3"
        runs = 2
        [overrides]
        duration_s = 0.2
        force_source = "direct"
        [[dispersion]]
        param = "perturbation.thrust"
        type = "uniform"
        low = 0.95
        high = 1.05
        """))  # fmt: skip
    factors = load_calibration("chen2020-matched").changed()
    for extra, name, want in ((("--calibration", "chen2020-matched"), "chen2020-matched", factors),
                              ((), "none", {})):  # fmt: skip
        out = tmp_path / name
        r = ahv(str(spec), "--out", str(out), "--serial", "--no-plots", "--json", *extra)
        assert r.returncode == 0, r.stderr
        assert json.loads(r.stdout).get("calibration") == (name if want else None)  # as ahv trim
        with open_results(out) as ds:
            assert ds.attrs["calibration"] == name
            assert json.loads(ds.attrs["calibration_factors_json"]) == want
        prov = json.loads((out / "summary.json").read_text())["provenance"]
        assert prov["calibration"] == name and prov["calibration_factors"] == pytest.approx(want)
        page = (out / "summary.html").read_text()
        if want:
            assert "calibrated plant: chen2020-matched &mdash; not the first-principles model" in page
            assert "aero_load = 0.7847" in page
        else:
            assert "plant: first principles (calibration: none)" in page and "calibrated plant" not in page


def test_a_summary_of_an_older_results_file_takes_the_calibration_from_its_base_scenario():
    from ahv.campaign.summary import _calibration

    assert _calibration({"base_scenario_toml": 'calibration = "chen2020-matched"\n'}) == {
        "calibration": "chen2020-matched", "calibration_factors": None,
    }  # fmt: skip
    assert _calibration({"base_scenario_toml": 'name = "fig3"\n'}) == {
        "calibration": "none", "calibration_factors": {},
    }  # fmt: skip


def test_builtin_fig4_corners_reports_an_honest_verdict(tmp_path):
    """The 8 Eq. (59) corners on the full fig4 scenario (100 s, force table): exit code 3 means "criteria not
    met", and the adverse corners T x 0.8, D x 1.2 fail (fig4.toml: too little thrust margin to settle the
    +50 m/s step in 100 s)."""
    r = ahv("fig4-corners", "--out", str(tmp_path), "--json", "--no-plots", timeout=600)
    assert r.returncode in (0, 3), r.stderr
    payload = json.loads(r.stdout)
    assert r.returncode == (0 if payload["passed"] else 3)
    assert payload["runs"] == 8 and sum(payload["status_counts"].values()) == 8
    with open_results(tmp_path) as ds:
        adverse = (ds["perturbation.thrust"] == 0.8) & (ds["perturbation.drag"] == 1.2)
        assert int(adverse.sum()) == 2
        assert not ds.passed.values[adverse.values].any()
        assert all("V_settling_time_1ms_s" in f for f in ds.failed_criteria.values[adverse.values])
