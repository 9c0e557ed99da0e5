"""Closed-loop simulation results: named channels with units, exports to CSV, netCDF and MATLAB ``.mat``.

A :class:`SimResult` holds the saved samples of one run -- SI units and radians throughout -- with its
status, the scenario that produced it and provenance. A run that stopped early (status ``"diverged"``,
``"envelope"`` or ``"error"``) holds the rows computed so far and is saved in exactly the same way: nothing is
lost.

Channels: every run saves :data:`CHANNELS` (the plant, the commands and the forces, units
:data:`CHANNEL_UNITS`), followed by the channels its controller declares (for the paper's controller, the
``ptsmc`` rows below; the LQR baseline and user controllers declare their own):

=================  ==========  ==========================================================================
name               unit        meaning
=================  ==========  ==========================================================================
``V``              m/s         flight velocity
``alpha``          rad         angle of attack
``q``              rad/s       pitch rate
``h``              m           altitude
``theta``          rad         pitch angle
``eta_f``          \\-          fore-beam generalised (modal) coordinate
``eta_f_dot``      1/s         its rate
``eta_a``          \\-          aft-beam generalised (modal) coordinate
``eta_a_dot``      1/s         its rate
``delta_e``        rad         elevator deflection (actuator position, trailing edge down +)
``delta_e_dot``    rad/s       elevator rate
``phi``            \\-          fuel equivalence ratio Phi (actuator position)
``phi_dot``        1/s         its rate
``V_cmd``          m/s         velocity command (trim + profile, after the optional prefilter)
``alpha_cmd``      rad         angle-of-attack command (trim + profile, after the optional prefilter)
``h_cmd``          m           altitude command (trim + profile; a hold when the scenario gives none)
``delta_e_cmd``    rad         elevator command of the controller
``phi_cmd``        \\-          fuel-ratio command of the controller
``phi_limit``      \\-          the throttle's upper position limit at the sample (the actuator's true stop)
``phi_limit_est``  \\-          the limit the controller measured (``phi_max``: design model, eta_f = 0)
``lift``           N/m         lift per unit span
``drag``           N/m         drag per unit span
``thrust``         N/m         thrust per unit span
``moment``         N m/m       pitching moment about the CG per unit span, nose up +
``q_c``            rad/s       ptsmc: pitch-rate command of the alpha loop (Eq. (39)), before Eq. (55)
``q_cmd``          rad/s       ptsmc: filtered pitch-rate command (paper Eq. (55))
``sigma_V``        m/s         ptsmc: velocity sliding variable (Eq. (44)), in SI
``sigma_alpha``    rad         ptsmc: angle-of-attack sliding variable (Eq. (34)), in SI
``sigma_q``        rad/s       ptsmc: pitch-rate sliding variable (Eq. (50)), in SI
``l2_hat_alpha``   \\-          ptsmc: adaptive reaching gain of the alpha loop (Eq. (40)), ctrl. units
``d_hat_alpha``    rad/s       ptsmc: uncertainty estimate of the alpha loop (UE variant, Eq. (20))
``d_hat_q``        \\-          ptsmc: uncertainty estimate of the pitch loop (Eq. (53)-(54)), ctrl. units
=================  ==========  ==========================================================================

The ``units`` a result carries are authoritative (the kernel passes its own); :data:`CHANNEL_UNITS` fills in
any that are missing.

Examples
--------
>>> import numpy as np
>>> t = np.linspace(0.0, 1.0, 11)
>>> r = SimResult(t, {"V": 2400.0 + 50.0 * t, "alpha": 0.02 + 0.0 * t})
>>> r
SimResult(status='ok', t=[0, 1] s, 11 samples, channels=['V', 'alpha'])
>>> float(r["V"][-1]), r.units["alpha"]
(2450.0, 'rad')
"""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import os
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from ahv import __version__
from ahv.control.registry import REGISTRY
from ahv.errors import ConfigError
from ahv.fileio import atomic_write
from ahv.provenance import git_revision
from ahv.sim.closed_loop import BASE_CHANNEL_UNITS, BASE_CHANNELS

