"""Calibration to reference data: fit the factors of :mod:`ahv.calibration` to targets (``ahv calibrate``).

A *targets file* (TOML) lists reference values with tolerances; :func:`calibrate` fits the chosen factors by
bounded least squares (``scipy.optimize.least_squares``, trust-region reflective) from several starts and
returns a :class:`CalibrationResult`: per target ours before / after / reference, per factor its value,
bounds and plausibility, the Jacobian's singular values and the factors' correlations (identifiability),
and the physical limits of the inertial coupling (:func:`ahv.dynamics.coupling.coupling_limits`).

Targets file
------------
::

    name = "chen2020"                   # optional; also the default name of the calibration
    description = "..."                 # optional
    parameters = ["aero_load", "forebody_centre"]   # factors to fit (default: all of ahv.calibration.FACTORS)
    starts = 6                          # number of starts (default 6): the start values, then Halton points

    [fixed]                             # factors held during the fit (default: the base vehicle's)
    upper_surface = "split"
    [start]                             # start values of fitted factors (default: as [fixed] / the vehicle's)
    [bounds]                            # fit bounds, inside the factor's valid range (default: that range)
    forebody_centre = [0.3, 0.9]

    [[target]]
    quantity = "trim.alpha_deg"         # see below
    model = "rigid"                     # rigid | flexible (trim); rigid | weak | strong (modes)
    mach = 8.0
    altitude_m = 26000.0
    value = 3.695
    tolerance = 0.2                     # absolute, or tolerance_percent = 10 (relative to |value|)
    weight = 1.0                        # optional, >= 0
    name = "table1.rigid.alpha_deg"     # optional identifier
    note = "..."                        # optional, shown beside the target (e.g. why it cannot be reached)

Quantities:

* ``trim.KEY``: a value of the trim (:meth:`~ahv.analysis.operating_point.OperatingPoint.to_dict`):
  ``alpha_deg``, ``delta_e_deg``, ``phi``, ``eta_f``, ``eta_a``, ``theta_deg``; ``model`` rigid or flexible
  (the weak model's trim, which the strong model shares).
* ``eigenvalue``: an eigenvalue of the model linearised about its trim, by mode ``label``
  (:data:`ahv.analysis.modes.LABEL_ORDER`); ``value`` a number (a real eigenvalue) or ``[re, im]`` (a
  complex pair by its Im > 0 member), whose parts count as two targets with the same tolerance rule. The
  eigenvalue targets of one model, condition and label are matched to that label's modes by nearest
  distance in file order (as ``ahv reproduce`` does).
* ``mode.KEY``: ``real``, ``imag``, ``wn_rad_s``, ``zeta``, ``period_s`` or ``time_constant_s`` of the
  mode ``index`` (default 0) of a ``label``, in :func:`~ahv.analysis.modes.modes` order (decreasing
  natural frequency).
* ``force.KEY``: ``lift_N_per_m``, ``drag_N_per_m``, ``moment_Nm_per_m``, ``thrust_N_per_m``, ``N_f`` or
  ``N_a`` of the force model at ``state = {altitude_m, mach, alpha_deg, delta_e_deg, phi, eta_f, eta_a}``
  (CFD or wind-tunnel data).

The residual of a target is ``weight * (ours - value) / tolerance``; the fit minimises half their sum of
squares. A target the model cannot evaluate at some factors (no trim, no mode with the label) contributes
:data:`PENALTY` there. Bad input (an unknown key or quantity, a label the model has no mode of, a factor
outside its valid range, a non-finite number) raises :class:`~ahv.errors.ConfigError` naming it.
"""

from __future__ import annotations

import dataclasses
import math
import os
import time
import tomllib
import warnings
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ahv.calibration import FACTORS, Calibration
from ahv.errors import AhvError, ConfigError
from ahv.tomlfiles import builtin_files, read_builtin_or_file

__all__ = [
    "MODE_KEYS",
    "MODEL_LABELS",
    "PENALTY",
    "TRIM_KEYS",
    "CalibrationResult",
    "Target",
    "TargetSet",
    "calibrate",
    "evaluate_targets",
    "load_targets",
]

TRIM_KEYS = ("alpha_deg", "delta_e_deg", "phi", "eta_f", "eta_a", "theta_deg")
"""Trim values a ``trim.KEY`` target may name (keys of ``OperatingPoint.to_dict``)."""
MODE_KEYS = ("real", "imag", "wn_rad_s", "zeta", "period_s", "time_constant_s")
"""Mode values a ``mode.KEY`` target may name (keys of ``Mode.to_dict``)."""
FORCE_KEYS = ("lift_N_per_m", "drag_N_per_m", "moment_Nm_per_m", "thrust_N_per_m", "N_f", "N_a")
"""Force-model outputs a ``force.KEY`` target may name (keys of ``Forces.to_json_dict``)."""
MODEL_LABELS = {
    "rigid": ("short period", "phugoid", "altitude", "other"),
    "weak": ("short period", "phugoid", "altitude", "flex", "other"),
    "strong": ("short period", "phugoid", "altitude", "aeroelastic", "other"),
}
"""Mode labels each model can have (:mod:`ahv.analysis.modes`: flex modes are "flex" in the weak model,
"aeroelastic" in the strong one)."""
STATE_KEYS = ("altitude_m", "mach", "alpha_deg", "delta_e_deg", "phi", "eta_f", "eta_a")
"""Keys of a ``force.KEY`` target's ``state``."""
PENALTY = 1.0e3
"""Residual of a target that cannot be evaluated at the current factors (no trim, no such mode)."""
DEFAULT_STARTS = 6
START_BOX = 0.25
"""Half-width of the box of the Halton starts around the start values, as a fraction of each factor's bound
width (choice: wide enough to leave the start's basin, narrow enough that trims exist)."""
_TARGET_KEYS = {
    "quantity", "model", "mach", "altitude_m", "value", "tolerance", "tolerance_percent", "weight", "name",
    "note", "label", "index", "state",
}  # fmt: skip
_FILE_KEYS = {"name", "description", "parameters", "starts", "fixed", "start", "bounds", "target"}
_TARGET_DIR = ("data", "calibration_targets")


