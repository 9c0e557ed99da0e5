"""Campaign execution: identical per-run results from every executor, fault tolerance, failure recording,
resume.

The campaigns are short (3 s of fig4 on the direct forces: no force table to load in fresh workers) so that
the process pools and Dask clusters started here dominate the run time, not the simulations.
"""

import json
import math
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from ahv.campaign import (
    CampaignError,
    DaskExecutor,
    ProcessPoolExecutor,
    SerialExecutor,
    load_campaign,
    open_results,
    run_campaign,
)
from ahv.campaign.worker import Fault
from ahv.errors import ConfigError

SMALL = """
name = "small"
scenario = "fig4"
runs = 6
seed = 11
[overrides]
duration_s = 3.0
force_source = "direct"
[[dispersion]]
param = "perturbation.thrust"
type = "uniform"
low = 0.8
high = 1.2
[[dispersion]]
param = "perturbation.moment"
type = "levels"
values = [0.8, 1.2]
[[dispersion]]
param = "disturbance.q_phase_rad"
type = "uniform"
low = 0.0
high = 6.283185307179586
[[dispersion]]
param = "plant.mass_factor"
type = "truncated_normal"
mean = 1.0
sigma = 0.05
low = 0.9
high = 1.1
[[dispersion]]
param = "commands.velocity[0].delta_m_s"
type = "uniform"
low = 40.0
high = 60.0
[criteria.metrics]
alpha_overshoot_deg = { max = 0.5 }
[output]
save_rate_hz = 20.0
"""

# Attributes that legitimately differ between two executions of the same campaign.
VOLATILE = {"created_utc", "executor", "wall_time_s", "driver_host", "resumed_runs", "python_version"}


@pytest.fixture(scope="module")
def small_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("campaign") / "small.toml"
    path.write_text(SMALL)
    return path


@pytest.fixture(scope="module")
def reference(small_file, tmp_path_factory):
    """The campaign run serially in this process: the reference every executor must reproduce."""
    out = tmp_path_factory.mktemp("serial")
    result = run_campaign(small_file, out, executor=SerialExecutor(), plots=False)
    assert result.runs == 6 and result.status_counts == {"ok": 6}
    return out


def assert_same_results(a: Path, b: Path) -> None:
    """The two campaigns' data arrays are exactly equal (NaN where NaN), and the metrics CSV byte-equal."""
    with open_results(a) as da, open_results(b) as db:
        for ds in (da, db):
            ds.attrs = {k: v for k, v in ds.attrs.items() if k not in VOLATILE}
        xr.testing.assert_identical(da.load(), db.load())
        np.testing.assert_array_equal(da.trajectory.values, db.trajectory.values)
    assert (a / "metrics.csv").read_bytes() == (b / "metrics.csv").read_bytes()


def timing(out: Path) -> list[dict]:
    import csv

    with open(out / "timing.csv") as fh:
        return list(csv.DictReader(fh))


def test_reference_layout(reference):
    with open_results(reference) as ds:
        # 30 metrics: 23, 6 for the ptsmc_plus criteria (altitude, command excess, eta growth), the time on
        # the throttle's choking limit
        assert dict(ds.sizes) == {"run": 6, "time": 61, "channel": 11, "metric": 30}
        assert ds.trajectory.dims == ("run", "time", "channel")
        np.testing.assert_allclose(ds.time.values, np.arange(61) * 0.05)
        assert "perturbation.thrust" in ds.coords and ds["perturbation.thrust"].dims == ("run",)
        assert list(ds["perturbation.moment"].values) == [0.8, 1.2] * 3
        assert ds.attrs["seed"] == 11 and ds.attrs["runs"] == 6
        assert 'name = "fig4"' in ds.attrs["base_scenario_toml"]
        assert ds.attrs["git_revision"] and ds.attrs["ahv_version"]
        v = ds.trajectory.sel(channel="V").values
        assert np.all(np.isfinite(v)) and v.shape == (6, 61)
        assert ds.channel_units.sel(channel="alpha").item() == "rad"
        # run 2's velocity step is its dispersed value
        step = ds["commands.velocity[0].delta_m_s"].values[2]
        v_cmd = ds.trajectory.sel(channel="V_cmd").values[2]
        assert v_cmd[-1] - v[2, 0] == pytest.approx(step, abs=1e-9)
    assert not (reference / ".journal").exists()


