"""The composed closed loop: plant (rigid | weak | strong) + actuators + sampled controller, fixed-step RK4.

One compiled loop, :func:`run_steps`, integrates

    z = [x (9 plant states), xa (4 actuator states)]

by classical RK4 at step ``dt`` with the actuator commands held over each step, the disturbances of paper
Eq. (57)-(58) added to alpha-dot and q-dot, and the Eq. (59) perturbations inside the plant's dynamics
parameters. At every controller sample it builds the measurements ``y`` and commands ``r`` of the controller
interface (:mod:`ahv.control.interface`) and either

* calls a built-in compiled controller (:func:`ahv.control.compiled.controller_step`, its ``kind`` >= 0):
  plant and controller fused in one kernel, the controller's internal states advanced by forward Euler;
* returns to its caller (``kind`` = :data:`EXTERNAL`, status :data:`AWAIT`) with ``y`` and ``r`` filled, so
  that a plain-Python controller computes the commands and the caller goes on (the state's phase says
  where); or
* holds the caller's commands (``hold``: an agent, a script or an FMU host drives the actuators).

Every ``save_every`` steps it writes one row: the plant's :data:`BASE_CHANNELS` (layout :class:`CH`), then
the controller's own channels (its ``diag`` values). It stops early with a status on a non-finite state, a
divergence, or when the force model or table rejects a state (envelope exit), and pauses (:data:`PAUSED`)
at a requested step with that step's measurements taken; the state says where it stopped, so the rows so
far are kept and a later call goes on exactly as if there had been no stop.

Everything is passed as a few named bundles (:class:`~ahv.dynamics.eom.ModelArrays` for the plant and the
design model, :class:`ControllerArrays`, :class:`CommandArrays`, :class:`RunArrays`, :class:`LoopState`,
:class:`Scratch`; the actuator parameters and the disturbances are arrays with the layouts
:class:`~ahv.dynamics.actuators.AP` and :class:`DIST`), and the RHS is one statically known function, so
numba's cache serves every model, force source and built-in controller without recompilation. The per-run
bundles (plant factors, disturbances, commands, controller parameters) are what a batch of runs stacks.
Everything called once per step or stage allocates nothing and compiles without numba's runtime
(:mod:`ahv._jit`).
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import NamedTuple

import numpy as np

from ahv._jit import kernel
from ahv.control.ahv_loops import new_work
from ahv.control.compiled import controller_step
from ahv.control.interface import N_R, N_Y, R, Y
from ahv.dynamics.actuators import AP, actuator_rhs_kernel
from ahv.dynamics.eom import N_STATES, S, choke_limit_at, forces_at, model_from_tuple, rhs_kernel
from ahv.errors import DIVERGED, NONFINITE, OK
from ahv.sim.commands import command_at
from ahv.table.kernels import new_corner_cache

BASE_CHANNELS = (
    "V", "alpha", "q", "h", "theta", "eta_f", "eta_f_dot", "eta_a", "eta_a_dot",
    "delta_e", "delta_e_dot", "phi", "phi_dot",
    "V_cmd", "alpha_cmd", "h_cmd", "delta_e_cmd", "phi_cmd", "phi_limit", "phi_limit_est",
    "lift", "drag", "thrust", "moment",
)  # fmt: skip
"""Channels every run saves (SI, radians), in column order (:class:`CH`); the controller's channels follow.
``phi_limit`` is the throttle's true upper stop (the plant's), ``phi_limit_est`` the ``phi_max`` the
controller measured (:func:`throttle_limit` on the design model)."""
BASE_CHANNEL_UNITS = (
    "m/s", "rad", "rad/s", "m", "rad", "-", "1/s", "-", "1/s",
    "rad", "rad/s", "-", "1/s",
    "m/s", "rad", "m", "rad", "-", "-", "-",
    "N/m", "N/m", "N/m", "N m/m",
)  # fmt: skip
CH = IntEnum("CH", [name.upper() for name in BASE_CHANNELS], start=0)
"""Column of each of :data:`BASE_CHANNELS` in a saved row (``CH.V``, ..., ``CH.PHI_LIMIT_EST``, ...)."""
N_BASE = len(BASE_CHANNELS)
N_Z = N_STATES + 4
Z_DELTA_E = N_STATES
"""Index of the elevator position in ``z`` (its rate, the throttle position and rate follow)."""
Z_PHI = N_STATES + 2
"""Index of the throttle position in ``z``."""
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
PAUSED = -3
"""Status of :func:`run_steps` stopping at the requested step (not an error)."""


class DIST(IntEnum):
    """Layout of the disturbance array (paper Eq. (57)-(58)), :func:`disturbance_array`."""

    ENABLED = 0
    ALPHA_AMPLITUDE = 1
    """[rad/s], on alpha-dot"""
    ALPHA_OMEGA = 2
    """[rad/s]"""
    Q_AMPLITUDE = 3
    """[rad/s^2], on q-dot"""
    Q_OMEGA = 4
    """[rad/s]"""
    ALPHA_PHASE = 5
    """[rad]"""
    Q_PHASE = 6
    """[rad]"""


N_DIST = len(DIST)


class IX(IntEnum):
    """Layout of :attr:`LoopState.ints`."""

    STEP = 0
    """The step reached (its time is ``step * dt``)."""
    ROWS = 1
    """Rows written so far."""
    PHASE = 2
    """Where in ``STEP`` the loop is: :data:`MEASURE`, :data:`CONTROL`, :data:`SAVE` or :data:`DONE`."""


MEASURE = 0
"""Phase: the step's checks, throttle limit and measurements are next."""
CONTROL = 1
"""Phase: measured; the controller (at a sample) is next."""
SAVE = 2
"""Phase: the commands are set; saving the row and integrating the step are next."""
DONE = 3
"""Phase: the last step was saved; the run is complete."""


