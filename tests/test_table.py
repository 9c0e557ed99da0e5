"""7-D force table (ahv.table): accuracy against the direct model, scipy's RegularGridInterpolator as an
independent oracle, the file schema, the cache and the out-of-range / choking errors.

Accuracy (test_accuracy_near_trim): a table with the *default grid's* nodes around the M8 / 26 km trim
is compared with direct evaluation at 2000 seeded random points; each output's error is relative to its
scale near trim: max |direct| over the sample for lift, drag, thrust, N_f, N_a (one-signed there), and the
sample's peak-to-peak range for the moment (the output trimmed to zero). ``pytest -s`` prints the table.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest
import xarray as xr
from scipy.interpolate import RegularGridInterpolator

import ahv.table.build as table_build
import ahv.table.cache as table_cache
from ahv.atmosphere import us1976_kernel
from ahv.errors import (
    CHOKED,
    OK,
    ConfigError,
    EnvelopeError,
    NonFiniteInputError,
    ThermalChokingError,
)
from ahv.forces.model import ForceModel, ForceOptions, Forces
from ahv.table import (
    AXIS_NAMES,
    AXIS_UNITS,
    GRIDS,
    OUTPUT_UNITS,
    OUTPUT_VARIABLES,
    POLICY_ERROR,
    ForceTable,
    TableCacheWarning,
    TableGrid,
    build_table,
    cached_table,
    load_table,
    table_cache_key,
    table_lookup_kernel,
)
from ahv.units import DEG
from ahv.vehicle import Vehicle
from compare import assert_ulp

MODEL = ForceModel()
# near-trim box (paper Table 1, M8 / 26 km flexible trim: alpha 2.967 deg, delta_e 10.946 deg, phi 0.2935,
# eta_f 6.3035, eta_a 2.290)
TRIM_BOX = {
    "altitude_m": (25_000.0, 27_000.0),
    "mach": (7.5, 8.5),
    "alpha_deg": (1.0, 5.0),
    "eta_f": (0.0, 8.0),
    "eta_a": (0.0, 4.0),
    "delta_e_deg": (6.0, 14.0),
    "phi": (0.2, 0.35),
}


@pytest.fixture(scope="module")
def coarse() -> ForceTable:
    return build_table(MODEL, "coarse", progress=False)


@pytest.fixture(scope="module")
def near_trim() -> ForceTable:
    return build_table(MODEL, GRIDS["default"].subgrid(**TRIM_BOX), progress=False)


def _state(coords: np.ndarray) -> tuple[float, ...]:
    """Axis coordinates (h, M, alpha_deg, eta_f, eta_a, delta_e_deg, phi) -> lookup arguments (SI, rad)."""
    h, mach, alpha_deg, eta_f, eta_a, de_deg, phi = (float(c) for c in coords)
    return h, mach * us1976_kernel(h)[3], alpha_deg * DEG, eta_f, eta_a, de_deg * DEG, phi


def _kernel(table: ForceTable, coords: np.ndarray, policy: int = POLICY_ERROR) -> tuple:
    return table_lookup_kernel(*_state(coords), *table.kernel_arrays, policy)


def _random_coords(rng: np.random.Generator, box: dict, n: int) -> np.ndarray:
    return np.column_stack([rng.uniform(*box[a], n) for a in AXIS_NAMES])


# --- accuracy -----------------------------------------------------------------------------------------
def test_accuracy_near_trim(near_trim):
    assert near_trim.grid.step == pytest.approx(GRIDS["default"].step, rel=1e-12)
    rng = np.random.default_rng(20200101)
    pts = _random_coords(rng, TRIM_BOX, 2000)
    direct = np.array([dataclasses.astuple(MODEL.evaluate(*_state(p)))[:6] for p in pts])
    table = np.array([dataclasses.astuple(near_trim.lookup(*_state(p)))[:6] for p in pts])
    err = table - direct
    lines = [f"\ntable vs direct, {len(pts)} points near trim, default-grid steps {near_trim.grid.step}"]
    lines.append(f"{'output':18s} {'scale':>12s} {'kind':>6s} {'RMS %':>8s} {'max %':>8s}")
    rms = {}
    for j, name in enumerate(OUTPUT_VARIABLES):
        f = direct[:, j]
        if name == "moment_Nm_per_m":
            scale, kind = float(np.ptp(f)), "ptp"
        else:
            assert f.min() > 0.0 or f.max() < 0.0, f"{name} changes sign near trim; use ptp"
            scale, kind = float(np.abs(f).max()), "max|f|"
        rms[name] = 100.0 * math.sqrt(float(np.mean(err[:, j] ** 2))) / scale
        worst = 100.0 * float(np.abs(err[:, j]).max()) / scale
        lines.append(f"{name:18s} {scale:12.5g} {kind:>6s} {rms[name]:8.3f} {worst:8.3f}")
    print("\n".join(lines))
    for name, value in rms.items():
        assert value <= 1.0, f"{name}: RMS error {value:.3f} % > 1 %"


def test_nodes_equal_direct_model(coarse):
    rng = np.random.default_rng(3)
    ok = np.flatnonzero(coarse.status == OK)
    for flat in rng.choice(ok, 20, replace=False):
        idx = np.unravel_index(flat, coarse.grid.shape)
        coords = np.array([coarse.grid.nodes(a)[i] for a, i in zip(AXIS_NAMES, idx, strict=True)])
        direct = dataclasses.astuple(MODEL.evaluate(*_state(coords)))[:6]
        assert_ulp(coarse.data[flat], direct)  # the same operations, compiled inside the parallel build loop
        assert_ulp(dataclasses.astuple(coarse.lookup(*_state(coords)))[:6], direct)


# --- RegularGridInterpolator oracle ------------------------------------------------------------------
def test_lookup_matches_regular_grid_interpolator(coarse):
    axes = [coarse.grid.nodes(a) for a in AXIS_NAMES]
    box = {a: (coarse.grid.start[k], coarse.grid.stop[k]) for k, a in enumerate(AXIS_NAMES)}
    pts = _random_coords(np.random.default_rng(11), box, 3000)
    n_checked = 0
    for j in range(6):
        values = coarse.data[:, j].reshape(coarse.grid.shape)
        rgi = RegularGridInterpolator(axes, values, method="linear", bounds_error=True)
        expect = rgi(pts)
        scale = np.nanmax(np.abs(values))
        for p, e in zip(pts, expect, strict=True):
            *out, status = _kernel(coarse, p)
            if np.isnan(e):  # a NaN corner of non-zero weight: the kernel reports choking
                assert status == CHOKED
            else:
                assert status == OK
                assert abs(out[j] - e) <= 1e-12 * max(abs(e), scale)
                n_checked += 1
    assert n_checked > 6 * 1000  # most of the coarse box is below the choking limit


def test_lookup_reproduces_nodes_exactly(coarse):
    ok = np.flatnonzero(coarse.status == OK)
    for flat in np.random.default_rng(5).choice(ok, 200, replace=False):
        idx = np.unravel_index(flat, coarse.grid.shape)
        coords = np.array([coarse.grid.nodes(a)[i] for a, i in zip(AXIS_NAMES, idx, strict=True)])
        *out, status = _kernel(coarse, coords)
        assert status == OK  # also next to choked nodes: the neighbours have zero weight
        np.testing.assert_array_equal(out, coarse.data[flat])


def test_lookup_returns_forces(coarse):
    f = coarse.lookup(26_000.0, 8.0 * us1976_kernel(26_000.0)[3], 3.0 * DEG, 6.3, 2.29, 11.0 * DEG, 0.29)
    assert isinstance(f, Forces)
    assert f.lift > 0.0 and f.drag > 0.0 and f.thrust > 0.0


# --- out of range, choking, non-finite ------------------------------------------------------------------
def test_out_of_range_names_axis_and_range(coarse):
    a = us1976_kernel(26_000.0)[3]
    base = (26_000.0, 8.0 * a, 3.0 * DEG, 6.0, 2.0, 10.0 * DEG, 0.2)
    cases = {
        0: (40_000.0, "altitude_m", "[20000, 35000]"),
        1: (12.0 * a, "mach", "[5, 10]"),
        2: (12.0 * DEG, "alpha_deg", "[-5, 10]"),
        3: (-11.0, "eta_f", "[-10, 20]"),
        4: (9.0, "eta_a", "[-4, 8]"),
        5: (-31.0 * DEG, "delta_e_deg", "[-30, 30]"),
        6: (0.7, "phi", "[0, 0.6]"),
    }
    for k, (value, axis, rng) in cases.items():
        state = list(base)
        state[k] = value
        with pytest.raises(EnvelopeError, match=axis) as info:
            coarse.lookup(*state)
        assert rng in str(info.value)
    # at the edge (within 1e-9 of a step) is in range
    coarse.lookup(35_000.0 * (1 + 1e-15), *base[1:])


def test_clip_policy_returns_edge_value(coarse):
    a = us1976_kernel(35_000.0)[3]
    edge = coarse.lookup(35_000.0, 8.0 * a, 3.0 * DEG, 6.0, 2.0, 10.0 * DEG, 0.2)
    clipped = coarse.lookup(40_000.0, 8.0 * us1976_kernel(40_000.0)[3], 3.0 * DEG, 6.0, 2.0, 10.0 * DEG, 0.2,
                            policy="clip")  # fmt: skip
    assert clipped == edge
    hi_alpha = coarse.lookup(35_000.0, 8.0 * a, 10.0 * DEG, 6.0, 2.0, 10.0 * DEG, 0.2)
    assert coarse.lookup(35_000.0, 8.0 * a, 25.0 * DEG, 6.0, 2.0, 10.0 * DEG, 0.2, policy="clip") == hi_alpha
    with pytest.raises(ConfigError, match="policy"):
        coarse.lookup(35_000.0, 8.0 * a, 3.0 * DEG, policy="extrapolate")


def test_nan_corner_raises_thermal_choking(coarse):
    choked = np.flatnonzero(coarse.status == CHOKED)
    assert choked.size > 0  # low Mach, high phi
    idx = np.unravel_index(choked[0], coarse.grid.shape)
    coords = np.array([coarse.grid.nodes(a)[i] for a, i in zip(AXIS_NAMES, idx, strict=True)])
    with pytest.raises(ThermalChokingError, match="thermal choking"):
        coarse.lookup(*_state(coords))
    coords[6] -= 0.5 * coarse.grid.step[6]  # inside a cell with the choked node as a corner
    assert _kernel(coarse, coords)[6] == CHOKED
    with pytest.raises(ThermalChokingError):
        coarse.lookup(*_state(coords))


def test_non_finite_input(coarse):
    for k in range(7):
        state = [26_000.0, 2400.0, 0.05, 6.0, 2.0, 0.2, 0.2]
        state[k] = math.nan if k % 2 else math.inf
        with pytest.raises(NonFiniteInputError):
            coarse.lookup(*state)


# --- grid ---------------------------------------------------------------------------------------------
def test_builtin_grids_cover_envelope():
    for name in ("default", "coarse"):
        g = TableGrid.builtin(name)
        lo, hi = dict(zip(AXIS_NAMES, g.start, strict=True)), dict(zip(AXIS_NAMES, g.stop, strict=True))
        assert lo["mach"] <= 5 and hi["mach"] >= 10
        assert lo["altitude_m"] <= 20e3 and hi["altitude_m"] >= 35e3
        assert lo["alpha_deg"] <= -5 and hi["alpha_deg"] >= 10
        assert lo["delta_e_deg"] <= -30 and hi["delta_e_deg"] >= 30
        assert lo["phi"] <= 0 and hi["phi"] >= 0.6
        assert lo["eta_f"] <= -10 and hi["eta_f"] >= 3 * 6.3035
        assert lo["eta_a"] <= -4 and hi["eta_a"] >= 3 * 2.290
    assert 1e6 <= GRIDS["default"].n_nodes <= 5e6
    assert GRIDS["coarse"].n_nodes < 10_000


@pytest.mark.parametrize(
    "change, word",
    [
        ({"n": (3, 3, 4, 3, 3, 4, 1)}, "n=1"),
        ({"n": (3, 3, 4, 3, 3, 4, 2.5)}, "integer"),
        ({"n": (3, 3, 4)}, "one value per axis"),
        ({"stop": (35e3, 10, 10, 20, 8, 30, -1.0)}, "start < stop"),
        ({"start": (20e3, 5, -5, -10, -4, -30, math.nan)}, "finite"),
        ({"start": (-6e3, 5, -5, -10, -4, -30, 0)}, "US-1976"),
        ({"start": (20e3, 0, -5, -10, -4, -30, 0)}, "mach"),
        ({"start": (20e3, 5, -5, -10, -4, -30, -0.1)}, "phi"),
    ],
)
def test_grid_validation(change, word):
    g = GRIDS["coarse"]
    kwargs = {"start": g.start, "stop": g.stop, "n": g.n} | change
    with pytest.raises(ConfigError, match=word):
        TableGrid(**kwargs)


def test_grid_helpers():
    g = GRIDS["default"]
    assert TableGrid.from_dict(g.to_dict()) == g
    with pytest.raises(ConfigError, match="unknown table grid"):
        TableGrid.builtin("fine")
    with pytest.raises(ConfigError, match="unknown table axis"):
        g.subgrid(velocity=(1, 2))
    sub = g.subgrid(**TRIM_BOX)
    for k, a in enumerate(AXIS_NAMES):
        lo, hi = TRIM_BOX[a]
        assert sub.start[k] <= lo and sub.stop[k] >= hi
        assert sub.step[k] == pytest.approx(g.step[k], rel=1e-12)
        nodes = g.nodes(a)
        assert np.min(np.abs(nodes - sub.start[k])) <= 1e-9 * g.step[k]  # on the default grid's nodes


# --- files --------------------------------------------------------------------------------------------
def test_save_load_round_trip(coarse, tmp_path):
    path = coarse.save(tmp_path / "sub" / "t.nc")
    loaded = load_table(path)
    np.testing.assert_array_equal(loaded.data, coarse.data)  # NaN == NaN here
    np.testing.assert_array_equal(loaded.status, coarse.status)
    assert loaded.grid == coarse.grid
    assert loaded.attrs == coarse.attrs
    assert loaded.data.flags.c_contiguous and loaded.data.dtype == np.float64
    assert loaded.status.dtype == np.int8
    for key in ("ahv_version", "vehicle_hash", "vehicle_toml", "force_options", "grid", "created_utc"):
        assert loaded.attrs[key]
    assert loaded.attrs["schema_version"] == "1"
    assert loaded.attrs["source"] == "ahv first-principles model"
    assert loaded.attrs["vehicle_hash"] == MODEL.vehicle.hash()
    assert Vehicle.from_dict(tomllib.loads(loaded.attrs["vehicle_toml"])) == MODEL.vehicle
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        for a in AXIS_NAMES:
            assert ds[a].attrs["units"] == AXIS_UNITS[a]
        for v in OUTPUT_VARIABLES:
            assert ds[v].attrs["units"] == OUTPUT_UNITS[v]
    info = loaded.info()
    assert info["n_nodes"] == coarse.grid.n_nodes
    assert info["file_size_bytes"] == path.stat().st_size
    assert 0.0 < info["nan_fraction"] < 0.5
    assert info["axes"]["mach"] == {"start": 5.0, "stop": 10.0, "step": 2.5, "n": 3, "units": "1"}
    assert not list(tmp_path.glob("sub/*.tmp"))  # the temporary file was moved into place


def _write(ds: xr.Dataset, path) -> None:
    ds.to_netcdf(path, engine="h5netcdf")


@pytest.mark.parametrize(
    "edit, word",
    [
        (lambda ds: ds.drop_vars("drag_N_per_m"), "drag_N_per_m"),
        (
            lambda ds: ds.assign_coords(phi=("phi", [0.0, 0.1, 0.3, 0.6], {"units": "1"})),
            "'phi' is not uniform",
        ),
        (lambda ds: ds.assign_coords(mach=("mach", [5.0, 7.5, 10.0], {"units": "m/s"})), "'mach' has units"),
        (lambda ds: ds.assign(lift_N_per_m=ds.lift_N_per_m.assign_attrs(units="lbf/ft")), "lift_N_per_m"),
        (lambda ds: ds.assign_attrs(schema_version="2"), "schema_version"),
        (lambda ds: ds.isel(eta_a=0, drop=True), "eta_a"),
    ],
)
def test_load_rejects_schema_violations(coarse, tmp_path, edit, word):
    path = tmp_path / "bad.nc"
    _write(edit(coarse.to_xarray()), path)
    with pytest.raises(ConfigError, match=word):
        load_table(path)


def test_load_rejects_non_netcdf(tmp_path):
    path = tmp_path / "junk.nc"
    path.write_bytes(b"not a netCDF file")
    with pytest.raises(ConfigError, match="not a readable netCDF4"):
        load_table(path)
    with pytest.raises(FileNotFoundError):
        load_table(tmp_path / "missing.nc")


def test_load_user_table_without_status(coarse, tmp_path):
    # e.g. from CFD: other dimension order, float32, no status variable, no provenance beyond the schema
    ds = coarse.to_xarray().drop_vars("status")
    ds = ds.transpose(*reversed(AXIS_NAMES)).astype(np.float32)
    ds.attrs = {"schema_version": "1", "source": "my CFD"}
    path = tmp_path / "user.nc"
    _write(ds, path)
    user = load_table(path)
    assert user.attrs["source"] == "my CFD"
    np.testing.assert_allclose(user.data, coarse.data, rtol=1e-6)
    np.testing.assert_array_equal(user.status == CHOKED, coarse.status != OK)


# --- cache --------------------------------------------------------------------------------------------
@pytest.fixture
def counting_build(monkeypatch):
    calls = []
    real = table_build.build_table

    def build(model, grid="default", progress=True, source=table_build.DEFAULT_SOURCE):
        calls.append(grid)
        return real(model, grid, progress=False, source=source)

    monkeypatch.setattr(table_cache, "build_table", build)  # the name cached_table calls
    return calls


def test_cache_reuses_and_keys(tmp_path, monkeypatch, counting_build):
    monkeypatch.setenv("AHV_CACHE_DIR", str(tmp_path / "env"))
    first = cached_table(MODEL, "coarse", progress=False)
    assert len(counting_build) == 1
    assert first.path.parent == tmp_path / "env"
    second = cached_table(MODEL, "coarse", progress=False)
    assert len(counting_build) == 1  # read from the file, not rebuilt
    np.testing.assert_array_equal(second.data, first.data)
    assert second.attrs["cache_key"] == table_cache_key(MODEL, "coarse")

    heavier = Vehicle(mass=dataclasses.replace(Vehicle().mass, m=15_000.0))
    inviscid = ForceModel(options=ForceOptions(viscous=False))
    keys = {table_cache_key(m, "coarse") for m in (MODEL, ForceModel(heavier), inviscid)}
    assert len(keys) == 3
    assert table_cache_key(MODEL, "coarse") != table_cache_key(MODEL, "default")
    other = cached_table(ForceModel(heavier), "coarse", progress=False)
    assert len(counting_build) == 2 and other.path != first.path
    assert len(list((tmp_path / "env").glob("*.nc"))) == 2
    # the argument overrides the environment variable
    third = cached_table(MODEL, "coarse", progress=False, cache_dir=tmp_path / "arg")
    assert third.path.parent == tmp_path / "arg" and len(counting_build) == 3


def test_corrupt_cache_is_rebuilt(tmp_path, counting_build):
    table = cached_table(MODEL, "coarse", progress=False, cache_dir=tmp_path)
    table.path.write_bytes(b"\x89HDF garbage")
    with pytest.warns(TableCacheWarning, match="rebuilt"):
        again = cached_table(MODEL, "coarse", progress=False, cache_dir=tmp_path)
    assert len(counting_build) == 2
    np.testing.assert_array_equal(again.data, table.data)
    load_table(again.path)  # the rebuilt file is valid
    # a readable file with another key (e.g. copied by hand) is not trusted either
    table.attrs["cache_key"] = "0" * 64
    table.save(again.path)
    with pytest.warns(TableCacheWarning, match="cache_key"):
        cached_table(MODEL, "coarse", progress=False, cache_dir=tmp_path)
    assert len(counting_build) == 3


def test_build_with_progress_bar(capsys):
    grid = GRIDS["coarse"].subgrid(mach=(7.5, 10), altitude_m=(20e3, 27.5e3))
    table = build_table(MODEL, grid, progress=True)
    assert table.grid == grid
    assert np.isnan(table.data[table.status != OK]).all()
    assert np.isfinite(table.data[table.status == OK]).all()


def test_spot_check_detects_a_table_that_disagrees_with_the_model(coarse):
    # build_table compares nodes with forces_kernel called directly, to catch a stale numba cache of the
    # compiled build loop (cache=True does not track edits of ahv.forces)
    data, status = coarse.data.copy(), coarse.status.copy()
    assert table_build._agrees_with_model(MODEL, coarse.grid, data, status, 0, coarse.grid.n_nodes)
    ok = np.flatnonzero(status == OK)
    data[ok] *= 1.0 + 1e-6
    assert not table_build._agrees_with_model(MODEL, coarse.grid, data, status, 0, coarse.grid.n_nodes)


def test_kernel_callable_from_compiled_code_with_default_policy(coarse):
    import numba

    @numba.njit
    def total(h, v, start, step, n, data, choke):
        return table_lookup_kernel(h, v, 0.05, 6.0, 2.0, 0.2, 0.2, start, step, n, data, choke)

    v = 8.0 * us1976_kernel(26_000.0)[3]
    from_compiled = total(26_000.0, v, *coarse.kernel_arrays)
    direct = table_lookup_kernel(26_000.0, v, 0.05, 6.0, 2.0, 0.2, 0.2, *coarse.kernel_arrays, POLICY_ERROR)
    assert from_compiled[6] == direct[6] == OK
    assert_ulp(from_compiled[:6], direct[:6])  # compiled inside `total`: within ulps


def test_rigid_slice_equals_the_full_table_at_eta_zero(near_trim):
    """Multilinear interpolation is linear along each axis, so slicing at eta = 0 first changes nothing."""
    table = near_trim
    sliced = table.rigid_slice()
    assert sliced is table.rigid_slice()  # cached
    assert sliced.grid.n[3] == sliced.grid.n[4] == 2
    rng = np.random.default_rng(7)
    g = table.grid
    for _ in range(300):
        h = rng.uniform(g.start[0], g.stop[0])
        v = rng.uniform(g.start[1], g.stop[1]) * us1976_kernel(h)[3]
        alpha = np.radians(rng.uniform(g.start[2], g.stop[2]))
        de = np.radians(rng.uniform(g.start[5], g.stop[5]))
        args = (h, v, alpha, 0.0, 0.0, de, rng.uniform(g.start[6], g.stop[6]))
        try:
            full = table.lookup(*args)
        except ThermalChokingError:
            continue
        part = sliced.lookup(*args)
        for name in ("lift", "drag", "moment", "thrust", "N_f", "N_a"):
            assert getattr(part, name) == pytest.approx(getattr(full, name), rel=1e-12, abs=1e-9)


def test_design_lookup_equals_four_lookups_at_eta_zero(coarse):
    """The controller's fused design lookup (one locate, rows (de, phi), (0, phi), (de, 0), (0, 0) of
    L, D, M, T at eta = 0) equals four separate lookups, on the full table and on its eta = 0 slice."""
    from ahv.table import design_lookup_kernel

    rng = np.random.default_rng(11)
    g = coarse.grid
    out = np.empty((4, 4))
    checked = 0
    for table in (coarse, coarse.rigid_slice()):
        for _ in range(150):
            h = rng.uniform(25_000.0, 30_000.0)
            v = rng.uniform(6.5, 9.5) * us1976_kernel(h)[3]
            alpha, de = np.radians(rng.uniform(-2.0, 6.0)), np.radians(rng.uniform(-20.0, 20.0))
            phi = rng.uniform(g.start[6], 0.5)
            st = design_lookup_kernel(h, v, alpha, de, phi, *table.kernel_arrays, POLICY_ERROR, out)
            refs = [
                table_lookup_kernel(h, v, alpha, 0.0, 0.0, d, p, *table.kernel_arrays, POLICY_ERROR)
                for d, p in ((de, phi), (0.0, phi), (de, 0.0), (0.0, 0.0))
            ]
            bad = [r[-1] for r in refs if r[-1] != OK]
            if bad:
                assert st == bad[0]
                continue
            assert st == OK
            np.testing.assert_allclose(out, np.array([r[:4] for r in refs]), rtol=1e-12, atol=1e-9)
            checked += 1
    assert checked > 200
    v = 8.0 * us1976_kernel(26_000.0)[3]
    assert design_lookup_kernel(26_000.0, v, np.nan, 0.1, 0.2, *coarse.kernel_arrays, 0, out) != OK
    assert design_lookup_kernel(90_000.0, v, 0.01, 0.1, 0.2, *coarse.kernel_arrays, 0, out) != OK


def test_corner_cache_gives_the_uncached_lookup(coarse):
    """With a corner cache (what the integrator passes) the lookup equals the plain one to rounding, through
    cell changes, node hits, choked corners of zero and non-zero weight, and out-of-range states."""
    from ahv.table import new_corner_cache

    rng = np.random.default_rng(3)
    box = {a: (lo, hi) for a, lo, hi in zip(AXIS_NAMES, coarse.grid.start, coarse.grid.stop, strict=True)}
    coords = _random_coords(rng, box, 400)
    coords = np.repeat(coords, 2, axis=0)  # each state twice: a cache hit after every miss
    coords[1::2, 2] += 1e-3  # (a nearby state in the same cell)
    choked = np.flatnonzero(coarse.status == CHOKED)
    for flat in choked[:20]:  # a choked node itself, and half a step off it
        idx = np.unravel_index(flat, coarse.grid.shape)
        node = np.array([coarse.grid.nodes(a)[i] for a, i in zip(AXIS_NAMES, idx, strict=True)])
        off = node.copy()
        off[6] -= 0.5 * coarse.grid.step[6]
        coords = np.vstack([coords, node, off])
    coords = np.vstack([coords, coords[:5] + 1e6])  # out of range
    cache = new_corner_cache()
    seen = set()
    for c in coords:
        plain = table_lookup_kernel(*_state(c), *coarse.kernel_arrays, POLICY_ERROR)
        cached = table_lookup_kernel(*_state(c), *coarse.kernel_arrays, POLICY_ERROR, cache)
        assert cached[6] == plain[6]
        seen.add(plain[6])
        if plain[6] == OK:
            np.testing.assert_allclose(cached[:6], plain[:6], rtol=1e-13, atol=1e-9)
    assert {OK, CHOKED} <= seen and len(seen) >= 3
