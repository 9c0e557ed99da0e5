"""The composed closed loop: plant (rigid | weak | strong) + actuators + sampled controller, fixed-step RK4.

One compiled kernel, :func:`run_kernel`, integrates

    z = [x (9 plant states), xa (4 actuator states)]

by classical RK4 at step ``dt`` with the controller (:func:`ahv.control.ahv_loops.controller_kernel`)
sampled at every step and held over it (its own states advance by forward Euler), the disturbances of
paper Eq. (57)-(58) added to alpha-dot and q-dot, and the Eq. (59) perturbations inside the plant's
dynamics parameters. Every ``save_every`` steps it writes one row of :data:`CHANNELS`. It stops early with a
status on a non-finite state or when the force model or table rejects a state (envelope exit) and reports how
many rows it wrote, so the partial result is kept.

Everything is passed as arrays and the RHS is one statically known function, so numba's cache serves every
model and force source without recompilation (ARCHITECTURE.md §3).

Everything called once per step or stage allocates nothing and compiles without numba's runtime (no
reference counting; :mod:`ahv._jit` explains why); :func:`run_kernel` allocates the work arrays they take,
which outlive every call.
"""

from __future__ import annotations

import math

import numpy as np

from ahv._jit import kernel
from ahv.control.ahv_loops import CONTROLLER_DIAG, N_C, C, controller_kernel
from ahv.dynamics.actuators import actuator_rhs_kernel
from ahv.dynamics.eom import N_STATES, S, forces_at, rhs_kernel
from ahv.errors import DIVERGED, NONFINITE, OK
from ahv.table.kernels import CORNER_CACHE_SIZE

CHANNELS = (
    "V", "alpha", "q", "h", "theta", "eta_f", "eta_f_dot", "eta_a", "eta_a_dot",
    "delta_e", "delta_e_dot", "phi", "phi_dot",
    "V_cmd", "alpha_cmd", "q_c", "q_cmd", "delta_e_cmd", "phi_cmd",
    "sigma_V", "sigma_alpha", "sigma_q", "l2_hat_alpha", "d_hat_alpha", "d_hat_q",
    "lift", "drag", "thrust", "moment",
)  # fmt: skip
"""Saved channels (SI, radians), in column order."""
CHANNEL_UNITS = (
    "m/s", "rad", "rad/s", "m", "rad", "-", "1/s", "-", "1/s",
    "rad", "rad/s", "-", "1/s",
    "m/s", "rad", "rad/s", "rad/s", "rad", "-",
    "m/s", "rad", "rad/s", "-", "rad/s", "-",
    "N/m", "N/m", "N/m", "N m/m",
)  # fmt: skip
N_Z = N_STATES + 4
DIVERGENCE_BOUNDS = (0.5, 8.0 * math.pi / 180.0, 1.0, 30.0)
"""A run has diverged when V leaves (1 -+ 0.5) V0, alpha leaves alpha0 +- 8 deg, |q| > 1 rad/s or |eta| > 30
(choice: far outside any tracking transient of the paper's commands -- fig3 moves alpha by 1 deg and eta by
~3.5 -- and reached before a runaway pitch-up unstarts the engine)."""
N_CHANNELS = len(CHANNELS)
_NDIAG = len(CONTROLLER_DIAG)

# command profile rows: (kind 0 step / 1 ramp, t0, t1, delta)


@kernel
def command_at(t, base, profile):
    """Value and rate of a command: ``base`` plus steps and ramps (rows of ``profile``)."""
    value = base
    rate = 0.0
    for i in range(profile.shape[0]):
        kind, t0, t1, delta = profile[i, 0], profile[i, 1], profile[i, 2], profile[i, 3]
        if kind < 0.5:
            if t >= t0:
                value += delta
        elif t >= t1:
            value += delta
        elif t > t0:
            value += delta * (t - t0) / (t1 - t0)
            rate += delta / (t1 - t0)
    return value, rate


