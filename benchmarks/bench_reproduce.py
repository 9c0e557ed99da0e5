"""Wall time of the full ``ahv reproduce`` (the README's main job), warm, as a user runs it.

Runs the command line twice into a temporary directory (``python -m ahv reproduce --out DIR``): the first
run warms numba's cache and the force-table cache (it builds the table if there is none), the second is
timed. Also times one ``--quick`` run (warm). Prints one JSON line. Target (issue): full run <= 60 s warm
on the 2-core machine.

    .venv/bin/python benchmarks/bench_reproduce.py
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time


def timed(*args: str) -> float:
    """Seconds of one ``python -m ahv reproduce ARGS`` subprocess (raises if it fails)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "ahv", "reproduce", *args], check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> dict:
    with tempfile.TemporaryDirectory(prefix="ahv-bench-reproduce-") as tmp:
        out = os.path.join(tmp, "reproduction")
        first = timed("--out", out)  # warm-up: numba cache, force table (built if missing)
        full = timed("--out", out)
        quick = timed("--quick", "--out", os.path.join(tmp, "quick"))
        with open(os.path.join(out, "summary.json"), encoding="utf-8") as fh:
            summary = json.load(fh)
    result = {
        "reproduce_full_warm_s": round(full, 2),
        "reproduce_quick_warm_s": round(quick, 2),
        "first_run_s": round(first, 2),
        "tasks_s": {t["name"]: round(t["seconds"], 2) for t in summary["tasks"]},
        "cpu_count": os.cpu_count(),
        "target_full_warm_s": 60,
    }
    print(json.dumps(result))
    return result


if __name__ == "__main__":
    main()
