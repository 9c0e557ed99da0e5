"""The task of the Gymnasium environment: its options, the action map, the observation and the reward.

One agent step holds the actuator commands for ``agent_step_s`` (default 10 ms: ten 1-ms RK4 steps of
plant + second-order actuators). The pieces every step needs are compiled kernels (:func:`action_commands`,
:func:`observe`), called by the single environment and, per sub-environment, by the batched one: the two
compute the same bits.

Action ``a`` in [-1, 1]^2 (docs/gym.md):

* ``delta_e_cmd = delta_e_min + (a[0] + 1) / 2 (delta_e_max - delta_e_min)`` -- the elevator's position
  range (paper Table 5, +-30 deg, or the scenario's narrower limits);
* ``phi_cmd = (a[1] + 1) / 2 phi_max`` -- 0 to the throttle's upper limit as the vehicle measures it at the
  agent step (``phi_max``: 0.55 or the thermal-choking limit less its margin, :mod:`ahv.control.interface`).

Observation (float32, each term scaled by the scale in :data:`OBSERVATION`, clipped to [-10, 10]): the
tracking errors, the rigid states relative to the trim, the actuator positions, the throttle's limit, the
last action, and with ``measure_flex`` the four flexible states.

Reward per agent step (each term in ``info["reward_terms"]``)::

    r = w_V exp(-(e_V / s_V)^2) + w_2 exp(-(e_2 / s_2)^2) - w_rate |a - a_prev|^2 - w_q (q / s_q)^2
        - w_terminal [terminated]

with ``e_2`` the altitude error (task ``velocity_altitude``) or the angle-of-attack error (task
``velocity_alpha``, the paper's commands). The shape is LAG's and jsbgym's (products or sums of Gaussian
tracking terms, here summed so that one channel's progress counts before the other's).
"""

from __future__ import annotations

import math
from enum import IntEnum
from typing import Literal, NamedTuple

import numpy as np
from pydantic import Field, model_validator

from ahv._jit import kernel
from ahv.control.interface import R, Y
from ahv.dynamics.actuators import AP
from ahv.errors import OK
from ahv.sim.closed_loop import IX, PAUSED, ControllerArrays, LoopState, RunArrays, run_steps
from ahv.tomlfiles import StrictModel
from ahv.units import DEG

__all__ = [
    "OBSERVATION",
    "AgentArrays",
    "EnvConfig",
    "N_REWARD_TERMS",
    "REWARD_TERMS",
    "action_commands",
    "agent_step",
    "observe",
]


class O(IntEnum):  # noqa: E742 - the observation layout, named like the other layouts (Y, R, S)
    """Index of each observation (:data:`OBSERVATION`)."""

    E_V = 0
    E_2 = 1
    ALPHA = 2
    Q = 3
    THETA = 4
    GAMMA = 5
    DELTA_E = 6
    PHI = 7
    PHI_MAX = 8
    V = 9
    H = 10
    A_DE = 11
    A_PHI = 12
    ETA_F = 13
    ETA_F_DOT = 14
    ETA_A = 15
    ETA_A_DOT = 16


OBSERVATION = {
    "e_V": ("V - V_cmd", "m/s", 50.0),
    "e_2": ("h - h_cmd (velocity_altitude) or alpha - alpha_cmd (velocity_alpha)", "m or rad", None),
    "alpha": ("alpha - alpha_trim", "rad", 5.0 * DEG),
    "q": ("pitch rate", "rad/s", 5.0 * DEG),
    "theta": ("theta - theta_trim", "rad", 5.0 * DEG),
    "gamma": ("flight-path angle", "rad", 2.0 * DEG),
    "delta_e": ("delta_e - delta_e_trim (position)", "rad", 10.0 * DEG),
    "phi": ("Phi - Phi_trim (position)", "-", 0.3),
    "phi_max": ("the throttle's limit as measured - Phi_trim", "-", 0.3),
    "V": ("V - V_trim", "m/s", 100.0),
    "h": ("h - h_trim", "m", 1000.0),
    "a_delta_e": ("last action, elevator", "-", 1.0),
    "a_phi": ("last action, throttle", "-", 1.0),
    "eta_f": ("fore-beam coordinate (measure_flex only)", "-", 10.0),
    "eta_f_dot": ("its rate", "1/s", 50.0),
    "eta_a": ("aft-beam coordinate (measure_flex only)", "-", 10.0),
    "eta_a_dot": ("its rate", "1/s", 50.0),
}
"""Observation name -> (what, unit, scale): the observation is (value / scale), clipped to +-10. The scale
of ``e_2`` is 500 m (altitude task) or 1 deg (alpha task)."""
N_RIGID_OBS = 13
OBS_CLIP = 10.0
REWARD_TERMS = ("track_V", "track_2", "rate", "q", "terminal")
N_REWARD_TERMS = len(REWARD_TERMS)


