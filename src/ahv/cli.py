"""The ``ahv`` command line: thin typer wrappers over library calls.

Conventions: option names carry their unit (``--altitude-m``, ``--alpha-deg``); ``--json`` prints one JSON
object on stdout with unit-suffixed keys; an error prints one line on stderr (no traceback) and exits with
code 2 for bad input, 1 for other ``ahv`` failures.
"""

from __future__ import annotations

import json
import math
import sys
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Annotated, Any

import typer

from ahv import __version__
from ahv.errors import AhvError, InputError

app = typer.Typer(
    name="ahv",
    help="Flexible air-breathing hypersonic vehicle: model, trim, analyse, control.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)

# options several commands share
JsonOption = Annotated[bool, typer.Option("--json", help="Print one JSON object.")]
VehicleOption = Annotated[Path | None, typer.Option("--vehicle", help="Vehicle TOML file.")]
ViscousOption = Annotated[
    bool, typer.Option("--viscous/--inviscid", help="Eckert skin friction on (default) or off.")
]


def _fail(message: str, code: int) -> None:
    typer.echo(f"ahv: error: {' '.join(str(message).split())}", err=True)
    raise typer.Exit(code)


def _guarded(run: Callable[[], Any]) -> Any:
    """Run a command body: an ``AhvError`` becomes one line on stderr and exit code 2 (bad input) or 1."""
    try:
        return run()
    except InputError as exc:
        _fail(str(exc), 2)
    except (AhvError, OSError) as exc:
        _fail(str(exc), 1)


def command(func: Callable, app_: typer.Typer | None = None, name: str | None = None) -> Callable:
    """Register ``func`` as a sub-command whose ``AhvError`` becomes a one-line message and exit code."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        return _guarded(lambda: func(*args, **kwargs))

    return (app_ or app).command(name)(wrapper)


def emit(data: dict[str, Any], as_json: bool, title: str = "") -> None:
    """Print ``data`` as one JSON object, or as an aligned ``key  value`` listing."""
    if as_json:
        typer.echo(json.dumps(data, allow_nan=False))
        return
    if title:
        typer.echo(title)
    width = max(len(k) for k in data)
    for key, value in data.items():
        text = f"{value:.6g}" if isinstance(value, float) and math.isfinite(value) else str(value)
        typer.echo(f"  {key:<{width}}  {text}")


def _version_callback(value: bool) -> None:
    if value:
        typer.echo(f"ahv {__version__}")
        raise typer.Exit()


@app.callback()
def _root(
    version: Annotated[
        bool,
        typer.Option("--version", callback=_version_callback, is_eager=True, help="Print the version."),
    ] = False,
) -> None:
    """Flexible air-breathing hypersonic vehicle: model, trim, analyse, control."""


def main() -> None:
    """Console-script entry point."""
    try:
        app()
    except KeyboardInterrupt:
        typer.echo("ahv: interrupted", err=True)
        sys.exit(130)


@command
def atmosphere(
    altitude_m: Annotated[float, typer.Option(help="Geometric altitude [m], -5000 to 86000.")],
    mach: Annotated[
        float | None, typer.Option(help="Flight Mach number: adds the free-stream velocity and loads.")
    ] = None,
    json_out: JsonOption = False,
) -> None:
    """US Standard Atmosphere 1976 at ALTITUDE_M (and the free stream at MACH)."""
    from ahv.atmosphere import us1976

    s = us1976(altitude_m)
    data: dict[str, Any] = {
        "altitude_m": altitude_m,
        "geopotential_altitude_m": s.geopotential_altitude,
        "temperature_K": s.temperature,
        "pressure_Pa": s.pressure,
        "density_kg_m3": s.density,
        "speed_of_sound_m_s": s.speed_of_sound,
    }
    if mach is not None:
        from ahv.gasdynamics import isentropic

        ratios = isentropic(mach)
        velocity = mach * s.speed_of_sound
        data |= {
            "mach": mach,
            "velocity_m_s": velocity,
            "dynamic_pressure_Pa": 0.5 * s.density * velocity**2,
            "total_temperature_K": s.temperature / ratios.temperature_ratio,
            "total_pressure_Pa": s.pressure / ratios.pressure_ratio,
        }
    emit(data, json_out, title=f"US-1976 atmosphere at {altitude_m:g} m geometric")


def _force_model(vehicle_file: Path | None, viscous: bool):
    from ahv.forces.model import ForceModel, ForceOptions
    from ahv.vehicle import Vehicle

    vehicle = Vehicle.from_toml(vehicle_file) if vehicle_file else Vehicle()
    return ForceModel(vehicle, ForceOptions(viscous=viscous))


@command
def forces(
    mach: Annotated[float, typer.Option(help="Flight Mach number.")],
    altitude_m: Annotated[float, typer.Option(help="Geometric altitude [m].")],
    alpha_deg: Annotated[float, typer.Option(help="Angle of attack [deg].")],
    delta_e_deg: Annotated[float, typer.Option(help="Elevator deflection, trailing edge down + [deg].")],
    phi: Annotated[float, typer.Option(help="Fuel equivalence ratio [-].")],
    eta_f: Annotated[float, typer.Option(help="Fore-beam generalised coordinate.")] = 0.0,
    eta_a: Annotated[float, typer.Option(help="Aft-beam generalised coordinate.")] = 0.0,
    source: Annotated[str, typer.Option(help="direct (first principles) or table (7-D table).")] = "direct",
    table_file: Annotated[
        Path | None, typer.Option("--table", help="Force-table file (source=table).")
    ] = None,
    vehicle_file: VehicleOption = None,
    viscous: ViscousOption = True,
    json_out: JsonOption = False,
) -> None:
    """Forces, moment and generalised forces of the flexible AHV at one state (per unit span, SI)."""
    from ahv.atmosphere import us1976
    from ahv.units import DEG

    if source not in ("direct", "table"):
        raise InputError(f"--source={source!r} must be 'direct' or 'table'")
    velocity = mach * us1976(altitude_m).speed_of_sound
    state = (altitude_m, velocity, alpha_deg * DEG, eta_f, eta_a, delta_e_deg * DEG, phi)
    if source == "direct":
        result = _force_model(vehicle_file, viscous).evaluate(*state, diagnostics=True)
    else:
        from ahv.table import cached_table, load_table

        table = load_table(table_file) if table_file else cached_table(_force_model(vehicle_file, viscous))
        result = table.lookup(*state)
    data = {"source": source, "mach": mach, "altitude_m": altitude_m, "alpha_deg": alpha_deg,
            "delta_e_deg": delta_e_deg, "phi": phi, "eta_f": eta_f, "eta_a": eta_a}  # fmt: skip
    emit(data | result.to_json_dict(), json_out, title="AHV forces (per unit span)")


table_app = typer.Typer(help="Build and inspect the 7-D force table.", no_args_is_help=True)
app.add_typer(table_app, name="table")


def table_build(
    grid: Annotated[str, typer.Option(help="Grid: default or coarse.")] = "default",
    out: Annotated[Path | None, typer.Option(help="Write the table here (else: the user cache).")] = None,
    vehicle_file: VehicleOption = None,
    viscous: ViscousOption = True,
) -> None:
    """Build the force table over GRID (parallel, with a progress bar)."""
    from ahv.table import build_table, cached_table

    model = _force_model(vehicle_file, viscous)
    if out is None:
        table = cached_table(model, grid)
    else:
        table = build_table(model, grid)
        table.save(out)
    typer.echo(json.dumps(table.info(), default=str, indent=1))


command(table_build, table_app, "build")


def table_info(
    file: Annotated[
        Path | None, typer.Argument(help="Table file (default: the cached default table).")
    ] = None,
) -> None:
    """Axes, provenance and size of a force table."""
    from ahv.table import cached_table, load_table

    table = load_table(file) if file else cached_table(_force_model(None, True))
    typer.echo(json.dumps(table.info(), default=str, indent=1))


command(table_info, table_app, "info")


def _dynamic_model(kind: str, source: str, vehicle_file: Path | None, viscous: bool):
    """A DynamicModel for the CLI: ``kind`` rigid|weak|strong, forces direct or from the cached table."""
    from ahv.dynamics import DynamicModel

    if source not in ("direct", "table"):
        raise InputError(f"--source={source!r} must be 'direct' or 'table'")
    model = _force_model(vehicle_file, viscous)
    table = None
    if source == "table":
        from ahv.table import cached_table

        table = cached_table(model)
    return DynamicModel(kind, model, table=table)


@command
def trim(
    mach: Annotated[float, typer.Option(help="Flight Mach number.")],
    altitude_m: Annotated[float, typer.Option(help="Geometric altitude [m].")],
    model: Annotated[
        str, typer.Option(help="rigid or flexible (weak and strong share their trims).")
    ] = "rigid",
    source: Annotated[str, typer.Option(help="Force source: direct or table.")] = "direct",
    vehicle_file: VehicleOption = None,
    viscous: ViscousOption = True,
    json_out: JsonOption = False,
) -> None:
    """Steady level-flight trim (paper Table 1): alpha, delta_e, Phi (and eta_f, eta_a when flexible)."""
    from ahv.analysis.trim import trim as trim_level

    if model not in ("rigid", "flexible", "weak", "strong"):
        raise InputError(f"--model={model!r} must be 'rigid' or 'flexible'")
    kind = "weak" if model == "flexible" else model
    op = trim_level(_dynamic_model(kind, source, vehicle_file, viscous), mach, altitude_m)
    emit(op.to_dict(), json_out, title=f"Trim, {model} model")


def _trimmed_linear_model(mach: float, altitude_m: float, model: str, source: str):
    """Trim ``model`` (rigid|weak|strong) at the flight condition and linearise about that trim."""
    from ahv.analysis.linearize import linearize
    from ahv.analysis.trim import trim as trim_level

    if model not in ("rigid", "weak", "strong"):
        raise InputError(f"--model={model!r} must be 'rigid', 'weak' or 'strong'")
    dyn = _dynamic_model(model, source, None, True)
    return linearize(dyn, trim_level(dyn, mach, altitude_m))


@command
def modes(
    mach: Annotated[float, typer.Option(help="Flight Mach number.")],
    altitude_m: Annotated[float, typer.Option(help="Geometric altitude [m].")],
    model: Annotated[str, typer.Option(help="rigid, weak (WCFDM) or strong (SCFDM).")] = "rigid",
    source: Annotated[str, typer.Option(help="Force source: direct or table.")] = "direct",
    json_out: JsonOption = False,
) -> None:
    """Eigenvalues of the model linearised about its trim, labelled from the eigenvectors (paper Table 2)."""
    from ahv.analysis.modes import modes as labelled_modes
    from ahv.analysis.modes import modes_table

    lin = _trimmed_linear_model(mach, altitude_m, model, source)
    found = labelled_modes(lin)
    if json_out:
        keys = ("real", "imag", "label", "wn_rad_s", "zeta")
        payload = {"model": model, "mach": mach, "altitude_m": altitude_m, "trim": lin.op.to_dict()}
        payload["modes"] = [{k: m.to_dict()[k] for k in keys} | {"pair": m.pair} for m in found]
        typer.echo(json.dumps(payload))
    else:
        typer.echo(f"{model} model at M {mach:g}, {altitude_m:g} m: {lin.op!r}")
        typer.echo(modes_table(found))


@command
def linearize(
    mach: Annotated[float, typer.Option(help="Flight Mach number.")],
    altitude_m: Annotated[float, typer.Option(help="Geometric altitude [m].")],
    out: Annotated[Path, typer.Option(help="Output file: .mat (MATLAB/Octave) or .npz.")],
    model: Annotated[str, typer.Option(help="rigid, weak (WCFDM) or strong (SCFDM).")] = "rigid",
    source: Annotated[str, typer.Option(help="Force source: direct or table.")] = "direct",
) -> None:
    """Trim, linearise and write A, B, C, D with state and input names to OUT."""
    lin = _trimmed_linear_model(mach, altitude_m, model, source)
    path = lin.save(out)
    typer.echo(
        f"wrote {path}: {lin.n_states} states ({', '.join(lin.state_names)}), inputs {lin.input_names}"
    )


# --- closed-loop simulation (ahv.sim) ----------------------------------------------------------------------
def _load_scenario_arg(scenario: str):
    """A scenario by built-in name or TOML path; a bad scenario is bad input (exit code 2)."""
    from ahv.errors import ConfigError
    from ahv.sim.scenario import load_scenario

    try:
        return load_scenario(scenario)
    except ConfigError as exc:
        raise InputError(str(exc)) from None


@command
def scenarios(
    json_out: JsonOption = False,
) -> None:
    """List the built-in simulation scenarios (paper Figs. 2-4) with their descriptions."""
    from ahv.sim.scenario import list_scenarios

    found = list_scenarios()
    if json_out:
        typer.echo(json.dumps({"scenarios": found}))
        return
    width = max(len(name) for name in found)
    typer.echo("Built-in scenarios (ahv simulate NAME, or a scenario TOML path):")
    for name, description in found.items():
        typer.echo(f"  {name:<{width}}  {description}")


@command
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

    from ahv.sim.simulate import simulate as run_scenario

    result = run_scenario(spec, progress=not json_out and sys.stderr.isatty())
    paths = result.save(out, chosen)
    if plot:
        from ahv.sim.plots import plot_fig3, plot_fig4

        figure = plot_fig4 if spec.uncertain else plot_fig3
        paths["png"] = figure(result, Path(out) / f"{result.name}.png")
    data: dict[str, Any] = {"scenario": spec.name, "status": result.status, "message": result.message}
    data |= {k: v for k, v in compute_metrics(result).items() if k != "status"}
    data |= {f"{fmt}_file": str(p) for fmt, p in paths.items()}
    data |= {"wall_time_s": result.info.get("wall_time_s"), "steps": result.info.get("steps")}
    emit(to_jsonable(data) if json_out else data, json_out, title=f"Simulation {spec.name}: {result.status}")
    if result.status in ("diverged", "envelope"):
        typer.echo(f"ahv: simulate: {result.status}: {result.message}", err=True)
        raise typer.Exit(3)
    if result.status != "ok":
        typer.echo(f"ahv: simulate: {result.status}: {result.message}", err=True)
        raise typer.Exit(1)


# Sub-commands that live with their layers; imported last so that they can use `command` and `emit`.
import ahv.campaign.cli  # noqa: E402, F401
import ahv.report.cli  # noqa: E402, F401
