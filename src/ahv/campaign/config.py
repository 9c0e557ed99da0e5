"""Campaign files: validated, frozen pydantic models of a Monte Carlo robustness campaign read from TOML.

A campaign names a base scenario (:func:`ahv.sim.scenario.load_scenario`), optional fixed overrides of it,
a list of dispersions (one distribution per scenario field, addressed by a dotted path such as
``perturbation.thrust`` or ``commands.velocity[0].delta_m_s``), the number of runs, the seed, pass/fail
criteria on the metrics of :func:`ahv.sim.metrics.compute_metrics` and on the run status, and what to save
at which rate. Example (the built-in ``fig4-corners``, paper Eq. (59))::

    name = "fig4-corners"
    scenario = "fig4"
    seed = 0

    [[dispersion]]
    param = "perturbation.thrust"
    type = "levels"            # a full-factorial design: run i takes combination i mod 8
    values = [0.8, 1.2]
    # ... drag, moment ...

    [criteria]
    statuses = ["ok"]
    min_pass_rate = 1.0
    [criteria.metrics]
    V_settling_time_1ms_s = { max = 90.0 }

    [output]
    channels = ["V", "alpha", "delta_e", "phi", "V_cmd", "alpha_cmd"]
    save_rate_hz = 10.0

Distributions (``type``): ``uniform`` (``low < high``), ``normal`` (``mean``, ``sigma > 0``),
``truncated_normal`` (``mean``, ``sigma > 0``, ``low < high``), ``choice`` (``values``, optional
``weights``: a random pick per run) and ``levels`` (``values``: every ``levels`` dispersion together forms a
full-factorial design enumerated deterministically, the last declared varying fastest). ``sampling = "lhs"``
draws the random dispersions by Latin hypercube instead of independently.

Every model rejects unknown keys and non-finite numbers. :func:`load_campaign` also checks the campaign
against its base scenario -- the dispersed path exists and is a number (or a boolean for ``choice`` /
``levels``), the distribution's support lies inside the field's valid range (so every sampled run is a valid
scenario), the output rate divides the scenario's save rate -- and turns every problem into a one-line
:class:`~ahv.errors.ConfigError` naming the field, e.g.::

    campaign bad.toml: dispersion[0].high: must be > low = 1.2, got 0.8
    campaign bad.toml: dispersion[1] (perturbation.drag): normal is unbounded but the field's valid range is
    [0.5, 1.5]; use truncated_normal with low/high inside it
    campaign bad.toml: runs: Input should be greater than or equal to 1, got 0

Examples
--------
>>> c = load_campaign("fig4-corners")
>>> c.n_runs, [d.param for d in c.dispersion]
(8, ['perturbation.thrust', 'perturbation.drag', 'perturbation.moment'])
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    PrivateAttr,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from ahv.errors import ConfigError
from ahv.tomlfiles import builtin_files, checked, format_validation_error, parse_toml, read_builtin_or_file

__all__ = [
    "DEFAULT_CHANNELS",
    "GRID_FIELDS",
    "Bound",
    "Campaign",
    "Choice",
    "Criteria",
    "Dispersion",
    "Levels",
    "Normal",
    "Output",
    "TruncatedNormal",
    "Uniform",
    "apply_path",
    "field_info",
    "list_campaigns",
    "load_campaign",
    "parse_path",
]

DEFAULT_CHANNELS = ("V", "alpha", "q", "h", "theta", "eta_f", "eta_a", "delta_e", "phi", "V_cmd", "alpha_cmd")
"""Channels a campaign saves unless ``output.channels`` says otherwise."""

GRID_FIELDS = ("duration_s", "dt_s", "save_rate_hz")
"""Scenario fields that define the time grid; they cannot be dispersed (every run shares one time axis)."""

_CAMPAIGN_DIR = ("data", "campaigns")
_TAGS = ("uniform", "normal", "truncated_normal", "choice", "levels")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# --- dotted paths into a scenario ---------------------------------------------------------------------------
_TOKEN = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)((?:\[\d+\])*)")


def parse_path(path: str) -> tuple[str | int, ...]:
    """Split a dotted scenario path into keys and list indices.

    Parameters
    ----------
    path : str
        e.g. ``"perturbation.thrust"`` or ``"commands.velocity[0].delta_m_s"``.

    Returns
    -------
    tuple of str and int
        e.g. ``("commands", "velocity", 0, "delta_m_s")``.

    Raises
    ------
    ConfigError
        A malformed path.

    Examples
    --------
    >>> parse_path("commands.velocity[0].delta_m_s")
    ('commands', 'velocity', 0, 'delta_m_s')
    """
    parts: list[str | int] = []
    for piece in str(path).split("."):
        m = _TOKEN.fullmatch(piece)
        if m is None:
            raise ConfigError(f"{path!r} is not a dotted field path like 'perturbation.thrust' or 'a.b[0].c'")
        parts.append(m.group(1))
        parts.extend(int(i) for i in re.findall(r"\[(\d+)\]", m.group(2)))
    return tuple(parts)


def field_info(
    scenario: BaseModel, path: str, what: str = "scenario"
) -> tuple[Any, Any, tuple[float, bool, float, bool]]:
    """Resolve ``path`` on a scenario instance: its current value, its type and its valid range.

    Parameters
    ----------
    scenario : pydantic.BaseModel
        The (base) scenario, or another model (``ahv tune`` resolves controller fields with it).
    path : str
        Dotted path (:func:`parse_path`).
    what : str
        What ``scenario`` is, for messages (``"scenario"``, ``"controller"``).

    Returns
    -------
    value : Any
        The field's value in ``scenario``.
    annotation : type
        The field's declared type (``float``, ``bool`` ...).
    bounds : tuple
        ``(lower, lower_inclusive, upper, upper_inclusive)`` from the field's ``ge/gt/le/lt`` constraints
        (``-inf`` / ``inf`` when unconstrained).

    Raises
    ------
    ConfigError
        The path does not name a field of the scenario.
    """
    keys = parse_path(path)
    node: Any = scenario
    annotation: Any = None
    meta: list[Any] = []
    for depth, key in enumerate(keys):
        where = _join(keys[: depth + 1])
        if isinstance(key, int):
            if not isinstance(node, (tuple, list)):
                raise ConfigError(f"{where}: {_join(keys[:depth])} is not a list")
            if key >= len(node):
                raise ConfigError(
                    f"{where}: index {key} is out of range ({_join(keys[:depth])} has {len(node)})"
                )
            node = node[key]
            continue
        if not isinstance(node, BaseModel):
            raise ConfigError(f"{where}: {_join(keys[:depth]) or what} has no fields")
        fields = type(node).model_fields
        if key not in fields:
            raise ConfigError(
                f"{where}: no such {what} field; {_join(keys[:depth]) or what} has {', '.join(fields)}"
            )
        annotation, meta = fields[key].annotation, list(fields[key].metadata)
        node = getattr(node, key)
    lo, lo_inc, hi, hi_inc = -math.inf, True, math.inf, True
    for m in meta:
        for attr, strict in (("ge", False), ("gt", True)):
            if getattr(m, attr, None) is not None:
                lo, lo_inc = float(getattr(m, attr)), not strict
        for attr, strict in (("le", False), ("lt", True)):
            if getattr(m, attr, None) is not None:
                hi, hi_inc = float(getattr(m, attr)), not strict
    return node, annotation, (lo, lo_inc, hi, hi_inc)


def _join(keys: tuple) -> str:
    out = ""
    for k in keys:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out


def apply_path(data: dict[str, Any], path: str, value: Any) -> None:
    """Set ``path`` in a nested dict/list (a scenario's ``model_dump()``) to ``value``, in place.

    Examples
    --------
    >>> d = {"commands": {"velocity": [{"delta_m_s": 50.0}]}}
    >>> apply_path(d, "commands.velocity[0].delta_m_s", 40.0)
    >>> d
    {'commands': {'velocity': [{'delta_m_s': 40.0}]}}
    """
    keys = parse_path(path)
    node: Any = data
    for key in keys[:-1]:
        node = node[key]
    if isinstance(node, tuple):  # model_dump keeps tuples: pass a list copy (see _mutable)
        raise ConfigError(f"{path}: cannot set an element of a tuple; copy the dump with lists first")
    node[keys[-1]] = value


def _mutable(value: Any) -> Any:
    """A deep copy of a ``model_dump()`` with tuples turned into lists (so paths can be set)."""
    if isinstance(value, dict):
        return {k: _mutable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_mutable(v) for v in value]
    return value


# --- distributions ------------------------------------------------------------------------------------------
class _Distribution(_Model):
    param: str = Field(min_length=1, description="Dotted scenario path, e.g. 'perturbation.thrust'.")

    @field_validator("param", mode="after")
    @classmethod
    def _check_param(cls, param: str) -> str:
        parse_path(param)  # syntax only; existence is checked against the base scenario
        if param in GRID_FIELDS:
            raise ValueError(f"{param} defines the time grid shared by all runs and cannot be dispersed")
        return param

    random: ClassVar[bool] = True
    """Whether the dispersion is drawn from the run's random stream (``levels`` is enumerated instead)."""

    def support(self) -> tuple[float, float]:
        """Smallest and largest value the distribution can produce."""
        raise NotImplementedError

    def ppf(self, u: np.ndarray) -> np.ndarray:
        """Inverse cumulative distribution at probabilities ``u`` in (0, 1)."""
        raise NotImplementedError


def _above_low(cls, high: float, info: ValidationInfo) -> float:
    """Validator of a bounded distribution: ``high`` must exceed ``low``."""
    low = info.data.get("low")
    if low is not None and not high > low:
        raise ValueError(f"must be > low = {low:g}")
    return high


class Uniform(_Distribution):
    """Uniform on ``[low, high)``."""

    type: Literal["uniform"]
    low: float
    high: float

    _ordered = field_validator("high", mode="after")(_above_low)

    def support(self) -> tuple[float, float]:
        return self.low, self.high

    def ppf(self, u: np.ndarray) -> np.ndarray:
        return self.low + (self.high - self.low) * np.asarray(u, dtype=np.float64)


class Normal(_Distribution):
    """Normal with mean ``mean`` and standard deviation ``sigma > 0`` (unbounded)."""

    type: Literal["normal"]
    mean: float
    sigma: float = Field(gt=0.0)

    def support(self) -> tuple[float, float]:
        return -math.inf, math.inf

    def ppf(self, u: np.ndarray) -> np.ndarray:
        from scipy.special import ndtri

        return self.mean + self.sigma * ndtri(np.asarray(u, dtype=np.float64))


class TruncatedNormal(_Distribution):
    """Normal(``mean``, ``sigma``) conditioned on ``[low, high]``; the interval must hold probability."""

    type: Literal["truncated_normal"]
    mean: float
    sigma: float = Field(gt=0.0)
    low: float
    high: float

    _ordered = field_validator("high", mode="after")(_above_low)

    @model_validator(mode="after")
    def _mass(self) -> TruncatedNormal:
        from scipy.stats import norm

        a, b = (self.low - self.mean) / self.sigma, (self.high - self.mean) / self.sigma
        mass = norm.sf(a) - norm.sf(b) if a > 0 else norm.cdf(b) - norm.cdf(a)
        if not mass > 1e-12:
            raise ValueError(
                f"[low, high] = [{self.low:g}, {self.high:g}] lies {min(abs(a), abs(b)):.3g} sigma from the "
                f"mean {self.mean:g}: it holds no probability (< 1e-12), an impossible distribution"
            )
        return self

    def support(self) -> tuple[float, float]:
        return self.low, self.high

    def ppf(self, u: np.ndarray) -> np.ndarray:
        from scipy.stats import truncnorm

        a, b = (self.low - self.mean) / self.sigma, (self.high - self.mean) / self.sigma
        x = truncnorm.ppf(np.asarray(u, dtype=np.float64), a, b, loc=self.mean, scale=self.sigma)
        return np.clip(x, self.low, self.high)


def _values_check(values: tuple[float | bool, ...]) -> tuple[float | bool, ...]:
    kinds = {isinstance(v, bool) for v in values}
    if len(kinds) > 1:
        raise ValueError("must be all booleans or all numbers")
    return values


class Choice(_Distribution):
    """A random pick per run from ``values`` (numbers or booleans), with optional ``weights``."""

    type: Literal["choice"]
    values: tuple[float | bool, ...] = Field(min_length=1)
    weights: tuple[float, ...] | None = None

    @field_validator("values", mode="after")
    @classmethod
    def _kinds(cls, values: tuple[float | bool, ...]) -> tuple[float | bool, ...]:
        return _values_check(values)

    @field_validator("weights", mode="after")
    @classmethod
    def _check_weights(
        cls, weights: tuple[float, ...] | None, info: ValidationInfo
    ) -> tuple[float, ...] | None:
        if weights is None:
            return None
        values = info.data.get("values")
        if values is not None and len(weights) != len(values):
            raise ValueError(f"must have one weight per value ({len(values)}), got {len(weights)}")
        if any(w < 0 for w in weights) or not sum(weights) > 0:
            raise ValueError("must be >= 0 with a positive sum")
        return weights

    def support(self) -> tuple[float, float]:
        x = [float(v) for v in self.values]
        return min(x), max(x)

    def ppf(self, u: np.ndarray) -> np.ndarray:
        w = np.ones(len(self.values)) if self.weights is None else np.asarray(self.weights, dtype=np.float64)
        edges = np.cumsum(w) / np.sum(w)
        k = np.minimum(np.searchsorted(edges, np.asarray(u, dtype=np.float64), side="right"), len(w) - 1)
        return np.asarray([float(v) for v in self.values])[k]


class Levels(_Distribution):
    """Discrete levels of a full-factorial design (all ``levels`` dispersions together; not random)."""

    type: Literal["levels"]
    values: tuple[float | bool, ...] = Field(min_length=1)
    random: ClassVar[bool] = False

    @field_validator("values", mode="after")
    @classmethod
    def _unique(cls, values: tuple[float | bool, ...]) -> tuple[float | bool, ...]:
        _values_check(values)
        if len(set(values)) != len(values):
            raise ValueError("must not repeat a value")
        return values

    def support(self) -> tuple[float, float]:
        x = [float(v) for v in self.values]
        return min(x), max(x)


Dispersion = Annotated[Uniform | Normal | TruncatedNormal | Choice | Levels, Field(discriminator="type")]
"""One dispersion: a distribution over one scenario field (discriminated by ``type``)."""


# --- criteria and output ------------------------------------------------------------------------------------
class Bound(_Model):
    """Pass band of one metric: ``min <= x <= max`` and ``|x| <= abs_max`` (each optional, one required).

    A ``NaN`` metric (undefined, e.g. a settling time of a run that ends outside its band) fails unless
    ``nan_ok = true``.
    """

    min: float | None = None
    max: float | None = None
    abs_max: float | None = Field(None, ge=0.0)
    nan_ok: bool = False

    @model_validator(mode="after")
    def _some(self) -> Bound:
        if self.min is None and self.max is None and self.abs_max is None:
            raise ValueError("give at least one of min, max, abs_max")
        if self.min is not None and self.max is not None and not self.min <= self.max:
            raise ValueError(f"min = {self.min:g} must be <= max = {self.max:g}")
        return self

    def check(self, x: float) -> str:
        """``""`` when ``x`` passes, else the reason (``"> max 90"``, ``"is NaN"`` ...)."""
        if not math.isfinite(x):
            return "" if (self.nan_ok and math.isnan(x)) else ("is NaN" if math.isnan(x) else f"= {x:g}")
        if self.min is not None and x < self.min:
            return f"= {x:.6g} < min {self.min:g}"
        if self.max is not None and x > self.max:
            return f"= {x:.6g} > max {self.max:g}"
        if self.abs_max is not None and abs(x) > self.abs_max:
            return f"= {x:.6g}, |x| > abs_max {self.abs_max:g}"
        return ""

    def excess(self, x: float) -> float:
        """Signed normalised violation: > 0 outside the band (inf for NaN), <= 0 inside (the margin)."""
        if not math.isfinite(x):
            return -math.inf if (self.nan_ok and math.isnan(x)) else math.inf
        out = -math.inf
        if self.min is not None:
            out = max(out, (self.min - x) / max(abs(self.min), 1e-12))
        if self.max is not None:
            out = max(out, (x - self.max) / max(abs(self.max), 1e-12))
        if self.abs_max is not None:
            out = max(out, (abs(x) - self.abs_max) / max(self.abs_max, 1e-12))
        return out


class Criteria(_Model):
    """Pass/fail criteria of a campaign.

    Parameters
    ----------
    statuses : list of {"ok", "diverged", "envelope", "error"}, default ["ok"]
        Run statuses that may pass (a diverged run, or one that left the force envelope, fails by default).
    metrics : dict of str to Bound
        Per-metric pass bands; keys are :data:`ahv.sim.metrics.METRIC_UNITS` names.
    min_pass_rate : float, default 1
        The campaign passes when at least this fraction of its runs pass.
    """

    statuses: tuple[Literal["ok", "diverged", "envelope", "error"], ...] = Field(("ok",), min_length=1)
    metrics: dict[str, Bound] = Field(default_factory=dict)
    min_pass_rate: float = Field(1.0, ge=0.0, le=1.0)

    @field_validator("metrics", mode="after")
    @classmethod
    def _known(cls, metrics: dict[str, Bound]) -> dict[str, Bound]:
        from ahv.sim.metrics import METRIC_UNITS

        for name in metrics:
            if name not in METRIC_UNITS or name == "status":
                known = ", ".join(k for k in METRIC_UNITS if k != "status")
                raise ValueError(f"{name!r} is not a metric; expected one of {known}")
        return metrics

    def evaluate(self, status: str, metrics: dict[str, float]) -> tuple[bool, list[str]]:
        """Whether one run passes, and the reasons when it does not.

        Parameters
        ----------
        status : str
            The run's status.
        metrics : dict of str to float
            The run's metrics.

        Returns
        -------
        passed : bool
        reasons : list of str
            e.g. ``["status diverged", "V_settling_time_1ms_s is NaN"]``.
        """
        reasons = [] if status in self.statuses else [f"status {status}"]
        for name, bound in self.metrics.items():
            why = bound.check(float(metrics.get(name, math.nan)))
            if why:
                reasons.append(f"{name} {why}")
        return not reasons, reasons


class Output(_Model):
    """What a campaign saves.

    Parameters
    ----------
    channels : list of str
        Channels saved per run (default :data:`DEFAULT_CHANNELS`): any of :data:`ahv.sim.results.CHANNELS`
        and of the scenario's controller (checked by :meth:`Campaign.check`).
    save_rate_hz : float, optional
        Saved rate [Hz] of the trajectories; must divide the scenario's ``save_rate_hz`` (an integer
        decimation). Default: the scenario's rate decimated by the largest integer that keeps >= 10 Hz
        (10 Hz for the built-in scenarios' 100 Hz). Metrics are always computed on the full-rate record in
        the worker.
    trajectories : bool, default true
        Save the trajectories at all (false: metrics, status and dispersion values only).
    dtype : {"float64", "float32"}
        Storage type of the trajectories.
    compression : int, default 1
        gzip level (0: none) of the trajectories in the netCDF file.
    """

    channels: tuple[str, ...] = DEFAULT_CHANNELS
    save_rate_hz: float | None = Field(None, gt=0.0)
    trajectories: bool = True
    dtype: Literal["float64", "float32"] = "float64"
    compression: int = Field(1, ge=0, le=9)

    @field_validator("channels", mode="after")
    @classmethod
    def _known(cls, channels: tuple[str, ...]) -> tuple[str, ...]:
        if len(set(channels)) != len(channels):
            raise ValueError("must not repeat a channel")
        if not channels:
            raise ValueError("must name at least one channel (or set trajectories = false)")
        return channels


# --- campaign -----------------------------------------------------------------------------------------------
class Campaign(_Model):
    """A Monte Carlo robustness campaign (see the module docstring for the file format).

    Parameters
    ----------
    name : str
        Identifier (also the default output directory name).
    description : str
        Free text.
    scenario : str
        Base scenario: a built-in name (``ahv scenarios``) or a TOML path, relative to the campaign file.
    overrides : dict of str to value
        Fixed changes of the base scenario before dispersing, dotted path -> value (e.g.
        ``{"duration_s" = 10.0}``).
    runs : int, optional
        Number of runs, >= 1 (default: the number of ``levels`` combinations).
    seed : int, default 0
        Root seed: run ``i`` draws from ``numpy.random.SeedSequence(seed).spawn(runs)[i]``.
    sampling : {"random", "lhs"}
        Independent draws, or a Latin hypercube over the random dispersions.
    dispersion : list of Dispersion
        One entry per dispersed field (each field at most once).
    criteria : Criteria
        Pass/fail criteria.
    output : Output
        What to save.
    max_retries : int, default 2
        Re-runs of a run whose worker process died (bounded; then the run is recorded as ``error``).
    controller : dict, optional
        A ``[controller]`` table applied over the base scenario's controller before the overrides
        (:meth:`ahv.sim.scenario.Scenario.with_controller`; ``ahv campaign --controller``, and every trial
        of ``ahv tune``). Absent: the scenario's own controller.
    """

    name: str = Field(min_length=1)
    description: str = ""
    scenario: str = Field(min_length=1)
    overrides: dict[str, float | bool | str] = Field(default_factory=dict)
    runs: int | None = Field(None, ge=1)
    seed: int = Field(0, ge=0)
    sampling: Literal["random", "lhs"] = "random"
    dispersion: tuple[Dispersion, ...] = ()
    criteria: Criteria = Criteria()
    output: Output = Output()
    max_retries: int = Field(2, ge=0, le=20)
    controller: dict[str, Any] | None = None

    _base_dir: Path | None = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _check(self) -> Campaign:
        seen: dict[str, int] = {}
        for i, d in enumerate(self.dispersion):
            if d.param in seen:
                raise ValueError(
                    f"dispersion[{i}].param: {d.param} is already dispersed by dispersion[{seen[d.param]}]"
                )
            seen[d.param] = i
        if self.runs is None and not any(isinstance(d, Levels) for d in self.dispersion):
            raise ValueError("runs: required (no levels dispersions to enumerate); give runs >= 1")
        for path in self.overrides:
            try:
                parse_path(path)
            except ConfigError as exc:
                raise ValueError(f"overrides: {exc}") from None
        return self

    @property
    def n_levels(self) -> int:
        """Number of full-factorial combinations of the ``levels`` dispersions (1 when there are none)."""
        return math.prod(len(d.values) for d in self.dispersion if isinstance(d, Levels))

    @property
    def n_runs(self) -> int:
        """``runs``, or the number of ``levels`` combinations."""
        return self.runs if self.runs is not None else self.n_levels

    @property
    def base_dir(self) -> Path | None:
        """Directory that a relative ``scenario`` path is resolved against (the campaign file's)."""
        return self._base_dir

    def with_base_dir(self, base_dir: str | os.PathLike[str] | None) -> Campaign:
        """This campaign with relative scenario paths resolved against ``base_dir``."""
        out = self.model_copy()
        out._base_dir = Path(base_dir) if base_dir is not None else None
        return out

    def replace(self, **changes: Any) -> Campaign:
        """A re-validated copy with top-level fields replaced (e.g. ``runs``, ``seed``; ``None``: keep)."""
        data = self.model_dump(exclude_none=True) | {k: v for k, v in changes.items() if v is not None}
        return _validate(data, self.name).with_base_dir(self._base_dir)

    def base_scenario(self):
        """The base scenario with :attr:`overrides` applied (validated).

        Returns
        -------
        ahv.sim.scenario.Scenario

        Raises
        ------
        ConfigError
            The scenario cannot be loaded, or an override names no field or gives an invalid value.
        """
        from ahv.sim.scenario import Scenario, format_validation_error, load_scenario

        ref = self.scenario
        ref_arg: Any = ref
        if ref.endswith(".toml") or "/" in ref or os.sep in ref:
            ref_arg = Path(ref)
            if not ref_arg.is_absolute() and self._base_dir is not None:
                ref_arg = self._base_dir / ref_arg
        try:
            base = load_scenario(ref_arg)
        except ConfigError as exc:
            raise ConfigError(f"scenario: {exc}") from None
        if self.controller is not None:
            base = base.with_controller(self.controller, "controller")
        if not self.overrides:
            return base
        data = _mutable(base.model_dump())
        for path, value in self.overrides.items():
            try:
                field_info(base, path)
            except ConfigError as exc:
                raise ConfigError(f"overrides.{exc}") from None
            apply_path(data, path, value)
        try:
            return Scenario.model_validate(data)
        except ValidationError as exc:
            raise ConfigError(format_validation_error(exc, "overrides")) from None

    def check(self, base=None) -> None:
        """Check the campaign against its base scenario (see the module docstring).

        Raises
        ------
        ConfigError
            A dispersed path that names no number, a support outside the field's valid range, an output
            rate that does not divide the scenario's save rate.
        """
        base = base if base is not None else self.base_scenario()
        for i, d in enumerate(self.dispersion):
            where = f"dispersion[{i}] ({d.param})"
            try:
                value, annotation, (lo, lo_inc, hi, hi_inc) = field_info(base, d.param)
            except ConfigError as exc:
                raise ConfigError(f"dispersion[{i}].param: {exc}") from None
            is_bool = annotation is bool or isinstance(value, bool)
            discrete = isinstance(d, (Choice, Levels))
            if is_bool:
                if not discrete or not all(isinstance(v, bool) for v in d.values):
                    raise ConfigError(
                        f"{where}: a boolean field; use choice or levels with values true/false"
                    )
                continue
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise ConfigError(f"{where}: the field is a {type(value).__name__}, not a number")
            if discrete and any(isinstance(v, bool) for v in d.values):
                raise ConfigError(f"{where}: values must be numbers for a numeric field, got booleans")
            s_lo, s_hi = d.support()
            low_ok = s_lo > lo or (lo_inc and s_lo >= lo)
            high_ok = s_hi < hi or (hi_inc and s_hi <= hi)
            if not (low_ok and high_ok):
                valid = f"{'[' if lo_inc else '('}{lo:g}, {hi:g}{']' if hi_inc else ')'}"
                if isinstance(d, Normal):
                    raise ConfigError(
                        f"{where}: normal is unbounded but the field's valid range is {valid}; use "
                        "truncated_normal with low/high inside it"
                    )
                raise ConfigError(
                    f"{where}: {d.type} support [{s_lo:g}, {s_hi:g}] leaves the field's valid range {valid}"
                )
        if self.output.trajectories:
            self._check_channels(base)
            rate = self.output.save_rate_hz
            if rate is not None:
                ratio = base.save_rate_hz / rate
                if ratio < 1.0 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * ratio:
                    raise ConfigError(
                        f"output.save_rate_hz: {rate:g} Hz must divide the scenario's save_rate_hz = "
                        f"{base.save_rate_hz:g} Hz (an integer decimation)"
                    )

    def _check_channels(self, base) -> None:
        """Every output channel is one of every run's or of the base scenario's controller."""
        from ahv.sim.results import CHANNELS
        from ahv.sim.simulate import build_controller

        ctrl = build_controller(base)
        own = tuple(getattr(ctrl, "channels", ()) or ())
        valid = CHANNELS + own
        for name in self.output.channels:
            if name not in valid:
                raise ConfigError(
                    f"output.channels: {name!r} is not a channel of this campaign's runs (controller "
                    f"{base.controller.type!r}); expected some of {', '.join(valid)}"
                )

    def decimation(self, base) -> int:
        """Integer decimation of the scenario's saved samples for the output (>= 1)."""
        rate = self.output.save_rate_hz
        if rate is None:  # the largest integer decimation that keeps >= 10 Hz
            return max(1, math.floor(base.save_rate_hz / 10.0 + 1e-9))
        return max(1, round(base.save_rate_hz / rate))

    def to_toml(self) -> str:
        """The campaign as a TOML document that :func:`load_campaign` reads back to an equal campaign."""
        import tomli_w

        return tomli_w.dumps(self.model_dump(mode="json", exclude_none=True))


# --- loading ------------------------------------------------------------------------------------------------
def _validate(data: dict[str, Any], source: str) -> Campaign:
    try:
        return Campaign.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, f"campaign {source}", _TAGS)) from None