class RewardWeights(StrictModel):
    """Weights and scales of the reward (module docstring)."""

    V: float = Field(0.5, ge=0.0, description="w_V")
    second: float = Field(0.5, ge=0.0, description="w_2: altitude or alpha tracking")
    rate: float = Field(0.05, ge=0.0, description="w_rate: action change per step")
    q: float = Field(0.0, ge=0.0, description="w_q: pitch rate")
    terminal: float = Field(10.0, ge=0.0, description="w_terminal: an envelope exit or a divergence")
    V_scale_m_s: float = Field(5.0, gt=0.0, description="s_V [m/s]")
    h_scale_m: float = Field(50.0, gt=0.0, description="s_2 of the altitude task [m]")
    alpha_scale_deg: float = Field(0.1, gt=0.0, description="s_2 of the alpha task [deg]")
    q_scale_deg_s: float = Field(5.0, gt=0.0, description="s_q [deg/s]")


class EnvConfig(StrictModel):
    """Options of ``ahv/FlexibleAHV-v0`` (every keyword of ``gymnasium.make``; docs/gym.md).

    Parameters
    ----------
    task : {"velocity_altitude", "velocity_alpha"}
        Track V and h (default), or V and alpha as the paper does.
    mach, altitude_m : float
        The trim the episode starts from (default fig3's M 8 / 26 km), unless ``random_flight``.
    random_flight : bool
        Draw the flight condition per episode from :data:`FLIGHT_CONDITIONS` (envelope-sweep's 20 trimmed
        conditions, Mach 6-9, 22-28 km).
    dV_range_m_s, dh_range_m, dalpha_range_deg : (low, high)
        Ranges the episode's step commands are drawn from (uniform); ``command`` fixes them instead.
    command : (dV [m/s], d2 [m or deg]), optional
        A fixed command: the velocity step and the altitude (or alpha) step, at t = 0.
    prefilter_s : float
        First-order command prefilter [s] (0: steps, as the paper).
    agent_step_s : float
        Time one action is held [s]; a multiple of ``dt_s``.
    dt_s : float
        RK4 step of the physics [s] (1 ms, as every ahv scenario).
    episode_s : float
        Episode length [s]: the episode is truncated there.
    model, force_source : str
        The plant (``strong``: SCFDM) and its forces (``table`` or ``direct``).
    dispersions : bool
        Draw the plant per episode: paper Eq. (59)'s +-20 % on thrust, drag and moment (uniform), and the
        Eq. (57)-(58) disturbances with uniform phases and +-20 % amplitudes.
    measure_flex : bool
        Observe the flexible states too.
    reward : RewardWeights
        Weights and scales of the reward.
    dtype : {"float32", "float64"}
        Of the observation and action spaces.
    save_rate_hz : float
        Rows the episode records (``env.unwrapped.loop.result()``); 0: none but the first and last.
    """

    task: Literal["velocity_altitude", "velocity_alpha"] = "velocity_altitude"
    mach: float = Field(8.0, gt=1.0)
    altitude_m: float = Field(26_000.0, gt=0.0, le=86_000.0)
    random_flight: bool = False
    dV_range_m_s: tuple[float, float] = (-100.0, 100.0)
    dh_range_m: tuple[float, float] = (-500.0, 500.0)
    dalpha_range_deg: tuple[float, float] = (-1.0, 1.0)
    command: tuple[float, float] | None = None
    prefilter_s: float = Field(0.0, ge=0.0)
    agent_step_s: float = Field(0.01, gt=0.0)
    dt_s: float = Field(0.001, gt=0.0, le=0.01)
    episode_s: float = Field(60.0, gt=0.0)
    model: Literal["rigid", "weak", "strong"] = "strong"
    force_source: Literal["table", "direct"] = "table"
    dispersions: bool = False
    measure_flex: bool = False
    reward: RewardWeights = RewardWeights()
    dtype: Literal["float32", "float64"] = "float32"
    save_rate_hz: float = Field(10.0, ge=0.0)

    @model_validator(mode="after")
    def _check(self) -> EnvConfig:
        ratio = self.agent_step_s / self.dt_s
        if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-9 * ratio:
            raise ValueError(
                f"agent_step_s={self.agent_step_s:g} must be a positive multiple of dt_s={self.dt_s:g}"
            )
        for name in ("dV_range_m_s", "dh_range_m", "dalpha_range_deg"):
            lo, hi = getattr(self, name)
            if not (math.isfinite(lo) and math.isfinite(hi) and lo <= hi):
                raise ValueError(f"{name}=({lo:g}, {hi:g}) must be finite with low <= high")
        if self.save_rate_hz > 0.0:
            every = 1.0 / (self.dt_s * self.save_rate_hz)
            if round(every) < 1 or abs(every - round(every)) > 1e-9 * every:
                raise ValueError(
                    f"save_rate_hz={self.save_rate_hz:g} must divide 1 / dt_s = {1 / self.dt_s:g}"
                )
        return self

    @property
    def steps_per_action(self) -> int:
        """Physics steps per agent step."""
        return round(self.agent_step_s / self.dt_s)

    @property
    def n_obs(self) -> int:
        """Length of the observation."""
        return N_RIGID_OBS + (4 if self.measure_flex else 0)

    def second_scale(self) -> float:
        """The observation scale of ``e_2``: 500 m or 1 deg."""
        return 500.0 if self.task == "velocity_altitude" else 1.0 * DEG

    def task_array(self) -> np.ndarray:
        """The compiled task parameters (:class:`TP`)."""
        w = self.reward
        p = np.zeros(len(TP))
        p[TP.ALTITUDE_TASK] = float(self.task == "velocity_altitude")
        p[TP.MEASURE_FLEX] = float(self.measure_flex)
        p[TP.S2_OBS] = self.second_scale()
        p[TP.W_V], p[TP.W_2], p[TP.W_RATE], p[TP.W_Q], p[TP.W_TERMINAL] = (
            w.V,
            w.second,
            w.rate,
            w.q,
            w.terminal,
        )
        p[TP.S_V] = w.V_scale_m_s
        p[TP.S_2] = w.h_scale_m if self.task == "velocity_altitude" else w.alpha_scale_deg * DEG
        p[TP.S_Q] = w.q_scale_deg_s * DEG
        return p


