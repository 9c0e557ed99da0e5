"""Tuning specs: validated, frozen pydantic models of an ``ahv tune`` study read from TOML.

A spec names a base campaign (its scenario, fixed overrides, dispersions, sampling and pass criteria:
:mod:`ahv.campaign.config`), the controller to tune and its starting point (a ``[controller]`` table over
the base scenario's), the parameters (any numeric field of a built-in controller's configuration, with
bounds and a linear or log scale), one objective and any number of constraints on the campaign metrics
aggregated over the K runs of a trial, the optimiser and a hold-out set. Example (a shortened
``ptsmc-robust``)::

    name = "ptsmc-robust"
    campaign = "fig4-mc"        # a built-in campaign or a campaign TOML path (relative to this file)
    runs_per_trial = 16         # the same 16 dispersed runs for every trial (common random numbers)
    trials = 60
    batch = 4                   # trials asked, evaluated together and told in trial order

    [controller]                # the starting point, over the scenario's (type: the scenario's)
    type = "ptsmc"

    [[parameter]]
    path = "gains.velocity.k2"  # a field of the controller's configuration
    low = 1e-4
    high = 0.1
    scale = "log"

    [objective]
    metric = "V_settling_time_1ms_s"
    aggregate = "percentile"
    q = 95

    [[constraint]]
    metric = "status"           # the run's status: in `statuses` (default ["ok"])
    aggregate = "pass_rate"
    min_rate = 1.0

    [[constraint]]
    metric = "alpha_overshoot_deg"
    aggregate = "worst"
    max = 0.5

    [holdout]
    runs = 300
    seed = 7

Aggregations (:mod:`ahv.tune.objective` has the definitions and the choices): ``worst``, ``percentile``
(``q`` in [0, 100]), ``mean``, ``cvar`` (``alpha``: the mean of the worst fraction ``alpha`` of the runs) and
``pass_rate`` (the fraction of runs that meet a per-run band ``run = {max = ...}``, or, for the pseudo-metrics
``status`` and ``passed``, whose status is in ``statuses`` / that pass the base campaign's criteria).

:func:`load_spec` checks the spec against its base campaign and controller and turns every problem into a
one-line :class:`~ahv.errors.ConfigError` naming the field, e.g.::

    tune bad.toml: parameter[0].path: gains.velocity.kk: not a gain; expected one of k1, gamma1, ...
    tune bad.toml: parameter[1].high: must be > low = 0.5, got 0.1
    tune bad.toml: constraint[0]: aggregate 'cvar' cannot take 'final_V_error_m_s' ...

Examples
--------
>>> s = load_spec("ptsmc-robust")
>>> s.runs_per_trial, [p.path for p in s.parameter][:2]
(256, ['gains.velocity.k1', 'gains.velocity.k2'])
"""

from __future__ import annotations

import hashlib
import json
import os
import tomllib
from pathlib import Path
from typing import Any, Literal

