"""The campaign driver: plan the runs, hand them to an executor, journal every outcome, write the results.

:func:`run_campaign` is the one entry point (the ``ahv campaign`` command is a thin wrapper). The driver
never simulates anything itself (except with the serial executor): it samples the dispersion values, builds
and validates each run's scenario lazily, keeps a bounded number of runs in flight, writes each outcome to
the crash-safe journal (:mod:`ahv.campaign.store`) as it arrives and forgets it. Memory is therefore flat in
the number of runs, and a driver that is killed loses only the runs in flight: ``resume=True`` skips the
runs already journalled and ends with the same result files as an uninterrupted campaign.
"""

from __future__ import annotations

import json
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

from ahv.campaign.config import Campaign, load_campaign
from ahv.campaign.executors import Executor, ProcessPoolExecutor
from ahv.campaign.plan import CampaignPlan
from ahv.campaign.store import JOURNAL, NETCDF, RunJournal, read_attrs, result_identity, write_results
from ahv.campaign.worker import Fault, RunOutcome
from ahv.errors import ConfigError
from ahv.fileio import ensure_dir

__all__ = ["CampaignResult", "ProgressReporter", "run_campaign"]


class ProgressReporter(Protocol):
    """What :func:`run_campaign` tells a progress display (all methods optional to act on)."""

    def start(self, total: int, done: int, failed: int, executor: str) -> None:
        """The campaign starts: ``total`` runs, ``done`` of them (``failed`` failing) already journalled."""

    def advance(self, outcome: RunOutcome, passed: bool) -> None:
        """One run finished."""

    def stage(self, text: str) -> None:
        """A step without runs (preparing workers, writing results, plotting)."""

    def finish(self) -> None:
        """The campaign's runs are done (or interrupted)."""


class _Silent:
    def start(self, total: int, done: int, failed: int, executor: str) -> None:
        pass

    def advance(self, outcome: RunOutcome, passed: bool) -> None:
        pass

    def stage(self, text: str) -> None:
        pass

    def finish(self) -> None:
        pass


@dataclass(frozen=True)
class CampaignResult:
    """A finished campaign: verdict, counts and the files written.

    Attributes
    ----------
    name : str
        Campaign name.
    out : Path
        Output directory.
    runs, n_passed : int
        Number of runs, and of runs meeting the pass criteria.
    pass_rate, min_pass_rate : float
        ``n_passed / runs`` and the campaign's threshold.
    passed : bool
        ``pass_rate >= min_pass_rate``: the campaign's verdict.
    status_counts : dict of str to int
        Runs per status.
    files : dict of str to Path
        ``netcdf``, ``metrics_csv``, ``timing_csv``, ``summary_json``, ``html`` and the PNGs.
    executor : str
        Executor description.
    resumed : int
        Runs that were already journalled when the campaign started (``resume=True``).
    wall_time_s : float
        Driver wall time of this invocation.
    summary : dict
        The content of ``summary.json`` (empty when ``summary=False``).
    """

    name: str
    out: Path
    runs: int
    n_passed: int
    pass_rate: float
    min_pass_rate: float
    passed: bool
    status_counts: dict[str, int]
    files: dict[str, Path]
    executor: str
    resumed: int = 0
    wall_time_s: float = 0.0
    summary: dict[str, Any] = field(default_factory=dict, repr=False)

    def __repr__(self) -> str:
        verdict = "passed" if self.passed else "FAILED"
        return (
            f"CampaignResult({self.name!r}, {verdict}: {self.n_passed}/{self.runs} runs passed "
            f"(pass rate {self.pass_rate:.3f} vs {self.min_pass_rate:g}), status {self.status_counts}, "
            f"out={str(self.out)!r})"
        )

    def open(self):
        """The results as a lazy :class:`xarray.Dataset` (:func:`ahv.campaign.store.open_results`)."""
        from ahv.campaign.store import open_results

        return open_results(self.out)


def _result_from_files(plan: CampaignPlan, out: Path, executor: str, resumed: int, wall: float,
                       summary: dict[str, Any], files: dict[str, Path]) -> CampaignResult:  # fmt: skip
    attrs = read_attrs(out / NETCDF)
    n_passed = int(attrs["n_passed"])
    counts = json.loads(attrs["status_counts_json"])
    rate = n_passed / plan.n_runs
    return CampaignResult(
        plan.campaign.name, out, plan.n_runs, n_passed, rate, plan.campaign.criteria.min_pass_rate,
        rate >= plan.campaign.criteria.min_pass_rate, counts, files, executor, resumed, wall, summary,
    )  # fmt: skip


