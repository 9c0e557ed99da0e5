"""``ahv atmosphere`` and ``ahv forces``: the free stream and the forces at one state."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any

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
    calibration: CalibrationOption = None,
    json_out: JsonOption = False,
) -> None:
    """Forces, moment and generalised forces of the flexible AHV at one state (per unit span, SI)."""
    from ahv.atmosphere import us1976
    from ahv.units import DEG

    if source not in ("direct", "table"):
        raise InputError(f"--source={source!r} must be 'direct' or 'table'")
    from ahv.calibration import describe_calibration

    velocity = mach * us1976(altitude_m).speed_of_sound
    state = (altitude_m, velocity, alpha_deg * DEG, eta_f, eta_a, delta_e_deg * DEG, phi)
    model = force_model(vehicle_file, viscous, calibration)
    warn_calibration(model.vehicle)  # on stderr, one line each, as ahv trim
    if source == "direct":
        result = model.evaluate(*state, diagnostics=True)
    else:
        from ahv.table import cached_table, load_table

        if table_file:
            from ahv.calibration import check_table_calibration

            table = load_table(table_file)
            check_table_calibration(table, model.vehicle)
        else:
            table = cached_table(model)
        result = table.lookup(*state)
    data = {"source": source, "mach": mach, "altitude_m": altitude_m, "alpha_deg": alpha_deg,
            "delta_e_deg": delta_e_deg, "phi": phi, "eta_f": eta_f, "eta_a": eta_a}  # fmt: skip
    title = "AHV forces (per unit span)"
    if not model.vehicle.calibration.is_default:  # as ahv trim: the key only for a calibrated plant
        name, _ = describe_calibration(calibration, model.vehicle.calibration, unnamed="of the vehicle file")
        data["calibration"] = name
        title += f", calibration {name}: not the first-principles model"
    emit(data | result.to_json_dict(), json_out, title=title)


def register(app: typer.Typer) -> None:
    """Add the commands of this module to ``app``."""
    command(app, atmosphere)
    command(app, forces)