def _builtin_files() -> dict[str, Any]:
    return builtin_files(*_CAMPAIGN_DIR)


def list_campaigns() -> dict[str, str]:
    """Built-in campaigns and their descriptions (``name -> description``, sorted by name)."""
    return {name: load_campaign(name).description for name in sorted(_builtin_files())}


def campaign_from_toml(
    text: str, source: str = "<string>", base_dir: str | os.PathLike[str] | None = None
) -> Campaign:
    """Parse, validate and check a campaign TOML document (see :func:`load_campaign`)."""
    data = parse_toml(text, "campaign", source)
    campaign = _validate(data, source).with_base_dir(base_dir)
    return checked(campaign, "campaign", source)


def load_campaign(name_or_path: str | os.PathLike[str]) -> Campaign:
    """Load a built-in campaign by name, or a campaign TOML file by path, validated and checked.

    Parameters
    ----------
    name_or_path : str or path-like
        A built-in name (:func:`list_campaigns`) or the path of a ``.toml`` file. A file without a
        ``name`` key gets the file stem as its name; a relative ``scenario`` path is resolved against the
        file's directory.

    Returns
    -------
    Campaign

    Raises
    ------
    ConfigError
        Unknown built-in, unreadable file, invalid TOML, or a validation error; the one-line message
        names the file, the field path and the problem.
    """
    text, source, path = read_builtin_or_file("campaign", name_or_path, _builtin_files())
    if path is None:
        return campaign_from_toml(text, source)
    data = parse_toml(text, "campaign", path.name)
    data.setdefault("name", path.stem)
    campaign = _validate(data, path.name).with_base_dir(path.parent)
    return checked(campaign, "campaign", path.name)
