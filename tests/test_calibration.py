"""Calibration factors (ahv.calibration), their physical limits, `ahv calibrate`, the chen2020-matched plant.

Sources of the expected numbers: the default model's results written before the factors existed
(``tests/data/default_baseline.npz``, ``tests/data/make_default_baseline.py``, commit 7e0198e); closed-form
re-computations of the loads each factor changes from the model's own diagnostics; scipy quadrature for the
Cauchy-Schwarz bounds; the paper's Tables 1-2 with the tolerances of ``ahv reproduce``
(``ahv.report.paper``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest
from scipy.integrate import quad

from ahv.analysis.calibrate import (
    TargetSet,
    calibrate,
    evaluate_targets,
    load_targets,
)
from ahv.analysis.linearize import linearize
from ahv.analysis.trim import trim
from ahv.atmosphere import us1976
from ahv.calibration import (
    DEFAULT_CALIBRATION,
    FACTORS,
    Calibration,
    check_table_calibration,
    list_calibrations,
    load_calibration,
)
from ahv.dynamics import DynamicModel
from ahv.dynamics.coupling import PhysicalLimitWarning, coupling_limits
from ahv.dynamics.eom import DP, pack_dynamics
from ahv.errors import ConfigError
from ahv.forces.model import ForceModel, P, design_forces_kernel, forces_rates_kernel
from ahv.forces.structure import beam_modes
from ahv.report.paper import PAPER_TABLE_1, PAPER_TABLE_2, TABLE1_QUANTITIES, TABLE2_TOLERANCE_PERCENT
from ahv.vehicle import Vehicle

BASELINE = Path(__file__).with_name("data") / "default_baseline.npz"
D2R = math.pi / 180.0
V8 = 8.0 * us1976(26_000.0).speed_of_sound
STATE = (26_000.0, V8, 3.0 * D2R, 4.0, 2.5, 11.0 * D2R, 0.3)  # a flexible state near the trims
PAPER_VEHICLE_HASH = "f28598e9fb16b37c69ac7573fa1eb3cc90db4c1e928c810b349d5e04810d5aec"  # at 7e0198e


def run_cli(*args, timeout=600):
    return subprocess.run(
        [sys.executable, "-m", "ahv", *args], capture_output=True, text=True, timeout=timeout
    )


def ulps(a, b):
    """Largest distance in units of the last place between two float64 arrays (NaN == NaN)."""
    a, b = np.asarray(a, dtype=np.float64).ravel(), np.asarray(b, dtype=np.float64).ravel()
    same_nan = np.isnan(a) & np.isnan(b)
    ia, ib = a.view(np.int64), b.view(np.int64)
    ia = np.where(ia < 0, np.int64(-(2**63)) - ia, ia)  # monotone integer order of the floats
    ib = np.where(ib < 0, np.int64(-(2**63)) - ib, ib)
    d = np.abs(ia - ib)
    return int(np.max(np.where(same_nan, 0, d)))


def calibrated(**factors) -> ForceModel:
    return ForceModel(Vehicle().with_calibration(Calibration(**factors)))


# --- the default model is unchanged -------------------------------------------------------------------------
@pytest.fixture(scope="module")
def baseline():
    return np.load(BASELINE)


def test_default_forces_and_design_kernel_equal_the_results_from_before_the_factors(baseline):
    # separately compiled kernels (before / after the change): compared in ulps, measured 0
    fm = ForceModel()
    forces = np.array(
        [forces_rates_kernel(*s, 0.0, 0.0, 0.0, fm.params, np.empty(0)) for s in baseline["states"]]
    )
    assert ulps(forces, baseline["forces"]) <= 2
    design = np.empty((50, 4, 4))
    for i, s in enumerate(baseline["states"][:50]):
        design_forces_kernel(s[0], s[1], s[2], s[5], s[6], 0.0, fm.params, design[i])
    assert ulps(design, baseline["design"]) <= 2
    assert Vehicle().hash() == PAPER_VEHICLE_HASH  # no [calibration] table: the canonical text of before


def test_default_trims_modes_and_fig3_equal_the_results_from_before_the_factors(baseline):
    from ahv.sim.scenario import load_scenario
    from ahv.sim.simulate import simulate

    fm = ForceModel()
    trims = []
    for cond in ((8.0, 26e3), (6.5, 24e3)):
        for kind in ("rigid", "weak"):
            op = trim(DynamicModel(kind, fm), *cond)
            trims.append(np.r_[op.x, op.u])
    np.testing.assert_allclose(np.array(trims), baseline["trims"], rtol=1e-12, atol=0)
    for kind in ("rigid", "weak", "strong"):
        dyn = DynamicModel(kind, fm)
        a = linearize(dyn, trim(dyn, 8.0, 26e3)).A
        np.testing.assert_allclose(a, baseline[f"a_{kind}"], rtol=1e-9, atol=1e-12 * np.abs(a).max())
    s = load_scenario("fig3").model_copy(update={"duration_s": 10.0, "force_source": "direct"})
    r = simulate(s, force_model=fm)
    names = [str(c) for c in baseline["fig3_channels"]]  # the baseline's channels (a subset of today's)
    assert set(names) <= set(r.channels)
    got = np.column_stack([r.t] + [r.channels[c] for c in names])
    np.testing.assert_allclose(got, baseline["fig3"], rtol=1e-9, atol=1e-12)


def test_explicit_default_calibration_is_the_same_model_bit_for_bit():
    # the same compiled kernel on equal parameter vectors: exact
    a, b = ForceModel(), ForceModel(Vehicle().with_calibration(Calibration()))
    assert np.array_equal(a.params, b.params)
    assert a.evaluate(*STATE) == b.evaluate(*STATE)
    assert np.array_equal(pack_dynamics(a.vehicle), pack_dynamics(b.vehicle))
    assert "calibration" not in Vehicle().to_dict() and Vehicle().calibration.is_default


# --- what each factor does ----------------------------------------------------------------------------------
def test_aero_load_scales_all_six_outputs():
    base = ForceModel().evaluate(*STATE)
    cal = calibrated(aero_load=0.7).evaluate(*STATE)
    for name in ("lift", "drag", "moment", "thrust", "N_f", "N_a"):
        assert getattr(cal, name) == 0.7 * getattr(base, name), name  # one rounding of the same product
    out0, out1 = np.empty((4, 4)), np.empty((4, 4))
    h, v, a, _, _, de, phi = STATE
    design_forces_kernel(h, v, a, de, phi, 0.0, ForceModel().params, out0)
    design_forces_kernel(h, v, a, de, phi, 0.0, calibrated(aero_load=0.7).params, out1)
    assert np.array_equal(out1, 0.7 * out0)


def test_forebody_centre_moves_only_the_ramp_resultant_in_the_moment():
    fm0, fm1 = ForceModel(), calibrated(forebody_centre=2.0 / 3.0)
    d = fm0.evaluate(*STATE, diagnostics=True)
    c = fm1.evaluate(*STATE)
    p = fm0.params
    # the ramp's gauge force, independently: F = -(p1 - p_inf) l n, outward normal (sin phi, -cos phi)
    phi = -p[P.TAU1L] - d.diagnostics["DELTA_TAU_F"]
    pg = d.diagnostics["P_1"] - d.diagnostics["P_INF"]
    length = p[P.L_F] / math.cos(p[P.TAU1L])
    gx, gz = -pg * length * math.sin(phi), pg * length * math.cos(phi)
    shift = 2.0 / 3.0 - 0.5  # of L_f along the ramp, from the nose
    dm = shift * (p[P.Z_RAMP] * gx - p[P.L_F] * gz)  # (z - z_cg) F_x - (x - x_cg) F_z, moved point
    assert c.moment - d.moment == pytest.approx(dm, rel=1e-9)
    assert dm < 0.0  # aft: less nose-up moment
    for name in ("lift", "drag", "thrust", "N_f", "N_a"):
        assert getattr(c, name) == getattr(d, name), name


def test_elevator_effectiveness_scales_the_elevator_pressure_force():
    k = 0.8
    d = ForceModel().evaluate(*STATE, diagnostics=True).diagnostics
    f0, f1 = ForceModel().evaluate(*STATE), calibrated(elevator_effectiveness=k).evaluate(*STATE)
    p = ForceModel().params
    de_eff = STATE[5] - p[P.SLOPE_A_ELEV] * STATE[4]
    f_el = d["ELEVATOR_FORCE"]
    gx, gz = f_el * math.sin(de_eff), f_el * math.cos(de_eff)
    arm = (p[P.Z_ELEV] - p[P.Z_CG]) * gx - (p[P.X_ELEV] - p[P.X_CG]) * gz
    assert f1.moment - f0.moment == pytest.approx((k - 1.0) * arm, rel=1e-9)
    assert f1.N_a - f0.N_a == pytest.approx((k - 1.0) * gz * p[P.PHI_A_ELEV], rel=1e-9)
    assert f1.N_f == f0.N_f and f1.thrust == f0.thrust


def test_inertial_coupling_and_rigid_mass_scale_the_eom_parameters():
    v0, v1 = Vehicle(), Vehicle().with_calibration(Calibration(inertial_coupling=1.16, rigid_mass=1.2))
    d0, d1 = pack_dynamics(v0), pack_dynamics(v1)
    for i in (DP.LAMBDA_F, DP.LAMBDA_A, DP.PSI_F, DP.PSI_A):
        assert d1[i] == pytest.approx(1.16 * d0[i], rel=1e-15)
    assert d1[DP.M] == pytest.approx(1.2 * d0[DP.M], rel=1e-15) and d1[DP.IY] == d0[DP.IY]
    assert d1[DP.OMEGA_F] == d0[DP.OMEGA_F]  # beams unchanged


def test_upper_surface_as_one_panel_follows_the_forebody():
    split = ForceModel().evaluate(*STATE, diagnostics=True).diagnostics
    one = calibrated(upper_surface="forebody").evaluate(*STATE, diagnostics=True).diagnostics
    assert one["P_UPPER_A"] == one["P_UPPER_F"] == split["P_UPPER_F"]
    assert split["P_UPPER_A"] != split["P_UPPER_F"]  # split: the aft half turns with the aft beam
    rigid = (26_000.0, V8, 3.0 * D2R, 0.0, 0.0, 11.0 * D2R, 0.3)
    assert calibrated(upper_surface="forebody").evaluate(*rigid) == ForceModel().evaluate(*rigid)


# --- physical limits ----------------------------------------------------------------------------------------
def test_cauchy_schwarz_bounds_and_definiteness_against_quadrature():
    v = Vehicle()
    fore, aft = beam_modes(v)
    lim = coupling_limits(v)
    for i, b in enumerate((fore, aft)):
        psi = quad(lambda x, b=b: b.mhat * x * b.shape(x), 0.0, b.length, epsabs=0, epsrel=1e-13)[0]
        inertia = quad(lambda x, b=b: b.mhat * x * x, 0.0, b.length, epsabs=0, epsrel=1e-13)[0]
        lam = quad(lambda x, b=b: b.mhat * b.shape(x), 0.0, b.length, epsabs=0, epsrel=1e-13)[0]
        assert lim.psi_ratio[i] == pytest.approx(psi**2 / inertia, rel=1e-10)
        assert lim.lambda_ratio[i] == pytest.approx(lam**2 / (b.mhat * b.length), rel=1e-10)
    assert lim.violations == [] and 0.97 < lim.psi_ratio[0] < 0.971  # 97 % of the bound already used

    def min_eig(k):
        m, iy = v.mass.m, v.mass.Iy
        lf, la, pf, pa = k * fore.lam, k * aft.lam, k * fore.psi, -k * aft.psi
        mm = np.array([[m, 0, lf, la], [0, iy, -pf, -pa], [lf, -pf, 1, 0], [la, -pa, 0, 1]])
        d = 1.0 / np.sqrt(np.diag(mm))
        return np.linalg.eigvalsh(mm * np.outer(d, d)).min()

    assert min_eig(lim.definite_limit) == pytest.approx(0.0, abs=1e-12)
    assert min_eig(1.0) == pytest.approx(lim.min_eigenvalue, rel=1e-12)
    k = 1.16
    over = coupling_limits(v.with_calibration(Calibration(inertial_coupling=k)))
    assert over.psi_ratio[0] == pytest.approx(k**2 * lim.psi_ratio[0], rel=1e-12)
    assert over.psi_ratio[0] > 1.0
    assert len(over.violations) == 2 and "Cauchy-Schwarz" in over.violations[0]
    indefinite = coupling_limits(v.with_calibration(Calibration(inertial_coupling=1.3)))
    assert indefinite.min_eigenvalue < 0 and any("indefinite" in t for t in indefinite.violations)


def test_a_calibrated_strong_model_breaking_a_limit_warns():
    v = Vehicle().with_calibration(Calibration(inertial_coupling=1.16))
    with pytest.warns(PhysicalLimitWarning, match="Cauchy-Schwarz"):
        DynamicModel("strong", ForceModel(v))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        DynamicModel("weak", ForceModel(v))  # the weak model has no inertial coupling
        DynamicModel("strong", ForceModel())


def test_factor_outside_its_valid_range_is_a_named_error():
    for name, meta in FACTORS.items():
        with pytest.raises(ConfigError, match=rf"calibration\.{name} = .* outside its valid range"):
            Calibration(**{name: meta["hi"] + 0.1})
    with pytest.raises(ConfigError, match="not finite|outside"):
        Calibration(aero_load=math.nan)
    with pytest.raises(ConfigError, match="upper_surface"):
        Calibration(upper_surface="whole")
    assert Calibration(aero_load=0.7).implausible()["aero_load"].startswith("0.7 outside the plausible")


# --- files, hash, force-table key ---------------------------------------------------------------------------
def test_vehicle_toml_round_trip_and_hash_with_a_calibration(tmp_path):
    cal = Calibration(aero_load=0.8, forebody_centre=0.6, upper_surface="forebody")
    v = Vehicle().with_calibration(cal)
    path = tmp_path / "v.toml"
    v.to_toml(path)
    assert "[calibration]" in path.read_text()
    assert Vehicle.from_toml(path) == v and v.hash() != PAPER_VEHICLE_HASH
    assert load_calibration(path) == cal  # a vehicle file is also a calibration file
    with pytest.raises(ConfigError, match="unknown key calibration.'aero_loads_ratio'"):
        Vehicle.from_dict({"calibration": {"aero_loads_ratio": 1.0}})


def test_the_force_table_is_keyed_by_the_calibration(tmp_path):
    from ahv.table import cached_table, table_cache_key
    from ahv.table.grid import TableGrid

    grid = TableGrid.from_axes(
        altitude_m=(25e3, 27e3, 2), mach=(7.5, 8.5, 2), alpha_deg=(2, 4, 2), eta_f=(0, 2, 2),
        eta_a=(0, 2, 2), delta_e_deg=(10, 12, 2), phi=(0.2, 0.3, 2),
    )  # fmt: skip
    fm0, fm1 = ForceModel(), calibrated(aero_load=0.75)
    assert table_cache_key(fm0, grid) == table_cache_key(
        ForceModel(Vehicle().with_calibration(Calibration())), grid
    )
    assert table_cache_key(fm0, grid) != table_cache_key(fm1, grid)
    t0 = cached_table(fm0, grid, progress=False, cache_dir=tmp_path)
    t1 = cached_table(fm1, grid, progress=False, cache_dir=tmp_path)
    assert len(list(tmp_path.glob("force_table_*.nc"))) == 2  # the calibrated plant did not reuse the first
    # node values are stored rounded to float32 (ForceTable): each side within half a float32 ulp
    np.testing.assert_allclose(np.asarray(t1.data), 0.75 * np.asarray(t0.data), rtol=2.0**-23, atol=0.0)
    check_table_calibration(t1, fm1.vehicle)
    with pytest.raises(ConfigError, match="built with calibration none"):
        check_table_calibration(t0, fm1.vehicle)
    with pytest.raises(ConfigError, match="aero_load"):
        check_table_calibration(t1, fm0.vehicle)


def test_simulate_refuses_a_table_of_another_calibration(tmp_path):
    from ahv.sim.scenario import load_scenario
    from ahv.sim.simulate import simulate
    from ahv.table import cached_table
    from ahv.table.grid import TableGrid

    grid = TableGrid.from_axes(
        altitude_m=(25e3, 27e3, 2), mach=(7.5, 8.5, 2), alpha_deg=(2, 4, 2), eta_f=(0, 2, 2),
        eta_a=(0, 2, 2), delta_e_deg=(10, 12, 2), phi=(0.2, 0.3, 2),
    )  # fmt: skip
    table = cached_table(ForceModel(), grid, progress=False, cache_dir=tmp_path)
    s = load_scenario("fig3").model_copy(update={"calibration": "chen2020-matched", "duration_s": 0.01})
    with pytest.raises(ConfigError, match="force table was built with calibration none"):
        simulate(s, force_model=ForceModel(), table=table)


def test_scenario_calibration_field():
    from ahv.sim.scenario import Scenario, load_scenario

    s = load_scenario("fig3")
    assert s.calibration is None and "calibration" not in s.to_dict()
    m = Scenario.model_validate(s.model_dump() | {"calibration": "chen2020-matched"})
    assert Scenario.from_toml_string(m.to_toml()) == m and m.to_dict()["calibration"] == "chen2020-matched"
    with pytest.raises(Exception, match="no-such-calibration"):
        Scenario.model_validate(s.model_dump() | {"calibration": "no-such-calibration"})


# --- ahv calibrate ------------------------------------------------------------------------------------------
TRUE = {
    "inertial_coupling": 1.08,
    "aero_load": 0.9,
    "forebody_centre": 0.57,
    "elevator_effectiveness": 0.92,
    "rigid_mass": 1.06,
}


def test_calibrate_recovers_known_factors():
    spec = load_targets("chen2020")
    truth = Calibration(**TRUE)
    values = evaluate_targets(spec, truth)
    assert all(math.isfinite(v.value) for v in values)
    synthetic = dataclasses.replace(
        spec, targets=tuple(dataclasses.replace(v.target, value=v.value, note="") for v in values), starts=1
    )
    r = calibrate(synthetic)  # from the defaults
    for name, value in TRUE.items():
        assert getattr(r.calibration, name) == pytest.approx(value, rel=1e-4), name
    for v, ref in zip(r.after, values, strict=True):
        assert v.value == pytest.approx(ref.value, rel=1e-5, abs=1e-9 + 1e-4 * v.target.tolerance), (
            v.target.name
        )
    assert r.cost_after < 1e-8 < r.cost_before
    assert len(r.singular_values) == 5 and np.all(r.singular_values > 0)
    assert np.allclose(np.diag(r.correlation), 1.0) and np.all(np.abs(r.correlation) <= 1.0 + 1e-12)


def _targets_file(tmp_path, body: str, header: str = 'parameters = ["aero_load"]\nstarts = 1\n') -> Path:
    path = tmp_path / "t.toml"
    path.write_text(header + body, encoding="utf-8")
    return path


GOOD = """
[[target]]
quantity = "trim.alpha_deg"
model = "rigid"
mach = 8.0
altitude_m = 26000.0
value = 3.0
tolerance = 0.2
"""


@pytest.mark.parametrize(
    ("body", "header", "message"),
    [
        (GOOD.replace("trim.alpha_deg", "trim.alfa_deg"), None, "unknown quantity 'trim.alfa_deg'"),
        (
            GOOD.replace('quantity = "trim.alpha_deg"', 'quantity = "eigenvalue"\nlabel = "flex"'),
            None,
            "mode label 'flex' does not exist in the rigid model",
        ),
        (GOOD, "[fixed]\naero_load = 3.0\n", "fixed.aero_load = 3 is outside the factor's valid range"),
        (GOOD, 'parameters = ["aero_load"]\n[start]\naero_load = 0.1\n', "start.aero_load = 0.1 is outside"),
        (
            GOOD.replace("value = 3.0", "value = nan"),
            None,
            r"target\[0\] \(trim.alpha_deg\).value = nan is not finite",
        ),
        (GOOD.replace("tolerance = 0.2", "tolerance = inf"), None, "tolerance = inf is not finite"),
        (GOOD, 'parameters = ["aero_loads"]\n', "unknown calibration factor 'aero_loads'"),
    ],
)
def test_bad_targets_file_is_a_one_line_error_naming_it(tmp_path, body, header, message):
    path = _targets_file(tmp_path, body, header) if header is not None else _targets_file(tmp_path, body)
    with pytest.raises(ConfigError, match=message):
        load_targets(path)
    r = run_cli("calibrate", str(path))
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert (
        len(lines) == 1 and lines[0].startswith("ahv: error: targets t.toml:") and "Traceback" not in r.stderr
    )


def test_calibrate_cli_fits_one_factor_and_writes_a_calibration(tmp_path):
    # one target, one factor: the aerodynamic load factor that trims the rigid model at alpha = 3 deg
    path = _targets_file(tmp_path, GOOD)
    out = tmp_path / "cal.toml"
    r = run_cli("calibrate", str(path), "--out", str(out), "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["targets"][0]["after"] == pytest.approx(3.0, abs=1e-6)
    assert data["parameters"]["aero_load"]["plausible"] is False  # about 0.8: outside [0.9, 1.1]
    cal = load_calibration(out)
    assert cal.aero_load == pytest.approx(data["parameters"]["aero_load"]["value"], rel=1e-15)
    op = trim(DynamicModel("rigid", ForceModel(Vehicle().with_calibration(cal))), 8.0, 26e3)
    assert op.alpha_deg == pytest.approx(3.0, abs=1e-6)
    r = run_cli("calibrate", str(path), "--parameters", "forebody_centre,rigid_mass", "--starts", "1")
    assert r.returncode == 0 and "forebody_centre" in r.stdout and "aero_load |" not in r.stdout


# --- chen2020-matched ---------------------------------------------------------------------------------------
def test_chen2020_targets_are_the_papers_numbers_with_the_reports_tolerances():
    spec = load_targets("chen2020")
    row = next(r for r in PAPER_TABLE_1 if r["judged"])
    for t in spec.targets:
        if t.quantity.startswith("trim."):
            key = t.quantity.split(".")[1]
            assert t.value == row[t.model][key] and (t.mach, t.altitude_m) == (row["mach"], row["altitude_m"])
            q = TABLE1_QUANTITIES[key]
            tol = q["tolerance"] / 100.0 * abs(t.value) if q["relative"] else q["tolerance"]
            assert t.tolerance == pytest.approx(tol, rel=1e-15)
        else:
            assert t.reference in PAPER_TABLE_2[t.model][t.label]
            pct = TABLE2_TOLERANCE_PERCENT[t.model]
            assert t.tolerance == pytest.approx(pct / 100.0 * abs(t.value), rel=1e-15)
    assert len(spec.targets) == 20


@pytest.fixture(scope="module")
def matched_values():
    return evaluate_targets(load_targets("chen2020"), load_calibration("chen2020-matched"))


def test_chen2020_matched_meets_the_targets_or_reports_why_not(matched_values):
    missed = [v for v in matched_values if not v.within]
    for v in missed:
        assert v.target.note.startswith("not reached"), f"{v.target.name}: missed without a reason"
    # the shipped file's record of its fit is the truth
    import tomllib

    from ahv.calibration import calibration_path

    fit = tomllib.loads(calibration_path("chen2020-matched").read_text())["fit"]
    assert sorted(v.target.name for v in missed) == fit["missed"]
    assert len(missed) <= 3 and fit["targets_within_after"] == 17
    by_name = {v.target.name: v for v in matched_values}
    for name in (  # the rows the issue names, within the report's tolerances
        "table1.rigid.delta_e_deg", "table1.rigid.phi", "table1.flexible.alpha_deg",
        "table1.flexible.delta_e_deg", "table1.flexible.eta_a", "table2.rigid.short_period.0",
        "table2.rigid.short_period.1", "table2.weak.flex.0.im", "table2.weak.flex.1.im",
        "table2.strong.aeroelastic.0.re", "table2.strong.aeroelastic.0.im", "table2.strong.aeroelastic.1.re",
        "table2.strong.aeroelastic.1.im", "table2.strong.short_period.0", "table2.strong.short_period.1",
    ):  # fmt: skip
        assert by_name[name].within, name


def test_chen2020_matched_is_flagged_where_it_breaks_physics():
    cal = load_calibration("chen2020-matched")
    assert "chen2020-matched" in list_calibrations() and cal != DEFAULT_CALIBRATION
    lim = coupling_limits(Vehicle().with_calibration(cal))
    assert lim.psi_ratio[0] > 1.0 and lim.violations  # the SCFDM pairs need psi above Cauchy-Schwarz
    assert lim.min_eigenvalue > 0.0  # but the mass matrix stays definite
    assert {"aero_load", "forebody_centre"} <= set(cal.implausible())


@pytest.mark.parametrize("name", ["fig3", "fig4"])
def test_fig3_and_fig4_run_on_the_matched_plant(name):
    from ahv.sim.scenario import Scenario, load_scenario
    from ahv.sim.simulate import simulate

    base = load_scenario(name)
    s = Scenario.model_validate(
        base.model_dump() | {"calibration": "chen2020-matched", "force_source": "direct"}
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", PhysicalLimitWarning)
        r = simulate(s)
    assert r.status == "ok", r.message
    assert r.info["trim"]["alpha_deg"] == pytest.approx(3.1155, abs=1e-3)  # the matched flexible trim


def test_trim_and_modes_cli_with_the_matched_calibration():
    r = run_cli("trim", "--mach", "8", "--altitude-m", "26000", "--calibration", "chen2020-matched", "--json")
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["alpha_deg"] == pytest.approx(3.452, abs=1e-3)
    assert "ahv: warning: calibration:" in r.stderr and "Cauchy-Schwarz" in r.stderr
    r = run_cli("modes", "--mach", "8", "--altitude-m", "26000", "--model", "strong", "--calibration",
                "chen2020-matched", "--json")  # fmt: skip
    assert r.returncode == 0, r.stderr
    aero = sorted(m["imag"] for m in json.loads(r.stdout)["modes"] if m["label"] == "aeroelastic")
    assert aero == pytest.approx([27.90, 44.75], abs=0.01)  # paper Table 2: 26.045, 44.9
    r = run_cli("trim", "--mach", "8", "--altitude-m", "26000", "--calibration", "no-such")
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "no-such" in r.stderr


FORCES = ("forces", "--mach", "8", "--altitude-m", "26000", "--alpha-deg", "3", "--delta-e-deg", "10",
          "--phi", "0.3")  # fmt: skip


def test_forces_cli_labels_a_calibrated_plant(tmp_path):
    plain = run_cli(*FORCES, "--json")
    assert plain.returncode == 0 and plain.stderr == "", plain.stderr
    assert "calibration" not in json.loads(plain.stdout)  # absent without one, as ahv trim
    r = run_cli(*FORCES, "--calibration", "chen2020-matched", "--json")
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["calibration"] == "chen2020-matched"
    assert data["lift_N_per_m"] != json.loads(plain.stdout)["lift_N_per_m"]
    assert "ahv: warning: calibration: aero_load" in r.stderr and "Cauchy-Schwarz" in r.stderr
    human = run_cli(*FORCES, "--calibration", "chen2020-matched")
    title = human.stdout.splitlines()[0]
    assert "calibration chen2020-matched" in title and "not the first-principles model" in title
    assert "calibration" not in run_cli(*FORCES).stdout
    vehicle = tmp_path / "v.toml"
    Vehicle().with_calibration(Calibration(aero_load=0.95)).to_toml(vehicle)  # plausible: no warning
    r = run_cli(*FORCES, "--vehicle", str(vehicle), "--json")
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert json.loads(r.stdout)["calibration"] == "of the vehicle file"
    r = run_cli(*FORCES, "--vehicle", str(vehicle), "--calibration", "none", "--json")
    assert "calibration" not in json.loads(r.stdout)  # --calibration none replaces the file's


def test_simulate_exports_record_the_calibration(tmp_path):
    import scipy.io
    import xarray as xr

    from ahv.sim.scenario import Scenario, load_scenario
    from ahv.sim.simulate import simulate

    short = load_scenario("fig3").model_copy(update={"duration_s": 0.2, "force_source": "direct"})
    scenario = tmp_path / "short.toml"
    scenario.write_text(short.to_toml())
    factors = load_calibration("chen2020-matched").changed()
    for extra, name, want in ((("--calibration", "chen2020-matched"), "chen2020-matched", factors),
                              ((), "none", {})):  # fmt: skip
        out = tmp_path / name
        r = run_cli("simulate", str(scenario), "--out", str(out), "--format", "csv", "--format", "netcdf",
                    "--format", "mat", "--no-plot", "--json", *extra)  # fmt: skip
        assert r.returncode == 0, r.stderr
        with xr.open_dataset(out / "fig3.nc", engine="h5netcdf") as ds:
            assert ds.attrs["calibration"] == name
            assert json.loads(ds.attrs["calibration_factors_json"]) == want
            assert json.loads(ds.attrs["info_json"])["calibration"] == name
        lines = (out / "fig3.csv").read_text().splitlines()
        assert f"# calibration: {name}" in lines
        assert f"# calibration_factors: {json.dumps(want, sort_keys=True)}" in lines
        m = scipy.io.loadmat(out / "fig3.mat")
        assert str(m["calibration"][0]) == name
        assert json.loads(str(m["calibration_factors_json"][0])) == want
    # a calibrated force model passed to simulate, the scenario naming none: still recorded
    result = simulate(Scenario.model_validate(short.model_dump()), force_model=calibrated(aero_load=0.95))
    assert result.calibration() == ("of the force model", {"aero_load": 0.95})


def test_targetset_defaults():
    spec = load_targets("chen2020")
    assert (
        isinstance(spec, TargetSet)
        and spec.parameters == tuple(FACTORS)
        and spec.fixed == {"upper_surface": "split"}
    )


CAMPAIGN = """
name = "cal"
scenario = "fig3"
runs = 2
seed = 3
[overrides]
duration_s = 2.0
force_source = "direct"
[[dispersion]]
param = "perturbation.thrust"
type = "uniform"
low = 0.9
high = 1.1
"""


def test_campaign_with_a_calibration_runs_the_matched_plant(tmp_path):
    import csv

    spec = tmp_path / "c.toml"
    spec.write_text(CAMPAIGN)
    rows = {}
    for label, extra in (("fp", ()), ("matched", ("--calibration", "chen2020-matched"))):
        out = tmp_path / label
        r = subprocess.run(
            [sys.executable, "-m", "ahv", "campaign", str(spec), "--out", str(out), "--serial", "--no-plots",
             "--json", *extra], capture_output=True, text=True, timeout=600,
        )  # fmt: skip
        assert r.returncode in (0, 3), r.stderr
        with open(out / "metrics.csv", newline="") as fh:
            rows[label] = list(csv.DictReader(fh))
        assert all(row["status"] == "ok" for row in rows[label])
    key = "final_alpha_error_deg"
    assert [r[key] for r in rows["fp"]] != [r[key] for r in rows["matched"]]
    r = subprocess.run(
        [sys.executable, "-m", "ahv", "campaign", str(spec), "--out", str(tmp_path / "bad"), "--serial",
         "--calibration", "no-such"], capture_output=True, text=True, timeout=300,
    )  # fmt: skip
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "no-such" in r.stderr
