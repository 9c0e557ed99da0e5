"""``ahv export-fmu``: the nonlinear plant as an FMI 2.0 co-simulation FMU (docs/fmu.md)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Annotated

import typer

from ahv.cli.common import CalibrationOption, JsonOption, calibration_reference, command, emit
from ahv.errors import InputError


def export_fmu(
    model: Annotated[str, typer.Option(help="Plant: rigid, weak or strong.")] = "strong",
    mach: Annotated[float, typer.Option(help="Trim Mach number the FMU starts from.")] = 8.0,
    altitude_m: Annotated[float, typer.Option(help="Trim geometric altitude [m].")] = 26000.0,
    source: Annotated[str, typer.Option(help="Force source: table or direct.")] = "table",
    calibration: CalibrationOption = None,
    out: Annotated[Path, typer.Option(help="The .fmu file to write.")] = Path("AhvPlant.fmu"),
    json_out: JsonOption = False,
) -> None:
    """Export the plant (actuators, dynamics, forces) as an FMI 2.0 co-simulation FMU for Simulink,
    OpenModelica, OMSimulator, FMPy or any FMI host.

    The options are the defaults of the FMU's parameters (a host may change them); the export trims there,
    so a flight condition that does not trim fails here (exit code 2). The host needs a Python with ahv
    installed (docs/fmu.md).
    """
    from ahv.calibration import NONE_NAMES
    from ahv.errors import ConfigError

    try:
        from ahv.fmu import FmuConfig, build_fmu
        from ahv.fmu.config import FmuSetupError
    except ImportError as exc:  # pragma: no cover - the fmu extra is missing
        raise ConfigError(str(exc)) from None
    cal = calibration_reference(calibration)
    if cal is None or cal in NONE_NAMES:  # the FMU's parameter: "" is none
        cal = ""
    try:
        values = {"model": model, "mach": mach, "altitude_m": altitude_m, "force_source": source}
        cfg = FmuConfig.checked(values | {"calibration": cal})
        path = build_fmu(cfg, out)
    except FmuSetupError as exc:
        raise InputError(str(exc)) from None
    except ImportError as exc:
        raise ConfigError(f"{exc} (needed by export-fmu)") from None
    data = {"fmu": os.fspath(path), "size_bytes": path.stat().st_size, **cfg.model_dump()}
    emit(data, json_out, title=f"FMU {path}: {cfg.describe()}")


def register(app: typer.Typer) -> None:
    """Add the commands of this module to ``app``."""
    command(app, export_fmu, "export-fmu")