# --- targets ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Target:
    """One scalar reference value (an ``[[target]]`` entry; a complex eigenvalue gives two).

    Attributes
    ----------
    name : str
        Identifier (from the file, or built from the quantity).
    quantity : str
        ``trim.KEY``, ``eigenvalue``, ``mode.KEY`` or ``force.KEY`` (module docstring).
    model : str
        ``rigid``, ``flexible``, ``weak`` or ``strong`` (``""`` for force targets).
    mach, altitude_m : float
        Flight condition (trim and mode targets).
    value : float
        Reference value, in the quantity's unit.
    tolerance : float
        Absolute tolerance (> 0), in the quantity's unit.
    weight : float
        Residual weight (>= 0).
    label : str
        Mode label (mode and eigenvalue targets).
    part : str
        ``"lambda"`` (real eigenvalue), ``"re"`` / ``"im"`` (parts of a pair), else ``""``.
    reference : complex
        The full reference eigenvalue (eigenvalue targets), used to match modes.
    index : int
        Mode rank within the label (``mode.KEY`` targets).
    state : tuple
        ``(altitude_m, mach, alpha_deg, delta_e_deg, phi, eta_f, eta_a)`` of a force target.
    note : str
        Free text shown beside the target.
    entry : int
        Index of the ``[[target]]`` entry it comes from (the two parts of a pair share it).
    """

    name: str
    quantity: str
    model: str
    mach: float
    altitude_m: float
    value: float
    tolerance: float
    weight: float = 1.0
    label: str = ""
    part: str = ""
    reference: complex = 0j
    index: int = 0
    state: tuple = ()
    note: str = ""
    entry: int = -1

    @property
    def condition(self) -> str:
        """``"M 8, 26 km"`` (or the force state)."""
        if self.quantity.startswith("force."):
            return ", ".join(f"{k} {v:g}" for k, v in zip(STATE_KEYS, self.state, strict=True))
        return f"M {self.mach:g}, {self.altitude_m / 1000:g} km"

    @property
    def kind(self) -> str:
        """The dynamic model the target needs: rigid, weak or strong (``""`` for a force target)."""
        if self.quantity.startswith("force."):
            return ""
        return "weak" if self.model == "flexible" else self.model


@dataclass(frozen=True)
class TargetSet:
    """A parsed targets file: targets, the factors to fit and their start values and bounds."""

    targets: tuple[Target, ...]
    parameters: tuple[str, ...]
    fixed: dict[str, Any] = field(default_factory=dict)
    start: dict[str, float] = field(default_factory=dict)
    bounds: dict[str, tuple[float, float]] = field(default_factory=dict)
    starts: int = DEFAULT_STARTS
    name: str = ""
    description: str = ""
    source: str = ""


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{where} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise ConfigError(f"{where} = {value!r} is not finite")
    return value


def _check_factor(name: str, where: str) -> None:
    if name not in FACTORS:
        raise ConfigError(f"{where}: unknown calibration factor {name!r}; valid: {', '.join(FACTORS)}")


def _in_range(name: str, value: float, where: str, bounds: tuple[float, float] | None = None) -> float:
    lo, hi = bounds or (FACTORS[name]["lo"], FACTORS[name]["hi"])
    value = _number(value, where)
    if not lo <= value <= hi:
        what = "bounds" if bounds else "valid range"
        raise ConfigError(f"{where} = {value:g} is outside the factor's {what} [{lo:g}, {hi:g}]")
    return value


def _tolerance(entry: Mapping[str, Any], value: float, where: str) -> float:
    has_abs, has_rel = "tolerance" in entry, "tolerance_percent" in entry
    if has_abs == has_rel:
        raise ConfigError(f"{where}: give exactly one of tolerance (absolute) and tolerance_percent")
    if has_abs:
        tol = _number(entry["tolerance"], f"{where}.tolerance")
    else:
        tol = _number(entry["tolerance_percent"], f"{where}.tolerance_percent") / 100.0 * abs(value)
    if not tol > 0.0:
        raise ConfigError(
            f"{where}: the tolerance must be > 0, got {tol:g} (a zero reference needs tolerance)"
        )
    return tol


