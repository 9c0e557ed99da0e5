"""The paper's controller (``[controller] type = "ptsmc"``, the default): its scenario schema, parameters,
initial state and saved channels.

The parameter-adaptive nonsingular fast terminal sliding-mode controller of paper Section 4 (Eq. (34)-(56),
gains of Tables 3-4), compiled in :func:`ahv.control.ahv_loops.controller_kernel`. It designs on the rigid
model (Eq. (33)) at eta = 0 with nominal forces and measures V, alpha, q, h, theta, gamma and the actuator
positions.

Examples
--------
>>> cfg = PTSMCConfig(gains={"pitch": {"k1": 0.4}})
>>> cfg.resolved_gains()["pitch"].k1, cfg.resolved_gains()["alpha"].mu
(0.4, 55.0)
>>> PaperController(cfg).channels[:2]
('q_c', 'q_cmd')
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, ClassVar, Literal

import numpy as np
from pydantic import Field, field_validator
from pydantic_core import PydanticCustomError

from ahv.control import ahv_loops
from ahv.control.ahv_loops import CP, N_C, N_CP, C
from ahv.control.interface import CompiledController, ControllerSetup
from ahv.control.smc import ALPHA_GAINS, GAIN_FIELDS, GAIN_RANGES, PITCH_GAINS, VELOCITY_GAINS
from ahv.errors import ConfigError
from ahv.tomlfiles import StrictModel

__all__ = ["DE_SECANT_MIN", "KIND", "LOOPS", "PHI_SECANT_MIN", "PTSMCConfig", "PaperController"]

KIND = 0
"""Selector of this controller's kernel in :func:`ahv.control.compiled.controller_step`."""
LOOPS = ("alpha", "velocity", "pitch")
"""Controller loops whose gains a scenario may override (paper Tables 3-4)."""
DE_SECANT_MIN = 1e-3
"""Smallest |delta_e| [rad] used in the Eq. (43) secant slope (choice: avoids 0/0 at delta_e = 0)."""
PHI_SECANT_MIN = 1e-3
"""Smallest Phi used in the Eq. (43) secant slope (choice: avoids 0/0 at Phi = 0)."""

_LOOP_BASE = {"alpha": ALPHA_GAINS, "velocity": VELOCITY_GAINS, "pitch": PITCH_GAINS}
_LOOP_START = {"alpha": CP.A_K1, "velocity": CP.V_K1, "pitch": CP.Q_K1}


def _range_text(name: str) -> str:
    lo, lo_inc, hi, hi_inc, _ = GAIN_RANGES[name]
    return f"{'[' if lo_inc else '('}{lo:g}, {hi:g}{']' if hi_inc else ')'}"


