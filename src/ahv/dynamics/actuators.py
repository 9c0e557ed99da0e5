"""Second-order elevator and fuel actuators with position and rate limits (paper Eq. 5, Table 5).

    delta_e'' = w_e^2 (delta_ec - delta_e) - 2 zeta_e w_e delta_e'
    Phi''     = w_P^2 (Phi_c - Phi)        - 2 zeta_P w_P Phi'

State per actuator: (position, rate). Limits (choice: the usual Simulink-style realisation, documented
because Eq. 5 states none): the command is clipped to the position limits; the position moves at the rate
clipped to the rate limit, and not at all past a position limit; the rate state stops integrating while it
is beyond its limit (anti-windup). Starting inside the limits, position and rate stay inside them.

The throttle's upper limit. Table 5 names Phi's upper limit the "throttle thermally choked limitation":
beyond the combustor's thermal-choking limit Phi_choke the engine has no solution (model notes §3.2), and
Phi_choke moves with the flight state (h, M, alpha, eta_f). In a closed-loop run the position limit is
therefore ``min(phi_max, (1 - phi_choke_margin) Phi_choke(state))``, evaluated every 10 ms from the
plant's force source (:func:`ahv.sim.closed_loop.throttle_limit`), so a run asking for more Phi than the
engine can burn saturates the throttle instead of stopping. ``phi_choke_limit=False`` keeps the constant
``phi_max`` (choking then ends a run, as before).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from enum import IntEnum

import numpy as np

from ahv._jit import kernel
from ahv.errors import ConfigError
from ahv.units import DEG

ACTUATOR_STATE_NAMES = ("delta_e", "delta_e_dot", "phi", "phi_dot")
ACTUATOR_STATE_UNITS = ("rad", "rad/s", "-", "1/s")


@dataclass(frozen=True)
class ActuatorParams:
    """Paper Table 5 defaults (SI: radians)."""

    omega_e: float = 80.0
    zeta_e: float = 1.0
    delta_e_min: float = -30.0 * DEG
    delta_e_max: float = 30.0 * DEG
    delta_e_rate_max: float = 100.0 * DEG
    omega_phi: float = 6.2
    zeta_phi: float = 1.0
    phi_min: float = 0.0
    phi_max: float = 0.55
    phi_rate_max: float = 5.0
    phi_choke_limit: bool = True
    """The throttle's upper limit follows the thermal-choking limit (module docstring); False: ``phi_max``."""
    phi_choke_margin: float = 0.02
    """Fraction of Phi_choke kept free below the choking limit [-], in [0, 0.5). Choice: 0.02, the trim's
    bound (``ahv.analysis.trim.CHOKE_MARGIN`` = 0.98 Phi_choke), so a trim at its bound starts at the
    loop's limit; it exceeds the force table's interpolation error of the limit (<= 0.008 on the default
    grid, ~1.3 % of the limit there)."""

    def __post_init__(self) -> None:
        for name, value in asdict(self).items():
            if not math.isfinite(value):
                raise ConfigError(f"ActuatorParams.{name}={value} must be finite")
        for name in ("omega_e", "zeta_e", "delta_e_rate_max", "omega_phi", "zeta_phi", "phi_rate_max"):
            if getattr(self, name) <= 0:
                raise ConfigError(f"ActuatorParams.{name}={getattr(self, name)} must be > 0")
        if not self.delta_e_min < self.delta_e_max:
            raise ConfigError(
                f"ActuatorParams: delta_e_min={self.delta_e_min} must be < delta_e_max={self.delta_e_max}"
            )
        if not self.phi_min < self.phi_max:
            raise ConfigError(f"ActuatorParams: phi_min={self.phi_min} must be < phi_max={self.phi_max}")
        if not 0.0 <= self.phi_choke_margin < 0.5:
            raise ConfigError(f"ActuatorParams.phi_choke_margin={self.phi_choke_margin} must be in [0, 0.5)")

    def to_array(self) -> np.ndarray:
        """The :data:`N_AP` values in the layout :class:`AP` (for compiled code)."""
        ap = np.empty(N_AP)
        for index in AP:
            ap[index] = float(getattr(self, index.name.lower()))
        return ap


class AP(IntEnum):
    """Index of each actuator parameter in :meth:`ActuatorParams.to_array` (the field of the same name)."""

    OMEGA_E = 0
    ZETA_E = 1
    DELTA_E_MIN = 2
    DELTA_E_MAX = 3
    DELTA_E_RATE_MAX = 4
    OMEGA_PHI = 5
    ZETA_PHI = 6
    PHI_MIN = 7
    PHI_MAX = 8
    """The constant upper limit (0.55); in a closed loop's working copy, the moving limit of the step."""
    PHI_RATE_MAX = 9
    PHI_CHOKE_LIMIT = 10
    """1.0: the upper limit follows the thermal-choking limit; 0.0: the constant."""
    PHI_CHOKE_MARGIN = 11


N_AP = len(AP)
"""Length of :meth:`ActuatorParams.to_array`."""


@kernel(inline=True)
def _second_order(pos, rate, cmd, omega, zeta, lo, hi, rate_max):
    """(d pos/dt, d rate/dt) of one rate- and position-limited second-order actuator."""
    c = min(max(cmd, lo), hi)
    r = min(max(rate, -rate_max), rate_max)
    if (pos >= hi and r > 0.0) or (pos <= lo and r < 0.0):
        r = 0.0
    acc = omega * omega * (c - pos) - 2.0 * zeta * omega * r
    if (rate >= rate_max and acc > 0.0) or (rate <= -rate_max and acc < 0.0):
        acc = 0.0
    return r, acc


@kernel(inline=True)
def actuator_rhs_kernel(xa, cmd, ap, out, offset=0):
    """Derivatives of the actuator states ``xa`` = (delta_e, delta_e_dot, Phi, Phi_dot) for commands
    ``cmd`` = (delta_ec, Phi_c); ``ap`` from :meth:`ActuatorParams.to_array`. With ``offset``, the four
    states sit at ``xa[offset:offset + 4]`` and so do their derivatives in ``out`` (no slicing)."""
    o = offset
    out[o], out[o + 1] = _second_order(
        xa[o], xa[o + 1], cmd[0], ap[AP.OMEGA_E], ap[AP.ZETA_E], ap[AP.DELTA_E_MIN], ap[AP.DELTA_E_MAX],
        ap[AP.DELTA_E_RATE_MAX],
    )  # fmt: skip
    out[o + 2], out[o + 3] = _second_order(
        xa[o + 2], xa[o + 3], cmd[1], ap[AP.OMEGA_PHI], ap[AP.ZETA_PHI], ap[AP.PHI_MIN], ap[AP.PHI_MAX],
        ap[AP.PHI_RATE_MAX],
    )  # fmt: skip