from pydantic import (
    Field,
    PrivateAttr,
    TypeAdapter,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from ahv.campaign.config import Bound, Campaign, field_info, parse_path
from ahv.errors import ConfigError
from ahv.tomlfiles import (
    StrictModel,
    builtin_files,
    checked,
    format_validation_error,
    parse_toml,
    read_builtin_or_file,
)

__all__ = [
    "AGGREGATES",
    "CATEGORICAL",
    "SIGNED",
    "Constraint",
    "Holdout",
    "Objective",
    "Parameter",
    "TuneSpec",
    "list_specs",
    "load_spec",
    "resolve_parameter",
]

AGGREGATES = ("worst", "percentile", "mean", "cvar", "pass_rate")
"""How a requirement reduces its metric over the K runs of a trial (:mod:`ahv.tune.objective`)."""
CATEGORICAL = ("status", "passed")
"""Pseudo-metrics of a run that are a verdict, not a number: they take only ``pass_rate``. ``status``: the
run's status is in the requirement's ``statuses``; ``passed``: the run meets the base campaign's criteria."""
SIGNED = ("final_V_error_m_s", "final_alpha_error_deg")
"""Signed errors: neither end is "worse", so ``worst`` and ``cvar`` cannot take them (use ``pass_rate`` with
``run = {abs_max = ...}``, or ``mean`` / ``percentile``)."""

_TUNE_DIR = ("data", "tune")
_TAGS = ()
FORMAT_VERSION = 1
"""Version of the study's layout (journal, trial records); part of the fingerprint."""


class Parameter(StrictModel):
    """One tuned field of the controller's configuration.

    Parameters
    ----------
    path : str
        Dotted path into the ``[controller]`` table: a field (``omega_q_s``, ``V_error_m_s`` of the LQR,
        ``acceleration_margin_m_s2`` of ``ptsmc_plus``) or a gain ``gains.LOOP.NAME`` (loops ``alpha``,
        ``velocity``, ``pitch``; names of :data:`ahv.control.smc.GAIN_FIELDS`).
    low, high : float
        Bounds, ``low < high``, inside the field's valid range.
    scale : {"linear", "log"}
        How the optimiser samples: uniformly in the value, or in its logarithm (``low > 0``; choice for
        gains spanning decades, as the paper's 1e-4 .. 55 do).
    """

    path: str = Field(min_length=1)
    low: float
    high: float
    scale: Literal["linear", "log"] = "linear"

    @field_validator("path", mode="after")
    @classmethod
    def _syntax(cls, path: str) -> str:
        parse_path(path)
        return path

    @field_validator("high", mode="after")
    @classmethod
    def _ordered(cls, high: float, info: ValidationInfo) -> float:
        low = info.data.get("low")
        if low is not None and not high > low:
            raise ValueError(f"must be > low = {low:g}")
        return high

    @model_validator(mode="after")
    def _log(self) -> Parameter:
        if self.scale == "log" and not self.low > 0.0:
            raise ValueError(f"low: a log scale needs low > 0, got {self.low:g}")
        return self


class _Requirement(StrictModel):
    metric: str = Field(min_length=1)
    aggregate: Literal["worst", "percentile", "mean", "cvar", "pass_rate"]
    q: float | None = Field(None, ge=0.0, le=100.0, description="Percentile [%] of aggregate = percentile.")
    alpha: float | None = Field(None, gt=0.0, le=1.0, description="Tail fraction of aggregate = cvar.")
    run: Bound | None = None
    statuses: tuple[Literal["ok", "diverged", "envelope", "error"], ...] | None = Field(None, min_length=1)

    @field_validator("metric", mode="after")
    @classmethod
    def _known(cls, metric: str) -> str:
        from ahv.sim.metrics import RUN_METRICS as names

        if metric not in names and metric not in CATEGORICAL:
            raise ValueError(
                f"{metric!r} is not a metric; expected one of {', '.join((*CATEGORICAL, *names))}"
            )
        return metric

    @model_validator(mode="after")
    def _takes(self):
        a, m = self.aggregate, self.metric
        if m in CATEGORICAL and a != "pass_rate":
            raise ValueError(
                f"aggregate {a!r} cannot take {m!r} (a verdict per run, not a number): use pass_rate"
            )
        if m in SIGNED and a in ("worst", "cvar"):
            raise ValueError(
                f"aggregate {a!r} cannot take {m!r} (a signed error: neither end is worse); use pass_rate "
                "with "
                "run = {abs_max = ...}, mean or percentile"
            )
        if (a == "percentile") != (self.q is not None):
            raise ValueError("q: give q (in [0, 100]) with aggregate = percentile, and only then")
        if (a == "cvar") != (self.alpha is not None):
            raise ValueError("alpha: give alpha (in (0, 1]) with aggregate = cvar, and only then")
        needs_run = a == "pass_rate" and m not in CATEGORICAL
        if needs_run != (self.run is not None):
            raise ValueError(
                f"run: a per-run band run = {{max = ...}} is needed by pass_rate on {m!r}, and only then"
                if needs_run
                else f"run: only pass_rate on a numeric metric takes a per-run band (not {a} of {m!r})"
            )
        if self.statuses is not None and m != "status":
            raise ValueError("statuses: only metric = 'status' takes statuses")
        return self

    @property
    def allowed_statuses(self) -> tuple[str, ...]:
        """The statuses that pass ``metric = "status"`` (``statuses``, default ``("ok",)``)."""
        return self.statuses or ("ok",)

    def label(self) -> str:
        """Short text, e.g. ``"p95 V_settling_time_1ms_s"``, ``"pass rate of status in (ok)"``."""
        a, m = self.aggregate, self.metric
        if a == "percentile":
            return f"p{self.q:g} {m}"
        if a == "cvar":
            return f"CVaR{self.alpha:g} {m}"
        if a == "pass_rate":
            if m == "status":
                return f"pass rate of status in ({', '.join(self.allowed_statuses)})"
            if m == "passed":
                return "pass rate of the campaign criteria"
            band = ", ".join(f"{k} {v:g}" for k, v in self.run.model_dump(exclude_defaults=True).items())
            return f"pass rate of {m} ({band})"
        return f"{a} {m}"


class Objective(_Requirement):
    """The objective: ``aggregate`` of ``metric`` over the K runs, minimised (``pass_rate``: maximised).

    Choice: every metric of :func:`ahv.sim.metrics.compute_metrics` is a cost (settling times, overshoots,
    errors, effort), so an objective is minimised, except a pass rate, which is maximised; there is no
    ``direction`` to get wrong.
    """

    @property
    def maximize(self) -> bool:
        """Whether the objective is maximised (a pass rate)."""
        return self.aggregate == "pass_rate"


class Constraint(_Requirement):
    """A constraint: ``aggregate`` of ``metric`` over the K runs ``<= max`` or ``>= min``; for ``pass_rate``,
    the rate ``>= min_rate``."""

    max: float | None = None
    min: float | None = None
    min_rate: float | None = Field(None, ge=0.0, le=1.0)

    @model_validator(mode="after")
    def _bound(self) -> Constraint:
        if self.aggregate == "pass_rate":
            if self.min_rate is None or self.max is not None or self.min is not None:
                raise ValueError(
                    "min_rate: a pass_rate constraint takes min_rate (in [0, 1]) and no min / max"
                )
        elif self.min_rate is not None or (self.max is None) == (self.min is None):
            raise ValueError(f"max / min: a {self.aggregate} constraint takes exactly one of max, min")
        return self

    def label(self) -> str:
        text = super().label()
        if self.aggregate == "pass_rate":
            return f"{text} >= {self.min_rate:g}"
        return f"{text} <= {self.max:g}" if self.max is not None else f"{text} >= {self.min:g}"


class Holdout(StrictModel):
    """The hold-out set: ``runs`` dispersed runs from ``seed`` on which the best trial and the starting point
    are re-evaluated at the end (0 runs: none)."""

    runs: int = Field(200, ge=0)
    seed: int = Field(1, ge=0)


class TuneSpec(StrictModel):
    """A tuning study (see the module docstring for the file format).

    Parameters
    ----------
    name : str
        Identifier (the study's name, and the default output directory).
    description : str
        Free text.
    campaign : str
        Base campaign: a built-in name (``ahv campaign --list``) or a TOML path, relative to the spec file.
    overrides : dict of str to value
        Fixed changes of the base scenario, merged over the campaign's (e.g. ``{duration_s = 20.0}``).
    controller : dict
        A ``[controller]`` table over the base scenario's: the starting point (and the type) of the tuning.
    parameter : list of Parameter
        The tuned fields (each at most once).
    objective : Objective
    constraint : list of Constraint
    runs_per_trial : int, default 16
        K: the dispersed runs of every trial, runs ``0 .. K-1`` of the campaign with ``seed``.
    seed : int, optional
        Seed of the K runs (default: the campaign's) and of the sampler.
    trials : int, default 50
        Trials of the study (the enqueued starting point included).
    batch : int, default 4
        Trials asked at once, evaluated together over the executor and told in trial order.
    sampler : {"tpe", "cmaes"}
        optuna's TPE (default, with constraints) or CMA-ES (infeasible trials penalised:
        :mod:`ahv.tune.objective`).
    startup_trials : int, default 10
        TPE's random start-up trials.
    enqueue_start : bool, default true
        Evaluate the starting point as trial 0 (its values must lie inside the bounds).
    holdout : Holdout
    """

    name: str = Field(min_length=1)
    description: str = ""
    campaign: str = Field(min_length=1)
    overrides: dict[str, float | bool | str] = Field(default_factory=dict)
    controller: dict[str, Any] = Field(default_factory=dict)
    parameter: tuple[Parameter, ...] = Field(min_length=1)
    objective: Objective
    constraint: tuple[Constraint, ...] = ()
    runs_per_trial: int = Field(16, ge=1)
    seed: int | None = Field(None, ge=0)
    trials: int = Field(50, ge=1)
    batch: int = Field(4, ge=1)
    sampler: Literal["tpe", "cmaes"] = "tpe"
    startup_trials: int = Field(10, ge=0)
    enqueue_start: bool = True
    holdout: Holdout = Holdout()

    _base_dir: Path | None = PrivateAttr(default=None)

    @model_validator(mode="after")
    def _unique(self) -> TuneSpec:
        seen: dict[str, int] = {}
        for i, p in enumerate(self.parameter):
            if p.path in seen:
                raise ValueError(
                    f"parameter[{i}].path: {p.path} is already tuned by parameter[{seen[p.path]}]"
                )
            seen[p.path] = i
        return self

    def with_base_dir(self, base_dir: str | os.PathLike[str] | None) -> TuneSpec:
        """This spec with a relative ``campaign`` path resolved against ``base_dir``."""
        out = self.model_copy()
        out._base_dir = Path(base_dir) if base_dir is not None else None
        return out

    def replace(self, **changes: Any) -> TuneSpec:
        """A re-validated and re-checked copy with top-level fields replaced (``None``: keep)."""
        data = self.model_dump(exclude_none=True) | {k: v for k, v in changes.items() if v is not None}
        out = _validate(data, self.name).with_base_dir(self._base_dir)
        out.check()
        return out

    def base_campaign(self) -> Campaign:
        """The base campaign with this spec's overrides and starting controller (validated and checked)."""
        from ahv.campaign.config import load_campaign

        ref: Any = self.campaign
        if ref.endswith(".toml") or "/" in ref or os.sep in ref:
            ref = Path(ref)
            if not ref.is_absolute() and self._base_dir is not None:
                ref = self._base_dir / ref
        try:
            camp = load_campaign(ref)
            changes: dict[str, Any] = {}
            if self.overrides:
                changes["overrides"] = dict(camp.overrides) | dict(self.overrides)
            if self.controller:
                from ahv.sim.scenario import merge_controller

                changes["controller"] = (
                    merge_controller(camp.controller, self.controller)
                    if camp.controller
                    else dict(self.controller)
                )
            if changes:
                camp = camp.replace(**changes)
                camp.check()
        except ConfigError as exc:
            raise ConfigError(f"campaign: {exc}") from None
        return camp

    @property
    def effective_seed(self) -> int:
        """``seed``, or the base campaign's."""
        return self.seed if self.seed is not None else self.base_campaign().seed

    def check(self, campaign: Campaign | None = None) -> None:
        """Check the spec against its base campaign and controller (see the module docstring).

        Raises
        ------
        ConfigError
            A controller that cannot be tuned, a parameter that names no numeric field or leaves its valid
            range, a starting value outside the bounds (``enqueue_start``), a hold-out seed equal to the
            training seed.
        """
        campaign = campaign or self.base_campaign()
        base = campaign.base_scenario()
        ctrl = base.controller
        if ctrl.type == "python":
            raise ConfigError(
                "controller.type: a python controller cannot be tuned (its parameters have no schema); "
                "tune a "
                "built-in one (ptsmc, ptsmc_plus, lqr)"
            )
        for i, p in enumerate(self.parameter):
            try:
                value, (lo, lo_inc, hi, hi_inc) = resolve_parameter(ctrl, p.path)
            except ConfigError as exc:
                raise ConfigError(f"parameter[{i}].path: {exc}") from None
            low_ok = p.low > lo or (lo_inc and p.low >= lo)
            high_ok = p.high < hi or (hi_inc and p.high <= hi)
            if not (low_ok and high_ok):
                valid = f"{'[' if lo_inc else '('}{lo:g}, {hi:g}{']' if hi_inc else ')'}"
                raise ConfigError(
                    f"parameter[{i}] ({p.path}): bounds [{p.low:g}, {p.high:g}] leave the field's valid "
                    f"range {valid}"
                )
            if self.enqueue_start and not p.low <= value <= p.high:
                raise ConfigError(
                    f"parameter[{i}] ({p.path}): the starting value {value:g} lies outside [{p.low:g}, "
                    f"{p.high:g}]; widen the bounds or set enqueue_start = false"
                )
        seed = self.seed if self.seed is not None else campaign.seed
        if self.holdout.runs and self.holdout.seed == seed and campaign.sampling == "random":
            raise ConfigError(
                f"holdout.seed: must differ from the training seed {seed} (run i of a seed is the same run "
                "whatever the number of runs, so the hold-out would contain the training runs)"
            )

    def identity(self) -> str:
        """Fingerprint of what fixes the study's trials (everything but ``trials``, ``description`` and the
        hold-out, which may change on ``--resume``)."""
        campaign = self.base_campaign()
        dump = self.model_dump(mode="json", exclude={"trials", "description", "holdout"})
        ident = {
            "format": FORMAT_VERSION,
            "spec": dump | {"seed": self.effective_seed},
            "base_scenario": campaign.base_scenario().to_dict(),
            "campaign": campaign.model_dump(mode="json"),
        }
        return hashlib.sha256(json.dumps(ident, sort_keys=True).encode()).hexdigest()

    def to_toml(self) -> str:
        """The spec as a TOML document that :func:`load_spec` reads back to an equal spec."""
        import tomli_w

        return tomli_w.dumps(self.model_dump(mode="json", exclude_none=True))


# --- the controller's fields --------------------------------------------------------------------------------
def resolve_parameter(config: Any, path: str) -> tuple[float, tuple[float, bool, float, bool]]:
    """The current value and the valid range of a numeric field of a controller configuration.

    Parameters
    ----------
    config : pydantic.BaseModel
        A built-in controller's configuration (:mod:`ahv.control.registry`).
    path : str
        ``gains.LOOP.NAME`` (the paper's gains, Tables 3-4 with the overrides: their ranges are
        :data:`ahv.control.smc.GAIN_RANGES`) or a field path (its ``ge/gt/le/lt`` constraints).

    Returns
    -------
    value : float
    bounds : tuple
        ``(lower, lower_inclusive, upper, upper_inclusive)``.

    Raises
    ------
    ConfigError
        The path names no numeric field.

    Examples
    --------
    >>> from ahv.control.ptsmc import PTSMCConfig
    >>> resolve_parameter(PTSMCConfig(), "gains.alpha.mu")
    (55.0, (0.0, True, inf, False))
    >>> resolve_parameter(PTSMCConfig(), "omega_q_s")
    (0.05, (0.0, False, inf, True))
    """
    keys = parse_path(path)
    if keys[0] == "gains" and hasattr(config, "resolved_gains"):
        from ahv.control.ptsmc import LOOPS
        from ahv.control.smc import GAIN_FIELDS, GAIN_RANGES

        if len(keys) != 3 or keys[1] not in LOOPS:
            raise ConfigError(f"{path}: a gain is gains.LOOP.NAME with LOOP one of {', '.join(LOOPS)}")
        if keys[2] not in GAIN_FIELDS:
            raise ConfigError(f"{path}: not a gain; expected one of {', '.join(GAIN_FIELDS)}")
        lo, lo_inc, hi, hi_inc, _ = GAIN_RANGES[keys[2]]
        return float(getattr(config.resolved_gains()[keys[1]], keys[2])), (lo, lo_inc, hi, hi_inc)
    value, annotation, bounds = field_info(config, path, "controller")
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(f"{path}: the field is a {type(value).__name__}, not a number")
    return float(value), bounds


def trial_table(start: dict[str, Any], values: dict[str, float]) -> dict[str, Any]:
    """The complete ``[controller]`` table of a trial: ``start`` (a config's dump) with ``values`` set.

    Raises
    ------
    ConfigError
        The values make an invalid controller (e.g. a ``ptsmc_plus`` alpha_min above its alpha_max).
    """
    import copy

    from ahv.campaign.config import apply_path
    from ahv.control.registry import ControllerSpec

    data = copy.deepcopy(start)
    for path, value in values.items():
        keys = parse_path(path)
        if keys[0] == "gains" and "gains" in data:
            data["gains"].setdefault(keys[1], {})[keys[2]] = float(value)
        else:
            apply_path(data, path, float(value))
    try:
        config = TypeAdapter(ControllerSpec).validate_python(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, "controller")) from None
    return complete_table(config)


