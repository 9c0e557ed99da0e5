"""Evaluating a policy on ``ahv/FlexibleAHV-v0``: seeded episodes, their returns and tracking metrics.

``evaluate(policy, n_episodes=100, seed=0, **options)`` flies episode ``k`` from ``reset(seed=seed + k)``
of one environment made with ``options`` (the keywords of ``gymnasium.make``), so that every policy meets
the same commands, flight conditions and dispersions. Per episode it records:

* ``return``: the sum of the rewards; ``length_s``: the time flown [s];
* ``truncated``: the episode reached ``episode_s`` (it did not leave the envelope); ``termination``: the
  variable that left it (``info["termination"]``), or the reason, or "";
* ``e_V_rms_tail`` [m/s], ``e_2_rms_tail`` [m or deg]: the RMS tracking errors of V and of the second
  channel (h, or alpha in degrees) over the last ``tail_s`` seconds of a full-length episode (NaN for a
  terminated one);
* ``e_V_abs_end``, ``e_2_abs_end``: the errors at the episode's end.

:meth:`Evaluation.summary` gives the mean return and its standard deviation, the fraction of episodes
flown to the end and the medians of the tail errors over them.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from ahv.progress import run_each
from ahv.units import DEG

__all__ = ["Evaluation", "evaluate"]

METRICS = ("return", "length_s", "e_V_rms_tail", "e_2_rms_tail", "e_V_abs_end", "e_2_abs_end")
"""The numeric per-episode metrics (module docstring)."""


@dataclasses.dataclass
class Evaluation:
    """The episodes of :func:`evaluate`.

    Attributes
    ----------
    policy : str
        The policy's name.
    metrics : dict of str to array
        Each of :data:`METRICS` per episode.
    truncated : array of bool
        The episode was flown to its end.
    termination : list of str
        What ended each terminated episode ("" for a full-length one).
    seeds : array of int
        Each episode's reset seed.
    second : str
        The second tracked channel: "h [m]" or "alpha [deg]".
    """

    policy: str
    metrics: dict[str, np.ndarray]
    truncated: np.ndarray
    termination: list[str]
    seeds: np.ndarray
    second: str

    def summary(self) -> dict[str, Any]:
        """Mean and standard deviation of the return, the fraction flown to the end, and over those episodes
        the median RMS tail errors; the terminations counted by variable."""
        m, ok = self.metrics, self.truncated

        def median(x):
            return float(np.median(x[ok])) if ok.any() else math.nan

        counts: dict[str, int] = {}
        for t in self.termination:
            if t:
                counts[t] = counts.get(t, 0) + 1
        return {
            "policy": self.policy,
            "episodes": int(ok.size),
            "return_mean": float(np.mean(m["return"])),
            "return_std": float(np.std(m["return"])),
            "flown_to_end": float(np.mean(ok)),
            "e_V_rms_tail_median_m_s": median(m["e_V_rms_tail"]),
            f"e_2_rms_tail_median_{'m' if self.second.startswith('h') else 'deg'}": median(m["e_2_rms_tail"]),
            "terminations": counts,
        }


def evaluate(policy, n_episodes: int = 100, seed: int = 0, tail_s: float = 10.0, progress: bool = False,
             **options: Any) -> Evaluation:  # fmt: skip
    """Fly ``n_episodes`` seeded episodes of ``policy`` (module docstring).

    Parameters
    ----------
    policy : callable with ``reset(env)``
        A policy of :mod:`ahv.gym.policies` or any object with the same two methods.
    n_episodes, seed : int
        Episode ``k`` is ``reset(seed=seed + k)``.
    tail_s : float
        The window of the tail errors [s].
    progress : bool
        A ``rich`` progress bar on stderr.
    **options
        The environment's options (:class:`ahv.gym.task.EnvConfig`).
    """
    from ahv.gym.env import FlexibleAHVEnv

    env = FlexibleAHVEnv(**options)
    alt = env.config.task == "velocity_altitude"
    second, cmd2 = ("h", "h_cmd") if alt else ("alpha", "alpha_cmd")
    scale2 = 1.0 if alt else 1.0 / DEG
    n_tail = max(1, round(tail_s / env.config.agent_step_s))
    metrics = {k: np.full(n_episodes, np.nan) for k in METRICS}
    truncated = np.zeros(n_episodes, dtype=bool)
    termination = [""] * n_episodes
    seeds = seed + np.arange(n_episodes)

    def episode(k: int) -> None:
        obs, info = env.reset(seed=int(seeds[k]))
        policy.reset(env)
        total, n = 0.0, 0
        e_v, e_2 = [], []
        while True:
            obs, r, term, trunc, info = env.step(policy(obs, info))
            total += r
            n += 1
            m, c = info["measurements"], info["commands"]
            e_v.append(m["V"] - c["V_cmd"])
            e_2.append((m[second] - c[cmd2]) * scale2)
            if term or trunc:
                break
        metrics["return"][k] = total
        metrics["length_s"][k] = info["t_s"]
        metrics["e_V_abs_end"][k], metrics["e_2_abs_end"][k] = abs(e_v[-1]), abs(e_2[-1])
        truncated[k] = trunc
        if trunc:
            metrics["e_V_rms_tail"][k] = math.sqrt(np.mean(np.square(e_v[-n_tail:])))
            metrics["e_2_rms_tail"][k] = math.sqrt(np.mean(np.square(e_2[-n_tail:])))
        else:
            end = info.get("termination", {})
            termination[k] = str(end.get("variable") or end.get("reason", "error"))

    name = getattr(policy, "name", type(policy).__name__)
    run_each(n_episodes, episode, f"evaluate {name}", show=progress)
    return Evaluation(name, metrics, truncated, termination, seeds,
                      "h [m]" if alt else "alpha [deg]")  # fmt: skip
