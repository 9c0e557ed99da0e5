"""``ahv trim``, ``ahv modes`` and ``ahv linearize``: steady flight and the linearised models."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ahv.cli.common import (
    CalibrationOption,
    JsonOption,
    VehicleOption,
    ViscousOption,
    command,
    emit,
    force_model,
    warn_calibration,
)
from ahv.errors import InputError


def _dynamic_model(
    kind: str, source: str, vehicle_file: Path | None, viscous: bool, calibration: str | None = None
):
    """A DynamicModel for the CLI: ``kind`` rigid|weak|strong, forces direct or from the cached table (of
    the calibrated force model, so keyed by its calibration)."""
    import warnings

    from ahv.dynamics import DynamicModel

    if source not in ("direct", "table"):
        raise InputError(f"--source={source!r} must be 'direct' or 'table'")
    model = force_model(vehicle_file, viscous, calibration)
    warn_calibration(model.vehicle)  # on stderr, one line each (not as Python warnings)
    table = None
    if source == "table":
        from ahv.table import cached_table

        table = cached_table(model)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return DynamicModel(kind, model, table=table)


def trim(
    mach: Annotated[float, typer.Option(help="Flight Mach number.")],
    altitude_m: Annotated[float, typer.Option(help="Geometric altitude [m].")],
    model: Annotated[
        str, typer.Option(help="rigid or flexible (weak and strong share their trims).")
    ] = "rigid",
    source: Annotated[str, typer.Option(help="Force source: direct or table.")] = "direct",
    vehicle_file: VehicleOption = None,
    viscous: ViscousOption = True,
    calibration: CalibrationOption = None,
    json_out: JsonOption = False,
) -> None:
    """Steady level-flight trim (paper Table 1): alpha, delta_e, Phi (and eta_f, eta_a when flexible)."""
    from ahv.analysis.trim import trim as trim_level

    if model not in ("rigid", "flexible", "weak", "strong"):
        raise InputError(f"--model={model!r} must be 'rigid' or 'flexible'")
    kind = "weak" if model == "flexible" else model
    dyn = _dynamic_model(kind, source, vehicle_file, viscous, calibration)
    op = trim_level(dyn, mach, altitude_m)
    data = op.to_dict()
    if not dyn.force_model.vehicle.calibration.is_default:
        data["calibration"] = calibration if calibration is not None else "of the vehicle file"
    emit(
        data, json_out, title=f"Trim, {model} model" + (f", calibration {calibration}" if calibration else "")
    )


def _trimmed_linear_model(
    mach: float, altitude_m: float, model: str, source: str, calibration: str | None = None
):
    """Trim ``model`` (rigid|weak|strong) at the flight condition and linearise about that trim."""
    from ahv.analysis.linearize import linearize
    from ahv.analysis.trim import trim as trim_level

    if model not in ("rigid", "weak", "strong"):
        raise InputError(f"--model={model!r} must be 'rigid', 'weak' or 'strong'")
    dyn = _dynamic_model(model, source, None, True, calibration)
    return linearize(dyn, trim_level(dyn, mach, altitude_m), calibration_name=calibration)


def modes(
    mach: Annotated[float, typer.Option(help="Flight Mach number.")],
    altitude_m: Annotated[float, typer.Option(help="Geometric altitude [m].")],
    model: Annotated[str, typer.Option(help="rigid, weak (WCFDM) or strong (SCFDM).")] = "rigid",
    source: Annotated[str, typer.Option(help="Force source: direct or table.")] = "direct",
    calibration: CalibrationOption = None,
    json_out: JsonOption = False,
) -> None:
    """Eigenvalues of the model linearised about its trim, labelled from the eigenvectors (paper Table 2)."""
    from ahv.analysis.modes import modes as labelled_modes
    from ahv.analysis.modes import modes_table

    lin = _trimmed_linear_model(mach, altitude_m, model, source, calibration)
    found = labelled_modes(lin)
    if json_out:
        keys = ("real", "imag", "label", "wn_rad_s", "zeta")
        payload = {"model": model, "mach": mach, "altitude_m": altitude_m, "trim": lin.op.to_dict()}
        if calibration is not None:
            payload["calibration"] = calibration
        payload["modes"] = [{k: m.to_dict()[k] for k in keys} | {"pair": m.pair} for m in found]
        typer.echo(json.dumps(payload))
    else:
        cal = f" (calibration {calibration})" if calibration is not None else ""
        typer.echo(f"{model} model{cal} at M {mach:g}, {altitude_m:g} m: {lin.op!r}")
        typer.echo(modes_table(found))


def linearize(
    mach: Annotated[float, typer.Option(help="Flight Mach number.")],
    altitude_m: Annotated[float, typer.Option(help="Geometric altitude [m].")],
    out: Annotated[Path, typer.Option(help="Output file: .mat (MATLAB/Octave) or .npz.")],
    model: Annotated[str, typer.Option(help="rigid, weak (WCFDM) or strong (SCFDM).")] = "rigid",
    source: Annotated[str, typer.Option(help="Force source: direct or table.")] = "direct",
    calibration: CalibrationOption = None,
) -> None:
    """Trim, linearise and write A, B, C, D with state and input names (and the calibration) to OUT."""
    lin = _trimmed_linear_model(mach, altitude_m, model, source, calibration)
    path = lin.save(out)
    cal = f", calibration {lin.calibration}" if lin.calibration != "none" else ""
    typer.echo(
        f"wrote {path}: {lin.n_states} states ({', '.join(lin.state_names)}), inputs {lin.input_names}{cal}"
    )


def register(app: typer.Typer) -> None:
    """Add the commands of this module to ``app``."""
    command(app, trim)
    command(app, modes)
    command(app, linearize)
