"""Operating points: a state and input of one of the dynamic models, usually a trim."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ahv.dynamics.eom import INPUT_NAMES, STATE_NAMES, S


@dataclass(frozen=True)
class OperatingPoint:
    """State ``x`` (9 states, :data:`ahv.dynamics.eom.STATE_NAMES`, SI/radians) and input ``u`` =
    (delta_e [rad], Phi) of model ``model`` at a flight condition, with the trim's residual.

    Attributes
    ----------
    model : str
        ``"rigid"``, ``"weak"`` or ``"strong"`` (the model the point was trimmed for).
    mach, altitude_m : float
        Flight condition.
    x, u : ndarray
        State and input (read-only copies).
    residual : float
        Scaled residual norm of the trim equations (0 for a hand-made point).
    converged : bool
        True when the trim met its tolerance.
    info : dict
        Solver details (iterations, message, active bounds).
    """

    model: str
    mach: float
    altitude_m: float
    x: np.ndarray
    u: np.ndarray
    residual: float = 0.0
    converged: bool = True
    info: dict = field(default_factory=dict, compare=False)

    def __post_init__(self) -> None:
        for name in ("x", "u"):
            arr = np.array(getattr(self, name), dtype=np.float64)
            arr.setflags(write=False)
            object.__setattr__(self, name, arr)

    @property
    def alpha_deg(self) -> float:
        return math.degrees(self.x[S.ALPHA])

    @property
    def theta_deg(self) -> float:
        return math.degrees(self.x[S.THETA])

    @property
    def delta_e_deg(self) -> float:
        return math.degrees(self.u[0])

    @property
    def phi(self) -> float:
        return float(self.u[1])

    @property
    def eta_f(self) -> float:
        return float(self.x[S.ETA_F])

    @property
    def eta_a(self) -> float:
        return float(self.x[S.ETA_A])

    def to_dict(self) -> dict:
        """JSON-ready summary with unit-named keys (as ``ahv trim --json`` prints)."""
        return {
            "model": self.model,
            "mach": self.mach,
            "altitude_m": self.altitude_m,
            "velocity_m_s": float(self.x[S.V]),
            "alpha_deg": self.alpha_deg,
            "delta_e_deg": self.delta_e_deg,
            "phi": self.phi,
            "eta_f": self.eta_f,
            "eta_a": self.eta_a,
            "theta_deg": self.theta_deg,
            "residual": self.residual,
            "converged": self.converged,
        }

    def __repr__(self) -> str:
        flex = f", eta_f={self.eta_f:.4f}, eta_a={self.eta_a:.4f}" if self.model != "rigid" else ""
        return (
            f"OperatingPoint({self.model}, M={self.mach:g}, h={self.altitude_m:g} m: "
            f"alpha={self.alpha_deg:.4f} deg, delta_e={self.delta_e_deg:.4f} deg, phi={self.phi:.4f}{flex}, "
            f"residual={self.residual:.2e})"
        )

    @property
    def state_dict(self) -> dict[str, float]:
        return dict(zip(STATE_NAMES, map(float, self.x), strict=True))

    @property
    def input_dict(self) -> dict[str, float]:
        return dict(zip(INPUT_NAMES, map(float, self.u), strict=True))
