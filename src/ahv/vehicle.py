"""Vehicle definition: geometry, mass properties, structure and engine constants (SI, per unit span).

The defaults are the paper's appendix (Chen et al. 2020, "Appendix"), which repeats the Bolender & Doman /
Parker et al. vehicle in SI units. The model is two-dimensional, so every extensive quantity is per metre
of span: masses in kg/m, inertia in kg m^2/m, areas in m^2/m, stiffness in N m^2/m (model notes §0).
Inside ``ahv`` all angles are radians; only files and messages use degrees.

Classes
-------
:class:`Geometry`, :class:`MassProperties`, :class:`Structure`, :class:`Engine` (frozen, validated) and
:class:`Vehicle`, which combines them. ``Vehicle()`` (also :meth:`Vehicle.paper` and
:data:`DEFAULT_VEHICLE`) is the paper's vehicle; ``src/ahv/data/paper_vehicle.toml`` holds the same data.

TOML format
-----------
One table per part, ``[geometry]``, ``[mass]``, ``[structure]``, ``[engine]``, and optionally
``[calibration]`` (the calibration factors of :mod:`ahv.calibration`; absent, and not written, when every
factor has its default, so that the uncalibrated vehicle's text and hash are those of a vehicle without
factors). Each key is the Python field name followed by its unit, so a file is readable without this
module:

* ``_m``, ``_kg_per_m``, ``_J_per_kg`` ...: unit tokens joined by ``_``; ``per`` divides, a trailing digit
  is a power (``m2`` = m^2). ``per_m`` at the end marks a per-unit-span quantity.
* ``_deg``: an angle in degrees (converted to radians on reading).
* ``_ratio``: a dimensionless number (area ratio, damping ratio, efficiency, fuel/air ratio).

For example ``L_m`` (length [m]), ``tau1u_deg`` (angle [deg]), ``m_kg_per_m`` (mass [kg/m]),
``Iy_kg_m2_per_m`` (pitch inertia [kg m^2/m]), ``mhat_f_kg_per_m2`` (beam mass per length per span
[kg/m^2]), ``EI_N_m2_per_m`` (bending stiffness [N m^2/m]), ``zeta_ratio``. The full list is
:func:`toml_keys`. Unknown tables or keys raise :class:`~ahv.errors.ConfigError`; missing keys take the
paper's values. Floats are written with Python's shortest round-trip repr, and angles are stored as the
radian value that the written degrees convert back to exactly, so ``Vehicle -> TOML -> Vehicle`` is exact.

:meth:`Vehicle.hash` is the SHA-256 of the canonical TOML text (no comments; keys in field order), the key
for force-table cache invalidation: any change of any parameter changes it.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, ClassVar

import tomli_w

from ahv.calibration import DEFAULT_CALIBRATION, Calibration
from ahv.constants import CP_AIR
from ahv.errors import ConfigError
from ahv.units import DEG

__all__ = [
    "DEFAULT_VEHICLE",
    "Engine",
    "Geometry",
    "MassProperties",
    "Structure",
    "Vehicle",
    "paper_vehicle_path",
    "toml_keys",
]

_INF = math.inf


def _param(
    default: float,
    key: str,
    unit: str,
    lo: float = -_INF,
    hi: float = _INF,
    *,
    lo_closed: bool = False,
    hi_closed: bool = False,
    angle: bool = False,
) -> Any:
    """A float field with its TOML key, unit and valid interval (checked in ``__post_init__``).

    For angles ``default``, ``lo`` and ``hi`` are in degrees; the field itself holds radians.
    """
    meta = {
        "key": key,
        "unit": unit,
        "lo": lo,
        "hi": hi,
        "lo_closed": lo_closed,
        "hi_closed": hi_closed,
        "angle": angle,
    }
    return field(default=_canonical_angle(default * DEG) if angle else float(default), metadata=meta)


def _canonical_angle(rad: float) -> float:
    """The radian value nearest ``rad`` that survives ``rad -> deg -> rad`` exactly.

    ``(x / DEG) * DEG`` differs from ``x`` by one ulp for ~10% of floats; its result is a fixed point, so
    angles are stored canonicalised and the TOML round trip is exact.
    """
    for _ in range(8):
        nxt = (rad / DEG) * DEG
        if nxt == rad:
            break
        rad = nxt
    return rad


def _fmt(x: float) -> str:
    return f"{x:.10g}"


def _interval(meta: Mapping[str, Any]) -> str:
    lo, hi = meta["lo"], meta["hi"]
    left = "[" if meta["lo_closed"] else "("
    right = "]" if meta["hi_closed"] else ")"
    lo_s = "-inf" if lo == -_INF else _fmt(lo)
    hi_s = "inf" if hi == _INF else _fmt(hi)
    return f"{left}{lo_s}, {hi_s}{right}"


class _Part:
    """Mixin: coercion, range validation and dict conversion of one vehicle part (one TOML table)."""

    _section: ClassVar[str]

    def _fail(self, name: str, value: float, valid: str) -> None:
        f = next(f for f in dataclasses.fields(self) if f.name == name)
        meta = f.metadata
        shown = f"{_fmt(value / DEG)} deg" if meta["angle"] else f"{_fmt(value)} {meta['unit']}".rstrip()
        raise ConfigError(
            f"vehicle {self._section}.{name} (TOML key {meta['key']!r}) = {shown} is invalid; "
            f"valid range: {valid}"
        )

    def _coerce_and_check_ranges(self) -> None:
        for f in dataclasses.fields(self):
            meta = f.metadata
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(
                    f"vehicle {self._section}.{f.name} (TOML key {meta['key']!r}) must be a real number, "
                    f"got {value!r} ({type(value).__name__})"
                )
            value = float(value)
            unit = "deg" if meta["angle"] else meta["unit"]
            shown = value / DEG if meta["angle"] else value
            lo, hi = meta["lo"], meta["hi"]
            ok = math.isfinite(value)
            ok = ok and (shown >= lo if meta["lo_closed"] else shown > lo)
            ok = ok and (shown <= hi if meta["hi_closed"] else shown < hi)
            if not ok:
                self._fail(f.name, value, f"{_interval(meta)} {unit}".rstrip())
            if meta["angle"]:
                value = _canonical_angle(value)
            object.__setattr__(self, f.name, value)

    def to_dict(self) -> dict[str, float]:
        """The part as ``{toml_key: value}``, angles in degrees, in field order."""
        out = {}
        for f in dataclasses.fields(self):
            value = getattr(self, f.name)
            out[f.metadata["key"]] = value / DEG if f.metadata["angle"] else value
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Any:
        """Build the part from ``{toml_key: value}``; missing keys take the paper's value."""
        if not isinstance(data, Mapping):
            raise ConfigError(f"vehicle [{cls._section}] must be a table, got {type(data).__name__}")
        by_key = {f.metadata["key"]: f for f in dataclasses.fields(cls)}
        kwargs = {}
        for key, value in data.items():
            if key not in by_key:
                raise ConfigError(
                    f"unknown key {cls._section}.{key!r} in vehicle definition; valid keys: "
                    f"{', '.join(by_key)}"
                )
            f = by_key[key]
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(
                    f"vehicle {cls._section}.{key} must be a real number, got {value!r} "
                    f"({type(value).__name__})"
                )
            kwargs[f.name] = float(value) * DEG if f.metadata["angle"] else float(value)
        return cls(**kwargs)


