"""What an exported FMU is: its parameters (:class:`FmuConfig`) and its variables with their units.

The tables below are the one list of the FMU's interface: the slave (:mod:`ahv.fmu.slave`) registers
them, the model-description fix-up (:mod:`ahv.fmu.description`) takes their units from them, the docs
(docs/fmu.md) list them.

Examples
--------
>>> cfg = FmuConfig(model="rigid", mach=8.0, altitude_m=26000.0)
>>> s = cfg.scenario()
>>> s.model, s.dt_s, s.flight.mach, s.calibration is None
('rigid', 0.001, 8.0, True)
>>> [name for name, _, _ in OUTPUTS][:4]
['V', 'alpha', 'q', 'h']
"""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from ahv.control.interface import FLEX_MEASUREMENTS, MEASUREMENT_UNITS, MEASUREMENTS
from ahv.errors import ConfigError
from ahv.tomlfiles import format_validation_error

__all__ = [
    "CALCULATED",
    "DT_S",
    "HORIZON_S",
    "INPUTS",
    "OUTPUTS",
    "PARAMETERS",
    "UNITS",
    "FmuConfig",
    "FmuSetupError",
    "variable_names",
]

DT_S = 0.001
"""The FMU's internal RK4 step and actuator-command sample [s]: a communication step is a multiple of it.
Choice: the 1 kHz of every ``ahv`` simulation (paper Section 5), so an FMU run and ``ahv simulate`` of the
same closed loop take the same steps."""
HORIZON_S = 1.0e6
"""The longest an FMU instance flies [s] (11.6 days; a step past it is refused). Choice: a fixed horizon
rather than the host's stop time, because FMI lets a host omit the stop time and the horizon costs
nothing (two saved rows, :class:`~ahv.sim.engine.ClosedLoop` keeps no per-step history here)."""


class FmuSetupError(ConfigError):
    """FMU parameters the plant cannot be built from (an unknown calibration, a flight condition that does
    not trim or lies outside the force table); the message names the parameters and the reason."""


class FmuConfig(BaseModel):
    """The parameters of an exported plant FMU (the defaults of its FMI parameters; a host may change
    them before initialisation).

    Parameters
    ----------
    model : {"rigid", "weak", "strong"}
        Paper Eq. (33), Eq. (1) or Eq. (2)-(4).
    mach, altitude_m : float
        The trim flight condition the FMU starts from.
    force_source : {"table", "direct"}
        The 7-D force table (default) or the first-principles forces at every evaluation.
    calibration : str
        A shipped calibration name or a TOML file (:func:`ahv.calibration.load_calibration`); ``""``: none.
    thrust_factor, drag_factor, moment_factor : float
        Paper Eq. (59)'s scale factors on thrust, drag and pitching moment, in [0.5, 1.5].
    mass_factor, inertia_factor, density_factor : float
        The off-nominal plant (:class:`ahv.dynamics.PlantFactors`), in [0.5, 1.5].
    disturbance : bool
        Paper Eq. (57)-(58)'s disturbances on alpha-dot and q-dot (the paper's amplitudes and frequencies).
    """

    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)

    model: Literal["rigid", "weak", "strong"] = "strong"
    mach: float = Field(8.0, gt=1.0)
    altitude_m: float = Field(26000.0, gt=0.0, le=86000.0)
    force_source: Literal["table", "direct"] = "table"
    calibration: str = ""
    thrust_factor: float = Field(1.0, ge=0.5, le=1.5)
    drag_factor: float = Field(1.0, ge=0.5, le=1.5)
    moment_factor: float = Field(1.0, ge=0.5, le=1.5)
    mass_factor: float = Field(1.0, ge=0.5, le=1.5)
    inertia_factor: float = Field(1.0, ge=0.5, le=1.5)
    density_factor: float = Field(1.0, ge=0.5, le=1.5)
    disturbance: bool = False

    @classmethod
    def checked(cls, values: dict) -> FmuConfig:
        """Validate ``values``; an invalid one is one line naming the parameter (:class:`FmuSetupError`)."""
        try:
            return cls.model_validate(values)
        except ValidationError as exc:
            raise FmuSetupError(format_validation_error(exc, "FMU parameter")) from None

    def describe(self) -> str:
        """The flight condition and plant in a few words (for messages and the model description)."""
        cal = f", calibration {self.calibration}" if self.calibration else ""
        where = f"Mach {self.mach:g} at {self.altitude_m:g} m"
        return f"{self.model} model, {where}, {self.force_source} forces{cal}"

    def scenario(self):
        """The :class:`~ahv.sim.scenario.Scenario` the FMU's closed loop is built from (1 kHz RK4, the
        horizon :data:`HORIZON_S`, one saved row at each end; no commands: the host's inputs drive it)."""
        from ahv.sim.scenario import Scenario

        data = {
            "name": "fmu",
            "description": f"ahv plant FMU: {self.describe()}",
            "model": self.model,
            "force_source": self.force_source,
            "flight": {"mach": self.mach, "altitude_m": self.altitude_m},
            "duration_s": HORIZON_S,
            "dt_s": DT_S,
            "save_rate_hz": 1.0 / HORIZON_S,
            "perturbation": {
                "thrust": self.thrust_factor,
                "drag": self.drag_factor,
                "moment": self.moment_factor,
            },
            "plant": {
                "mass_factor": self.mass_factor,
                "inertia_factor": self.inertia_factor,
                "density_factor": self.density_factor,
            },
            "disturbance": {"enabled": self.disturbance},
        }
        if self.calibration:
            data["calibration"] = self.calibration
        try:
            return Scenario.model_validate(data)
        except ValidationError as exc:
            raise FmuSetupError(format_validation_error(exc, "FMU parameter")) from None