class ControllerArrays(NamedTuple):
    """A controller as the loop takes it: its ``kind`` (a compiled kernel, or :data:`EXTERNAL`), sample
    period in steps (>= 1), whether it measures the flexible states, and its parameter vector."""

    kind: int
    period: int
    flex: bool
    cp: np.ndarray


class CommandArrays(NamedTuple):
    """The commands: ``base`` (trim V [m/s], alpha [rad], h [m]), each channel's profile rows
    (:func:`ahv.sim.commands.profile_rows`) and the prefilter time constant [s] (0: none)."""

    base: np.ndarray
    velocity: np.ndarray
    alpha: np.ndarray
    altitude: np.ndarray
    prefilter_s: float


class RunArrays(NamedTuple):
    """A run's fixed settings: step ``dt`` [s], the number of steps, the save decimation, and the initial
    state ``z_init`` (the divergence bounds are relative to it)."""

    dt: float
    n_steps: int
    save_every: int
    z_init: np.ndarray


class LoopState(NamedTuple):
    """Everything of a run that changes and determines its future (:func:`new_state`).

    Attributes
    ----------
    z : ndarray (13,)
        Plant and actuator states.
    c, cdot : ndarray
        The compiled controller's internal states and their derivatives at the last sample.
    pre : ndarray (3,)
        Prefilter states of the V, alpha and h commands.
    cmd, diag : ndarray
        The held actuator commands and the controller's saved channels.
    y, r : ndarray
        The last sample's measurements (``y[Y.PHI_MAX]``: the held throttle-limit estimate) and commands.
    apw : ndarray (N_AP,)
        The actuator parameters with the throttle's true moving limit at ``AP.PHI_MAX``.
    ints : ndarray of int64 (3,)
        :class:`IX`: the step, the rows written and the phase.
    cache, cwork : ndarray
        The plant's table-corner cache and the controller's design-model work array (caches: part of the
        state so that a snapshot restores them too).
    """

    z: np.ndarray
    c: np.ndarray
    cdot: np.ndarray
    pre: np.ndarray
    cmd: np.ndarray
    diag: np.ndarray
    y: np.ndarray
    r: np.ndarray
    apw: np.ndarray
    ints: np.ndarray
    cache: np.ndarray
    cwork: np.ndarray


class Scratch(NamedTuple):
    """Work arrays of one step (their content does not outlive it)."""

    k1: np.ndarray
    k2: np.ndarray
    zt: np.ndarray
    u: np.ndarray


def new_state(z0: np.ndarray, c0: np.ndarray, n_diag: int, ap: np.ndarray, pre0: np.ndarray) -> LoopState:
    """A run's state at t = 0 before its first measurement: ``z0``, the controller's ``c0``, the prefilter at
    the commands' initial values ``pre0``, the throttle limits at the constant ``ap[AP.PHI_MAX]`` until the
    first evaluation."""
    y = np.zeros(N_Y)
    y[Y.PHI_MAX] = ap[AP.PHI_MAX]
    return LoopState(
        z=np.array(z0, dtype=np.float64),
        c=np.array(c0, dtype=np.float64),
        cdot=np.zeros(len(c0)),
        pre=np.array(pre0, dtype=np.float64),
        cmd=np.zeros(2),
        diag=np.zeros(n_diag),
        y=y,
        r=np.zeros(N_R),
        apw=np.array(ap, dtype=np.float64),
        ints=np.zeros(len(IX), dtype=np.int64),
        cache=new_corner_cache(),
        cwork=new_work(),
    )


