"""7-D force table (ahv.table): accuracy against the direct model, scipy's RegularGridInterpolator as an
independent oracle, the thermal-choking limit, the file schema, the cache and the out-of-range / choking
errors.

Accuracy (test_accuracy_near_trim): a table with the *default grid's* nodes around a trim (M 8 / 26 km,
M 6.5 / 24 km, M 8 / 20 km) is compared with direct evaluation at 2000 seeded random points; each output's
error is relative to its scale near trim: max |direct| over the sample for lift, drag, thrust, N_f, N_a
(one-signed there), and the sample's peak-to-peak range for the moment (the output trimmed to zero).
test_table_near_the_choking_limit does the same for states within 0.1 of the combustor's choking limit.
``pytest -s`` prints the tables.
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
    DETACHED,
    NO_SOLUTION,
    OK,
    ConfigError,
    DetachedShockError,
    EnvelopeError,
    NonFiniteInputError,
    ThermalChokingError,
)
from ahv.forces.model import D, ForceModel, ForceOptions, Forces, choking_limit_kernel, forces_kernel
from ahv.table import (
    ALTITUDE_SCALE_M,
    AXIS_NAMES,
    AXIS_UNITS,
    CHOKE_AXES,
    ETA_EXTRAPOLATION_STEPS,
    GRIDS,
    OUTPUT_UNITS,
    OUTPUT_VARIABLES,
    POLICY_ERROR,
    ForceTable,
    TableCacheWarning,
    TableGrid,
    TableSchemaWarning,
    build_table,
    cached_table,
    choke_lookup_kernel,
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
# the same size of box around two more trims of this model (`ahv trim --model flexible`): M 6.5 / 24 km
# (paper Table 1's other condition: alpha 1.65 deg, delta_e 13.55 deg, phi 0.264, eta_f 3.83, eta_a 2.87) and
# M 8 / 20 km, the lowest altitude the built-in scenarios reach (alpha 0.17 deg, delta_e 12.69 deg,
# phi 0.229, eta_f 6.42, eta_a 4.53; alpha from 0 so that the lift stays one-signed)
TRIM_BOXES = {
    "M8/26km": TRIM_BOX,
    "M6.5/24km": {
        "altitude_m": (23_000.0, 25_000.0),
        "mach": (6.0, 7.0),
        "alpha_deg": (0.0, 4.0),
        "eta_f": (0.0, 8.0),
        "eta_a": (0.0, 6.0),
        "delta_e_deg": (9.5, 17.5),
        "phi": (0.19, 0.34),
    },
    "M8/20km": {
        "altitude_m": (19_000.0, 21_000.0),
        "mach": (7.5, 8.5),
        "alpha_deg": (0.0, 4.0),
        "eta_f": (2.0, 10.0),
        "eta_a": (0.0, 8.0),
        "delta_e_deg": (8.5, 16.5),
        "phi": (0.15, 0.3),
    },
}
# flight states near the choking limit: M 4.6-7.4 (Phi_choke 0.27-0.78), 20-30 km, the angles and beam
# deflections of the scenarios
CHOKE_BOX = {
    "altitude_m": (20_000.0, 30_000.0),
    "mach": (4.6, 7.4),
    "alpha_deg": (0.0, 6.0),
    "eta_f": (0.0, 10.0),
    "eta_a": (0.0, 8.0),
    "delta_e_deg": (5.0, 20.0),
}
PHI_CHOKE_TOL = 0.006
"""Bound on |Phi_choke interpolated - Phi_choke direct| in CHOKE_BOX on the default grid's steps.

