"""``ahv table build`` and ``ahv table info``: the 7-D force table."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from ahv.cli.common import VehicleOption, ViscousOption, command, force_model
from ahv.fileio import ensure_dir


def table_build(
    grid: Annotated[str, typer.Option(help="Grid: default or coarse.")] = "default",
    out: Annotated[Path | None, typer.Option(help="Write the table here (else: the user cache).")] = None,
    vehicle_file: VehicleOption = None,
    viscous: ViscousOption = True,
) -> None:
    """Build the force table over GRID (parallel, with a progress bar)."""
    from ahv.table import build_table, cached_table

    model = force_model(vehicle_file, viscous)
    if out is None:
        table = cached_table(model, grid)
    else:
        ensure_dir(out.parent, f"directory of {out.name}")  # before the build, not after it
        table = build_table(model, grid)
        table.save(out)
    typer.echo(json.dumps(table.info(), default=str, indent=1))


def table_info(
    file: Annotated[
        Path | None, typer.Argument(help="Table file (default: the cached default table).")
    ] = None,
) -> None:
    """Axes, provenance and size of a force table."""
    from ahv.table import cached_table, load_table

    table = load_table(file) if file else cached_table(force_model(None, True))
    typer.echo(json.dumps(table.info(), default=str, indent=1))


def register(app: typer.Typer) -> None:
    """Add the ``table`` command group to ``app``."""
    table_app = typer.Typer(
        help="Build and inspect the 7-D force table.", no_args_is_help=True, rich_markup_mode=None
    )
    command(table_app, table_build, "build")
    command(table_app, table_info, "info")
    app.add_typer(table_app, name="table")
