"""``ahv envelope``: trim and linearise a Mach x altitude grid; where the vehicle flies level, and why not.

Writes ``envelope.nc``, ``envelope.csv`` and ``envelope.png`` (maps) into ``--out``; prints a character map
of the reasons, or with ``--json`` one object with a ``points`` list. A progress bar on stderr when stderr
is a terminal.
"""

from __future__ import annotations

import json
import math
from collections import Counter
from pathlib import Path
from typing import Annotated, Any

import typer

from ahv.cli.common import JsonOption, VehicleOption, ViscousOption, command, force_model
from ahv.errors import InputError

__all__ = ["envelope", "parse_grid"]

MAX_POINTS_PER_AXIS = 1000
"""Largest N of a ``LO:HI:N`` grid option (a guard against typos such as 5:10:1100)."""

_SYMBOLS = {
    "trimmed": "o",
    "throttle_limit": "T",
    "thermal_choking": "C",
    "table_choking": "c",
    "elevator_limit": "E",
    "alpha_range": "A",
    "eta_range": "F",
    "phi_lower_limit": "0",
    "outside_force_model": "x",
    "outside_table": "-",
    "no_equilibrium": "?",
    "error": "!",
    "not_run": " ",
}


def parse_grid(option: str, text: str) -> list[float]:
    """The values of a grid option: ``LO:HI:N`` (N evenly spaced values, both ends included) or one number.

    Parameters
    ----------
    option : str
        Option name for the message (``--mach``).
    text : str
        The option's value.

    Returns
    -------
    list of float

    Raises
    ------
    InputError
        Not of the form ``LO:HI:N`` or a number, non-finite bounds, ``HI < LO``, ``N`` not an integer in
        1..:data:`MAX_POINTS_PER_AXIS`, or ``N = 1`` with ``LO != HI``.
    """
    import numpy as np

    form = f"{option}={text!r} must be LO:HI:N (N evenly spaced values from LO to HI) or one number"
    parts = text.split(":")
    try:
        if len(parts) == 1:
            values = [float(parts[0])]
            n = 1
        elif len(parts) == 3:
            lo, hi = float(parts[0]), float(parts[1])
            n = int(parts[2])
            values = []
        else:
            raise ValueError
    except ValueError:
        raise InputError(form) from None
    if len(parts) == 3:
        if not (math.isfinite(lo) and math.isfinite(hi)):
            raise InputError(f"{form}; LO and HI must be finite")
        if hi < lo:
            raise InputError(f"{form}; HI = {hi:g} is below LO = {lo:g}")
        if not 1 <= n <= MAX_POINTS_PER_AXIS:
            raise InputError(f"{form}; N = {n} must be in 1..{MAX_POINTS_PER_AXIS}")
        if n == 1 and hi != lo:
            raise InputError(f"{form}; N = 1 needs LO == HI")
        values = [float(v) for v in np.linspace(lo, hi, n)]
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"{form}; got a non-finite value")
    return values


class _Progress:
    """A rich bar on stderr when it is a terminal (nothing otherwise)."""

    def __init__(self, total: int) -> None:
        from rich.console import Console

        console = Console(stderr=True)
        self.bar: Any = None
        if console.is_terminal:
            from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

            self.bar = Progress(
                TextColumn("[bold]ahv envelope[/] trimming"),
                BarColumn(),
                MofNCompleteColumn(),
                TimeElapsedColumn(),
                console=console,
                transient=True,
            )
            self.task = self.bar.add_task("trim", total=total)
            self.bar.start()

    def __call__(self, done: int, total: int) -> None:
        if self.bar is not None:
            self.bar.update(self.task, completed=done)

    def stop(self) -> None:
        if self.bar is not None:
            self.bar.stop()
            self.bar = None


def _text_map(ds) -> list[str]:
    """Altitude rows (highest first) x Mach columns of one symbol per reason, and the legend."""
    reasons = ds.reason.values.astype(str)
    machs, alts = ds.mach.values, ds.altitude_m.values
    width = max(5, *(len(f"{m:.4g}") + 1 for m in machs))
    corner = "h [km] \\ M"
    lines = [f"{corner:>11}" + "".join(f"{m:>{width}.4g}" for m in machs)]
    for j in range(alts.size - 1, -1, -1):
        lines.append(f"{alts[j] / 1000:>11.4g}" + "".join(f"{_SYMBOLS[r]:>{width}}" for r in reasons[:, j]))
    present = [r for r in _SYMBOLS if r in set(reasons.ravel())]
    lines.append("  " + ", ".join(f"{_SYMBOLS[r]} {r}" for r in present))
    return lines


