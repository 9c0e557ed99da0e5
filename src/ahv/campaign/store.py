"""Campaign results on disk: a crash-safe per-run journal, then one netCDF file and CSV tables.

Layout of an output directory ``OUT``::

    OUT/campaign.nc        run x time x channel trajectories, per-run status / message / metrics, the
                           dispersion values as coordinates along ``run``, provenance attributes
    OUT/metrics.csv        one row per run: run, status, passed, failed criteria, dispersion values,
                           every metric, message
    OUT/timing.csv         one row per run: attempts, wall time, worker (the only executor-dependent facts)
    OUT/summary.html, OUT/summary.json, OUT/plots/*.png      (:mod:`ahv.campaign.summary`)
    OUT/.journal/          while the campaign runs: manifest.json + one run_NNNNNNN.npz per finished run

Why a journal of per-run files, merged at the end, rather than appending to the final HDF5 file: an HDF5
file whose writer is killed mid-write can be left unreadable (HDF5 has no journaling outside SWMR), and a
resumed campaign would then have to trust a partially written file. Each journal file is written to a
temporary name and renamed (:func:`os.replace`, atomic on POSIX), so a crash loses at most the runs in
flight and never leaves a half-written record; ``--resume`` simply skips the indices that have a file. The
final files are written from the journal in run order, to a temporary name, flushed and renamed -- so
they are byte-for-byte the same data whether the campaign ran in one go or was interrupted and resumed,
whatever the executor and the completion order, and a crash never leaves a corrupt ``campaign.nc``. The
merge streams one run at a time (no ``open_mfdataset``), so the driver's memory stays flat in the number of
runs. The journal is removed once the final files exist.
"""

from __future__ import annotations

import csv
import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

from ahv import __version__
from ahv.campaign.plan import CampaignPlan
from ahv.campaign.worker import RunOutcome
from ahv.errors import ConfigError
from ahv.fileio import atomic_write

__all__ = [
    "JOURNAL",
    "NETCDF",
    "RunJournal",
    "open_results",
    "read_attrs",
    "result_identity",
    "write_results",
]

NETCDF = "campaign.nc"
METRICS_CSV = "metrics.csv"
TIMING_CSV = "timing.csv"
JOURNAL = ".journal"
_MANIFEST = "manifest.json"


