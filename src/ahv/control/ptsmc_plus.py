"""``ptsmc_plus`` (``[controller] type = "ptsmc_plus"``, beyond the paper): the paper's sliding-mode loops
with a saturation-aware velocity reference and an altitude hold -- its schema, parameters, initial state
and channels. The kernel and the laws: :mod:`ahv.control.plus_loops`.

Every field of the paper's controller (:class:`~ahv.control.ptsmc.PTSMCConfig`: the alpha law, error units,
the Eq. (55) filter, the gains of Tables 3-4 with overrides) means the same here; the new fields are the
velocity reference's and the altitude loop's (units in the names; defaults justified in
docs/controller.md, "Beyond the paper").

Examples
--------
>>> cfg = PTSMCPlusConfig(acceleration_margin_m_s2=0.2)
>>> cfg.type, cfg.altitude_loop, cfg.resolved_gains()["velocity"].l1
('ptsmc_plus', True, 0.1)
>>> PlusController(cfg).channels[:3]
('V_ref', 'V_ref_dot', 'a_max_est')
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field, model_validator

from ahv.control import plus_loops
from ahv.control.interface import CompiledController, ControllerSetup
from ahv.control.plus_loops import N_PC, N_PP, PC, PP
from ahv.control.ptsmc import PaperController, PTSMCConfig
from ahv.dynamics.eom import S
from ahv.errors import ConfigError
from ahv.units import DEG

__all__ = ["KIND", "PTSMCPlusConfig", "PlusController"]

KIND = 2
"""Selector of this controller's kernel in :func:`ahv.control.compiled.controller_step`."""
GAMMA_FILTER_S = 0.5
"""Time constant [s] of the flight-path command's rate-limited filter (choice: well inside the flight-path
loop's ~3 s, so that below the rate limit the filter only smooths the altitude loop's output)."""


