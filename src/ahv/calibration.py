"""Calibration factors: named, bounded model parameters for matching reference data (``[calibration]``).

A first-principles model is often calibrated to reference data (CFD, wind tunnel, flight test, or a published
model) through a few factors on its physics. ``ahv`` has five factors and one reading; every one is
neutral by default (1.0, the panel centre, or the first-principles reading), so that the default model is
the uncalibrated one, bit for bit. They are fitted by :func:`ahv.analysis.calibrate.calibrate`
(``ahv calibrate``); docs/fidelity.md lists what each does to which number of the paper's Tables 1-2.

=========================  ================  =========  ==============  ==================================
field (TOML key)           acts on           default    valid (hard)    plausible (physics)
=========================  ================  =========  ==============  ==================================
``inertial_coupling``      lambda, psi of     1.0        [0, 2]          <= the Cauchy-Schwarz bound of the
(``..._ratio``)            paper Eq. (2)                                 beams (1.015 for the paper's)
``aero_load``              all six force      1.0        [0.2, 2]        [0.9, 1.1]
(``..._ratio``)            outputs
``forebody_centre``        ramp resultant's   0.5        [0.2, 0.95]     [0.45, 0.55]
(``..._ratio``)            moment arm
``elevator_effectiveness`` elevator pressure  1.0        [0, 2]          [0.8, 1.1]
(``..._ratio``)            force
``rigid_mass``             rigid-body mass    1.0        [0.5, 2]        [0.9, 1.1]
(``..._ratio``)            m in the EOM
``upper_surface``          upper-surface      "split"    "split",        "split" (the beams are clamped
                           panel rotation                "forebody"      at the CG)
=========================  ================  =========  ==============  ==================================

* ``inertial_coupling`` k_c multiplies lambda_f, lambda_a, psi_f and psi_a of paper Eq. (2), the SCFDM's
  inertial coupling of heave and pitch to the beams (model notes §5.3). For mass-normalised modes the
  Cauchy-Schwarz inequality bounds them, lambda^2 <= int m-hat dx and psi^2 <= int m-hat x^2 dx; the
  printed beams use 61 % and 97 % of these, so k_c may exceed ~1.015 only with a mass distribution other
  than the appendix's, and above ~1.28 the structural mass matrix is indefinite
  (:func:`ahv.dynamics.coupling.coupling_limits` reports both).
* ``aero_load`` k_q multiplies every load of the force model (L, D, M_y, T, N_f, N_a), as a common
  misreading of the dynamic pressure or the free-stream density would: q-bar = p M^2 / 2 without gamma
  gives 1/gamma = 0.714. In trim it is equivalent to a mass m / k_q; it also slows the short period
  (pitch stiffness x k_q at the same I_y) and lowers the static beam deflections.
* ``forebody_centre`` x_c / L_f places the lower forebody's pressure resultant in the pitching moment, as a
  fraction of L_f from the nose along the ramp. For the uniform post-shock pressure on the flat ramp it is
  0.5 exactly; 2/3 would be the centre of a load growing linearly from the nose (the wedge's area
  centroid). The ramp's generalised force N_f keeps the uniform-pressure integral.
* ``elevator_effectiveness`` k_e multiplies the elevator's pressure (normal) force, hence its lift, drag,
  moment and its point load on the aft beam, as a loss of dynamic pressure at the control surface (shock
  layer, separation) would. Friction on the plate is not scaled.
* ``rigid_mass`` k_m multiplies the rigid-body mass m in the equations of motion (the beams and I_y keep
  their appendix values): more lift demand at the same loads, the alternative to a load factor that the
  investigation of Table 1 found (m x 1.37-1.42); it also weakens the SCFDM's heave coupling lambda^2 / m.
* ``upper_surface``: ``"split"`` (default) cuts the upper surface at the CG, each half rotating with its
  own beam (model notes §1.3); ``"forebody"`` reads it as one panel rotating with the forebody (the fore
  beam's tip slope), its loads still carried by the beam beneath each half (model notes §13.4).

The inertial coupling and the rigid mass act in the equations of motion
(:func:`ahv.dynamics.eom.pack_dynamics`); the other four act inside the force model
(:func:`ahv.forces.model.pack_parameters`), so a force table built from a calibrated vehicle holds
calibrated forces. The factors are part of the
:class:`~ahv.vehicle.Vehicle` (its ``calibration`` field), so its hash, and with it the force-table cache
key, changes with any of them; a vehicle with the default calibration has no ``[calibration]`` table and
the hash of before.

Files
-----
A calibration is the ``[calibration]`` table of a TOML file (a vehicle file, or a file of its own written
by ``ahv calibrate --out``); keys end in ``_ratio`` like the vehicle's dimensionless numbers, other tables
of the file are ignored. Shipped calibrations live in ``ahv/data/calibrations/`` and are selected by name
(:func:`load_calibration`, ``--calibration NAME``).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ahv.errors import ConfigError
from ahv.tomlfiles import builtin_files, parse_toml, read_builtin_or_file

__all__ = [
    "DEFAULT_CALIBRATION",
    "FACTORS",
    "NONE_NAMES",
    "UPPER_SURFACE_READINGS",
    "Calibration",
    "check_table_calibration",
    "describe_calibration",
    "list_calibrations",
    "load_calibration",
]

UPPER_SURFACE_READINGS = ("split", "forebody")
"""Readings of the upper surface: split at the CG (default) or one panel rotating with the forebody."""
NONE_NAMES = ("none", "first-principles")
"""Names that select the default (uncalibrated) model in :func:`load_calibration`."""
_DIR = ("data", "calibrations")


def _factor(
    default: float, lo: float, hi: float, plausible: tuple[float, float], meaning: str, acts_on: str
) -> Any:
    meta = {"key": "", "lo": lo, "hi": hi, "plausible": plausible, "meaning": meaning, "acts_on": acts_on}
    return field(default=float(default), metadata=meta)


@dataclass(frozen=True)
class Calibration:
    """Calibration factors of the model (module docstring); the defaults are the uncalibrated model.

    Raises
    ------
    ConfigError
        A factor that is not a finite number inside its valid (hard) range, or an unknown upper-surface
        reading; the message names the factor, the value and the range.
    """

    inertial_coupling: float = _factor(
        1.0, 0.0, 2.0, (0.0, 1.0), "scale of lambda_f, lambda_a, psi_f, psi_a in paper Eq. (2)",
        "SCFDM inertial coupling (aeroelastic and short-period roots of the strong model)",
    )  # fmt: skip
    """Inertial-coupling scale k_c on lambda and psi of Eq. (2) [-]; plausible up to the Cauchy-Schwarz
    bound of the beams (:func:`ahv.dynamics.coupling.coupling_limits`)."""
    aero_load: float = _factor(
        1.0, 0.2, 2.0, (0.9, 1.1), "common factor on L, D, M_y, T, N_f, N_a (a dynamic-pressure factor)",
        "every trim value, the short period, the static beam deflections",
    )  # fmt: skip
    """Aerodynamic load factor k_q on all six force-model outputs [-]."""
    forebody_centre: float = _factor(
        0.5, 0.2, 0.95, (0.45, 0.55), "ramp pressure resultant at this fraction of L_f from the nose",
        "forebody pitching moment: trim alpha and delta_e, the short period",
    )  # fmt: skip
    """Moment arm of the lower-forebody pressure resultant, x_c / L_f [-] (0.5: uniform pressure)."""
    elevator_effectiveness: float = _factor(
        1.0, 0.0, 2.0, (0.8, 1.1), "factor on the elevator's pressure force",
        "trim delta_e, the elevator's load on the aft beam (eta_a)",
    )  # fmt: skip
    """Elevator effectiveness k_e on the elevator's pressure force [-]."""
    rigid_mass: float = _factor(
        1.0, 0.5, 2.0, (0.9, 1.1), "factor on the rigid-body mass m in the equations of motion",
        "trim alpha (lift demand), the strong model's heave coupling lambda^2 / m",
    )  # fmt: skip
    """Rigid-body mass factor k_m on m in the EOM (beams and I_y unchanged) [-]."""
    upper_surface: str = field(
        default="split",
        metadata={"key": "upper_surface", "meaning": "upper surface split at the CG, or one panel rotating "
                  "with the forebody", "acts_on": "flexible trim, WCFDM flex modes"},
    )  # fmt: skip
    """Upper-surface reading: ``"split"`` (default) or ``"forebody"`` (:data:`UPPER_SURFACE_READINGS`)."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            if f.name == "upper_surface":
                continue
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(
                    f"calibration.{f.name} must be a real number, got {value!r} ({type(value).__name__})"
                )
            value = float(value)
            lo, hi = f.metadata["lo"], f.metadata["hi"]
            if not (math.isfinite(value) and lo <= value <= hi):
                raise ConfigError(
                    f"calibration.{f.name} = {value!r} is outside its valid range [{lo:g}, {hi:g}]"
                )
            object.__setattr__(self, f.name, value)
        if self.upper_surface not in UPPER_SURFACE_READINGS:
            raise ConfigError(
                f"calibration.upper_surface = {self.upper_surface!r} must be one of "
                f"{', '.join(map(repr, UPPER_SURFACE_READINGS))}"
            )

    @property
    def is_default(self) -> bool:
        """True for the uncalibrated model (every factor at its default)."""
        return self == DEFAULT_CALIBRATION

    def replace(self, **changes: Any) -> Calibration:
        """A copy with ``changes`` (validated)."""
        return dataclasses.replace(self, **changes)

    def to_dict(self) -> dict[str, Any]:
        """``{toml_key: value}`` in field order (the ``[calibration]`` table)."""
        return {_key(f.name): getattr(self, f.name) for f in dataclasses.fields(self)}

    def changed(self) -> dict[str, Any]:
        """The fields that differ from the default, ``{field: value}``."""
        return {
            f.name: getattr(self, f.name)
            for f in dataclasses.fields(self)
            if getattr(self, f.name) != getattr(DEFAULT_CALIBRATION, f.name)
        }

    def implausible(self) -> dict[str, str]:
        """Factors outside their plausible range, ``{field: reason}`` (the physical-limit checks of the
        inertial coupling need the beams: :func:`ahv.dynamics.coupling.coupling_limits`)."""
        out = {}
        for name in FACTORS:
            if name == "inertial_coupling":
                continue
            lo, hi = _meta(name)["plausible"]
            value = getattr(self, name)
            if not lo <= value <= hi:
                out[name] = f"{value:.4g} outside the plausible range [{lo:g}, {hi:g}]"
        if self.upper_surface != "split":
            out["upper_surface"] = (
                f"{self.upper_surface!r}: the aft half of the upper surface does not follow the aft beam it "
                "lies on"
            )
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any], source: str = "calibration") -> Calibration:
        """Build from a ``[calibration]`` table (TOML keys, :meth:`to_dict`); missing keys take the default.

        Raises
        ------
        ConfigError
            Unknown key, wrong type or a value outside its valid range (one line naming ``source``).
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"{source}: [calibration] must be a table, got {type(data).__name__}")
        by_key = {_key(f.name): f.name for f in dataclasses.fields(cls)}
        kwargs = {}
        for key, value in data.items():
            if key not in by_key:
                raise ConfigError(
                    f"{source}: unknown key calibration.{key!r}; valid keys: {', '.join(by_key)}"
                )
            kwargs[by_key[key]] = value
        try:
            return cls(**kwargs)
        except ConfigError as exc:
            raise ConfigError(f"{source}: {exc}") from None

    def to_toml_string(self, header: str = "") -> str:
        """A ``[calibration]`` table as TOML text (after the comment ``header``)."""
        import tomli_w

        return header + tomli_w.dumps({"calibration": self.to_dict()})