def run_campaign(
    campaign: Campaign | str | os.PathLike[str],
    out: str | os.PathLike[str] | None = None,
    *,
    runs: int | None = None,
    seed: int | None = None,
    executor: Executor | None = None,
    resume: bool = False,
    summary: bool = True,
    plots: bool = True,
    progress: ProgressReporter | None = None,
    fault: Fault | None = None,
    stop_after: int | None = None,
) -> CampaignResult:
    """Run a Monte Carlo campaign and write its results.

    Parameters
    ----------
    campaign : Campaign, str or path
        The campaign, a built-in campaign name (e.g. ``"fig4-corners"``) or a campaign TOML path.
    out : path-like, optional
        Output directory (default ``./<campaign name>``).
    runs, seed : int, optional
        Override the campaign's number of runs / root seed.
    executor : Executor, optional
        Where the runs execute (default: :class:`~ahv.campaign.executors.ProcessPoolExecutor`, one worker
        per core). It is started and closed here.
    resume : bool
        Continue an interrupted campaign in ``out`` (same campaign, runs and seed), skipping the runs it
        finished; a complete one is only re-summarised.
    summary, plots : bool
        Write ``summary.json`` / ``summary.html`` (and the PNG figures).
    progress : ProgressReporter, optional
        Progress display.
    fault : Fault, optional
        Fault injection, for tests of the fault tolerance.
    stop_after : int, optional
        Stop (as if interrupted) after this many runs have been journalled in this invocation; the results
        are not written (for tests and for splitting a campaign over several sessions).

    Returns
    -------
    CampaignResult

    Raises
    ------
    ConfigError
        An invalid campaign, ``runs < 1``, an existing journal without ``resume`` or of another campaign.
    CampaignError
        The executor failed outside the simulation (e.g. lost cluster); journalled runs are kept.
    KeyboardInterrupt
        Re-raised after stopping the runs in flight; journalled runs are kept for ``resume``.
    """
    t_wall = time.perf_counter()
    if not isinstance(campaign, Campaign):
        campaign = load_campaign(campaign)
    plan = CampaignPlan.build(campaign, runs, seed)
    out_dir = ensure_dir(Path(out) if out is not None else Path(campaign.name))
    report: ProgressReporter = progress or _Silent()
    executor = executor or ProcessPoolExecutor()

    if resume and not (out_dir / JOURNAL).exists() and (out_dir / NETCDF).exists():
        ident = result_identity(out_dir / NETCDF)
        if ident is None or ident.get("fingerprint") != plan.fingerprint:
            raise ConfigError(
                f"--resume: {out_dir / NETCDF} holds the results of another campaign (or another runs / "
                "seed); resume with the same campaign, or choose another --out"
            )
        files = {
            "netcdf": out_dir / NETCDF,
            "metrics_csv": out_dir / "metrics.csv",
            "timing_csv": out_dir / "timing.csv",
        }
        summ = _summarize(out_dir, summary, plots, files, report)
        return _result_from_files(
            plan, out_dir, "none (already complete)", plan.n_runs, time.perf_counter() - t_wall, summ, files
        )

    out_dir.mkdir(parents=True, exist_ok=True)
    journal = RunJournal(out_dir, plan, resume)
    done = journal.verify()
    failed_before = 0
    criteria = campaign.criteria
    for i in done:
        failed_before += not criteria.evaluate(*journal.read_outcome(i))[0]
    todo = [i for i in range(plan.n_runs) if i not in done]
    report.start(plan.n_runs, len(done), failed_before, executor.describe())
    stopped = False
    if todo:
        executor.start(campaign.max_retries)
        try:
            report.stage("starting workers")
            executor.prepare(plan.base.force_source, plan.base.calibration)
            report.stage("running")
            tasks = (plan.task(i, fault) for i in todo)
            written = 0
            for outcome in executor.map_unordered(tasks):
                journal.write(outcome)
                written += 1
                report.advance(outcome, criteria.evaluate(outcome.status, outcome.metrics)[0])
                if stop_after is not None and written >= stop_after:
                    stopped = True
                    break
        finally:
            executor.close()
            report.finish()
    else:
        report.finish()
    if stopped:
        return CampaignResult(campaign.name, out_dir, plan.n_runs, 0, 0.0, criteria.min_pass_rate, False, {},
                              {}, executor.describe(), len(done), time.perf_counter() - t_wall)  # fmt: skip
    report.stage("writing results")
    wall = time.perf_counter() - t_wall
    prov = {
        "executor": executor.describe(),
        "driver_host": platform.node(),
        "python_version": sys.version.split()[0],
        "wall_time_s": wall,
        "resumed_runs": len(done),
    }
    files = write_results(plan, journal, out_dir, prov)
    journal.remove()  # the results are complete; a failing summary can be rebuilt with resume=True
    summ = _summarize(out_dir, summary, plots, files, report)
    return _result_from_files(
        plan, out_dir, executor.describe(), len(done), time.perf_counter() - t_wall, summ, files
    )


def _summarize(
    out: Path, summary: bool, plots: bool, files: dict[str, Path], report: ProgressReporter
) -> dict:
    if not summary:
        return {}
    from ahv.campaign.summary import summarize

    report.stage("summarising")
    summ = summarize(out, plots=plots)
    for key, rel in summ.get("files", {}).items():
        files.setdefault(key, out / rel)
    return summ