class PTSMCPlusConfig(PTSMCConfig):
    """Options of ``ptsmc_plus``: the paper controller's (:class:`~ahv.control.ptsmc.PTSMCConfig`) plus these.

    Parameters
    ----------
    type : "ptsmc_plus"
    altitude_loop : bool, default true
        Command alpha from the altitude loop (h_cmd -> gamma_cmd -> alpha_cmd); false: track the scenario's
        alpha command as the paper does (only the velocity loop is new).
    altitude_gain_1_s : float, default 0.1
        ``k_h`` [1/s] of ``gamma_cmd = (h_cmd' - k_h (h - h_cmd)) / V``: the altitude error's time constant.
    gamma_max_deg : float, default 1.5
        Flight-path command limit [deg] (+-), in (0, 10].
    gamma_rate_max_deg_s : float, default 0.2
        Rate limit of the flight-path command [deg/s], > 0.
    gamma_gain : float, default 4
        ``k_gamma`` [deg of alpha per deg of flight-path error].
    gamma_integral_gain_1_s : float, default 0.3
        ``k_I`` [1/s]: the alpha integral's rate per unit flight-path error (it carries the level-flight
        alpha).
    alpha_min_deg, alpha_max_deg : float, default -1, 5
        Limits of the alpha command [deg]; must contain the trim angle of attack.
    alpha_filter_time_constant_s : float, default 0.2
        First-order filter of the alpha command [s] (its exact rate is the alpha loop's feed-forward);
        0: none.
    acceleration_margin_m_s2 : float, default 0.1
        Acceleration [m/s^2] the velocity reference leaves unused at each end of the throttle's range, for
        the feedback; >= 0.
    reference_time_constant_s : float, default 3
        ``tau_v`` [s] of the reference's approach to V_cmd once inside the acceleration limits.
    reference_jerk_time_constant_s : float, default 0.75
        ``tau_j`` [s] of the reference's acceleration (``tau_v = 4 tau_j``: critically damped); 0: none.
    reference_lead_max_m_s : float, default 1
        How far [m/s] the reference may run ahead of (or behind) the measured V.
    observer_bandwidth_rad_s : float, default 1
        ``w`` [rad/s] of the acceleration observer (both poles at ``-w``).
    velocity_boundary_layer_m_s : float, default 0.05
        Boundary layer [m/s] of the velocity law's ``sig`` terms (linear inside); 0: the paper's law.
    altitude_min_m, altitude_max_m : float, default 20000, 35000
        The envelope every altitude command must stay in [m] (default: the default force table's altitude
        axis); the scenario is rejected otherwise.
    """

    type: Literal["ptsmc_plus"] = "ptsmc_plus"  # type: ignore[assignment]
    altitude_loop: bool = True
    altitude_gain_1_s: float = Field(0.1, gt=0.0)
    gamma_max_deg: float = Field(1.5, gt=0.0, le=10.0)
    gamma_rate_max_deg_s: float = Field(0.2, gt=0.0)
    gamma_gain: float = Field(4.0, gt=0.0)
    gamma_integral_gain_1_s: float = Field(0.3, ge=0.0)
    alpha_min_deg: float = Field(-1.0, ge=-5.0, le=10.0)
    alpha_max_deg: float = Field(5.0, ge=-5.0, le=10.0)
    alpha_filter_time_constant_s: float = Field(0.2, ge=0.0)
    acceleration_margin_m_s2: float = Field(0.1, ge=0.0)
    reference_time_constant_s: float = Field(3.0, gt=0.0)
    reference_jerk_time_constant_s: float = Field(0.75, ge=0.0)
    reference_lead_max_m_s: float = Field(1.0, gt=0.0)
    observer_bandwidth_rad_s: float = Field(1.0, gt=0.0)
    velocity_boundary_layer_m_s: float = Field(0.05, ge=0.0)
    altitude_min_m: float = Field(20_000.0, gt=0.0, le=86_000.0)
    altitude_max_m: float = Field(35_000.0, gt=0.0, le=86_000.0)

    @model_validator(mode="after")
    def _ordered(self) -> PTSMCPlusConfig:
        if not self.alpha_max_deg > self.alpha_min_deg:
            raise ValueError(
                f"alpha_max_deg = {self.alpha_max_deg:g} must be > alpha_min_deg = {self.alpha_min_deg:g}"
            )
        if not self.altitude_max_m > self.altitude_min_m:
            raise ValueError(
                f"altitude_max_m = {self.altitude_max_m:g} must be > altitude_min_m = {self.altitude_min_m:g}"
            )
        return self

    def build(self, setup: ControllerSetup | None = None) -> PlusController:
        """The controller of this configuration."""
        return PlusController(self)

    def check_scenario(self, scenario) -> None:
        """Reject a scenario this controller cannot fly as configured (:func:`check_scenario`)."""
        check_scenario(scenario)


_PARAMETER_FIELDS = {
    PP.K_H: ("altitude_gain_1_s", 1.0),
    PP.GAMMA_MAX: ("gamma_max_deg", DEG),
    PP.K_GAMMA: ("gamma_gain", 1.0),
    PP.KI_GAMMA: ("gamma_integral_gain_1_s", 1.0),
    PP.ALPHA_MIN: ("alpha_min_deg", DEG),
    PP.ALPHA_MAX: ("alpha_max_deg", DEG),
    PP.TAU_ALPHA: ("alpha_filter_time_constant_s", 1.0),
    PP.ACCEL_MARGIN: ("acceleration_margin_m_s2", 1.0),
    PP.TAU_V: ("reference_time_constant_s", 1.0),
    PP.TAU_J: ("reference_jerk_time_constant_s", 1.0),
    PP.LEAD_MAX: ("reference_lead_max_m_s", 1.0),
    PP.OBS_OMEGA: ("observer_bandwidth_rad_s", 1.0),
    PP.GAMMA_RATE_MAX: ("gamma_rate_max_deg_s", DEG),
    PP.V_EPS: ("velocity_boundary_layer_m_s", 1.0),
}
"""Parameter index -> (configuration field, factor to the kernel's SI / radian unit)."""


