"""SimResult: channels and units, exports (CSV, netCDF, .mat) and round trips, partial results, figures."""

import json

import numpy as np
import pytest
import scipy.io

import ahv
from ahv.errors import ConfigError
from ahv.sim.plots import plot_comparison, plot_fig3, plot_fig4
from ahv.sim.results import CHANNEL_UNITS, CHANNELS, SimResult
from ahv.sim.scenario import load_scenario
from ahv.units import DEG


def synthetic(n=501, duration_s=5.0, status="ok", message="", scenario="fig3", info=None):
    """A full-channel result from analytic step responses (no kernel needed)."""
    t = np.linspace(0.0, duration_s, n)
    lag = 1.0 - np.exp(-t / 1.5)
    ch = {name: np.sin(0.3 * t + k) for k, name in enumerate(CHANNELS)}
    ch |= {
        "V": 2400.0 + 50.0 * lag,
        "V_cmd": np.full(n, 2450.0),
        "alpha": 0.03 + DEG * lag,
        "alpha_cmd": np.full(n, 0.03 + DEG),
        "h": 26000.0 + 10.0 * t,
        "delta_e": 0.2 * lag,
        "phi": np.minimum(0.2 + 0.1 * t, 0.55),
        "eta_f": 1.0 + 0.01 * np.sin(2.0 * np.pi * 4.0 * t),
        "eta_a": 2.0 + 0.01 * lag,
    }
    return SimResult(
        t,
        ch,
        dict(CHANNEL_UNITS),
        status,
        message,
        load_scenario(scenario) if scenario else None,
        info if info is not None else {"steps": 5000},
    )


def assert_same(a: SimResult, b: SimResult) -> None:
    np.testing.assert_array_equal(a.t, b.t)
    assert a.names == b.names
    for name in a.names:
        np.testing.assert_array_equal(a[name], b[name])
    assert a.units == b.units
    assert (a.status, a.message, a.scenario) == (b.status, b.message, b.scenario)


# --- construction -------------------------------------------------------------------------------------
def test_channel_list_and_units_match_the_contract():
    # 24 channels of every run; the paper's controller adds its 8 (q_c ... d_hat_q), the LQR its 4, ptsmc_plus
    # its 15 (V_ref ... windup_V, with the paper's names for the paper's loops)
    assert len(CHANNELS) == 24 and len(set(CHANNELS)) == 24
    from ahv.control.lqr import LQRController
    from ahv.control.ptsmc import PaperController
    from ahv.control.ptsmc_plus import PlusController

    own = set(PaperController.channels) | set(LQRController.channels) | set(PlusController.channels)
    assert set(CHANNEL_UNITS) == set(CHANNELS) | own
    assert len(PlusController.channels) == 15 and CHANNEL_UNITS["V_ref_dot"] == "m/s^2"
    assert len(PaperController.channels) == 8 and CHANNEL_UNITS["sigma_V"] == "m/s"
    units = {
        "V": "m/s",
        "alpha": "rad",
        "q": "rad/s",
        "h": "m",
        "theta": "rad",
        "delta_e": "rad",
        "delta_e_dot": "rad/s",
        "phi": "-",
        "phi_dot": "1/s",
        "phi_limit": "-",
        "phi_limit_est": "-",
        "lift": "N/m",
        "moment": "N m/m",
    }
    assert all(CHANNEL_UNITS[k] == v for k, v in units.items())


def test_getitem_units_repr_and_provenance():
    r = synthetic()
    assert r["V"][-1] == pytest.approx(2400.0 + 50.0 * (1.0 - np.exp(-5.0 / 1.5)))
    assert r["t"] is r.t and "t" in r and "V" in r and "nope" not in r
    with pytest.raises(KeyError, match="no channel 'nope'; available: V, alpha"):
        r["nope"]
    assert r.units["alpha"] == "rad"
    text = repr(r)
    assert text.startswith("SimResult(scenario='fig3', status='ok', t=[0, 5] s, 501 samples, channels=[")
    assert len(text) < 200
    assert r.info["ahv_version"] == ahv.__version__
    assert isinstance(r.info["git_revision"], str) and r.info["git_revision"]
    assert r.info["steps"] == 5000 and "created_utc" in r.info


def test_missing_units_are_filled_and_kernel_units_kept():
    t = np.arange(3.0)
    r = SimResult(t, {"V": t, "custom": t}, {"V": "m/s"})
    assert r.units == {"V": "m/s", "custom": "-"}
    assert (
        SimResult(t, {"l2_hat_alpha": t}, {"l2_hat_alpha": "rad^0.25/s"}).units["l2_hat_alpha"]
        == "rad^0.25/s"
    )
    assert r.name == "result" and r.ok and r.scenario is None


