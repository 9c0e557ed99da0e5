"""The ``ahv`` command line: thin typer wrappers over library calls, one module per command group.

:mod:`~ahv.cli.common` (shared options, one-line errors and exit codes, JSON output), then the groups
:mod:`~ahv.cli.physics` (``atmosphere``, ``forces``), :mod:`~ahv.cli.table` (``table build|info``),
:mod:`~ahv.cli.analysis` (``trim``, ``modes``, ``linearize``), :mod:`~ahv.cli.sim` (``scenarios``,
``simulate``), :mod:`~ahv.cli.campaign` (``campaign``), :mod:`~ahv.cli.report` (``reproduce``), and
:mod:`~ahv.cli.app`, which assembles them. Every command's options: ``docs/cli.md``.
"""

from ahv.cli.app import app, main

__all__ = ["app", "main"]
