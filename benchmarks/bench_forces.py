"""Direct force model vs 7-D table lookup, per call from compiled code, and the default table's build time.

Both kernels are called N times inside one njit loop over varying near-trim states (M 7.5-8.5, h 25-27 km,
alpha 1-5 deg, eta_f 0-8, eta_a 0-4, delta_e 6-14 deg, phi 0.2-0.35; every coordinate changes on every
call, with different periods, so nothing is hoisted and the table cell changes), after a warm-up call that
compiles them; the best of 3 loop wall times / N is the per-call cost. The same loop times the
controller's rigid design model (paper Eq. 43: L, D, M, T at (delta_e, Phi), (0, Phi), (delta_e, 0), (0, 0),
eta = 0, q = 0.01 rad/s) as one design_forces_kernel call and as the four forces_rates_kernel calls it
replaces. The build is timed after a warm-up build of the coarse grid (so numba compilation / cache loading
is excluded); the cache size is that of the files cached_table writes (the netCDF file and the raw copies),
saved to a temporary directory. Prints one JSON line. Not a pass/fail test: machines here are shared.

``--lookup`` times only the lookups, on the cached default table (no build): the uncached lookup and the
choking limit as above, and the cached lookup of an integrator (``new_corner_cache``; the state moves by a
1-ms step of fig3's flight, so the cell repeats), for comparisons between trees
(``benchmarks/compare_trees.py REV benchmarks/bench_forces.py --lookup --script-from current``).

``--choke-fill`` instead compares the ways of filling the choked nodes (ahv.table.build ``FILL_*``) on a
table with the default grid's steps over M 4.6-7.4, 20-30 km: RMS and max error of each output (in % of
its scale, as tests/test_table.py) on 4000 states within 0.1 of the choking limit, of which those below
it are compared (``fills``: ``finite_below_limit``, ``rms_percent``, ``max_percent``,
``rms_percent_within_0.02``), the same errors on 2000 states at least 0.1 below the limit with the chosen
fill (``rms_percent_far_below_limit``, in the scales of the first sample), and the error of the interpolated
limit (``phi_choke_max_abs_error``).

    .venv/bin/python benchmarks/bench_forces.py [N]
    .venv/bin/python benchmarks/bench_forces.py --lookup
    .venv/bin/python benchmarks/bench_forces.py --choke-fill
"""

from __future__ import annotations

import json
import sys
import tempfile
import time
from pathlib import Path

import numba
import numpy as np

from ahv.atmosphere import us1976_kernel
from ahv.forces.model import (
    ForceModel,
    choking_limit_kernel,
    design_forces_kernel,
    forces_kernel,
    forces_rates_kernel,
)
from ahv.table import GRIDS, POLICY_ERROR, build_table, choke_lookup_kernel, table_lookup_kernel
from ahv.table.grid import AXIS_NAMES
from ahv.units import DEG


@numba.njit
def _state(i):
    h = 25_000.0 + 2_000.0 * (i % 1009) / 1009.0
    mach = 7.5 + (i % 997) / 997.0
    alpha = (1.0 + 4.0 * (i % 991) / 991.0) * DEG
    eta_f = 8.0 * (i % 983) / 983.0
    eta_a = 4.0 * (i % 977) / 977.0
    delta_e = (6.0 + 8.0 * (i % 971) / 971.0) * DEG
    phi = 0.2 + 0.15 * (i % 967) / 967.0
    return h, mach * us1976_kernel(h)[3], alpha, eta_f, eta_a, delta_e, phi


@numba.njit
def _direct(n, p):
    no_diag = np.empty(0)
    acc = 0.0
    bad = 0
    for i in range(n):
        h, v, alpha, eta_f, eta_a, delta_e, phi = _state(i)
        r = forces_kernel(h, v, alpha, eta_f, eta_a, delta_e, phi, p, no_diag)
        acc += r[0] + r[3]
        bad += r[6] != 0
    return acc, bad


@numba.njit
def _design(n, p):
    out = np.empty((4, 4))
    acc = 0.0
    bad = 0
    for i in range(n):
        h, v, alpha, _, _, delta_e, phi = _state(i)
        st = design_forces_kernel(h, v, alpha, delta_e, phi, 0.01, p, out)
        acc += out[0, 0] + out[3, 3]
        bad += st != 0
    return acc, bad


@numba.njit
def _design_four_direct(n, p):
    no_diag = np.empty(0)
    acc = 0.0
    bad = 0
    for i in range(n):
        h, v, alpha, _, _, delta_e, phi = _state(i)
        for k in range(4):
            de_k = delta_e if k == 0 or k == 2 else 0.0
            phi_k = phi if k < 2 else 0.0
            r = forces_rates_kernel(h, v, alpha, 0.0, 0.0, de_k, phi_k, 0.01, 0.0, 0.0, p, no_diag)
            acc += r[0] + r[3]
            bad += r[6] != 0
    return acc, bad