def envelope(
    model: Annotated[
        str, typer.Option(help="rigid or flexible (the weak model's modes; weak and strong also accepted).")
    ] = "rigid",
    mach: Annotated[str, typer.Option(help="Mach grid LO:HI:N, or one value.")] = "5:10:11",
    altitude_m: Annotated[
        str, typer.Option(help="Altitude grid LO:HI:N in metres, or one value.")
    ] = "20000:35000:7",
    source: Annotated[
        str, typer.Option(help="Force source of the trims: direct or table (Phi_choke is always direct).")
    ] = "direct",
    out: Annotated[Path, typer.Option(help="Output directory for envelope.nc, .csv and .png.")] = Path("."),
    plot: Annotated[bool, typer.Option("--plot/--no-plot", help="Write envelope.png (the maps).")] = True,
    vehicle_file: VehicleOption = None,
    viscous: ViscousOption = True,
    json_out: JsonOption = False,
) -> None:
    """Trim every Mach x altitude point, linearise the trims; say why a point does not trim.

    Per point: trimmed or the reason (throttle_limit, thermal_choking, ...), alpha, delta_e, Phi, Phi_choke
    and the margin, the unstable short-period root (and the beam modes for the flexible model).
    """
    from ahv.analysis.envelope import MODELS, REASONS, EnvelopeInterrupted, envelope_points, save_envelope
    from ahv.analysis.envelope import envelope as run_envelope
    from ahv.atmosphere import Z_MAX_M, Z_MIN_M
    from ahv.fileio import ensure_dir

    if model not in MODELS:
        raise InputError(f"--model={model!r} must be 'rigid' or 'flexible' (or 'weak', 'strong')")
    if source not in ("direct", "table"):
        raise InputError(f"--source={source!r} must be 'direct' or 'table'")
    machs = parse_grid("--mach", mach)
    alts = parse_grid("--altitude-m", altitude_m)
    if not all(m > 1.0 for m in machs):
        raise InputError(f"--mach={mach!r}: Mach must be > 1 (the force model is supersonic)")
    if not all(Z_MIN_M <= h <= Z_MAX_M for h in alts):
        raise InputError(
            f"--altitude-m={altitude_m!r}: altitudes must be in [{Z_MIN_M:g}, {Z_MAX_M:g}] m (US-1976)"
        )
    ensure_dir(out)  # before any work: an unwritable --out is bad input (exit 2)
    fm = force_model(vehicle_file, viscous)
    table = None
    if source == "table":
        from ahv.table import cached_table

        table = cached_table(fm)
    bar = _Progress(len(machs) * len(alts))
    try:
        ds = run_envelope(machs, alts, model=model, source=source, force_model=fm, table=table, progress=bar)
    except EnvelopeInterrupted as exc:  # keep what was done: the rest of the points are 'not_run'
        bar.stop()
        saved = save_envelope(exc.dataset, out)
        typer.echo(
            f"ahv: envelope: interrupted after {exc.done} of {exc.total} points; they are in "
            f"{saved['netcdf']} and {saved['csv']} (the others marked not_run)",
            err=True,
        )
        raise typer.Exit(130) from None
    finally:
        bar.stop()
    files = {k: str(v) for k, v in save_envelope(ds, out).items()}
    if plot:
        from ahv.analysis.envelope_plot import plot_envelope
        from ahv.fileio import atomic_write

        png = Path(out) / "envelope.png"
        atomic_write(png, lambda tmp: plot_envelope(ds, tmp))
        files["png"] = str(png)
    reasons = Counter(str(r) for r in ds.reason.values.ravel())
    n_trim = int(ds.trimmed.values.sum())
    if json_out:
        payload = {
            "model": model,
            "source": source,
            "phi_choke_source": "direct",
            "mach": [float(m) for m in ds.mach.values],
            "altitude_m": [float(h) for h in ds.altitude_m.values],
            "n_points": int(ds.trimmed.size),
            "n_trimmed": n_trim,
            "reasons": dict(reasons),
            "reason_codes": REASONS,
            "files": files,
            "points": envelope_points(ds),
        }
        typer.echo(json.dumps(payload, allow_nan=False))
        return
    typer.echo(
        f"ahv envelope: {model} model, {source} forces: {n_trim} of {ds.trimmed.size} points trim "
        f"({', '.join(f'{n} {r}' for r, n in reasons.most_common())})"
    )
    for line in _text_map(ds):
        typer.echo(line)
    typer.echo("wrote " + ", ".join(files.values()))


def register(app: typer.Typer) -> None:
    """Add the command of this module to ``app``."""
    command(app, envelope)