def complete_table(config: Any) -> dict[str, Any]:
    """A controller configuration as a complete ``[controller]`` table: every field, and for the paper's
    loops every gain of every loop (Tables 3-4 with the overrides), so that the table means the same
    whatever the defaults of a later version."""
    import dataclasses

    table = config.model_dump(mode="json")
    if hasattr(config, "resolved_gains"):
        table["gains"] = {loop: dataclasses.asdict(g) for loop, g in config.resolved_gains().items()}
    return table


# --- loading ------------------------------------------------------------------------------------------------
def _validate(data: dict[str, Any], source: str) -> TuneSpec:
    try:
        return TuneSpec.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, f"tune {source}", _TAGS)) from None


def _builtin_files() -> dict[str, Any]:
    return builtin_files(*_TUNE_DIR)


def list_specs() -> dict[str, str]:
    """Built-in tuning specs and their descriptions (``name -> description``)."""
    out = {}
    for name, path in sorted(_builtin_files().items()):
        out[name] = str(tomllib.loads(path.read_text(encoding="utf-8")).get("description", ""))
    return out


def load_spec(name_or_path: str | os.PathLike[str]) -> TuneSpec:
    """Load a built-in tuning spec by name, or a spec TOML file by path, validated and checked.

    Parameters
    ----------
    name_or_path : str or path-like
        A built-in name (:func:`list_specs`) or a ``.toml`` path. A file without ``name`` gets its stem; a
        relative ``campaign`` path is resolved against the file's directory.

    Returns
    -------
    TuneSpec

    Raises
    ------
    ConfigError
        Unknown name, unreadable file, invalid TOML or a validation error: one line naming the file, the
        field and the problem.
    """
    text, source, path = read_builtin_or_file("tune spec", name_or_path, _builtin_files())
    data = parse_toml(text, "tune", source)
    if path is not None:
        data.setdefault("name", path.stem)
    spec = _validate(data, source).with_base_dir(path.parent if path is not None else None)
    return checked(spec, "tune", source)


def spec_from_toml(
    text: str, source: str = "<string>", base_dir: str | os.PathLike[str] | None = None
) -> TuneSpec:
    """Parse, validate and check a tuning spec TOML document (see :func:`load_spec`)."""
    data = parse_toml(text, "tune", source)
    spec = _validate(data, source).with_base_dir(base_dir)
    return checked(spec, "tune", source)
