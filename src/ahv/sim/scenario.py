"""Closed-loop simulation scenarios: validated, frozen pydantic models read from TOML files.

A scenario fixes everything one closed-loop run needs: the trim flight condition, the plant variant
(rigid | weak | strong), the force source, the velocity and angle-of-attack command profiles (offsets from the
trim value), controller options and gain overrides, the force perturbations of paper Eq. (59), the
disturbances of paper Eq. (57)-(58), and the integration settings.

Field names carry their unit (``duration_s``, ``delta_deg``); every model rejects unknown keys
(``extra="forbid"``), non-finite numbers and values outside their valid range, and is immutable
(``frozen=True``). :func:`load_scenario` turns a pydantic ``ValidationError`` into a one-line
:class:`~ahv.errors.ConfigError` naming the field path, e.g.::

    scenario bad.toml: duration_s: Input should be greater than 0
    scenario bad.toml: controller.gains.alpha.gamma2 = 1.2 is outside (0, 1) (paper Eq. (7))

Built-in scenarios (``src/ahv/data/scenarios/*.toml``, listed by :func:`list_scenarios`):

``fig3``
    Paper Fig. 3: nominal SCFDM from the Mach 8 / 26 km trim, steps dV = +50 m/s and dalpha = +1 deg at
    t = 0, 100 s, no perturbation, no disturbance.
``fig4``
    Paper Fig. 4: ``fig3`` plus the disturbances of Eq. (57)-(58) and the +-20 % perturbations of Eq. (59)
    with the upper sign on all three (thrust, drag, moment x 1.2; the paper does not state its signs, and in
    this model the adverse corner T x 0.8, D x 1.2 cannot settle the +50 m/s step within 100 s).
``fig2a`` / ``fig2b`` / ``fig2c``
    Paper Fig. 2: the ``fig3`` commands with the parameter-adaptive alpha law (a) and the
    uncertainty-estimation alpha law with a large (b, lambda = 5) and a small (c, lambda = 0.05) learning
    gain. The paper gives no lambda values; these show the behaviours it describes (overshoot; slow tail).
``fig3-plus`` / ``fig4-plus`` / ``climb-accelerate``
    Beyond the paper, flown by ``ptsmc_plus`` (:mod:`ahv.control.ptsmc_plus`) with the altitude held:
    fig3's and fig4's dV = +50 m/s (fig4-plus 150 s), and dV = +100 m/s with dh = +500 m from the
    M 8 / 26 km trim (150 s).

Examples
--------
>>> s = load_scenario("fig3")
>>> s.flight.mach, s.flight.altitude_m, s.model
(8.0, 26000.0, 'strong')
>>> float(s.commands.velocity_offset_m_s(10.0)), round(float(s.commands.alpha_offset_rad(10.0)), 6)
(50.0, 0.017453)
>>> s.save_every_steps, s.n_steps
(10, 100000)
"""

from __future__ import annotations

import math
import os
import tomllib
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    BaseModel,
    ConfigDict,
    Field,
    ValidationError,
    ValidationInfo,
    field_validator,
    model_validator,
)

from ahv.control.ptsmc import LOOPS, PTSMCConfig
from ahv.control.registry import CONTROLLER_TYPES, ControllerSpec
from ahv.control.smc import GAIN_FIELDS, GAIN_RANGES
from ahv.dynamics import PlantFactors
from ahv.dynamics.actuators import ActuatorParams
from ahv.errors import ConfigError
from ahv.sim.commands import evaluate, profile_rows
from ahv.tomlfiles import builtin_files, parse_toml, read_builtin_or_file
from ahv.tomlfiles import format_validation_error as _format_validation_error
from ahv.units import DEG

__all__ = [
    "LOOPS",
    "GAIN_NAMES",
    "GAIN_RANGES",
    "AlphaRamp",
    "AlphaStep",
    "AltitudeRamp",
    "AltitudeStep",
    "CONTROLLER_TYPES",
    "Commands",
    "ControllerSpec",
    "Disturbance",
    "Flight",
    "Perturbation",
    "Scenario",
    "VelocityRamp",
    "VelocityStep",
    "format_validation_error",
    "list_controllers",
    "list_scenarios",
    "load_controller",
    "load_scenario",
    "merge_controller",
]

