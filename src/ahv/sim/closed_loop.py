"""The composed closed loop: plant (rigid | weak | strong) + actuators + sampled controller, fixed-step RK4.

One compiled loop, :func:`run_steps`, integrates

    z = [x (9 plant states), xa (4 actuator states)]

by classical RK4 at step ``dt`` with the actuator commands held over each step, the disturbances of paper
Eq. (57)-(58) added to alpha-dot and q-dot, and the Eq. (59) perturbations inside the plant's dynamics
parameters. At every controller sample it builds the measurements ``y`` and commands ``r`` of the controller
interface (:mod:`ahv.control.interface`) and either

* calls a built-in compiled controller (:func:`ahv.control.compiled.controller_step`, its ``kind`` >= 0):
  plant and controller fused in one kernel, the controller's internal states advanced by forward Euler; or
* returns to its caller (``kind`` = :data:`EXTERNAL`, status :data:`AWAIT`) with ``y`` and ``r`` filled, so
  that a plain-Python controller computes the commands, and is called again with ``resume=True`` to go on to
  the next sample.

Every ``save_every`` steps it writes one row: the plant's :data:`BASE_CHANNELS`, then the controller's own
channels (its ``diag`` values). It stops early with a status on a non-finite state, a divergence, or when the
force model or table rejects a state (envelope exit), and reports how many rows it wrote, so the partial
result is kept.

Everything is passed as arrays and the RHS is one statically known function, so numba's cache serves every
model, force source and built-in controller without recompilation (one kernel per process). Everything
called once per step or stage allocates nothing and compiles without numba's runtime (:mod:`ahv._jit`); the
caller allocates the work arrays once (:class:`Workspace`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ahv._jit import kernel
from ahv.control.ahv_loops import new_work
from ahv.control.compiled import controller_step
from ahv.control.interface import N_R, N_Y, R, Y
from ahv.dynamics.actuators import N_AP, actuator_rhs_kernel
from ahv.dynamics.eom import N_STATES, S, choke_limit_at, forces_at, rhs_kernel
from ahv.errors import DIVERGED, NONFINITE, OK
from ahv.table.kernels import new_corner_cache

BASE_CHANNELS = (
    "V", "alpha", "q", "h", "theta", "eta_f", "eta_f_dot", "eta_a", "eta_a_dot",
    "delta_e", "delta_e_dot", "phi", "phi_dot",
    "V_cmd", "alpha_cmd", "h_cmd", "delta_e_cmd", "phi_cmd", "phi_limit", "phi_limit_est",
    "lift", "drag", "thrust", "moment",
)  # fmt: skip
"""Channels every run saves (SI, radians), in column order; the controller's channels follow. ``phi_limit``
is the throttle's true upper stop (the plant's), ``phi_limit_est`` the ``phi_max`` the controller measured
(:func:`throttle_limit` on the design model)."""
BASE_CHANNEL_UNITS = (
    "m/s", "rad", "rad/s", "m", "rad", "-", "1/s", "-", "1/s",
    "rad", "rad/s", "-", "1/s",
    "m/s", "rad", "m", "rad", "-", "-", "-",
    "N/m", "N/m", "N/m", "N m/m",
)  # fmt: skip
N_BASE = len(BASE_CHANNELS)
N_Z = N_STATES + 4
DIVERGENCE_BOUNDS = (0.5, 8.0 * math.pi / 180.0, 1.0, 30.0)
"""A run has diverged when V leaves (1 -+ 0.5) V0, alpha leaves alpha0 +- 8 deg, |q| > 1 rad/s or |eta| > 30
(choice: far outside any tracking transient of the paper's commands -- fig3 moves alpha by 1 deg and eta by
~3.5 -- and reached before a runaway pitch-up unstarts the engine)."""
THROTTLE_LIMIT_PERIOD_S = 0.01
"""Interval [s] at which :func:`run_steps` re-evaluates the throttle's choking limit (held in between).
Choice: the limit follows h, M, alpha and eta_f, which change by far less than the 2 % margin in 10 ms
(fig3 from M 6 / 24 km: ~6e-4 per second); at every step it cost ~4 % of a tabulated step."""
EXTERNAL = -1
"""Controller ``kind`` of a controller outside the kernel (plain Python)."""
AWAIT = -2
"""Status of :func:`run_steps` stopping at a sample of an :data:`EXTERNAL` controller (not an error)."""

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


@kernel(inline=True)
def throttle_limit(h, v, alpha, eta_f, fp, dp, ap, ts, tst, tn, tc):
    """The throttle's upper position limit at (h, V, alpha, eta_f): ``min(phi_max, (1 - margin) Phi_choke)``.

    Paper Table 5's "throttle thermally choked limitation" (:mod:`ahv.dynamics.actuators`): the constant
    ``ap[8]`` = 0.55, lowered to the combustor's choking limit from a model's force source less the
    margin ``ap[11]`` when ``ap[10]`` is set, never below the lower limit ``ap[7]``. Where the source has
    no limit (never chokes: inf; a table without one, schema 1; a state it rejects for another reason,
    which then stops the run at the force evaluation), the constant.

    :func:`run_steps` evaluates it twice: on the plant at its true state (the actuator's stop), and on the
    controller's design model at the measured states with eta_f = 0 (the ``phi_max`` measurement: what a
    flight computer can compute, since eta is not measured and the plant's true forces are unknown to it).
    """
    hi = ap[8]
    if ap[10] > 0.5:
        pc, st = choke_limit_at(h, v, alpha, eta_f, fp, dp, ts, tst, tn, tc)
        if st == OK and math.isfinite(pc):
            hi = min(hi, max((1.0 - ap[11]) * pc, ap[7]))
    return hi


@kernel(inline=True)
def _inputs(step, dt, z, pre, decay, bases, v_prof, a_prof, h_prof, tau_pre, phi_limit, flex, y, r):
    """Measurements ``y`` and commands ``r`` at ``step`` (the prefilter state ``pre`` advances one step)."""
    t = step * dt
    v_raw, v_raw_dot = command_at(t, bases[0], v_prof)
    a_raw, a_raw_dot = command_at(t, bases[1], a_prof)
    h_raw, h_raw_dot = command_at(t, bases[2], h_prof)
    if tau_pre > 0.0:  # exact discretisation of y' = (r - y)/tau for r held over the step
        if step > 0:
            pre[0] = v_raw + (pre[0] - v_raw) * decay
            pre[1] = a_raw + (pre[1] - a_raw) * decay
            pre[2] = h_raw + (pre[2] - h_raw) * decay
        r[R.V], r[R.V_DOT] = pre[0], (v_raw - pre[0]) / tau_pre
        r[R.ALPHA], r[R.ALPHA_DOT] = pre[1], (a_raw - pre[1]) / tau_pre
        r[R.H], r[R.H_DOT] = pre[2], (h_raw - pre[2]) / tau_pre
    else:
        r[R.V], r[R.V_DOT], r[R.ALPHA], r[R.ALPHA_DOT] = v_raw, v_raw_dot, a_raw, a_raw_dot
        r[R.H], r[R.H_DOT] = h_raw, h_raw_dot
    for i in range(5):  # V, alpha, q, h, theta: the plant-state indices
        y[i] = z[i]
    y[Y.GAMMA] = z[S.THETA] - z[S.ALPHA]
    y[Y.DELTA_E] = z[N_STATES]
    y[Y.PHI] = z[N_STATES + 2]
    y[Y.PHI_MAX] = phi_limit
    for i in range(4):  # the flexible states only for a controller that measures them
        y[Y.ETA_F + i] = z[S.ETA_F + i] if flex else np.nan


@kernel
def run_steps(
    model, kind, period, resume, z, c, pre, rows, step0, n_steps, dt, save_every, z_init,
    bases, v_prof, a_prof, h_prof, tau_pre,
    cp, fp, dp, dpd, ap, dist, flex,
    ts, tst, tn, td, tc, dts, dtst, dtn, dtd, dtc,
    cmd, diag, y, r, cdot, apw, k1, k2, zt, u, cwork, cache, out,
):  # fmt: skip
    """Integrate the closed loop from step ``step0``; write rows of :data:`BASE_CHANNELS` + ``diag`` into
    ``out``.

    Parameters
    ----------
    model : int
        Plant model (0 rigid, 1 weak, 2 strong).
    kind : int
        The compiled controller (:func:`ahv.control.compiled.controller_step`), or :data:`EXTERNAL`.
    period : int
        Controller sample period in steps (>= 1).
    resume : bool
        ``y``, ``r`` (and for an external controller ``cmd`` and ``diag``) of step ``step0`` are ready: go on
        from there (the call after an :data:`AWAIT`).
    z : ndarray (13,)
        Plant and actuator states, advanced in place.
    c : ndarray
        The compiled controller's internal states, advanced in place (empty for an external one).
    pre : ndarray (3,)
        Prefilter states of the V, alpha and h commands (set to the commands at t = 0 before the first call).
    rows : int
        Rows already written.
    step0, n_steps : int
        First step of this call and the number of RK4 steps of the whole run (row 0 is the initial state).
    dt : float
        Step [s].
    save_every : int
        Save every ``save_every`` steps.
    z_init : ndarray (13,)
        Initial state (the divergence bounds are relative to it).
    bases : ndarray (3,)
        Trim velocity [m/s], angle of attack [rad] and altitude [m] the command profiles add to.
    v_prof, a_prof, h_prof : ndarray (n, 4)
        Command segments (kind, t0, t1, delta).
    tau_pre : float
        First-order command prefilter time constant [s]; 0 passes the raw profiles.
    cp, fp, dp, dpd, ap : ndarray
        Controller, force, plant-dynamics, design-model-dynamics and actuator parameters.
    dist : ndarray (7,)
        (enabled, alpha amplitude [rad/s], alpha omega [rad/s], q amplitude [rad/s^2], q omega [rad/s],
        alpha phase [rad], q phase [rad]).
    flex : bool
        The controller measures the flexible states.
    ts, tst, tn, td, tc : ndarray
        The plant's force-table arrays (empty for the direct source).
    dts, dtst, dtn, dtd, dtc : ndarray
        The design model's force-table arrays: the plant table's eta = 0 slice
        (:meth:`ahv.table.ForceTable.rigid_slice`; 32 instead of 128 corners per lookup), or empty.
    cmd, diag, y, r, cdot, apw, k1, k2, zt, u, cwork, cache : ndarray
        Work arrays (:class:`Workspace`); ``cmd``/``diag`` hold the held actuator commands and controller
        channels, ``y``/``r`` the last sample's measurements and commands.
    out : ndarray (n_rows, N_BASE + len(diag))
        Receives the saved rows.

    Returns
    -------
    rows : int
        Rows written so far.
    status : int
        ``OK`` (complete), :data:`AWAIT` (an external controller's sample at ``step``), or the status that
        stopped the run.
    step : int
        The step reached (``n_steps`` when complete).
    """
    decay = math.exp(-dt / tau_pre) if tau_pre > 0.0 else 0.0
    limit_every = max(1, int(round(THROTTLE_LIMIT_PERIOD_S / dt)))
    # a resumed call holds the limits of its last sample: the measured one in y, the true one in apw[8]
    phi_est = y[Y.PHI_MAX] if resume else ap[8]
    phi_stop = apw[8] if resume else ap[8]
    for i in range(N_AP):  # the actuator parameters with the throttle's moving (true) limit at apw[8]
        apw[i] = ap[i]
    apw[8] = phi_stop
    n_c = c.size
    n_diag = diag.size
    step = step0
    ready = resume
    while True:
        t = step * dt
        if not ready:
            for i in range(N_Z):
                if not math.isfinite(z[i]):
                    return rows, NONFINITE, step
            if (
                abs(z[S.V] - z_init[S.V]) > DIVERGENCE_BOUNDS[0] * z_init[S.V]
                or abs(z[S.ALPHA] - z_init[S.ALPHA]) > DIVERGENCE_BOUNDS[1]
                or abs(z[S.Q]) > DIVERGENCE_BOUNDS[2]
                or abs(z[S.ETA_F]) > DIVERGENCE_BOUNDS[3]
                or abs(z[S.ETA_A]) > DIVERGENCE_BOUNDS[3]
            ):
                return rows, DIVERGED, step
            if step % limit_every == 0 or step == step0:  # the limit moves on the flight-state time scale
                h, v, alpha = z[S.H], z[S.V], z[S.ALPHA]
                # the actuator's stop, held over the steps until the next evaluation (also across an AWAIT)
                apw[8] = throttle_limit(h, v, alpha, z[S.ETA_F], fp, dp, ap, ts, tst, tn, tc)
                phi_est = throttle_limit(h, v, alpha, 0.0, fp, dpd, ap, dts, dtst, dtn, dtc)
            _inputs(step, dt, z, pre, decay, bases, v_prof, a_prof, h_prof, tau_pre, phi_est, flex, y, r)
            if step % period == 0:
                if kind == EXTERNAL:
                    return rows, AWAIT, step
                st = controller_step(kind, t, y, r, step == 0, cp, c, cdot, cmd, diag, fp, dpd,
                                     dts, dtst, dtn, dtd, dtc, cwork)  # fmt: skip
                if st != OK:
                    return rows, st, step
        ready = False
        if step % save_every == 0:
            u[0] = z[N_STATES]
            u[1] = z[N_STATES + 2]
            lift, drag, mom, thrust, _, _, st = forces_at(
                z[:N_STATES], u, fp, dp, ts, tst, tn, td, tc, k1[:0], cache
            )
            if st != OK:
                return rows, st, step
            row = out[rows]
            for i in range(N_Z):
                row[i] = z[i]
            actuator_rhs_kernel(z[N_STATES:], cmd, apw, k1[N_STATES:])  # rates the positions actually move at
            row[10] = k1[N_STATES]
            row[12] = k1[N_STATES + 2]
            row[13], row[14], row[15] = r[R.V], r[R.ALPHA], r[R.H]
            row[16], row[17], row[18], row[19] = cmd[0], cmd[1], apw[8], y[Y.PHI_MAX]
            row[20], row[21], row[22], row[23] = lift, drag, thrust, mom
            for i in range(n_diag):
                row[N_BASE + i] = diag[i]
            rows += 1
        if step == n_steps:
            return rows, OK, n_steps
        st = rk4_step(model, z, cmd, t, dt, fp, dp, apw, dist, ts, tst, tn, td, tc, k1, k2, zt, u, cache)
        if st != OK:
            return rows, st, step
        # project the actuator positions onto their limits (RK4 can step a hair past a stop)
        z[N_STATES] = min(max(z[N_STATES], apw[2]), apw[3])
        z[N_STATES + 2] = min(max(z[N_STATES + 2], apw[7]), apw[8])
        if step % period == period - 1:  # the end of a sample: forward Euler of the controller's states
            for i in range(n_c):
                c[i] += period * dt * cdot[i]
        step += 1


@dataclass
class Workspace:
    """The work arrays of :func:`run_steps` for one run (allocated once, reused by every call)."""

    n_c: int
    n_diag: int

    def __post_init__(self) -> None:
        self.cmd = np.zeros(2)
        self.diag = np.zeros(self.n_diag)
        self.y = np.zeros(N_Y)
        self.r = np.zeros(N_R)
        self.cdot = np.zeros(self.n_c)
        self.apw = np.zeros(N_AP)
        self.k1 = np.empty(N_Z)
        self.k2 = np.empty(N_Z)
        self.zt = np.empty(N_Z)
        self.u = np.empty(2)
        self.cwork = new_work()  # the design model's forces and its table cell, kept from sample to sample
        self.cache = new_corner_cache()  # the plant's table cell, reused from stage to stage

    def arrays(self) -> tuple[np.ndarray, ...]:
        """``(cmd, diag, y, r, cdot, apw, k1, k2, zt, u, cwork, cache)`` in :func:`run_steps` order."""
        return (self.cmd, self.diag, self.y, self.r, self.cdot, self.apw, self.k1, self.k2, self.zt, self.u,
                self.cwork, self.cache)  # fmt: skip
