"""Campaign throughput and driver memory: N runs of the fig4 scenario on the local process pool.

Each size runs in a fresh driver process (``--child``), so that its peak resident memory
(``resource.getrusage(RUSAGE_SELF).ru_maxrss`` of the driver; the workers are separate processes) belongs
to that campaign alone (tracemalloc is not used: it slows the driver's own Python code several-fold). The
campaign is the built-in ``fig4-mc`` (fig4: 100 s at 1 kHz on the force table, with 13 dispersions) with
``--runs N``, the default output (11 channels at 10 Hz) and the full summary (statistics, PNGs, HTML).
Prints one JSON line::

    python benchmarks/bench_campaign.py                  # 100 and 1000 runs, 2 workers
    python benchmarks/bench_campaign.py --runs 100 300   # shorter
    python benchmarks/bench_campaign.py --campaign fig4-mc-plus --runs 1000   # ptsmc_plus (150 s runs)

Keys: per size ``runs_<N>`` with ``wall_s`` (driver, end to end), ``runs_phase_s`` (first to last
finished run), ``per_run_worker_s`` (median time of one run inside a worker), ``ideal_s`` (median x N /
workers: the pool's lower bound), ``driver_maxrss_mb`` (peak over the whole campaign, summary and plots
included), ``driver_rss_first_run_mb`` / ``driver_rss_loop_max_mb`` (RSS when the first run arrived, and
the largest while runs arrived), ``netcdf_mb``;
and ``target_s`` (240: the issue's 4 minutes for 1000 runs on 2 cores), ``extrapolated_1000_s`` from the
largest size run, ``maxrss_ratio`` / ``loop_rss_ratio`` (largest over smallest size), ``load_average``
before the run (the machine may be shared). Each finished size is also printed on stderr.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _rss_mb() -> float:
    """Current resident set size of this process [MB] (Linux /proc; 0 elsewhere)."""
    try:
        with open("/proc/self/statm") as fh:
            return int(fh.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return 0.0


class _Clock:
    """Progress reporter: when the first and last runs finished, and the driver's RSS during the run loop."""

    def __init__(self) -> None:
        self.first = self.last = None
        self.rss_first = self.rss_max = 0.0

    def start(self, total, done, failed, executor):
        self.t0 = time.perf_counter()

    def stage(self, text):
        pass

    def advance(self, outcome, passed):
        now = time.perf_counter()
        rss = _rss_mb()
        if self.first is None:
            self.first, self.rss_first = now, rss
        self.last = now
        self.rss_max = max(self.rss_max, rss)

    def finish(self):
        pass


def child(runs: int, workers: int, out: Path, campaign: str = "fig4-mc") -> dict:
    from ahv.campaign import ProcessPoolExecutor, run_campaign

    clock = _Clock()
    t0 = time.perf_counter()
    result = run_campaign(campaign, out, runs=runs, executor=ProcessPoolExecutor(workers), progress=clock)
    wall = time.perf_counter() - t0
    maxrss_kb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    import csv

    with open(out / "timing.csv") as fh:
        per_run = statistics.median(float(r["wall_time_s"]) for r in csv.DictReader(fh))
    return {
        "wall_s": round(wall, 2),
        "runs_phase_s": round(clock.last - clock.t0, 2) if clock.last else None,
        "per_run_worker_s": round(per_run, 3),
        "ideal_s": round(per_run * runs / workers, 1),
        "driver_maxrss_mb": round(maxrss_kb / 1024, 1),
        "driver_rss_first_run_mb": round(clock.rss_first, 1),
        "driver_rss_loop_max_mb": round(clock.rss_max, 1),
        "netcdf_mb": round((out / "campaign.nc").stat().st_size / 2**20, 1),
        "pass_rate": result.pass_rate,
        "status_counts": result.status_counts,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, nargs="+", default=[100, 1000])
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--campaign", default="fig4-mc", help="fig4-mc, or fig4-mc-plus (ptsmc_plus, 150 s runs)"
    )
    parser.add_argument("--child", type=int, help=argparse.SUPPRESS)
    parser.add_argument("--out", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:
        print(json.dumps(child(args.child, args.workers, args.out, args.campaign)))
        return
    report: dict = {
        "benchmark": "campaign",
        "campaign": args.campaign,
        "workers": args.workers,
        "target_s": 240,
    }
    report["load_average"] = [round(x, 2) for x in os.getloadavg()]
    with tempfile.TemporaryDirectory(prefix="ahv-bench-campaign-") as tmp:
        for n in args.runs:
            out = Path(tmp) / f"runs{n}"
            cmd = [
                sys.executable,
                __file__,
                "--child",
                str(n),
                "--workers",
                str(args.workers),
                "--out",
                str(out),
                "--campaign",
                args.campaign,
            ]
            r = subprocess.run(cmd, capture_output=True, text=True, check=True)
            report[f"runs_{n}"] = json.loads(r.stdout.strip().splitlines()[-1])
            print(f"runs={n}: {json.dumps(report[f'runs_{n}'])}", file=sys.stderr, flush=True)
    largest = max(args.runs)
    big = report[f"runs_{largest}"]
    report["extrapolated_1000_s"] = round(big["wall_s"] * 1000 / largest, 1)
    report["meets_target"] = report["extrapolated_1000_s"] <= report["target_s"]
    sizes = sorted(args.runs)
    if len(sizes) > 1:
        lo, hi = report[f"runs_{sizes[0]}"], report[f"runs_{sizes[-1]}"]
        report["maxrss_ratio"] = round(hi["driver_maxrss_mb"] / lo["driver_maxrss_mb"], 3)
        report["loop_rss_ratio"] = round(hi["driver_rss_loop_max_mb"] / lo["driver_rss_loop_max_mb"], 3)
    print(json.dumps(report))


if __name__ == "__main__":
    main()
