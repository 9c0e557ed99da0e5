"""Reference policies for ``ahv/FlexibleAHV-v0``: the built-in controllers acting through the environment,
the trim-hold, zero and random policies, and the linear policy a trained search returns.

A policy is called as ``action = policy(obs, info)`` after ``policy.reset(env)`` at the start of each
episode. The controller policies are the compiled controllers of :mod:`ahv.control` (the paper's
``ptsmc``, ``ptsmc_plus``, the ``lqr`` baseline) sampled at the agent step: they read the measurements and
commands the environment reports in ``info`` (float64, the names of :mod:`ahv.control.interface`), advance
their internal states by forward Euler over the agent step as the fused simulation does over its sample,
and return the action that maps to their actuator commands (clipped to [-1, 1]: a throttle command above
the limit is the limit, as the actuator would make it). With a 1-ms agent step the paper's controller
flies ``ahv simulate fig3`` (tests/test_gym.py).

Examples
--------
>>> import gymnasium, ahv.gym
>>> env = gymnasium.make("ahv/FlexibleAHV-v0", episode_s=0.05)
>>> policy = ControllerPolicy("lqr")
>>> obs, info = env.reset(seed=0)
>>> policy.reset(env)
>>> action = policy(obs, info)
>>> bool(env.action_space.contains(action.astype(env.action_space.dtype)))
True
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ahv.control.interface import COMMANDS, MEASUREMENTS, N_Y, ControllerSetup, Y
from ahv.dynamics.actuators import AP

__all__ = [
    "POLICIES",
    "ControllerPolicy",
    "LinearPolicy",
    "RandomPolicy",
    "TrimPolicy",
    "ZeroPolicy",
    "make_policy",
]


class ZeroPolicy:
    """Always the action 0 (elevator at mid-range, throttle at half its limit)."""

    name = "zero"

    def reset(self, env: Any) -> None:
        pass

    def __call__(self, obs: np.ndarray, info: dict) -> np.ndarray:
        return np.zeros(2)


class TrimPolicy:
    """Always the episode's trim action (``env.unwrapped.trim_action``): the trim inputs held, open loop.
    The vehicle stays at the trim until the unstable short-period mode grows out of the integration's
    roundings; the step commands are ignored. :class:`LinearPolicy` with ``W = 0`` is this policy."""

    name = "trim"

    def __init__(self) -> None:
        self._a_trim = np.zeros(2)

    def reset(self, env: Any) -> None:
        self._a_trim = np.array(env.unwrapped.trim_action, dtype=np.float64)

    def __call__(self, obs: np.ndarray, info: dict) -> np.ndarray:
        return self._a_trim.copy()


class RandomPolicy:
    """Uniform actions in [-1, 1]^2 from its own seeded generator."""

    name = "random"

    def __init__(self, seed: int = 0) -> None:
        self.rng = np.random.default_rng(seed)

    def reset(self, env: Any) -> None:
        pass

    def __call__(self, obs: np.ndarray, info: dict) -> np.ndarray:
        return self.rng.uniform(-1.0, 1.0, 2)


class LinearPolicy:
    """The linear policy of Augmented Random Search (Mania, Guy & Recht 2018, their Eq. for V2):
    ``a = clip(a_trim + W (obs - mean) / std, -1, 1)``, about the episode's trim action ``a_trim``
    (``env.unwrapped.trim_action``) so that ``W = 0`` holds the trim.

    Parameters
    ----------
    weights : array (2, n_obs)
        ``W``.
    mean, std : array (n_obs,), optional
        The observation's normalisation (default 0 and 1); ``std`` entries below 1e-8 count as 1.
    """

    name = "linear"

    def __init__(self, weights, mean=None, std=None) -> None:
        self.weights = np.array(weights, dtype=np.float64)
        if self.weights.ndim != 2 or self.weights.shape[0] != 2:
            from ahv.errors import ConfigError

            raise ConfigError(f"LinearPolicy weights must have shape (2, n_obs), not {self.weights.shape}")
        n = self.weights.shape[1]
        self.mean = np.zeros(n) if mean is None else np.array(mean, dtype=np.float64)
        std = np.ones(n) if std is None else np.array(std, dtype=np.float64)
        self.std = np.where(std > 1e-8, std, 1.0)
        self._a_trim = np.zeros(2)

    def reset(self, env: Any) -> None:
        self._a_trim = np.asarray(env.unwrapped.trim_action, dtype=np.float64)

    def __call__(self, obs: np.ndarray, info: dict) -> np.ndarray:
        return self.actions(obs[None, :], self._a_trim[None, :])[0]

    def actions(self, obs: np.ndarray, a_trim: np.ndarray) -> np.ndarray:
        """The actions of a batch: ``obs`` (n, n_obs), ``a_trim`` (n, 2) -> (n, 2)."""
        z = (np.asarray(obs, dtype=np.float64) - self.mean) / self.std
        return np.clip(a_trim + z @ self.weights.T, -1.0, 1.0)

    def save(self, path) -> None:
        """Write ``weights``, ``mean`` and ``std`` to an ``.npz`` file."""
        np.savez(path, weights=self.weights, mean=self.mean, std=self.std)

    @classmethod
    def load(cls, path) -> LinearPolicy:
        """The policy :meth:`save` wrote."""
        with np.load(path) as f:
            return cls(f["weights"], f["mean"], f["std"])


class ControllerPolicy:
    """A built-in compiled controller as a policy (module docstring).

    Parameters
    ----------
    controller : str or configuration
        ``"ptsmc"``, ``"ptsmc_plus"``, ``"lqr"``, or a built-in's configuration (e.g. ``PTSMCConfig(...)``).
    """

    def __init__(self, controller: Any = "ptsmc") -> None:
        from ahv.control.registry import BY_NAME

        if isinstance(controller, str):
            if controller not in BY_NAME or BY_NAME[controller].controller is None:
                compiled = [t.name for t in BY_NAME.values() if t.controller is not None]
                from ahv.errors import ConfigError

                raise ConfigError(f"policy controller={controller!r} must be one of {', '.join(compiled)}")
            controller = BY_NAME[controller].config()
        self.config = controller
        self.name = controller.type

    def reset(self, env: Any) -> None:
        """Design the controller for the episode (its trim, design model, actuators)."""
        from ahv.control.ahv_loops import new_work

        base = env.unwrapped
        loop = base.loop
        self._dt = base.config.agent_step_s
        ap = loop.bundles().ap
        act = loop.scenario.actuators.params()
        setup = ControllerSetup(trim=loop.trim, design=loop.design, dt_s=self._dt, actuators=act)
        ctrl = self.config.build(setup)
        self._kind = ctrl.kind
        self._cp = np.ascontiguousarray(ctrl.parameters(setup), dtype=np.float64)
        self._c = np.ascontiguousarray(ctrl.initial_state(setup), dtype=np.float64)
        self._cdot = np.zeros(self._c.size)
        self._cmd = np.zeros(2)
        self._diag = np.zeros(len(ctrl.channels))
        self._work = new_work()
        self._design = loop.design.arrays
        self._y = np.full(N_Y, np.nan)
        self._r = np.zeros(len(COMMANDS))
        self._lo, self._hi = float(ap[AP.DELTA_E_MIN]), float(ap[AP.DELTA_E_MAX])
        self._first = True

    def __call__(self, obs: np.ndarray, info: dict) -> np.ndarray:
        from ahv.control.compiled import controller_step
        from ahv.errors import OK

        y, r = self._y, self._r
        m, cmds = info["measurements"], info["commands"]
        for i, name in enumerate(MEASUREMENTS):
            y[i] = m[name]
        for i, name in enumerate(COMMANDS):
            r[i] = cmds[name]
        if not self._first:  # forward Euler of the controller's states over the last agent step
            self._c += self._dt * self._cdot
        st = controller_step(self._kind, float(info["t_s"]), y, r, self._first, self._cp, self._c, self._cdot,
                             self._cmd, self._diag, self._design, self._work)  # fmt: skip
        self._first = False
        if st != OK:  # the controller failed (a vanishing effectiveness): hold the trim-ish middle
            return np.zeros(2)
        de, ph = self._cmd
        a0 = 2.0 * (de - self._lo) / (self._hi - self._lo) - 1.0
        a1 = 2.0 * ph / y[Y.PHI_MAX] - 1.0
        return np.clip(np.array([a0, a1]), -1.0, 1.0)


POLICIES = ("ptsmc", "ptsmc_plus", "lqr", "trim", "zero", "random")
"""The reference policies by name (:func:`make_policy`)."""


def make_policy(name: str, seed: int = 0):
    """The reference policy ``name`` (:data:`POLICIES`)."""
    if name == "zero":
        return ZeroPolicy()
    if name == "trim":
        return TrimPolicy()
    if name == "random":
        return RandomPolicy(seed)
    return ControllerPolicy(name)