@dataclass(frozen=True)
class Geometry(_Part):
    """Two-dimensional vehicle geometry (paper appendix; layout model notes §1.1).

    Lengths are measured along the body axis from the nose. The elevator position (``x_cs``, ``z_cs``) is
    relative to the CG: ``x_cs`` aft of it, ``z_cs`` below it [choice, model notes §1.2 / §13.3]. Angles
    are in radians (the TOML file and messages use degrees).

    Notes
    -----
    Cross-field checks (in ``__post_init__``): ``L_f + L_n < L``; ``|L_f + L_n + L_a - L| <= 0.01 L`` (the
    contour closes; the paper's SI values are 0.004 m short); ``0 < x_cg < L``; the CG lies inside the body
    contour (between the upper surface and the ramp / engine-top / aftbody line); ``0 < x_cs <= L - x_cg``
    (the elevator load acts on the aft beam, model notes §4.3); ``|z_cs| < L``.
    """

    _section: ClassVar[str] = "geometry"

    L: float = _param(30.48, "L_m", "m", 0.0)
    """Vehicle length L [m] (paper appendix; 100 ft)."""
    L_f: float = _param(14.32, "L_f_m", "m", 0.0)
    """Forebody (ramp) horizontal length L_f, nose to inlet [m] (paper appendix; 47 ft = 14.3256 m)."""
    L_a: float = _param(10.06, "L_a_m", "m", 0.0)
    """Aftbody horizontal length L_a [m] (paper appendix; 33 ft); used in the tau2 closure only."""
    L_n: float = _param(6.096, "L_n_m", "m", 0.0)
    """Engine (nacelle) length L_n [m] (paper appendix; 20 ft)."""
    h_i: float = _param(1.067, "h_i_m", "m", 0.0)
    """Inlet height h_i, ramp end to cowl lip [m] (paper appendix; 3.5 ft)."""
    tau1u: float = _param(3.0, "tau1u_deg", "rad", 0.0, 45.0, angle=True)
    """Upper-surface angle tau_1u to the body axis [rad] (paper appendix: 3 deg)."""
    tau1l: float = _param(6.2, "tau1l_deg", "rad", 0.0, 45.0, angle=True)
    """Lower-forebody (ramp) angle tau_1l to the body axis [rad] (paper appendix: 6.2 deg)."""
    tau2: float = _param(14.41, "tau2_deg", "rad", 0.0, 45.0, angle=True)
    """Stated trailing-edge included angle tau_2 [rad] (paper appendix: 14.41 deg). Kept for the closure
    check only; the force model takes the aftbody angle from the contour (:mod:`ahv.forces.geometry`)."""
    x_cg: float = _param(16.76, "x_cg_m", "m", 0.0)
    """CG position aft of the nose x-bar [m] (paper appendix; 55 ft). Also the fore-beam length."""
    z_cg: float = _param(0.0, "z_cg_m", "m")
    """CG height z-bar above the body axis [m] (paper appendix: 0)."""
    x_cs: float = _param(9.144, "x_cs_m", "m", 0.0)
    """Elevator centre, distance aft of the CG x_cs [m] (paper appendix; 30 ft; "aft" is a choice,
    model notes §1.2)."""
    z_cs: float = _param(1.0668, "z_cs_m", "m")
    """Elevator centre, distance below the CG z_cs [m] (paper appendix, no unit printed; 3.5 ft; "below"
    is a choice, model notes §1.2)."""
    S_cs: float = _param(5.1816, "S_cs_m2_per_m", "m^2/m", 0.0)
    """Elevator area per unit span S_cs [m^2/m] (paper appendix prints m^2; 17 ft^2/ft, model notes §0)."""
    A_e: float = _param(1.524, "A_e_m2_per_m", "m^2/m", 0.0)
    """Engine exit area per unit span A_e [m^2/m] (paper appendix; 5 ft; conflicts with A_n A_d h_i,
    model notes §3.4)."""
    A_n: float = _param(6.35, "A_n_ratio", "", 1.0, lo_closed=True)
    """Nozzle area ratio A-bar_n = A_e/A_3 [-] (paper appendix; >= 1: the nozzle expands)."""
    A_d: float = _param(1.0, "A_d_ratio", "", 0.0, 1.0, hi_closed=True)
    """Diffuser area ratio A-bar_d = A_2/A_1 [-] (paper appendix; choice: 0 < A_d <= 1 because a
    supersonic diffuser contracts, model notes §3.1)."""

    def __post_init__(self) -> None:
        self._coerce_and_check_ranges()
        L = self.L
        if not self.L_f + self.L_n < L:
            self._fail("L_f", self.L_f, f"L_f + L_n < L = {_fmt(L)} m (L_n = {_fmt(self.L_n)} m)")
        gap = self.L_f + self.L_n + self.L_a - L
        if abs(gap) > 0.01 * L:
            self._fail(
                "L_a",
                self.L_a,
                f"|L_f + L_n + L_a - L| <= 0.01 L, i.e. L_a in [{_fmt(0.99 * L - self.L_f - self.L_n)}, "
                f"{_fmt(1.01 * L - self.L_f - self.L_n)}] m",
            )
        if not self.x_cg < L:
            self._fail("x_cg", self.x_cg, f"(0, L) = (0, {_fmt(L)}) m")
        z_lo, z_hi = self._body_z_limits(self.x_cg)
        if not z_lo < self.z_cg < z_hi:
            self._fail("z_cg", self.z_cg, f"({_fmt(z_lo)}, {_fmt(z_hi)}) m (inside the body at x_cg)")
        if not self.x_cs <= L - self.x_cg:
            self._fail("x_cs", self.x_cs, f"(0, L - x_cg] = (0, {_fmt(L - self.x_cg)}] m (on the aft beam)")
        if not abs(self.z_cs) < L:
            self._fail("z_cs", self.z_cs, f"(-L, L) = ({_fmt(-L)}, {_fmt(L)}) m")

    def _body_z_limits(self, x: float) -> tuple[float, float]:
        """Lower and upper body-contour heights at station x [m] (engine excluded; model notes §1.1)."""
        z_upper = x * math.tan(self.tau1u)
        z_ramp = -self.L_f * math.tan(self.tau1l)
        x_aft = self.L_f + self.L_n
        if x <= self.L_f:
            z_lower = -x * math.tan(self.tau1l)
        elif x <= x_aft:
            z_lower = z_ramp
        else:  # aftbody line from the engine-exit top to the trailing edge
            z_lower = z_ramp + (x - x_aft) * (self.L * math.tan(self.tau1u) - z_ramp) / (self.L - x_aft)
        return z_lower, z_upper


