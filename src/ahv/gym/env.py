"""``ahv/FlexibleAHV-v0``: the flexible air-breathing hypersonic vehicle as a Gymnasium environment.

The plant is ``ahv``'s closed loop (:class:`ahv.sim.engine.ClosedLoop`) driven from outside: each
:meth:`FlexibleAHVEnv.step` maps the action to actuator commands and holds them for one agent step
(:meth:`~ahv.sim.engine.ClosedLoop.step`: RK4 at 1 kHz with the second-order, rate- and position-limited
actuators, the throttle's moving choking limit, the flexible beams, the force table). The task, the spaces
and the reward: :mod:`ahv.gym.task` and docs/gym.md.

Episodes: ``reset(seed=...)`` draws the command (and with options the flight condition, the Eq. (59)
perturbations and the disturbances) from the environment's ``np_random``; the episode is ``terminated``
when the vehicle leaves the force model's or table's envelope or diverges (``info["termination"]`` names
the variable, as ``ahv simulate`` does) and ``truncated`` at ``episode_s``.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium
import numpy as np
from gymnasium import spaces
from pydantic import ValidationError

from ahv._jit import plain
from ahv.control.interface import COMMANDS, MEASUREMENTS, Y
from ahv.dynamics.actuators import AP
from ahv.dynamics.eom import S
from ahv.errors import ConfigError
from ahv.gym.task import (
    FLIGHT_CONDITIONS,
    N_REWARD_TERMS,
    OBS_CLIP,
    REWARD_TERMS,
    AgentArrays,
    EnvConfig,
    agent_step,
    observe,
)
from ahv.tomlfiles import format_validation_error

__all__ = ["FlexibleAHVEnv", "make_config", "new_episode", "termination_info"]


class _Hold:
    """The controller of an environment's loop: none (the agent's actions hold the actuators)."""

    channels: tuple[str, ...] = ()

    def reset(self, trim) -> None:
        pass

    def step(self, t, y, r):  # pragma: no cover - the environment only holds commands
        raise RuntimeError("the environment's actions drive the loop")


HOLD = _Hold()


def make_config(options: dict[str, Any]) -> EnvConfig:
    """The :class:`~ahv.gym.task.EnvConfig` of ``gymnasium.make``'s keywords; one line naming the option."""
    try:
        cfg = EnvConfig.model_validate(options)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, "ahv/FlexibleAHV-v0 option")) from None
    return cfg


def _scenario(cfg: EnvConfig, rng: np.random.Generator) -> tuple[Any, dict[str, float]]:
    """The episode's scenario, drawn from ``rng`` in a fixed order (flight, command, dispersions)."""
    from ahv.sim.scenario import Scenario

    if cfg.random_flight:
        mach, altitude = FLIGHT_CONDITIONS[int(rng.integers(len(FLIGHT_CONDITIONS)))]
    else:
        mach, altitude = cfg.mach, cfg.altitude_m
    alt_task = cfg.task == "velocity_altitude"
    if cfg.command is not None:
        dv, d2 = cfg.command
    else:
        dv = float(rng.uniform(*cfg.dV_range_m_s))
        d2 = float(rng.uniform(*(cfg.dh_range_m if alt_task else cfg.dalpha_range_deg)))
    commands: dict[str, Any] = {
        "velocity": [{"type": "step", "time_s": 0.0, "delta_m_s": dv}],
        "prefilter_time_constant_s": cfg.prefilter_s,
    }
    if alt_task:
        commands["altitude"] = [{"type": "step", "time_s": 0.0, "delta_m": d2}]
    else:
        commands["alpha"] = [{"type": "step", "time_s": 0.0, "delta_deg": d2}]
    data: dict[str, Any] = {
        "name": "FlexibleAHV-v0",
        "flight": {"mach": mach, "altitude_m": altitude},
        "model": cfg.model,
        "force_source": cfg.force_source,
        "duration_s": cfg.episode_s,
        "dt_s": cfg.dt_s,
        "save_rate_hz": cfg.save_rate_hz if cfg.save_rate_hz > 0 else 1.0 / cfg.episode_s,
        "commands": commands,
    }
    if cfg.dispersions:
        data["perturbation"] = {k: float(rng.uniform(0.8, 1.2)) for k in ("thrust", "drag", "moment")}
        data["disturbance"] = {
            "enabled": True,
            "alpha_amplitude_deg_s": 0.02 * float(rng.uniform(0.8, 1.2)),
            "q_amplitude_deg_s2": 1.0 * float(rng.uniform(0.8, 1.2)),
            "alpha_phase_rad": float(rng.uniform(0.0, 2.0 * math.pi)),
            "q_phase_rad": float(rng.uniform(0.0, 2.0 * math.pi)),
        }
    try:
        scenario = Scenario.model_validate(data)
    except ValidationError as exc:
        raise ConfigError(format_validation_error(exc, "ahv/FlexibleAHV-v0 episode")) from None
    return scenario, {"mach": mach, "altitude_m": altitude, "dV_m_s": dv, "d2": d2}


def new_episode(cfg: EnvConfig, rng: np.random.Generator, force_model, table):
    """(ClosedLoop, drawn values, trim vector, the trim's action) of a new episode from ``rng``."""
    from ahv.sim.engine import ClosedLoop

    scenario, drawn = _scenario(cfg, rng)
    loop = ClosedLoop.from_scenario(scenario, controller=HOLD, force_model=force_model, table=table)
    op = loop.trim
    trim = np.array([op.x[S.V], op.x[S.ALPHA], op.x[S.THETA], op.x[S.H], op.u[0], op.u[1]])
    b = loop.bundles()
    lo, hi = b.ap[AP.DELTA_E_MIN], b.ap[AP.DELTA_E_MAX]
    y = b.state.y
    a_trim = np.array([2.0 * (op.u[0] - lo) / (hi - lo) - 1.0, 2.0 * op.u[1] / y[Y.PHI_MAX] - 1.0])
    return loop, drawn, trim, np.clip(a_trim, -1.0, 1.0)