def test_process_pool_matches_serial(small_file, reference, tmp_path):
    result = run_campaign(small_file, tmp_path, executor=ProcessPoolExecutor(2))
    assert result.executor == "process pool (2 workers, spawn)"
    assert_same_results(reference, tmp_path)
    for name in ("summary.html", "summary.json", "plots/envelopes.png", "plots/histograms.png",
                 "plots/scatter.png"):  # fmt: skip
        assert (tmp_path / name).is_file(), name
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["runs"] == 6 and summary["pass_rate"] == 1.0
    assert set(summary["metrics"]) >= {"V_iae", "alpha_overshoot_deg"}
    assert summary["metrics"]["alpha_overshoot_deg"]["criterion"] == {"max": 0.5}
    assert os.getpid() not in {int(r["worker"].split(":")[1]) for r in timing(tmp_path)}


def test_forkserver_pool_matches_serial_and_fork_is_refused(small_file, reference, tmp_path):
    run_campaign(small_file, tmp_path, executor=ProcessPoolExecutor(2, "forkserver"), summary=False)
    assert_same_results(reference, tmp_path)
    with pytest.raises(ConfigError, match="not fork"):
        ProcessPoolExecutor(2, "fork")


def test_dask_local_cluster_matches_serial(small_file, reference, tmp_path):
    result = run_campaign(small_file, tmp_path, executor=DaskExecutor(n_local=2), summary=False)
    assert result.executor == "dask LocalCluster (2 workers on 127.0.0.1)"
    assert_same_results(reference, tmp_path)


def test_pool_worker_killed_mid_campaign_every_run_completes(small_file, reference, tmp_path):
    marker = tmp_path / "killed"
    executor = ProcessPoolExecutor(2)
    out = tmp_path / "out"
    fault = Fault("exit", runs=(2,), marker=str(marker))
    result = run_campaign(small_file, out, executor=executor, fault=fault, summary=False)
    assert marker.read_text().endswith("run 2\n")  # the worker running run 2 died (os._exit)
    assert executor.restarts >= 1
    assert result.status_counts == {"ok": 6}
    assert int(timing(out)[2]["attempts"]) >= 2
    assert_same_results(reference, out)


def test_pool_run_that_always_kills_its_worker_is_bounded(small_file, reference, tmp_path):
    campaign = load_campaign(small_file).replace(max_retries=1)
    result = run_campaign(campaign, tmp_path, executor=ProcessPoolExecutor(2), fault=Fault("exit", runs=(1,)),
                          summary=False)  # fmt: skip
    assert result.status_counts == {"ok": 5, "error": 1}
    with open_results(tmp_path) as ds, open_results(reference) as ref:
        assert ds.status.values[1] == "error"
        assert "worker process died 2 times" in ds.message.values[1]
        assert ds.n_samples.values[1] == 0 and np.all(np.isnan(ds.trajectory.values[1]))
        others = [0, 2, 3, 4, 5]
        np.testing.assert_array_equal(ds.trajectory.values[others], ref.trajectory.values[others])
        np.testing.assert_array_equal(ds.metrics.values[others], ref.metrics.values[others])


def test_dask_worker_killed_mid_campaign_every_run_completes(small_file, reference, tmp_path):
    marker = tmp_path / "killed"
    out = tmp_path / "out"
    fault = Fault("exit", runs=(3,), marker=str(marker))
    result = run_campaign(small_file, out, executor=DaskExecutor(n_local=2), fault=fault, summary=False)
    assert marker.exists()
    assert result.status_counts == {"ok": 6}
    assert_same_results(reference, out)