GAIN_NAMES = GAIN_FIELDS
"""Gain keys of one loop, as in :data:`ahv.control.GAIN_FIELDS`."""
"""gain -> (lower, lower inclusive, upper, upper inclusive, paper equation): the ranges the theory requires
(the same as :class:`ahv.control.SlidingGains`)."""

_SCENARIO_DIR = ("data", "scenarios")
_CONTROLLER_DIR = ("data", "controllers")


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


# --- flight condition ---------------------------------------------------------------------------------------
class Flight(_Model):
    """Trim flight condition the run starts from (steady level flight, paper Table 1).

    Parameters
    ----------
    mach : float, default 8
        Flight Mach number, > 1.
    altitude_m : float, default 26000
        Geometric altitude [m], in (0, 86000] (the US-1976 atmosphere's range).
    """

    mach: float = Field(8.0, gt=1.0, description="Trim Mach number [-].")
    altitude_m: float = Field(26000.0, gt=0.0, le=86000.0, description="Trim geometric altitude [m].")


# --- command profiles ---------------------------------------------------------------------------------------
class _Step(_Model):
    """A step at ``time_s`` [s] (applied for ``t >= time_s``) of its subclass's delta."""

    type: Literal["step"]
    time_s: float = Field(0.0, ge=0.0)


class _Ramp(_Model):
    """A ramp of its subclass's delta, linear from ``start_s`` to ``end_s`` [s], held after."""

    type: Literal["ramp"]
    start_s: float = Field(ge=0.0)
    end_s: float

    @field_validator("end_s", mode="after")
    @classmethod
    def _end_after_start(cls, end_s: float, info: ValidationInfo) -> float:
        start_s = info.data.get("start_s")
        if start_s is not None and not end_s > start_s:
            raise ValueError(f"must be > start_s = {start_s:g}")
        return end_s


class VelocityStep(_Step):
    """A velocity step of ``delta_m_s`` [m/s] at ``time_s`` [s] (applied for ``t >= time_s``)."""

    delta_m_s: float


class VelocityRamp(_Ramp):
    """A velocity ramp by ``delta_m_s`` [m/s], linear from ``start_s`` to ``end_s`` [s], held after."""

    delta_m_s: float


class AlphaStep(_Step):
    """An angle-of-attack step of ``delta_deg`` [deg] at ``time_s`` [s] (applied for ``t >= time_s``)."""

    delta_deg: float


class AlphaRamp(_Ramp):
    """An angle-of-attack ramp by ``delta_deg`` [deg], linear from ``start_s`` to ``end_s`` [s], then held."""

    delta_deg: float


class AltitudeStep(_Step):
    """An altitude-command step of ``delta_m`` [m] at ``time_s`` [s] (applied for ``t >= time_s``)."""

    delta_m: float


class AltitudeRamp(_Ramp):
    """An altitude-command ramp by ``delta_m`` [m], linear from ``start_s`` to ``end_s`` [s], held after."""

    delta_m: float


VelocitySegment = Annotated[VelocityStep | VelocityRamp, Field(discriminator="type")]
AlphaSegment = Annotated[AlphaStep | AlphaRamp, Field(discriminator="type")]
AltitudeSegment = Annotated[AltitudeStep | AltitudeRamp, Field(discriminator="type")]
_DELTA = {"velocity": ("delta_m_s", 1.0), "alpha": ("delta_deg", DEG), "altitude": ("delta_m", 1.0)}
"""Each channel's delta field and its factor to SI (m/s, rad, m)."""