def test_result_is_immutable():
    r = synthetic()
    with pytest.raises(AttributeError):
        r.status = "diverged"
    with pytest.raises(ValueError):
        r["V"][0] = 0.0
    with pytest.raises(ValueError):
        r.t[0] = 1.0


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"status": "exploded"}, "status='exploded' must be one of ok, diverged, envelope, error"),
        ({"channels": {"V": np.zeros(4)}}, "channel 'V' has shape \\(4,\\), expected \\(3,\\)"),
        ({"t": np.array([0.0, 2.0, 1.0])}, "non-decreasing"),
        ({"t": np.zeros((3, 1))}, "1-D"),
        ({"channels": {"t": np.zeros(3)}}, "time coordinate"),
    ],
)
def test_invalid_results_are_rejected(kwargs, match):
    args = {"t": np.arange(3.0), "channels": {"V": np.zeros(3)}} | kwargs
    with pytest.raises(ConfigError, match=match):
        SimResult(**args)


# --- exports --------------------------------------------------------------------------------------------
def test_to_xarray_has_time_coordinate_units_and_provenance():
    r = synthetic()
    ds = r.to_xarray()
    assert ds["t"].attrs["units"] == "s" and ds.sizes["t"] == 501
    assert set(ds.data_vars) == set(CHANNELS)
    assert ds["alpha"].attrs["units"] == "rad" and ds["V"].attrs["units"] == "m/s"
    assert ds.attrs["status"] == "ok" and ds.attrs["scenario_name"] == "fig3"
    assert load_scenario("fig3").to_toml() == ds.attrs["scenario_toml"]
    assert json.loads(ds.attrs["info_json"])["steps"] == 5000
    assert ds.attrs["ahv_version"] == ahv.__version__


def test_netcdf_round_trip_is_exact_and_atomic(tmp_path):
    r = synthetic(info={"steps": 5000, "trim": {"alpha_deg": 1.7, "nan": float("nan")}, "wall_time_s": 0.5})
    path = r.to_netcdf(tmp_path / "sub" / "run.nc")
    assert path.is_file()
    back = SimResult.from_netcdf(path)
    assert_same(r, back)
    assert back.info["trim"] == {"alpha_deg": 1.7, "nan": None} and back.info["steps"] == 5000
    assert back.info["git_revision"] == r.info["git_revision"]
    # overwrite in place; no temporary files are left behind
    synthetic(status="diverged", message="stopped").to_netcdf(path)
    assert SimResult.from_netcdf(path).status == "diverged"
    assert sorted(p.name for p in path.parent.iterdir()) == ["run.nc"]


def test_from_netcdf_errors(tmp_path):
    with pytest.raises(ConfigError, match="no such file"):
        SimResult.from_netcdf(tmp_path / "missing.nc")


def test_csv_has_unit_header_and_full_precision(tmp_path):
    r = synthetic()
    path = r.to_csv(tmp_path / "run.csv")
    lines = path.read_text().splitlines()
    comments = [ln for ln in lines if ln.startswith("#")]
    assert any(ln == "# status: ok" for ln in comments)
    assert any(ln.startswith("# scenario: {") for ln in comments)
    header = lines[len(comments)]
    assert header.startswith("t [s],V [m/s],alpha [rad],q [rad/s],h [m],theta [rad],eta_f [-]")
    assert "moment [N m/m]" in header
    data = np.loadtxt(path, delimiter=",", comments="#", skiprows=len(comments) + 1)
    assert data.shape == (501, 1 + len(CHANNELS))
    np.testing.assert_array_equal(data[:, 0], r.t)
    np.testing.assert_array_equal(data[:, 1 + CHANNELS.index("alpha")], r["alpha"])


def test_mat_file_holds_one_variable_per_channel(tmp_path):
    r = synthetic()
    m = scipy.io.loadmat(r.to_mat(tmp_path / "run.mat"))
    np.testing.assert_array_equal(m["t"].ravel(), r.t)
    for name in CHANNELS:
        np.testing.assert_array_equal(m[name].ravel(), r[name])
    assert [str(x[0]) for x in m["names"].ravel()] == list(CHANNELS)
    assert [str(x[0]) for x in m["units"].ravel()] == [CHANNEL_UNITS[n] for n in CHANNELS]
    assert str(m["status"][0]) == "ok"
    assert 'name = "fig3"' in str(m["scenario_toml"][0])


