"""Train a linear policy for ``ahv/FlexibleAHV-v0`` with Augmented Random Search on the batched environment.

    python examples/train_ars.py --minutes 20 --out ars-out

Augmented Random Search (ARS V2-t; Mania, Guy & Recht, "Simple random search of static linear policies is
competitive for reinforcement learning", NeurIPS 2018, Algorithm 1): a linear policy
``a = clip(a_trim + W (obs - mean) / std)`` (:class:`ahv.gym.policies.LinearPolicy`); per iteration
``N`` random directions ``d_k``, the policies ``W +- nu d_k`` each flown for one episode, and the step

    W <- W + alpha / (b sigma_R) sum over the b best directions of (R+_k - R-_k) d_k

with ``sigma_R`` the standard deviation of those 2b returns, ``mean`` and ``std`` the running statistics of
every observation seen. All ``2N`` episodes, and ``M`` evaluation episodes of ``W`` itself on fixed seeds
(the learning curve), run in one batched environment: one compiled call advances all of them.

The pair ``+- nu d_k`` meets the same episode (the same reset seed: command, and with ``--dispersions``
the plant), as in the paper's implementation; training seeds never meet the evaluation's (0-99, the
reference policies' in docs/gym.md). Writes to ``--out``: ``learning_curve.csv`` and ``.png``,
``policy.npz`` (``LinearPolicy.load``), ``summary.json`` (the budget, the hyper-parameters, and the
trained policy's evaluation over the 100 seeded 60-s episodes of docs/gym.md's table).

Hyper-parameter defaults: ``alpha = 0.02`` and ``nu = 0.03``, the defaults of the authors' code
(modestyachts/ARS, ``ars.py``); choice: ``N = 16``, ``b = 8``, because 2N + M = 40 rows keep both cores
busy at a second per iteration; choice: training episodes of 20 s (the tracking transients are over by
then; a third of the 60-s evaluation episode's cost) and a training reward with wider scales (50 m/s,
500 m: the default 5 m/s and 50 m give almost no signal during a 100-m/s step's transient); the
evaluation uses the default reward, as the reference policies' table.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import gymnasium
import numpy as np

import ahv.gym
from ahv.fileio import atomic_write, save_figure
from ahv.gym.evaluate import evaluate
from ahv.gym.policies import LinearPolicy

EVAL_SEED = 1_000_000
"""First seed of the learning curve's fixed evaluation episodes."""
TRAIN_SEED = 10_000
"""First seed of the training episodes."""


class RunningStats:
    """Mean and variance of the observations, merged batch by batch (Chan et al.'s parallel update)."""

    def __init__(self, n: int) -> None:
        self.count, self.mean, self.m2 = 0, np.zeros(n), np.zeros(n)

    def push(self, x: np.ndarray) -> None:
        k = x.shape[0]
        if k == 0:
            return
        mean_b = x.mean(axis=0)
        m2_b = ((x - mean_b) ** 2).sum(axis=0)
        total = self.count + k
        delta = mean_b - self.mean
        self.mean = self.mean + delta * k / total
        self.m2 = self.m2 + m2_b + delta**2 * self.count * k / total
        self.count = total

    @property
    def std(self) -> np.ndarray:
        return np.sqrt(self.m2 / max(self.count - 1, 1))