class Commands(_Model):
    """Velocity, angle-of-attack and altitude command profiles, as offsets from the trim value.

    Each channel's command is ``trim value + sum of its segments``; a step applies for ``t >= time_s``, a
    ramp rises linearly from ``start_s`` to ``end_s`` and holds its ``delta`` after. Segments may overlap
    (they add), which makes sequences of steps and ramps. :meth:`profile` encodes them for the kernels
    (:mod:`ahv.sim.commands`, the one encoding).

    Parameters
    ----------
    velocity : list of VelocityStep | VelocityRamp
        Velocity segments; each carries ``delta_m_s`` [m/s].
    alpha : list of AlphaStep | AlphaRamp
        Angle-of-attack segments; each carries ``delta_deg`` [deg].
    altitude : list of AltitudeStep | AltitudeRamp
        Altitude segments; each carries ``delta_m`` [m]. None: ``h_cmd`` holds the trim altitude. The paper's
        controller ignores ``h_cmd`` (it commands V and alpha); a controller with an altitude loop tracks it.
    prefilter_time_constant_s : float, default 0
        Time constant [s] of a first-order command prefilter the kernel applies to every channel
        (0: unshaped commands, as in the paper, which states no shaping).
    """

    velocity: tuple[VelocitySegment, ...] = ()
    alpha: tuple[AlphaSegment, ...] = ()
    altitude: tuple[AltitudeSegment, ...] = ()
    prefilter_time_constant_s: float = Field(0.0, ge=0.0)

    def profile(self, channel: Literal["velocity", "alpha", "altitude"]) -> np.ndarray:
        """One channel's segments as rows ``(kind, t0, t1, delta)`` for :func:`ahv.sim.commands.command_at`.

        Parameters
        ----------
        channel : {"velocity", "alpha", "altitude"}
            Which command.

        Returns
        -------
        ndarray, shape (n, 4)
            Rows ``(kind, t0, t1, delta)``, ``delta`` in SI (m/s, rad, m); a step has ``t0 == t1``.
        """
        if channel not in _DELTA:
            raise ConfigError(f"channel={channel!r} must be 'velocity', 'alpha' or 'altitude'")
        key, scale = _DELTA[channel]
        return profile_rows(getattr(self, channel), key, scale)

    def velocity_offset_m_s(self, t: Any) -> np.ndarray:
        """Velocity command offset from trim [m/s] at time(s) ``t`` [s] (before any prefilter)."""
        return evaluate(self.profile("velocity"), t)

    def alpha_offset_rad(self, t: Any) -> np.ndarray:
        """Angle-of-attack command offset from trim [rad] at time(s) ``t`` [s] (before any prefilter)."""
        return evaluate(self.profile("alpha"), t)

    def altitude_offset_m(self, t: Any) -> np.ndarray:
        """Altitude command offset from trim [m] at time(s) ``t`` [s] (before any prefilter)."""
        return evaluate(self.profile("altitude"), t)


# --- perturbation and disturbance ---------------------------------------------------------------------------
class Perturbation(_Model):
    """Scale factors on the nominal thrust, drag and pitching moment (paper Eq. (59)), each in [0.5, 1.5]."""

    thrust: float = Field(1.0, ge=0.5, le=1.5, description="T = thrust * T_nominal [-].")
    drag: float = Field(1.0, ge=0.5, le=1.5, description="D = drag * D_nominal [-].")
    moment: float = Field(1.0, ge=0.5, le=1.5, description="M_y = moment * M_y,nominal [-].")

    @property
    def active(self) -> bool:
        """True when any factor differs from 1."""
        return (self.thrust, self.drag, self.moment) != (1.0, 1.0, 1.0)


class Disturbance(_Model):
    """Additive disturbances on alpha-dot and q-dot (paper Eq. (57)-(58)).

    ``Delta alpha' = alpha_amplitude_deg_s sin(alpha_omega_rad_s t + alpha_phase_rad)`` [deg/s] and
    ``Delta q' = q_amplitude_deg_s2 sin(q_omega_rad_s t + q_phase_rad)`` [deg/s^2]; the paper's values are
    the defaults (0.02 deg/s at 0.029 pi rad/s, 1 deg/s^2 at 0.0286 pi rad/s, zero phase).
    """

    enabled: bool = False
    alpha_amplitude_deg_s: float = 0.02
    alpha_omega_rad_s: float = 0.029 * math.pi
    alpha_phase_rad: float = 0.0
    q_amplitude_deg_s2: float = 1.0
    q_omega_rad_s: float = 0.0286 * math.pi
    q_phase_rad: float = 0.0

    @property
    def alpha_amplitude_rad_s(self) -> float:
        """Amplitude of the alpha-dot disturbance [rad/s] (0 when disabled)."""
        return self.alpha_amplitude_deg_s * DEG if self.enabled else 0.0

    @property
    def q_amplitude_rad_s2(self) -> float:
        """Amplitude of the q-dot disturbance [rad/s^2] (0 when disabled)."""
        return self.q_amplitude_deg_s2 * DEG if self.enabled else 0.0


