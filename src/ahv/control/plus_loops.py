"""The kernel of ``ptsmc_plus``: the paper's sliding-mode loops with a saturation-aware velocity reference
and an altitude (flight-path) outer loop (beyond the paper; schema and parameters in
:mod:`ahv.control.ptsmc_plus`).

The paper's controller (:mod:`ahv.control.ahv_loops`) tracks a velocity step with the full Eq. (49) demand
from the first sample: the Phi command exceeds the throttle's limit for most of the transient and the
integral of the velocity surface winds up (paper Section 5, last paragraph, names both). This kernel keeps
the paper's loops -- the design-model terms (:func:`~ahv.control.ahv_loops.design_terms`, Eq. (35),
(43)-(45)), the alpha and pitch-rate loops (:func:`~ahv.control.ahv_loops.attitude_loops`, Eq. (34)-(40),
(50)-(56)) and the velocity law Eq. (49) -- and adds, per sample:

1. **Acceleration estimate.** A second-order observer of the velocity with the design model's affine form
   Eq. (44) as its model, ``V_hat' = F_V + G_V Phi + d_hat + 2 w (V - V_hat)``,
   ``d_hat' = w^2 (V - V_hat)`` (an extended-state observer; ``Phi`` the measured throttle position, ``w``
   the observer bandwidth), so that ``d_hat`` is the low-passed ``V'_measured - (F_V + G_V Phi)``: what the
   design model misses (the +-20 % perturbations of Eq. (59), the flexible trim, density). It starts from
   steady flight (``d_hat(0) = -(F_V + G_V Phi)`` at the first sample: V' = 0 at trim). The acceleration
   the throttle can give now is ``a_max = F_V + G_V phi_max + d_hat`` and, with the throttle closed,
   ``a_min = F_V + d_hat`` (Eq. (44) at Phi = phi_max and 0; ``phi_max`` the measured limit, which moves
   with the thermal-choking limit).
2. **Velocity reference.** ``V_ref`` follows ``V_cmd`` with the acceleration
   ``a_des = V_cmd' + (V_cmd - V_ref) / tau_v`` limited to ``[a_min + m, a_max - m]`` (``m`` the
   acceleration margin kept for the feedback), through a first-order jerk filter of time constant
   ``tau_j`` (the reference's acceleration ``A_ref`` is a state, clamped to the same limits every sample;
   ``tau_v = 4 tau_j`` is critically damped). The reference stays within ``lead_max`` of the measured V;
   at that distance it moves no faster than the estimated acceleration, so the error stops growing (the
   estimate's transient at the start, when the observer has not yet seen the throttle at its limit, and a
   thrust margin that shrinks faster than the estimate follows).
3. **Velocity loop.** Eq. (49) on ``e_V = V - V_ref`` with ``V_ref'`` as feed-forward and ``d_hat`` as the
   uncertainty compensation (the Eq. (21) form), its ``sig`` terms linear inside a boundary layer
   ``|x| < eps_V`` (:func:`ahv.control.smc.sig`: with the feed-forward the error becomes small enough for the
   infinite slope of ``sig^0.2`` and ``sig^0.5`` at zero, behind the throttle's second-order actuator, to
   sustain a 2 Hz limit cycle -- measured on fig3-plus without it: V 4e-4 m/s, Phi 3e-4, eta_a 3.6e-4 RMS
   from 40 s on); anti-windup: the surface integral of Eq. (47) stops while
   the Phi command is at or beyond ``[0, phi_max]`` and the integral pushes it further out.
4. **Altitude loop.** ``gamma_cmd = (h_cmd' - k_h (h - h_cmd)) / V`` limited to ``+-gamma_max``
   (``h' = V sin gamma``), then rate-limited to ``gamma_rate_max`` (a first-order filter of time constant
   ``tau_gamma`` whose rate is clipped: the flight path turns only through alpha, and at hypersonic speed
   the lift slope per unit mass and speed, ``Z_alpha = L_alpha / (m V)``, is small -- 0.074 1/s at the
   M 8 / 26 km trim, the rigid model linearised -- so a fast flight-path change needs degrees of alpha and
   saturates the elevator); the alpha command ``alpha_I - k_gamma (gamma - gamma_cmd)`` with the integral
   ``alpha_I' = -k_I (gamma - gamma_cmd)`` (it starts at the trim angle of attack and carries the angle the
   vehicle needs for level flight as V changes), clamped to ``[alpha_min, alpha_max]`` (anti-windup: the
   integral stops at the limits), then a first-order filter of time constant ``tau_alpha`` whose output and
   exact rate are the paper alpha loop's ``alpha_c`` and ``alpha_c'``. Without the altitude loop the alpha
   command is the scenario's (as in the paper).

The Phi command is not clipped: the saved ``phi_cmd`` is the law's demand, so ``phi_cmd - phi_limit`` shows
how well the reference keeps it inside the limit (the actuator clips the position).
"""

from __future__ import annotations

import math
from enum import IntEnum

