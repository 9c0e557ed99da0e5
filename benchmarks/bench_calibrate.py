"""Timing of the chen2020-matched fit from the defaults (``ahv calibrate chen2020``), on one core.

Prints one JSON line: the fit's wall time (6 starts, as the shipped targets file), its number of model
evaluations, the cost before / after and the targets within tolerance. Warm: one evaluation of every target
first, so that numba compilation (or loading the cached kernels) is excluded. Target (issue 16): <= 60 s.
Pin it to one core with ``taskset -c 0`` (numba's threads are not used by the trims and linearisations).

    NUMBA_NUM_THREADS=1 taskset -c 0 .venv/bin/python benchmarks/bench_calibrate.py
"""

from __future__ import annotations

import json
import time

from ahv.analysis.calibrate import calibrate, evaluate_targets, load_targets


def main() -> dict:
    spec = load_targets("chen2020")
    evaluate_targets(spec)  # warm-up (compilation / cached kernels)
    t0 = time.perf_counter()
    r = calibrate(spec)
    seconds = time.perf_counter() - t0
    result = {
        "fit_s": round(seconds, 2),
        "starts": len(r.starts),
        "evaluations": r.nfev,
        "ms_per_evaluation": round(1e3 * seconds / max(r.nfev, 1), 1),
        "cost_before": round(r.cost_before, 3),
        "cost_after": round(r.cost_after, 3),
        "within_after": f"{r.n_within[1]} of {len(r.after)}",
        "targets": {"fit_s": 60},
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
