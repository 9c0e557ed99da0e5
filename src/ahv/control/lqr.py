"""A baseline controller (``[controller] type = "lqr"``): LQR state feedback with integral action on the V and
alpha errors, designed on the rigid model linearised at the scenario's flight condition.

The usual answer to "better than what?" in this field is a linear design on the linearised model. Here:

* design model: the rigid model (paper Eq. (33)) at eta = 0 with nominal forces, trimmed at the scenario's
  flight condition (:func:`ahv.analysis.trim.trim`, within the run's elevator limits) and linearised there
  (:func:`ahv.analysis.linearize`); its states are taken as ``x = (V, alpha, q, gamma, h)`` with
  ``gamma = theta - alpha``; inputs ``u = (delta_e, Phi)``. The altitude must be in the design: without it
  the loop closed on V and alpha has a real unstable root, +0.0348, +0.0345 and +0.0335 1/s on the
  linearised rigid, weak and strong models at M 8 / 26 km (0.0340 to 0.0357 1/s at M 6.5 / 24 km and
  M 6 / 22 km; each within 1 %,
  tests/test_controllers.py::test_lqr_without_h_in_the_design_leaves_one_real_unstable_root), because
  holding V while the altitude drifts changes the density and the forces: without the h column of the
  linear model (the density gradient) the root is gone;
* augmented with the integrals of ``e_V = V - V_cmd`` and ``e_alpha = alpha - alpha_cmd``, the gain
  ``K = control.lqr(A_aug, B_aug, Q, R)``, designed for every run at its own trim: from M 6.5 / 24 km and
  M 6 / 22 km the gain a run uses equals an independent design at that trim (rtol 1e-6), differs from the
  M 8 / 26 km one by 3.0 % to 7.7 % (Frobenius norm), and fig3's commands are tracked (V within 0.1 m/s
  after 100 s, alpha within 0.1 deg over the last 10 s;
  tests/test_controllers.py::test_lqr_through_simulate_off_the_design_point_uses_the_gain_of_its_trim);
* law: ``u = u_trim - K [V - V_cmd, alpha - alpha_cmd, q, gamma, h - h_cmd, int e_V, int e_alpha]``, with
  ``u_trim`` the *plant's* trim inputs, so the run starts without a bump; the integrals start at zero. V and
  alpha are tracked without steady-state error (integral action), but slowly: the design's slowest
  closed-loop root is -0.0013 to -0.0018 1/s at those three conditions (in
  tests/test_controllers.py::test_lqr_without_h_in_the_design_leaves_one_real_unstable_root), and 0.03 to
  0.08 deg of alpha error remain after fig3's 100 s. The altitude is only held proportionally: an alpha
  command at fixed V has no level-flight equilibrium at the trim altitude, so the vehicle settles at the
  altitude where it has one;
* limits: the elevator command is clipped to the run's elevator position limits
  (``ControllerSetup.actuators``: the scenario's ``[actuators]``, by default paper Table 5's +-30 deg), as a
  flight computer sends it; the ``delta_e_unsat`` channel keeps the unclipped law. The Phi command is not
  clipped (the actuator clips it). On fig3 and fig4 the elevator command stays within 4.0 to 17.0 deg, so
  the clip never acts there (tests/test_controllers.py::test_lqr_runs_and_tracks);
* anti-windup: an integral stops integrating while the unclipped command of an actuator it drives is at or
  beyond that actuator's limit in the direction the integral pushes (the throttle's limit is the moving
  ``phi_max`` measurement, the elevator's the run's limits). With the elevator's lower limit raised to
  10 deg, a 1 deg alpha step at fixed V holds both integrals at zero while the command is below it, and
  overshoots by 0.19 deg, against 0.34 deg with Table 5's limits in the anti-windup
  (tests/test_controllers.py::test_lqr_takes_the_elevator_limits_from_the_scenario);
* it measures only rigid states (V, alpha, q, gamma, h), like the paper's controller.

Weights (Bryson's rule, ``Q_ii = 1 / (largest acceptable value)^2``; choice, settable in the scenario):
sized to the paper's commands (steps of 50 m/s and 1 deg): V error 10 m/s, alpha error 1 deg, q 5 deg/s,
gamma 2 deg, altitude error 3 km (the climb a 1 deg alpha step implies is of that size), integral of the V
error 30 m (10 m/s for 3 s), integral of the alpha error 1 deg s; delta_e 10 deg, Phi 0.3 (about half its
range). Smaller values (a tighter design: e.g. alpha 0.1 deg, delta_e 5 deg) saturate the elevator on the 1
deg step and the loop diverges nonlinearly (measured on fig3). No gain scheduling.
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import ClassVar, Literal

import numpy as np
from pydantic import Field

from ahv._jit import kernel
from ahv.control.interface import CompiledController, ControllerSetup, R, Y
from ahv.errors import NONFINITE, OK, ConfigError
from ahv.tomlfiles import StrictModel
from ahv.units import DEG

__all__ = ["CHANNELS", "KIND", "LQRConfig", "LQRController", "lqr_kernel"]

KIND = 1
"""Selector of this controller's kernel in :func:`ahv.control.compiled.controller_step`."""
N_X = 5
"""Design states (V, alpha, q, gamma, h)."""
N_I = 2
"""Integral states (int e_V, int e_alpha)."""
DESIGN_STATES = ("V", "alpha", "q", "gamma", "h")
CHANNELS = ("int_e_V", "int_e_alpha", "delta_e_unsat", "phi_unsat")
"""Saved channels: the two integrals and the unsaturated commands."""
CHANNEL_UNITS = ("m", "rad s", "rad", "-")
N_GAIN = N_X + N_I
"""Columns of the gain K (2 x N_GAIN, row-major in the parameter vector: the delta_e row, then Phi's)."""


