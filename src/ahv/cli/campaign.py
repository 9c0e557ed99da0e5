"""``ahv campaign`` (registered on the ``ahv`` app by :mod:`ahv.cli.app`).

Exit codes: 0 when the campaign meets its pass criteria, 3 when it does not (the results are written all
the same), 2 for a bad campaign file or option, 1 for another failure (e.g. a lost Dask cluster; the
finished runs are kept for ``--resume``), 130 when interrupted (likewise resumable).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from ahv.cli.common import (
    CalibrationOption,
    ControllerOption,
    DaskLocalOption,
    JsonOption,
    SchedulerOption,
    SerialOption,
    TlsCaFileOption,
    TlsCertOption,
    TlsKeyOption,
    WorkersOption,
    calibration_reference,
    command,
    controller_table,
    emit,
    list_builtins,
    warn_calibration,
)
from ahv.errors import ConfigError, InputError

__all__ = ["RichProgress", "campaign"]


class RichProgress:
    """A rich progress bar on stderr: runs done / total, failures, elapsed time and ETA.

    Parameters
    ----------
    title : str
        The command named on the first line (``ahv tune`` shares the bar).
    """

    def __init__(self, title: str = "ahv campaign") -> None:
        self._title = title
        from rich.console import Console
        from rich.progress import (
            BarColumn,
            MofNCompleteColumn,
            Progress,
            TextColumn,
            TimeElapsedColumn,
            TimeRemainingColumn,
        )

        self._progress = Progress(
            TextColumn("[bold]{task.description}"),
            BarColumn(),
            MofNCompleteColumn(),
            TextColumn("runs  [red]{task.fields[failures]} failing[/red]"),
            TimeElapsedColumn(),
            TextColumn("ETA"),
            TimeRemainingColumn(),
            console=Console(stderr=True),
            transient=False,
        )
        self._task = None
        self._failures = 0

    def start(self, total: int, done: int, failed: int, executor: str) -> None:
        self._failures = failed
        self._progress.console.print(f"{self._title}: {total} runs ({done} already done) on {executor}")
        self._progress.start()
        self._task = self._progress.add_task("preparing", total=total, completed=done, failures=failed)

    def stage(self, text: str) -> None:
        if self._task is not None:
            self._progress.update(self._task, description=text)

    def advance(self, outcome: Any, passed: bool) -> None:
        self._failures += not passed
        self._progress.update(self._task, advance=1, failures=self._failures)

    def finish(self) -> None:
        if self._task is not None:
            self._progress.update(self._task, description="done")
        self._progress.stop()


def _list() -> None:
    from ahv.campaign.config import list_campaigns

    list_builtins("campaigns", "ahv campaign NAME, or a campaign TOML path", list_campaigns())


def campaign(
    file: Annotated[
        str | None, typer.Argument(help="Campaign TOML file, or a built-in name (fig4-corners).")
    ] = None,
    runs: Annotated[int | None, typer.Option(help="Number of runs (default: the file's).")] = None,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
    tls_ca_file: TlsCaFileOption = None,
    tls_cert: TlsCertOption = None,
    tls_key: TlsKeyOption = None,
    dask_local: DaskLocalOption = None,
    serial: SerialOption = False,
    out: Annotated[Path | None, typer.Option(help="Output directory (default: ./CAMPAIGN_NAME).")] = None,
    resume: Annotated[
        bool, typer.Option(help="Continue an interrupted campaign in --out, skipping finished runs.")
    ] = False,
    seed: Annotated[int | None, typer.Option(help="Root seed (default: the file's).")] = None,
    plots: Annotated[bool, typer.Option("--plots/--no-plots", help="Write the summary PNGs.")] = True,
    progress: Annotated[
        bool | None,
        typer.Option("--progress/--no-progress", help="Progress bar on stderr (default: when a terminal)."),
    ] = None,
    list_: Annotated[bool, typer.Option("--list", help="List the built-in campaigns and exit.")] = False,
    calibration: CalibrationOption = None,
    controller: ControllerOption = None,
    json_out: JsonOption = False,
) -> None:
    """Run a Monte Carlo robustness campaign: dispersed runs of a scenario, pass/fail, netCDF + HTML summary.

    Exit code 0 when the campaign meets its pass criteria, 3 when it does not, 2 for a bad campaign file
    or option, 1 for an executor failure (finished runs are kept: continue with --resume).
    """
    if list_:
        _list()
        return
    if file is None:
        raise InputError("give a campaign TOML file or a built-in name (see ahv campaign --list)")
    from ahv.campaign.config import load_campaign
    from ahv.campaign.executors import make_executor
    from ahv.sim.scenario import merge_controller

    try:
        spec = load_campaign(file)
        if calibration is not None:  # an override of the base scenario's calibration field
            overrides = dict(spec.overrides) | {"calibration": calibration_reference(calibration)}
            spec = spec.replace(overrides=overrides)
        table = controller_table(controller)
        if table is not None:  # over the base scenario's controller (and over the file's own table)
            spec = spec.replace(controller=table if spec.controller is None else
                                merge_controller(spec.controller, table))  # fmt: skip
        if runs is not None and runs < 1:
            raise ConfigError(f"--runs={runs} must be >= 1")
        if seed is not None and seed < 0:
            raise ConfigError(f"--seed={seed} must be >= 0")
        if workers is not None and workers < 1:
            raise ConfigError(f"--workers={workers} must be >= 1")
        executor = make_executor(
            workers=workers, scheduler=scheduler, dask_local=dask_local, serial=serial,
            tls_ca_file=tls_ca_file, tls_cert=tls_cert, tls_key=tls_key,
        )  # fmt: skip
        base_calibration = spec.base_scenario().calibration
    except ConfigError as exc:
        raise InputError(str(exc)) from None
    if base_calibration is not None:  # its implausible factors and broken limits, once, here
        from ahv.calibration import load_calibration
        from ahv.vehicle import Vehicle

        warn_calibration(Vehicle().with_calibration(load_calibration(base_calibration)))

    from ahv.campaign.runner import run_campaign

    show = sys.stderr.isatty() and not json_out if progress is None else progress
    try:
        result = run_campaign(
            spec, out, runs=runs, seed=seed, executor=executor, resume=resume, plots=plots,
            progress=RichProgress() if show else None,
        )  # fmt: skip
    except ConfigError as exc:
        raise InputError(str(exc)) from None
    worst = [w for w in result.summary.get("worst_runs", []) if not w["passed"]][:5]
    # as ahv trim: named only for a calibrated plant (summary.json and campaign.nc always name it)
    cal = result.summary.get("provenance", {}).get("calibration", "none")
    labelled = {"calibration": cal} if cal != "none" else {}
    if json_out:
        payload = {
            "campaign": result.name,
            "passed": result.passed,
            "runs": result.runs,
            "n_passed": result.n_passed,
            "pass_rate": result.pass_rate,
            "min_pass_rate": result.min_pass_rate,
            "status_counts": result.status_counts,
            **labelled,
            "executor": result.executor,
            "resumed_runs": result.resumed,
            "wall_time_s": result.wall_time_s,
            "out": str(result.out),
            "files": {k: str(v) for k, v in result.files.items()},
            "failed_runs": worst,
        }
        typer.echo(json.dumps(payload, allow_nan=False))
    else:
        verdict = "passed" if result.passed else "FAILED"
        data: dict[str, Any] = {
            "verdict": verdict,
            "runs_passed": f"{result.n_passed} of {result.runs}",
            "pass_rate": result.pass_rate,
            "min_pass_rate": result.min_pass_rate,
            "status": ", ".join(f"{k} {v}" for k, v in sorted(result.status_counts.items())),
            **labelled,
            "executor": result.executor,
            "wall_time_s": result.wall_time_s,
        }
        data |= {k: str(v) for k, v in result.files.items() if k in ("netcdf", "metrics_csv", "html")}
        title = f"Campaign {result.name}: {verdict}" + (f", calibration {cal}" if labelled else "")
        emit(data, False, title=title)
        if worst:
            typer.echo("worst failed runs:")
        for w in worst:
            values = ", ".join(f"{k} = {v:g}" for k, v in w["values"].items())
            typer.echo(f"  run {w['run']} ({values}): {w['status']}; {w['failed'] or w['message']}")
    if not result.passed:
        raise typer.Exit(3)


def register(app: typer.Typer) -> None:
    """Add the command of this module to ``app``."""
    command(app, campaign)