class Plant(_Model):
    """Off-nominal plant parameters (Monte Carlo dispersions); the controller keeps the nominal design model.

    ``density_factor`` scales the free-stream density at fixed temperature and Mach number: every pressure
    and mass flow of the inviscid force model scales with it, so it multiplies all six force outputs.
    """

    mass_factor: float = Field(1.0, ge=0.5, le=1.5, description="m = mass_factor * m_nominal [-].")
    inertia_factor: float = Field(1.0, ge=0.5, le=1.5, description="I_y = inertia_factor * I_y [-].")
    density_factor: float = Field(1.0, ge=0.5, le=1.5, description="rho = density_factor * rho_US76 [-].")

    @property
    def active(self) -> bool:
        """True when any factor differs from 1."""
        return (self.mass_factor, self.inertia_factor, self.density_factor) != (1.0, 1.0, 1.0)

    def factors(self) -> PlantFactors:
        """These factors for :class:`ahv.dynamics.DynamicModel`."""
        return PlantFactors(self.mass_factor, self.inertia_factor, self.density_factor)


class Actuators(_Model):
    """The throttle's upper limit and the elevator's position limits in the loop
    (:class:`ahv.dynamics.actuators.ActuatorParams`; the other actuator values are paper Table 5's).

    With ``phi_choke_limit`` (default) the throttle's position limit is ``min(0.55, (1 - phi_choke_margin)
    Phi_choke(state))``, the combustor's thermal-choking limit at the current flight state from the plant's
    force source: a controller that asks for more Phi than the engine can burn saturates the throttle.
    ``false`` keeps the constant 0.55; a state past choking then ends the run (status ``envelope``).

    ``delta_e_min_deg`` / ``delta_e_max_deg`` narrow the elevator's position limits inside Table 5's +-30 deg
    (the force table's elevator range): the plant's trim, the actuator and the controllers that use the
    limits (the LQR's anti-windup and command clip) all take them.
    """

    phi_choke_limit: bool = True
    phi_choke_margin: float = Field(
        0.02, ge=0.0, lt=0.5, description="Fraction of Phi_choke kept free below the choking limit [-]."
    )
    delta_e_min_deg: float = Field(-30.0, ge=-30.0, le=30.0, description="Elevator lower limit [deg].")
    delta_e_max_deg: float = Field(30.0, ge=-30.0, le=30.0, description="Elevator upper limit [deg].")

    @field_validator("delta_e_max_deg", mode="after")
    @classmethod
    def _max_above_min(cls, value: float, info: ValidationInfo) -> float:
        low = info.data.get("delta_e_min_deg")
        if low is not None and not value > low:
            raise ValueError(f"must be > delta_e_min_deg = {low:g}")
        return value

    def params(self) -> ActuatorParams:
        """Paper Table 5's actuators with this throttle limit and these elevator limits."""
        return ActuatorParams(
            delta_e_min=self.delta_e_min_deg * DEG,
            delta_e_max=self.delta_e_max_deg * DEG,
            phi_choke_limit=self.phi_choke_limit,
            phi_choke_margin=self.phi_choke_margin,
        )


class InitialOffset(_Model):
    """Offsets added to the trimmed initial state (Monte Carlo dispersions)."""

    V_m_s: float = Field(0.0, ge=-200.0, le=200.0)
    alpha_deg: float = Field(0.0, ge=-3.0, le=3.0)
    q_deg_s: float = Field(0.0, ge=-10.0, le=10.0)
    h_m: float = Field(0.0, ge=-2000.0, le=2000.0)


