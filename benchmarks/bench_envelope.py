"""Wall time of ``ahv envelope`` on an 8 (Mach) x 6 (altitude) grid, rigid, direct forces, warm.

Runs ``python -m ahv envelope --mach 5:10:8 --altitude-m 20000:35000:6 --out DIR`` as a user does (trims,
linearisations, envelope.nc / .csv / .png): once to warm numba's cache, then ``REPEAT`` timed runs (the
median and the best are reported). Also times the library call :func:`ahv.analysis.envelope` on the same
grid in a warm process (no files, no interpreter start-up), and the report's map (flexible, 11 x 8, no
linearisation). Prints one JSON line. Target (issue 13): the command <= 5 s warm on the 2-core machine.

    .venv/bin/python benchmarks/bench_envelope.py
"""

from __future__ import annotations

import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

REPEAT = 5
GRID = ("--mach", "5:10:8", "--altitude-m", "20000:35000:6")


def timed_cli(out: str) -> tuple[float, float]:
    """(wall, CPU) seconds of one ``python -m ahv envelope`` subprocess on :data:`GRID` (raises if it fails).

    The CPU time (user + system of the child) is about what the wall time is on an idle machine for this
    single-threaded command; on a shared machine the wall time also holds the waits for a core.
    """
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    cmd = [sys.executable, "-m", "ahv", "envelope", *GRID, "--out", out]
    subprocess.run(cmd, check=True, capture_output=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def best_of(fn, repeat: int = 3) -> float:
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def main() -> dict:
    from ahv.analysis.envelope import envelope

    with tempfile.TemporaryDirectory(prefix="ahv-bench-envelope-") as tmp:
        timed_cli(tmp)  # warm-up: numba cache
        runs = [timed_cli(tmp) for _ in range(REPEAT)]
    walls, cpus = [r[0] for r in runs], [r[1] for r in runs]
    mach, alt = np.linspace(5.0, 10.0, 8), np.linspace(20_000.0, 35_000.0, 6)
    envelope(mach[:1], alt[:1])  # warm-up (compilation / cache load)
    library = best_of(lambda: envelope(mach, alt))
    report_map = best_of(
        lambda: envelope(np.linspace(5, 10, 11), np.linspace(20e3, 34e3, 8), model="flexible", linear=False)
    )
    result = {
        "envelope_cli_8x6_rigid_median_s": round(statistics.median(walls), 2),
        "envelope_cli_8x6_rigid_best_s": round(min(walls), 2),
        "envelope_cli_runs_s": [round(r, 2) for r in walls],
        "envelope_cli_cpu_median_s": round(statistics.median(cpus), 2),
        "envelope_library_8x6_rigid_s": round(library, 3),
        "report_map_11x8_flexible_no_linearisation_s": round(report_map, 3),
        "cpu_count": os.cpu_count(),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "target_cli_s": 5,
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