@numba.njit
def _lookup(n, tab):
    acc = 0.0
    bad = 0
    for i in range(n):
        h, v, alpha, eta_f, eta_a, delta_e, phi = _state(i)
        state = (h, v, alpha, eta_f, eta_a, delta_e, phi)
        r = table_lookup_kernel(*state, tab, POLICY_ERROR)
        acc += r[0] + r[3]
        bad += r[6] != 0
    return acc, bad


@numba.njit
def _lookup_cached(n, tab, cache):
    acc = 0.0
    bad = 0
    for i in range(n):  # a 1-ms step of a climb at M 8: the state moves slowly, the cell mostly repeats
        s = (i % 100_000) * 1e-3
        h, v = 26_000.0 + 60.0 * s, 2_400.0 + 0.5 * s
        alpha, eta_f, eta_a = (3.0 + 0.01 * s) * DEG, 4.0 + 0.02 * s, 2.0 + 0.01 * s
        delta_e, phi = (10.0 + 0.02 * s) * DEG, 0.25 + 0.001 * s
        r = table_lookup_kernel(h, v, alpha, eta_f, eta_a, delta_e, phi, tab, POLICY_ERROR, cache)
        acc += r[0] + r[3]
        bad += r[6] != 0
    return acc, bad


@numba.njit
def _choke_lookup(n, tab):
    acc = 0.0
    bad = 0
    for i in range(n):
        h, v, alpha, eta_f, _, _, _ = _state(i)
        r = choke_lookup_kernel(h, v, alpha, eta_f, tab, POLICY_ERROR)
        acc += r[0]
        bad += r[1] != 0
    return acc, bad


@numba.njit
def _states_only(n):
    acc = 0.0
    for i in range(n):
        acc += _state(i)[1]
    return acc


def _best_ns(fn, n, *args, repeat=3):
    fn(10, *args)  # compile / warm up
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        result = fn(n, *args)
        best = min(best, time.perf_counter() - t0)
    return best / n * 1e9, result