class PTSMCConfig(StrictModel):
    """Options (paper Section 4) and gain overrides (paper Tables 3-4) of the paper's controller.

    Parameters
    ----------
    type : "ptsmc"
        The controller type (the default of a scenario's ``[controller]`` table).
    alpha_law : {"parameter_adaptive", "uncertainty_estimation"}
        Angle-of-attack loop law: the paper's parameter-adaptive reaching gain (Eq. (39)-(40)) or the
        uncertainty-estimation law (Eq. (20)-(21) applied to the alpha loop) used for the Fig. 2 comparison.
    alpha_learning_gain : float, default 0
        Learning gain lambda [-] of the uncertainty estimate when ``alpha_law="uncertainty_estimation"``.
    error_units : {"rad", "deg"}
        Unit of the tracking errors the gains act on (model notes §13.8: ``sig^gamma`` is not
        scale-invariant, so the same gains mean different controllers in radians and degrees).
    omega_q_s : float, default 0.05
        The constant ``omega_q`` [s] of the pitch-rate command filter ``q_cmd' = (q_c - q_cmd) / omega_q``
        (paper Eq. (55)); as written it acts as a time constant (model notes §13.9).
    l2_hat_alpha0 : float, default 0
        Initial adaptive reaching gain ``l2_hat_alpha(0)`` (Eq. (39)-(40); model notes §13.10).
    d_hat_q0 : float, default 0
        Initial pitch-loop uncertainty estimate ``d_hat_q(0)`` (Eq. (53)-(54)), in the controller's error
        units per second squared.
    gains : dict, default {}
        Overrides per loop ``"alpha" | "velocity" | "pitch"``, each a mapping of gain name
        (``k1, gamma1, k2, gamma2, l1, l2, eta, lam, mu``) to value, checked against
        :data:`ahv.control.smc.GAIN_RANGES`.
    """

    type: Literal["ptsmc"] = "ptsmc"
    alpha_law: Literal["parameter_adaptive", "uncertainty_estimation"] = "parameter_adaptive"
    alpha_learning_gain: float = Field(0.0, ge=0.0)
    error_units: Literal["rad", "deg"] = "rad"
    omega_q_s: float = Field(0.05, gt=0.0)
    l2_hat_alpha0: float = Field(0.0, ge=0.0)
    d_hat_q0: float = 0.0
    gains: dict[str, dict[str, float]] = Field(default_factory=dict)

    @field_validator("gains", mode="after")
    @classmethod
    def _check_gains(cls, gains: dict[str, dict[str, float]]) -> dict[str, dict[str, float]]:
        for loop, values in gains.items():
            if loop not in LOOPS:
                raise PydanticCustomError(
                    "ahv_gain_key",
                    "{loop} is not a controller loop; expected one of {expected}",
                    {"loop": loop, "expected": ", ".join(LOOPS)},
                )
            for name, value in values.items():
                where = f"{loop}.{name}"
                if name not in GAIN_RANGES:
                    raise PydanticCustomError(
                        "ahv_gain_key",
                        "{where} is not a gain; expected one of {expected}",
                        {"where": where, "expected": ", ".join(GAIN_FIELDS)},
                    )
                lo, lo_inc, hi, hi_inc, source = GAIN_RANGES[name]
                ok = (value >= lo if lo_inc else value > lo) and (value <= hi if hi_inc else value < hi)
                if not ok:
                    raise PydanticCustomError(
                        "ahv_gain_range",
                        "{where} = {value} is outside {valid} (paper {source})",
                        {"where": where, "value": f"{value:g}", "valid": _range_text(name), "source": source},
                    )
        return gains

    def resolved_gains(self) -> dict[str, Any]:
        """The default gain sets of paper Tables 3-4 with this configuration's overrides applied.

        Returns
        -------
        dict of str to ahv.control.SlidingGains
            Keys ``"alpha"``, ``"velocity"``, ``"pitch"``.
        """
        return {loop: dataclasses.replace(g, **self.gains.get(loop, {})) for loop, g in _LOOP_BASE.items()}

    def build(self, setup: ControllerSetup | None = None) -> PaperController:
        """The controller of this configuration."""
        return PaperController(self)


class PaperController(CompiledController):
    """The paper's controller behind the compiled-controller interface (:mod:`ahv.control.interface`)."""

    kind: ClassVar[int] = KIND
    name: ClassVar[str] = "ptsmc"
    channels: ClassVar[tuple[str, ...]] = ahv_loops.CHANNELS
    channel_units: ClassVar[tuple[str, ...]] = ahv_loops.CHANNEL_UNITS

    def __init__(self, config: PTSMCConfig | None = None) -> None:
        self.config = config or PTSMCConfig()

    def parameters(self, setup: ControllerSetup | None = None) -> np.ndarray:
        """Parameter vector (layout :class:`~ahv.control.ahv_loops.CP`): paper Tables 3-4 with the overrides.

        The UE variant of the alpha loop takes its learning gain from ``alpha_learning_gain``.
        """
        cfg = self.config
        cp = np.zeros(N_CP)
        for loop, gains in cfg.resolved_gains().items():
            unknown = set(cfg.gains.get(loop, {})) - set(GAIN_FIELDS)
            if unknown:  # pragma: no cover - rejected by the schema already
                raise ConfigError(f"controller.gains.{loop}: unknown gain(s) {sorted(unknown)}")
            cp[_LOOP_START[loop] : _LOOP_START[loop] + len(GAIN_FIELDS)] = gains.to_array()
        ue = cfg.alpha_law == "uncertainty_estimation"
        cp[CP.ALPHA_LAW_UE] = float(ue)
        if ue:
            cp[CP.A_LAM] = cfg.alpha_learning_gain
        cp[CP.OMEGA_Q] = cfg.omega_q_s
        cp[CP.ERROR_SCALE] = 1.0 if cfg.error_units == "rad" else 180.0 / math.pi
        cp[CP.DE_SECANT_MIN] = DE_SECANT_MIN
        cp[CP.PHI_SECANT_MIN] = PHI_SECANT_MIN
        return cp

    def initial_state(self, setup: ControllerSetup | None = None) -> np.ndarray:
        """Initial states (layout :class:`~ahv.control.ahv_loops.C`): zero integrals, ``l2_hat_alpha0``,
        ``d_hat_q0``; the Eq. (55) filter starts at q_c(0) (set by the kernel's first sample)."""
        c0 = np.zeros(N_C)
        c0[C.L2_HAT] = self.config.l2_hat_alpha0
        c0[C.D_HAT_Q] = self.config.d_hat_q0
        return c0