class TP(IntEnum):
    """Layout of the task parameters (:meth:`EnvConfig.task_array`)."""

    ALTITUDE_TASK = 0
    MEASURE_FLEX = 1
    S2_OBS = 2
    W_V = 3
    W_2 = 4
    W_RATE = 5
    W_Q = 6
    W_TERMINAL = 7
    S_V = 8
    S_2 = 9
    S_Q = 10


FLIGHT_CONDITIONS = tuple(
    (m, h) for m in (6.0, 6.5, 7.0, 8.0, 9.0) for h in (22_000.0, 24_000.0, 26_000.0, 28_000.0)
)
"""The conditions ``random_flight`` draws from: envelope-sweep's 20, each trims the flexible model."""


@kernel
def action_commands(a0, a1, y, ap):
    """(delta_e_cmd [rad], phi_cmd [-]) of the action (a0, a1) in [-1, 1]^2 (module docstring); ``y`` the
    measurements of the agent step (``y[Y.PHI_MAX]``: the throttle's limit), ``ap`` the actuators."""
    a0 = min(max(a0, -1.0), 1.0)
    a1 = min(max(a1, -1.0), 1.0)
    lo, hi = ap[AP.DELTA_E_MIN], ap[AP.DELTA_E_MAX]
    return lo + 0.5 * (a0 + 1.0) * (hi - lo), 0.5 * (a1 + 1.0) * y[Y.PHI_MAX]