from ahv._jit import kernel
from ahv.control.ahv_loops import CP, N_C, N_CP, C, attitude_loops, design_terms
from ahv.control.interface import R, Y
from ahv.control.smc import surface_rate, tsmc_control
from ahv.errors import NONFINITE, OK


class PP(IntEnum):
    """Parameters of the new loops, after the paper controller's :class:`~ahv.control.ahv_loops.CP`."""

    ALTITUDE_LOOP = N_CP  # 1: alpha command from the altitude loop, 0: the scenario's alpha command
    K_H = N_CP + 1  # altitude gain [1/s]
    GAMMA_MAX = N_CP + 2  # flight-path command limit [rad]
    K_GAMMA = N_CP + 3  # alpha per flight-path error [rad/rad]
    KI_GAMMA = N_CP + 4  # integral gain of the flight-path loop [1/s]
    ALPHA_MIN = N_CP + 5  # alpha command limits [rad]
    ALPHA_MAX = N_CP + 6
    TAU_ALPHA = N_CP + 7  # alpha command filter [s] (0: none)
    ACCEL_MARGIN = N_CP + 8  # acceleration kept for the feedback [m/s^2]
    TAU_V = N_CP + 9  # velocity reference time constant [s]
    TAU_J = N_CP + 10  # jerk filter of the reference's acceleration [s] (0: none)
    LEAD_MAX = N_CP + 11  # largest lag of V behind V_ref before the reference waits [m/s]
    OBS_OMEGA = N_CP + 12  # observer bandwidth [rad/s]
    GAMMA_RATE_MAX = N_CP + 13  # flight-path command rate limit [rad/s]
    TAU_GAMMA = N_CP + 14  # flight-path command filter [s]
    V_EPS = N_CP + 15  # boundary layer of the velocity law's sig terms [m/s]


N_PP = N_CP + len(PP)


class PC(IntEnum):
    """States of the new loops, after the paper controller's :class:`~ahv.control.ahv_loops.C`."""

    V_REF = N_C  # velocity reference [m/s]
    A_REF = N_C + 1  # its acceleration [m/s^2]
    V_HAT = N_C + 2  # observer's velocity [m/s]
    D_HAT_V = N_C + 3  # observer's acceleration correction [m/s^2]
    ALPHA_I = N_C + 4  # flight-path loop integral (the level-flight alpha) [rad]
    ALPHA_F = N_C + 5  # filtered alpha command [rad]
    GAMMA_F = N_C + 6  # rate-limited flight-path command [rad]


N_PC = N_C + len(PC)
CHANNELS = (
    "V_ref", "V_ref_dot", "a_max_est", "a_min_est", "d_hat_V", "gamma_cmd", "alpha_ref",
    "q_c", "q_cmd", "sigma_V", "sigma_alpha", "sigma_q", "l2_hat_alpha", "d_hat_q", "windup_V",
)  # fmt: skip
"""Internal signals :func:`plus_kernel` saves into every result row, in order (``windup_V``: 1 while the
velocity integral is frozen by the anti-windup)."""
CHANNEL_UNITS = (
    "m/s", "m/s^2", "m/s^2", "m/s^2", "m/s^2", "rad", "rad",
    "rad/s", "rad/s", "m/s", "rad", "rad/s", "-", "-", "-",
)  # fmt: skip


@kernel
def _clip(x, lo, hi):
    """``x`` limited to ``[lo, hi]``."""
    return lo if x < lo else (hi if x > hi else x)


