"""The AHV longitudinal controller of paper Section 4: angle-of-attack, pitch-rate and velocity loops.

* alpha loop (Eq. 34-40): nonsingular fast terminal surface on e_alpha; the virtual control q_c with the
  parameter-adaptive reaching gain l2_hat (Eq. 39-40), or, for the Fig. 2 comparison, the
  uncertainty-estimation law (Eq. 20-21) with a learning gain lambda_alpha;
* pitch-rate command filter (Eq. 55): q_cmd' = (q_c - q_cmd)/omega_q, q_cmd(0) = q_c(0);
* pitch-rate loop (Eq. 50-56): delta_e command with the uncertainty estimate d_q_hat (Eq. 53-54);
* velocity loop (Eq. 44-49): Phi command;
* control effectiveness relative to zero input (Eq. 43), on the rigid design model (Eq. 33) at eta = 0,
  nominal forces: four force evaluations per sample, at (delta_e, Phi), (0, Phi), (delta_e, 0), (0, 0).

The controller measures only V, alpha, q, h, theta, gamma and the actuator positions, never eta
(:mod:`ahv.control.interface`). It is sampled: one evaluation per integration step, outputs held over the
step, its integrator states advanced by forward Euler (a 1 kHz flight-control computer, choice).

Error units (model notes §13.8): the paper does not say whether its gains act on errors in radians or
degrees. ``error_scale`` multiplies the alpha and pitch-rate errors (1: radians, 180/pi: degrees); the laws
are evaluated in the scaled unit and converted back.
"""

from __future__ import annotations

import math
from enum import IntEnum

import numpy as np

from ahv._jit import kernel
from ahv.control.interface import R, Y
from ahv.control.smc import surface_rate, tsmc_control
from ahv.dynamics.eom import DP, design_forces_at
from ahv.errors import NONFINITE, OK
from ahv.table.kernels import DESIGN_CACHE_SIZE

CP = IntEnum(
    "CP",
    [
        "A_K1", "A_G1", "A_K2", "A_G2", "A_L1", "A_L2", "A_ETA", "A_LAM", "A_MU",
        "V_K1", "V_G1", "V_K2", "V_G2", "V_L1", "V_L2", "V_ETA", "V_LAM", "V_MU",
        "Q_K1", "Q_G1", "Q_K2", "Q_G2", "Q_L1", "Q_L2", "Q_ETA", "Q_LAM", "Q_MU",
        "OMEGA_Q", "ERROR_SCALE", "ALPHA_LAW_UE", "DE_SECANT_MIN", "PHI_SECANT_MIN",
    ],
    start=0,
)  # fmt: skip
"""Controller parameter layout: alpha, velocity and pitch gains (``GAIN_FIELDS`` order), then options."""
N_CP = len(CP)


class C(IntEnum):
    """Controller state layout."""

    I_V = 0  # integral of the velocity surface rate (Eq. 47)
    I_ALPHA = 1  # integral of the alpha surface rate (Eq. 37)
    I_Q = 2  # integral of the pitch-rate surface rate (Eq. 51)
    L2_HAT = 3  # adaptive reaching gain of the alpha loop (Eq. 40)
    D_HAT_ALPHA = 4  # uncertainty estimate of the alpha loop (UE variant, Eq. 20)
    D_HAT_Q = 5  # uncertainty estimate of the pitch loop (Eq. 54)
    Q_CMD = 6  # filtered pitch-rate command (Eq. 55)


