"""``ahv reproduce``: regenerate the paper's Tables 1-2 and Figs. 2-4 into a report directory.

:func:`reproduce` runs a list of *tasks* (:data:`TASK_TITLES`) and writes into the output directory

========================  ====================================================================================
``report.html``           self-contained report (figures embedded as base64 PNG, no network needed)
``summary.json``          every number the report shows: paper value, ours, deviation, tolerance, mark
``figures/*.png``         Fig. 3 and Fig. 4 in the paper's eight-panel layout, the Fig. 2 comparison
``timeseries/*.nc|.csv``  the time histories of every scenario (netCDF4 and CSV, ``SimResult``)
========================  ====================================================================================

Robustness: the directory (and its parents) is created; one that cannot be written raises
:class:`~ahv.errors.InputError` before any work. ``summary.json`` is rewritten (atomically: temporary file +
``os.replace``) after every task, so an interruption or a failing task leaves everything finished so far on
disk with a summary that marks each task ``done``, ``failed``, ``interrupted``, ``skipped`` or ``not run``;
the report is written in every case (``KeyboardInterrupt`` is re-raised after that). Ctrl-C stops the run at
the next safe point (between tasks, or between a task's simulation, files and figure: a few seconds at
most; a first build of the force table runs to its end), never inside a C library; a second Ctrl-C stops
at once.

The *paper-matched plant* (:func:`reproduce`'s ``calibration``, default the shipped ``chen2020-matched``:
the calibration factors of :mod:`ahv.calibration` fitted to the paper's Tables 1-2) is run beside the
first-principles model by the ``matched_*`` tasks: Tables 1-2 and Figs. 3-4 again, under
``summary["matched"]``, clearly labelled and counted apart (``summary["matched"]["counts"]``), so that the
first-principles verdict (``summary["counts"]``) is that of the uncalibrated model alone.

``quick=True`` (``ahv reproduce --quick``) changes only the simulations: the direct force kernel instead of
the 7-D table (no table to build or load) and :data:`QUICK_DURATION_S` s instead of 100 s; the judging
criteria are the same. Tables 1-2 always use the direct (first-principles) forces.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import platform
import signal
import tempfile
import threading
import time
import traceback
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any, Protocol

from ahv.errors import InputError
from ahv.fileio import atomic_write
from ahv.report.paper import (
    DUPLICATED_ROW_MARK,
    PAPER_TABLE_1,
    PAPER_TABLE_2,
    TABLE1_QUANTITIES,
    TABLE2_TOLERANCE_PERCENT,
)

__all__ = [
    "QUICK_DURATION_S",
    "SCENARIOS",
    "TASK_TITLES",
    "Reporter",
    "count_marks",
    "prepare_output_dir",
    "reproduce",
    "task_names",
    "write_json_atomic",
]

QUICK_DURATION_S = 60.0
"""Simulated time [s] of every scenario in ``--quick`` mode (the full run uses the scenarios' 100 s)."""
QUICK_FORCE_SOURCE = "direct"
"""Force source of the simulations in ``--quick`` mode (no force table needed)."""
SCENARIOS = ("fig3", "fig4", "fig2a", "fig2b", "fig2c")
"""Built-in scenarios the report runs."""
SUMMARY_SCHEMA = "1"

TASK_TITLES = {
    "table1": "Table 1: trims (rigid, flexible) at M 8 / 26 km and M 6.5 / 24 km",
    "table2": "Table 2: modes of the rigid, weak and strong models at M 8 / 26 km",
    "envelope": "Flight envelope: where the design point sits (flexible trims, Mach 5-10 x 20-34 km)",
    "force_table": "7-D force table (load, or build once and cache)",
    "fig3": "Fig. 3: nominal SCFDM run",
    "fig4": "Fig. 4: perturbed and disturbed SCFDM run",
    "fig2a": "Fig. 2 (a): parameter-adaptive alpha law",
    "fig2b": "Fig. 2 (b): uncertainty estimation, large learning gain",
    "fig2c": "Fig. 2 (c): uncertainty estimation, small learning gain",
    "fig2": "Fig. 2: comparison of the alpha-loop laws",
    "matched_table1": "Paper-matched plant: Table 1 trims",
    "matched_table2": "Paper-matched plant: Table 2 modes at M 8 / 26 km",
    "matched_force_table": "Paper-matched plant: its 7-D force table (load, or build once and cache)",
    "matched_fig3": "Paper-matched plant: Fig. 3, nominal SCFDM run",
    "matched_fig4": "Paper-matched plant: Fig. 4, perturbed and disturbed SCFDM run",
    "beyond": "Beyond the paper: ptsmc_plus and the paper's controller on fig3-plus",
    "tuned": "Beyond the paper, tuned: the paper's gains, ptsmc-robust and ptsmc_plus on fig4-corners, a "
    "hold-out of fig4-mc and fig3",
}
"""Task name -> title, in run order."""
MATCHED_TASKS = tuple(n for n in TASK_TITLES if n.startswith("matched_"))
"""The tasks of the paper-matched plant (run when :func:`reproduce` has a ``calibration``)."""
MATCHED_CALIBRATION = "chen2020-matched"
"""The default calibration of the paper-matched plant (:mod:`ahv.calibration`)."""
_MATCHED_FIGS = {"matched_fig3": "fig3", "matched_fig4": "fig4"}
_NEEDS = {"fig2": ("fig2a", "fig2b", "fig2c")}
_MODEL_NAMES = {"rigid": "rigid", "weak": "WCFDM (weak)", "strong": "SCFDM (strong)"}
_FIG_FILES = {
    "fig3": "figures/fig3.png",
    "fig4": "figures/fig4.png",
    "fig2": "figures/fig2.png",
    "envelope": "figures/envelope.png",
    "matched_fig3": "figures/matched_fig3.png",
    "matched_fig4": "figures/matched_fig4.png",
    "beyond": "figures/beyond_fig3_plus.png",
    "tuned_fig3": "figures/tuned_fig3.png",
    "tuned_holdout": "figures/tuned_holdout.png",
}
ENVELOPE_GRID = {"mach": (5.0, 10.0, 11), "altitude_m": (20_000.0, 34_000.0, 8)}
"""The report's envelope grid (LO, HI, N): steps Mach 0.5 and 2 km, so both paper points are nodes."""
BEYOND_METRICS = (
    "V_settling_time_1ms_s", "V_overshoot_percent", "phi_saturation_time_s", "phi_cmd_excess_max",
    "phi_cmd_excess_time_s", "h_error_max_m", "eta_f_oscillatory_energy", "eta_a_oscillatory_energy",
)  # fmt: skip
"""Metrics of the "Beyond the paper" comparison (not judged against the paper: it is not the paper's)."""


class Reporter(Protocol):
    """Receives progress events (the CLI shows them with ``rich`` on stderr)."""

    def begin(self, tasks: Sequence[tuple[str, str]]) -> None:
        """The tasks ``(name, title)`` about to run."""

    def start(self, name: str) -> None:
        """Task ``name`` starts."""

    def finish(self, name: str, status: str, seconds: float, note: str = "") -> None:
        """Task ``name`` ended with ``status`` after ``seconds``."""

    def end(self) -> None:
        """All tasks ended (also after an interruption)."""


class _NullReporter:
    def begin(self, tasks: Sequence[tuple[str, str]]) -> None:
        pass

    def start(self, name: str) -> None:
        pass

    def finish(self, name: str, status: str, seconds: float, note: str = "") -> None:
        pass

    def end(self) -> None:
        pass


# --- files --------------------------------------------------------------------------------------------------
def write_json_atomic(path: str | os.PathLike[str], data: Any) -> Path:
    """Write ``data`` as indented JSON (NaN -> null) to ``path`` via a temporary file and ``os.replace``.

    Parameters
    ----------
    path : path-like
        Target file.
    data : Any
        JSON-able data (numpy scalars and non-finite floats are converted).

    Returns
    -------
    Path
    """
    from ahv.sim.results import to_jsonable

    text = json.dumps(to_jsonable(data), indent=1, allow_nan=False, ensure_ascii=False) + "\n"

    def write(tmp: str) -> None:
        Path(tmp).write_text(text, encoding="utf-8")

    return atomic_write(Path(path), write)


def write_text_atomic(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` via a temporary file and ``os.replace``."""

    def write(tmp: str) -> None:
        Path(tmp).write_text(text, encoding="utf-8")

    return atomic_write(Path(path), write)


def prepare_output_dir(out: str | os.PathLike[str]) -> Path:
    """Create ``out`` (with parents) and check that files can be written in it.

    Parameters
    ----------
    out : path-like
        Output directory.

    Returns
    -------
    Path
        The directory, absolute.

    Raises
    ------
    InputError
        The directory cannot be created or written (e.g. a path under a regular file, a read-only
        directory); the one-line message names the directory and the reason.
    """
    path = Path(out).expanduser().absolute()
    try:
        path.mkdir(parents=True, exist_ok=True)
        for sub in ("figures", "timeseries"):
            (path / sub).mkdir(exist_ok=True)
        fd, probe = tempfile.mkstemp(prefix=".ahv-write-test.", dir=path)
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        reason = exc.strerror or str(exc)
        raise InputError(f"cannot write the output directory {str(path)!r}: {reason}") from None
    return path


# --- marks --------------------------------------------------------------------------------------------------
def _rows_of(summary: dict) -> Iterable[tuple[str, dict]]:
    t1, t2 = summary.get("table1") or {}, summary.get("table2") or {}
    for r in t1.get("rows", []):
        yield "table1", r
    for r in t2.get("rows", []):
        yield "table2", r
    for r in t2.get("statements", []):
        yield "table2", r
    for fig in (summary.get("figures") or {}).values():
        for r in fig.get("checks", []):
            yield "figures", r


def count_marks(summary: dict) -> dict[str, dict[str, int]]:
    """Pass / miss / not-judged counts per section (``table1``, ``table2``, ``figures``) and ``total``.

    Parameters
    ----------
    summary : dict
        A summary as :func:`reproduce` writes it.

    Returns
    -------
    dict
        ``{section: {"pass": n, "miss": n, "not_judged": n}}``; ``info`` rows are not counted.
    """
    out = {s: {"pass": 0, "miss": 0, "not_judged": 0} for s in ("table1", "table2", "figures", "total")}
    for section, r in _rows_of(summary):
        mark = r.get("mark", "")
        key = "pass" if mark == "pass" else "miss" if mark == "miss" else None
        if key is None:
            if mark == "info":
                continue
            key = "not_judged"
        out[section][key] += 1
        out["total"][key] += 1
    return out


# --- provenance ---------------------------------------------------------------------------------------------
def _provenance(ctx: _Context, command: Sequence[str] | None) -> dict[str, Any]:
    from ahv.provenance import git_dirty
    from ahv.sim.results import provenance

    fm = ctx.force_model
    prov = provenance()
    prov |= {
        "git_dirty": git_dirty(),
        "python": platform.python_version(),
        "platform": platform.platform(),
        "cpu_count": os.cpu_count() or 0,
        "command": " ".join(command) if command else "",
        "mode": "quick" if ctx.quick else "full",
        "vehicle": "paper appendix (ahv default vehicle)",
        "vehicle_hash": fm.vehicle.hash(),
        "force_options": fm.options.to_dict(),
        "dynamics_options": dataclasses.asdict(ctx.dynamics_options),
        "tables_force_source": "direct (first-principles kernel)",
        "matched_calibration": ctx.matched.name if ctx.matched is not None else "none (not run)",
        "simulation_force_source": ctx.sim_force_source_text(),
        "quick_changes": (
            f"simulations on the direct force kernel, {QUICK_DURATION_S:g} s each instead of the scenarios' "
            "100 s on the 7-D table; the criteria are unchanged"
            if ctx.quick
            else "none (full run)"
        ),
    }
    return prov


# --- interrupts ---------------------------------------------------------------------------------------------
class _InterruptGuard:
    """Ctrl-C as a request: the first SIGINT sets a flag, checked at safe points (:meth:`check`).

    A ``KeyboardInterrupt`` raised asynchronously inside a C library (HDF5 while writing netCDF, LLVM while
    numba loads a cached kernel, a finaliser) can corrupt its state, so that the process later crashes
    instead of writing its summary. The guard raises ``KeyboardInterrupt`` only from :meth:`check`, between
    the steps of a task (after a simulation, after its files, after its figure) and between tasks. A
    second Ctrl-C raises at once (the previous behaviour). Installed only in the main thread and only when
    SIGINT has Python's default handler (an ignored SIGINT stays ignored).
    """

    def __init__(self) -> None:
        self.requested = False
        self._previous: Any = None
        self._installed = False

    def __enter__(self) -> _InterruptGuard:
        if threading.current_thread() is threading.main_thread():
            if signal.getsignal(signal.SIGINT) is signal.default_int_handler:
                self._previous = signal.signal(signal.SIGINT, self._handler)
                self._installed = True
        return self

    def _handler(self, signum: int, frame: Any) -> None:
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def check(self) -> None:
        """Raise ``KeyboardInterrupt`` if Ctrl-C was pressed since the run started."""
        if self.requested:
            raise KeyboardInterrupt

    def __exit__(self, *exc: Any) -> None:
        if self._installed:
            signal.signal(signal.SIGINT, self._previous)
            self._installed = False


# --- context ------------------------------------------------------------------------------------------------
@dataclass
class _Matched:
    """The paper-matched plant: its calibration, force model, force table, results and summary section."""

    name: str
    force_model: Any
    section: dict
    table: Any = None
    results: dict = field(default_factory=dict)


@dataclass
class _Context:
    out: Path
    quick: bool
    force_source: str | None
    summary: dict
    force_model: Any = None
    dynamics_options: Any = None
    scenarios: dict = field(default_factory=dict)
    results: dict = field(default_factory=dict)
    table: Any = None
    interrupts: _InterruptGuard = field(default_factory=_InterruptGuard)
    matched: _Matched | None = None
    tuned_runs: int = 0
    tuned_background: Any = None
    """The tuned comparison's campaigns flying in a child process (:class:`ahv.report.tuned.Background`),
    started by :meth:`start_tuned` (after fig3)."""
    table_builds: Any = None
    """The force tables not cached yet, building in a child process (:class:`ahv.report.background
    .TableBuilds`) while the first parts run."""

    def simulate(self, s: Any, **kwargs: Any) -> Any:
        """``simulate(s)`` with the report's force model, and its table when ``s`` flies on the table."""
        from ahv.sim.simulate import simulate

        table = self.table if s.force_source == "table" else None
        return simulate(s, force_model=self.force_model, table=table, **kwargs)

    def checkpoint(self) -> None:
        """A safe point to stop at after Ctrl-C (see :class:`_InterruptGuard`)."""
        self.interrupts.check()

    def start_tuned(self) -> None:
        """Start the tuned comparison's campaigns in the background (they fly on the core the report's
        next parts leave idle; :class:`ahv.report.tuned.Background`); a no-op in quick mode or once
        started."""
        if self.quick or self.tuned_background is not None:
            return
        from ahv.report.tuned import Background

        self.tuned_background = Background(self.out, self.tuned_runs, self.force_source)

    def scenario(self, name: str):
        from ahv.sim.scenario import load_scenario

        if name not in self.scenarios:
            s = load_scenario(name)
            update: dict[str, Any] = {}
            if self.quick:
                update |= {"duration_s": QUICK_DURATION_S, "force_source": QUICK_FORCE_SOURCE}
            if self.force_source is not None:
                update["force_source"] = self.force_source
            self.scenarios[name] = s.model_copy(update=update) if update else s
        return self.scenarios[name]

    def needs_table(self) -> bool:
        return any(self.scenario(n).force_source == "table" for n in SCENARIOS)

    def sim_force_source_text(self) -> str:
        sources = sorted({self.scenario(n).force_source for n in SCENARIOS})
        return ", ".join(sources)

    def add_file(self, path: Path) -> str:
        rel = path.relative_to(self.out).as_posix()
        files = self.summary["files"]
        if rel not in files:
            files.append(rel)
        return rel


# --- tasks --------------------------------------------------------------------------------------------------
def _table1_row(
    prow: dict, model: str, quantity: str, paper: float, ours: float | None, error: str
) -> dict[str, Any]:
    spec = TABLE1_QUANTITIES[quantity]
    relative = spec["relative"]
    if ours is None:
        dev = None
    elif relative:
        dev = 100.0 * (ours - paper) / abs(paper)
    else:
        dev = ours - paper
    tol = spec["tolerance"] if prow["judged"] else None
    if not prow["judged"]:
        mark = DUPLICATED_ROW_MARK
    elif dev is None:
        mark = "miss"
    else:
        mark = "pass" if abs(dev) <= tol else "miss"
    digits = spec["digits"]
    if relative:
        dev_fmt = "{:+.1f} %"
    else:
        dev_fmt = "{:+.4f}" if quantity == "phi" else "{:+.3f}"
    return {
        "id": f"{prow['row']}.{model}.{quantity}",
        "condition": prow["label"],
        "model": model,
        "quantity": spec["label"],
        "paper": paper,
        "ours": ours,
        "deviation": dev,
        "tolerance": tol,
        "mark": mark,
        "note": error,
        "formats": {
            "paper": "{:g}",  # as published
            "ours": digits,
            "deviation": dev_fmt,
            "tolerance": "±{:g} %" if relative else "±{:g}",
        },
    }


def _task_table1(ctx: _Context) -> None:
    ctx.summary["table1"] = _table1(ctx, ctx.force_model)


def _table1(ctx: _Context, force_model: Any) -> dict:
    """Table 1's rows (paper, ours, deviation, tolerance, mark) and the trims, for one plant."""
    from ahv.analysis.trim import trim
    from ahv.dynamics import DynamicModel
    from ahv.errors import AhvError

    models = {
        "rigid": DynamicModel("rigid", force_model, ctx.dynamics_options),
        "flexible": DynamicModel("weak", force_model, ctx.dynamics_options),
    }
    trims: dict[tuple, Any] = {}
    trim_rows = []
    for prow in PAPER_TABLE_1:
        cond = (prow["mach"], prow["altitude_m"])
        for model, dyn in models.items():
            if (cond, model) in trims:
                continue
            ctx.checkpoint()
            try:
                op = trim(dyn, *cond)
                trims[(cond, model)] = (op, "")
                trim_rows.append(
                    {
                        "id": f"M{cond[0]:g}_H{cond[1] / 1000:g}km.{model}",
                        "condition": f"Ma {cond[0]:g}, H {cond[1] / 1000:g} km",
                        "model": model,
                        "residual": op.residual,
                        "converged": bool(op.converged),
                        "formats": {"residual": "{:.1e}"},
                    }
                )
            except AhvError as exc:
                trims[(cond, model)] = (None, " ".join(str(exc).split()))
                trim_rows.append(
                    {
                        "id": f"M{cond[0]:g}_H{cond[1] / 1000:g}km.{model}",
                        "condition": f"Ma {cond[0]:g}, H {cond[1] / 1000:g} km",
                        "model": model,
                        "residual": None,
                        "converged": False,
                        "error": trims[(cond, model)][1],
                    }
                )
    rows = []
    for prow in PAPER_TABLE_1:
        for model in ("rigid", "flexible"):
            op, error = trims[((prow["mach"], prow["altitude_m"]), model)]
            for quantity, paper in prow[model].items():
                ours = None if op is None else float(getattr(op, quantity))
                rows.append(_table1_row(prow, model, quantity, paper, ours, error))
    return {
        "force_source": "direct",
        "note": "the flexible trim is the weak model's; the strong model shares it "
        "(paper remark under Table 1)",
        "rows": rows,
        "trims": trim_rows,
    }


def _eig_row(
    kind: str, label: str, index: int, part: str, paper: float, ours: float | None, note: str
) -> dict[str, Any]:
    tol = TABLE2_TOLERANCE_PERCENT[kind]
    dev = None if ours is None else 100.0 * (ours - paper) / abs(paper)
    mark = "miss" if dev is None or note else ("pass" if abs(dev) <= tol else "miss")
    return {
        "id": f"{kind}.{label.replace(' ', '_')}.{index}.{part}",
        "model": _MODEL_NAMES[kind],
        "mode": label,
        "part": part,
        "paper": paper,
        "ours": ours,
        "deviation": dev,
        "tolerance": tol,
        "mark": mark,
        "note": note,
        "formats": {"paper": "{:g}", "ours": "{:.4g}", "deviation": "{:+.1f} %", "tolerance": "±{:g} %"},
    }


def _task_table2(ctx: _Context) -> None:
    ctx.summary["table2"] = _table2(ctx, ctx.force_model)


def _table2(ctx: _Context, force_model: Any) -> dict:
    """Table 2's rows, the Sec. 2 statements and every eigenvalue, for one plant."""
    import warnings

    from ahv.analysis.linearize import linearize
    from ahv.analysis.modes import match_modes, modes
    from ahv.analysis.trim import trim
    from ahv.dynamics import DynamicModel
    from ahv.dynamics.coupling import PhysicalLimitWarning

    rows: list[dict] = []
    listing: dict[str, list] = {}
    found_by_kind: dict[str, list] = {}
    for kind in ("rigid", "weak", "strong"):
        ctx.checkpoint()
        with warnings.catch_warnings():  # a calibration's physical limits are reported in its own section
            warnings.simplefilter("ignore", PhysicalLimitWarning)
            dyn = DynamicModel(kind, force_model, ctx.dynamics_options)
        lin = linearize(dyn, trim(dyn, 8.0, 26_000.0))
        found = modes(lin)
        found_by_kind[kind] = found
        listing[kind] = [
            {
                "label": m.label,
                "real": m.real,
                "imag": m.imag,
                "wn_rad_s": m.wn_rad_s,
                "zeta": m.zeta,
                "dominant_state": m.dominant_state,
                "formats": {"real": "{:.4g}", "imag": "{:.4g}", "wn_rad_s": "{:.4g}", "zeta": "{:.4g}"},
            }
            for m in found
        ]
        for label, values in PAPER_TABLE_2[kind].items():
            matched = match_modes(values, [m for m in found if m.label == label])
            for i, (p, m) in enumerate(zip(values, matched, strict=True)):
                p = complex(p)
                missing = "no mode with this label" if m is None else ""
                if p.imag == 0.0:
                    note = missing or ("ours is an oscillatory pair" if m.pair else "")
                    rows.append(
                        _eig_row(kind, label, i, "lambda", p.real, None if m is None else m.real, note)
                    )
                else:
                    note = missing or ("" if m.pair else "ours is real")
                    for part, pv, ov in (
                        ("Re", p.real, None if m is None else m.real),
                        ("Im", p.imag, None if m is None else m.imag),
                    ):
                        rows.append(_eig_row(kind, label, i, part, pv, ov, note))
    statements = _table2_statements(found_by_kind)
    return {
        "force_source": "direct",
        "comparison": "real and imaginary parts judged separately, relative to the paper's value",
        "rows": rows,
        "statements": statements,
        "modes": listing,
    }


def _table2_statements(found: dict[str, list]) -> list[dict]:
    """Section 2's statements on Table 2: the unstable short period, and its ~40 % growth in the SCFDM."""
    from ahv.report.checks import row

    def sp_roots(kind: str) -> list[float]:
        return sorted(m.real for m in found[kind] if m.label == "short period" and not m.pair)

    out = []
    rigid = sp_roots("rigid")
    ok = len(rigid) == 2 and rigid[0] < 0.0 < rigid[1]
    out.append(
        row(
            "table2.rigid_short_period",
            "rigid short period: real pair, one root unstable",
            "-1.25 and +1.20",
            "yes" if ok else "no",
            "a real pair of opposite signs",
            "pass" if ok else "miss",
            fmt="{}",
        )
    )
    strong = sp_roots("strong")
    paper = 100.0 * (1.670 / 1.20 - 1.0)
    if rigid and strong and rigid[-1] > 0.0 and strong[-1] > 0.0:
        growth = 100.0 * (strong[-1] / rigid[-1] - 1.0)
        ok = 30.0 <= growth <= 50.0
    else:
        growth, ok = None, False
    out.append(
        row(
            "table2.short_period_growth",
            "unstable short-period root, SCFDM vs rigid",
            f"'increases almost 40 %' ({paper:.1f} % in Table 2)",
            growth,
            "+30 % to +50 %",
            "pass" if ok else "miss",
            fmt="{:+.1f} %",
        )
    )
    return out


def _task_envelope(ctx: _Context) -> None:
    """Where the design point sits: the flexible model's trimmable region over a coarse grid (direct forces,
    no linearisation: ~1-2 s), the paper's two trim conditions marked, and how far each is from the edge."""
    import numpy as np

    from ahv.analysis.envelope import envelope
    from ahv.analysis.envelope_plot import PAPER_POINTS, plot_envelope

    machs, alts = (np.linspace(*ENVELOPE_GRID[k]) for k in ("mach", "altitude_m"))
    ds = envelope(machs, alts, model="flexible", force_model=ctx.force_model,
                  dynamics_options=ctx.dynamics_options, linear=False)  # fmt: skip
    ctx.checkpoint()
    title = "Where the design point sits: flexible trims, direct forces"
    png = _save_png(ctx, _FIG_FILES["envelope"],
                    lambda p: plot_envelope(ds, p, panels=("region", "phi_margin"), title=title))  # fmt: skip
    reasons = [str(r) for r in ds.reason.values.ravel()]
    points = []
    for label, mach, h in PAPER_POINTS:
        col = ds.sel(mach=mach)
        p = col.sel(altitude_m=h)
        trimmed = col.altitude_m.values[col.trimmed.values]
        above = [(float(a), str(r)) for a, r in zip(col.altitude_m.values, col.reason.values, strict=True)
                 if a > h and str(r) != "trimmed"]  # fmt: skip
        first = f"{above[0][1]} at {above[0][0] / 1000:g} km" if above else "trims up to the grid's top"
        points.append(
            {
                "id": f"M{mach:g}_H{h / 1000:g}km",
                "condition": label,
                "trimmed": bool(p.trimmed),
                "reason": str(p.reason.item()),
                "phi": float(p.phi),
                "phi_choke": float(p.phi_choke),
                "phi_margin": float(p.phi_margin),
                "ceiling_km": float(trimmed.max()) / 1000.0 if trimmed.size else None,
                "above": first,
                "formats": {k: "{:.4f}" for k in ("phi", "phi_choke", "phi_margin")} | {"ceiling_km": "{:g}"},
            }
        )
    step_m, step_h = machs[1] - machs[0], (alts[1] - alts[0]) / 1000
    ctx.summary["envelope"] = {
        "png": png,
        "model": "flexible (weak; the strong model shares its trims)",
        "force_source": "direct",
        "grid": f"Mach {machs[0]:g}-{machs[-1]:g} by {step_m:g} x altitude {alts[0] / 1000:g}-"
        f"{alts[-1] / 1000:g} km by {step_h:g} km",
        "n_points": len(reasons),
        "n_trimmed": reasons.count("trimmed"),
        "reasons": {r: reasons.count(r) for r in dict.fromkeys(reasons)},
        "points": points,
    }


def _task_force_table(ctx: _Context) -> None:
    if ctx.table_builds is not None:
        ctx.table_builds.wait("force_table", ctx.checkpoint)
    ctx.table, ctx.summary["provenance"]["force_table"] = _force_table(ctx.force_model)


def _force_table(force_model: Any) -> tuple[Any, dict]:
    """The cached default-grid table of ``force_model`` (keyed by its vehicle, calibration included)."""
    from ahv.table import cached_table

    t0 = time.perf_counter()
    table = cached_table(force_model, progress=False)
    attrs = dict(getattr(table, "attrs", {}) or {})
    return table, {
        "grid": "default",
        "cache_key": str(attrs.get("cache_key", "")),
        "created_utc": str(attrs.get("created_utc", "")),
        "load_or_build_seconds": time.perf_counter() - t0,
    }


def _envelope_note(result: Any, table: Any) -> str:
    """Which table axis the last sample of a run that left the table's range presses against."""
    if table is None or result.t.size == 0:
        return ""
    try:
        from ahv.atmosphere import us1976
        from ahv.units import DEG

        axes = table.info()["axes"]
        h = float(result["h"][-1])
        state = {
            "altitude_m": h,
            "mach": float(result["V"][-1]) / us1976(h).speed_of_sound,
            "alpha_deg": float(result["alpha"][-1]) / DEG,
            "eta_f": float(result["eta_f"][-1]),
            "eta_a": float(result["eta_a"][-1]),
            "delta_e_deg": float(result["delta_e"][-1]) / DEG,
            "phi": float(result["phi"][-1]),
        }
    except Exception:  # noqa: BLE001 - a diagnostic only
        return ""
    near = []
    for name, value in state.items():
        ax = axes.get(name)
        if not ax:
            continue
        lo, hi, step = float(ax["start"]), float(ax["stop"]), float(ax["step"])
        if value >= hi - 0.05 * step or value <= lo + 0.05 * step:
            near.append(f"{name} = {value:.4g} at the table's edge [{lo:g}, {hi:g}]")
    return "; ".join(near)


def _scenario_entry(name: str, result: Any, files: dict, metrics: dict, table: Any) -> dict[str, Any]:
    from ahv.sim.metrics import METRIC_UNITS

    s = result.scenario
    shown = (
        "V_rise_time_s",
        "V_settling_time_1ms_s",
        "V_overshoot_percent",
        "final_V_error_m_s",
        "alpha_rise_time_s",
        "alpha_overshoot_deg",
        "alpha_settling_time_s",
        "final_alpha_error_deg",
        "phi_saturation_time_s",
        "delta_e_saturation_time_s",
        "eta_f_peak",
        "eta_a_peak",
        "eta_f_oscillatory_energy",
        "eta_a_oscillatory_energy",
    )
    metric_rows = []
    for key in shown:
        value = metrics.get(key)
        value = float(value) if isinstance(value, float) and math.isfinite(value) else None
        metric_rows.append(
            {
                "id": f"{name}.{key}",
                "metric": key,
                "unit": METRIC_UNITS.get(key, ""),
                "value": value,
                "formats": {"value": "{:.4g}"},
            }
        )
    note = ""
    if result.status == "envelope" and s.force_source == "table":
        note = _envelope_note(result, table)
    return {
        "scenario": name,
        "description": s.description,
        "calibration": s.calibration or "none (first principles)",
        "model": s.model,
        "force_source": s.force_source,
        "duration_s": s.duration_s,
        "dt_s": s.dt_s,
        "save_rate_hz": s.save_rate_hz,
        "status": result.status,
        "message": result.message,
        "envelope_note": note,
        "simulated_s": float(result.t[-1]) if result.t.size else 0.0,
        "wall_time_s": float(result.info.get("wall_time_s", math.nan)),
        "files": files,
        "metrics": metric_rows,
        "formats": {
            "duration_s": "{:g} s",
            "dt_s": "{:g} s",
            "save_rate_hz": "{:g} Hz",
            "simulated_s": "{:.2f} s",
            "wall_time_s": "{:.2f} s",
        },
    }


def _save_png(ctx: _Context, rel: str, plot: Callable[[Path], Any]) -> str:
    path = ctx.out / rel

    def write(tmp: str) -> None:
        plot(Path(tmp))

    atomic_write(path, write)
    return ctx.add_file(path)


def _run_scenario(ctx: _Context, name: str, matched: bool = False) -> Any:
    import warnings

    from ahv.dynamics.coupling import PhysicalLimitWarning
    from ahv.sim.metrics import compute_metrics
    from ahv.sim.simulate import simulate

    s = ctx.scenario(name)
    fm, table, section, results, where = ctx.force_model, ctx.table, ctx.summary, ctx.results, "timeseries"
    if matched:
        m = ctx.matched
        assert m is not None
        s = s.model_copy(update={"calibration": m.name})
        fm, table, section, results, where = (
            m.force_model,
            m.table,
            m.section,
            m.results,
            "timeseries/matched",
        )
    table = table if s.force_source == "table" else None
    with warnings.catch_warnings():  # a calibration's broken limits are listed in its own section
        warnings.simplefilter("ignore", PhysicalLimitWarning)
        result = simulate(s, force_model=fm, table=table)
    ctx.checkpoint()
    saved = result.save(ctx.out / where, ("netcdf", "csv"))
    files = {fmt: ctx.add_file(p) for fmt, p in saved.items()}
    ctx.checkpoint()
    results[name] = result
    section["scenarios"][name] = _scenario_entry(name, result, files, compute_metrics(result), table)
    return result


def _figure_task(fig: str, matched: bool = False) -> Callable[[_Context], None]:
    def run(ctx: _Context) -> None:
        from ahv.report.checks import figure_checks
        from ahv.sim.plots import plot_fig3, plot_fig4

        section = ctx.matched.section if matched and ctx.matched is not None else ctx.summary
        result = _run_scenario(ctx, fig, matched)
        plot = plot_fig3 if fig == "fig3" else plot_fig4
        png = _save_png(ctx, _FIG_FILES[f"matched_{fig}" if matched else fig], lambda p: plot(result, p))
        ctx.checkpoint()
        ref = None
        if fig == "fig4" and "fig3" in section["scenarios"]:
            ref_rows = section["scenarios"]["fig3"]["metrics"]
            ref = next((r["value"] for r in ref_rows if r["metric"] == "V_settling_time_1ms_s"), None)
            ref = math.nan if ref is None else ref
        section["figures"][fig] = {
            "png": png,
            "scenarios": [fig],
            "checks": figure_checks(fig, result, ref),
        }

    return run


def _task_matched_table1(ctx: _Context) -> None:
    assert ctx.matched is not None
    ctx.matched.section["table1"] = _table1(ctx, ctx.matched.force_model)


def _task_matched_table2(ctx: _Context) -> None:
    assert ctx.matched is not None
    ctx.matched.section["table2"] = _table2(ctx, ctx.matched.force_model)


def _task_matched_force_table(ctx: _Context) -> None:
    assert ctx.matched is not None
    if ctx.table_builds is not None:
        ctx.table_builds.wait("matched_force_table", ctx.checkpoint)
    ctx.matched.table, ctx.matched.section["force_table"] = _force_table(ctx.matched.force_model)


def _scenario_task(name: str) -> Callable[[_Context], None]:
    def run(ctx: _Context) -> None:
        _run_scenario(ctx, name)

    return run


def _task_fig2(ctx: _Context) -> None:
    from ahv.report.checks import fig2_checks
    from ahv.sim.plots import plot_comparison

    runs = {n: ctx.results[n] for n in ("fig2a", "fig2b", "fig2c")}
    labels = {}
    for n, r in runs.items():
        c = r.scenario.controller
        law = (
            "parameter adaptive"
            if c.alpha_law == "parameter_adaptive"
            else (f"uncertainty estimation, lambda = {c.alpha_learning_gain:g}")
        )
        labels[f"{n}: {law}"] = r
    png = _save_png(ctx, _FIG_FILES["fig2"], lambda p: plot_comparison(labels, p))
    ctx.summary["figures"]["fig2"] = {"png": png, "scenarios": list(runs), "checks": fig2_checks(runs)}


def _task_beyond(ctx: _Context) -> None:
    """The paper's controller and ``ptsmc_plus`` on fig3-plus (the velocity step with the altitude held):
    a small, separate comparison, not a verdict on the paper (docs/controller.md, "Beyond the paper")."""
    from ahv.control.ptsmc import PTSMCConfig
    from ahv.sim.metrics import METRIC_UNITS, compute_metrics
    from ahv.sim.plots import plot_comparison

    s = ctx.scenario("fig3-plus")
    runs = {}
    for label, ctrl in (("paper's controller (ptsmc)", PTSMCConfig()), ("ptsmc_plus", None)):
        runs[label] = ctx.simulate(s, controller=ctrl)
        ctx.checkpoint()
    ctx.results["fig3-plus"] = runs["ptsmc_plus"]
    png = _save_png(
        ctx,
        _FIG_FILES["beyond"],
        lambda p: plot_comparison(
            runs, p, panels=("V", "phi", "h", "eta_f"), title="fig3-plus: ptsmc vs ptsmc_plus"
        ),
    )
    metrics = {label: compute_metrics(r) for label, r in runs.items()}
    ctx.summary["beyond"] = {
        "scenario": s.name,
        "png": png,
        "statuses": {label: r.status for label, r in runs.items()},
        "rows": [
            {"metric": k, "unit": METRIC_UNITS[k], **{label: float(m[k]) for label, m in metrics.items()}}
            for k in BEYOND_METRICS
        ],
    }


def _task_tuned(ctx: _Context) -> None:
    """The paper's gains, the tuned ``ptsmc-robust`` and ``ptsmc_plus`` side by side (:mod:`ahv.report.tuned`:
    fig3, and unless ``quick`` the fig4 corners and a hold-out of fig4-mc's dispersions)."""
    from ahv.report.tuned import CONTROLLERS, plot_margin_bins, tuned_comparison
    from ahv.sim.plots import plot_comparison

    section, fig3, dirs = tuned_comparison(
        ctx.out,
        runs=ctx.tuned_runs,
        quick=ctx.quick,
        scenario=ctx.scenario,
        simulate_run=ctx.simulate,
        force_source=ctx.force_source,
        fig3_paper=ctx.results.get("fig3"),
        fig3_plus=ctx.results.get("fig3-plus"),
        checkpoint=ctx.checkpoint,
        background=ctx.tuned_background,
    )
    for d in dirs.values():
        ctx.add_file(d / "campaign.nc")
    section["fig3_png"] = _save_png(
        ctx,
        _FIG_FILES["tuned_fig3"],
        lambda p: plot_comparison(
            {f"{CONTROLLERS[k]} ({section['fig3_scenarios'][k]})": r for k, r in fig3.items()},
            p,
            panels=("V", "alpha", "phi", "h"),
            title="fig3: the paper's gains, ptsmc-robust, ptsmc_plus (fig3-plus)",
        ),
    )
    section["holdout_png"] = None
    if section["margin_rows"]:
        title = (f"hold-out of fig4-mc's dispersions: {section['holdout_runs']} runs, seed "
                 f"{section['holdout_seed']}")  # fmt: skip
        section["holdout_png"] = _save_png(
            ctx,
            _FIG_FILES["tuned_holdout"],
            lambda p: plot_margin_bins(section["margin_rows"], CONTROLLERS, p, title),
        )
    ctx.summary["tuned"] = section


_TASK_FUNCS: dict[str, Callable[[_Context], None]] = {
    "table1": _task_table1,
    "table2": _task_table2,
    "envelope": _task_envelope,
    "force_table": _task_force_table,
    "fig3": _figure_task("fig3"),
    "fig4": _figure_task("fig4"),
    "fig2a": _scenario_task("fig2a"),
    "fig2b": _scenario_task("fig2b"),
    "fig2c": _scenario_task("fig2c"),
    "fig2": _task_fig2,
    "matched_table1": _task_matched_table1,
    "matched_table2": _task_matched_table2,
    "matched_force_table": _task_matched_force_table,
    "matched_fig3": _figure_task("fig3", matched=True),
    "matched_fig4": _figure_task("fig4", matched=True),
    "beyond": _task_beyond,
    "tuned": _task_tuned,
}


def task_names() -> tuple[str, ...]:
    """All task names in run order (``force_table`` and ``matched_force_table`` run only when a simulation
    uses the table; the ``matched_*`` tasks only with a ``calibration``)."""
    return tuple(TASK_TITLES)


# --- runner -------------------------------------------------------------------------------------------------
def _now() -> str:
    return datetime.now(UTC).isoformat(timespec="seconds")


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


def _write(ctx: _Context) -> None:
    ctx.summary["counts"] = count_marks(ctx.summary)
    if ctx.summary.get("matched"):
        ctx.summary["matched"]["counts"] = count_marks(ctx.summary["matched"])
    done = [t for t in ctx.summary["tasks"] if t["status"] == "done"]
    ctx.summary["provenance"]["total_task_seconds"] = sum(t["seconds"] or 0.0 for t in done)
    for rel in ("summary.json", "report.html"):
        if rel not in ctx.summary["files"]:
            ctx.summary["files"].append(rel)
    write_json_atomic(ctx.out / "summary.json", ctx.summary)


def _write_report(ctx: _Context) -> None:
    from ahv.report.html import render_report

    _write(ctx)
    write_text_atomic(ctx.out / "report.html", render_report(ctx.summary, ctx.out))


def _start_table_builds(ctx: _Context, names: list[str], calibration: str | None) -> None:
    """Build the force tables the run needs and the cache lacks in a child process, the first-principles
    plant's first (:class:`ahv.report.background.TableBuilds`): from an empty cache they are ~24 s each on
    2 cores, and the parts before them (Table 1's trims, the envelope, fig3's compilation) leave a core
    idle."""
    from ahv.report.background import TableBuilds

    plants = {}
    if "force_table" in names:
        plants["force_table"] = (ctx.force_model, "-")
    if "matched_force_table" in names and ctx.matched is not None:  # set only with a calibration
        plants["matched_force_table"] = (ctx.matched.force_model, str(calibration))
    if plants:
        builds = TableBuilds(plants, ctx.out / "logs" / "force-tables.txt")
        ctx.table_builds = builds if builds.child is not None else None


def _matched_calibration(calibration: str | None) -> Any:
    """The Calibration of ``calibration`` (None for no matched plant); a bad one is an InputError."""
    from ahv.calibration import NONE_NAMES, load_calibration
    from ahv.errors import ConfigError

    if calibration is None or calibration in NONE_NAMES:
        return None
    try:
        return load_calibration(calibration)
    except ConfigError as exc:
        raise InputError(str(exc)) from None


def _matched_plant(ctx: _Context, name: str, cal: Any) -> _Matched:
    """The paper-matched plant and its summary section: the factors, their plausibility and the physical
    limits of the inertial coupling (:mod:`ahv.dynamics.coupling`), filled by the ``matched_*`` tasks."""
    from ahv.calibration import DEFAULT_CALIBRATION, FACTORS
    from ahv.dynamics.coupling import coupling_limits

    fm = ctx.force_model.with_calibration(cal)
    limits = coupling_limits(fm.vehicle, ctx.dynamics_options.psi_a_sign)
    implausible = cal.implausible()
    factors = []
    for f, meta in FACTORS.items():
        lo, hi = (0.0, limits.cauchy_schwarz_limit) if f == "inertial_coupling" else meta["plausible"]
        reason = "; ".join(limits.violations) if f == "inertial_coupling" else implausible.get(f, "")
        factors.append(
            {
                "id": f"factor.{f}",
                "factor": f,
                "value": getattr(cal, f),
                "default": getattr(DEFAULT_CALIBRATION, f),
                "plausible_low": lo,
                "plausible_high": hi,
                "plausible": not reason,
                "reason": reason,
                "acts_on": meta["acts_on"],
                "formats": {"value": "{:.4g}", "default": "{:g}", "plausible_low": "{:.4g}",
                            "plausible_high": "{:.4g}"},
            }
        )  # fmt: skip
    section = {
        "calibration": name,
        "label": f"paper-matched plant (calibration {name}): NOT the first-principles model",
        "note": "the calibration factors of ahv.calibration fitted to the paper's Tables 1-2 at M 8 / 26 km "
        "(docs/fidelity.md); counted apart from the first-principles verdict",
        "factors": factors,
        "upper_surface": cal.upper_surface,
        "coupling_limits": limits.to_dict(),
        "vehicle_hash": fm.vehicle.hash(),
        "counts": {},
        "table1": None,
        "table2": None,
        "scenarios": {},
        "figures": {},
    }
    return _Matched(name, fm, section)


def reproduce(
    out: str | os.PathLike[str] = "reproduction",
    *,
    quick: bool = False,
    only: Iterable[str] | None = None,
    force_source: str | None = None,
    reporter: Reporter | None = None,
    command: Sequence[str] | None = None,
    calibration: str | None = MATCHED_CALIBRATION,
    tuned_runs: int | None = None,
) -> dict[str, Any]:
    """Regenerate the paper's Tables 1-2 and Figs. 2-4 into ``out`` (files: module docstring).

    Parameters
    ----------
    out : path-like, default "reproduction"
        Output directory (created with its parents).
    quick : bool
        Shorter simulations on the direct forces (:data:`QUICK_DURATION_S`, :data:`QUICK_FORCE_SOURCE`).
    only : iterable of str, optional
        Run only these tasks (names of :data:`TASK_TITLES`; tasks they need are added).
    force_source : {"direct", "table"}, optional
        Force source of every simulation (default: each scenario's own, or direct with ``quick``).
    reporter : Reporter, optional
        Progress events (default: none).
    command : sequence of str, optional
        The command line, recorded in the provenance.
    calibration : str, optional
        The paper-matched plant's calibration (a shipped name or a file, :func:`ahv.calibration.
        load_calibration`), run by the ``matched_*`` tasks beside the first-principles model; ``None`` or
        ``"none"``: no matched plant. Default :data:`MATCHED_CALIBRATION`.
    tuned_runs : int, optional
        Hold-out runs per controller of the ``tuned`` task (default :data:`ahv.report.tuned.HOLDOUT_RUNS`;
        0: none; 1000: the ``ptsmc-robust`` study's whole hold-out). Not run with ``quick``.

    Returns
    -------
    dict
        The summary (as written to ``summary.json``); ``summary["tasks"]`` has each task's ``status``
        (``"done"``, ``"failed"``, ``"skipped"``) and ``seconds``; marks and counts under ``counts``.

    Raises
    ------
    InputError
        Unknown task or force source, a bad calibration, or an output directory that cannot be written
        (before any work).
    KeyboardInterrupt
        Re-raised after ``summary.json`` (marking the current task ``interrupted`` and the rest ``not
        run``) and ``report.html`` with the finished parts have been written. A Ctrl-C (SIGINT) is
        deferred to the next safe point of the run (module docstring).
    """
    from ahv.dynamics.eom import DynamicsOptions
    from ahv.forces.model import ForceModel

    if force_source not in (None, "direct", "table"):
        raise InputError(f"force_source={force_source!r} must be 'direct' or 'table'")
    if tuned_runs is None:
        from ahv.report.tuned import HOLDOUT_RUNS

        tuned_runs = HOLDOUT_RUNS
    if isinstance(tuned_runs, bool) or not isinstance(tuned_runs, int) or not 0 <= tuned_runs <= 100_000:
        raise InputError(f"tuned_runs={tuned_runs!r} must be an integer in [0, 100000]")
    only = None if only is None else [str(n) for n in only]
    wanted = set(TASK_TITLES) if only is None else set(only)
    unknown = wanted - set(TASK_TITLES)
    if unknown:
        raise InputError(f"unknown task(s) {', '.join(sorted(unknown))}; valid: {', '.join(TASK_TITLES)}")
    for name in list(wanted):
        wanted |= set(_NEEDS.get(name, ()))
    matched_calibration = _matched_calibration(calibration)
    if matched_calibration is None:
        asked = sorted(wanted & set(MATCHED_TASKS)) if only is not None else []
        if asked:
            raise InputError(f"task(s) {', '.join(asked)} need a calibration (the paper-matched plant)")
        wanted -= set(MATCHED_TASKS)
    out_dir = prepare_output_dir(out)
    reporter = reporter or _NullReporter()
    summary: dict[str, Any] = {
        "schema_version": SUMMARY_SCHEMA,
        "title": "ahv reproduction of Chen, Lin, Ma, Jin & Xu (2020), Int. J. Aerospace Eng.",
        "mode": "quick" if quick else "full",
        "complete": False,
        "interrupted": False,
        "started_utc": _now(),
        "finished_utc": None,
        "counts": {},
        "provenance": {},
        "tasks": [],
        "table1": None,
        "table2": None,
        "envelope": None,
        "scenarios": {},
        "figures": {},
        "matched": None,
        "tuned": None,
        "modelling_choices": [],
        "files": [],
    }
    ctx = _Context(
        out_dir, quick, force_source, summary, ForceModel(), DynamicsOptions(), tuned_runs=tuned_runs
    )
    if matched_calibration is not None:
        ctx.matched = _matched_plant(ctx, str(calibration), matched_calibration)
        summary["matched"] = ctx.matched.section
    for table_task, figs in (("force_table", SCENARIOS), ("matched_force_table", tuple(_MATCHED_FIGS))):
        if only is None or table_task not in only:
            wanted.discard(table_task)  # needed only by simulations on the table (added below)
        if ctx.needs_table() and any(n in wanted for n in figs):
            wanted.add(table_task)
    names = [n for n in TASK_TITLES if n in wanted]
    summary["provenance"] = _provenance(ctx, command)
    from ahv.report.choices import modelling_choices

    summary["modelling_choices"] = modelling_choices(
        ctx.force_model, ctx.dynamics_options, {n: ctx.scenario(n) for n in SCENARIOS}
    )
    summary["tasks"] = [
        {"name": n, "title": TASK_TITLES[n], "status": "pending", "seconds": None, "error": None}
        for n in names
    ]
    tasks = {t["name"]: t for t in summary["tasks"]}
    _write(ctx)
    reporter.begin([(n, TASK_TITLES[n]) for n in names])
    # The tuned campaigns start once fig3 has compiled the closed loop on the table (else once the table
    # exists; else at once). Started with the table, from an empty numba cache, the child's compiling
    # slowed fig3's (on the critical path; the matched table builds then too): fig3 32-40 -> 52 s.
    start_tuned_after = None
    if "tuned" in names:
        start_tuned_after = next((n for n in ("fig3", "force_table") if n in names), "")
    t0 = time.perf_counter()
    try:
        with ctx.interrupts:
            _start_table_builds(ctx, names, calibration)
            if start_tuned_after == "":
                ctx.start_tuned()
            for name in names:
                ctx.checkpoint()
                task = tasks[name]
                needs = list(_NEEDS.get(name, ()))
                table_task = "matched_force_table" if name in _MATCHED_FIGS else "force_table"
                scenario = _MATCHED_FIGS.get(name, name)
                if (
                    scenario in SCENARIOS
                    and table_task in tasks
                    and ctx.scenario(scenario).force_source == "table"
                ):
                    needs.append(table_task)
                missing = [n for n in needs if tasks.get(n, {}).get("status") != "done"]
                if missing:
                    task |= {"status": "skipped", "seconds": 0.0, "error": f"needs {', '.join(missing)}"}
                    _write(ctx)
                    reporter.finish(name, "skipped", 0.0, task["error"])
                    continue
                task["status"] = "running"
                reporter.start(name)
                t0 = time.perf_counter()
                try:
                    _TASK_FUNCS[name](ctx)
                except Exception as exc:  # noqa: BLE001 - a failing task must not lose the others
                    task |= {"status": "failed", "seconds": time.perf_counter() - t0, "error": _one_line(exc),
                             "traceback": traceback.format_exc()}  # fmt: skip
                else:
                    task |= {"status": "done", "seconds": time.perf_counter() - t0}
                _write(ctx)
                reporter.finish(name, task["status"], task["seconds"], task["error"] or "")
                if name == start_tuned_after:
                    ctx.start_tuned()
            summary["complete"] = all(t["status"] == "done" for t in summary["tasks"])
    except KeyboardInterrupt:
        summary["interrupted"] = True
        for t in summary["tasks"]:
            if t["status"] == "running":
                t |= {"status": "interrupted", "seconds": time.perf_counter() - t0}
                reporter.finish(t["name"], "interrupted", t["seconds"])
            elif t["status"] == "pending":
                t["status"] = "not run"
        raise
    finally:
        for child in (ctx.tuned_background, ctx.table_builds):
            if child is not None:
                child.close()
        summary["finished_utc"] = _now()
        try:
            _write_report(ctx)
        finally:
            reporter.end()
    return summary