# --- scenario -----------------------------------------------------------------------------------------------
class Scenario(_Model):
    """One closed-loop run: flight condition, plant, commands, controller, uncertainties, integration.

    Parameters
    ----------
    name : str
        Short identifier; also the stem of saved result files.
    description : str
        Free text.
    flight : Flight
        Trim condition the run starts from.
    model : {"rigid", "weak", "strong"}
        Plant: rigid (paper Eq. (33)), weakly coupled (WCFDM, Eq. (1)) or strongly coupled (SCFDM,
        Eq. (2)-(4)).
    force_source : {"direct", "table"}
        First-principles forces at every evaluation, or the 7-D force table.
    duration_s : float
        Simulated time [s], > 0.
    dt_s : float
        Fixed RK4 step [s], in (0, 0.01].
    save_rate_hz : float
        Saved-sample rate [Hz]; ``1 / (dt_s * save_rate_hz)`` must be an integer (the decimation).
    controller : PTSMCConfig | PTSMCPlusConfig | LQRConfig | PythonControllerConfig
        The ``[controller]`` table; its ``type`` selects the controller: ``"ptsmc"`` (the paper's, the
        default, :class:`ahv.control.ptsmc.PTSMCConfig`), ``"lqr"`` (the baseline,
        :class:`ahv.control.lqr.LQRConfig`), ``"ptsmc_plus"`` (the paper's loops with a saturation-aware
        velocity reference and an altitude hold, beyond the paper,
        :class:`ahv.control.ptsmc_plus.PTSMCPlusConfig`) or ``"python"`` (a user's class,
        :class:`ahv.control.user.PythonControllerConfig`).
    commands, perturbation, disturbance, plant, initial_offset, actuators
        See :class:`Commands`, :class:`Perturbation`, :class:`Disturbance`, :class:`Plant`,
        :class:`InitialOffset`, :class:`Actuators` (the throttle's thermal-choking limit).
    calibration : str, optional
        Calibration of the plant (and of the controller's design model): a shipped name such as
        ``"chen2020-matched"`` or the path of a TOML file with a ``[calibration]`` table
        (:func:`ahv.calibration.load_calibration`); default none, the first-principles model. Absent from
        :meth:`to_dict` when unset.
    """

    name: str = Field(min_length=1)
    description: str = ""
    flight: Flight = Flight()
    model: Literal["rigid", "weak", "strong"] = "strong"
    force_source: Literal["direct", "table"] = "table"
    duration_s: float = Field(100.0, gt=0.0)
    dt_s: float = Field(0.001, gt=0.0, le=0.01)
    save_rate_hz: float = Field(100.0, gt=0.0)
    commands: Commands = Commands()
    controller: ControllerSpec = PTSMCConfig()
    perturbation: Perturbation = Perturbation()
    disturbance: Disturbance = Disturbance()
    plant: Plant = Plant()
    initial_offset: InitialOffset = InitialOffset()
    actuators: Actuators = Actuators()
    calibration: str | None = Field(None, min_length=1)

    @field_validator("calibration")
    @classmethod
    def _check_calibration(cls, value: str | None) -> str | None:
        if value is not None:
            from ahv.calibration import load_calibration

            try:
                load_calibration(value)
            except ConfigError as exc:
                raise ValueError(str(exc)) from None
        return value

    @model_validator(mode="before")
    @classmethod
    def _default_controller_type(cls, data: Any) -> Any:
        """A ``[controller]`` table without ``type`` is the paper's controller (files of earlier versions)."""
        if isinstance(data, dict) and isinstance(data.get("controller"), dict):
            if "type" not in data["controller"]:
                data = {**data, "controller": {"type": "ptsmc", **data["controller"]}}
        return data

    @model_validator(mode="after")
    def _check_steps(self) -> Scenario:
        ratio = 1.0 / (self.dt_s * self.save_rate_hz)
        n = round(ratio)
        if n < 1 or abs(ratio - n) > 1e-9 * max(1.0, ratio):
            raise ValueError(
                f"save_rate_hz={self.save_rate_hz:g} must give an integer number of dt_s={self.dt_s:g} steps "
                f"per saved sample, got 1/(dt_s*save_rate_hz) = {ratio:.6g}"
            )
        if self.duration_s < self.dt_s:
            raise ValueError(f"duration_s={self.duration_s:g} must be >= dt_s={self.dt_s:g}")
        check = getattr(self.controller, "check_scenario", None)
        if check is not None:  # what a controller cannot fly as configured (e.g. ptsmc_plus's envelope)
            check(self)
        return self

    @property
    def save_every_steps(self) -> int:
        """Integration steps per saved sample, ``round(1 / (dt_s * save_rate_hz))``."""
        return round(1.0 / (self.dt_s * self.save_rate_hz))

    @property
    def n_steps(self) -> int:
        """Number of RK4 steps, ``ceil(duration_s / dt_s)`` (to within 1e-9 steps)."""
        return math.ceil(self.duration_s / self.dt_s - 1e-9)

    @property
    def uncertain(self) -> bool:
        """True when disturbances or perturbations are active (the Fig. 4 situation)."""
        return self.disturbance.enabled or self.perturbation.active

    def to_dict(self) -> dict[str, Any]:
        """The scenario as plain JSON/TOML types (every field, defaults included; ``calibration`` only when
        set)."""
        out = self.model_dump(mode="json")
        if out.get("calibration") is None:
            del out["calibration"]
        return out

    def to_toml(self) -> str:
        """The scenario as a TOML document that :func:`load_scenario` reads back to an equal scenario.

        Examples
        --------
        >>> s = load_scenario("fig4")
        >>> Scenario.from_toml_string(s.to_toml()) == s
        True
        """
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    def with_controller(self, table: dict[str, Any], source: str = "controller") -> Scenario:
        """This scenario flown by the ``[controller]`` table ``table`` (:func:`merge_controller`), validated.

        Parameters
        ----------
        table : dict
            A ``[controller]`` table, e.g. ``{"gains": {"velocity": {"k2": 0.01}}}`` or ``{"type": "lqr"}``.
        source : str
            Prefix of an error message (e.g. the controller file's name).

        Raises
        ------
        ConfigError
            The merged controller is invalid (one line naming the field).

        Examples
        --------
        >>> s = load_scenario("fig4").with_controller({"gains": {"velocity": {"k2": 0.01}}})
        >>> s.controller.alpha_law, s.controller.gains
        ('parameter_adaptive', {'velocity': {'k2': 0.01}})
        """
        data = self.model_dump()
        data["controller"] = merge_controller(data["controller"], table)
        try:
            return Scenario.model_validate(data)
        except ValidationError as exc:
            raise ConfigError(format_validation_error(exc, source)) from None

    @classmethod
    def from_toml_string(cls, text: str, source: str = "<string>") -> Scenario:
        """Parse and validate a TOML document; errors become :class:`~ahv.errors.ConfigError`."""
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise ConfigError(f"scenario {source}: invalid TOML: {exc}") from None
        return _validate(data, source)