@dataclass(frozen=True)
class MassProperties(_Part):
    """Rigid-body and beam mass properties per unit span (paper appendix; model notes §4.1).

    Notes
    -----
    ``m`` is not required to equal ``mhat_f x_cg + mhat_a (L - x_cg)`` (6462 + 7903 = 14365 kg/m for the
    paper's data, model notes §4.1): choice, because mass dispersions (e.g. m x 1.2, model notes §10.1)
    perturb the rigid-body mass alone.
    """

    _section: ClassVar[str] = "mass"

    m: float = _param(14364.0, "m_kg_per_m", "kg/m", 0.0)
    """Vehicle mass per unit span m [kg/m] (paper appendix; 300 slug/ft)."""
    Iy: float = _param(2.2241e6, "Iy_kg_m2_per_m", "kg m^2/m", 0.0)
    """Pitch moment of inertia about the CG per unit span I_y [kg m^2/m] (paper appendix; 5e5 slug ft^2/ft;
    used as given, model notes §4.1)."""
    mhat_f: float = _param(385.57, "mhat_f_kg_per_m2", "kg/m^2", 0.0)
    """Fore-beam mass per unit length per unit span m-hat_f [kg/m^2] (paper appendix prints kg/m)."""
    mhat_a: float = _param(575.99, "mhat_a_kg_per_m2", "kg/m^2", 0.0)
    """Aft-beam mass per unit length per unit span m-hat_a [kg/m^2] (paper appendix prints kg/m)."""

    def __post_init__(self) -> None:
        self._coerce_and_check_ranges()