def _key(name: str) -> str:
    return name if name == "upper_surface" else f"{name}_ratio"


def _meta(name: str) -> Mapping[str, Any]:
    return next(f.metadata for f in dataclasses.fields(Calibration) if f.name == name)


FACTORS: dict[str, Mapping[str, Any]] = {
    f.name: _meta(f.name) for f in dataclasses.fields(Calibration) if f.name != "upper_surface"
}
"""The continuous factors (fittable by :func:`ahv.analysis.calibrate.calibrate`): name -> metadata with
the valid range ``lo``, ``hi``, the ``plausible`` range, the ``meaning`` and what it ``acts_on``."""

DEFAULT_CALIBRATION = Calibration()
"""The uncalibrated (first-principles) model."""


def _builtins() -> dict[str, Any]:
    return builtin_files(*_DIR)


def list_calibrations() -> dict[str, str]:
    """Shipped calibrations, ``name -> description`` (the ``description`` key of the file).

    Examples
    --------
    >>> "chen2020-matched" in list_calibrations()
    True
    """
    out = {}
    for name in sorted(_builtins()):
        data = tomllib.loads(_builtins()[name].read_text(encoding="utf-8"))
        out[name] = str(data.get("description", ""))
    return out


def load_calibration(name_or_path: str | os.PathLike[str] | None) -> Calibration:
    """A shipped calibration by name, the ``[calibration]`` table of a TOML file, or the default.

    Parameters
    ----------
    name_or_path : str, path-like or None
        ``None``, ``"none"`` or ``"first-principles"`` (the uncalibrated model), a shipped name
        (:func:`list_calibrations`) or the path of a TOML file with a ``[calibration]`` table.

    Raises
    ------
    ConfigError
        Unknown name, unreadable or invalid file, no ``[calibration]`` table, or an invalid factor (one line
        naming the file).
    """
    if name_or_path is None or (isinstance(name_or_path, str) and name_or_path in NONE_NAMES):
        return DEFAULT_CALIBRATION
    text, source, _ = read_builtin_or_file("calibration", name_or_path, _builtins())
    data = parse_toml(text, "calibration", source)
    if "calibration" not in data:
        raise ConfigError(f"calibration {source}: the file has no [calibration] table")
    return Calibration.from_dict(data["calibration"], f"calibration {source}")


