"""What every ``ahv`` command shares: the common options, one-line errors with exit codes, JSON output.

Conventions: option names carry their unit (``--altitude-m``, ``--alpha-deg``); ``--json`` prints one JSON
object on stdout with unit-suffixed keys; an error prints one line on stderr (no traceback) and exits with
code 2 for bad input, 1 for other ``ahv`` failures.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable
from functools import wraps
from pathlib import Path
from typing import Annotated, Any

import typer

from ahv.errors import AhvError, ConfigError, InputError

__all__ = [
    "CalibrationOption",
    "ControllerOption",
    "DaskLocalOption",
    "JsonOption",
    "SchedulerOption",
    "SerialOption",
    "TlsCaFileOption",
    "TlsCertOption",
    "TlsKeyOption",
    "VehicleOption",
    "ViscousOption",
    "WorkersOption",
    "calibration_option_value",
    "calibration_reference",
    "command",
    "controller_table",
    "emit",
    "fail",
    "force_model",
    "warn_calibration",
]

# options several commands share
JsonOption = Annotated[bool, typer.Option("--json", help="Print one JSON object.")]
VehicleOption = Annotated[Path | None, typer.Option("--vehicle", help="Vehicle TOML file.")]
ViscousOption = Annotated[
    bool, typer.Option("--viscous/--inviscid", help="Eckert skin friction on (default) or off.")
]
CalibrationOption = Annotated[
    str | None,
    typer.Option(
        "--calibration",
        help="Calibration factors: a shipped name (see `ahv calibrations`, e.g. chen2020-matched), a TOML "
        "file with a [calibration] table, or none (default: the vehicle's own, first-principles).",
    ),
]

# where a campaign's or a study's runs execute: an existing Dask cluster, and for a tls:// one the client's
# side of mutual TLS (docs/campaigns.md, "A secured cluster")
WorkersOption = Annotated[
    int | None, typer.Option("--workers", help="Local process pool of N workers (default: one per core).")
]
DaskLocalOption = Annotated[
    int | None,
    typer.Option("--dask-local", help="Run on a Dask LocalCluster of N worker processes on 127.0.0.1."),
]
SerialOption = Annotated[bool, typer.Option("--serial", help="Run in this process, one run after the other.")]
SchedulerOption = Annotated[
    str | None,
    typer.Option(
        "--scheduler",
        help="Run on an existing Dask cluster: tcp://HOST:PORT (unencrypted, open to any client) or "
        "tls://HOST:PORT (with --tls-* or Dask's TLS configuration).",
    ),
]
TlsCaFileOption = Annotated[
    Path | None, typer.Option("--tls-ca-file", help="The cluster's CA certificate (PEM), for tls://.")
]
TlsCertOption = Annotated[
    Path | None, typer.Option("--tls-cert", help="This client's certificate (PEM), signed by that CA.")
]
TlsKeyOption = Annotated[
    Path | None, typer.Option("--tls-key", help="This client's private key (PEM; omit if in --tls-cert).")
]

ControllerOption = Annotated[
    str | None,
    typer.Option(
        "--controller",
        help="A [controller] table applied over the scenario's: a shipped name (e.g. ptsmc-robust) or a TOML "
        "file with a [controller] table (e.g. the best.toml of ahv tune).",
    ),
]


def controller_table(value: str | None) -> dict[str, Any] | None:
    """The ``[controller]`` table of a ``--controller`` option (None: no option); a bad name or file is bad
    input."""
    if value is None:
        return None
    from ahv.sim.scenario import load_controller

    try:
        return load_controller(value)
    except ConfigError as exc:
        raise InputError(str(exc)) from None


def calibration_option_value(value: str | None):
    """The :class:`~ahv.calibration.Calibration` of a ``--calibration`` option (None: no option given);
    a bad name or file is bad input."""
    if value is None:
        return None
    from ahv.calibration import load_calibration

    try:
        return load_calibration(value)
    except ConfigError as exc:
        raise InputError(str(exc)) from None


def calibration_reference(value: str | None) -> str | None:
    """A ``--calibration`` value as a scenario's ``calibration`` field: a shipped name as given, a file as its
    absolute path (so that campaign workers in other directories find it)."""
    if value is None:
        return None
    calibration_option_value(value)  # validates
    from ahv.calibration import NONE_NAMES, list_calibrations

    if value in NONE_NAMES or value in list_calibrations():
        return value
    return os.fspath(Path(value).absolute())


def warn_calibration(vehicle) -> None:
    """One ``ahv: warning:`` line on stderr per implausible factor or broken physical limit of the vehicle's
    calibration (:meth:`ahv.calibration.Calibration.implausible`, :mod:`ahv.dynamics.coupling`)."""
    if vehicle.calibration.is_default:
        return
    from ahv.dynamics.coupling import coupling_limits

    notes = [f"{k} {v}" for k, v in vehicle.calibration.implausible().items()]
    notes += coupling_limits(vehicle).violations
    for text in notes:
        typer.echo(f"ahv: warning: calibration: {text}", err=True)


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
    except BrokenPipeError:  # the reader left (`ahv ... | head`): nothing to tell it; Python's EPIPE code 1
        os.dup2(os.open(os.devnull, os.O_WRONLY), 1)  # the exit's flush of stdout must not fail again
        raise typer.Exit(1) from None
    except (AhvError, OSError) as exc:
        fail(str(exc), 1)


def command(app: typer.Typer, func: Callable, name: str | None = None) -> Callable:
    """Register ``func`` as a sub-command of ``app`` whose ``AhvError`` becomes a one-line message and exit
    code (:func:`_guarded`)."""

    @wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        return _guarded(lambda: func(*args, **kwargs))

    return app.command(name)(wrapper)


def list_builtins(what: str, usage: str, found: dict[str, str]) -> None:
    """``--list`` of a command: the built-in ``what`` (names and descriptions, aligned) and how to use one."""
    width = max((len(name) for name in found), default=0)
    typer.echo(f"Built-in {what} ({usage}):")
    for name, description in found.items():
        typer.echo(f"  {name:<{width}}  {description}")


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


def force_model(vehicle_file: Path | None, viscous: bool, calibration: str | None = None):
    """The force model of the ``--vehicle``, ``--viscous/--inviscid`` and ``--calibration`` options (the last
    replaces the vehicle file's calibration factors)."""
    from ahv.forces.model import ForceModel, ForceOptions
    from ahv.vehicle import Vehicle

    vehicle = Vehicle.from_toml(vehicle_file) if vehicle_file else Vehicle()
    cal = calibration_option_value(calibration)
    if cal is not None:
        vehicle = vehicle.with_calibration(cal)
    return ForceModel(vehicle, ForceOptions(viscous=viscous))
