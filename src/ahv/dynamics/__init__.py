"""Rigid, weak- and strong-coupling dynamics of the flexible AHV (paper Eq. 1, 2-4, 33) and actuators (Eq. 5).

:class:`DynamicModel` binds a vehicle, a force source (direct first-principles kernel or the 7-D table) and
the EOM reading options to the compiled right-hand side :func:`ahv.dynamics.eom.rhs_kernel`.
"""

from __future__ import annotations

import numpy as np

from ahv.dynamics.eom import (
    INPUT_NAMES,
    INPUT_UNITS,
    MODEL_STATES,
    N_STATES,
    STATE_NAMES,
    STATE_UNITS,
    DynamicsOptions,
    Model,
    S,
    pack_dynamics,
    rhs_kernel,
)
from ahv.errors import OK, ConfigError, raise_for_status

__all__ = [
    "INPUT_NAMES",
    "INPUT_UNITS",
    "STATE_NAMES",
    "STATE_UNITS",
    "DynamicModel",
    "DynamicsOptions",
    "Model",
    "S",
]

_EMPTY_F = np.empty(0)
_EMPTY_I = np.empty(0, dtype=np.int64)


class DynamicModel:
    """One of the three models with its force source, ready for trim, linearisation and simulation.

    Parameters
    ----------
    kind : {"rigid", "weak", "strong"}
        Paper Eq. (33), Eq. (1) or Eq. (2)-(4).
    force_model : ahv.forces.model.ForceModel, optional
        Vehicle and force options (default: the paper vehicle, default options).
    options : DynamicsOptions, optional
        EOM reading choices (model notes §5).
    table : ahv.table.ForceTable, optional
        Use this 7-D table as the force source instead of the direct kernel.
    perturbation : (k_T, k_D, k_M)
        Paper Eq. (59) scale factors on thrust, drag and pitching moment.
    """

    def __init__(
        self, kind="rigid", force_model=None, options=None, table=None, perturbation=(1.0, 1.0, 1.0)
    ):
        from ahv.forces.model import ForceModel

        try:
            self.model = Model[str(kind).upper()]
        except KeyError:
            raise ConfigError(f"model kind={kind!r} must be 'rigid', 'weak' or 'strong'") from None
        self.kind = self.model.name.lower()
        self.force_model = force_model or ForceModel()
        self.options = options or DynamicsOptions()
        self.table = table
        self.perturbation = tuple(float(k) for k in perturbation)
        self.fp = self.force_model.params
        self.dp = pack_dynamics(
            self.force_model.vehicle,
            self.options,
            "table" if table is not None else "direct",
            self.perturbation,
        )
        if table is not None:
            self.tab = table.kernel_arrays
        else:
            self.tab = (_EMPTY_F, _EMPTY_F, _EMPTY_I, np.empty((0, 6)), _EMPTY_F)
        self.state_names = MODEL_STATES[self.model]
        self.input_names = INPUT_NAMES
        vehicle = self.force_model.vehicle
        if self.model == Model.STRONG and not vehicle.calibration.is_default:
            self._warn_limits(vehicle)

    def _warn_limits(self, vehicle) -> None:
        """Warn when the calibrated coupling breaks a physical limit (:mod:`ahv.dynamics.coupling`)."""
        import warnings

        from ahv.dynamics.coupling import PhysicalLimitWarning, coupling_limits

        for text in coupling_limits(vehicle, self.options.psi_a_sign).violations:
            warnings.warn(f"calibrated strong model: {text}", PhysicalLimitWarning, stacklevel=3)

    def __repr__(self) -> str:
        source = "table" if self.table is not None else "direct"
        return f"DynamicModel({self.kind!r}, source={source!r}, options={self.options})"

    def rhs_status(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, int]:
        """(dx/dt, status) without raising; ``x`` has the full 9-state layout."""
        out = np.zeros(N_STATES)
        st = rhs_kernel(
            int(self.model), np.asarray(x, float), np.asarray(u, float), self.fp, self.dp, *self.tab, out
        )
        return out, st

    def rhs(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """dx/dt at state ``x`` (9 states, :data:`STATE_NAMES`) and input ``u`` = (delta_e, Phi).

        Raises the force model's named errors (envelope, choking, non-finite) with the state in the message.
        """
        out, st = self.rhs_status(x, u)
        if st != OK:
            state = ", ".join(f"{n}={v:.6g}" for n, v in zip(STATE_NAMES, x, strict=True))
            raise_for_status(
                st, f"{self.kind} dynamics", {}, {c: f"at {state}, u={list(u)}" for c in range(1, 8)}
            )
        return out