# --- loading ------------------------------------------------------------------------------------------------
def format_validation_error(exc: ValidationError, source: str = "") -> str:
    """A scenario's pydantic error as one line (:func:`ahv.tomlfiles.format_validation_error`), e.g.
    ``"scenario fig3.toml: duration_s: Input should be greater than 0"``."""
    return _format_validation_error(exc, source, tags=("step", "ramp", *CONTROLLER_TYPES))


def _validate(data: dict[str, Any], source: str) -> Scenario:
    try:
        return Scenario.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, f"scenario {source}")) from None


def _builtin_files() -> dict[str, Any]:
    return builtin_files(*_SCENARIO_DIR)


def list_scenarios() -> dict[str, str]:
    """Built-in scenarios and their descriptions.

    Returns
    -------
    dict of str to str
        ``name -> description``, sorted by name.

    Examples
    --------
    >>> sorted(list_scenarios())
    ['climb-accelerate', 'fig2a', 'fig2b', 'fig2c', 'fig3', 'fig3-plus', 'fig4', 'fig4-plus']
    """
    return {name: load_scenario(name).description for name in sorted(_builtin_files())}


def load_scenario(name_or_path: str | os.PathLike[str]) -> Scenario:
    """Load a built-in scenario by name, or a scenario TOML file by path.

    Parameters
    ----------
    name_or_path : str or path-like
        A built-in name (see :func:`list_scenarios`) or the path of a ``.toml`` file. A string that names
        no built-in is read as a path. A file without a ``name`` key gets the file stem as its name.

    Returns
    -------
    Scenario
        The validated, frozen scenario.

    Raises
    ------
    ConfigError
        Unknown built-in, unreadable file, invalid TOML, or a validation error; the one-line message
        names the file, the field path and the problem.
    """
    text, source, path = read_builtin_or_file("scenario", name_or_path, _builtin_files())
    data = _parse(text, source)
    if path is not None:
        data.setdefault("name", path.stem)
    scenario = _validate(data, source)
    ctrl = scenario.controller
    if path is not None and ctrl.type == "python":  # a file path in ``object`` is relative to the scenario
        where, _, name = ctrl.object.rpartition(":")
        if where.endswith(".py") and not os.path.isabs(where):
            resolved = f"{(path.parent / where).resolve()}:{name}"
            moved = ctrl.model_copy(update={"object": resolved})
            scenario = scenario.model_copy(update={"controller": moved})
    return scenario