def _parse_target(entry: Any, i: int) -> list[Target]:
    where = f"target[{i}]"
    if not isinstance(entry, Mapping):
        raise ConfigError(f"{where} must be a table")
    unknown = set(entry) - _TARGET_KEYS
    if unknown:
        raise ConfigError(
            f"{where}: unknown key(s) {', '.join(sorted(unknown))}; valid: {', '.join(sorted(_TARGET_KEYS))}"
        )
    quantity = entry.get("quantity")
    if not isinstance(quantity, str):
        raise ConfigError(f"{where}: quantity is missing (trim.KEY, eigenvalue, mode.KEY or force.KEY)")
    family, _, key = quantity.partition(".")
    valid = {"trim": TRIM_KEYS, "mode": MODE_KEYS, "force": FORCE_KEYS}
    if not (quantity == "eigenvalue" or (family in valid and key in valid[family])):
        raise ConfigError(
            f"{where}: unknown quantity {quantity!r}; valid: eigenvalue, "
            + ", ".join(f"{fam}.{k}" for fam, keys in valid.items() for k in keys)
        )
    where = f"{where} ({quantity})"
    if "value" not in entry:
        raise ConfigError(f"{where}: value is missing")
    weight = _number(entry.get("weight", 1.0), f"{where}.weight")
    if weight < 0.0:
        raise ConfigError(f"{where}.weight = {weight:g} must be >= 0")
    note = str(entry.get("note", ""))
    common: dict[str, Any] = {"weight": weight, "note": note, "entry": i}
    if family == "force":
        state = entry.get("state")
        if (
            not isinstance(state, Mapping)
            or set(state) - set(STATE_KEYS)
            or not {"altitude_m", "mach", "alpha_deg"} <= set(state)
        ):
            raise ConfigError(
                f"{where}: state must be a table with altitude_m, mach, alpha_deg and optionally "
                "delta_e_deg, phi, eta_f, eta_a"
            )
        st = tuple(_number(state.get(k, 0.0), f"{where}.state.{k}") for k in STATE_KEYS)
        value = _number(entry["value"], f"{where}.value")
        name = str(entry.get("name", f"{quantity}@{i}"))
        return [
            Target(
                name,
                quantity,
                "",
                math.nan,
                math.nan,
                value,
                _tolerance(entry, value, where),
                state=st,
                **common,
            )
        ]
    model = entry.get("model")
    models = ("rigid", "flexible") if family == "trim" else ("rigid", "weak", "strong")
    if model not in models:
        raise ConfigError(f"{where}: model = {model!r} must be one of {', '.join(models)}")
    mach = _number(entry.get("mach"), f"{where}.mach") if "mach" in entry else None
    alt = _number(entry.get("altitude_m"), f"{where}.altitude_m") if "altitude_m" in entry else None
    if mach is None or alt is None:
        raise ConfigError(f"{where}: mach and altitude_m are required")
    base = f"{model}.M{mach:g}_H{alt / 1000:g}km"
    if family == "trim":
        value = _number(entry["value"], f"{where}.value")
        name = str(entry.get("name", f"trim.{base}.{key}"))
        return [Target(name, quantity, model, mach, alt, value, _tolerance(entry, value, where), **common)]
    label = entry.get("label")
    if label not in MODEL_LABELS[model]:
        raise ConfigError(
            f"{where}: mode label {label!r} does not exist in the {model} model; its labels: "
            f"{', '.join(MODEL_LABELS[model])}"
        )
    common["label"] = label
    if family == "mode":
        index = entry.get("index", 0)
        if isinstance(index, bool) or not isinstance(index, int) or index < 0:
            raise ConfigError(f"{where}.index = {index!r} must be an integer >= 0")
        value = _number(entry["value"], f"{where}.value")
        name = str(entry.get("name", f"mode.{base}.{label.replace(' ', '_')}.{index}.{key}"))
        return [
            Target(
                name,
                quantity,
                model,
                mach,
                alt,
                value,
                _tolerance(entry, value, where),
                index=index,
                **common,
            )
        ]
    raw = entry["value"]
    if isinstance(raw, list):
        if len(raw) != 2:
            raise ConfigError(f"{where}.value must be a number or [re, im], got {raw!r}")
        re, im = (_number(v, f"{where}.value") for v in raw)
        if not im > 0.0:
            raise ConfigError(f"{where}.value = [{re:g}, {im:g}]: give the pair by its Im > 0 member")
        ref = complex(re, im)
        parts = (("re", re), ("im", im))
    else:
        ref = complex(_number(raw, f"{where}.value"), 0.0)
        parts = (("lambda", ref.real),)
    stem = str(entry.get("name", f"eig.{base}.{label.replace(' ', '_')}@{i}"))
    return [
        Target(
            f"{stem}.{part}" if len(parts) > 1 else stem,
            quantity,
            model,
            mach,
            alt,
            v,
            _tolerance(entry, v, f"{where} ({part})"),
            part=part,
            reference=ref,
            **common,
        )  # fmt: skip
        for part, v in parts
    ]