@dataclass(frozen=True)
class Structure(_Part):
    """Beam stiffness and modal damping (model notes §4).

    The fuselage is two Euler-Bernoulli cantilevers clamped at the CG [paper]; their lengths are derived
    from the geometry, fore = x_cg and aft = L - x_cg (model notes §4.1), see
    :attr:`Vehicle.beam_length_fore` / :attr:`Vehicle.beam_length_aft`. The modes are in
    :mod:`ahv.forces.structure`.
    """

    _section: ClassVar[str] = "structure"

    EI: float = _param(6.323e8, "EI_N_m2_per_m", "N m^2/m", 0.0)
    """Bending stiffness per unit span EI [N m^2/m], both beams (paper appendix prints N m^2)."""
    zeta: float = _param(0.02, "zeta_ratio", "", 0.0, 1.0, lo_closed=True)
    """Modal damping ratio zeta [-], both modes (model notes §4.2 [derived]: -zeta omega matches the
    WCFDM real parts of paper Table 2)."""

    def __post_init__(self) -> None:
        self._coerce_and_check_ranges()


@dataclass(frozen=True)
class Engine(_Part):
    """Scramjet combustion constants (all [choice], model notes §3.2; fuel liquid hydrogen [paper])."""

    _section: ClassVar[str] = "engine"

    f_st: float = _param(0.0292, "f_st_ratio", "", 0.0, 1.0)
    """Stoichiometric fuel/air mass ratio f_st [-] (choice: H2-air 0.02924, BD family 0.0291-0.0292)."""
    H_f: float = _param(1.2e8, "H_f_J_per_kg", "J/kg", 0.0)
    """Fuel heating value H_f [J/kg] (choice: H2 lower heating value)."""
    eta_c: float = _param(0.82, "eta_c_ratio", "", 0.0, 1.0, hi_closed=True)
    """Combustion efficiency eta_c [-] (choice: not given by the paper, model notes §3.2 / §13.6; 0.82, a
    typical scramjet value, calibrated with viscous friction on so that the rigid M 8 / 26 km trim needs
    the paper's Phi: 0.266 vs 0.264, flexible 0.288 vs 0.2935, paper Table 1; docs/dynamics.md)."""
    cp: float = _param(CP_AIR, "cp_J_per_kg_K", "J/(kg K)", 0.0)
    """Specific heat of air at constant pressure c_p [J/(kg K)] (:data:`ahv.constants.CP_AIR`)."""

    def __post_init__(self) -> None:
        self._coerce_and_check_ranges()