def merge_controller(base: dict[str, Any], table: dict[str, Any]) -> dict[str, Any]:
    """A ``[controller]`` table applied over a scenario's controller (both plain dicts; neither is changed).

    Choice: a table of the same ``type`` (or without ``type``) is merged key by key into the scenario's,
    nested tables too (``gains.velocity.k2`` changes that gain and keeps the others), because a tuned table
    names only what it tunes and the rest of the scenario's controller (its alpha law, say) must survive; a
    table of another ``type`` replaces the controller, since the fields of one type mean nothing to another.

    Examples
    --------
    >>> merge_controller({"type": "ptsmc", "gains": {"alpha": {"k1": 1.0}}}, {"gains": {"pitch": {"k1": 2.}}})
    {'type': 'ptsmc', 'gains': {'alpha': {'k1': 1.0}, 'pitch': {'k1': 2.0}}}
    >>> merge_controller({"type": "ptsmc", "omega_q_s": 0.1}, {"type": "lqr"})
    {'type': 'lqr'}
    """
    kind = table.get("type", base.get("type", "ptsmc"))
    if kind != base.get("type", "ptsmc"):
        return dict(table)

    def merge(a: dict[str, Any], b: dict[str, Any]) -> dict[str, Any]:
        out = dict(a)
        for key, value in b.items():
            nested = isinstance(value, dict) and isinstance(out.get(key), dict)
            out[key] = merge(out[key], value) if nested else value
        return out

    return merge(base, table)


def list_controllers() -> dict[str, str]:
    """Shipped ``[controller]`` tables (``src/ahv/data/controllers/*.toml``) and their descriptions.

    Examples
    --------
    >>> "ptsmc-robust" in list_controllers()
    True
    """
    out = {}
    for name, path in sorted(builtin_files(*_CONTROLLER_DIR).items()):
        out[name] = str(_parse(path.read_text(encoding="utf-8"), name).get("description", ""))
    return out


def load_controller(name_or_path: str | os.PathLike[str]) -> dict[str, Any]:
    """The ``[controller]`` table of a shipped controller (by name) or of a TOML file (by path).

    A file holds a ``[controller]`` table (what ``ahv tune`` writes as ``best.toml``, or a scenario file:
    only its ``[controller]`` table is read) and may say what it is in a top-level ``description``. The
    table is checked on its own (its type and fields); :meth:`Scenario.with_controller` applies it.

    Parameters
    ----------
    name_or_path : str or path-like
        A shipped name (:func:`list_controllers`, e.g. ``"ptsmc-robust"``) or a ``.toml`` path.

    Returns
    -------
    dict
        The table (a relative ``object`` path of a ``python`` controller resolved against the file).

    Raises
    ------
    ConfigError
        Unknown name, unreadable file, no ``[controller]`` table, or an invalid table (one line).
    """
    from pydantic import TypeAdapter

    text, source, path = read_builtin_or_file("controller", name_or_path, builtin_files(*_CONTROLLER_DIR))
    table = _parse(text, source).get("controller")
    if not isinstance(table, dict):
        raise ConfigError(f"controller {source}: no [controller] table")
    table = {"type": "ptsmc", **table} if "type" not in table else table
    try:
        TypeAdapter(ControllerSpec).validate_python(table)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, f"controller {source}")) from None
    if path is not None and table.get("type") == "python":  # as load_scenario: relative to the file
        where, _, name = str(table.get("object", "")).rpartition(":")
        if where.endswith(".py") and not os.path.isabs(where):
            table = {**table, "object": f"{(path.parent / where).resolve()}:{name}"}
    return table


def _parse(text: str, source: str) -> dict[str, Any]:
    return parse_toml(text, "scenario", source)
