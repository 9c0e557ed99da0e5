"""The study's overhead over its runs: ``ahv tune`` against the same number of runs as a campaign.

Runs, in one driver process and one after the other, each on a fresh 2-worker process pool:

* a study of ``--trials`` trials x ``--runs-per-trial`` runs of the built-in spec ``ptsmc-robust`` (fig4-mc's
  dispersions: fig4, 100 s at 1 kHz on the force table), without hold-out and figures;
* the campaign ``fig4-mc`` with ``trials x runs-per-trial`` runs, without summary (its runs, journal and
  results files: what a campaign of that many runs costs).

The issue's benchmark is 100 trials x 32 runs (3200 runs, <= 1.1x the campaign); the defaults are a quarter
of that. Prints one JSON line: ``study_s``, ``campaign_s``, ``ratio`` (study / campaign),
``study_run_s`` (the sum of the study's runs' times inside the workers), ``campaign_run_s`` (the same for
the campaign), ``per_run_study_s``, ``per_run_campaign_s``, ``load_average`` before the run::

    python benchmarks/bench_tune.py                       # 25 trials x 32 runs
    python benchmarks/bench_tune.py --trials 100          # the issue's 3200 runs
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=25)
    ap.add_argument("--runs-per-trial", type=int, default=32)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    load = os.getloadavg()

    from ahv.campaign import ProcessPoolExecutor, run_campaign
    from ahv.tune import tune

    n = args.trials * args.runs_per_trial
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        study = tune("ptsmc-robust", Path(tmp) / "study", trials=args.trials,
                     runs_per_trial=args.runs_per_trial, executor=ProcessPoolExecutor(args.workers),
                     holdout=False, plots=False)  # fmt: skip
        study_s = time.perf_counter() - t0
        study_run_s = sum(float(r.wall_time_s.sum()) for r in study.trials)
        t0 = time.perf_counter()
        run_campaign("fig4-mc", Path(tmp) / "campaign", runs=n, executor=ProcessPoolExecutor(args.workers),
                     summary=False, plots=False)  # fmt: skip
        campaign_s = time.perf_counter() - t0
        with open(Path(tmp) / "campaign" / "timing.csv", encoding="utf-8") as fh:
            campaign_run_s = sum(float(row["wall_time_s"]) for row in csv.DictReader(fh))
    print(json.dumps({
        "trials": args.trials, "runs_per_trial": args.runs_per_trial, "runs": n, "workers": args.workers,
        "study_s": study_s, "campaign_s": campaign_s, "ratio": study_s / campaign_s,
        "study_run_s": study_run_s, "campaign_run_s": campaign_run_s,
        "per_run_study_s": study_run_s / n, "per_run_campaign_s": campaign_run_s / n,
        "target_ratio": 1.1, "load_average": load,
    }))  # fmt: skip


if __name__ == "__main__":
    main()
