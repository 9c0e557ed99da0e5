"""``ahv scenarios`` and ``ahv simulate``: closed-loop runs of built-in or user scenarios."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated, Any

import typer

from ahv.cli.common import (
    CalibrationOption,
    ControllerOption,
    JsonOption,
    calibration_reference,
    command,
    controller_table,
    emit,
    list_builtins,
    warn_calibration,
)
from ahv.errors import InputError
from ahv.fileio import ensure_dir


def _load_scenario_arg(scenario: str):
    """A scenario by built-in name or TOML path; a bad scenario is bad input (exit code 2)."""
    from ahv.errors import ConfigError
    from ahv.sim.scenario import load_scenario

    try:
        return load_scenario(scenario)
    except ConfigError as exc:
        raise InputError(str(exc)) from None


def scenarios(
    json_out: JsonOption = False,
) -> None:
    """List the built-in simulation scenarios (paper Figs. 2-4) with their descriptions."""
    from ahv.sim.scenario import list_scenarios

    found = list_scenarios()
    if json_out:
        typer.echo(json.dumps({"scenarios": found}))
        return
    list_builtins("scenarios", "ahv simulate NAME, or a scenario TOML path", found)


def simulate(
    scenario: Annotated[str, typer.Argument(help="Built-in name (see `ahv scenarios`) or a TOML path.")],
    out: Annotated[Path, typer.Option(help="Output directory for the result files and the figure.")] = Path(
        "."
    ),
    formats: Annotated[
        list[str] | None,
        typer.Option("--format", help="Result file format: csv, netcdf or mat (repeatable; default csv)."),
    ] = None,
    json_out: JsonOption = False,
    plot: Annotated[bool, typer.Option("--plot/--no-plot", help="Write the Fig. 3 / 4 style PNG.")] = True,
    calibration: CalibrationOption = None,
    controller: ControllerOption = None,
) -> None:
    """Run a closed-loop SCENARIO, save the result (also when it stops early) and print its metrics.

    Exit code 0 when the run completes, 3 when it diverged or left the force envelope (the partial result is
    saved and the reason printed on stderr), 2 for a bad scenario.
    """
    from ahv.sim.metrics import compute_metrics
    from ahv.sim.results import FORMATS, to_jsonable

    chosen = formats or ["csv"]
    for fmt in chosen:
        if fmt.lower() not in (*FORMATS, "nc"):
            raise InputError(f"--format={fmt!r} must be one of {', '.join(FORMATS)}")
    spec = _load_scenario_arg(scenario)  # validate before importing (and compiling) the kernel
    ensure_dir(out)  # a bad --out fails before the run, not after it
    if calibration is not None:  # the scenario's calibration field, as a file of it would set it
        from ahv.sim.scenario import Scenario

        spec = Scenario.model_validate(
            spec.model_dump() | {"calibration": calibration_reference(calibration)}
        )
    table = controller_table(controller)
    if table is not None:
        from ahv.errors import ConfigError

        try:
            spec = spec.with_controller(table, f"--controller {controller}")
        except ConfigError as exc:
            raise InputError(str(exc)) from None
    if spec.calibration is not None:  # its implausible factors and broken limits, one line each
        from ahv.calibration import load_calibration
        from ahv.vehicle import Vehicle

        warn_calibration(Vehicle().with_calibration(load_calibration(spec.calibration)))

    import warnings

    from ahv.dynamics.coupling import PhysicalLimitWarning
    from ahv.sim.simulate import simulate as run_scenario

    with warnings.catch_warnings():  # reported above, one line each
        warnings.simplefilter("ignore", PhysicalLimitWarning)
        result = run_scenario(spec, progress=not json_out and sys.stderr.isatty())
    paths = result.save(out, chosen)
    if plot:
        from ahv.sim.plots import plot_fig3, plot_fig4

        figure = plot_fig4 if spec.uncertain else plot_fig3
        paths["png"] = figure(result, Path(out) / f"{result.name}.png")
    data: dict[str, Any] = {"scenario": spec.name, "status": result.status, "message": result.message}
    if spec.calibration is not None:
        data["calibration"] = spec.calibration
    data |= {k: v for k, v in compute_metrics(result).items() if k != "status"}
    data |= {f"{fmt}_file": str(p) for fmt, p in paths.items()}
    data |= {"wall_time_s": result.info.get("wall_time_s"), "steps": result.info.get("steps")}
    if "envelope_exit" in result.info:  # what left its range, when: variable, value, valid_range, t_s
        data["envelope_exit"] = {k: v for k, v in result.info["envelope_exit"].items() if k != "message"}
    emit(to_jsonable(data) if json_out else data, json_out, title=f"Simulation {spec.name}: {result.status}")
    if result.status in ("diverged", "envelope"):
        typer.echo(f"ahv: simulate: {result.status}: {result.message}", err=True)
        raise typer.Exit(3)
    if result.status != "ok":
        typer.echo(f"ahv: simulate: {result.status}: {result.message}", err=True)
        raise typer.Exit(1)


def register(app: typer.Typer) -> None:
    """Add the commands of this module to ``app``."""
    command(app, scenarios)
    command(app, simulate)