_PARTS: dict[str, type[_Part]] = {
    "geometry": Geometry,
    "mass": MassProperties,
    "structure": Structure,
    "engine": Engine,
}


@dataclass(frozen=True)
class Vehicle:
    """The complete vehicle: geometry, mass, structure and engine. ``Vehicle()`` is the paper's vehicle.

    Examples
    --------
    >>> v = Vehicle()
    >>> round(v.beam_length_aft, 2)
    13.72
    >>> v2 = dataclasses.replace(v, mass=dataclasses.replace(v.mass, m=15000.0))
    >>> v2.hash() != v.hash()
    True
    """

    geometry: Geometry = field(default_factory=Geometry)
    """Geometry (:class:`Geometry`)."""
    mass: MassProperties = field(default_factory=MassProperties)
    """Mass properties (:class:`MassProperties`)."""
    structure: Structure = field(default_factory=Structure)
    """Beam stiffness and damping (:class:`Structure`)."""
    engine: Engine = field(default_factory=Engine)
    """Scramjet constants (:class:`Engine`)."""
    calibration: Calibration = field(default_factory=Calibration)
    """Calibration factors (:class:`~ahv.calibration.Calibration`; default: none, the first-principles
    model)."""

    def __post_init__(self) -> None:
        for name, cls in (*_PARTS.items(), ("calibration", Calibration)):
            if not isinstance(getattr(self, name), cls):
                raise ConfigError(
                    f"Vehicle.{name} must be a {cls.__name__}, got {type(getattr(self, name)).__name__}"
                )

    @classmethod
    def paper(cls) -> Vehicle:
        """The paper's vehicle (appendix values; identical to ``Vehicle()``)."""
        return cls()

    @property
    def beam_length_fore(self) -> float:
        """Fore-beam length L_f' = x_cg, CG to nose [m] (model notes §4.1 [derived])."""
        return self.geometry.x_cg

    @property
    def beam_length_aft(self) -> float:
        """Aft-beam length L_a' = L - x_cg, CG to trailing edge [m] (model notes §4.1 [derived])."""
        return self.geometry.L - self.geometry.x_cg

    # --- serialisation ------------------------------------------------------------------------------
    def with_calibration(self, calibration: Calibration) -> Vehicle:
        """This vehicle with ``calibration`` in place of its own."""
        return dataclasses.replace(self, calibration=calibration)

    def to_dict(self) -> dict[str, dict[str, Any]]:
        """Nested ``{table: {toml_key: value}}`` with unit-suffixed keys, angles in degrees; the
        ``calibration`` table only when some factor differs from its default."""
        out: dict[str, dict[str, Any]] = {name: getattr(self, name).to_dict() for name in _PARTS}
        if self.calibration != DEFAULT_CALIBRATION:
            out["calibration"] = self.calibration.to_dict()
        return out

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> Vehicle:
        """Build a vehicle from :meth:`to_dict` output (or parsed TOML).

        Raises
        ------
        ConfigError
            On an unknown table or key, a non-numeric value, or a value outside its valid range.
        """
        if not isinstance(data, Mapping):
            raise ConfigError(f"vehicle definition must be a table/mapping, got {type(data).__name__}")
        for name in data:
            if name not in _PARTS and name != "calibration":
                raise ConfigError(
                    f"unknown table {name!r} in vehicle definition; valid tables: "
                    f"{', '.join(_PARTS)}, calibration"
                )
        parts = {name: part.from_dict(data.get(name, {})) for name, part in _PARTS.items()}
        return cls(**parts, calibration=Calibration.from_dict(data.get("calibration", {}), "vehicle"))

    def to_toml_string(self) -> str:
        """Canonical TOML text (no comments), the input of :meth:`hash`."""
        return tomli_w.dumps(self.to_dict())

    def hash(self) -> str:
        """SHA-256 hex digest of :meth:`to_toml_string` (stable across runs and platforms); computed once per
        vehicle (it is frozen), since every simulation's trim memo and table check asks for it."""
        cached = self.__dict__.get("_hash")
        if cached is None:
            cached = hashlib.sha256(self.to_toml_string().encode("utf-8")).hexdigest()
            object.__setattr__(self, "_hash", cached)
        return cached

    def to_toml(self, path: str | os.PathLike[str]) -> None:
        """Write the vehicle to a TOML file (canonical text after a comment header)."""
        header = (
            "# ahv vehicle definition: SI per unit span, angles in degrees; key suffix = unit\n"
            f"# sha256 of the canonical content: {self.hash()}\n\n"
        )
        Path(path).write_text(header + self.to_toml_string(), encoding="utf-8")

    @classmethod
    def from_toml(cls, path: str | os.PathLike[str]) -> Vehicle:
        """Read a vehicle from a TOML file written by :meth:`to_toml` or by hand.

        Raises
        ------
        ConfigError
            If the file is not valid TOML or the content is invalid (see :meth:`from_dict`).
        FileNotFoundError
            If ``path`` does not exist.
        """
        with open(path, "rb") as fh:
            try:
                data = tomllib.load(fh)
            except tomllib.TOMLDecodeError as exc:
                raise ConfigError(f"vehicle file {os.fspath(path)!r} is not valid TOML: {exc}") from exc
            except UnicodeDecodeError as exc:
                raise ConfigError(
                    f"vehicle file {os.fspath(path)!r} is not a TOML text file (not UTF-8: {exc.reason} at "
                    f"byte {exc.start})"
                ) from None
        try:
            return cls.from_dict(data)
        except ConfigError as exc:
            raise ConfigError(f"{os.fspath(path)}: {exc}") from exc


def toml_keys() -> dict[str, dict[str, str]]:
    """The TOML key scheme: ``{table: {toml_key: python_field}}``."""
    return {
        name: {f.metadata["key"]: f.name for f in dataclasses.fields(part)} for name, part in _PARTS.items()
    }


def paper_vehicle_path() -> Path:
    """Path of the shipped ``paper_vehicle.toml`` (package data; equals ``Vehicle()``)."""
    return Path(str(resources.files("ahv") / "data" / "paper_vehicle.toml"))


DEFAULT_VEHICLE = Vehicle()
"""The paper's vehicle (appendix values)."""