def _targets_from_dict(data: Mapping[str, Any], source: str) -> TargetSet:
    unknown = set(data) - _FILE_KEYS
    if unknown:
        raise ConfigError(
            f"unknown key(s) {', '.join(sorted(unknown))}; valid: {', '.join(sorted(_FILE_KEYS))}"
        )
    raw = data.get("target")
    if not isinstance(raw, list) or not raw:
        raise ConfigError("no [[target]] entries")
    targets: list[Target] = []
    for i, entry in enumerate(raw):
        targets.extend(_parse_target(entry, i))
    names = [t.name for t in targets]
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise ConfigError(f"duplicate target name(s) {', '.join(dup)}")
    params = data.get("parameters", list(FACTORS))
    if not isinstance(params, list) or not params or not all(isinstance(p, str) for p in params):
        raise ConfigError(f"parameters must be a non-empty list of factor names ({', '.join(FACTORS)})")
    for p in params:
        _check_factor(p, "parameters")
    fixed = data.get("fixed", {})
    if not isinstance(fixed, Mapping):
        raise ConfigError("[fixed] must be a table")
    for k, v in fixed.items():
        if k == "upper_surface":
            Calibration(upper_surface=v)  # validates
            continue
        _check_factor(k, "[fixed]")
        _in_range(k, v, f"fixed.{k}")
    bounds: dict[str, tuple[float, float]] = {}
    for k, v in (data.get("bounds") or {}).items():
        _check_factor(k, "[bounds]")
        if not isinstance(v, list) or len(v) != 2:
            raise ConfigError(f"bounds.{k} must be [lower, upper], got {v!r}")
        lo, hi = (_in_range(k, x, f"bounds.{k}") for x in v)
        if not lo < hi:
            raise ConfigError(f"bounds.{k} = [{lo:g}, {hi:g}]: lower must be < upper")
        bounds[k] = (lo, hi)
    start = {}
    for k, v in (data.get("start") or {}).items():
        _check_factor(k, "[start]")
        start[k] = _in_range(k, v, f"start.{k}", bounds.get(k))
    starts = data.get("starts", DEFAULT_STARTS)
    if isinstance(starts, bool) or not isinstance(starts, int) or starts < 1:
        raise ConfigError(f"starts = {starts!r} must be an integer >= 1")
    return TargetSet(
        tuple(targets), tuple(params), dict(fixed), start, bounds, starts, str(data.get("name", "")),
        str(data.get("description", "")), source,
    )  # fmt: skip


def load_targets(name_or_path: str | os.PathLike[str]) -> TargetSet:
    """Read a targets file (module docstring), or a shipped one by name (``chen2020``).

    Raises
    ------
    ConfigError
        Unreadable or invalid file; the one-line message names the file and the offending entry.
    """
    text, source, path = read_builtin_or_file("targets", name_or_path, builtin_files(*_TARGET_DIR))
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"targets {source}: invalid TOML: {' '.join(str(exc).split())}") from None
    try:
        spec = _targets_from_dict(data, source)
    except ConfigError as exc:
        raise ConfigError(f"targets {source}: {exc}") from None
    if not spec.name:
        spec = dataclasses.replace(spec, name=path.stem if path is not None else os.fspath(name_or_path))
    return spec


# --- evaluation ---------------------------------------------------------------------------------------------
@dataclass
class _Models:
    """The models and analyses one calibration needs, computed on demand and kept for its targets."""

    force_model: Any
    options: Any
    dyn: dict = field(default_factory=dict)
    trims: dict = field(default_factory=dict)
    modes: dict = field(default_factory=dict)

    def dynamic(self, kind: str):
        from ahv.dynamics import DynamicModel

        if kind not in self.dyn:
            self.dyn[kind] = DynamicModel(kind, self.force_model, self.options)
        return self.dyn[kind]

    def trim(self, kind: str, mach: float, alt: float):
        from ahv.analysis.trim import trim

        key = ("rigid" if kind == "rigid" else "weak", mach, alt)
        if key not in self.trims:
            try:
                self.trims[key] = trim(self.dynamic(key[0]), mach, alt)
            except AhvError as exc:
                self.trims[key] = exc
        return self.trims[key]

    def mode_list(self, kind: str, mach: float, alt: float):
        from ahv.analysis.linearize import linearize
        from ahv.analysis.modes import modes

        key = (kind, mach, alt)
        if key not in self.modes:
            op = self.trim(kind, mach, alt)
            if isinstance(op, Exception):
                self.modes[key] = op
            else:
                try:
                    self.modes[key] = modes(linearize(self.dynamic(kind), op))
                except AhvError as exc:
                    self.modes[key] = exc
        return self.modes[key]


def _note(exc: Exception) -> str:
    return " ".join(f"{type(exc).__name__}: {exc}".split())


