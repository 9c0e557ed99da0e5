"""``ahv calibrate`` and ``ahv calibrations``: fit calibration factors to reference targets; list the shipped.

Exit codes: 0 after a fit (misses against the targets are
results), 2 for a bad targets file or option (one line on stderr), 1 for another failure.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ahv.cli.common import JsonOption, VehicleOption, command
from ahv.errors import ConfigError, InputError

__all__ = ["calibrate", "calibrations"]


def calibrations(json_out: JsonOption = False) -> None:
    """List the shipped calibrations (use one with --calibration NAME)."""
    from ahv.calibration import list_calibrations, load_calibration

    found = list_calibrations()
    if json_out:
        payload = {n: {"description": d, "factors": load_calibration(n).changed()} for n, d in found.items()}
        typer.echo(json.dumps({"calibrations": payload}))
        return
    typer.echo("Shipped calibrations (--calibration NAME, or a TOML file with a [calibration] table):")
    for name, description in found.items():
        factors = ", ".join(f"{k} = {v:.5g}" if isinstance(v, float) else f"{k} = {v}" for k, v in
                            load_calibration(name).changed().items())  # fmt: skip
        typer.echo(f"  {name}  {description}\n    {factors}")


def calibrate(
    targets: Annotated[str, typer.Argument(help="Targets TOML file, or a shipped name (chen2020).")],
    parameters: Annotated[
        list[str] | None,
        typer.Option(
            "--parameters",
            help="Factor to fit (repeatable, or comma-separated; default: the targets file's list).",
        ),
    ] = None,
    out: Annotated[
        Path | None, typer.Option(help="Write the fitted calibration (a [calibration] TOML file) here.")
    ] = None,
    starts: Annotated[int | None, typer.Option(help="Number of starts (default: the file's, 6).")] = None,
    vehicle_file: VehicleOption = None,
    json_out: JsonOption = False,
) -> None:
    """Fit calibration factors to the reference TARGETS by bounded least squares from several starts.

    Prints, per target, ours before / after and the reference; per factor its value, bounds and whether it
    stayed physically plausible; the Jacobian's singular values and the factors' correlations.
    """
    from ahv.analysis.calibrate import calibrate as fit
    from ahv.analysis.calibrate import load_targets
    from ahv.vehicle import Vehicle

    names = [p.strip() for item in (parameters or []) for p in item.split(",") if p.strip()] or None
    if starts is not None and starts < 1:
        raise InputError(f"--starts={starts} must be >= 1")
    try:
        spec = load_targets(targets)
        vehicle = Vehicle.from_toml(vehicle_file) if vehicle_file else Vehicle()
        if names:
            from ahv.calibration import FACTORS

            for n in names:
                if n not in FACTORS:
                    raise ConfigError(
                        f"--parameters: unknown calibration factor {n!r}; valid: {', '.join(FACTORS)}"
                    )
        result = fit(spec, names, vehicle=vehicle, starts=starts)
    except ConfigError as exc:
        raise InputError(str(exc)) from None
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        out.write_text(result.to_toml(), encoding="utf-8")
    if json_out:
        payload = result.to_dict() | {"out": str(out) if out is not None else None}
        typer.echo(json.dumps(payload, allow_nan=False))
        return
    typer.echo(result.report())
    if out is not None:
        typer.echo(f"\nwrote {out}")


def register(app: typer.Typer) -> None:
    """Add the commands of this module to ``app``."""
    command(app, calibrate)
    command(app, calibrations)