N_C = len(C)
WORK_SHAPE = (4 + -(-DESIGN_CACHE_SIZE // 4), 4)
"""Shape of a controller's design-model work array: four rows of forces, then a design-lookup corner cache
(:func:`ahv.table.new_design_cache`) in rows of four."""


def new_work() -> np.ndarray:
    """A work array of :data:`WORK_SHAPE` for :func:`design_terms`, its corner cache empty."""
    return np.full(WORK_SHAPE, -1.0)


CHANNELS = ("q_c", "q_cmd", "sigma_V", "sigma_alpha", "sigma_q", "l2_hat_alpha", "d_hat_alpha", "d_hat_q")
"""Internal signals :func:`controller_kernel` saves into every result row, in order."""
CHANNEL_UNITS = ("rad/s", "rad/s", "m/s", "rad", "rad/s", "-", "rad/s", "-")
"""Units of :data:`CHANNELS`: SI; ``l2_hat_alpha`` and ``d_hat_q`` in the controller's error units."""


@kernel
def _guard(value, floor):
    """The value, pushed away from zero to at least ``floor`` (for the Eq. 43 secant slopes)."""
    if abs(value) >= floor:
        return value
    return floor if value >= 0.0 else -floor


@kernel
def design_terms(y, cp, design, work):
    """The design-model terms of the three loops at the measured state (Eq. (35), (43)-(45)).

    Evaluates the rigid design model (Eq. (33), eta = 0, nominal forces) at the four inputs of Eq. (43)
    (:func:`ahv.dynamics.eom.design_forces_at`) and forms the affine forms ``V' = F_V + G_V Phi`` (Eq. (44))
    and ``q' = F_q + G_q delta_e`` (Eq. (45)) and the alpha drift ``f_alpha`` (Eq. (35)). The secant slopes
    use the actuator positions pushed away from zero by ``cp[CP.DE_SECANT_MIN]`` / ``cp[CP.PHI_SECANT_MIN]``.

    Parameters
    ----------
    y : ndarray (N_Y,)
        Measurements (:class:`ahv.control.interface.Y`).
    cp : ndarray
        Controller parameters (:class:`CP`; the secant floors are read).
    design : ModelArrays
        The rigid design model (:class:`ahv.dynamics.eom.ModelArrays`).
    work : ndarray (4, 4) or :data:`WORK_SHAPE`
        Scratch: rows 0-3 the four rows of forces; the rows below them, when present, the design lookup's
        corner cache (:func:`new_work`), which keeps the cell's corners from sample to sample.

    Returns
    -------
    status : int
        ``OK`` or the force model's status (the other values are then meaningless).
    f_v, g_v : float
        F_V [m/s^2] and G_V [m/s^2 per unit Phi] of Eq. (44).
    f_q, g_q : float
        F_q [rad/s^2] and G_q [rad/s^2 per rad] of Eq. (45).
    f_alpha : float
        f_alpha [rad/s] of Eq. (35); ``-f_alpha`` is the design model's flight-path rate gamma'.
    """
    v, alpha, h = y[Y.V], y[Y.ALPHA], y[Y.H]
    de = _guard(y[Y.DELTA_E], cp[CP.DE_SECANT_MIN])
    ph = _guard(y[Y.PHI], cp[CP.PHI_SECANT_MIN])
    # rows (de, ph), (0, ph), (de, 0), (0, 0); y has the plant state's indices for V, alpha, q, h
    cache = work[4:].reshape(work[4:].size)  # empty for a (4, 4) work array: the lookup runs uncached
    st = design_forces_at(y, de, ph, design, work, cache)
    if st != OK:
        return st, 0.0, 0.0, 0.0, 0.0, 0.0
    dpd = design.dp
    m, iy, g = dpd[DP.M], dpd[DP.IY], dpd[DP.G]
    ca = math.cos(alpha)
    # g_V = (T cos a - D)/m and g_q = M/Iy in the four rows
    gv0, gv1 = (work[0, 3] * ca - work[0, 1]) / m, (work[1, 3] * ca - work[1, 1]) / m
    gv2, gv3 = (work[2, 3] * ca - work[2, 1]) / m, (work[3, 3] * ca - work[3, 1]) / m
    gq0, gq1, gq2, gq3 = work[0, 2] / iy, work[1, 2] / iy, work[2, 2] / iy, work[3, 2] / iy
    lift1, thrust1 = work[0, 0], work[0, 3]
    gamma = y[Y.GAMMA]
    g_v = (gv0 - gv2) / ph  # Eq. (43), relative to zero input
    f_v = -g * math.sin(gamma) + gv3 + (gv0 - gv1) / de * y[Y.DELTA_E]  # F_V of Eq. (44)
    g_q = (gq0 - gq1) / de
    f_q = gq3 + (gq0 - gq2) / ph * y[Y.PHI]  # F_q of Eq. (45)
    grav = g * math.sin(gamma) if dpd[DP.ALPHA_GRAVITY_PAPER] > 0.5 else g * math.cos(gamma)
    centripetal = v * math.cos(gamma) / (dpd[DP.R_E] + h)
    f_alpha = -(lift1 + thrust1 * math.sin(alpha)) / (m * v) + grav / v - centripetal  # Eq. (35)
    return OK, f_v, g_v, f_q, g_q, f_alpha


@kernel
def attitude_loops(y, a_c, a_c_dot, first, f_alpha, f_q, g_q, cp, c, cdot):
    """The angle-of-attack loop, the pitch-rate command filter and the pitch-rate loop (Eq. (34)-(40),
    (50)-(56)) for the alpha command ``a_c`` [rad] and its rate ``a_c_dot`` [rad/s].

    Sets ``c[C.Q_CMD] = q_c`` on the first sample (Eq. (55)) and writes the derivatives of the states
    ``I_ALPHA, L2_HAT, D_HAT_ALPHA, I_Q, D_HAT_Q, Q_CMD`` (:class:`C`) into ``cdot``.

    Returns
    -------
    q_c : float
        Virtual control of the alpha loop [rad/s] (Eq. (39), or Eq. (21) for the UE variant).
    de_c : float
        Elevator command [rad] (Eq. (56)); NaN when G_q vanishes.
    sig_a, sig_q : float
        The alpha and pitch-rate surfaces (Eq. (37), (51)) in the controller's error units.
    """
    alpha, q = y[Y.ALPHA], y[Y.Q]
    s = cp[CP.ERROR_SCALE]
    # alpha loop -> virtual control q_c (Eq. 36-40, or Eq. 20-21 for the UE variant)
    e_a = s * (alpha - a_c)
    sig_a = e_a + c[C.I_ALPHA]
    ue = cp[CP.ALPHA_LAW_UE] > 0.5
    l2_a = cp[CP.A_L2] if ue else c[C.L2_HAT]
    d_a = c[C.D_HAT_ALPHA] if ue else 0.0
    q_c = tsmc_control(s * f_alpha, 1.0, s * a_c_dot, e_a, sig_a, cp[CP.A_K1], cp[CP.A_G1], cp[CP.A_K2],
                       cp[CP.A_G2], cp[CP.A_L1], l2_a, cp[CP.A_ETA], d_a)  # fmt: skip
    q_c = q_c / s  # Eq. (39) is Eq. (19) with g = 1: q_c = -[f_alpha - alpha_c' + ...], back in rad/s
    if first:
        c[C.Q_CMD] = q_c
    q_cmd_dot = (q_c - c[C.Q_CMD]) / cp[CP.OMEGA_Q]
    # pitch-rate loop -> delta_e command (Eq. 50-56)
    e_q = s * (q - c[C.Q_CMD])
    sig_q = e_q + c[C.I_Q]
    de_c = tsmc_control(s * f_q, s * g_q, s * q_cmd_dot, e_q, sig_q, cp[CP.Q_K1], cp[CP.Q_G1], cp[CP.Q_K2],
                        cp[CP.Q_G2], cp[CP.Q_L1], cp[CP.Q_L2], cp[CP.Q_ETA], c[C.D_HAT_Q])  # fmt: skip
    cdot[C.I_ALPHA] = surface_rate(e_a, cp[CP.A_K1], cp[CP.A_G1], cp[CP.A_K2], cp[CP.A_G2])
    cdot[C.I_Q] = surface_rate(e_q, cp[CP.Q_K1], cp[CP.Q_G1], cp[CP.Q_K2], cp[CP.Q_G2])
    cdot[C.L2_HAT] = 0.0 if ue else cp[CP.A_MU] * abs(sig_a)  # Eq. (40)
    cdot[C.D_HAT_ALPHA] = cp[CP.A_LAM] * sig_a if ue else 0.0  # Eq. (20) in the alpha loop
    cdot[C.D_HAT_Q] = cp[CP.Q_LAM] * sig_q  # Eq. (54)
    cdot[C.Q_CMD] = q_cmd_dot
    return q_c, de_c, sig_a, sig_q


@kernel
def controller_kernel(t, y, r, first, cp, c, cdot, cmd, diag, design, work):
    """One sample of the Section 4 controller (the compiled-controller signature of
    :func:`ahv.control.compiled.controller_step`).

    Parameters
    ----------
    t : float
        Time [s] (unused: the laws are time-invariant).
    y : ndarray (N_Y,)
        Measured outputs (:class:`ahv.control.interface.Y`); V, alpha, q, h, theta, gamma and the actuator
        positions delta_e and Phi are read, never eta.
    r : ndarray (N_R,)
        Commands (:class:`ahv.control.interface.R`): V_cmd [m/s], alpha_cmd [rad] and their rates are read.
    first : bool
        First sample (initialises the Eq. 55 filter).
    cp : ndarray
        Controller parameters (:class:`CP`).
    c : ndarray (7,)
        Controller states (:class:`C`); ``c[C.Q_CMD]`` is set to q_c when ``first`` (Eq. 55).
    cdot : ndarray (7,)
        Receives the controller-state derivatives.
    cmd : ndarray (2,)
        Receives (delta_e_c [rad], Phi_c).
    diag : ndarray
        Receives the saved channels :data:`CHANNELS`.
    design : ModelArrays
        The rigid, nominal design model (:class:`ahv.dynamics.eom.ModelArrays`).
    work : ndarray (4, 4) or :data:`WORK_SHAPE`
        Scratch for the design-model forces (and its corner cache, :func:`design_terms`).

    Returns
    -------
    int
        ``OK``, a force-model status, or ``NONFINITE`` when a control effectiveness vanishes.
    """
    st, f_v, g_v, f_q, g_q, f_alpha = design_terms(y, cp, design, work)
    if st != OK:
        return st
    q_c, de_c, sig_a, sig_q = attitude_loops(y, r[R.ALPHA], r[R.ALPHA_DOT], first, f_alpha, f_q, g_q, cp, c,
                                             cdot)  # fmt: skip
    v_c, v_c_dot = r[R.V], r[R.V_DOT]
    v = y[Y.V]
    s = cp[CP.ERROR_SCALE]
    # velocity loop -> Phi command (Eq. 46-49)
    e_v = v - v_c
    sig_v = e_v + c[C.I_V]
    phi_c = tsmc_control(f_v, g_v, v_c_dot, e_v, sig_v, cp[CP.V_K1], cp[CP.V_G1], cp[CP.V_K2], cp[CP.V_G2],
                         cp[CP.V_L1], cp[CP.V_L2], cp[CP.V_ETA], 0.0)  # fmt: skip
    if not (math.isfinite(de_c) and math.isfinite(phi_c) and math.isfinite(q_c)):
        return NONFINITE
    cmd[0] = de_c
    cmd[1] = phi_c
    cdot[C.I_V] = surface_rate(e_v, cp[CP.V_K1], cp[CP.V_G1], cp[CP.V_K2], cp[CP.V_G2])
    # the saved channels (CHANNELS), the states before this sample's update
    diag[0], diag[1], diag[2], diag[3] = q_c, c[C.Q_CMD], sig_v, sig_a / s
    diag[4], diag[5], diag[6], diag[7] = sig_q / s, c[C.L2_HAT], c[C.D_HAT_ALPHA], c[C.D_HAT_Q]
    return OK