@kernel
def plus_kernel(t, y, r, first, cp, c, cdot, cmd, diag, design, work):
    """One sample of ``ptsmc_plus`` (module docstring; the signature of
    :func:`ahv.control.compiled.controller_step`).

    ``cp`` has the layouts :class:`~ahv.control.ahv_loops.CP` then :class:`PP`; ``c`` and ``cdot``
    :class:`~ahv.control.ahv_loops.C` then :class:`PC`; ``diag`` receives :data:`CHANNELS`. On the first
    sample ``V_ref`` and ``V_hat`` are set to the measured V and ``d_hat`` to steady flight. Returns ``OK``,
    a force-model status, or ``NONFINITE``.
    """
    st, f_v, g_v, f_q, g_q, f_alpha = design_terms(y, cp, design, work)
    if st != OK:
        return st
    v, phi_max = y[Y.V], y[Y.PHI_MAX]
    if first:
        c[PC.V_REF] = v
        c[PC.V_HAT] = v
        c[PC.D_HAT_V] = -(f_v + g_v * y[Y.PHI])
    # 1. acceleration estimate (Eq. (44) corrected by the observer)
    d_v = c[PC.D_HAT_V]
    a_now = f_v + g_v * y[Y.PHI] + d_v
    a_max = f_v + g_v * phi_max + d_v
    a_min = f_v + d_v
    margin = cp[PP.ACCEL_MARGIN]
    a_hi, a_lo = a_max - margin, a_min + margin
    if a_hi < a_lo:  # a margin larger than half the throttle's authority: no room either way
        a_hi = a_lo = 0.5 * (a_max + a_min)
    w = cp[PP.OBS_OMEGA]
    e_o = v - c[PC.V_HAT]
    cdot[PC.V_HAT] = a_now + 2.0 * w * e_o
    cdot[PC.D_HAT_V] = w * w * e_o
    # 2. velocity reference, kept within lead_max of the vehicle
    lead = cp[PP.LEAD_MAX]
    c[PC.V_REF] = _clip(c[PC.V_REF], v - lead, v + lead)
    v_ref = c[PC.V_REF]
    a_des = _clip(r[R.V_DOT] + (r[R.V] - v_ref) / cp[PP.TAU_V], a_lo, a_hi)
    if cp[PP.TAU_J] > 0.0:
        c[PC.A_REF] = _clip(c[PC.A_REF], a_lo, a_hi)
        a_ref = c[PC.A_REF]
        cdot[PC.A_REF] = (a_des - a_ref) / cp[PP.TAU_J]
    else:
        a_ref = a_des
        cdot[PC.A_REF] = 0.0
    if v_ref - v >= lead:  # the vehicle lags by lead_max: the reference moves no faster than it
        a_ref = min(a_ref, a_now)
    elif v - v_ref >= lead:
        a_ref = max(a_ref, a_now)
    a_ref = _clip(a_ref, a_lo, a_hi)
    cdot[PC.V_REF] = a_ref
    # 3. velocity loop: Eq. (49) on the reference, d_hat as the uncertainty compensation, anti-windup
    e_v = v - v_ref
    sig_v = e_v + c[C.I_V]
    eps = cp[PP.V_EPS]
    phi_c = tsmc_control(f_v, g_v, a_ref, e_v, sig_v, cp[CP.V_K1], cp[CP.V_G1], cp[CP.V_K2], cp[CP.V_G2],
                         cp[CP.V_L1], cp[CP.V_L2], cp[CP.V_ETA], d_v, eps)  # fmt: skip
    rate_v = surface_rate(e_v, cp[CP.V_K1], cp[CP.V_G1], cp[CP.V_K2], cp[CP.V_G2], eps)
    windup = (phi_c >= phi_max and rate_v < 0.0) or (phi_c <= 0.0 and rate_v > 0.0)
    cdot[C.I_V] = 0.0 if windup else rate_v
    # 4. altitude loop -> alpha command
    if cp[PP.ALTITUDE_LOOP] > 0.5:
        g_max = cp[PP.GAMMA_MAX]
        gamma_raw = _clip((r[R.H_DOT] - cp[PP.K_H] * (y[Y.H] - r[R.H])) / v, -g_max, g_max)
        gamma_c = c[PC.GAMMA_F]
        g_rate = cp[PP.GAMMA_RATE_MAX]
        cdot[PC.GAMMA_F] = _clip((gamma_raw - gamma_c) / cp[PP.TAU_GAMMA], -g_rate, g_rate)
        e_g = y[Y.GAMMA] - gamma_c
        a_lim_lo, a_lim_hi = cp[PP.ALPHA_MIN], cp[PP.ALPHA_MAX]
        c[PC.ALPHA_I] = _clip(c[PC.ALPHA_I], a_lim_lo, a_lim_hi)
        alpha_raw = c[PC.ALPHA_I] - cp[PP.K_GAMMA] * e_g
        rate_i = -cp[PP.KI_GAMMA] * e_g
        held = (alpha_raw >= a_lim_hi and rate_i > 0.0) or (alpha_raw <= a_lim_lo and rate_i < 0.0)
        cdot[PC.ALPHA_I] = 0.0 if held else rate_i
        alpha_ref = _clip(alpha_raw, a_lim_lo, a_lim_hi)
        if cp[PP.TAU_ALPHA] > 0.0:
            a_c = c[PC.ALPHA_F]
            a_c_dot = (alpha_ref - a_c) / cp[PP.TAU_ALPHA]
        else:
            a_c, a_c_dot = alpha_ref, 0.0
        cdot[PC.ALPHA_F] = a_c_dot
    else:
        gamma_c = math.nan
        a_c, a_c_dot = r[R.ALPHA], r[R.ALPHA_DOT]
        cdot[PC.ALPHA_I] = 0.0
        cdot[PC.ALPHA_F] = 0.0
        cdot[PC.GAMMA_F] = 0.0
    q_c, de_c, sig_a, sig_q = attitude_loops(y, a_c, a_c_dot, first, f_alpha, f_q, g_q, cp, c, cdot)
    if not (math.isfinite(de_c) and math.isfinite(phi_c) and math.isfinite(q_c)):
        return NONFINITE
    cmd[0] = de_c
    cmd[1] = phi_c
    s = cp[CP.ERROR_SCALE]
    diag[0], diag[1], diag[2], diag[3], diag[4] = v_ref, a_ref, a_max, a_min, d_v
    diag[5], diag[6], diag[7], diag[8], diag[9] = gamma_c, a_c, q_c, c[C.Q_CMD], sig_v
    diag[10], diag[11], diag[12], diag[13] = sig_a / s, sig_q / s, c[C.L2_HAT], c[C.D_HAT_Q]
    diag[14] = 1.0 if windup else 0.0
    return OK