class LP(IntEnum):
    """Layout of the LQR's parameter vector: K row-major from ``K_DE`` (delta_e row) and ``K_PHI`` (Phi
    row), the plant's trim inputs, the elevator's position limits."""

    K_DE = 0
    K_PHI = N_GAIN
    U_TRIM_DE = 2 * N_GAIN
    U_TRIM_PHI = 2 * N_GAIN + 1
    DE_MIN = 2 * N_GAIN + 2
    DE_MAX = 2 * N_GAIN + 3


N_CP = LP.DE_MAX + 1


class LQRConfig(StrictModel):
    """Weights of the LQR baseline, as the largest acceptable values (Bryson's rule; units in the names).

    The state weights are ``1 / value^2`` on (V error, alpha error, q, gamma, altitude error, integral of the
    V error, integral of the alpha error), the input weights ``1 / value^2`` on (delta_e, Phi).
    """

    type: Literal["lqr"] = "lqr"
    V_error_m_s: float = Field(10.0, gt=0.0)
    alpha_error_deg: float = Field(1.0, gt=0.0)
    q_deg_s: float = Field(5.0, gt=0.0)
    gamma_deg: float = Field(2.0, gt=0.0)
    altitude_error_m: float = Field(3000.0, gt=0.0)
    V_error_integral_m: float = Field(30.0, gt=0.0)
    alpha_error_integral_deg_s: float = Field(1.0, gt=0.0)
    delta_e_deg: float = Field(10.0, gt=0.0)
    phi: float = Field(0.3, gt=0.0)

    def weights(self) -> tuple[np.ndarray, np.ndarray]:
        """``(Q, R)`` of the augmented design, SI and radians."""
        q = [
            self.V_error_m_s, self.alpha_error_deg * DEG, self.q_deg_s * DEG, self.gamma_deg * DEG,
            self.altitude_error_m, self.V_error_integral_m, self.alpha_error_integral_deg_s * DEG,
        ]  # fmt: skip
        r = [self.delta_e_deg * DEG, self.phi]
        return np.diag(1.0 / np.square(q)), np.diag(1.0 / np.square(r))

    def build(self, setup: ControllerSetup | None = None) -> LQRController:
        """The controller of this configuration (designed when the simulation prepares it)."""
        return LQRController(self)


def design_matrices(setup: ControllerSetup) -> tuple[np.ndarray, np.ndarray]:
    """``(A, B)`` of the design states (V, alpha, q, gamma, h) from the rigid model linearised at its trim."""
    from ahv.analysis.linearize import linearize
    from ahv.analysis.trim import trim

    op = trim(setup.design, setup.trim.mach, setup.trim.altitude_m, actuators=setup.actuators)
    lin = linearize(setup.design, op)
    names = list(lin.state_names)
    keep = [names.index(s) for s in ("V", "alpha", "q", "theta", "h")]
    a = lin.A[np.ix_(keep, keep)]
    b = lin.B[keep, :]
    # theta -> gamma = theta - alpha: x_new = T x_old with T = I except row 3 = e_theta - e_alpha
    t = np.eye(N_X)
    t[3, 1] = -1.0
    return t @ a @ np.linalg.inv(t), t @ b


