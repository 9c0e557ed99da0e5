"""What every ``ahv`` command shares: the common options, one-line errors with exit codes, JSON output.

Conventions: option names carry their unit (``--altitude-m``, ``--alpha-deg``); ``--json`` prints one JSON
object on stdout with unit-suffixed keys; an error prints one line on stderr (no traceback) and exits with
code 2 for bad input, 1 for other ``ahv`` failures.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Annotated, Any

import typer

from ahv.errors import AhvError, ConfigError, InputError

__all__ = ["JsonOption", "VehicleOption", "ViscousOption", "command", "emit", "fail", "force_model"]

# options several commands share
JsonOption = Annotated[bool, typer.Option("--json", help="Print one JSON object.")]
VehicleOption = Annotated[Path | None, typer.Option("--vehicle", help="Vehicle TOML file.")]
ViscousOption = Annotated[
    bool, typer.Option("--viscous/--inviscid", help="Eckert skin friction on (default) or off.")
]


def fail(message: str, code: int) -> None:
    typer.echo(f"ahv: error: {' '.join(str(message).split())}", err=True)
    raise typer.Exit(code)


def _guarded(run: Callable[[], Any]) -> Any:
    """Run a command body: an ``AhvError`` becomes one line on stderr and exit code 2 (bad input: an invalid
    argument, option or file) or 1 (another failure)."""
    try:
        return run()
    except (InputError, ConfigError) as exc:
        fail(str(exc), 2)
    except (AhvError, OSError) as exc:
        fail(str(exc), 1)


def command(app: typer.Typer, func: Callable, name: str | None = None) -> Callable:
    """Register ``func`` as a sub-command of ``app`` whose ``AhvError`` becomes a one-line message and exit
    code (:func:`_guarded`)."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        return _guarded(lambda: func(*args, **kwargs))

    return app.command(name)(wrapper)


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


def force_model(vehicle_file: Path | None, viscous: bool):
    """The force model of the ``--vehicle`` and ``--viscous/--inviscid`` options."""
    from ahv.forces.model import ForceModel, ForceOptions
    from ahv.vehicle import Vehicle

    vehicle = Vehicle.from_toml(vehicle_file) if vehicle_file else Vehicle()
    return ForceModel(vehicle, ForceOptions(viscous=viscous))
