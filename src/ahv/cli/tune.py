"""``ahv tune`` (registered on the ``ahv`` app by :mod:`ahv.cli.app`).

Exit codes: 0 when the study found a feasible trial, 3 when none is feasible (the outputs are written all
the same), 2 for a bad spec or option, 1 for another failure (e.g. a lost Dask cluster; the told trials are
kept for ``--resume``), 130 when interrupted (likewise resumable).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from ahv.cli.common import (
    DaskLocalOption,
    JsonOption,
    SchedulerOption,
    SerialOption,
    TlsCaFileOption,
    TlsCertOption,
    TlsKeyOption,
    WorkersOption,
    command,
    emit,
    list_builtins,
)
from ahv.errors import ConfigError, InputError

__all__ = ["tune"]


def _list() -> None:
    from ahv.tune.spec import list_specs

    list_builtins("tuning specs", "ahv tune NAME, or a spec TOML path", list_specs())


def tune(
    spec: Annotated[
        str | None, typer.Argument(help="Tuning spec TOML file, or a built-in name (ptsmc-robust).")
    ] = None,
    trials: Annotated[int | None, typer.Option(help="Trials of the study (default: the spec's).")] = None,
    runs_per_trial: Annotated[
        int | None,
        typer.Option(help="K: dispersed runs per trial, the same for every trial (default: the spec's)."),
    ] = None,
    batch: Annotated[
        int | None, typer.Option(help="Trials asked and evaluated together (default: the spec's).")
    ] = None,
    workers: WorkersOption = None,
    scheduler: SchedulerOption = None,
    tls_ca_file: TlsCaFileOption = None,
    tls_cert: TlsCertOption = None,
    tls_key: TlsKeyOption = None,
    dask_local: DaskLocalOption = None,
    serial: SerialOption = False,
    out: Annotated[Path | None, typer.Option(help="Output directory (default: ./SPEC_NAME).")] = None,
    resume: Annotated[bool, typer.Option(help="Continue the study in --out (same spec).")] = False,
    seed: Annotated[
        int | None, typer.Option(help="Seed of the runs and the sampler (default: the spec's).")
    ] = None,
    holdout: Annotated[
        bool,
        typer.Option(
            "--holdout/--no-holdout", help="Re-evaluate the best and the start on the hold-out set."
        ),
    ] = True,
    plots: Annotated[bool, typer.Option("--plots/--no-plots", help="Write the PNG figures.")] = True,
    progress: Annotated[
        bool | None,
        typer.Option("--progress/--no-progress", help="Progress bar on stderr (default: when a terminal)."),
    ] = None,
    list_: Annotated[bool, typer.Option("--list", help="List the built-in tuning specs and exit.")] = False,
    json_out: JsonOption = False,
) -> None:
    """Tune a controller by simulation over a campaign's perturbations (optuna): best.toml, trials, hold-out.

    Exit code 0 when a feasible trial was found, 3 when none is, 2 for a bad spec or option, 1 for an
    executor failure (told trials are kept: continue with --resume).
    """
    if list_:
        _list()
        return
    if spec is None:
        raise InputError("give a tuning spec TOML file or a built-in name (see ahv tune --list)")
    from ahv.campaign.executors import make_executor
    from ahv.tune.spec import load_spec

    try:
        for name, value in (("--trials", trials), ("--runs-per-trial", runs_per_trial), ("--batch", batch),
                            ("--workers", workers)):  # fmt: skip
            if value is not None and value < 1:
                raise ConfigError(f"{name}={value} must be >= 1")
        if seed is not None and seed < 0:
            raise ConfigError(f"--seed={seed} must be >= 0")
        loaded = load_spec(spec)
        loaded = loaded.replace(trials=trials, runs_per_trial=runs_per_trial, batch=batch, seed=seed)
        executor = make_executor(
            workers=workers, scheduler=scheduler, dask_local=dask_local, serial=serial,
            tls_ca_file=tls_ca_file, tls_cert=tls_cert, tls_key=tls_key,
        )  # fmt: skip
    except ConfigError as exc:
        raise InputError(str(exc)) from None
    try:
        import optuna  # noqa: F401
    except ImportError as exc:
        raise InputError(f"ahv tune needs optuna (pip install 'ahv[tune]'): {exc}") from None

    from ahv.cli.campaign import RichProgress
    from ahv.tune.study import tune as run_study

    show = sys.stderr.isatty() and not json_out if progress is None else progress
    try:
        result = run_study(loaded, out, executor=executor, resume=resume, holdout=holdout, plots=plots,
                           progress=RichProgress if show else None)  # fmt: skip
    except ConfigError as exc:
        raise InputError(str(exc)) from None
    best = result.best
    hold = result.holdout
    payload = {
        "study": result.name,
        "trials": len(result.trials),
        "feasible_trials": result.n_feasible,
        "best_trial": best.number if best else None,
        "best_objective": best.score.objective if best else None,
        "best_params": best.params if best else None,
        "start_objective": result.start.score.objective if result.start else None,
        "holdout_best_objective": hold.get("best", {}).get("objective") if hold else None,
        "holdout_start_objective": hold.get("start", {}).get("objective") if hold else None,
        "holdout_best_pass_rate": hold.get("best", {}).get("campaign_pass_rate") if hold else None,
        "holdout_start_pass_rate": hold.get("start", {}).get("campaign_pass_rate") if hold else None,
        "executor": result.executor,
        "resumed_trials": result.resumed_trials,
        "wall_time_s": result.wall_time_s,
        "out": str(result.out),
        "files": {k: str(v) for k, v in result.files.items()},
    }
    if json_out:
        clean = {k: (None if isinstance(v, float) and v != v else v) for k, v in payload.items()}
        typer.echo(json.dumps(clean, allow_nan=False, default=str))
    else:
        data = {k: v for k, v in payload.items() if k not in ("files", "best_params") and v is not None}
        data |= {f"best {k}": v for k, v in (best.params if best else {}).items()}
        data |= {k: str(v) for k, v in result.files.items() if k in ("best_toml", "html")}
        emit(
            data,
            False,
            title=f"Study {result.name}: " + (f"best trial {best.number}" if best else "no feasible trial"),
        )
        if best is None and result.trials:
            typer.echo(
                "least infeasible trial: "
                + "; ".join(min(result.trials, key=lambda r: r.score.violation).score.reasons)
            )
    if best is None:
        raise typer.Exit(3)


def register(app: typer.Typer) -> None:
    """Add the command of this module to ``app``."""
    command(app, tune)
