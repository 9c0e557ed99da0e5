"""``ahv envelope`` and ``ahv.analysis.envelope``: trims over a grid, why points do not trim, files, errors.

The reference numbers come from the other commands run as separate processes (``ahv trim``, ``ahv forces``,
``ahv modes``): the envelope must give the same trim, Phi_choke and short-period root as them, and its
reason for a failed point must agree with the bound ``ahv trim`` reports pressing against.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import numpy as np
import pandas as pd
import pytest
import xarray as xr

import ahv.analysis
from ahv.analysis.envelope import envelope_points
from ahv.analysis.trim import trim
from ahv.cli.envelope import parse_grid
from ahv.dynamics import DynamicModel
from ahv.dynamics.actuators import ActuatorParams
from ahv.errors import InputError

# the keys the issue asks of every point, spelled out here (not imported) so that a rename fails the test
POINT_KEYS = {
    "mach",
    "altitude_m",
    "trimmed",
    "reason",
    "alpha_deg",
    "delta_e_deg",
    "phi",
    "phi_choke",
    "sp_unstable_root_1_s",
}


def run(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "ahv", *args], capture_output=True, text=True, timeout=300)


@pytest.fixture(scope="module")
def small(tmp_path_factory):
    """``ahv envelope`` on Mach 5, 8, 10 x 26, 35 km (rigid, direct), as JSON, with its files."""
    out = tmp_path_factory.mktemp("envelope")
    r = run("envelope", "--mach", "5:10:3", "--altitude-m", "26000:35000:2", "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    points = {(p["mach"], p["altitude_m"]): p for p in data["points"]}
    return out, data, points


def test_json_has_one_point_per_grid_node_with_the_keys(small):
    _, data, points = small
    assert len(data["points"]) == 3 * 2 == data["n_points"]
    assert set(points) == {(m, h) for m in (5.0, 7.5, 10.0) for h in (26_000.0, 35_000.0)}
    for p in data["points"]:
        assert POINT_KEYS <= set(p), POINT_KEYS - set(p)
        assert p["reason"] in data["reason_codes"]
        assert p["trimmed"] == (p["reason"] == "trimmed")
        if not p["trimmed"]:
            assert p["alpha_deg"] is None and p["phi_choke"] is None  # JSON null, not a made-up number
    assert data["n_trimmed"] == sum(p["trimmed"] for p in data["points"])


@pytest.mark.parametrize("where", ["under-a-file", "/proc/ahv-no-such-dir"])
def test_unwritable_output_directory_is_bad_input_before_any_work(where, tmp_path):
    if where == "under-a-file":
        blocker = tmp_path / "a-file"
        blocker.write_text("not a directory\n")
        where = str(blocker / "out")
    r = run("envelope", "--mach", "8", "--altitude-m", "26000", "--out", where)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert f"cannot use {where}" in r.stderr and "writable directory" in r.stderr


def test_design_point_matches_ahv_trim_forces_and_modes(tmp_path):
    r = run("envelope", "--mach", "8", "--altitude-m", "26000", "--no-plot", "--json", "--out", str(tmp_path))
    assert r.returncode == 0, r.stderr
    (p,) = json.loads(r.stdout)["points"]
    t = json.loads(run("trim", "--mach", "8", "--altitude-m", "26000", "--json").stdout)
    assert p["trimmed"] and p["reason"] == "trimmed"
    for key in ("alpha_deg", "delta_e_deg", "phi"):
        assert p[key] == pytest.approx(t[key], rel=1e-12, abs=1e-14), key
    f = run("forces", "--mach", "8", "--altitude-m", "26000", "--alpha-deg", repr(t["alpha_deg"]),
            "--delta-e-deg", repr(t["delta_e_deg"]), "--phi", repr(t["phi"]), "--json")  # fmt: skip
    phi_choke = json.loads(f.stdout)["phi_choke"]
    assert p["phi_choke"] == pytest.approx(phi_choke, rel=1e-12)
    assert p["phi_margin"] == pytest.approx(phi_choke - t["phi"], rel=1e-12)
    modes = json.loads(
        run("modes", "--mach", "8", "--altitude-m", "26000", "--model", "rigid", "--json").stdout
    )
    sp = [m["real"] for m in modes["modes"] if m["label"] == "short period" and m["imag"] == 0.0]
    assert p["sp_unstable_root_1_s"] == pytest.approx(max(sp), rel=1e-9)
    assert max(sp) > 0  # paper Table 2: the rigid short period has an unstable real root (+1.20 there)


def _pressed_bound(mach: float, altitude_m: float) -> float:
    """The Phi bound ``ahv trim`` says its best point presses against (it exits 1 with the message)."""
    r = run("trim", "--mach", f"{mach:g}", "--altitude-m", f"{altitude_m:g}")
    assert r.returncode == 1, r.stdout
    m = re.search(r"pressed against phi <= ([0-9.]+)", r.stderr)
    assert m, r.stderr
    return float(m.group(1))


def test_mach_5_at_35_km_fails_on_thermal_choking_as_ahv_trim_says(small):
    _, _, points = small
    p = points[(5.0, 35_000.0)]
    assert not p["trimmed"] and p["reason"] == "thermal_choking"
    bound = _pressed_bound(5.0, 35_000.0)
    assert bound < 0.55  # not the throttle limit (paper Table 5) ...
    assert p["phi_limit"] == pytest.approx(bound, rel=1e-5)  # ... but the choking bound ahv trim names
    assert "thermal-choking bound" in p["reason_text"] and f"{bound:.4g}" in p["reason_text"]


def test_mach_10_at_35_km_fails_on_the_throttle_limit_and_needs_more_fuel(small):
    _, _, points = small
    p = points[(10.0, 35_000.0)]
    assert not p["trimmed"] and p["reason"] == "throttle_limit"
    assert _pressed_bound(10.0, 35_000.0) == 0.55
    # with the throttle limit lifted the trim exists (below thermal choking) at the Phi the envelope names
    op = trim(DynamicModel("rigid"), 10.0, 35_000.0, actuators=ActuatorParams(phi_max=1.0))
    assert op.phi > 0.55 and p["phi_required"] == pytest.approx(op.phi, rel=1e-6)
    assert f"{op.phi:.4g}" in p["reason_text"]


def test_the_issue_facts_rigid_fails_at_35_km_and_at_30_km_for_mach_5_to_6():
    ds = ahv.analysis.envelope([5.0, 5.5, 6.0, 6.5, 8.0, 10.0], [24_000.0, 30_000.0, 35_000.0], linear=False)
    trimmed = ds.trimmed.to_pandas()
    assert not trimmed[35_000.0].any()  # every Mach at 35 km ...
    assert not trimmed.loc[[5.0, 5.5, 6.0], 30_000.0].any()  # ... and Mach 5-6 at 30 km fail
    assert trimmed.loc[[6.5, 8.0, 10.0], 30_000.0].all() and trimmed[24_000.0].all()
    reasons = ds.reason.to_pandas()
    assert set(reasons.loc[[5.0, 5.5, 6.0], 30_000.0]) == {"thermal_choking"}
    assert set(reasons.loc[[8.0, 10.0], 35_000.0]) == {"throttle_limit"}


def test_files_netcdf_csv_png_agree_with_the_json(small):
    out, data, _ = small
    assert set(data["files"]) == {"netcdf", "csv", "png"}
    for name in ("envelope.nc", "envelope.csv", "envelope.png"):
        assert (out / name).is_file() and (out / name).stat().st_size > 0, name
    assert (out / "envelope.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    with xr.open_dataset(out / "envelope.nc", engine="h5netcdf") as ds:
        assert ds.alpha_deg.dims == ("mach", "altitude_m") and ds.alpha_deg.shape == (3, 2)
        assert ds.alpha_deg.attrs["units"] == "deg" and ds.phi_choke.attrs["units"] == "1"
        assert ds.sp_unstable_root_1_s.attrs["units"] == "1/s"
        assert ds.attrs["model"] == "rigid" and ds.attrs["phi_choke_source"] == "direct"
        reason = ds.reason.sel(mach=5.0, altitude_m=35_000.0).item()
        assert (reason.decode() if isinstance(reason, bytes) else reason) == "thermal_choking"
        alpha = float(ds.alpha_deg.sel(mach=10.0, altitude_m=26_000.0))
    csv = pd.read_csv(out / "envelope.csv", comment="#")
    assert len(csv) == 6 and list(csv.columns[:9]) == [
        "mach", "altitude_m", "trimmed", "reason", "alpha_deg", "delta_e_deg", "phi", "phi_choke",
        "sp_unstable_root_1_s",
    ]  # fmt: skip
    row = csv[(csv.mach == 10.0) & (csv.altitude_m == 26_000.0)].iloc[0]
    assert row.alpha_deg == alpha  # full precision in the CSV
    point = next(p for p in data["points"] if p["mach"] == 10.0 and p["altitude_m"] == 26_000.0)
    assert point["alpha_deg"] == alpha


def test_python_api_dataset_units_and_flexible_modes():
    full = ahv.analysis.envelope([8.0], [26_000.0], model="flexible")
    assert dict(full.sizes) == {"mach": 1, "altitude_m": 1}
    ds = full.isel(mach=0, altitude_m=0)
    for name, var in ds.data_vars.items():
        assert "description" in var.attrs, name
        if name not in ("reason", "reason_text"):
            assert "units" in var.attrs, name
    # in-vacuo cantilever frequencies 16.03 (fore) and 19.57 rad/s (aft) (model notes §4.2), moved < 10 %
    assert float(ds.flex_fore_wn_rad_s) == pytest.approx(16.03, rel=0.1)
    assert float(ds.flex_aft_wn_rad_s) == pytest.approx(19.57, rel=0.1)
    assert 0 < float(ds.flex_fore_zeta) < 0.1 and 0 < float(ds.flex_aft_zeta) < 0.1
    op = trim(DynamicModel("weak"), 8.0, 26_000.0)
    assert float(ds.eta_f) == pytest.approx(op.eta_f, rel=1e-12)
    assert float(ds.eta_a) == pytest.approx(op.eta_a, rel=1e-12)
    (p,) = envelope_points(full)
    assert p["trimmed"] is True and math.isfinite(p["sp_unstable_root_1_s"])


def test_netcdf_file_reads_back_identical(tmp_path):
    from ahv.analysis.envelope import save_envelope

    ds = ahv.analysis.envelope([8.0, 10.0], [26_000.0, 35_000.0], model="flexible")
    files = save_envelope(ds, tmp_path)
    with xr.open_dataset(files["netcdf"], engine="h5netcdf") as back:
        xr.testing.assert_identical(back.load(), ds)


def test_an_interrupt_keeps_the_points_done():
    from ahv.analysis.envelope import EnvelopeInterrupted

    def ctrl_c_after_three(done, total):
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(EnvelopeInterrupted) as info:
        ahv.analysis.envelope([8.0, 9.0], [24_000.0, 26_000.0, 35_000.0], linear=False,
                              progress=ctrl_c_after_three)  # fmt: skip
    exc = info.value
    assert isinstance(exc, KeyboardInterrupt) and (exc.done, exc.total) == (3, 6)
    reasons = [str(r) for r in exc.dataset.reason.values.ravel()]
    assert reasons == ["trimmed", "trimmed", "throttle_limit", "not_run", "not_run", "not_run"]
    assert exc.dataset.attrs["complete"] == 0 and not exc.dataset.trimmed.values[1].any()


def test_table_source_names_points_outside_its_axes():
    from ahv.forces.model import ForceModel
    from ahv.table import build_table

    table = build_table(ForceModel(), "coarse", progress=False)  # Mach axis 4-11, altitude 14-38 km
    ds = ahv.analysis.envelope([3.5, 7.5], [27_500.0], source="table", table=table, linear=False)
    assert str(ds.reason.sel(mach=3.5).item()) == "outside_table"
    assert "Mach 3.5 is outside the force table's mach axis [4, 11]" in str(
        ds.reason_text.sel(mach=3.5).item()
    )
    assert ds.attrs["source"] == "table" and ds.attrs["phi_choke_source"] == "direct"


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (("--mach", "5:10"), "--mach='5:10' must be LO:HI:N"),
        (("--mach", "5:10:0"), "N = 0 must be in 1..1000"),
        (("--mach", "5:x:3"), "--mach='5:x:3' must be LO:HI:N"),
        (("--altitude-m", "30000:20000:3"), "HI = 20000 is below LO = 30000"),
        (("--mach", "0.5:2:4"), "--mach='0.5:2:4': Mach must be > 1"),
        (("--altitude-m", "20000:90000:2"), "--altitude-m='20000:90000:2': altitudes must be in"),
        (("--model", "elastic"), "--model='elastic' must be 'rigid' or 'flexible'"),
        (("--source", "csv"), "--source='csv' must be 'direct' or 'table'"),
    ],
)
def test_bad_options_give_one_line_and_exit_code_2(args, needle, tmp_path):
    r = run("envelope", *args, "--out", str(tmp_path), "--no-plot")
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert r.stderr.count("\n") == 1 and needle in r.stderr and "Traceback" not in r.stderr
    assert not list(tmp_path.iterdir())  # nothing written


def test_parse_grid():
    assert parse_grid("--mach", "5:10:11") == pytest.approx(np.linspace(5, 10, 11).tolist(), abs=0)
    assert parse_grid("--mach", "8") == [8.0]
    assert parse_grid("--mach", "8:8:1") == [8.0]
    with pytest.raises(InputError, match="N = 1 needs LO == HI"):
        parse_grid("--mach", "5:10:1")
    with pytest.raises(InputError, match="LO and HI must be finite"):
        parse_grid("--mach", "5:inf:3")


def test_python_api_rejects_bad_grids():
    with pytest.raises(InputError, match=r"mach=1 is outside the valid range \(1, inf\]"):
        ahv.analysis.envelope([1.0, 2.0], [26_000.0])
    with pytest.raises(InputError, match="altitude_m must be a non-empty"):
        ahv.analysis.envelope([8.0], [])
    with pytest.raises(InputError, match="model='elastic'"):
        ahv.analysis.envelope([8.0], [26_000.0], model="elastic")


def test_envelope_sweep_campaign_loads_and_every_condition_trims():
    from ahv.campaign.config import Levels, load_campaign
    from ahv.campaign.plan import CampaignPlan

    c = load_campaign("envelope-sweep")  # validated and checked against the fig3 scenario
    base = c.base_scenario()
    assert c.scenario == "fig3" and base.force_source == "table" and base.model == "strong"
    levels = {d.param: d.values for d in c.dispersion if isinstance(d, Levels)}
    assert set(levels) == {"flight.mach", "flight.altitude_m"}
    assert c.n_runs == len(levels["flight.mach"]) * len(levels["flight.altitude_m"])
    assert 8.0 in levels["flight.mach"] and 26_000.0 in levels["flight.altitude_m"]  # the paper's point
    assert 6.5 in levels["flight.mach"] and 24_000.0 in levels["flight.altitude_m"]
    plan = CampaignPlan.build(c)
    runs = [plan.scenario(i).flight for i in range(plan.n_runs)]
    assert {(f.mach, f.altitude_m) for f in runs} == {
        (m, h) for m in levels["flight.mach"] for h in levels["flight.altitude_m"]
    }
    # "a grid of trimmable flight conditions": every one trims the flexible model on the direct forces
    ds = ahv.analysis.envelope(
        levels["flight.mach"], levels["flight.altitude_m"], model="flexible", linear=False
    )
    assert bool(ds.trimmed.all()), ds.reason_text.values[~ds.trimmed.values]