Multilinear interpolation errs by at most step^2 / 8 max|f''| per axis: along Mach (step 1) the limit's
second difference is <= 0.036 there (0.509, 0.715, 0.957 at M 6, 7, 8 and 26 km), 0.0045; along altitude
(step 6 km, nodes on the US-1976 layer boundaries 20 and 32 km) <= 0.002 (0.591, 0.608, 0.624 at 20, 26,
32 km), 0.0003; alpha (step 0.5 deg) and eta_f (step 5) < 0.0002 each: 0.005 in all, rounded up. (Over the
whole grid the worst is 0.0076, at M 10.6, where Phi_choke ~ 1.9 lies far above the phi axis:
test_choke_lookup_over_the_whole_default_grid.)"""


@pytest.fixture(scope="module")
def coarse() -> ForceTable:
    return build_table(MODEL, "coarse", progress=False)


@pytest.fixture(scope="module")
def near_trim() -> ForceTable:
    return build_table(MODEL, GRIDS["default"].subgrid(**TRIM_BOX), progress=False)


@pytest.fixture(scope="module")
def near_choke() -> ForceTable:
    return build_table(MODEL, GRIDS["default"].subgrid(**CHOKE_BOX, phi=(0.0, 0.6)), progress=False)


def _state(coords: np.ndarray) -> tuple[float, ...]:
    """Axis coordinates (h, M, alpha_deg, eta_f, eta_a, delta_e_deg, phi) -> lookup arguments (SI, rad)."""
    h, mach, alpha_deg, eta_f, eta_a, de_deg, phi = (float(c) for c in coords)
    return h, mach * us1976_kernel(h)[3], alpha_deg * DEG, eta_f, eta_a, de_deg * DEG, phi


def _kernel(table: ForceTable, coords: np.ndarray, policy: int = POLICY_ERROR) -> tuple:
    return table_lookup_kernel(*_state(coords), table.kernel_arrays, policy)


def _random_coords(rng: np.random.Generator, box: dict, n: int) -> np.ndarray:
    return np.column_stack([rng.uniform(*box[a], n) for a in AXIS_NAMES])


# --- accuracy -----------------------------------------------------------------------------------------
def _output_scales(direct: np.ndarray, sign_change_ok: bool = False) -> tuple[np.ndarray, list[str]]:
    """Scale of each output over a sample: max |f| for one-signed outputs, ptp for the moment (and, with
    ``sign_change_ok``, for any output that changes sign in the sample; ptp >= max |f| then)."""
    scales, kinds = np.empty(6), []
    for j, name in enumerate(OUTPUT_VARIABLES):
        f = direct[:, j]
        one_signed = f.min() > 0.0 or f.max() < 0.0
        if name == "moment_Nm_per_m" or (sign_change_ok and not one_signed):
            scales[j], kind = float(np.ptp(f)), "ptp"
        else:
            assert one_signed, f"{name} changes sign in the sample; use ptp"
            scales[j], kind = float(np.abs(f).max()), "max|f|"
        kinds.append(kind)
    return scales, kinds


def _error_table(title: str, direct: np.ndarray, table: np.ndarray, sign_change_ok: bool = False) -> dict:
    """Print and return the RMS error of each output in % of its scale."""
    scales, kinds = _output_scales(direct, sign_change_ok)
    err = table - direct
    lines = [title, f"{'output':18s} {'scale':>12s} {'kind':>6s} {'RMS %':>8s} {'max %':>8s}"]
    rms = {}
    for j, name in enumerate(OUTPUT_VARIABLES):
        rms[name] = 100.0 * math.sqrt(float(np.mean(err[:, j] ** 2))) / scales[j]
        worst = 100.0 * float(np.abs(err[:, j]).max()) / scales[j]
        lines.append(f"{name:18s} {scales[j]:12.5g} {kinds[j]:>6s} {rms[name]:8.3f} {worst:8.3f}")
    print("\n".join(lines))
    return rms


@pytest.mark.parametrize("condition", list(TRIM_BOXES))
def test_accuracy_near_trim(condition):
    box = TRIM_BOXES[condition]
    table = build_table(MODEL, GRIDS["default"].subgrid(**box), progress=False)
    assert table.grid.step == pytest.approx(GRIDS["default"].step, rel=1e-12)
    rng = np.random.default_rng(20200101)
    pts = _random_coords(rng, box, 2000)
    direct = np.array([dataclasses.astuple(MODEL.evaluate(*_state(p)))[:6] for p in pts])
    looked_up = np.array([dataclasses.astuple(table.lookup(*_state(p)))[:6] for p in pts])
    title = f"\ntable vs direct, {len(pts)} points near the {condition} trim, default-grid steps"
    for name, value in _error_table(title, direct, looked_up).items():
        assert value <= 1.0, f"{name}: RMS error {value:.3f} % > 1 % near {condition}"


def _states_near_the_limit(rng: np.random.Generator, n: int) -> np.ndarray:
    """States (h, V, alpha, eta_f, eta_a, delta_e [SI, rad], phi, Phi_choke) in CHOKE_BOX with phi drawn
    uniformly within 0.1 of the direct model's limit (and inside the phi axis 0..0.6)."""
    rows = []
    while len(rows) < n:
        c = [rng.uniform(*CHOKE_BOX[a]) for a in AXIS_NAMES[:6]]
        h, v = c[0], c[1] * us1976_kernel(c[0])[3]
        limit, st = choking_limit_kernel(h, v, c[2] * DEG, c[3], MODEL.params)
        assert st == OK
        phi = limit + rng.uniform(-0.1, 0.1)
        if 0.0 <= phi <= 0.6:
            rows.append((h, v, c[2] * DEG, c[3], c[4], c[5] * DEG, phi, limit))
    return np.array(rows)


