"""``ahv reproduce`` (registered on the ``ahv`` app by :mod:`ahv.cli.app`).

Progress goes to stderr (a ``rich`` task list on a terminal, one line per task otherwise); the result to
stdout (a short listing, or one JSON object with ``--json``). Exit codes: 0 when every task ran (misses
against the paper are results, not errors), 1 when a task failed, 2 for a bad option or an output
directory that cannot be written, 130 when interrupted (Ctrl-C): the finished parts and a ``summary.json``
marking the unfinished tasks stay on disk.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Annotated, Any

import typer

from ahv.cli.common import CalibrationOption, JsonOption, command, emit

__all__ = ["RichReporter", "reproduce"]

_STATUS_STYLE = {"done": "green", "failed": "red", "skipped": "yellow", "interrupted": "red"}


class RichReporter:
    """Progress of the reproduction tasks on stderr with ``rich``.

    On a terminal, a live list with a spinner, the status and the elapsed time of each task and an overall
    bar; otherwise (a pipe, CI logs) one plain line per finished task.

    Parameters
    ----------
    console : rich.console.Console, optional
        Where to draw (default: a console on stderr).
    """

    def __init__(self, console: Any = None) -> None:
        from rich.console import Console

        self.console = console or Console(stderr=True)
        self.live = self.console.is_terminal
        self.progress: Any = None
        self.ids: dict[str, Any] = {}
        self.n = 0
        self.done = 0

    def begin(self, tasks: Sequence[tuple[str, str]]) -> None:
        """Show the task list."""
        self.n = len(tasks)
        if not self.live:
            self.console.print(f"ahv reproduce: {self.n} tasks", highlight=False)
            return
        from rich.progress import Progress, SpinnerColumn, TextColumn, TimeElapsedColumn
        from rich.table import Column

        fixed = {"no_wrap": True, "overflow": "crop"}
        self.progress = Progress(
            SpinnerColumn(finished_text="[green]✓[/]"),
            TextColumn("[bold]{task.fields[name]}[/]", table_column=Column(min_width=11, **fixed)),
            TextColumn("{task.fields[status]}", table_column=Column(min_width=16, **fixed)),
            TimeElapsedColumn(table_column=Column(min_width=7, **fixed)),
            TextColumn("{task.description}", table_column=Column(no_wrap=True, overflow="ellipsis")),
            console=self.console,
        )
        self.progress.start()
        for name, title in tasks:
            self.ids[name] = self.progress.add_task(title, total=1, start=False, name=name, status="pending")

    def start(self, name: str) -> None:
        """Mark ``name`` running."""
        if self.progress is not None:
            self.progress.start_task(self.ids[name])
            self.progress.update(self.ids[name], status="[cyan]running[/]")

    def finish(self, name: str, status: str, seconds: float, note: str = "") -> None:
        """Mark ``name`` finished with ``status``."""
        self.done += 1
        style = _STATUS_STYLE.get(status, "white")
        if self.progress is not None:
            text = f"{status} {seconds:.1f} s"
            self.progress.update(self.ids[name], completed=1, status=f"[{style}]{text}[/]")
            self.progress.stop_task(self.ids[name])
            if note and status != "done":
                self.progress.console.print(f"  {name}: {note}", highlight=False, markup=False)
            return
        line = f"ahv reproduce: [{self.done}/{self.n}] {name}: {status} in {seconds:.1f} s"
        self.console.print(
            line + (f" ({note})" if note and status != "done" else ""), highlight=False, markup=False
        )

    def end(self) -> None:
        """Stop the live display."""
        if self.progress is not None:
            self.progress.stop()
            self.progress = None


def reproduce(
    out: Annotated[Path, typer.Option(help="Output directory (created if missing).")] = Path("reproduction"),
    quick: Annotated[
        bool,
        typer.Option(help="Shorter simulations (60 s, direct forces, no force table): for CI, a first look."),
    ] = False,
    only: Annotated[
        list[str] | None,
        typer.Option(
            help="Run only this task (repeatable): table1, table2, envelope, fig3, fig4, fig2a-c, fig2, and "
            "the paper-matched plant's matched_table1, matched_table2, matched_fig3, matched_fig4, and "
            "beyond the paper: beyond, tuned."
        ),
    ] = None,
    force_source: Annotated[
        str | None,
        typer.Option(
            help="Force source of every simulation: direct or table (default: each scenario's own)."
        ),
    ] = None,
    calibration: CalibrationOption = None,
    tuned_runs: Annotated[
        int | None,
        typer.Option(
            min=0,
            help="Hold-out runs per controller of the 'tuned' comparison (the paper's gains, ptsmc-robust, "
            "ptsmc_plus on fig4-mc's dispersions; default 50, 0: none, 1000: the ptsmc-robust study's whole "
            "hold-out, 336 s on 2 cores). Not run with --quick.",
        ),
    ] = None,
    json_out: JsonOption = False,
) -> None:
    """Regenerate the paper's Tables 1-2 and Figs. 2-4 beside the published values, into OUT.

    Writes report.html (self-contained), summary.json (paper value, ours, deviation, tolerance and a pass /
    miss mark for every number), figures/*.png and timeseries/*.nc|.csv. Beside the first-principles model
    (the verdict) it runs, clearly labelled and counted apart, the paper-matched plant: Tables 1-2 and Figs.
    3-4 with the calibration chen2020-matched (--calibration: another, or none), and beyond the paper:
    ptsmc_plus on fig3-plus, and the paper's gains, the tuned ptsmc-robust and ptsmc_plus side by side on
    fig4-corners, a hold-out of fig4-mc and fig3. The full run takes about 40 s on 2 cores once the force
    tables are cached (a first build adds ~24 s each, once, in a background process); the tuned
    comparison's campaigns fly in a background process too (log in OUT/campaigns/tuned/log.txt).
    """
    from ahv.report.reproduce import MATCHED_CALIBRATION
    from ahv.report.reproduce import reproduce as run

    t0 = time.perf_counter()
    reporter = RichReporter()
    try:
        summary = run(
            out,
            quick=quick,
            only=only,
            force_source=force_source,
            reporter=reporter,
            command=["ahv", *sys.argv[1:]],
            calibration=MATCHED_CALIBRATION if calibration is None else calibration,
            tuned_runs=tuned_runs,
        )
    except KeyboardInterrupt:
        typer.echo(
            f"ahv: reproduce: interrupted; the finished parts and summary.json (marking the unfinished "
            f"tasks) are in {out}",
            err=True,
        )
        raise typer.Exit(130) from None
    seconds = time.perf_counter() - t0
    counts = summary["counts"]
    failed = [t for t in summary["tasks"] if t["status"] in ("failed", "skipped")]
    directory = Path(out).absolute()
    data: dict[str, Any] = {
        "report": str(directory / "report.html"),
        "summary": str(directory / "summary.json"),
        "mode": summary["mode"],
        "complete": summary["complete"],
        "seconds": round(seconds, 2),
    }
    for section in ("table1", "table2", "figures", "total"):
        c = counts[section]
        data[section] = f"{c['pass']} pass, {c['miss']} miss" + (
            f", {c['not_judged']} not judged" if c["not_judged"] else ""
        )
    matched = summary.get("matched") or {}
    if matched.get("counts"):
        c = matched["counts"]["total"]
        data["paper_matched_plant"] = (
            f"{c['pass']} pass, {c['miss']} miss (calibration {matched['calibration']}; not in the verdict)"
        )
    if json_out:
        data["counts"] = counts
        data["matched_counts"] = matched.get("counts") or None
        data["tasks"] = {t["name"]: t["status"] for t in summary["tasks"]}
        typer.echo(json.dumps(data))
    else:
        emit(data, False, title="ahv reproduce: paper Tables 1-2 and Figs. 2-4")
    if failed:
        names = ", ".join(f"{t['name']} ({t['error']})" for t in failed)
        typer.echo(f"ahv: reproduce: {len(failed)} task(s) not done: {names}; the rest is in {out}", err=True)
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add the command of this module to ``app``."""
    command(app, reproduce)