@kernel(inline=True)
def _derivative(model, z, cmd, t, fp, dp, ap, dist, ts, tst, tn, td, tc, dz, u, cache=None):
    """dz/dt of plant + actuators for held actuator commands ``cmd``; returns the plant status.

    ``u`` (2,): scratch for the plant input; ``cache``: an optional table corner cache. The plant reads
    ``z[:9]`` and the actuators ``z[9:13]`` in place: slicing per stage costs more than the arithmetic.
    """
    u[0] = z[N_STATES]
    u[1] = z[N_STATES + 2]
    st = rhs_kernel(model, z, u, fp, dp, ts, tst, tn, td, tc, dz, cache)
    if st != OK:
        return st
    if dist[0] > 0.5:  # paper Eq. (57)-(58): additive on alpha-dot [rad/s] and q-dot [rad/s^2]
        dz[S.ALPHA] += dist[1] * math.sin(dist[2] * t + dist[5])
        dz[S.Q] += dist[3] * math.sin(dist[4] * t + dist[6])
    actuator_rhs_kernel(z, cmd, ap, dz, N_STATES)
    return OK


@kernel
def rk4_step(model, z, cmd, t, dt, fp, dp, ap, dist, ts, tst, tn, td, tc, acc, k, zt, u, cache=None):
    """One classical RK4 step of plant + actuators with the actuator commands ``cmd`` held; updates ``z``.

    ``acc``, ``k`` and ``zt`` are work arrays of length N_Z, ``u`` a (2,) scratch array, ``cache`` an
    optional table corner cache. Returns the first non-OK plant status (``z`` is then left unchanged).
    Allocates nothing.
    """
    # one loop over the stages, so the inlined right-hand side is compiled once, not four times; ``acc``
    # sums k1 + 2 k2 + 2 k3 + k4 in the order the closed formula evaluates it
    for i in range(N_Z):
        zt[i] = z[i]
        acc[i] = 0.0
    for stage in range(4):
        tk = t if stage == 0 else (t + dt if stage == 3 else t + 0.5 * dt)
        st = _derivative(model, zt, cmd, tk, fp, dp, ap, dist, ts, tst, tn, td, tc, k, u, cache)
        if st != OK:
            return st
        weight = 1.0 if stage == 0 or stage == 3 else 2.0
        h = 0.5 * dt if stage < 2 else dt
        for i in range(N_Z):
            acc[i] += weight * k[i]
            zt[i] = z[i] + h * k[i]
    for i in range(N_Z):
        z[i] += dt / 6.0 * acc[i]
    return OK


