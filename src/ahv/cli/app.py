"""The ``ahv`` application: the typer app, ``--version`` and the console-script entry point.

Each command group lives in its own module of :mod:`ahv.cli` and adds itself here with its ``register``
function, so every import runs downwards: this module imports the groups, the groups import
:mod:`ahv.cli.common` and the library.
"""

from __future__ import annotations

import sys
from typing import Annotated

import typer

from ahv import __version__
from ahv.cli import analysis, calibrate, campaign, envelope, fmu, physics, report, sim, table, tune

app = typer.Typer(
    name="ahv",
    help="Flexible air-breathing hypersonic vehicle: model, trim, analyse, control.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts carry units in brackets, "[m]", which rich markup would swallow
)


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


# `ahv --help` order
_GROUPS = (physics, table, analysis, envelope, calibrate, sim, fmu, campaign, tune, report)
for _group in _GROUPS:
    _group.register(app)