def test_save_writes_each_format_and_partial_results_the_same_way(tmp_path):
    r = synthetic(
        n=137, duration_s=1.36, status="envelope", message="run stopped at t = 1.360 s (above range)"
    )
    paths = r.save(tmp_path / "out", formats=("csv", "nc", "mat", "netcdf"))
    assert list(paths) == ["csv", "netcdf", "mat"]
    assert {p.name for p in paths.values()} == {"fig3.csv", "fig3.nc", "fig3.mat"}
    assert all(p.is_file() and p.stat().st_size > 1000 for p in paths.values())
    back = SimResult.from_netcdf(paths["netcdf"])
    assert_same(r, back)
    assert back.status == "envelope" and back.t.size == 137
    assert "# message: run stopped at t = 1.360 s" in paths["csv"].read_text()
    assert r.save(tmp_path, stem="custom")["csv"].name == "custom.csv"
    with pytest.raises(ConfigError, match="format='xlsx' must be one of csv, netcdf, mat"):
        r.save(tmp_path, formats=("xlsx",))


def test_single_sample_and_scenario_free_results_are_savable(tmp_path):
    r = SimResult(np.zeros(1), {"V": [2400.0]}, status="diverged", message="nan at t = 0")
    paths = r.save(tmp_path, ("csv", "netcdf", "mat"))
    back = SimResult.from_netcdf(paths["netcdf"])
    assert_same(r, back)
    assert back.scenario is None and paths["csv"].name == "result.csv"


def _with_calibration(r: SimResult, calibration: str | None) -> SimResult:
    return r.replace(scenario=r.scenario.model_copy(update={"calibration": calibration}))


@pytest.mark.parametrize(
    ("calibration", "name"), [("chen2020-matched", "chen2020-matched"), (None, "none"), ("none", "none")]
)
def test_every_export_records_the_calibration(tmp_path, calibration, name):
    import xarray as xr

    from ahv.calibration import load_calibration

    r = _with_calibration(synthetic(n=11, duration_s=0.1), calibration)
    factors = load_calibration(calibration).changed()  # {} for none
    assert r.calibration() == (name, factors)
    paths = r.save(tmp_path, ("csv", "netcdf", "mat"))
    with xr.open_dataset(paths["netcdf"], engine="h5netcdf") as ds:
        assert ds.attrs["calibration"] == name
        assert json.loads(ds.attrs["calibration_factors_json"]) == factors
    comments = [ln for ln in paths["csv"].read_text().splitlines() if ln.startswith("#")]
    assert f"# calibration: {name}" in comments
    line = next(ln for ln in comments if ln.startswith("# calibration_factors: "))
    assert json.loads(line.removeprefix("# calibration_factors: ")) == factors
    m = scipy.io.loadmat(paths["mat"])
    assert str(m["calibration"][0]) == name
    assert json.loads(str(m["calibration_factors_json"][0])) == factors
    assert SimResult.from_netcdf(paths["netcdf"]).calibration() == (name, factors)


def test_the_calibration_simulate_recorded_wins_and_a_result_without_a_scenario_is_unknown(tmp_path):
    info = {"calibration": "of the force model", "calibration_factors": {"aero_load": 0.9}}
    r = synthetic(n=11, duration_s=0.1, info=info)  # a calibrated force_model, no scenario calibration
    assert r.to_xarray().attrs["calibration"] == "of the force model"
    bare = SimResult(np.zeros(1), {"V": [2400.0]})
    assert bare.calibration() == ("unknown", None)
    assert bare.to_xarray().attrs["calibration_factors_json"] == "null"
    assert "# calibration: unknown" in bare.to_csv(tmp_path / "bare.csv").read_text().splitlines()


# --- figures ------------------------------------------------------------------------------------------
def _is_png(path):
    return path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 20_000


def test_fig3_fig4_and_comparison_pngs(tmp_path):
    import matplotlib.pyplot as plt

    r = synthetic()
    assert _is_png(plot_fig3(r, tmp_path / "a" / "fig3.png"))
    assert _is_png(plot_fig4(synthetic(scenario="fig4"), tmp_path / "fig4.png"))
    partial = synthetic(n=50, duration_s=0.49, status="diverged", message="non-finite state")
    runs = {"parameter adaptive": r, "UE lambda = 5": synthetic(scenario="fig2b"), "UE lambda = 0.5": partial}
    assert _is_png(plot_comparison(runs, tmp_path / "fig2.png"))
    # missing channels are marked, not an error
    sparse = SimResult(r.t, {"V": r["V"], "V_cmd": r["V_cmd"]})
    assert _is_png(plot_fig3(sparse, tmp_path / "sparse.png"))
    assert plt.get_fignums() == []  # nothing left open in pyplot
    with pytest.raises(ConfigError, match="at least one run"):
        plot_comparison({}, tmp_path / "none.png")
