"""The worker side of a campaign: run one dispersed scenario and return its decimated record and metrics.

:func:`run_task` runs in whatever process an executor chooses (the driver, a spawned pool process, a Dask
worker). It never raises for a failing run: an exception anywhere (scenario validation, trim, simulation,
metrics) becomes an outcome with status ``"error"`` and the exception's message, so a failed run is
recorded, never dropped.

Each process keeps the force table it loaded (:func:`ahv.table.cached_table`, memory-mapped) and reuses it
for all its runs; the first load on a machine takes a file lock so that several fresh workers do not write
the table's cache files at the same time.
"""

from __future__ import annotations

import math
import os
import socket
import tempfile
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Literal

import numpy as np

__all__ = ["Fault", "RunOutcome", "RunTask", "run_task", "warm_up"]

_LOCK = threading.RLock()
_CACHE: dict[str, Any] = {}


@dataclass(frozen=True)
class Fault:
    """Fault injection for testing fault tolerance (never set by a campaign file or the CLI).

    Parameters
    ----------
    kind : {"exit", "raise", "sleep"}
        ``exit``: the worker process dies (``os._exit``) at the start of the run, like a killed worker;
        ``raise``: the run raises ``RuntimeError``; ``sleep``: the run sleeps ``delay_s`` first.
    runs : tuple of int
        Run indices the fault applies to.
    marker : str, optional
        A file path: the fault fires only once over all processes, in the first run that creates this file
        (so the retried run succeeds).
    delay_s : float
        Sleep of ``kind="sleep"`` [s].
    """

    kind: Literal["exit", "raise", "sleep"]
    runs: tuple[int, ...] = ()
    marker: str | None = None
    delay_s: float = 0.0

    def fire(self, index: int) -> None:
        """Apply the fault if it targets run ``index`` (and, with a marker, has not fired yet)."""
        if index not in self.runs:
            return
        if self.marker is not None:
            try:
                fd = os.open(self.marker, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
            except FileExistsError:
                return
            os.write(fd, f"{os.getpid()} run {index}\n".encode())
            os.close(fd)
        if self.kind == "exit":
            os._exit(17)
        if self.kind == "raise":
            raise RuntimeError(f"injected fault in run {index}")
        time.sleep(self.delay_s)


@dataclass(frozen=True)
class RunTask:
    """One run to execute: index, scenario (a plain dict), channels to keep, decimation, optional fault."""

    index: int
    scenario: dict[str, Any]
    channels: tuple[str, ...]
    decimate: int = 1
    fault: Fault | None = None


@dataclass
class RunOutcome:
    """What a worker returns for one run.

    Attributes
    ----------
    index : int
        Run index.
    status : {"ok", "diverged", "envelope", "error"}
        How the run ended (``error``: it raised, or its worker died too often).
    message : str
        One line explaining a status other than ``ok``.
    t : ndarray, shape (rows,)
        Saved (decimated) times [s]; shorter than the campaign's time axis when the run stopped early.
    data : ndarray, shape (rows, n_channels)
        Saved samples, columns in the task's channel order (SI units, radians).
    metrics : dict of str to float
        :func:`ahv.sim.metrics.compute_metrics` on the full-rate record (NaN for an ``error`` run).
    wall_time_s : float
        Time spent in the worker.
    worker : str
        ``host:pid`` of the process that ran it.
    attempts : int
        How many times the run was started (> 1 after a worker died).
    """

    index: int
    status: str
    message: str = ""
    t: np.ndarray = field(default_factory=lambda: np.empty(0))
    data: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    metrics: dict[str, float] = field(default_factory=dict)
    wall_time_s: float = 0.0
    worker: str = ""
    attempts: int = 1


def _where() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


def _force_model(calibration: str | None = None):
    """This process's force model, per calibration (a scenario's ``calibration``; None: uncalibrated)."""
    with _LOCK:
        key = ("force_model", calibration)
        if key not in _CACHE:
            from ahv.calibration import load_calibration
            from ahv.forces.model import ForceModel

            _CACHE[key] = ForceModel().with_calibration(load_calibration(calibration))
        return _CACHE[key]


def _table(calibration: str | None = None):
    """This process's force table per calibration (loaded once, under a machine-wide file lock on first
    use)."""
    with _LOCK:
        table = _CACHE.get(("table", calibration))
        if table is not None:
            return table
        from ahv.table import cached_table

        fm = _force_model(calibration)
        lock_path = os.path.join(tempfile.gettempdir(), "ahv-campaign-table.lock")
        try:
            import fcntl
        except ImportError:  # pragma: no cover - not POSIX
            fcntl = None
        with open(lock_path, "a") as fh:
            if fcntl is not None:
                fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                table = cached_table(fm, progress=False)
            finally:
                if fcntl is not None:
                    fcntl.flock(fh, fcntl.LOCK_UN)
        _CACHE[("table", calibration)] = table
        return table


def warm_up(force_source: str = "table", calibration: str | None = None) -> str:
    """Load this process's force table (if ``force_source == "table"``; of the scenario's ``calibration``) and
    compiled kernels; return host:pid.

    Executors call it once per process so that the first run does not pay for the load; runs would load
    them anyway.
    """
    if force_source == "table":
        _table(calibration)
    import ahv.sim.simulate  # noqa: F401  (imports, and so loads, the cached numba kernels)

    return _where()


def run_task(task: RunTask) -> RunOutcome:
    """Run one campaign run; never raises for a failing run (see the module docstring).

    Parameters
    ----------
    task : RunTask
        The run.

    Returns
    -------
    RunOutcome
    """
    t0 = time.perf_counter()
    where = _where()
    try:
        if task.fault is not None:
            task.fault.fire(task.index)
        import warnings

        from ahv.dynamics.coupling import PhysicalLimitWarning
        from ahv.sim.metrics import compute_metrics
        from ahv.sim.scenario import Scenario
        from ahv.sim.simulate import simulate

        scenario = Scenario.model_validate(task.scenario)
        table = _table(scenario.calibration) if scenario.force_source == "table" else None
        with warnings.catch_warnings():  # a calibration's broken physical limits: reported by the driver
            warnings.simplefilter("ignore", PhysicalLimitWarning)
            result = simulate(scenario, force_model=_force_model(scenario.calibration), table=table)
        metrics = {k: float(v) for k, v in compute_metrics(result).items() if k != "status"}
        k = max(1, int(task.decimate))
        t = np.array(result.t[::k])
        if task.channels:
            data = np.column_stack([result.channels[c][::k] for c in task.channels])
        else:
            data = np.empty((t.size, 0))
        return RunOutcome(
            task.index, result.status, result.message, t, data, metrics, time.perf_counter() - t0, where
        )
    except Exception as exc:  # a failing run is recorded with its message, never dropped
        from pydantic import ValidationError

        from ahv.sim.metrics import METRIC_UNITS
        from ahv.sim.scenario import format_validation_error

        if isinstance(exc, ValidationError):
            message = f"invalid dispersed scenario: {format_validation_error(exc)}"
        else:
            message = " ".join(f"{type(exc).__name__}: {exc}".split())
        metrics = {k: math.nan for k in METRIC_UNITS if k != "status"}
        return RunOutcome(
            task.index, "error", message, np.empty(0), np.empty((0, len(task.channels))), metrics,
            time.perf_counter() - t0, where,
        )  # fmt: skip