@kernel(allocates=True)  # it allocates the work arrays every per-step kernel takes
def run_kernel(
    model, z0, c0, n_steps, dt, save_every, v_base, v_profile, a_base, a_profile, tau_pre,
    cp, fp, dp, dpd, ap, dist, ts, tst, tn, td, tc, dts, dtst, dtn, dtd, dtc, out,
):  # fmt: skip
    """Integrate the closed loop for ``n_steps`` steps of ``dt``; write rows of :data:`CHANNELS` into ``out``.

    Parameters
    ----------
    model : int
        Plant model (0 rigid, 1 weak, 2 strong).
    z0 : ndarray (13,)
        Initial plant and actuator states.
    c0 : ndarray (7,)
        Initial controller states (:class:`ahv.control.ahv_loops.C`).
    n_steps, save_every : int
        Number of RK4 steps; save every ``save_every`` steps (row 0 is the initial state).
    dt : float
        Step [s].
    v_base, a_base : float
        Trim velocity [m/s] and angle of attack [rad] the command profiles add to.
    v_profile, a_profile : ndarray (n, 4)
        Command segments (kind, t0, t1, delta).
    tau_pre : float
        First-order command prefilter time constant [s]; 0 passes the raw profile.
    cp, fp, dp, dpd, ap : ndarray
        Controller, force, plant-dynamics, design-model-dynamics and actuator parameters.
    dist : ndarray (7,)
        (enabled, alpha amplitude [rad/s], alpha omega [rad/s], q amplitude [rad/s^2], q omega [rad/s],
        alpha phase [rad], q phase [rad]).
    ts, tst, tn, td, tc : ndarray
        The plant's force-table arrays (empty for the direct source).
    dts, dtst, dtn, dtd, dtc : ndarray
        The design model's force-table arrays: the plant table's eta = 0 slice
        (:meth:`ahv.table.ForceTable.rigid_slice`; 32 instead of 128 corners per lookup), or empty.
    out : ndarray (n_rows, N_CHANNELS)
        Receives the saved rows.

    Returns
    -------
    rows : int
        Rows written (all of them unless the run stopped early).
    status : int
        ``OK`` or the status that stopped the run.
    step : int
        Index of the step at which it stopped (``n_steps`` when complete).
    """
    z = z0.copy()
    c = c0.copy()
    k1 = np.empty(N_Z)
    k2 = np.empty(N_Z)
    zt = np.empty(N_Z)
    u = np.empty(2)
    cwork = np.empty((4, 4))
    cache = np.full(CORNER_CACHE_SIZE, -1.0)  # the plant's table cell, reused from stage to stage
    cdot = np.zeros(N_C)
    cmd = np.zeros(2)
    diag = np.zeros(_NDIAG)
    no_diag = np.empty(0)  # the direct force model's diagnostics: none
    vf, vf_dot = command_at(0.0, v_base, v_profile)
    af, af_dot = command_at(0.0, a_base, a_profile)
    decay = math.exp(-dt / tau_pre) if tau_pre > 0.0 else 0.0
    rows = 0
    for step in range(n_steps + 1):
        t = step * dt
        v_raw, v_raw_dot = command_at(t, v_base, v_profile)
        a_raw, a_raw_dot = command_at(t, a_base, a_profile)
        if tau_pre > 0.0:  # exact discretisation of y' = (r - y)/tau for r held over the step
            if step > 0:
                vf = v_raw + (vf - v_raw) * decay
                af = a_raw + (af - a_raw) * decay
            vf_dot = (v_raw - vf) / tau_pre
            af_dot = (a_raw - af) / tau_pre
        else:
            vf, vf_dot, af, af_dot = v_raw, v_raw_dot, a_raw, a_raw_dot
        for i in range(N_Z):
            if not math.isfinite(z[i]):
                return rows, NONFINITE, step
        if (
            abs(z[S.V] - z0[S.V]) > DIVERGENCE_BOUNDS[0] * z0[S.V]
            or abs(z[S.ALPHA] - z0[S.ALPHA]) > DIVERGENCE_BOUNDS[1]
            or abs(z[S.Q]) > DIVERGENCE_BOUNDS[2]
            or abs(z[S.ETA_F]) > DIVERGENCE_BOUNDS[3]
            or abs(z[S.ETA_A]) > DIVERGENCE_BOUNDS[3]
        ):
            return rows, DIVERGED, step
        st = controller_kernel(z[:N_STATES], z[N_STATES:], c, vf, vf_dot, af, af_dot, step == 0, cp, fp, dpd,
                               dts, dtst, dtn, dtd, dtc, cdot, cmd, diag, cwork)  # fmt: skip
        if st != OK:
            return rows, st, step
        if step % save_every == 0:
            u[0] = z[N_STATES]
            u[1] = z[N_STATES + 2]
            lift, drag, mom, thrust, _, _, st = forces_at(
                z[:N_STATES], u, fp, dp, ts, tst, tn, td, tc, no_diag, cache
            )
            if st != OK:
                return rows, st, step
            row = out[rows]
            for i in range(N_Z):
                row[i] = z[i]
            actuator_rhs_kernel(z[N_STATES:], cmd, ap, k1[N_STATES:])  # rates the positions actually move at
            row[10] = k1[N_STATES]
            row[12] = k1[N_STATES + 2]
            row[13], row[14], row[15], row[16] = vf, af, diag[0], c[C.Q_CMD]
            row[17], row[18] = cmd[0], cmd[1]
            row[19], row[20], row[21] = diag[1], diag[2], diag[3]
            row[22], row[23], row[24] = c[C.L2_HAT], c[C.D_HAT_ALPHA], c[C.D_HAT_Q]
            row[25], row[26], row[27], row[28] = lift, drag, thrust, mom
            rows += 1
        if step == n_steps:
            break
        st = rk4_step(model, z, cmd, t, dt, fp, dp, ap, dist, ts, tst, tn, td, tc, k1, k2, zt, u, cache)
        if st != OK:
            return rows, st, step
        # project the actuator positions onto their limits (RK4 can step a hair past a stop)
        z[N_STATES] = min(max(z[N_STATES], ap[2]), ap[3])
        z[N_STATES + 2] = min(max(z[N_STATES + 2], ap[7]), ap[8])
        for i in range(N_C):
            c[i] += dt * cdot[i]
    return rows, OK, n_steps