@kernel
def observe(y, r, trim, a, a_prev, terminated, tp, obs, terms):
    """The observation (into ``obs``) and the reward terms (into ``terms``, :data:`REWARD_TERMS`) of the
    measurements ``y`` and commands ``r`` after an agent step; returns the reward.

    ``trim``: (V, alpha, theta, h, delta_e, phi) of the trim; ``a``, ``a_prev``: this and the last action;
    ``terminated``: the step ended the episode (envelope exit or divergence); ``tp``: :class:`TP`.
    """
    e_v = y[Y.V] - r[R.V]
    if tp[TP.ALTITUDE_TASK] > 0.5:
        e_2 = y[Y.H] - r[R.H]
    else:
        e_2 = y[Y.ALPHA] - r[R.ALPHA]
    obs[O.E_V] = e_v / 50.0
    obs[O.E_2] = e_2 / tp[TP.S2_OBS]
    obs[O.ALPHA] = (y[Y.ALPHA] - trim[1]) / (5.0 * DEG)
    obs[O.Q] = y[Y.Q] / (5.0 * DEG)
    obs[O.THETA] = (y[Y.THETA] - trim[2]) / (5.0 * DEG)
    obs[O.GAMMA] = y[Y.GAMMA] / (2.0 * DEG)
    obs[O.DELTA_E] = (y[Y.DELTA_E] - trim[4]) / (10.0 * DEG)
    obs[O.PHI] = (y[Y.PHI] - trim[5]) / 0.3
    obs[O.PHI_MAX] = (y[Y.PHI_MAX] - trim[5]) / 0.3
    obs[O.V] = (y[Y.V] - trim[0]) / 100.0
    obs[O.H] = (y[Y.H] - trim[3]) / 1000.0
    obs[O.A_DE] = a[0]
    obs[O.A_PHI] = a[1]
    if tp[TP.MEASURE_FLEX] > 0.5:
        obs[O.ETA_F] = y[Y.ETA_F] / 10.0
        obs[O.ETA_F_DOT] = y[Y.ETA_F_DOT] / 50.0
        obs[O.ETA_A] = y[Y.ETA_A] / 10.0
        obs[O.ETA_A_DOT] = y[Y.ETA_A_DOT] / 50.0
    for i in range(obs.size):
        x = obs[i]
        obs[i] = OBS_CLIP if not x <= OBS_CLIP else (-OBS_CLIP if x < -OBS_CLIP else x)  # NaN -> the clip
    sv, s2, sq = tp[TP.S_V], tp[TP.S_2], tp[TP.S_Q]
    terms[0] = tp[TP.W_V] * math.exp(-((e_v / sv) ** 2))
    terms[1] = tp[TP.W_2] * math.exp(-((e_2 / s2) ** 2))
    d0, d1 = a[0] - a_prev[0], a[1] - a_prev[1]
    terms[2] = -tp[TP.W_RATE] * (d0 * d0 + d1 * d1)
    terms[3] = -tp[TP.W_Q] * (y[Y.Q] / sq) ** 2
    terms[4] = -tp[TP.W_TERMINAL] if terminated else 0.0
    total = 0.0
    for i in range(N_REWARD_TERMS):
        total += terms[i]
    return total if math.isfinite(total) else -tp[TP.W_TERMINAL]


class AgentArrays(NamedTuple):
    """One environment's agent-side arrays: the action ``a`` (clipped in place), the last action
    ``a_prev``, the trim (:func:`observe`), the task parameters ``tp`` (:class:`TP`), and the outputs
    ``obs`` and ``terms``."""

    a: np.ndarray
    a_prev: np.ndarray
    trim: np.ndarray
    tp: np.ndarray
    obs: np.ndarray
    terms: np.ndarray


@kernel(inline=True)
def agent_step(plant_t, design_t, ctrl_t, cmds_t, ap, dist, run_t, state_t, scratch_t, out, steps_per_action,
               agent_t):  # fmt: skip
    """One agent step of one environment: the action (``agent.a``) to actuator commands held for
    ``steps_per_action`` controller samples (:func:`ahv.sim.closed_loop.run_steps` with ``hold``), then the
    observation and the reward. The first ten arguments are a loop's bundles
    (:meth:`ahv.sim.engine.ClosedLoop.bundles`) and ``agent_t`` an :class:`AgentArrays`, all as plain tuples
    (:func:`ahv._jit.plain`: the kernel is entered at every step). Returns (the loop's status, the reward);
    the single and the batched environment both step through it.

    Inlined into its callers' numba IR (``inline=True``; it has the default flags, as its callers): its
    bundles arrive as some 400 scalar arguments, and in :func:`ahv.gym.vector.step_rows`, where it is called
    once per row, passing them cost 7-8 % of a batched step (measured against the LLVM-level call,
    alternating, 2026-12-25; the results are the same bits).
    """
    ctrl, run, state, agent = (
        ControllerArrays(*ctrl_t),
        RunArrays(*run_t),
        LoopState(*state_t),
        AgentArrays(*agent_t),
    )
    a = agent.a
    a[0] = min(max(a[0], -1.0), 1.0)
    a[1] = min(max(a[1], -1.0), 1.0)
    de, ph = action_commands(a[0], a[1], state.y, ap)
    state.cmd[0] = de
    state.cmd[1] = ph
    stop = state.ints[IX.STEP] + steps_per_action * ctrl.period
    if stop >= run.n_steps:  # reaching the end completes the run (its last row saved)
        stop = run.n_steps + 1
    st = run_steps(plant_t, design_t, ctrl_t, cmds_t, ap, dist, run_t, state_t, scratch_t, out, stop, True)
    terminated = st != OK and st != PAUSED
    reward = observe(
        state.y, state.r, agent.trim, a, agent.a_prev, terminated, agent.tp, agent.obs, agent.terms
    )
    return st, reward