_FMI_UNIT = {"-": "1"}
"""ahv's dimensionless "-" is FMI's (and Modelica's) unit "1"."""


def _fmi(unit: str) -> str:
    return _FMI_UNIT.get(unit, unit)


INPUTS = (
    ("delta_e_cmd", "rad", "Elevator command (trailing edge down positive), held over a communication step."),
    ("phi_cmd", "1", "Fuel-to-air equivalence ratio command, held over a communication step."),
    (
        "alpha_dot_dist",
        "rad/s",
        "Additive disturbance on alpha-dot (as Eq. 57), held; 0 with disturbance on.",
    ),
    ("q_dot_dist", "rad/s2", "Additive disturbance on q-dot (as Eq. 58), held; 0 with disturbance on."),
)
"""(name, unit, description) of the inputs: the actuator commands (start values: the trim inputs) and the
optional disturbances (start values 0; the kernel has one disturbance per channel, so they need the
``disturbance`` parameter off)."""

_OUTPUT_TEXT = {
    "V": "Velocity.",
    "alpha": "Angle of attack.",
    "q": "Pitch rate.",
    "h": "Altitude.",
    "theta": "Pitch angle.",
    "gamma": "Flight-path angle, theta - alpha.",
    "delta_e": "Elevator position (second-order actuator, rate and position limited).",
    "phi": "Equivalence-ratio position (second-order actuator, rate, position and choking limited).",
    "phi_max": "Throttle upper limit as a flight computer estimates it (design model, eta_f = 0).",
    "phi_limit": "Throttle upper stop the actuator obeys (the plant's choking limit at its true state).",
    "eta_f": "First forebody bending mode.",
    "eta_f_dot": "Its rate.",
    "eta_a": "First aftbody bending mode.",
    "eta_a_dot": "Its rate.",
}
OUTPUTS = tuple(
    (name, _fmi(unit), _OUTPUT_TEXT[name])
    for name, unit in (
        *zip(MEASUREMENTS, MEASUREMENT_UNITS, strict=True),
        ("phi_limit", "-"),
        *zip(FLEX_MEASUREMENTS, ("-", "1/s", "-", "1/s"), strict=True),
    )
)
"""(name, unit, description) of the outputs: ``ahv.control.interface``'s measurements, the throttle's true
stop and the flexible states, at the communication point."""

CALCULATED = (
    ("delta_e_trim", "rad", "Trim elevator deflection of the flight condition (the FMU starts there)."),
    ("phi_trim", "1", "Trim equivalence ratio of the flight condition."),
)
"""(name, unit, description) of the calculated parameters (set by the trim at initialisation)."""

PARAMETERS = (
    ("model", "", "Plant: rigid (Eq. 33), weak (Eq. 1) or strong (Eq. 2-4) coupling."),
    ("mach", "1", "Trim Mach number."),
    ("altitude_m", "m", "Trim geometric altitude."),
    ("force_source", "", "Force source: table (the 7-D force table) or direct (first principles)."),
    ("calibration", "", "Calibration: a shipped name or a TOML file; empty: none."),
    ("thrust_factor", "1", "Eq. (59): T = thrust_factor * T_nominal."),
    ("drag_factor", "1", "Eq. (59): D = drag_factor * D_nominal."),
    ("moment_factor", "1", "Eq. (59): M = moment_factor * M_nominal."),
    ("mass_factor", "1", "Off-nominal mass factor."),
    ("inertia_factor", "1", "Off-nominal pitch-inertia factor."),
    ("density_factor", "1", "Off-nominal free-stream density factor."),
    ("disturbance", "", "Eq. (57)-(58) disturbances on alpha-dot and q-dot."),
)
"""(name, unit, description) of the parameters, the fields of :class:`FmuConfig` (unit "" for a string or
a boolean)."""

UNITS = {name: unit for name, unit, _ in (*INPUTS, *OUTPUTS, *CALCULATED, *PARAMETERS) if unit}
"""The unit of every Real variable by name."""


def variable_names() -> tuple[str, ...]:
    """The FMU's variables in value-reference order: inputs, outputs, calculated parameters, parameters
    (the order :class:`ahv.fmu.slave.AhvPlant` registers them in; the export records it)."""
    return tuple(name for name, _, _ in (*INPUTS, *OUTPUTS, *CALCULATED, *PARAMETERS))
