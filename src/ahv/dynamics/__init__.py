"""Rigid, weak- and strong-coupling dynamics of the flexible AHV (paper Eq. 1, 2-4, 33) and actuators (Eq. 5).

:class:`DynamicModel` binds a vehicle, a force source (direct first-principles kernel or the 7-D table) and
the EOM reading options to the compiled right-hand side :func:`ahv.dynamics.eom.rhs_kernel`.
"""

from __future__ import annotations

import math
from dataclasses import astuple, dataclass

import numpy as np

from ahv._jit import plain
from ahv.dynamics.eom import (
    INPUT_NAMES,
    INPUT_UNITS,
    MODEL_STATES,
    N_STATES,
    STATE_NAMES,
    STATE_UNITS,
    DynamicsOptions,
    Model,
    ModelArrays,
    S,
    pack_dynamics,
    rhs_kernel,
)
from ahv.errors import OK, ConfigError, raise_for_status
from ahv.table.kernels import new_corner_cache

__all__ = [
    "INPUT_NAMES",
    "INPUT_UNITS",
    "STATE_NAMES",
    "STATE_UNITS",
    "DynamicModel",
    "DynamicsOptions",
    "Model",
    "ModelArrays",
    "PlantFactors",
    "S",
]


@dataclass(frozen=True)
class PlantFactors:
    """An off-nominal plant (Monte Carlo dispersions): scale factors on m, I_y and the free-stream density.

    ``density`` scales the density at fixed temperature and Mach number: every pressure and mass flow of
    the inviscid force model scales with it, so it multiplies all six force outputs. Each in [0.5, 1.5].
    """

    mass: float = 1.0
    inertia: float = 1.0
    density: float = 1.0

    def __post_init__(self) -> None:
        for name, value in zip(("mass", "inertia", "density"), astuple(self), strict=True):
            if not (math.isfinite(value) and 0.5 <= value <= 1.5):
                raise ConfigError(f"PlantFactors.{name}={value!r} must be in [0.5, 1.5]")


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
    factors : PlantFactors, optional
        Off-nominal mass, inertia and density (default: nominal).
    """

    def __init__(
        self,
        kind="rigid",
        force_model=None,
        options=None,
        table=None,
        perturbation=(1.0, 1.0, 1.0),
        factors: PlantFactors | None = None,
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
        self.factors = factors or PlantFactors()
        self.fp = self.force_model.params
        self.dp = pack_dynamics(
            self.force_model.vehicle,
            self.options,
            "table" if table is not None else "direct",
            self.perturbation,
            density_factor=self.factors.density,
            mass_factor=self.factors.mass,
            inertia_factor=self.factors.inertia,
        )
        self.dp.setflags(write=False)  # only ahv.dynamics writes it, here
        forces = table.kernel_arrays if table is not None else self.force_model.arrays
        self.arrays = ModelArrays(int(self.model), self.dp, forces)
        """The model as compiled code takes it (:class:`~ahv.dynamics.eom.ModelArrays`)."""
        self.state_names = MODEL_STATES[self.model]
        self.input_names = INPUT_NAMES
        vehicle = self.force_model.vehicle
        if self.model == Model.STRONG and not vehicle.calibration.is_default:
            self._warn_limits(vehicle)

    def with_parameters(self, changes: dict) -> DynamicModel:
        """A copy whose dynamics parameters (layout :class:`~ahv.dynamics.eom.DP`) have ``changes``
        (``{DP.LAMBDA_F: 0.0, ...}``): for model cross-checks such as the strong model without inertial
        coupling; the only way to change them after construction."""
        import copy

        dp = self.dp.copy()
        for index, value in changes.items():
            dp[int(index)] = float(value)
        dp.setflags(write=False)
        new = copy.copy(self)
        new.dp = dp
        new.arrays = self.arrays._replace(dp=dp)
        return new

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
        """(dx/dt, status) without raising; ``x`` has the full 9-state layout.

        A table's lookups go through a corner cache (the one compiled variant of the lookup the closed loop
        uses too, so a first run compiles it once)."""
        out = np.zeros(N_STATES)
        x, u = np.asarray(x, float), np.asarray(u, float)
        st = rhs_kernel(self._plain_arrays(), x, u, out, new_corner_cache())
        return out, st

    def _plain_arrays(self) -> tuple:
        """``ahv._jit.plain(self.arrays)``, kept while ``arrays`` is the same object (the argument a kernel
        called from Python per state takes: a trim or a linearisation evaluates thousands)."""
        cached = self.__dict__.get("_plain")
        if cached is None or cached[0] is not self.arrays:
            cached = (self.arrays, plain(self.arrays))
            self.__dict__["_plain"] = cached
        return cached[1]

    def forces(self, altitude_m, velocity_m_s, alpha, eta_f=0.0, eta_a=0.0, delta_e=0.0, phi=0.0):
        """The nominal forces (:class:`~ahv.forces.model.Forces`) from this model's own source: the table's
        lookup or the direct model (no Eq. (59) or density factors)."""
        source = self.table.lookup if self.table is not None else self.force_model.evaluate
        return source(altitude_m, velocity_m_s, alpha, eta_f, eta_a, delta_e, phi)

    def phi_choke(self, altitude_m, velocity_m_s, alpha, eta_f=0.0) -> float:
        """The thermal-choking limit Phi_choke from this model's own source (the table's interpolated limit,
        which its lookup refuses at, or the direct model's)."""
        source = self.table if self.table is not None else self.force_model
        return source.phi_choke(altitude_m, velocity_m_s, alpha, eta_f)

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

    def to_nlsys(self, trim=None, *, actuators: bool = False, name: str | None = None):
        """The plant as a python-control ``NonlinearIOSystem`` (``control.nlsys``) with named signals.

        Parameters
        ----------
        trim : OperatingPoint, optional
            A trim of this model (:func:`ahv.analysis.trim.trim`); kept on the system as ``sys.trim`` (and,
            with ``actuators``, the actuator states of its inputs), for ``x0``/``u0`` of the python-control
            functions. The dynamics do not depend on it.
        actuators : bool
            Include the second-order, rate- and position-limited actuators of paper Eq. (5) (Table 5):
            four more states (``delta_e``, ``delta_e_dot``, ``phi``, ``phi_dot``), and the inputs become the
            commands ``delta_e_cmd`` [rad], ``phi_cmd`` [-].
        name : str, optional
            System name (default ``"ahv_<kind>"``).

        Returns
        -------
        control.NonlinearIOSystem
            States: this model's :attr:`state_names` (5 rigid, 9 flexible; SI, radians) [+ actuators];
            inputs ``delta_e`` [rad], ``phi`` [-] (or the commands); outputs: the states. Works with
            ``control.input_output_response``, ``control.find_operating_point`` (``find_eqpt``),
            ``control.linearize`` and ``control.interconnect``. The update function raises the force model's
            named errors (:mod:`ahv.errors`) outside the envelope.

        Examples
        --------
        >>> sys = DynamicModel("rigid").to_nlsys()
        >>> sys.ninputs, sys.nstates, sys.input_labels
        (2, 5, ['delta_e', 'phi'])
        """
        import control

        from ahv.dynamics.actuators import ACTUATOR_STATE_NAMES, ActuatorParams, actuator_rhs_kernel

        names = tuple(self.state_names)
        index = np.array([STATE_NAMES.index(s) for s in names])
        n = len(names)
        ap = ActuatorParams().to_array()

        def update(t, x, u, params):
            full = np.zeros(N_STATES)
            full[index] = x[:n]
            if not actuators:
                return self.rhs(full, u)[index]
            x = np.asarray(x, dtype=float)
            dx = np.empty(n + 4)
            dx[:n] = self.rhs(full, x[[n, n + 2]])[index]  # the plant sees the actuator positions
            actuator_rhs_kernel(x, np.asarray(u, dtype=float), ap, dx, n)  # states and rates at x[n:n + 4]
            return dx

        states = list(names) + (list(ACTUATOR_STATE_NAMES) if actuators else [])
        inputs = ["delta_e_cmd", "phi_cmd"] if actuators else list(INPUT_NAMES)
        sys = control.nlsys(
            update, None, states=states, inputs=inputs, outputs=states, name=name or f"ahv_{self.kind}"
        )
        sys.trim = trim
        return sys
