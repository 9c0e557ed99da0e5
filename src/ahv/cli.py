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


def _fail(message: str, code: int) -> None:
    typer.echo(f"ahv: error: {' '.join(str(message).split())}", err=True)
    raise typer.Exit(code)


def command(func: Callable) -> Callable:
    """Register ``func`` as a sub-command whose ``AhvError`` becomes a one-line message and exit code."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        try:
            return func(*args, **kwargs)
        except InputError as exc:  # bad input: usage-style exit code
            _fail(str(exc), 2)
        except (AhvError, OSError) as exc:
            _fail(str(exc), 1)

    return app.command()(wrapper)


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
    json_out: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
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
