"""Per-call cost of the atmosphere and gas-dynamics kernels when called from compiled code.

Each kernel is called N times inside one njit loop on varying inputs (so nothing is hoisted), after a
warm-up call that compiles it; the loop's wall time / N is the per-call cost. Prints one JSON line:
``{"kernel": ns_per_call, ..., "targets_ns": {...}}``. Not a pass/fail test: machines here are shared.

    .venv/bin/python benchmarks/bench_kernels.py [N]
"""

from __future__ import annotations

import json
import sys
import time

import numba

from ahv.atmosphere import us1976_kernel
from ahv.gasdynamics import (
    area_ratio_kernel,
    mach_from_area_ratio_kernel,
    mach_from_prandtl_meyer_kernel,
    mach_from_rayleigh_total_temperature_ratio_kernel,
    normal_shock_kernel,
    oblique_shock_kernel,
    prandtl_meyer_kernel,
)


@numba.njit
def _atmosphere(n):
    acc = 0.0
    for i in range(n):
        acc += us1976_kernel(20_000.0 + 15_000.0 * (i % 1000) / 1000.0)[1]
    return acc


@numba.njit
def _oblique(n):
    acc = 0.0
    for i in range(n):
        acc += oblique_shock_kernel(5.0 + 5.0 * (i % 1000) / 1000.0, 0.05 + 0.15 * (i % 997) / 997.0, 1.4)[0]
    return acc


@numba.njit
def _pm(n):
    acc = 0.0
    for i in range(n):
        acc += prandtl_meyer_kernel(1.5 + 10.0 * (i % 1000) / 1000.0, 1.4)[0]
    return acc


@numba.njit
def _pm_inverse(n):
    acc = 0.0
    for i in range(n):
        acc += mach_from_prandtl_meyer_kernel(0.2 + 1.6 * (i % 1000) / 1000.0, 1.4)[0]
    return acc


@numba.njit
def _area_inverse(n):
    acc = 0.0
    for i in range(n):
        acc += mach_from_area_ratio_kernel(1.1 + 50.0 * (i % 1000) / 1000.0, True, 1.4)[0]
    return acc


@numba.njit
def _area(n):
    acc = 0.0
    for i in range(n):
        acc += area_ratio_kernel(1.1 + 8.0 * (i % 1000) / 1000.0, 1.4)[0]
    return acc


@numba.njit
def _normal(n):
    acc = 0.0
    for i in range(n):
        acc += normal_shock_kernel(1.1 + 8.0 * (i % 1000) / 1000.0, 1.4)[0]
    return acc


@numba.njit
def _rayleigh_inverse(n):
    acc = 0.0
    for i in range(n):
        acc += mach_from_rayleigh_total_temperature_ratio_kernel(0.5 + 0.49 * (i % 1000) / 1000.0, True, 1.4)[
            0
        ]
    return acc


BENCHES = {
    "us1976": _atmosphere,
    "oblique_shock": _oblique,
    "prandtl_meyer": _pm,
    "mach_from_prandtl_meyer": _pm_inverse,
    "area_ratio": _area,
    "mach_from_area_ratio": _area_inverse,
    "normal_shock": _normal,
    "mach_from_rayleigh_total_temperature_ratio": _rayleigh_inverse,
}
TARGETS_NS = {"us1976": 500, "oblique_shock": 500, "mach_from_prandtl_meyer": 1000}


def main(n: int = 2_000_000) -> dict:
    result: dict = {}
    for name, loop in BENCHES.items():
        loop(10)  # compile
        best = float("inf")
        for _ in range(3):  # best of 3 against the noise of a shared machine
            t0 = time.perf_counter()
            loop(n)
            best = min(best, time.perf_counter() - t0)
        result[f"{name}_ns_per_call"] = round(best / n * 1e9, 1)
    result["targets_ns"] = TARGETS_NS
    result["calls_per_loop"] = n
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main(int(sys.argv[1]) if len(sys.argv) > 1 else 2_000_000)