def main(n: int = 200_000) -> dict:
    model = ForceModel()
    build_table(model, "coarse", progress=False)  # compile or load the parallel build kernel
    t0 = time.perf_counter()
    table = build_table(model, "default", progress=False)
    build_s = time.perf_counter() - t0

    state_ns, _ = _best_ns(_states_only, n)
    direct_ns, (_, bad_direct) = _best_ns(_direct, n, model.params)
    design_ns, (_, bad_design) = _best_ns(_design, n, model.params)
    four_ns, _ = _best_ns(_design_four_direct, n // 4, model.params)
    lookup_ns, (_, bad_lookup) = _best_ns(_lookup, n, table.kernel_arrays)
    choke_ns, (_, bad_choke) = _best_ns(_choke_lookup, n, table.kernel_arrays)
    with tempfile.TemporaryDirectory() as tmp:
        from ahv.table.cache import _save_fast

        t0 = time.perf_counter()
        path = table.save(Path(tmp) / "default.nc")
        _save_fast(table, path.with_suffix(".npy"))
        save_s = time.perf_counter() - t0
        cache_mb = sum(f.stat().st_size for f in Path(tmp).iterdir()) / 1e6
    out = {
        "n_calls": n,
        "direct_ns_per_call": round(direct_ns, 1),
        "design_ns_per_call": round(design_ns, 1),
        "design_as_four_direct_calls_ns": round(four_ns, 1),
        "lookup_ns_per_call": round(lookup_ns, 1),
        "choke_lookup_ns_per_call": round(choke_ns, 1),
        "state_generation_ns_per_call": round(state_ns, 1),
        "ratio_direct_over_lookup": round(direct_ns / lookup_ns, 2),
        "non_ok_calls": {
            "direct": int(bad_direct),
            "lookup": int(bad_lookup),
            "design": int(bad_design),
            "choke_lookup": int(bad_choke),
        },
        "default_build_s": round(build_s, 2),
        "default_save_s": round(save_s, 2),
        "default_nodes": table.grid.n_nodes,
        "default_data_MB": round(table.data.nbytes / 1e6, 1),
        "default_cache_MB": round(cache_mb, 1),
        "numba_threads": numba.get_num_threads(),
        "targets": {
            "direct_ns_per_call": 1400,
            "design_ns_per_call": 2500,
            "lookup_ns_per_call": 1000,
            "default_build_s": 60,
            "default_cache_MB": 500,
        },
    }
    print(json.dumps(out))
    return out


def lookup_only(n: int = 200_000) -> dict:
    """The lookup costs on the cached default table (module docstring, ``--lookup``)."""
    from ahv.table import cached_table, new_corner_cache

    table = cached_table(ForceModel(), progress=False)
    tab = table.kernel_arrays
    lookup_ns, (_, bad_lookup) = _best_ns(_lookup, n, tab, repeat=5)
    cached_ns, (_, bad_cached) = _best_ns(_lookup_cached, n, tab, new_corner_cache(), repeat=5)
    choke_ns, (_, bad_choke) = _best_ns(_choke_lookup, n, tab, repeat=5)
    out = {
        "n_calls": n,
        "lookup_ns_per_call": round(lookup_ns, 1),
        "cached_lookup_ns_per_call": round(cached_ns, 1),
        "choke_lookup_ns_per_call": round(choke_ns, 1),
        "non_ok_calls": int(bad_lookup + bad_cached + bad_choke),
    }
    print(json.dumps(out))
    return out


CHOKE_BOX = {
    "altitude_m": (20e3, 30e3),
    "mach": (4.6, 7.4),
    "alpha_deg": (0.0, 6.0),
    "eta_f": (0.0, 10.0),
    "eta_a": (0.0, 8.0),
    "delta_e_deg": (5.0, 20.0),
}


def choke_fill(n: int = 4000) -> dict:
    """Table vs direct near the choking limit for each fill of the choked nodes (module docstring)."""
    from ahv.table import build as table_build

    model = ForceModel()
    no_diag = np.empty(0)
    rng = np.random.default_rng(5)
    rows = []
    while len(rows) < n:
        c = [rng.uniform(*CHOKE_BOX[a]) for a in AXIS_NAMES[:6]]
        h, v = c[0], c[1] * us1976_kernel(c[0])[3]
        limit, st = choking_limit_kernel(h, v, c[2] * DEG, c[3], model.params)
        phi = limit + rng.uniform(-0.1, 0.1)
        if st == 0 and 0.0 <= phi <= 0.6:
            rows.append((h, v, c[2] * DEG, c[3], c[4], c[5] * DEG, phi, limit))
    states = np.array(rows)
    direct = np.array([forces_kernel(*s[:7], model.params, no_diag) for s in states])
    below = direct[:, 6] == 0
    scale = np.abs(direct[below, :6]).max(axis=0)
    for j in range(6):  # ptp for the moment and any output that changes sign
        f = direct[below, j]
        if j == 2 or not (f.min() > 0.0 or f.max() < 0.0):
            scale[j] = np.ptp(f)
    grid = GRIDS["default"].subgrid(**CHOKE_BOX, phi=(0.0, 0.6))
    out: dict = {"states": n, "below_limit": int(below.sum()), "outputs": OUTPUTS, "fills": {}}
    fills = {
        "limit_secant": table_build.FILL_LIMIT_SECANT,
        "node_extrapolation": table_build.FILL_NODE_EXTRAPOLATION,
        "limit_value": table_build.FILL_LIMIT_VALUE,
        "none_nan": table_build.FILL_NONE,
    }
    for name, fill in fills.items():
        table = table_build._build(model, grid, False, "bench", fill)
        arrays = table.kernel_arrays
        looked_up = np.array([table_lookup_kernel(*s[:7], arrays, POLICY_ERROR) for s in states])
        ok = below & (looked_up[:, 6] == 0)
        err = (looked_up[ok, :6] - direct[ok, :6]) / scale * 100.0
        near = (states[ok, 6] - states[ok, 7]) > -0.02
        out["fills"][name] = {
            "finite_below_limit": int(ok.sum()),
            "rms_percent": [round(float(x), 3) for x in np.sqrt((err**2).mean(axis=0))],
            "max_percent": [round(float(x), 3) for x in np.abs(err).max(axis=0)],
            "rms_percent_within_0.02": [round(float(x), 3) for x in np.sqrt((err[near] ** 2).mean(axis=0))]
            if near.any()
            else None,
        }
    # for comparison: states of the same box at least 0.1 below the limit, on the chosen fill's table
    far = []
    while len(far) < n // 2:
        c = [rng.uniform(*CHOKE_BOX[a]) for a in AXIS_NAMES[:6]]
        h, v = c[0], c[1] * us1976_kernel(c[0])[3]
        limit, st = choking_limit_kernel(h, v, c[2] * DEG, c[3], model.params)
        if st == 0 and limit - 0.1 > 0.0:
            far.append((h, v, c[2] * DEG, c[3], c[4], c[5] * DEG, rng.uniform(0.0, min(limit - 0.1, 0.6))))
    far_direct = np.array([forces_kernel(*s, model.params, no_diag) for s in far])
    secant = table_build._build(model, grid, False, "bench", table_build.FILL_LIMIT_SECANT)
    far_table = np.array([table_lookup_kernel(*s, secant.kernel_arrays, POLICY_ERROR) for s in far])
    ok = (far_direct[:, 6] == 0) & (far_table[:, 6] == 0)
    err = (far_table[ok, :6] - far_direct[ok, :6]) / scale * 100.0
    out["far_below_states"] = int(ok.sum())
    out["rms_percent_far_below_limit"] = [round(float(x), 3) for x in np.sqrt((err**2).mean(axis=0))]
    limits = np.array([choke_lookup_kernel(*s[:4], arrays, POLICY_ERROR)[0] for s in states])
    out["phi_choke_max_abs_error"] = round(float(np.abs(limits - states[:, 7]).max()), 5)
    print(json.dumps(out))
    return out


OUTPUTS = ["lift", "drag", "moment", "thrust", "N_f", "N_a"]


if __name__ == "__main__":
    if "--choke-fill" in sys.argv[1:]:
        choke_fill()
    elif "--lookup" in sys.argv[1:]:
        lookup_only()
    else:
        main(int(sys.argv[1]) if len(sys.argv) > 1 else 200_000)