def describe_calibration(
    reference: str | os.PathLike[str] | None = None,
    calibration: Calibration | None = None,
    unnamed: str = "unnamed",
) -> tuple[str, dict[str, Any] | None]:
    """The calibration an output records: its name and its factors that differ from the default.

    Parameters
    ----------
    reference : str, path-like or None
        What selected the calibration (a ``--calibration`` value, a scenario's ``calibration``), recorded as
        given; ``None`` or a name of :data:`NONE_NAMES`: none.
    calibration : Calibration, optional
        The calibration the output was made with (default: read from ``reference``).
    unnamed : str
        The name recorded for a non-default ``calibration`` without a ``reference`` (e.g. one from a vehicle
        file).

    Returns
    -------
    name : str
        ``"none"`` for the first-principles model (every factor at its default), else ``reference`` or
        ``unnamed``.
    factors : dict or None
        :meth:`Calibration.changed` (empty for none); None when ``reference`` can no longer be read (a
        calibration file moved since the run), so an export never fails on it.

    Examples
    --------
    >>> describe_calibration(None)
    ('none', {})
    >>> name, factors = describe_calibration("chen2020-matched")
    >>> name, sorted(factors)[:2]
    ('chen2020-matched', ['aero_load', 'elevator_effectiveness'])
    """
    named = reference is not None and not (isinstance(reference, str) and reference in NONE_NAMES)
    name = os.fspath(reference) if reference is not None and named else unnamed
    if calibration is None:
        try:
            calibration = load_calibration(reference)
        except ConfigError:
            return name, None
    if calibration.is_default:
        return "none", {}
    return name, calibration.changed()