def new_scratch() -> Scratch:
    """The work arrays of :func:`run_steps`."""
    return Scratch(np.empty(N_Z), np.empty(N_Z), np.empty(N_Z), np.empty(2))


def disturbance_array(disturbance) -> np.ndarray:
    """The :class:`DIST` array of a scenario's :class:`~ahv.sim.scenario.Disturbance` (SI, radians)."""
    from ahv.units import DEG

    d = disturbance
    out = np.zeros(N_DIST)
    out[DIST.ENABLED] = float(d.enabled)
    out[DIST.ALPHA_AMPLITUDE], out[DIST.ALPHA_OMEGA] = d.alpha_amplitude_deg_s * DEG, d.alpha_omega_rad_s
    out[DIST.Q_AMPLITUDE], out[DIST.Q_OMEGA] = d.q_amplitude_deg_s2 * DEG, d.q_omega_rad_s
    out[DIST.ALPHA_PHASE], out[DIST.Q_PHASE] = d.alpha_phase_rad, d.q_phase_rad
    return out


@kernel(inline=True)
def _derivative(plant, z, cmd, t, ap, dist, dz, u, cache=None):
    """dz/dt of plant + actuators for held actuator commands ``cmd``; returns the plant status.

    ``ap``: the actuator parameters of the step (:class:`AP`); ``u`` (2,): scratch for the plant input;
    ``cache``: an optional table corner cache. The plant reads ``z[:9]`` and the actuators ``z[9:13]`` in
    place: slicing per stage costs more than the arithmetic.
    """
    u[0] = z[Z_DELTA_E]
    u[1] = z[Z_PHI]
    st = rhs_kernel(plant, z, u, dz, cache)
    if st != OK:
        return st
    if dist[DIST.ENABLED] > 0.5:  # paper Eq. (57)-(58): additive on alpha-dot [rad/s] and q-dot [rad/s^2]
        dz[S.ALPHA] += dist[DIST.ALPHA_AMPLITUDE] * math.sin(
            dist[DIST.ALPHA_OMEGA] * t + dist[DIST.ALPHA_PHASE]
        )
        dz[S.Q] += dist[DIST.Q_AMPLITUDE] * math.sin(dist[DIST.Q_OMEGA] * t + dist[DIST.Q_PHASE])
    actuator_rhs_kernel(z, cmd, ap, dz, N_STATES)
    return OK


@kernel
def rk4_step(plant, z, cmd, t, dt, ap, dist, scratch, cache=None):
    """One classical RK4 step of plant + actuators with the actuator commands ``cmd`` held; updates ``z``.

    ``scratch``: :class:`Scratch`; ``cache``: an optional table corner cache. Returns the first non-OK plant
    status (``z`` is then left unchanged). Allocates nothing.
    """
    # one loop over the stages, so the inlined right-hand side is compiled once, not four times; ``acc``
    # sums k1 + 2 k2 + 2 k3 + k4 in the order the closed formula evaluates it
    acc, k, zt, u = scratch.k1, scratch.k2, scratch.zt, scratch.u
    for i in range(N_Z):
        zt[i] = z[i]
        acc[i] = 0.0
    for stage in range(4):
        tk = t if stage == 0 else (t + dt if stage == 3 else t + 0.5 * dt)
        st = _derivative(plant, zt, cmd, tk, ap, dist, k, u, cache)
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
def throttle_limit(h, v, alpha, eta_f, model, ap):
    """The throttle's upper position limit at (h, V, alpha, eta_f): ``min(phi_max, (1 - margin) Phi_choke)``.

    Paper Table 5's "throttle thermally choked limitation" (:mod:`ahv.dynamics.actuators`): the constant
    ``ap[AP.PHI_MAX]`` = 0.55, lowered to the combustor's choking limit from the force source of ``model``
    (:class:`~ahv.dynamics.eom.ModelArrays`) less the margin when ``ap[AP.PHI_CHOKE_LIMIT]`` is set, never
    below the lower limit. Where the source has no limit (never chokes: inf; a table without one, schema 1;
    a state it rejects for another reason, which then stops the run at the force evaluation), the constant.

    :func:`run_steps` evaluates it twice: on the plant at its true state (the actuator's stop), and on the
    controller's design model at the measured states with eta_f = 0 (the ``phi_max`` measurement: what a
    flight computer can compute, since eta is not measured and the plant's true forces are unknown to it).
    """
    hi = ap[AP.PHI_MAX]
    if ap[AP.PHI_CHOKE_LIMIT] > 0.5:
        pc, st = choke_limit_at(h, v, alpha, eta_f, model)
        if st == OK and math.isfinite(pc):
            hi = min(hi, max((1.0 - ap[AP.PHI_CHOKE_MARGIN]) * pc, ap[AP.PHI_MIN]))
    return hi