class RunJournal:
    """The per-run journal of a running campaign (``OUT/.journal``).

    Parameters
    ----------
    out : path
        Output directory.
    plan : CampaignPlan
        The campaign being run.
    resume : bool
        Continue an interrupted campaign. Without it, an existing journal with finished runs is an error
        (so an interrupted campaign is never thrown away by accident); with it, the journal must belong to
        the same campaign (same fingerprint: campaign file, base scenario, runs and seed). A journal without
        any finished run is simply started over.

    Raises
    ------
    ConfigError
        A journal without ``resume``, or a journal of another campaign.
    """

    def __init__(self, out: str | os.PathLike[str], plan: CampaignPlan, resume: bool) -> None:
        self.out = Path(out)
        self.dir = self.out / JOURNAL
        self.plan = plan
        manifest = self.dir / _MANIFEST
        if manifest.exists() and not self.done():  # an interrupted start with nothing to lose: start over
            manifest.unlink()
        if manifest.exists():
            info = json.loads(manifest.read_text(encoding="utf-8"))
            n_done = len(self.done())
            if not resume:
                raise ConfigError(
                    f"{self.out} holds an interrupted campaign {info.get('name')!r} ({n_done} of "
                    f"{info.get('runs')} runs done): pass --resume to continue it, or remove {self.dir}"
                )
            if info.get("fingerprint") != plan.fingerprint:
                changed = [k for k in ("name", "runs", "seed", "params") if info.get(k) != plan.identity()[k]]
                what = ", ".join(changed) if changed else "the campaign file or its base scenario"
                raise ConfigError(
                    f"--resume: {self.out} holds another campaign (differs in {what}); resume with the same "
                    f"campaign, runs and seed, or choose another --out"
                )
        else:
            self.dir.mkdir(parents=True, exist_ok=True)
            for stale in self.dir.glob("run_*.npz"):  # shards without a manifest cannot be trusted
                stale.unlink()
            ident = plan.identity() | {"created_utc": datetime.now(UTC).isoformat(timespec="seconds")}
            atomic_write(
                manifest,
                lambda tmp: Path(tmp).write_text(json.dumps(ident, indent=1), encoding="utf-8"),
                fsync=True,
            )

    def _path(self, index: int) -> Path:
        return self.dir / f"run_{index:07d}.npz"

    def done(self) -> set[int]:
        """Indices of the runs that have a record."""
        out = set()
        for p in self.dir.glob("run_*.npz"):
            try:
                out.add(int(p.stem[4:]))
            except ValueError:
                continue
        return {i for i in out if i < self.plan.n_runs}

    def write(self, outcome: RunOutcome) -> None:
        """Record one finished run (atomically)."""
        names = sorted(outcome.metrics)
        arrays = {
            "index": np.int64(outcome.index),
            "status": np.str_(outcome.status),
            "message": np.str_(outcome.message),
            "t": np.asarray(outcome.t, dtype=np.float64),
            "data": np.asarray(outcome.data, dtype=np.float64).reshape(-1, len(self.plan.channels)),
            "metric_names": np.array(names, dtype=np.str_),
            "metric_values": np.array([outcome.metrics[k] for k in names], dtype=np.float64),
            "wall_time_s": np.float64(outcome.wall_time_s),
            "worker": np.str_(outcome.worker),
            "attempts": np.int64(outcome.attempts),
        }

        def write(tmp: str) -> None:
            with open(tmp, "wb") as fh:
                np.savez(fh, **arrays)

        atomic_write(self._path(outcome.index), write)

    def read(self, index: int) -> dict[str, Any]:
        """The record of run ``index``: status, message, t, data, metrics (dict), wall_time_s, worker,
        attempts."""
        with np.load(self._path(index), allow_pickle=False) as z:
            rec = {k: z[k] for k in z.files}
        metrics = dict(zip(rec.pop("metric_names").tolist(), rec.pop("metric_values").tolist(), strict=True))
        return {
            "index": int(rec["index"]),
            "status": str(rec["status"]),
            "message": str(rec["message"]),
            "t": rec["t"],
            "data": rec["data"],
            "metrics": metrics,
            "wall_time_s": float(rec["wall_time_s"]),
            "worker": str(rec["worker"]),
            "attempts": int(rec["attempts"]),
        }

    def read_outcome(self, index: int) -> tuple[str, dict[str, float]]:
        """Status and metrics of run ``index`` (without loading its trajectory)."""
        with np.load(self._path(index), allow_pickle=False) as z:
            names, values = z["metric_names"].tolist(), z["metric_values"].tolist()
            return str(z["status"]), dict(zip(names, values, strict=True))

    def verify(self) -> set[int]:
        """Drop records that cannot be read (e.g. a disk error); return the indices of the good ones."""
        good = set()
        for i in sorted(self.done()):
            try:
                with np.load(self._path(i), allow_pickle=False) as z:
                    missing = {"index", "status", "t", "data", "metric_values"} - set(z.files)
                if missing:
                    raise ValueError(f"record without {sorted(missing)}")
            except Exception:  # noqa: BLE001 - any unreadable record is re-run
                self._path(i).unlink(missing_ok=True)
                continue
            good.add(i)
        return good

    def records(self) -> Iterator[dict[str, Any]]:
        """Every record, in run order (one in memory at a time)."""
        for i in range(self.plan.n_runs):
            yield self.read(i)

    def remove(self) -> None:
        """Delete the journal (after the final files are written)."""
        shutil.rmtree(self.dir, ignore_errors=True)


def _str_var(f, name: str, dims: tuple[str, ...], values: list[str], attrs: dict[str, str] | None = None):
    import h5py

    var = f.create_variable(name, dims, h5py.string_dtype())
    if values:
        var[:] = np.array(values, dtype=object)
    for k, v in (attrs or {}).items():
        var.attrs[k] = v
    return var


def _fmt(x: float) -> str:
    return repr(float(x)) if math.isfinite(x) else ("nan" if math.isnan(x) else ("inf" if x > 0 else "-inf"))


def _scalar(value: Any) -> Any:
    if isinstance(value, bytes):
        return value.decode()
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(()).item()
    elif isinstance(value, np.generic):
        value = value.item()
    return value.decode() if isinstance(value, bytes) else value


def read_attrs(path: str | os.PathLike[str]) -> dict[str, Any]:
    """The global attributes of a ``campaign.nc`` as plain Python scalars and strings."""
    import h5py

    with h5py.File(path, "r") as f:
        return {k: _scalar(v) for k, v in f.attrs.items()}


def result_identity(path: str | os.PathLike[str]) -> dict[str, Any] | None:
    """The identity attributes of a finished ``campaign.nc`` (``None`` if it is missing or unreadable)."""
    try:
        text = read_attrs(path).get("campaign_identity_json")
        return json.loads(text) if text else None
    except (OSError, ValueError):
        return None