class LQRController(CompiledController):
    """The LQR baseline behind the compiled-controller interface (:mod:`ahv.control.interface`)."""

    kind: ClassVar[int] = KIND
    name: ClassVar[str] = "lqr"
    channels: ClassVar[tuple[str, ...]] = CHANNELS
    channel_units: ClassVar[tuple[str, ...]] = CHANNEL_UNITS

    def __init__(self, config: LQRConfig | None = None) -> None:
        self.config = config or LQRConfig()
        self.gain: np.ndarray | None = None

    def design(self, setup: ControllerSetup) -> np.ndarray:
        """The gain ``K`` (2 x 7) by ``control.lqr`` on the augmented rigid model (module docstring)."""
        import control

        a, b = design_matrices(setup)
        a_aug = np.zeros((N_X + N_I, N_X + N_I))
        a_aug[:N_X, :N_X] = a
        a_aug[N_X, 0] = 1.0  # d/dt int e_V = e_V
        a_aug[N_X + 1, 1] = 1.0  # d/dt int e_alpha = e_alpha
        b_aug = np.vstack([b, np.zeros((N_I, 2))])
        q, r = self.config.weights()
        try:
            k, _, _ = control.lqr(a_aug, b_aug, q, r)
        except Exception as exc:  # noqa: BLE001 - python-control raises several kinds for a bad design
            raise ConfigError(f"controller (lqr): no stabilising LQR gain for these weights: {exc}") from exc
        self.gain = np.asarray(k, dtype=np.float64)
        return self.gain

    def parameters(self, setup: ControllerSetup) -> np.ndarray:
        """Parameter vector: ``K`` row-major, the plant's trim inputs, the run's elevator position limits
        (``setup.actuators``, the scenario's ``[actuators]``)."""
        k = self.design(setup)
        cp = np.zeros(N_CP)
        cp[LP.K_DE : LP.U_TRIM_DE] = k.ravel()
        cp[LP.U_TRIM_DE], cp[LP.U_TRIM_PHI] = setup.trim.u
        cp[LP.DE_MIN], cp[LP.DE_MAX] = setup.actuators.delta_e_min, setup.actuators.delta_e_max
        return cp

    def initial_state(self, setup: ControllerSetup | None = None) -> np.ndarray:
        """The two integrals, zero."""
        return np.zeros(N_I)


@kernel
def lqr_kernel(t, y, r, first, cp, c, cdot, cmd, diag):
    """One sample of the LQR baseline (module docstring); the compiled-controller signature without the
    design model. Returns ``OK`` or ``NONFINITE``."""
    e = (y[Y.V] - r[R.V], y[Y.ALPHA] - r[R.ALPHA], y[Y.Q], y[Y.GAMMA], y[Y.H] - r[R.H], c[0], c[1])
    u_de = cp[LP.U_TRIM_DE]
    u_ph = cp[LP.U_TRIM_PHI]
    for j in range(N_X + N_I):
        u_de -= cp[LP.K_DE + j] * e[j]
        u_ph -= cp[LP.K_PHI + j] * e[j]
    if not (math.isfinite(u_de) and math.isfinite(u_ph)):
        return NONFINITE
    # the command clipped to the position limits, as a flight computer sends it (the actuator clips alike);
    # delta_e_unsat keeps the unclipped value
    cmd[0] = min(max(u_de, cp[LP.DE_MIN]), cp[LP.DE_MAX])
    cmd[1] = u_ph
    high_ph, low_ph = u_ph >= y[Y.PHI_MAX], u_ph <= 0.0
    high_de, low_de = u_de >= cp[LP.DE_MAX], u_de <= cp[LP.DE_MIN]
    for i in range(N_I):
        rate = e[i]  # d/dt int e_i = e_i
        push_ph = -cp[LP.K_PHI + N_X + i] * rate  # the integral's effect on the Phi command
        push_de = -cp[LP.K_DE + N_X + i] * rate
        wind = (high_ph and push_ph > 0.0) or (low_ph and push_ph < 0.0)
        wind = wind or (high_de and push_de > 0.0) or (low_de and push_de < 0.0)
        cdot[i] = 0.0 if wind else rate
    diag[0], diag[1], diag[2], diag[3] = c[0], c[1], u_de, u_ph
    return OK