@kernel(inline=True)
def _inputs(step, dt, z, pre, decay, cmds, phi_limit, flex, y, r):
    """Measurements ``y`` and commands ``r`` at ``step`` (the prefilter state ``pre`` advances one step)."""
    t = step * dt
    v_raw, v_raw_dot = command_at(t, cmds.base[0], cmds.velocity)
    a_raw, a_raw_dot = command_at(t, cmds.base[1], cmds.alpha)
    h_raw, h_raw_dot = command_at(t, cmds.base[2], cmds.altitude)
    tau_pre = cmds.prefilter_s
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
    y[Y.DELTA_E] = z[Z_DELTA_E]
    y[Y.PHI] = z[Z_PHI]
    y[Y.PHI_MAX] = phi_limit
    for i in range(4):  # the flexible states only for a controller that measures them
        y[Y.ETA_F + i] = z[S.ETA_F + i] if flex else np.nan


@kernel(inline=True)
def _diverged(z, z_init):
    """The status of ``z``: ``NONFINITE``, ``DIVERGED`` (:data:`DIVERGENCE_BOUNDS`) or ``OK``."""
    for i in range(N_Z):
        if not math.isfinite(z[i]):
            return NONFINITE
    if (
        abs(z[S.V] - z_init[S.V]) > DIVERGENCE_BOUNDS[0] * z_init[S.V]
        or abs(z[S.ALPHA] - z_init[S.ALPHA]) > DIVERGENCE_BOUNDS[1]
        or abs(z[S.Q]) > DIVERGENCE_BOUNDS[2]
        or abs(z[S.ETA_F]) > DIVERGENCE_BOUNDS[3]
        or abs(z[S.ETA_A]) > DIVERGENCE_BOUNDS[3]
    ):
        return DIVERGED
    return OK