def _straddles(table: ForceTable, s: np.ndarray) -> bool:
    """Whether the table cell of state ``s`` has a choked corner: an upper phi node at or above the limit
    of one of its 16 (h, M, alpha, eta_f) corners."""
    g = table.grid
    coords = (s[0], s[1] / us1976_kernel(s[0])[3], s[2] / DEG, s[3], s[6])
    axes = (0, 1, 2, 3, 6)
    cell = [min(int((x - g.start[k]) // g.step[k]), g.n[k] - 2) for k, x in zip(axes, coords, strict=True)]
    limits = table.choke.reshape(g.n[:4])[tuple(slice(i, i + 2) for i in cell[:4])]
    return bool(g.start[6] + (cell[4] + 1) * g.step[6] >= limits.min())


def test_cell_bounds_of_the_choking_limit_decide_as_the_interpolated_limit(near_choke):
    """kernel_arrays' choke carries a lower bound per cell after the node limits (a shortcut for Phi below
    it); the lookup with it gives every status and value of the lookup with the node limits alone, and each
    bound is the smallest corner of its cell (numpy's min over the 16 corners, independently)."""
    table = near_choke
    start, step, n, data, with_bounds = table.kernel_arrays
    m = table.choke.size
    assert with_bounds.size == 2 * m and np.array_equal(with_bounds[:m], table.choke, equal_nan=True)
    c = table.choke.reshape(table.grid.n[:4])
    rng = np.random.default_rng(11)
    for _ in range(50):
        i = [int(rng.integers(0, k - 1)) for k in table.grid.n[:4]]
        corners = c[i[0] : i[0] + 2, i[1] : i[1] + 2, i[2] : i[2] + 2, i[3] : i[3] + 2]
        bound = with_bounds[m + np.ravel_multi_index(i, table.grid.n[:4])]
        assert bound == (-np.inf if np.isnan(corners).any() else corners.min())
    states = _states_near_the_limit(np.random.default_rng(6), 1000)
    for s in states:
        fast = table_lookup_kernel(*s[:7], table.kernel_arrays, POLICY_ERROR)
        plain = table_lookup_kernel(*s[:7], table.kernel_arrays._replace(choke=table.choke), POLICY_ERROR)
        assert fast[6] == plain[6]
        np.testing.assert_array_equal(fast[:6], plain[:6])


def test_table_near_the_choking_limit(near_choke):
    """Within 0.1 of the choking limit (many states in cells that straddle it): below the limit every
    lookup is finite and as accurate as near trim, above it the table refuses, as the direct model does.
    The table's limit is the interpolated one, within PHI_CHOKE_TOL of the direct limit, so states closer
    than that to the limit may go either way."""
    table = near_choke
    states = _states_near_the_limit(np.random.default_rng(5), 3000)
    margin = states[:, 6] - states[:, 7]  # phi - Phi_choke (direct)
    no_diag = np.empty(0)
    direct = np.array([forces_kernel(*s[:7], MODEL.params, no_diag) for s in states])
    looked_up = np.array([table_lookup_kernel(*s[:7], table.kernel_arrays, POLICY_ERROR) for s in states])
    assert np.array_equal(direct[:, 6] == CHOKED, margin > 0.0)  # the direct model chokes above its limit
    straddle = sum(_straddles(table, s) for s in states[margin < 0.0])
    below = margin < -PHI_CHOKE_TOL
    above = margin > PHI_CHOKE_TOL
    assert below.sum() > 1000 and above.sum() > 1000 and straddle > 500
    assert (looked_up[below, 6] == OK).all(), f"{int((looked_up[below, 6] != OK).sum())} states refused below"
    assert (looked_up[above, 6] == CHOKED).all(), f"{int((looked_up[above, 6] == OK).sum())} accepted above"
    ok = (margin < 0.0) & (looked_up[:, 6] == OK)
    title = (
        f"\ntable vs direct, {int(ok.sum())} states within 0.1 below the choking limit ({straddle} in cells"
    )
    title += " straddling it)"
    # (N_a changes sign in this box: -58 .. 6151; its scale is the ptp)
    for name, value in _error_table(title, direct[ok, :6], looked_up[ok, :6], sign_change_ok=True).items():
        assert value <= 1.0, f"{name}: RMS error {value:.3f} % > 1 % near the choking limit"
    s = states[np.flatnonzero(above)[0]]
    with pytest.raises(ThermalChokingError, match="thermal-choking limit phi_choke="):
        table.lookup(*s[:7])


def _node_coords(grid: TableGrid, flat: int, n_axes: int = 7) -> np.ndarray:
    idx = np.unravel_index(flat, grid.shape[:n_axes])
    return np.array([grid.nodes(a)[i] for a, i in zip(AXIS_NAMES, idx, strict=False)])


def _ulps(a: float, b: float) -> float:
    return abs(a - b) / np.spacing(max(abs(a), abs(b)))


def test_build_stores_phi_choke_equal_to_the_direct_limit_at_the_nodes(coarse):
    """The build's limit and choke_lookup_kernel at every (h, M, alpha, eta_f) node equal the direct
    choking_limit_kernel and the forces kernel's PHI_CHOKE diagnostic, within 4 ulps (separately compiled
    kernels, ahv._jit)."""
    g = coarse.grid
    n4 = math.prod(g.n[:4])
    assert coarse.choke.shape == (n4,) and coarse.choke.dtype == np.float64
    diag = np.full(len(D), np.nan)
    checked = 0
    for node in range(n4):
        c = _node_coords(g, node, 4)
        h, v, alpha, eta_f = _state(np.concatenate([c, [0.0, 0.0, 0.0]]))[:4]
        direct, st = choking_limit_kernel(h, v, alpha, eta_f, MODEL.params)
        looked_up, st_t = choke_lookup_kernel(h, v, alpha, eta_f, coarse.kernel_arrays)
        if st != OK:
            assert math.isnan(coarse.choke[node]) and st_t == NO_SOLUTION
            continue
        assert _ulps(coarse.choke[node], direct) <= 4 and _ulps(looked_up, direct) <= 4
        forces_kernel(h, v, alpha, eta_f, 1.0, 0.1, 0.2, MODEL.params, diag)
        assert _ulps(diag[D.PHI_CHOKE], direct) <= 4
        checked += 1
    assert checked == n4  # the bow shock stays attached on the whole grid


def test_choke_lookup_between_nodes(near_choke):
    """Between nodes: equal to scipy's multilinear interpolation of the node limits (rtol 1e-12) and within
    PHI_CHOKE_TOL of the direct limit (the interpolation error bound stated there)."""
    table = near_choke
    g = table.grid
    rgi = RegularGridInterpolator([g.nodes(a) for a in CHOKE_AXES], table.choke.reshape(g.n[:4]))
    rng = np.random.default_rng(17)
    worst = 0.0
    for _ in range(1000):
        c = [rng.uniform(*CHOKE_BOX[a]) for a in CHOKE_AXES]
        h, v, alpha, eta_f = _state(np.array([*c, 0.0, 0.0, 0.0]))[:4]
        pc = table.phi_choke(h, v, alpha, eta_f)
        assert pc == pytest.approx(float(rgi(np.array(c))[0]), rel=1e-12)
        direct = MODEL.phi_choke(h, v, alpha, eta_f)
        worst = max(worst, abs(pc - direct))
    print(f"\nPhi_choke interpolated vs direct, 1000 states: max |error| {worst:.5f} (bound {PHI_CHOKE_TOL})")
    assert worst <= PHI_CHOKE_TOL


def test_choke_lookup_over_the_whole_default_grid():
    """Over the whole default (h, M, alpha, eta_f) box the interpolated limit's worst error lies at the high
    Mach numbers, where Phi_choke (~1.7-1.9) is far above the phi axis and never decides a lookup
    (docs/force-table.md). The limit is stored at the first four axes' nodes only, so the table is built
    with two nodes on the other three."""
    g = GRIDS["default"]
    table = build_table(MODEL, TableGrid(g.start, g.stop, g.n[:4] + (2, 2, 2)), progress=False)
    rng = np.random.default_rng(20261225)
    worst, where = 0.0, None
    for _ in range(20_000):
        c = [rng.uniform(g.start[k], g.stop[k]) for k in range(4)]
        h, v, alpha, eta_f = _state(np.array([*c, 0.0, 0.0, 0.0]))[:4]
        direct = MODEL.phi_choke(h, v, alpha, eta_f)
        error = abs(table.phi_choke(h, v, alpha, eta_f) - direct)
        if error > worst:
            worst, where = error, (*c, direct)
    print(
        f"\nPhi_choke interpolated vs direct over the default grid, 20000 states: max |error| {worst:.4f} at "
        f"h {where[0] / 1000:.1f} km, M {where[1]:.2f}, alpha {where[2]:.2f} deg, eta_f {where[3]:.2f} "
        f"(Phi_choke {where[4]:.2f})"
    )
    assert PHI_CHOKE_TOL < worst < 0.01 and where[1] > 10.0 and where[4] > 1.5


def test_choked_nodes_continue_the_force_function(coarse):
    """A choked node holds F(Phi_lim) + (phi - Phi_lim) (F(Phi_lim) - F(Phi_lim - dphi)) / dphi: the force
    just below the node's limit, continued along the secant over one phi step (docs/force-table.md), with
    F evaluated here by ForceModel.evaluate."""
    g = coarse.grid
    choked = np.flatnonzero(coarse.status == CHOKED)
    dphi = g.step[6]
    for flat in np.random.default_rng(2).choice(choked, 30, replace=False):
        c = _node_coords(g, flat)
        state = _state(c)
        limit = MODEL.phi_choke(*state[:4])
        lim = limit * (1.0 - 2.0**-40)  # just below (the kernel's own search stops within 2^-12 of it)
        f_lim = np.array(dataclasses.astuple(MODEL.evaluate(*state[:6], lim))[:6])
        f_b = np.array(dataclasses.astuple(MODEL.evaluate(*state[:6], max(0.0, lim - dphi)))[:6])
        expect = f_lim + (c[6] - lim) * (f_lim - f_b) / (lim - max(0.0, lim - dphi))
        np.testing.assert_allclose(coarse.data[flat], expect, rtol=1e-6, atol=1e-6 * np.abs(expect).max())


def test_phi_choke_errors(coarse):
    a = us1976_kernel(26_000.0)[3]
    with pytest.raises(EnvelopeError, match=r"ForceTable.phi_choke: mach=12 .* above the table axis 'mach'"):
        coarse.phi_choke(26_000.0, 12.0 * a, 0.05, 4.0)
    with pytest.raises(EnvelopeError, match="eta_f=-30 is below"):
        coarse.phi_choke(26_000.0, 8.0 * a, 0.05, -30.0)
    with pytest.raises(NonFiniteInputError):
        coarse.phi_choke(26_000.0, math.nan, 0.05, 4.0)
    # a node without a limit (NaN, e.g. a user table; the built-in grids have none: their bow shock stays
    # attached everywhere)
    choke = coarse.choke.copy()
    choke[5] = np.nan
    table = ForceTable(coarse.grid, coarse.data, coarse.status, coarse.attrs, choke=choke)
    c = _node_coords(coarse.grid, 5, 4)
    state = _state(np.concatenate([c, [0.0, 0.0, 0.0]]))
    with pytest.raises(EnvelopeError, match=r"without a choking limit \(no value at 1 of its 16 corners"):
        table.phi_choke(*state[:4])
    c[1] += 0.5 * coarse.grid.step[1]  # a cell with it as a corner of non-zero weight
    with pytest.raises(EnvelopeError, match=r"\(no value at 1 of its 16 corners"):
        table.phi_choke(*_state(np.concatenate([c, [0.0, 0.0, 0.0]]))[:4])
    assert choke_lookup_kernel(*state[:4], table.kernel_arrays)[1] == NO_SOLUTION
    with pytest.raises(ConfigError, match="negative"):
        ForceTable(coarse.grid, coarse.data, coarse.status, coarse.attrs, choke=-coarse.choke)
    with pytest.raises(ConfigError, match="choke has shape"):
        ForceTable(coarse.grid, coarse.data, coarse.status, coarse.attrs, choke=coarse.choke[:-1])


def test_nodes_equal_direct_model(coarse):
    rng = np.random.default_rng(3)
    ok = np.flatnonzero(coarse.status == OK)
    for flat in rng.choice(ok, 20, replace=False):
        idx = np.unravel_index(flat, coarse.grid.shape)
        coords = np.array([coarse.grid.nodes(a)[i] for a, i in zip(AXIS_NAMES, idx, strict=True)])
        direct = dataclasses.astuple(MODEL.evaluate(*_state(coords)))[:6]
        stored = coarse.data[flat]
        # built tables hold float32-rounded values: within half a float32 ulp of the model's (the build runs
        # the same operations, compiled inside its parallel loop, so within ulps of MODEL.evaluate)
        np.testing.assert_array_equal(stored, stored.astype(np.float32))
        np.testing.assert_allclose(stored, direct, rtol=2.0**-24 * (1 + 1e-6), atol=0.0)
        np.testing.assert_array_equal(dataclasses.astuple(coarse.lookup(*_state(coords)))[:6], stored)


# --- RegularGridInterpolator oracle ------------------------------------------------------------------
def test_lookup_matches_regular_grid_interpolator(coarse):
    """scipy's multilinear interpolation of F exp(h / H0) / M, times exp(-h / H0) M, is the kernel's
    interpolation: pressure-scaled altitude weights and Mach-scaled Mach weights (ahv.table.altitude_weights,
    mach_weights), multilinear weights on the other axes. Its interpolation of the node limits is the
    kernel's Phi_choke, which decides CHOKED."""
    axes = [coarse.grid.nodes(a) for a in AXIS_NAMES]
    box = {a: (coarse.grid.start[k], coarse.grid.stop[k]) for k, a in enumerate(AXIS_NAMES)}
    pts = _random_coords(np.random.default_rng(11), box, 3000)
    prior = np.exp(axes[0] / ALTITUDE_SCALE_M)[:, None] / axes[1][None, :]  # 1 / (p(h) M) up to a constant
    prior = prior[(slice(None), slice(None)) + (None,) * 5]
    limit_rgi = RegularGridInterpolator(axes[:4], coarse.choke.reshape(coarse.grid.n[:4]), bounds_error=True)
    limit = limit_rgi(pts[:, :4])
    n_checked = 0
    for j in range(6):
        values = coarse.data[:, j].reshape(coarse.grid.shape).astype(np.float64)
        rgi = RegularGridInterpolator(axes, values * prior, method="linear", bounds_error=True)
        expect = rgi(pts) * np.exp(-pts[:, 0] / ALTITUDE_SCALE_M) * pts[:, 1]
        scale = np.nanmax(np.abs(values))
        for p, e, pc in zip(pts, expect, limit, strict=True):
            *out, status = _kernel(coarse, p)
            if p[6] >= pc + 1e-12 or np.isnan(e):  # above the limit, or a NaN corner of non-zero weight
                assert status == CHOKED
            elif p[6] < pc - 1e-12:
                assert status == OK
                assert abs(out[j] - e) <= 1e-12 * max(abs(e), scale)
                n_checked += 1
    assert n_checked > 6 * 1000  # most of the coarse box is below the choking limit


def test_eta_extrapolation_matches_regular_grid_interpolator(coarse):
    """Beyond the eta axes (half a step, ``ETA_EXTRAPOLATION_STEPS``) the lookup continues the edge cell's
    multilinear interpolant: scipy's RegularGridInterpolator with ``fill_value=None`` (its linear
    extrapolation) is the oracle, as in the test above, for the forces and for the choking limit."""
    axes = [coarse.grid.nodes(a) for a in AXIS_NAMES]
    box = {a: (coarse.grid.start[k], coarse.grid.stop[k]) for k, a in enumerate(AXIS_NAMES)}
    rng = np.random.default_rng(12)
    pts = _random_coords(rng, box, 2000)
    for k in (3, 4):  # each point beyond one end of eta_f and of eta_a, by up to half a step
        lo, hi = coarse.valid_range(k)
        beyond = rng.uniform(0.0, 0.5 * coarse.grid.step[k], len(pts))
        pts[:, k] = np.where(rng.random(len(pts)) < 0.5, lo + beyond, hi - beyond)
        assert np.all((pts[:, k] < box[AXIS_NAMES[k]][0]) | (pts[:, k] > box[AXIS_NAMES[k]][1]))
    prior = np.exp(axes[0] / ALTITUDE_SCALE_M)[:, None] / axes[1][None, :]
    prior = prior[(slice(None), slice(None)) + (None,) * 5]
    limit_rgi = RegularGridInterpolator(
        axes[:4], coarse.choke.reshape(coarse.grid.n[:4]), bounds_error=False, fill_value=None
    )
    limit = limit_rgi(pts[:, :4])
    n_checked = 0
    for j in range(6):
        values = coarse.data[:, j].reshape(coarse.grid.shape).astype(np.float64)
        rgi = RegularGridInterpolator(
            axes, values * prior, method="linear", bounds_error=False, fill_value=None
        )
        expect = rgi(pts) * np.exp(-pts[:, 0] / ALTITUDE_SCALE_M) * pts[:, 1]
        scale = np.nanmax(np.abs(values))
        for p, e, pc in zip(pts, expect, limit, strict=True):
            *out, status = _kernel(coarse, p)
            if j == 0:
                assert coarse.phi_choke(*_state(p)[:4]) == pytest.approx(pc, rel=1e-12, abs=1e-12)
            if p[6] >= pc + 1e-12 or np.isnan(e):
                assert status == CHOKED
            elif p[6] < pc - 1e-12:
                assert status == OK
                assert abs(out[j] - e) <= 1e-12 * max(abs(e), scale)
                n_checked += 1
    assert n_checked > 6 * 800


EXTRAPOLATION_BOX = {
    "altitude_m": (20_000.0, 26_000.0),
    "mach": (8.5, 9.5),
    "alpha_deg": (-1.5, 1.5),
    "eta_f": (-5.0, 5.0),
    "eta_a": (-8.0, 4.0),
    "delta_e_deg": (-6.0, 15.0),
    "phi": (0.0, 0.45),
}
"""States around the aeroelastic transient of ``ptsmc_plus`` from M 9 / 22 km (envelope-sweep-plus: on the
direct forces eta_f reaches -6.5 and eta_a -8.1, beyond the default grid's -5 and -8), with the eta axes
ending at the default grid's lower ends."""


@pytest.mark.parametrize("axis", ["eta_f", "eta_a"])
def test_accuracy_beyond_the_eta_axes(axis):
    """The half step of linear extrapolation beyond the default grid's eta axes against the direct forces.

    Two measures (RMS and max in % of each output's scale, as test_accuracy_near_trim): (1) every
    coordinate random, the extrapolated axis in the half step below its first node: RMS within the 1 %
    of the accuracy test (measured 0.06-0.28 %, as inside the axis); (2) the extrapolation alone, every
    other coordinate on a node: max error <= 0.5 % (measured 0.30-0.33 % on drag; 2-3 x the interpolation
    error along the same axis inside it, as the linear continuation of a smooth function over half a step
    does).
    """
    k = AXIS_NAMES.index(axis)
    table = build_table(MODEL, GRIDS["default"].subgrid(**EXTRAPOLATION_BOX), progress=False)
    assert table.grid.start[k] == GRIDS["default"].start[k]  # the subgrid ends where the default grid does
    lo, _ = table.valid_range(k)
    band = (lo, table.grid.start[k])
    rng = np.random.default_rng(20261225)
    pts = _random_coords(rng, EXTRAPOLATION_BOX | {axis: band}, 1000)
    direct, looked_up = [], []
    for p in pts:
        try:
            direct.append(dataclasses.astuple(MODEL.evaluate(*_state(p)))[:6])
        except EnvelopeError:  # a choked state (the box reaches Phi = 0.45 at M 8.5)
            continue
        looked_up.append(dataclasses.astuple(table.lookup(*_state(p)))[:6])
    assert len(direct) > 800
    title = f"\n{axis} extrapolated, all coordinates random"
    rms = _error_table(title, np.array(direct), np.array(looked_up), sign_change_ok=True)
    assert max(rms.values()) <= 1.0, rms
    nodes = [table.grid.nodes(a) for a in AXIS_NAMES]
    direct, looked_up = [], []
    for _ in range(600):
        p = np.array([rng.choice(v) for v in nodes])
        p[k] = rng.uniform(*band)
        try:
            direct.append(dataclasses.astuple(MODEL.evaluate(*_state(p)))[:6])
        except EnvelopeError:
            continue
        looked_up.append(dataclasses.astuple(table.lookup(*_state(p)))[:6])
    direct, looked_up = np.array(direct), np.array(looked_up)
    scales, _ = _output_scales(direct, sign_change_ok=True)
    worst = 100.0 * np.abs(looked_up - direct).max(axis=0) / scales
    print(f"{axis} extrapolation alone, max % of scale:", np.round(worst, 3))
    assert worst.max() <= 0.5, worst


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
    assert coarse.eta_extrapolation == ETA_EXTRAPOLATION_STEPS == 0.5
    # the eta axes accept half a step beyond their nodes (linear extrapolation), the others end at them
    f_lo = -5.0 - 0.5 * coarse.grid.step[3]
    a_hi = 16.0 + 0.5 * coarse.grid.step[4]
    cases = {
        0: (45_000.0, "altitude_m", "[14000, 38000]"),
        1: (12.0 * a, "mach", "[4, 11]"),
        2: (12.0 * DEG, "alpha_deg", "[-3, 9]"),
        3: (f_lo - 0.01, "eta_f", f"[{f_lo:g}, {25.0 + 0.5 * coarse.grid.step[3]:g}]"),
        4: (a_hi + 0.01, "eta_a", f"[{-8.0 - 0.5 * coarse.grid.step[4]:g}, {a_hi:g}]"),
        5: (-31.0 * DEG, "delta_e_deg", "[-30, 30]"),
        6: (0.7, "phi", "[0, 0.6]"),
    }
    for k, (value, axis, rng) in cases.items():
        state = list(base)
        state[k] = value
        with pytest.raises(EnvelopeError, match=axis) as info:
            coarse.lookup(*state)
        assert rng in str(info.value)
        assert list(info.value.detail()["valid_range"]) == list(coarse.valid_range(k))
        if k in (3, 4):
            assert "extrapolated linearly by 0.5 step" in str(info.value)
            assert coarse.valid_range(k) != (coarse.grid.start[k], coarse.grid.stop[k])
        else:
            assert coarse.valid_range(k) == (coarse.grid.start[k], coarse.grid.stop[k])
    # at the edge (within 1e-9 of a step) is in range, on the eta axes at the end of the band too
    coarse.lookup(38_000.0 * (1 + 1e-15), 8.0 * us1976_kernel(38_000.0)[3], *base[2:])
    coarse.lookup(*base[:3], f_lo * (1 + 1e-15), a_hi * (1 + 1e-15), *base[5:])
    # without extrapolation the eta axes end at their nodes
    plain = ForceTable(coarse.grid, coarse.data, coarse.status, choke=coarse.choke, eta_extrapolation=0.0)
    with pytest.raises(EnvelopeError, match="does not extrapolate"):
        plain.lookup(*base[:3], -5.01, *base[4:])
    for bad in (-0.1, 1.5, math.nan):
        with pytest.raises(ConfigError, match="eta_extrapolation"):
            ForceTable(coarse.grid, coarse.data, coarse.status, choke=coarse.choke, eta_extrapolation=bad)


def test_clip_policy_returns_edge_value(coarse):
    a = us1976_kernel(38_000.0)[3]
    edge = coarse.lookup(38_000.0, 8.0 * a, 3.0 * DEG, 6.0, 2.0, 10.0 * DEG, 0.2)
    clipped = coarse.lookup(45_000.0, 8.0 * us1976_kernel(45_000.0)[3], 3.0 * DEG, 6.0, 2.0, 10.0 * DEG, 0.2,
                            policy="clip")  # fmt: skip
    assert clipped == edge
    hi_alpha = coarse.lookup(38_000.0, 8.0 * a, 9.0 * DEG, 6.0, 2.0, 10.0 * DEG, 0.2)
    assert coarse.lookup(38_000.0, 8.0 * a, 25.0 * DEG, 6.0, 2.0, 10.0 * DEG, 0.2, policy="clip") == hi_alpha
    assert coarse.phi_choke(38_000.0, 8.0 * a, 25.0 * DEG, 6.0, policy="clip") == coarse.phi_choke(
        38_000.0, 8.0 * a, 9.0 * DEG, 6.0
    )
    with pytest.raises(ConfigError, match="policy"):
        coarse.lookup(38_000.0, 8.0 * a, 3.0 * DEG, policy="extrapolate")


def test_choked_state_raises_thermal_choking_with_the_limit(coarse):
    choked = np.flatnonzero(coarse.status == CHOKED)
    assert choked.size > 0  # low Mach, high phi
    idx = np.unravel_index(choked[0], coarse.grid.shape)
    coords = np.array([coarse.grid.nodes(a)[i] for a, i in zip(AXIS_NAMES, idx, strict=True)])
    assert np.isfinite(coarse.data[choked]).all()  # values beyond the limit, for the cells that straddle it
    limit = coarse.phi_choke(*_state(coords)[:4])
    assert coords[6] >= limit
    with pytest.raises(
        ThermalChokingError, match=rf"phi={coords[6]:.6g} is at or above .* phi_choke={limit:.6g}"
    ):
        coarse.lookup(*_state(coords))
    coords[6] = limit - 1e-6  # just below: a finite lookup in a cell with the choked node as a corner
    assert _kernel(coarse, coords)[6] == OK
    coords[6] = limit + 1e-6
    assert _kernel(coarse, coords)[6] == CHOKED


def test_detached_nodes_stay_nan_with_their_status(coarse):
    detached = np.flatnonzero(coarse.status == DETACHED)
    assert detached.size > 0  # M 4, alpha 9 deg, delta_e 30 deg: the elevator shock detaches
    assert np.isnan(coarse.data[detached]).all()
    idx = np.unravel_index(detached[0], coarse.grid.shape)
    coords = np.array([coarse.grid.nodes(a)[i] for a, i in zip(AXIS_NAMES, idx, strict=True)])
    coords[6] = 0.0
    with pytest.raises(DetachedShockError, match="detached shock at"):
        coarse.lookup(*_state(coords))


def test_non_finite_input(coarse):
    for k in range(7):
        state = [26_000.0, 2400.0, 0.05, 6.0, 2.0, 0.2, 0.2]
        state[k] = math.nan if k % 2 else math.inf
        with pytest.raises(NonFiniteInputError):
            coarse.lookup(*state)


# --- grid ---------------------------------------------------------------------------------------------
def test_builtin_grids_cover_envelope():
    """The flight envelope of issue 13 (h 15-38 km: trims end at 35 km; M 4.5-11) and the states the built-in
    scenarios visit on direct forces, with room: fig3 with negative steps reaches eta_a = 8.9 (the former
    axis ended at 8), eta_f = 12.3 and 20.1 km; fig2b delta_e = 19 deg; Phi 0..0.55 (actuator)."""
    for name in ("default", "coarse"):
        g = TableGrid.builtin(name)
        lo, hi = dict(zip(AXIS_NAMES, g.start, strict=True)), dict(zip(AXIS_NAMES, g.stop, strict=True))
        assert lo["mach"] <= 4.5 and hi["mach"] >= 11
        assert lo["altitude_m"] <= 15e3 and hi["altitude_m"] >= 38e3  # rigid trims end at 35 km
        assert lo["alpha_deg"] <= -3 and hi["alpha_deg"] >= 9  # trims: -1.8 (M 11 / 15 km) to ~5 deg
        assert lo["delta_e_deg"] <= -30 and hi["delta_e_deg"] >= 30
        assert lo["phi"] <= 0 and hi["phi"] >= 0.6
        assert lo["eta_f"] <= -5 and hi["eta_f"] >= 2 * 12.3
        assert hi["eta_a"] - lo["eta_a"] >= 2 * 12.0 and lo["eta_a"] <= -8 and hi["eta_a"] >= 1.5 * 8.9
    # size: <= 7.5 M nodes keeps the cache (float32 netCDF + float64 raw copy, ~63 bytes per node) < 500 MB
    assert 1e6 <= GRIDS["default"].n_nodes <= 7.5e6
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
    assert loaded.attrs["schema_version"] == "2"
    np.testing.assert_array_equal(loaded.choke, coarse.choke)
    assert loaded.choke.dtype == np.float64 and loaded.choke.shape == (math.prod(coarse.grid.n[:4]),)
    assert loaded.attrs["source"] == "ahv first-principles model"
    assert loaded.attrs["vehicle_hash"] == MODEL.vehicle.hash()
    assert Vehicle.from_dict(tomllib.loads(loaded.attrs["vehicle_toml"])) == MODEL.vehicle
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        for a in AXIS_NAMES:
            assert ds[a].attrs["units"] == AXIS_UNITS[a]
        for v in OUTPUT_VARIABLES:
            assert ds[v].attrs["units"] == OUTPUT_UNITS[v]
            assert ds[v].dtype == np.float32  # built tables: float32 values, stored without loss
        assert ds["phi_choke"].dims == CHOKE_AXES == ("altitude_m", "mach", "alpha_deg", "eta_f")
        assert ds["phi_choke"].attrs["units"] == "1"
    info = loaded.info()
    assert info["phi_choke"]["stored"] and 0.1 < info["phi_choke"]["min"] < info["phi_choke"]["max"] < 3.0
    assert info["n_nodes"] == coarse.grid.n_nodes
    assert info["file_size_bytes"] == path.stat().st_size
    assert 0.0 < info["nan_fraction"] < 0.5
    assert info["axes"]["mach"] == {"start": 4.0, "stop": 11.0, "step": 3.5, "n": 3, "units": "1"}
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
        (lambda ds: ds.assign_attrs(schema_version="3"), "schema_version"),
        (lambda ds: ds.isel(eta_a=0, drop=True), "eta_a"),
        (lambda ds: ds.drop_vars("phi_choke"), "missing data variable 'phi_choke'"),
        (lambda ds: ds.assign(phi_choke=ds.phi_choke.assign_attrs(units="kg/s")), "'phi_choke' has units"),
        (lambda ds: ds.assign(phi_choke=ds.phi_choke.isel(eta_f=0, drop=True)), "'phi_choke' has dimensions"),
        (lambda ds: ds.assign(phi_choke=-ds.phi_choke), "'phi_choke' has negative values"),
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
    ds.attrs = {"schema_version": "2", "source": "my CFD"}
    path = tmp_path / "user.nc"
    _write(ds, path)
    user = load_table(path)
    assert user.attrs["source"] == "my CFD"
    np.testing.assert_allclose(user.data, coarse.data, rtol=1e-6)
    np.testing.assert_allclose(user.choke, coarse.choke, rtol=1e-6)
    np.testing.assert_array_equal(user.status == CHOKED, np.isnan(coarse.data).any(axis=1))


def test_float64_values_are_saved_as_float64(coarse, tmp_path):
    table = ForceTable(
        coarse.grid, coarse.data * (1.0 + 1e-12), coarse.status, coarse.attrs, choke=coarse.choke
    )
    path = table.save(tmp_path / "f64.nc")
    with xr.open_dataset(path, engine="h5netcdf") as ds:
        assert ds["lift_N_per_m"].dtype == np.float64
    np.testing.assert_array_equal(load_table(path).data, table.data)


def test_schema_1_file_loads_with_a_warning_and_chokes_as_before(coarse, tmp_path):
    """A file of the earlier schema (no phi_choke; the choked nodes NaN, as that build stored them) still
    loads: it warns once, and a cell with a NaN corner of non-zero weight is refused as choked (so states
    below the limit in a straddling cell are refused, as they were), while a schema-2 table accepts them."""
    data = coarse.data.copy()
    data[coarse.status != OK] = np.nan
    old = ForceTable(coarse.grid, data, coarse.status, coarse.attrs)
    assert old.attrs["schema_version"] == "1" and old.choke.size == 0
    ds = old.to_xarray()
    assert "phi_choke" not in ds
    path = tmp_path / "schema1.nc"
    _write(ds, path)
    with pytest.warns(TableSchemaWarning, match=r"schema_version '1' \(no 'phi_choke' variable\)") as record:
        table = load_table(path)
    assert len(record) == 1 and str(path) in str(record[0].message)
    assert table.choke.size == 0 and table.attrs["schema_version"] == "1"
    np.testing.assert_array_equal(table.data, data)
    with pytest.raises(ConfigError, match="stores no thermal-choking limit"):
        table.phi_choke(26_000.0, 2400.0, 0.05, 4.0)
    # a state just below the limit, in a cell whose upper phi corner is choked
    choked = np.flatnonzero(coarse.status == CHOKED)
    idx = np.unravel_index(choked[0], coarse.grid.shape)
    coords = np.array([coarse.grid.nodes(a)[i] for a, i in zip(AXIS_NAMES, idx, strict=True)])
    coords[6] = coarse.phi_choke(*_state(coords)[:4]) - 1e-3
    assert coords[6] > coarse.grid.nodes("phi")[idx[6] - 1]
    assert _kernel(table, coords)[6] == CHOKED
    assert _kernel(coarse, coords)[6] == OK
    with pytest.raises(ThermalChokingError, match="stores no choking limit"):
        table.lookup(*_state(coords))
    choke_kernel = choke_lookup_kernel(*_state(coords)[:4], table.kernel_arrays)
    assert math.isnan(choke_kernel[0]) and choke_kernel[1] == NO_SOLUTION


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
    assert np.isnan(table.data[(table.status != OK) & (table.status != CHOKED)]).all()
    assert np.isfinite(table.data[(table.status == OK) | (table.status == CHOKED)]).all()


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
    def total(h, v, tab):
        return table_lookup_kernel(h, v, 0.05, 6.0, 2.0, 0.2, 0.2, tab)

    v = 8.0 * us1976_kernel(26_000.0)[3]
    from_compiled = total(26_000.0, v, coarse.kernel_arrays)
    direct = table_lookup_kernel(26_000.0, v, 0.05, 6.0, 2.0, 0.2, 0.2, coarse.kernel_arrays, POLICY_ERROR)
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
        assert sliced.phi_choke(*args[:4]) == pytest.approx(table.phi_choke(*args[:4]), rel=1e-12)


def test_design_lookup_equals_four_lookups_at_eta_zero(coarse):
    """The controller's fused design lookup (one locate, rows (de, phi), (0, phi), (de, 0), (0, 0) of
    L, D, M, T at eta = 0) equals four separate lookups, on the full table and on its eta = 0 slice, without
    and with a design corner cache (each state twice and then nearby: cache hits after cell changes)."""
    from ahv.table import design_lookup_kernel, new_design_cache

    rng = np.random.default_rng(11)
    g = coarse.grid
    out, out_c = np.empty((4, 4)), np.empty((4, 4))
    checked = 0
    for table in (coarse, coarse.rigid_slice()):
        cache = new_design_cache()
        for _ in range(150):
            h = rng.uniform(25_000.0, 30_000.0)
            v = rng.uniform(6.5, 9.5) * us1976_kernel(h)[3]
            alpha, de = np.radians(rng.uniform(-2.0, 6.0)), np.radians(rng.uniform(-20.0, 20.0))
            phi = rng.uniform(g.start[6], 0.5)
            for dh in (0.0, 0.0, 1.0):
                st = design_lookup_kernel(h + dh, v, alpha, de, phi, table.kernel_arrays, POLICY_ERROR, out)
                st_c = design_lookup_kernel(
                    h + dh, v, alpha, de, phi, table.kernel_arrays, POLICY_ERROR, out_c, cache
                )
                refs = [
                    table_lookup_kernel(h + dh, v, alpha, 0.0, 0.0, d, p, table.kernel_arrays, POLICY_ERROR)
                    for d, p in ((de, phi), (0.0, phi), (de, 0.0), (0.0, 0.0))
                ]
                bad = [r[-1] for r in refs if r[-1] != OK]
                if bad:
                    assert st == st_c == bad[0]
                    continue
                assert st == st_c == OK
                ref = np.array([r[:4] for r in refs])
                np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-9)
                np.testing.assert_allclose(out_c, ref, rtol=1e-12, atol=1e-9)
                checked += 1
    assert checked > 600
    v = 8.0 * us1976_kernel(26_000.0)[3]
    assert design_lookup_kernel(26_000.0, v, np.nan, 0.1, 0.2, coarse.kernel_arrays, 0, out) != OK
    assert design_lookup_kernel(90_000.0, v, 0.01, 0.1, 0.2, coarse.kernel_arrays, 0, out) != OK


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
        plain = table_lookup_kernel(*_state(c), coarse.kernel_arrays, POLICY_ERROR)
        cached = table_lookup_kernel(*_state(c), coarse.kernel_arrays, POLICY_ERROR, cache)
        assert cached[6] == plain[6]
        seen.add(plain[6])
        if plain[6] == OK:
            np.testing.assert_allclose(cached[:6], plain[:6], rtol=1e-13, atol=1e-9)
    assert {OK, CHOKED} <= seen and len(seen) >= 3