def calibration_path(name: str) -> Path:
    """Path of the shipped calibration ``name`` (package data)."""
    files = _builtins()
    if name not in files:
        raise ConfigError(
            f"calibration {name!r} is not shipped; shipped: {', '.join(sorted(files)) or 'none'}"
        )
    return Path(str(files[name]))


def table_calibration(table: Any) -> Calibration | None:
    """The calibration a force table was built with (from its ``vehicle_toml`` provenance attribute), or
    None when the table carries no vehicle provenance."""
    text = (getattr(table, "attrs", None) or {}).get("vehicle_toml")
    if not text:
        return None
    return _parsed_calibration(str(text))


@functools.lru_cache(maxsize=16)
def _parsed_calibration(vehicle_toml: str) -> Calibration | None:
    """The calibration of a table's ``vehicle_toml`` text (parsed once per text: every simulation on a
    table checks it)."""
    try:
        data = tomllib.loads(vehicle_toml)
    except tomllib.TOMLDecodeError:
        return None
    return Calibration.from_dict(data.get("calibration", {}), "force table")


def check_table_calibration(table: Any, vehicle: Any) -> None:
    """Raise unless ``table`` was built with the calibration of ``vehicle`` (so that a calibrated plant never
    runs on uncalibrated tabulated forces, nor the reverse).

    Raises
    ------
    ConfigError
        The table's calibration differs from the vehicle's, or the vehicle is calibrated and the table has
        no vehicle provenance to check.
    """
    built = table_calibration(table)
    wanted = vehicle.calibration
    if built is None:
        if wanted != DEFAULT_CALIBRATION:
            raise ConfigError(
                "the force table has no vehicle provenance (attribute vehicle_toml), so it cannot be checked "
                f"against the plant's calibration {wanted.changed()}; build the table from the calibrated "
                "force model (ahv.table.cached_table)"
            )
        return
    if built != wanted:
        raise ConfigError(
            f"the force table was built with calibration {built.changed() or 'none'}, the plant has "
            f"{wanted.changed() or 'none'}; build the table from the plant's force model "
            "(ahv.table.cached_table)"
        )