def write_results(
    plan: CampaignPlan, journal: RunJournal, out: str | os.PathLike[str], provenance: dict[str, Any]
) -> dict[str, Path]:
    """Merge the journal into ``campaign.nc``, ``metrics.csv`` and ``timing.csv`` (each atomically).

    Parameters
    ----------
    plan : CampaignPlan
        The campaign.
    journal : RunJournal
        Its complete journal (every run recorded).
    out : path
        Output directory.
    provenance : dict
        Extra global attributes (executor, wall time ...).

    Returns
    -------
    dict of str to Path
        ``{"netcdf", "metrics_csv", "timing_csv"}``.
    """
    import h5netcdf

    from ahv.calibration import describe_calibration
    from ahv.sim.metrics import METRIC_UNITS, RUN_METRICS
    from ahv.sim.results import CHANNEL_UNITS
    from ahv.sim.results import provenance as sim_provenance

    out = Path(out)
    missing = sorted(set(range(plan.n_runs)) - journal.done())
    if missing:
        raise ConfigError(f"cannot write results: runs {missing[:10]} have no record")
    camp = plan.campaign
    n, nt, channels = plan.n_runs, int(plan.time.size), plan.channels
    metric_names = list(RUN_METRICS)
    criteria = camp.criteria
    dtype = np.float32 if camp.output.dtype == "float32" else np.float64
    coords_attr = " ".join(plan.params)
    csv_fd, csv_tmp = tempfile.mkstemp(prefix=f".{METRICS_CSV}.", suffix=".tmp", dir=out)
    tim_fd, tim_tmp = tempfile.mkstemp(prefix=f".{TIMING_CSV}.", suffix=".tmp", dir=out)
    os.close(csv_fd)
    os.close(tim_fd)
    n_passed = 0
    status_counts: dict[str, int] = {}
    # every run's plant (the dispersions are numbers; the calibration is the base scenario's)
    cal_name, cal_factors = describe_calibration(plan.base.calibration)

    def write_nc(tmp: str) -> None:
        nonlocal n_passed
        with (
            h5netcdf.File(tmp, "w") as f,
            open(csv_tmp, "w", newline="", encoding="utf-8") as fc,
            open(tim_tmp, "w", newline="", encoding="utf-8") as ft,
        ):
            dims = {"run": n, "metric": len(metric_names)}
            if plan.channels:
                dims |= {"time": nt, "channel": len(channels)}
            f.dimensions = dims
            run = f.create_variable("run", ("run",), "i8")
            run[:] = np.arange(n)
            run.attrs["long_name"] = "run index (seed: SeedSequence(seed).spawn(runs)[run])"
            if plan.channels:
                tv = f.create_variable("time", ("time",), "f8")
                tv[:] = plan.time
                tv.attrs.update({"units": "s", "long_name": "time since the start of the run"})
                _str_var(f, "channel", ("channel",), list(channels))
                _str_var(f, "channel_units", ("channel",), [CHANNEL_UNITS.get(c, "-") for c in channels])
            _str_var(f, "metric", ("metric",), metric_names)
            _str_var(f, "metric_units", ("metric",), [METRIC_UNITS[m] for m in metric_names])
            for j, (param, is_bool) in enumerate(zip(plan.params, plan.is_bool, strict=True)):
                var = f.create_variable(param, ("run",), "i1" if is_bool else "f8")
                var[:] = plan.values[:, j].astype(np.int8) if is_bool else plan.values[:, j]
                d = camp.dispersion[j]
                var.attrs["long_name"] = f"dispersed scenario field {param}"
                var.attrs["distribution"] = d.model_dump_json()
            status = _str_var(f, "status", ("run",), [], {"long_name": "ok | diverged | envelope | error"})
            message = _str_var(f, "message", ("run",), [], {"long_name": "why a run is not ok"})
            failed = _str_var(f, "failed_criteria", ("run",), [], {"long_name": "criteria the run failed"})
            passed = f.create_variable("passed", ("run",), "i1")
            passed.attrs["long_name"] = "1 when the run meets the pass criteria"
            n_samples = f.create_variable("n_samples", ("run",), "i8")
            n_samples.attrs["long_name"] = "saved samples before the run stopped (the rest is NaN)"
            metrics = f.create_variable("metrics", ("run", "metric"), "f8")
            metrics.attrs["long_name"] = "ahv.sim.metrics.compute_metrics on the full-rate record"
            traj = None
            if plan.channels:
                level = camp.output.compression
                traj = f.create_variable(
                    "trajectory", ("run", "time", "channel"), dtype, chunks=(1, nt, len(channels)),
                    compression="gzip" if level else None, compression_opts=level or None,
                    shuffle=bool(level), fillvalue=np.nan,
                )  # fmt: skip
                traj.attrs["long_name"] = "decimated saved channels (SI units, radians; see channel_units)"
            for var in (status, message, failed, passed, n_samples):
                if coords_attr:
                    var.attrs["coordinates"] = coords_attr
            metrics.attrs["coordinates"] = f"{coords_attr} metric_units".strip()
            if traj is not None:
                traj.attrs["coordinates"] = f"{coords_attr} channel_units".strip()
            cw, tw = csv.writer(fc, lineterminator="\n"), csv.writer(ft, lineterminator="\n")
            cw.writerow(
                ["run", "status", "passed", "failed_criteria", *plan.params, *metric_names, "message"]
            )
            tw.writerow(["run", "status", "attempts", "wall_time_s", "worker"])
            for rec in journal.records():
                i = rec["index"]
                ok, reasons = criteria.evaluate(rec["status"], rec["metrics"])
                n_passed += ok
                status_counts[rec["status"]] = status_counts.get(rec["status"], 0) + 1
                rows = int(rec["t"].size)
                status[i], message[i], failed[i] = rec["status"], rec["message"], "; ".join(reasons)
                passed[i], n_samples[i] = int(ok), rows
                mv = np.array([rec["metrics"].get(m, math.nan) for m in metric_names])
                metrics[i, :] = mv
                if traj is not None:
                    if rows > nt or not np.allclose(rec["t"], plan.time[:rows], rtol=1e-12, atol=1e-9):
                        raise ConfigError(f"run {i}: its saved times do not match the campaign's time axis")
                    row = np.full((nt, len(channels)), np.nan, dtype=dtype)
                    row[:rows] = rec["data"]
                    traj[i, :, :] = row
                values = [
                    str(bool(v)) if b else _fmt(v) for v, b in zip(plan.values[i], plan.is_bool, strict=True)
                ]
                cw.writerow(
                    [i, rec["status"], int(ok), "; ".join(reasons), *values, *map(_fmt, mv), rec["message"]]
                )
                tw.writerow([i, rec["status"], rec["attempts"], repr(rec["wall_time_s"]), rec["worker"]])
            pass_rate = n_passed / n
            base = sim_provenance()
            attrs = {
                "title": f"ahv Monte Carlo campaign {camp.name}",
                "conventions": "SI units and radians; the coordinates along run are the dispersed fields",
                "campaign_name": camp.name,
                "campaign_description": camp.description,
                "campaign_toml": camp.to_toml(),
                "base_scenario_toml": plan.base.to_toml(),
                "calibration": cal_name,
                "calibration_factors_json": json.dumps(cal_factors, sort_keys=True),
                "campaign_identity_json": json.dumps(plan.identity(), sort_keys=True),
                "seed": int(plan.seed),
                "runs": int(n),
                "sampling": camp.sampling,
                "seeding": "run i draws from default_rng(numpy.random.SeedSequence(seed).spawn(runs)[i])",
                "decimation": int(plan.decimation),
                "save_rate_hz": float(plan.base.save_rate_hz / plan.decimation),
                "n_passed": int(n_passed),
                "pass_rate": float(pass_rate),
                "min_pass_rate": float(criteria.min_pass_rate),
                "campaign_passed": int(pass_rate >= criteria.min_pass_rate),
                "status_counts_json": json.dumps(status_counts, sort_keys=True),
                "ahv_version": __version__,
                "git_revision": str(base["git_revision"]),
                "created_utc": str(base["created_utc"]),
                "numpy_version": np.__version__,
            } | {k: (v if isinstance(v, (int, float, str)) else json.dumps(v)) for k, v in provenance.items()}
            for k, v in attrs.items():
                f.attrs[k] = v

    try:
        path = atomic_write(out / NETCDF, write_nc, fsync=True)
        for tmp, name in ((csv_tmp, METRICS_CSV), (tim_tmp, TIMING_CSV)):
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
            os.chmod(tmp, 0o644)
            os.replace(tmp, out / name)
    finally:
        for tmp in (csv_tmp, tim_tmp):
            Path(tmp).unlink(missing_ok=True)
    return {"netcdf": path, "metrics_csv": out / METRICS_CSV, "timing_csv": out / TIMING_CSV}


def open_results(path: str | os.PathLike[str]):
    """Open a campaign's ``campaign.nc`` (or its output directory) as an :class:`xarray.Dataset` (lazy).

    Examples
    --------
    ``ds = open_results("fig4-corners"); ds.trajectory.sel(channel="V")`` -- V of every run over time;
    ``ds["perturbation.thrust"]`` -- the thrust factor of every run; ``ds.metrics.sel(metric="V_iae")``.
    """
    import xarray as xr

    p = Path(path)
    if p.is_dir():
        p = p / NETCDF
    if not p.is_file():
        raise ConfigError(f"open_results: no such file {p}")
    return xr.open_dataset(p, engine="h5netcdf", decode_times=False, decode_timedelta=False)