if TYPE_CHECKING:  # pragma: no cover
    import xarray

    from ahv.sim.scenario import Scenario

__all__ = ["CHANNELS", "CHANNEL_UNITS", "FORMATS", "STATUSES", "SimResult", "provenance", "to_jsonable"]

CHANNELS = BASE_CHANNELS
"""Channels of every run, in column order (a controller's own channels follow them)."""
CHANNEL_UNITS: dict[str, str] = dict(zip(BASE_CHANNELS, BASE_CHANNEL_UNITS, strict=True)) | {
    name: unit
    for entry in REGISTRY
    if entry.controller is not None
    for name, unit in zip(entry.controller.channels, entry.controller.channel_units, strict=True)
}
"""Default unit of each channel of every run and of the built-in controllers (SI, radians)."""

STATUSES = ("ok", "diverged", "envelope", "error")
"""Valid :attr:`SimResult.status` values."""

FORMATS = {"csv": ".csv", "netcdf": ".nc", "mat": ".mat"}
"""Export format -> file suffix for :meth:`SimResult.save` (``"nc"`` is accepted for ``"netcdf"``)."""

_FORMAT_ALIASES = {"nc": "netcdf", "netcdf4": "netcdf", "matlab": "mat"}


def provenance(**extra: Any) -> dict[str, Any]:
    """Provenance for :attr:`SimResult.info`: ahv version, git revision (``"unknown"`` if unavailable), UTC
    creation time, plus ``extra`` (e.g. ``wall_time_s``, ``steps``).

    Returns
    -------
    dict
        ``{"ahv_version", "git_revision", "created_utc", **extra}``.
    """
    return {
        "ahv_version": __version__,
        "git_revision": git_revision(),
        "created_utc": datetime.now(UTC).isoformat(timespec="seconds"),
    } | extra