class PlusController(CompiledController):
    """``ptsmc_plus`` behind the compiled-controller interface (:mod:`ahv.control.interface`)."""

    kind: ClassVar[int] = KIND
    name: ClassVar[str] = "ptsmc_plus"
    channels: ClassVar[tuple[str, ...]] = plus_loops.CHANNELS
    channel_units: ClassVar[tuple[str, ...]] = plus_loops.CHANNEL_UNITS

    def __init__(self, config: PTSMCPlusConfig | None = None) -> None:
        self.config = config or PTSMCPlusConfig()

    def _trim_alpha(self, setup: ControllerSetup | None) -> float:
        """The trim angle of attack [rad], checked against the alpha command limits."""
        cfg = self.config
        if setup is None:
            return 0.5 * (cfg.alpha_min_deg + cfg.alpha_max_deg) * DEG
        alpha0 = float(setup.trim.x[S.ALPHA])
        if cfg.altitude_loop and not (cfg.alpha_min_deg * DEG < alpha0 < cfg.alpha_max_deg * DEG):
            raise ConfigError(
                f"controller.alpha_min_deg/alpha_max_deg = [{cfg.alpha_min_deg:g}, {cfg.alpha_max_deg:g}] "
                f"deg must contain the trim angle of attack {alpha0 / DEG:.3f} deg"
            )
        return alpha0

    def parameters(self, setup: ControllerSetup | None = None) -> np.ndarray:
        """Parameter vector: the paper controller's (:class:`~ahv.control.ahv_loops.CP`) then :class:`PP`."""
        cfg = self.config
        self._trim_alpha(setup)
        cp = np.zeros(N_PP)
        cp[: PP.ALTITUDE_LOOP] = PaperController(cfg).parameters(setup)
        cp[PP.ALTITUDE_LOOP] = float(cfg.altitude_loop)
        for index, (field, scale) in _PARAMETER_FIELDS.items():
            cp[index] = getattr(cfg, field) * scale
        cp[PP.TAU_GAMMA] = GAMMA_FILTER_S
        return cp

    def initial_state(self, setup: ControllerSetup | None = None) -> np.ndarray:
        """Initial states: the paper controller's, then V_ref, A_ref = 0, V_hat, d_hat (set by the first
        sample), the alpha integral and the alpha filter at the trim angle of attack, the flight-path
        command at zero (level flight)."""
        c0 = np.zeros(N_PC)
        c0[: PC.V_REF] = PaperController(self.config).initial_state(setup)
        alpha0 = self._trim_alpha(setup)
        c0[PC.ALPHA_I] = alpha0
        c0[PC.ALPHA_F] = alpha0
        return c0


def altitude_command_range(scenario) -> tuple[float, float, float, float]:
    """``(h_min, t_min, h_max, t_max)``: the extreme altitude commands [m] of a scenario and when [s].

    The command is the trim altitude plus piecewise-linear segments, so its extremes lie at the segments'
    start and end times (a step counted at its time, applied).
    """
    cmds = scenario.commands
    times = {0.0, float(scenario.duration_s)}
    for seg in cmds.altitude:
        times.update((seg.time_s,) if seg.type == "step" else (seg.start_s, seg.end_s))
    ts = np.array(sorted(t for t in times if t <= scenario.duration_s))
    h = scenario.flight.altitude_m + cmds.altitude_offset_m(ts)
    i, j = int(np.argmin(h)), int(np.argmax(h))
    return float(h[i]), float(ts[i]), float(h[j]), float(ts[j])


def check_scenario(scenario) -> None:
    """Reject a scenario this controller cannot fly as configured (a ``ValueError`` naming the field).

    * with ``altitude_loop``, alpha segments (the altitude loop commands alpha);
    * an altitude command outside ``[altitude_min_m, altitude_max_m]``.
    """
    cfg = scenario.controller
    if cfg.altitude_loop and scenario.commands.alpha:
        raise ValueError(
            "commands.alpha: ptsmc_plus with controller.altitude_loop = true commands alpha from its "
            "altitude loop; remove the alpha segments or set altitude_loop = false"
        )
    h_min, t_min, h_max, t_max = altitude_command_range(scenario)
    for h, t in ((h_min, t_min), (h_max, t_max)):
        if not (cfg.altitude_min_m <= h <= cfg.altitude_max_m) or not math.isfinite(h):
            raise ValueError(
                f"commands.altitude: h_cmd = {h:g} m at t = {t:g} s is outside the envelope "
                f"controller.altitude_min_m/altitude_max_m = [{cfg.altitude_min_m:g}, "
                f"{cfg.altitude_max_m:g}] m"
            )