@kernel
def run_steps(plant_t, design_t, ctrl_t, cmds_t, ap, dist, run_t, state_t, scratch_t, out, stop_step, hold):
    """Advance the closed loop from where ``state`` stands; write rows of :data:`BASE_CHANNELS` + ``diag``.

    The bundles arrive as plain tuples (:func:`ahv._jit.plain` of the NamedTuples below, in their field
    order; :meth:`ahv.sim.engine.ClosedLoop.bundles` gives the NamedTuples) and are named again here: the
    loop is entered again at every sample of a Python controller and every agent step, and numba's
    dispatcher types plain tuples in C, NamedTuples in Python.

    Parameters
    ----------
    plant_t, design_t : plain ModelArrays
        The plant and the controller's rigid design model (:attr:`ahv.dynamics.DynamicModel.arrays`; the
        design model on the plant table's eta = 0 slice, :meth:`ahv.table.ForceTable.rigid_slice`).
    ctrl_t : plain ControllerArrays
        The controller: a compiled ``kind`` (:func:`ahv.control.compiled.controller_step`) or
        :data:`EXTERNAL`.
    cmds_t : plain CommandArrays
        The command profiles.
    ap : ndarray (N_AP,)
        Actuator parameters (:class:`AP`, :meth:`ahv.dynamics.actuators.ActuatorParams.to_array`).
    dist : ndarray (N_DIST,)
        Disturbances (:class:`DIST`).
    run_t : plain RunArrays
        Step, number of steps, save decimation, initial state.
    state_t : plain LoopState
        Advanced in place (:func:`new_state` for a new run).
    scratch_t : plain Scratch
        Work arrays.
    out : ndarray (n_steps // save_every + 1, N_BASE + len(state.diag))
        Receives the saved rows.
    stop_step : int
        Pause at this step once its measurements are taken (status :data:`PAUSED`; beyond ``n_steps``:
        never).
    hold : bool
        Hold ``state.cmd`` (the caller's commands) at every sample instead of asking the controller; the
        controller's states do not advance and its channels are saved as NaN.

    Returns
    -------
    int
        ``OK`` (the run is complete), :data:`PAUSED`, :data:`AWAIT` (an external controller's sample: set
        ``state.cmd`` and ``state.diag`` and call again), or the status that stopped the run. The step
        reached, the rows written and the phase are in ``state.ints`` (:class:`IX`).
    """
    plant, design = model_from_tuple(plant_t), model_from_tuple(design_t)
    ctrl, cmds, run = ControllerArrays(*ctrl_t), CommandArrays(*cmds_t), RunArrays(*run_t)
    state, scratch = LoopState(*state_t), Scratch(*scratch_t)
    z, c, cdot, pre, cmd, diag, y, r, apw = (
        state.z, state.c, state.cdot, state.pre, state.cmd, state.diag, state.y, state.r, state.apw
    )  # fmt: skip
    ints = state.ints
    dt = run.dt
    decay = math.exp(-dt / cmds.prefilter_s) if cmds.prefilter_s > 0.0 else 0.0
    limit_every = max(1, int(round(THROTTLE_LIMIT_PERIOD_S / dt)))
    period = ctrl.period
    n_c = c.size
    n_diag = diag.size
    step = ints[IX.STEP]
    rows = ints[IX.ROWS]
    phase = ints[IX.PHASE]
    status = OK
    while True:
        if phase == DONE:
            break
        t = step * dt
        if phase == MEASURE:
            status = _diverged(z, run.z_init)
            if status != OK:
                break
            phi_est = y[Y.PHI_MAX]  # held between the evaluations of the limits
            if step % limit_every == 0:  # the limits move on the flight-state time scale
                h, v, alpha = z[S.H], z[S.V], z[S.ALPHA]
                # the actuator's stop: the plant at its true state (held in apw across calls)
                apw[AP.PHI_MAX] = throttle_limit(h, v, alpha, z[S.ETA_F], plant, ap)
                phi_est = throttle_limit(h, v, alpha, 0.0, design, ap)  # the flight computer's
            _inputs(step, dt, z, pre, decay, cmds, phi_est, ctrl.flex, y, r)
            phase = CONTROL
            if step == stop_step:
                status = PAUSED
                break
        if phase == CONTROL:
            if step % period == 0:
                if hold:
                    for i in range(n_diag):
                        diag[i] = np.nan
                elif ctrl.kind == EXTERNAL:
                    phase = SAVE
                    status = AWAIT
                    break
                else:
                    status = controller_step(
                        ctrl.kind, t, y, r, step == 0, ctrl.cp, c, cdot, cmd, diag, design, state.cwork
                    )
                    if status != OK:
                        break
            phase = SAVE
        if step % run.save_every == 0:
            u = scratch.u
            k1 = scratch.k1
            u[0] = z[Z_DELTA_E]
            u[1] = z[Z_PHI]
            lift, drag, mom, thrust, _, _, status = forces_at(z[:N_STATES], u, plant, k1[:0], state.cache)
            if status != OK:
                break
            row = out[rows]
            for i in range(N_Z):
                row[i] = z[i]
            actuator_rhs_kernel(z[N_STATES:], cmd, apw, k1[N_STATES:])  # rates the positions actually move at
            row[CH.DELTA_E_DOT] = k1[N_STATES]
            row[CH.PHI_DOT] = k1[N_STATES + 2]
            row[CH.V_CMD], row[CH.ALPHA_CMD], row[CH.H_CMD] = r[R.V], r[R.ALPHA], r[R.H]
            row[CH.DELTA_E_CMD], row[CH.PHI_CMD] = cmd[0], cmd[1]
            row[CH.PHI_LIMIT], row[CH.PHI_LIMIT_EST] = apw[AP.PHI_MAX], y[Y.PHI_MAX]
            row[CH.LIFT], row[CH.DRAG], row[CH.THRUST], row[CH.MOMENT] = lift, drag, thrust, mom
            for i in range(n_diag):
                row[N_BASE + i] = diag[i]
            rows += 1
        if step == run.n_steps:
            phase = DONE
            break
        status = rk4_step(plant, z, cmd, t, dt, apw, dist, scratch, state.cache)
        if status != OK:
            break
        # project the actuator positions onto their limits (RK4 can step a hair past a stop)
        z[Z_DELTA_E] = min(max(z[Z_DELTA_E], apw[AP.DELTA_E_MIN]), apw[AP.DELTA_E_MAX])
        z[Z_PHI] = min(max(z[Z_PHI], apw[AP.PHI_MIN]), apw[AP.PHI_MAX])
        if not hold and step % period == period - 1:  # end of a sample: forward Euler of the controller
            for i in range(n_c):
                c[i] += period * dt * cdot[i]
        step += 1
        phase = MEASURE
    ints[IX.STEP] = step
    ints[IX.ROWS] = rows
    ints[IX.PHASE] = phase
    return status