def check_envelope(cfg: EnvConfig, table) -> None:
    """Reject command ranges whose altitude or velocity leave the force table at the trim condition."""
    if table is None:
        return
    from ahv.atmosphere import us1976

    conditions = FLIGHT_CONDITIONS if cfg.random_flight else ((cfg.mach, cfg.altitude_m),)
    h_lo, h_hi = table.valid_range("altitude_m")
    m_lo, m_hi = table.valid_range("mach")
    for mach, altitude in conditions:
        if cfg.task == "velocity_altitude":
            for dh in cfg.dh_range_m if cfg.command is None else (cfg.command[1],):
                if not h_lo <= altitude + dh <= h_hi:
                    raise ConfigError(
                        f"ahv/FlexibleAHV-v0 option dh_range_m: h_cmd = {altitude + dh:g} m is outside the "
                        f"force table's altitude range [{h_lo:g}, {h_hi:g}] m"
                    )
        a = us1976(altitude).speed_of_sound
        for dv in cfg.dV_range_m_s if cfg.command is None else (cfg.command[0],):
            m = (mach * a + dv) / a
            if not m_lo <= m <= m_hi:
                raise ConfigError(
                    f"ahv/FlexibleAHV-v0 option dV_range_m_s: V_cmd = {mach * a + dv:g} m/s (Mach {m:.3g}) "
                    f"is outside the force table's Mach range [{m_lo:g}, {m_hi:g}]"
                )


def termination_info(status) -> dict[str, Any]:
    """``info["termination"]`` of a stopped loop: ``reason`` (envelope, diverged, error), ``message``, and
    for an envelope exit the ``variable``, its ``value`` and ``valid_range`` and the time ``t_s``."""
    out = {k: v for k, v in status.detail.items() if k != "status"}
    return {"reason": status.kind, "message": status.message} | out


class FlexibleAHVEnv(gymnasium.Env):
    """The flexible AHV as a Gymnasium environment (module docstring; options: :class:`EnvConfig`).

    Attributes
    ----------
    config : EnvConfig
        The options.
    loop : ClosedLoop
        The episode's closed loop (after :meth:`reset`); ``loop.result()`` is the episode so far.
    """

    metadata = {"render_modes": []}

    def __init__(self, **options: Any) -> None:
        from ahv.forces.model import ForceModel

        self.config = cfg = make_config(options)
        dtype = np.dtype(cfg.dtype)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=dtype)
        self.observation_space = spaces.Box(-OBS_CLIP, OBS_CLIP, shape=(cfg.n_obs,), dtype=dtype)
        self._force_model = ForceModel()
        self._table = None
        if cfg.force_source == "table":
            from ahv.table import cached_table

            self._table = cached_table(self._force_model, progress=False)
        check_envelope(cfg, self._table)
        self._tp = cfg.task_array()
        self.loop = None

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self.loop, self._drawn, trim, a = new_episode(
            self.config, self.np_random, self._force_model, self._table
        )
        self.trim_action = a.copy()
        """The action that holds the episode's trim inputs (its first "last action")."""
        self._bundles = b = self.loop.bundles()
        self._agent = ag = AgentArrays(a.copy(), a.copy(), trim, self._tp, np.zeros(self.config.n_obs),
                                       np.zeros(N_REWARD_TERMS))  # fmt: skip
        self._args = (*plain(b), self.config.steps_per_action, plain(ag))  # agent_step's (ahv._jit.plain)
        observe(b.state.y, b.state.r, ag.trim, ag.a, ag.a_prev, False, ag.tp, ag.obs, ag.terms)
        return ag.obs.astype(self.observation_space.dtype), self._info(b, reset=True)

    def step(self, action):
        if self.loop is None:
            raise gymnasium.error.ResetNeeded("call reset() before step()")
        if self.loop.status.stopped:
            raise gymnasium.error.ResetNeeded("the episode has ended: call reset()")
        b = self._bundles
        agent = self._agent
        agent.a_prev[:] = agent.a
        agent.a[0], agent.a[1] = action[0], action[1]  # agent_step clips them to [-1, 1]
        code, reward = agent_step(*self._args)
        status = self.loop.sync(code)
        terminated = status.kind in ("envelope", "diverged", "error")
        truncated = status.kind == "ok"
        return (
            agent.obs.astype(self.observation_space.dtype),
            float(reward),
            terminated,
            truncated,
            self._info(b),
        )

    def _info(self, b, reset: bool = False) -> dict[str, Any]:
        info: dict[str, Any] = {
            "t_s": self.loop.t,
            "measurements": dict(zip(MEASUREMENTS, b.state.y.tolist(), strict=False)),
            "commands": dict(zip(COMMANDS, b.state.r.tolist(), strict=True)),
            "reward_terms": dict(zip(REWARD_TERMS, self._agent.terms.tolist(), strict=True)),
        }
        if reset:
            info["draw"] = dict(self._drawn)
        status = self.loop.status
        if status.kind in ("envelope", "diverged", "error"):
            info["termination"] = termination_info(status)
        return info