def rollout(envs, weights: np.ndarray, mean: np.ndarray, std: np.ndarray, seeds: list[int], stats=None):
    """One episode per row with the row's weights (n, 2, n_obs); returns each row's return and the env
    steps flown. Rows that ended are stepped on (the batch moves together) but no longer counted."""
    obs, _ = envs.reset(seed=seeds)
    base = envs.unwrapped
    n = len(seeds)
    returns = np.zeros(n)
    alive = np.ones(n, dtype=bool)
    steps = 0
    std = np.where(std > 1e-8, std, 1.0)
    while alive.any():
        z = (obs - mean) / std
        if stats is not None:
            stats.push(obs[alive])
        actions = np.clip(base.trim_actions + np.einsum("jkn,jn->jk", weights, z), -1.0, 1.0)
        obs, reward, term, trunc, _ = envs.step(actions)
        returns += np.where(alive, reward, 0.0)
        steps += int(alive.sum())
        alive &= ~(term | trunc)
    return returns, steps


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--minutes", type=float, default=20.0, help="wall-clock budget of the training")
    p.add_argument("--directions", type=int, default=16, help="N")
    p.add_argument("--top", type=int, default=8, help="b")
    p.add_argument("--step", type=float, default=0.02, help="alpha")
    p.add_argument("--noise", type=float, default=0.03, help="nu")
    p.add_argument("--episode-s", type=float, default=20.0, help="training episode length [s]")
    p.add_argument("--eval-episodes", type=int, default=8, help="M: the learning curve's episodes")
    p.add_argument("--final-episodes", type=int, default=100, help="episodes of the final evaluation")
    p.add_argument("--dispersions", action="store_true", help="train on Eq. (59)'s perturbed plants")
    p.add_argument("--train-V-scale", type=float, default=50.0, help="s_V of the training reward [m/s]")
    p.add_argument("--train-h-scale", type=float, default=500.0, help="s_2 of the training reward [m]")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, default=Path("ars-out"))
    a = p.parse_args(argv)
    if not 1 <= a.top <= a.directions:
        p.error(f"--top {a.top} must be between 1 and --directions {a.directions}")

    options = {"dispersions": a.dispersions}
    train_reward = {"V_scale_m_s": a.train_V_scale, "h_scale_m": a.train_h_scale}
    n_dir, n_eval = a.directions, a.eval_episodes
    envs = gymnasium.make_vec(ahv.gym.ENV_ID, num_envs=2 * n_dir + n_eval,
                              vectorization_mode="vector_entry_point", episode_s=a.episode_s,
                              reward=train_reward, **options)  # fmt: skip
    n_obs = envs.single_observation_space.shape[0]
    rng = np.random.default_rng(a.seed)
    w = np.zeros((2, n_obs))
    stats = RunningStats(n_obs)
    eval_seeds = [EVAL_SEED + j for j in range(n_eval)]
    a.out.mkdir(parents=True, exist_ok=True)
    rows = []
    t0 = time.perf_counter()
    steps_total, it = 0, 0
    print(f"ARS: N={n_dir} b={a.top} alpha={a.step} nu={a.noise}, {a.episode_s:g}-s episodes, "
          f"{2 * n_dir + n_eval} environments per iteration, budget {a.minutes:g} min")  # fmt: skip
    while time.perf_counter() - t0 < 60.0 * a.minutes:
        deltas = rng.standard_normal((n_dir, 2, n_obs))
        weights = np.concatenate([w + a.noise * deltas, w - a.noise * deltas, np.repeat(w[None], n_eval, 0)])
        seeds = [TRAIN_SEED + it * n_dir + k for k in range(n_dir)]
        mean, std = stats.mean.copy(), stats.std.copy()
        returns, steps = rollout(envs, weights, mean, std, seeds + seeds + eval_seeds, stats)
        steps_total += steps
        r_plus, r_minus = returns[:n_dir], returns[n_dir : 2 * n_dir]
        best = np.argsort(-np.maximum(r_plus, r_minus))[: a.top]
        sigma = np.std(np.concatenate([r_plus[best], r_minus[best]]))
        if sigma > 0.0:
            step = np.einsum("k,kij->ij", r_plus[best] - r_minus[best], deltas[best])
            w = w + a.step / (a.top * sigma) * step
        row = {
            "iteration": it,
            "wall_s": round(time.perf_counter() - t0, 2),
            "env_steps": steps_total,
            "eval_return_mean": float(returns[2 * n_dir :].mean()),
            "train_return_mean": float(returns[: 2 * n_dir].mean()),
        }
        rows.append(row)
        if it % 20 == 0:
            print(f"iter {it:4d}  {row['wall_s']:7.0f} s  {steps_total:>11,d} steps  "
                  f"eval return {row['eval_return_mean']:8.1f}")  # fmt: skip
        it += 1
    train_s = time.perf_counter() - t0

    policy = LinearPolicy(w, stats.mean, stats.std)
    policy.save(a.out / "policy.npz")
    header = list(rows[0])
    text = ",".join(header) + "\n" + "".join(",".join(str(r[k]) for k in header) + "\n" for r in rows)
    atomic_write(a.out / "learning_curve.csv", lambda tmp: Path(tmp).write_text(text))
    _plot(rows, a, a.out / "learning_curve.png")

    print(f"final evaluation: {a.final_episodes} seeded 60-s episodes (docs/gym.md's table)")
    final = evaluate(policy, n_episodes=a.final_episodes, seed=0, progress=True, **options).summary()
    summary = {
        "method": "ARS V2-t (Mania, Guy & Recht 2018)",
        "budget_min": a.minutes,
        "train_s": round(train_s, 1),
        "iterations": it,
        "env_steps": steps_total,
        "env_steps_per_s": round(steps_total / train_s),
        "hyper_parameters": {
            "N": n_dir,
            "b": a.top,
            "alpha": a.step,
            "nu": a.noise,
            "episode_s": a.episode_s,
            "dispersions": a.dispersions,
            "train_reward": train_reward,
        },  # fmt: skip
        "final_eval_return_mean_training_episodes": rows[-1]["eval_return_mean"],
        "evaluation": final,
    }
    atomic_write(a.out / "summary.json", lambda tmp: Path(tmp).write_text(json.dumps(summary, indent=2)))
    print(json.dumps(summary, indent=2))
    return 0


def _plot(rows, a, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    steps = np.array([r["env_steps"] for r in rows], dtype=float)
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(steps, [r["eval_return_mean"] for r in rows], label=f"W on {a.eval_episodes} fixed episodes")
    ax.plot(steps, [r["train_return_mean"] for r in rows], alpha=0.5, label="W +- nu d (training)")
    ax.axhline(a.episode_s / 0.01, color="k", lw=0.8, ls=":", label="the most a return can be")
    ax.set_xlabel("environment steps (10 ms each)")
    scales = f"{a.train_V_scale:g} m/s, {a.train_h_scale:g} m"
    ax.set_ylabel(f"return of a {a.episode_s:g}-s episode\n(training reward: scales {scales})")
    ax.set_title("ARS on ahv/FlexibleAHV-v0 (velocity and altitude steps)")
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right")
    fig.tight_layout()
    save_figure(fig, path)
    plt.close(fig)


if __name__ == "__main__":
    raise SystemExit(main())