def test_a_run_that_raises_is_recorded_as_failed_with_its_message(small_file, reference, tmp_path):
    result = run_campaign(
        small_file, tmp_path, executor=ProcessPoolExecutor(2), fault=Fault("raise", runs=(3,))
    )
    assert result.status_counts == {"ok": 5, "error": 1}
    assert not result.passed  # criteria.statuses = ["ok"]
    with open_results(tmp_path) as ds:
        assert ds.status.values[3] == "error"
        assert ds.message.values[3] == "RuntimeError: injected fault in run 3"
        assert ds.failed_criteria.values[3] == "status error; alpha_overshoot_deg is NaN"
        assert ds.passed.values[3] == 0 and np.all(np.isnan(ds.metrics.values[3]))
    rows = (tmp_path / "metrics.csv").read_text().splitlines()
    assert rows[4].startswith("3,error,0,") and rows[4].endswith("RuntimeError: injected fault in run 3")
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary["worst_runs"][0]["run"] == 3 and summary["status_counts"] == {"ok": 5, "error": 1}


def test_diverged_and_raising_runs_are_recorded_never_dropped(tmp_path):
    (tmp_path / "fail.toml").write_text(textwrap.dedent("""
        name = "failures"
        scenario = "fig4"
        [overrides]
        duration_s = 3.0
        force_source = "direct"
        [[dispersion]]
        param = "flight.altitude_m"
        type = "levels"
        values = [26000.0, 80000.0]
        [[dispersion]]
        param = "initial_offset.alpha_deg"
        type = "levels"
        values = [0.0, 3.0]
        [[dispersion]]
        param = "initial_offset.q_deg_s"
        type = "levels"
        values = [0.0, 10.0]
        """))  # fmt: skip
    result = run_campaign(tmp_path / "fail.toml", tmp_path / "out", executor=SerialExecutor(), plots=False)
    assert result.runs == 8
    with open_results(tmp_path / "out") as ds:
        status = list(ds.status.values)
        assert status[:4] == ["ok", "ok", "ok", "diverged"]  # 3 deg and 10 deg/s off trim: diverges
        assert status[4:] == ["error"] * 4  # 80 km: no trim, simulate raises
        assert "diverged" in ds.message.values[3] and "run stopped at t =" in ds.message.values[3]
        rows = int(ds.n_samples.values[3])
        assert 0 < rows < ds.sizes["time"]
        v = ds.trajectory.sel(channel="V").values[3]
        assert np.all(np.isfinite(v[:rows])) and np.all(np.isnan(v[rows:]))
        assert np.isfinite(ds.metrics.sel(metric="V_iae").values[3])  # metrics of the partial record
        assert ds.message.values[5].startswith("TrimError: no level-flight trim")
    assert result.n_passed == 3 and result.status_counts == {"ok": 3, "diverged": 1, "error": 4}


def test_resume_in_process_gives_identical_results(small_file, reference, tmp_path):
    partial = run_campaign(small_file, tmp_path, executor=SerialExecutor(), stop_after=2)
    assert partial.files == {} and len(list((tmp_path / ".journal").glob("run_*.npz"))) == 2
    assert not (tmp_path / "campaign.nc").exists()
    with pytest.raises(ConfigError, match="interrupted campaign 'small' .2 of 6 runs done.: pass --resume"):
        run_campaign(small_file, tmp_path, executor=SerialExecutor())
    with pytest.raises(ConfigError, match="another campaign .differs in seed"):
        run_campaign(small_file, tmp_path, executor=SerialExecutor(), seed=12, resume=True)
    result = run_campaign(small_file, tmp_path, executor=ProcessPoolExecutor(2), resume=True, plots=False)
    assert result.resumed == 2 and result.status_counts == {"ok": 6}
    assert_same_results(reference, tmp_path)
    again = run_campaign(small_file, tmp_path, executor=SerialExecutor(), resume=True, plots=False)
    assert again.executor == "none (already complete)" and again.n_passed == 6
    with pytest.raises(ConfigError, match="results of another campaign"):
        run_campaign(small_file, tmp_path, runs=5, resume=True)


# --- a real scheduler and worker started as separate processes ---------------------------------------------
def _dask_cli() -> Path:
    path = Path(sys.executable).with_name("dask")
    if not path.exists():
        pytest.skip("the dask command line is not installed")
    return path


def _stop(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=15)


@pytest.fixture
def dask_processes(tmp_path):
    """``dask scheduler`` and ``dask worker`` (2 single-threaded worker processes) on 127.0.0.1."""
    yield from _dask_processes(tmp_path, [])


