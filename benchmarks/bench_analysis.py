"""Trim and modal-analysis timings: one warm trim, and paper Tables 1 + 2 together (M 8 / 26 km).

Prints one JSON line. Table 1 here: rigid and flexible trims at M 8 / 26 km and M 6.5 / 24 km; Table 2:
trim + linearise + labelled modes of the rigid, weak and strong models at M 8 / 26 km. Warm: each is run once
first so that numba compilation is excluded. Targets (issue): trim <= 20 ms, Tables 1 + 2 <= 2 s.

    .venv/bin/python benchmarks/bench_analysis.py
"""

from __future__ import annotations

import json
import time

from ahv.analysis.linearize import linearize
from ahv.analysis.modes import modes
from ahv.analysis.trim import trim
from ahv.dynamics import DynamicModel

CONDITIONS = ((8.0, 26_000.0), (6.5, 24_000.0))


def tables() -> None:
    for mach, h in CONDITIONS:  # Table 1
        trim(DynamicModel("rigid"), mach, h)
        trim(DynamicModel("weak"), mach, h)
    for kind in ("rigid", "weak", "strong"):  # Table 2
        dyn = DynamicModel(kind)
        modes(linearize(dyn, trim(dyn, 8.0, 26_000.0)))


def best_of(fn, repeat: int = 5) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> dict:
    tables()  # warm-up (compilation)
    result = {}
    for kind in ("rigid", "weak", "strong"):
        dyn = DynamicModel(kind)
        result[f"trim_{kind}_ms"] = round(1e3 * best_of(lambda dyn=dyn: trim(dyn, 8.0, 26_000.0)), 2)
    result["tables_1_and_2_s"] = round(best_of(tables, 3), 3)
    result["targets"] = {"trim_ms": 20, "tables_1_and_2_s": 2}
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