def to_jsonable(value: Any) -> Any:
    """``value`` with numpy scalars/arrays and non-finite floats made JSON-safe (NaN/inf -> None)."""
    if isinstance(value, Mapping):
        return {str(k): to_jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [to_jsonable(v) for v in value]
    if isinstance(value, np.ndarray):
        return to_jsonable(value.tolist())
    if isinstance(value, (np.bool_, bool)):
        return bool(value)
    if isinstance(value, (np.integer, int)):
        return int(value)
    if isinstance(value, (np.floating, float)):
        v = float(value)
        return v if np.isfinite(v) else None
    if isinstance(value, Path):
        return str(value)
    return value if value is None or isinstance(value, str) else str(value)


@dataclass(frozen=True, eq=False)
class SimResult:
    """The saved samples of one closed-loop run (SI, radians) with status, scenario and provenance.

    Parameters
    ----------
    t : array_like, shape (n,)
        Sample times [s].
    channels : mapping of str to array_like, shape (n,)
        Channel name -> samples (see the module docstring for the names and units).
    units : mapping of str to str, optional
        Channel name -> unit; missing entries are filled from :data:`CHANNEL_UNITS` (``"-"`` for unknown).
    status : {"ok", "diverged", "envelope", "error"}
        How the run ended.
    message : str
        One line explaining a status other than ``"ok"``.
    scenario : Scenario or None
        The scenario that produced the run.
    info : dict
        Provenance and run facts (wall time, steps, trim ...); ``ahv_version``, ``git_revision`` and
        ``created_utc`` are added when missing.

    Raises
    ------
    ConfigError
        An unknown status, a ``t`` that is not 1-D and non-decreasing, or a channel whose length differs from
        ``t``.
    """

    t: np.ndarray
    channels: dict[str, np.ndarray]
    units: dict[str, str] = field(default_factory=dict)
    status: str = "ok"
    message: str = ""
    scenario: Scenario | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        t = np.array(self.t, dtype=np.float64).reshape(-1) if np.ndim(self.t) <= 1 else None
        if t is None:
            raise ConfigError(f"SimResult.t must be 1-D, got shape {np.shape(self.t)}")
        if t.size > 1 and np.any(np.diff(t) < 0):
            raise ConfigError("SimResult.t must be non-decreasing")
        if self.status not in STATUSES:
            raise ConfigError(f"SimResult.status={self.status!r} must be one of {', '.join(STATUSES)}")
        channels: dict[str, np.ndarray] = {}
        for name, values in self.channels.items():
            arr = np.array(values, dtype=np.float64)
            if arr.ndim == 0:
                arr = np.full(t.shape, float(arr))
            if arr.shape != t.shape:
                raise ConfigError(
                    f"SimResult channel {name!r} has shape {arr.shape}, expected {t.shape} (as t)"
                )
            if name == "t":
                raise ConfigError("SimResult: 't' is the time coordinate, not a channel name")
            arr.flags.writeable = False
            channels[str(name)] = arr
        t.flags.writeable = False
        units = {name: self.units.get(name, CHANNEL_UNITS.get(name, "-")) for name in channels}
        info = dict(self.info)
        for key, value in provenance().items():
            info.setdefault(key, value)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "channels", channels)
        object.__setattr__(self, "units", units)
        object.__setattr__(self, "message", " ".join(str(self.message).split()))
        object.__setattr__(self, "info", info)

    # --- access ------------------------------------------------------------------------------------------
    def __getitem__(self, name: str) -> np.ndarray:
        """Samples of channel ``name`` (``"t"`` gives the times) [SI]."""
        if name == "t":
            return self.t
        try:
            return self.channels[name]
        except KeyError:
            raise KeyError(f"no channel {name!r}; available: {', '.join(self.channels)}") from None

    def __contains__(self, name: object) -> bool:
        return name == "t" or name in self.channels

    @property
    def names(self) -> tuple[str, ...]:
        """Channel names, in storage order."""
        return tuple(self.channels)

    @property
    def ok(self) -> bool:
        """True when the run completed (status ``"ok"``)."""
        return self.status == "ok"

    @property
    def name(self) -> str:
        """File stem for :meth:`save`: the scenario name, else ``"result"``."""
        return self.scenario.name if self.scenario is not None else "result"

    def __repr__(self) -> str:
        span = f"t=[{self.t[0]:g}, {self.t[-1]:g}] s" if self.t.size else "t=[] s"
        names = list(self.channels)
        shown = repr(names) if len(names) <= 6 else f"[{', '.join(map(repr, names[:5]))}, ... ({len(names)})]"
        scen = f"scenario={self.scenario.name!r}, " if self.scenario is not None else ""
        msg = f", message={self.message!r}" if self.message else ""
        return (
            f"SimResult({scen}status={self.status!r}, {span}, {self.t.size} samples, channels={shown}{msg})"
        )

    # --- exports --------------------------------------------------------------------------------------------
    def calibration(self) -> tuple[str, dict[str, Any] | None]:
        """The calibration of the plant: its name (``"none"`` for the first-principles model, ``"unknown"``
        for a result without a scenario or a record of it) and its changed factors (None when unknown).

        :func:`ahv.sim.simulate.simulate` records both in :attr:`info` (``calibration``,
        ``calibration_factors``); otherwise the scenario's ``calibration`` is read
        (:func:`ahv.calibration.describe_calibration`).
        """
        if "calibration" in self.info:
            return str(self.info["calibration"]), self.info.get("calibration_factors")
        if self.scenario is None:
            return "unknown", None
        from ahv.calibration import describe_calibration

        return describe_calibration(self.scenario.calibration)

    def _attrs(self) -> dict[str, str]:
        name, factors = self.calibration()
        return {
            "title": f"ahv closed-loop simulation {self.name}",
            "status": self.status,
            "message": self.message,
            "scenario_name": self.scenario.name if self.scenario is not None else "",
            "scenario_toml": self.scenario.to_toml() if self.scenario is not None else "",
            "info_json": json.dumps(to_jsonable(self.info), sort_keys=True),
            "ahv_version": str(self.info.get("ahv_version", __version__)),
            "git_revision": str(self.info.get("git_revision", "unknown")),
            "calibration": name,
            "calibration_factors_json": json.dumps(to_jsonable(factors), sort_keys=True),
            "conventions": "SI units and radians; variable attribute 'units'",
        }

    def to_xarray(self) -> xarray.Dataset:
        """The result as an :class:`xarray.Dataset`.

        Returns
        -------
        xarray.Dataset
            Coordinate ``t`` [s]; one data variable per channel with a ``units`` attribute; dataset
            attributes ``status``, ``message``, ``scenario_name``, ``scenario_toml`` (the full scenario),
            ``info_json`` (:attr:`info` as JSON), ``ahv_version``, ``git_revision``, ``calibration`` (the
            plant's calibration: a name, ``"none"`` for the first-principles model, ``"unknown"``; see
            :meth:`calibration`) and ``calibration_factors_json`` (its changed factors, ``{}`` for none,
            ``null`` when unknown).
        """
        import xarray as xr

        data_vars = {
            name: ("t", np.array(values), {"units": self.units[name]})
            for name, values in self.channels.items()
        }
        coords = {"t": ("t", np.array(self.t), {"units": "s", "long_name": "time"})}
        return xr.Dataset(data_vars, coords=coords, attrs=self._attrs())

    def to_netcdf(self, path: str | os.PathLike[str]) -> Path:
        """Write a netCDF4 file (h5netcdf engine) atomically: temporary file, then :func:`os.replace`.

        Returns
        -------
        Path
            ``path``.
        """
        ds = self.to_xarray()
        return atomic_write(Path(path), lambda tmp: ds.to_netcdf(tmp, engine="h5netcdf"))

    def to_csv(self, path: str | os.PathLike[str]) -> Path:
        """Write a CSV file: ``#`` comment lines (status, message, ``calibration: NAME`` and
        ``calibration_factors: {...}`` as in :meth:`to_xarray`, provenance, scenario as JSON), then a
        header ``t [s],V [m/s],alpha [rad],...`` and one row per sample (full float precision).

        Read it back with e.g. ``numpy.genfromtxt(path, delimiter=",", names=True, comments="#")`` or
        ``pandas.read_csv(path, comment="#")``.

        Returns
        -------
        Path
            ``path``.
        """
        buf = io.StringIO()
        buf.write(f"# ahv closed-loop simulation {self.name}\n")
        buf.write(f"# status: {self.status}\n")
        if self.message:
            buf.write(f"# message: {self.message}\n")
        attrs = self._attrs()
        buf.write(f"# calibration: {attrs['calibration']}\n")
        buf.write(f"# calibration_factors: {attrs['calibration_factors_json']}\n")
        buf.write(f"# info: {json.dumps(to_jsonable(self.info), sort_keys=True)}\n")
        if self.scenario is not None:
            buf.write(f"# scenario: {json.dumps(self.scenario.to_dict())}\n")
        writer = csv.writer(buf, lineterminator="\n")
        writer.writerow(["t [s]", *(f"{n} [{self.units[n]}]" for n in self.channels)])
        table = np.column_stack([self.t, *self.channels.values()]) if self.t.size else np.empty((0, 1))
        table = np.where(np.isfinite(table), table, np.nan)  # +-inf are written as nan too
        # repr of Python floats (shortest round-trip form), joined without csv.writer: 10x faster
        buf.writelines(",".join(map(repr, row)) + "\n" for row in table.tolist())
        text = buf.getvalue()

        def write(tmp: str) -> None:
            Path(tmp).write_text(text, encoding="utf-8")

        return atomic_write(Path(path), write)

    def to_mat(self, path: str | os.PathLike[str]) -> Path:
        """Write a MATLAB/Octave ``.mat`` file (:func:`scipy.io.savemat`, format 5).

        Variables: ``t`` and one column vector per channel (SI); ``names`` and ``units`` (cell arrays of the
        channel names and units); ``status``, ``message``, ``scenario_toml``, ``info_json``,
        ``calibration`` and ``calibration_factors_json`` (strings, as in :meth:`to_xarray`).

        Returns
        -------
        Path
            ``path``.
        """
        from scipy.io import savemat

        names = list(self.channels)
        mdict: dict[str, Any] = {"t": np.array(self.t)}
        mdict |= {name: np.array(v) for name, v in self.channels.items()}
        attrs = self._attrs()
        mdict |= {
            "names": np.array(names, dtype=object),
            "units": np.array([self.units[n] for n in names], dtype=object),
            "status": attrs["status"],
            "message": attrs["message"],
            "scenario_toml": attrs["scenario_toml"],
            "info_json": attrs["info_json"],
            "calibration": attrs["calibration"],
            "calibration_factors_json": attrs["calibration_factors_json"],
        }

        def write(tmp: str) -> None:
            with open(tmp, "wb") as fh:
                savemat(fh, mdict, oned_as="column", do_compression=True)

        return atomic_write(Path(path), write)

    def save(
        self, directory: str | os.PathLike[str], formats: Iterable[str] = ("csv",), stem: str | None = None
    ) -> dict[str, Path]:
        """Write ``<stem>.csv`` / ``<stem>.nc`` / ``<stem>.mat`` into ``directory`` (created if needed).

        Parameters
        ----------
        directory : path-like
            Output directory.
        formats : iterable of {"csv", "netcdf", "mat"}
            Formats to write (``"nc"`` means ``"netcdf"``).
        stem : str, optional
            File stem (default :attr:`name`, the scenario name).

        Returns
        -------
        dict of str to Path
            Format -> written path, in the order given.

        Raises
        ------
        ConfigError
            An unknown format.
        """
        directory = Path(directory)
        stem = stem or self.name
        writers = {"csv": self.to_csv, "netcdf": self.to_netcdf, "mat": self.to_mat}
        wanted = []
        for fmt in formats:
            key = _FORMAT_ALIASES.get(str(fmt).lower(), str(fmt).lower())
            if key not in writers:
                raise ConfigError(f"format={fmt!r} must be one of {', '.join(FORMATS)}")
            if key not in wanted:
                wanted.append(key)
        return {key: writers[key](directory / f"{stem}{FORMATS[key]}") for key in wanted}

    # --- import ---------------------------------------------------------------------------------------------
    @classmethod
    def from_xarray(cls, ds: xarray.Dataset) -> SimResult:
        """Rebuild a result from :meth:`to_xarray` output (or a dataset read from :meth:`to_netcdf`)."""
        from ahv.sim.scenario import Scenario

        attrs = dict(ds.attrs)
        toml = str(attrs.get("scenario_toml", ""))
        scenario = Scenario.model_validate(tomllib.loads(toml)) if toml else None
        info = json.loads(attrs["info_json"]) if attrs.get("info_json") else {}
        channels = {str(n): np.asarray(ds[n].values, dtype=np.float64) for n in ds.data_vars}
        units = {str(n): str(ds[n].attrs.get("units", CHANNEL_UNITS.get(str(n), "-"))) for n in ds.data_vars}
        return cls(
            np.asarray(ds["t"].values, dtype=np.float64),
            channels,
            units,
            str(attrs.get("status", "ok")),
            str(attrs.get("message", "")),
            scenario,
            info,
        )

    @classmethod
    def from_netcdf(cls, path: str | os.PathLike[str]) -> SimResult:
        """Read a file written by :meth:`to_netcdf` (or :meth:`save` with ``"netcdf"``).

        Raises
        ------
        ConfigError
            The file is missing or is not an ``ahv`` simulation result.
        """
        import xarray as xr

        path = Path(path)
        if not path.is_file():
            raise ConfigError(f"SimResult.from_netcdf: no such file {path}")
        with xr.open_dataset(path, engine="h5netcdf", decode_times=False, decode_timedelta=False) as ds:
            if "t" not in ds.coords:
                raise ConfigError(f"SimResult.from_netcdf: {path} has no time coordinate 't'")
            ds = ds.load()
        return cls.from_xarray(ds)

    def replace(self, **changes: Any) -> SimResult:
        """A copy with fields replaced (:func:`dataclasses.replace`)."""
        return dataclasses.replace(self, **changes)