@pytest.fixture(scope="module")
def tls_cluster(tmp_path_factory):
    """The same over mutual TLS: one temporary self-signed CA/certificate/key (``Security.temporary()``,
    written to PEM files as an operator's would be) for the scheduler, the workers and the admitted client."""
    pytest.importorskip("cryptography")  # Security.temporary() needs it
    from distributed.security import Security

    tmp_path = tmp_path_factory.mktemp("tls")
    sec = Security.temporary()
    files = {"ca": tmp_path / "ca.pem", "cert": tmp_path / "cert.pem", "key": tmp_path / "key.pem"}
    files["ca"].write_text(sec.tls_ca_file)
    files["cert"].write_text(sec.tls_client_cert)
    files["key"].write_text(sec.tls_client_key)
    tls = ["--tls-ca-file", files["ca"], "--tls-cert", files["cert"], "--tls-key", files["key"]]
    for address in _dask_processes(tmp_path, tls):
        yield address, files


def _dask_processes(tmp_path, tls: list):
    dask = _dask_cli()
    sched_file = tmp_path / "scheduler.json"
    log = open(tmp_path / "dask.log", "w")  # noqa: SIM115 - closed in finally
    procs: list[subprocess.Popen] = []
    protocol = ["--protocol", "tls"] if tls else []
    try:
        procs.append(subprocess.Popen(
            [dask, "scheduler", "--host", "127.0.0.1", "--port", "0", "--scheduler-file", sched_file,
             "--no-dashboard", *protocol, *tls], stdout=log, stderr=log, start_new_session=True,
        ))  # fmt: skip
        deadline = time.monotonic() + 60
        while not sched_file.exists() or not sched_file.read_text().strip():
            assert procs[0].poll() is None, (tmp_path / "dask.log").read_text()
            assert time.monotonic() < deadline, "the dask scheduler did not start within 60 s"
            time.sleep(0.1)
        address = json.loads(sched_file.read_text())["address"]
        procs.append(subprocess.Popen(
            [dask, "worker", "--scheduler-file", sched_file, "--nworkers", "2", "--nthreads", "1",
             "--host", "127.0.0.1", "--no-dashboard", *tls], stdout=log, stderr=log, start_new_session=True,
        ))  # fmt: skip
        yield address
    finally:
        for proc in reversed(procs):
            _stop(proc)
        log.close()


def test_real_scheduler_and_workers_via_the_cli(dask_processes, small_file, reference, tmp_path):
    assert dask_processes.startswith("tcp://127.0.0.1:")
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "ahv", "campaign", str(small_file), "--scheduler", dask_processes,
           "--out", str(out), "--json", "--no-plots"]  # fmt: skip
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    payload = json.loads(r.stdout)
    assert payload["executor"] == f"dask scheduler {dask_processes}" and payload["n_passed"] == 6
    assert_same_results(reference, out)
    workers = {row["worker"] for row in timing(out)}
    assert all(w.split(":")[1] != str(os.getpid()) for w in workers)