def _target_values(targets: Sequence[Target], models: _Models) -> tuple[np.ndarray, list[str]]:
    """Our value of each target (NaN where it cannot be evaluated) and a note for those."""
    from ahv.analysis.modes import match_modes
    from ahv.units import DEG

    values = np.full(len(targets), np.nan)
    notes = [""] * len(targets)
    # eigenvalue targets: match per (model, condition, label) in file order, one match per reference
    groups: dict[tuple, list[int]] = {}
    for i, t in enumerate(targets):
        if t.quantity == "eigenvalue":
            groups.setdefault((t.kind, t.mach, t.altitude_m, t.label), []).append(i)
    for (kind, mach, alt, label), idx in groups.items():
        found = models.mode_list(kind, mach, alt)
        if isinstance(found, Exception):
            for i in idx:
                notes[i] = _note(found)
            continue
        entries: dict[int, list[int]] = {}  # the parts of one pair share one reference
        for i in idx:
            entries.setdefault(targets[i].entry, []).append(i)
        owner = list(entries.values())
        refs = [targets[members[0]].reference for members in owner]
        matched = match_modes(refs, [m for m in found if m.label == label])
        for m, members in zip(matched, owner, strict=True):
            for i in members:
                t = targets[i]
                if m is None:
                    notes[i] = f"no {label!r} mode in the {kind} model"
                elif t.part == "lambda":
                    values[i] = m.real
                    if m.pair:
                        notes[i] = "ours is an oscillatory pair (its real part shown)"
                else:
                    values[i] = m.real if t.part == "re" else m.imag
                    if not m.pair:
                        notes[i] = "ours is real"
    for i, t in enumerate(targets):
        family, _, key = t.quantity.partition(".")
        if family == "trim":
            op = models.trim(t.kind, t.mach, t.altitude_m)
            if isinstance(op, Exception):
                notes[i] = _note(op)
            else:
                values[i] = float(op.to_dict()[key])
        elif family == "mode":
            found = models.mode_list(t.kind, t.mach, t.altitude_m)
            if isinstance(found, Exception):
                notes[i] = _note(found)
                continue
            of_label = [m for m in found if m.label == t.label]
            if t.index >= len(of_label):
                notes[i] = f"the {t.kind} model has {len(of_label)} {t.label!r} mode(s), not index {t.index}"
                continue
            v = of_label[t.index].to_dict()[key]
            values[i] = math.nan if v is None else float(v)
        elif family == "force":
            from ahv.atmosphere import us1976

            h, mach, a, de, phi, ef, ea = t.state
            try:
                f = models.force_model.evaluate(
                    h, mach * us1976(h).speed_of_sound, a * DEG, ef, ea, de * DEG, phi
                )
                values[i] = float(f.to_json_dict()[key])
            except AhvError as exc:
                notes[i] = _note(exc)
    return values, notes


@dataclass(frozen=True)
class TargetValue:
    """Our value of one target at one calibration."""

    target: Target
    value: float
    note: str = ""

    @property
    def deviation(self) -> float:
        """ours - reference (NaN when not evaluated)."""
        return self.value - self.target.value

    @property
    def within(self) -> bool:
        """|ours - reference| <= tolerance."""
        return bool(abs(self.deviation) <= self.target.tolerance)

    @property
    def residual(self) -> float:
        """weight * (ours - reference) / tolerance, or :data:`PENALTY` when not evaluated."""
        if not math.isfinite(self.value):
            return PENALTY
        return self.target.weight * self.deviation / self.target.tolerance


def _base(vehicle, force_options, dynamics_options):
    from ahv.dynamics.eom import DynamicsOptions
    from ahv.forces.model import ForceOptions
    from ahv.vehicle import Vehicle

    return vehicle or Vehicle(), force_options or ForceOptions(), dynamics_options or DynamicsOptions()


def evaluate_targets(
    targets: TargetSet | Iterable[Target],
    calibration: Calibration | None = None,
    *,
    vehicle=None,
    force_options=None,
    dynamics_options=None,
) -> list[TargetValue]:
    """Our value of every target with ``calibration`` (default: the vehicle's own).

    Parameters
    ----------
    targets : TargetSet or iterable of Target
        From :func:`load_targets`.
    calibration : Calibration, optional
        The factors (replacing the vehicle's).
    vehicle : ahv.vehicle.Vehicle, optional
        Base vehicle (default: the paper's).
    force_options : ahv.forces.model.ForceOptions, optional
    dynamics_options : ahv.dynamics.DynamicsOptions, optional

    Returns
    -------
    list of TargetValue
    """
    from ahv.forces.model import ForceModel

    vehicle, fopt, dopt = _base(vehicle, force_options, dynamics_options)
    tlist = list(targets.targets if isinstance(targets, TargetSet) else targets)
    if calibration is not None:
        vehicle = vehicle.with_calibration(calibration)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # limits are reported by the caller; equilibria were just trimmed
        values, notes = _target_values(tlist, _Models(ForceModel(vehicle, fopt), dopt))
    return [TargetValue(t, float(v), n) for t, v, n in zip(tlist, values, notes, strict=True)]


# --- the fit ------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class CalibrationResult:
    """What :func:`calibrate` found (see :meth:`to_dict` and :meth:`report` for everything it reports).

    Attributes
    ----------
    calibration : Calibration
        The fitted factors (with the fixed ones).
    initial : Calibration
        The factors the fit started from (the start values).
    parameters : tuple of str
        The fitted factors.
    bounds : dict
        Fit bounds ``name -> (lower, upper)``.
    before, after : list of TargetValue
        Every target at the start values and at the fit.
    cost_before, cost_after : float
        Half the sum of squared residuals.
    singular_values : ndarray
        Of the residuals' Jacobian with respect to the relative change of each fitted factor,
        d r_i / d ln p_j, at the fit (identifiability: a small one is a direction the targets barely see).
    correlation : ndarray
        Correlations of the fitted factors from (J^T J)^-1 with J = d r / d p (tolerances read as one
        standard deviation); |rho| near 1 means the targets cannot tell the two apart.
    std : dict
        One-standard-deviation uncertainty of each factor from the same covariance.
    starts : list of dict
        Each start: its factors, the fitted factors, cost, evaluations, status.
    plausibility : dict
        Per factor: value, plausible range, ``ok`` and a reason when not plausible.
    coupling : dict
        :meth:`ahv.dynamics.coupling.CouplingLimits.to_dict` at the fit.
    seconds : float
        Wall time of the fit.
    name, description, source : str
        From the targets file.
    """

    calibration: Calibration
    initial: Calibration
    parameters: tuple[str, ...]
    bounds: dict[str, tuple[float, float]]
    before: list[TargetValue]
    after: list[TargetValue]
    cost_before: float
    cost_after: float
    singular_values: np.ndarray
    correlation: np.ndarray
    std: dict[str, float]
    starts: list[dict]
    plausibility: dict[str, dict]
    coupling: dict
    seconds: float
    nfev: int
    name: str = ""
    description: str = ""
    source: str = ""

    @property
    def n_within(self) -> tuple[int, int]:
        """(targets within tolerance before, after)."""
        return sum(v.within for v in self.before), sum(v.within for v in self.after)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready dict (``ahv calibrate --json``)."""

        def fin(x: float) -> float | None:
            return float(x) if math.isfinite(x) else None

        return {
            "name": self.name,
            "description": self.description,
            "targets_file": self.source,
            "calibration": self.calibration.to_dict(),
            "parameters": {
                p: {
                    "start": getattr(self.initial, p),
                    "value": getattr(self.calibration, p),
                    "lower": self.bounds[p][0],
                    "upper": self.bounds[p][1],
                    "at_bound": _at_bound(getattr(self.calibration, p), self.bounds[p]),
                    "std": fin(self.std[p]),
                }
                | self.plausibility[p]
                for p in self.parameters
            },
            "targets": [
                {
                    "name": b.target.name,
                    "quantity": b.target.quantity,
                    "model": b.target.model,
                    "condition": b.target.condition,
                    "reference": b.target.value,
                    "tolerance": b.target.tolerance,
                    "weight": b.target.weight,
                    "before": fin(b.value),
                    "after": fin(a.value),
                    "within_before": b.within,
                    "within_after": a.within,
                    "note": a.note or a.target.note,
                }
                for b, a in zip(self.before, self.after, strict=True)
            ],
            "cost_before": self.cost_before,
            "cost_after": self.cost_after,
            "within_before": self.n_within[0],
            "within_after": self.n_within[1],
            "n_targets": len(self.after),
            "singular_values": [float(s) for s in self.singular_values],
            "correlation": [[fin(x) for x in row] for row in self.correlation],
            "starts": self.starts,
            "coupling_limits": self.coupling,
            "seconds": self.seconds,
            "nfev": self.nfev,
        }

    def to_toml(self) -> str:
        """The calibration file: the ``[calibration]`` table and a ``[fit]`` record of this fit."""
        import tomli_w

        from ahv import __version__

        d = self.to_dict()
        fit = {
            "targets_file": self.source,
            "parameters": list(self.parameters),
            "cost_before": self.cost_before,
            "cost_after": self.cost_after,
            "targets_within_before": d["within_before"],
            "targets_within_after": d["within_after"],
            "n_targets": d["n_targets"],
            "singular_values": d["singular_values"],
            "ahv_version": __version__,
            "implausible": sorted(k for k, v in self.plausibility.items() if not v["plausible"]),
            "coupling_violations": list(self.coupling.get("violations", [])),
            "missed": sorted(t["name"] for t in d["targets"] if not t["within_after"]),
        }
        header = (
            f"# ahv calibration {self.name!r}, fitted by `ahv calibrate` to {self.source}\n"
            "# The [calibration] table is what `--calibration` reads; [fit] records the fit "
            "(docs/fidelity.md).\n"
        )
        body = {"description": self.description or f"calibration fitted to {self.source}"}
        body |= {"calibration": self.calibration.to_dict(), "fit": fit}
        return header + tomli_w.dumps(body)

    def report(self) -> str:
        """The fit as Markdown tables: targets, factors, identifiability, physical limits, starts."""
        return _report(self)


def _at_bound(value: float, bounds: tuple[float, float]) -> str:
    lo, hi = bounds
    tol = 1e-6 * max(1.0, hi - lo)
    return "lower" if value - lo <= tol else "upper" if hi - value <= tol else ""


def _plausibility(cal: Calibration, names: Iterable[str], limits) -> dict[str, dict]:
    out = {}
    bad = cal.implausible()
    for p in names:
        if p == "inertial_coupling":
            lo, hi = 0.0, limits.cauchy_schwarz_limit
            reason = "; ".join(limits.violations)
        else:
            lo, hi = FACTORS[p]["plausible"]
            reason = bad.get(p, "")
        out[p] = {"plausible_range": [lo, hi], "plausible": not reason, "reason": reason}
    return out


def _halton_starts(x0: np.ndarray, lo: np.ndarray, hi: np.ndarray, n: int) -> list[np.ndarray]:
    starts = [x0]
    if n > 1:
        from scipy.stats import qmc

        width = START_BOX * (hi - lo)
        box_lo, box_hi = np.maximum(lo, x0 - width), np.minimum(hi, x0 + width)
        pts = qmc.Halton(len(x0), scramble=False).random(n)[1:]  # skip the origin of the sequence
        starts += [box_lo + u * (box_hi - box_lo) for u in pts]
    return starts


def calibrate(
    targets: TargetSet | str | os.PathLike[str],
    parameters: Sequence[str] | None = None,
    *,
    vehicle=None,
    force_options=None,
    dynamics_options=None,
    starts: int | None = None,
    progress: Callable[[int, int, float], None] | None = None,
) -> CalibrationResult:
    """Fit calibration factors to reference targets by bounded least squares from several starts.

    Parameters
    ----------
    targets : TargetSet or path or name
        The targets (:func:`load_targets`).
    parameters : sequence of str, optional
        Factors to fit (default: the file's ``parameters``, else all of :data:`ahv.calibration.FACTORS`).
    vehicle : ahv.vehicle.Vehicle, optional
        Base vehicle (default: the paper's); its calibration gives the values of the factors neither fitted
        nor in the file's ``[fixed]``, and the default start values.
    force_options, dynamics_options : optional
        :class:`~ahv.forces.model.ForceOptions`, :class:`~ahv.dynamics.DynamicsOptions`.
    starts : int, optional
        Number of starts (default: the file's ``starts``, 6): the start values, then Halton points in a box
        of :data:`START_BOX` x the bound width around them.
    progress : callable, optional
        Called as ``progress(start_index, n_starts, best_cost)`` after each start.

    Returns
    -------
    CalibrationResult

    Raises
    ------
    ConfigError
        Unknown factor, bad targets file, or start values outside the bounds.

    Notes
    -----
    ``scipy.optimize.least_squares`` (``method="trf"``, 2-point differences with a relative step of 1e-4,
    ``xtol = ftol = gtol = 1e-10``) on the residuals ``weight * (ours - reference) / tolerance``. Each
    evaluation trims the models it needs from scratch (no warm start, so a result does not depend on the
    order of the evaluations) and linearises them (:func:`ahv.analysis.linearize.linearize`).
    """
    from scipy.optimize import least_squares

    from ahv.dynamics.coupling import coupling_limits

    spec = targets if isinstance(targets, TargetSet) else load_targets(targets)
    vehicle, fopt, dopt = _base(vehicle, force_options, dynamics_options)
    names = tuple(parameters) if parameters else spec.parameters
    if len(set(names)) != len(names):
        raise ConfigError(f"parameters {list(names)} name a factor twice")
    for p in names:
        _check_factor(p, "parameters")
    base = vehicle.calibration.replace(**spec.fixed)
    bounds = {p: spec.bounds.get(p, (FACTORS[p]["lo"], FACTORS[p]["hi"])) for p in names}
    x0 = []
    for p in names:
        v = spec.start.get(p, getattr(base, p))
        x0.append(_in_range(p, v, f"start value of {p}", bounds[p]))
    lo = np.array([bounds[p][0] for p in names])
    hi = np.array([bounds[p][1] for p in names])
    tlist = list(spec.targets)

    def cal_of(x: np.ndarray) -> Calibration:
        return base.replace(**{p: float(v) for p, v in zip(names, x, strict=True)})

    def values(x: np.ndarray) -> list[TargetValue]:
        return evaluate_targets(tlist, cal_of(x), vehicle=vehicle, force_options=fopt, dynamics_options=dopt)

    def residuals(x: np.ndarray) -> np.ndarray:
        return np.array([v.residual for v in values(x)])

    t0 = time.perf_counter()
    before = values(np.array(x0))
    cost_before = 0.5 * float(sum(v.residual**2 for v in before))
    runs, best, nfev = [], None, 0
    start_points = _halton_starts(np.array(x0), lo, hi, starts or spec.starts)
    for k, xs in enumerate(start_points):
        sol = least_squares(
            residuals, xs, bounds=(lo, hi), method="trf", jac="2-point", diff_step=1e-4,
            xtol=1e-10, ftol=1e-10, gtol=1e-10, max_nfev=400,
        )  # fmt: skip
        nfev += int(sol.nfev) + int(getattr(sol, "njev", 0) or 0) * len(names)
        runs.append(
            {
                "start": dict(zip(names, map(float, xs), strict=True)),
                "result": dict(zip(names, map(float, sol.x), strict=True)),
                "cost": float(sol.cost),
                "nfev": int(sol.nfev),
                "status": str(sol.message),
            }
        )
        if best is None or sol.cost < best.cost:
            best = sol
        if progress is not None:
            progress(k + 1, len(start_points), float(best.cost))
    assert best is not None
    fitted = cal_of(best.x)
    after = values(best.x)
    jac = np.asarray(best.jac, dtype=float)
    sv = np.linalg.svd(jac * best.x, compute_uv=False) if jac.size else np.empty(0)
    cov = np.linalg.pinv(jac.T @ jac)
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(std, std)
    limits = coupling_limits(vehicle.with_calibration(fitted), dopt.psi_a_sign)
    return CalibrationResult(
        calibration=fitted,
        initial=cal_of(np.array(x0)),
        parameters=names,
        bounds=bounds,
        before=before,
        after=after,
        cost_before=cost_before,
        cost_after=0.5 * float(sum(v.residual**2 for v in after)),
        singular_values=sv,
        correlation=corr,
        std=dict(zip(names, map(float, std), strict=True)),
        starts=runs,
        plausibility=_plausibility(fitted, names, limits),
        coupling=limits.to_dict(),
        seconds=time.perf_counter() - t0,
        nfev=nfev,
        name=spec.name,
        description=spec.description,
        source=spec.source,
    )


# --- report -------------------------------------------------------------------------------------------------
def _g(x: float | None, fmt: str = ".4g") -> str:
    return "n/a" if x is None or not math.isfinite(x) else f"{x:{fmt}}"


def _md(headers: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    out = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out


def _report(r: CalibrationResult) -> str:
    d = r.to_dict()
    wb, wa = r.n_within
    lines = [
        f"Calibration {r.name!r} to {r.source}: {len(r.after)} targets, within tolerance {wb} before, {wa} "
        f"after; cost {r.cost_before:.4g} -> {r.cost_after:.4g}; {len(r.starts)} starts, {r.nfev} "
        "evaluations, "
        f"{r.seconds:.1f} s.",
        "",
    ]
    rows = []
    for t in d["targets"]:
        mark = "yes" if t["within_after"] else "**no**"
        rows.append(
            (
                t["name"], t["condition"], _g(t["reference"]), _g(t["before"]), _g(t["after"]),
                f"±{t['tolerance']:.3g}", mark, t["note"],
            )
        )  # fmt: skip
    lines += _md(("target", "condition", "reference", "before", "after", "tolerance", "within", "note"), rows)
    lines.append("")
    rows = []
    for p, v in d["parameters"].items():
        lo, hi = v["plausible_range"]
        rows.append(
            (
                p, _g(v["start"]), _g(v["value"], ".5g"), f"[{v['lower']:g}, {v['upper']:g}]" + (
                    f" (at {v['at_bound']})" if v["at_bound"] else ""
                ), _g(v["std"], ".2g"), f"[{lo:.4g}, {hi:.4g}]", "yes" if v["plausible"] else "**no**",
                v["reason"],
            )
        )  # fmt: skip
    lines += _md(
        ("factor", "start", "fitted", "bounds", "1-sigma", "plausible range", "plausible", "why not"), rows
    )
    fixed = {k: v for k, v in r.calibration.changed().items() if k not in r.parameters}
    if fixed:
        lines += ["", "Held fixed: " + ", ".join(f"{k} = {v}" for k, v in fixed.items()) + "."]
    lines += [
        "",
        "Identifiability: singular values of d r / d ln p (residuals per relative change of each factor): "
        + ", ".join(_g(s) for s in r.singular_values)
        + (
            f" (condition number {r.singular_values[0] / r.singular_values[-1]:.3g})"
            if len(r.singular_values) > 1 and r.singular_values[-1] > 0
            else ""
        )
        + ".",
        "",
    ]
    if len(r.parameters) > 1:
        lines += _md(
            ("correlation", *r.parameters),
            (
                (p, *(_g(x, "+.3f") for x in row))
                for p, row in zip(r.parameters, d["correlation"], strict=True)
            ),
        )
        lines.append("")
    c = r.coupling
    lines.append(
        f"Inertial coupling k_c = {c['inertial_coupling']:.4g}: psi^2 / int m-hat x^2 dx = "
        f"{c['psi_sq_over_beam_inertia'][0]:.3f} (fore), {c['psi_sq_over_beam_inertia'][1]:.3f} (aft), "
        f"lambda^2 / beam mass = {c['lambda_sq_over_beam_mass'][0]:.3f}, "
        f"{c['lambda_sq_over_beam_mass'][1]:.3f} "
        f"(Cauchy-Schwarz: <= 1, i.e. k_c <= {c['cauchy_schwarz_limit']:.4g}); smallest scaled eigenvalue of "
        f"the mass matrix {c['mass_matrix_min_eigenvalue_scaled']:.3f} (definite for k_c < "
        f"{c['positive_definite_limit']:.4g})."
    )
    for v in c["violations"]:
        lines.append(f"- physical limit broken: {v}")
    lines.append("")
    rows = []
    for i, s in enumerate(r.starts):
        start = ", ".join(_g(v) for v in s["start"].values())
        fitted = ", ".join(_g(v, ".5g") for v in s["result"].values())
        rows.append((str(i), start, fitted, _g(s["cost"]), str(s["nfev"])))
    lines += _md(("start", f"from ({', '.join(r.parameters)})", "to", "cost", "evaluations"), rows)
    return "\n".join(lines)