def test_tls_cluster_admits_its_own_and_refuses_others(tls_cluster, small_file, reference, tmp_path):
    """A tls:// scheduler: the campaign with the cluster's certificates equals the serial runs; a client
    without certificates, or with another CA's, is refused with one line (exit 1), before any run."""
    address, files = tls_cluster
    assert address.startswith("tls://127.0.0.1:")
    base = [sys.executable, "-m", "ahv", "campaign", str(small_file), "--scheduler", address, "--no-plots"]
    out = tmp_path / "out"
    tls = ["--tls-ca-file", files["ca"], "--tls-cert", files["cert"], "--tls-key", files["key"]]
    r = subprocess.run(
        [*base, "--out", str(out), "--json", *tls], capture_output=True, text=True, timeout=300
    )
    assert r.returncode == 0, r.stderr
    payload = json.loads(r.stdout)
    assert payload["executor"] == f"dask scheduler {address}" and payload["n_passed"] == 6
    assert_same_results(reference, out)

    refused = tmp_path / "refused"
    r = subprocess.run([*base, "--out", str(refused)], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1
    assert r.stderr.strip().count("\n") == 0 and "Traceback" not in r.stderr
    assert f"scheduler {address} needs the client's TLS certificates: give --tls-ca-file" in r.stderr
    assert not (refused / "results.nc").exists()

    from distributed.security import Security

    stranger = Security.temporary()  # a certificate of another CA: the scheduler's handshake rejects it
    with pytest.raises(CampaignError, match=f"cannot use dask scheduler {address}: ") as info:
        DaskExecutor(address=address, security=stranger, connect_timeout_s=5.0).start()
    assert "\n" not in str(info.value)


def test_tls_options_are_checked_before_connecting(tmp_path):
    pem, missing = tmp_path / "ca.pem", str(tmp_path / "no.pem")
    pem.write_text("not used")
    cases = {
        ("--tls-ca-file", str(pem)): "--tls-ca-file needs --scheduler tls://HOST:PORT, got --scheduler None",
        ("--scheduler", "tcp://127.0.0.1:1", "--tls-cert", str(pem)):
            "--tls-cert needs --scheduler tls://HOST:PORT, got --scheduler tcp://127.0.0.1:1",
        ("--scheduler", "tls://127.0.0.1:1", "--tls-cert", str(pem)):
            "--tls-cert without --tls-ca-file: mutual TLS needs the CA and a certificate",
        ("--scheduler", "tls://127.0.0.1:1", "--tls-ca-file", str(pem), "--tls-cert", missing):
            f"--tls-cert={missing!r}: no such file",
    }  # fmt: skip
    for args, message in cases.items():
        cmd = [sys.executable, "-m", "ahv", "campaign", "fig4-corners", "--out", str(tmp_path / "o"), *args]
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
        assert r.returncode == 2, (args, r.stderr)
        assert message in r.stderr and r.stderr.strip().count("\n") == 0, (args, r.stderr)
    with pytest.raises(ConfigError, match="TLS certificates need a tls://HOST:PORT scheduler"):
        DaskExecutor(address="tcp://127.0.0.1:1", security=object())


def test_tune_on_the_tls_cluster_equals_serial_and_is_refused_without_certificates(tls_cluster, tmp_path):
    """``ahv tune`` takes the same --tls-* options: its trials over TLS are the serial study's; without the
    certificates it stops with one line before any trial."""
    pytest.importorskip("optuna")
    from test_tune import SPEC

    address, files = tls_cluster
    spec = tmp_path / "t.toml"
    spec.write_text(SPEC.format(holdout=0))
    base = [sys.executable, "-m", "ahv", "tune", str(spec), "--no-holdout", "--no-plots", "--json"]
    tls = ["--tls-ca-file", files["ca"], "--tls-cert", files["cert"], "--tls-key", files["key"]]
    runs = {}
    for name, where in (("tls", ["--scheduler", address, *tls]), ("serial", ["--serial"])):
        r = subprocess.run([*base, "--out", str(tmp_path / name), *where], capture_output=True, text=True,
                           timeout=600)  # fmt: skip
        assert r.returncode in (0, 3), r.stderr
        runs[name] = (json.loads(r.stdout), (tmp_path / name / "trials.csv").read_text())
    assert runs["tls"][0]["best_params"] == runs["serial"][0]["best_params"]
    # every trial: the same parameters; its metrics within ulps (the workers compile the kernels in another
    # order than the driver: the last bits of a run may differ, docs/architecture.md "Determinism")
    tls_rows, serial_rows = ([line.split(",") for line in text.splitlines() if not line.startswith("#")]
                             for text in (runs["tls"][1], runs["serial"][1]))  # fmt: skip
    header = tls_rows[0]
    assert header == serial_rows[0] and len(tls_rows) == len(serial_rows) > 1
    for a, b in zip(tls_rows[1:], serial_rows[1:], strict=True):
        for name, x, y in zip(header, a, b, strict=True):
            try:
                number = not name.startswith("gains.") and math.isfinite(float(x))
            except ValueError:
                number = False
            if number:
                assert float(x) == pytest.approx(float(y), rel=1e-9, abs=1e-12), (name, x, y)
            else:  # the parameters, statuses and reasons
                assert x == y, (name, x, y)
    refused = [*base, "--out", str(tmp_path / "refused"), "--scheduler", address]
    r = subprocess.run(refused, capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and r.stderr.strip().count("\n") == 0, r.stderr
    assert f"scheduler {address} needs the client's TLS certificates" in r.stderr
