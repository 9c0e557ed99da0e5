"""Speed of ``ahv/FlexibleAHV-v0``: the single environment, the batched one, Gymnasium's SyncVectorEnv.

Measured in one run (10-ms agent steps of 1-ms RK4 physics, the default task on the force table):

* ``single_random_steps_per_s``: one environment, uniform random actions, resets included (a random
  policy leaves the envelope after ~0.9 s: ~90 steps per episode) -- target >= 10,000;
  ``single_stabilised_steps_per_s``: :func:`stabilising` actions (no episode ends: the short-period mode is
  unstable open loop, so a constant action off the trim leaves the envelope within seconds);
* ``batch_env_steps_per_s`` with 1 and ``threads`` (default: the cores) threads, 64 environments flown by
  :func:`stabilising` (the fastest of 40 alternating blocks of 100 steps each), and ``batch_scaling`` their
  ratio (target >= 1.8 on 2 cores); ``machine_scaling``: the same ratio for a compute-only compiled loop on
  as many threads, timed in the same alternation (what the machine's cores gave during the run);
  ``independent_scaling``: the throughput of ``threads`` separate one-thread batched environments of
  ``64 / threads`` sub-environments each, stepped concurrently by their own Python threads, over the
  one-thread batch (what this kernel gets from the machine's cores without any hand-off);
  ``batch_random_env_steps_per_s`` with random actions (the autoresets run in Python);
* ``batch_over_own_kernel``: a batched ``step`` (one thread) over its compiled work alone (``step_rows``
  on the same arrays and actions): what the environment's Python adds -- target <= 1.15;
  ``batch_over_kernel``: its time per environment step over ten physics steps of one closed loop in one
  long call (``ClosedLoop.step`` holding the trim inputs for 100,000 steps): the same work plus what
  interleaving 64 loops costs the caches;
  ``batch_over_compiled_env``: the same time over one environment flown by :func:`stabilising` inside one
  compiled call (its agent step and the policy compiled: the same physics steps, observations and rewards
  as a sub-environment's, without the batch; timed in the same alternation as the batches) -- target
  <= 1.15;
* ``batch_over_sync``: the batched env's throughput over ``gymnasium.vector.SyncVectorEnv`` of 64 single
  environments (same actions) -- target >= 2.5.

Prints one JSON line.

    .venv/bin/python benchmarks/bench_gym.py      # ~30 s
"""

from __future__ import annotations

import json
import os
import threading
import time

import gymnasium
import numpy as np

import ahv.gym  # noqa: F401 - registers the environment
from ahv._jit import kernel
from ahv.gym.env import FlexibleAHVEnv
from ahv.gym.vector import FlexibleAHVVectorEnv

N_ENVS = 64


def stabilising(obs: np.ndarray, trim_action: np.ndarray) -> np.ndarray:
    """A proportional alpha and pitch-rate feedback on the elevator and V feedback on the throttle around
    the trim action (it keeps the vehicle inside the envelope for a 60-s episode; NumPy, any batch shape)."""
    out = np.array(trim_action, dtype=np.float64, copy=True)
    out[..., 0] += 0.5 * obs[..., 2] + 0.5 * obs[..., 3]
    out[..., 1] += -0.2 * obs[..., 0]
    return out


def _single(random: bool, seconds: float = 3.0) -> float:
    env = FlexibleAHVEnv()
    obs, _ = env.reset(seed=0)
    rng = np.random.default_rng(0)
    for _ in range(20):  # warm
        obs = env.step(stabilising(obs, env.trim_action))[0]
    obs, _ = env.reset(seed=1)
    n, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        a = rng.uniform(-1.0, 1.0, 2) if random else stabilising(obs, env.trim_action)
        obs, _, term, trunc, _ = env.step(a)
        n += 1
        if term or trunc:
            obs, _ = env.reset()
    return n / (time.perf_counter() - t0)


def _batch(threads: int, random: bool, steps: int = 300) -> float:
    venv = FlexibleAHVVectorEnv(num_envs=N_ENVS, threads=threads)
    obs, _ = venv.reset(seed=0)
    rng = np.random.default_rng(0)
    obs = venv.step(stabilising(obs, venv.trim_actions))[0]  # warm
    t0 = time.perf_counter()
    for _ in range(steps):
        a = rng.uniform(-1.0, 1.0, (N_ENVS, 2)) if random else stabilising(obs, venv.trim_actions)
        obs = venv.step(a)[0]
    rate = N_ENVS * steps / (time.perf_counter() - t0)
    venv.close()
    return rate


def _scaling(threads: int, blocks: int = 40, steps: int = 100) -> tuple[float, float, float]:
    """Stabilised env steps per second of the batched env on one thread and on ``threads``, and seconds per
    agent step of :func:`_compiled_env`'s one environment, timed in alternating blocks (``steps`` batch
    steps; ``N_ENVS * steps / 2`` agent steps of the compiled environment), the fastest block of each: on a
    shared machine a neighbour's burst lands in one block, not in one configuration's whole measurement.
    A block's time is that of its ``step`` calls: the NumPy policy between them (~8 us a batch step, the
    agent's cost, not the environment's; the compiled environment's policy is compiled) is not counted."""
    envs = [FlexibleAHVVectorEnv(num_envs=N_ENVS, threads=n) for n in (1, threads)]
    obs = [venv.reset(seed=0)[0] for venv in envs]
    parts = [FlexibleAHVVectorEnv(num_envs=N_ENVS // threads, threads=1) for _ in range(threads)]
    for k, part in enumerate(parts):
        part.reset(seed=k * (N_ENVS // threads))  # the same sub-environments as the batch's blocks
    compiled = _compiled_env()
    best = [np.inf] * 6
    n_compiled = N_ENVS * steps // 2
    for _ in range(blocks):
        best[3] = min(best[3], _machine(1))
        best[4] = min(best[4], _machine(threads))
        best[5] = min(best[5], _independent(parts, steps))
        for j, venv in enumerate(envs):
            elapsed = 0.0
            for _ in range(steps):
                a = stabilising(obs[j], venv.trim_actions)
                t0 = time.perf_counter()
                obs[j] = venv.step(a)[0]
                elapsed += time.perf_counter() - t0
            best[j] = min(best[j], elapsed)
        best[2] = min(best[2], compiled(n_compiled))
    for venv in envs + parts:
        venv.close()
    machine_scaling = threads * best[3] / best[4]
    return (N_ENVS * steps / best[0], N_ENVS * steps / best[1], best[2] / n_compiled, machine_scaling,
            N_ENVS * steps / best[5])  # fmt: skip


def _independent(parts: list, steps: int) -> float:
    """Seconds for ``len(parts)`` separate one-thread batched environments, each stepped by its own Python
    thread (no shared arrays, no coordination), to fly ``steps`` steps each: the parallelism the same
    kernel gets from this machine without the batched environment's hand-off."""

    def fly(venv):
        for _ in range(steps):
            venv.step(stabilising(venv._task.obs, venv.trim_actions))  # noqa: SLF001

    pool = [threading.Thread(target=fly, args=(p,)) for p in parts[1:]]
    t0 = time.perf_counter()
    for t in pool:
        t.start()
    fly(parts[0])
    for t in pool:
        t.join()
    return time.perf_counter() - t0


@kernel(releases_gil=True, cache=False)
def _spin(n):
    x = 1.0
    for _ in range(n):
        x = x * 1.000000001 + 1e-12
    return x


def _machine(threads: int, n: int = 10_000_000) -> float:
    """Seconds for ``threads`` threads to run ``n`` iterations each of a compute-only compiled loop (no
    memory traffic, the GIL released): what the machine's cores deliver at that moment. On a shared
    machine a neighbour on the second core shows here as on the batched environment's scaling."""
    _spin(1)
    pool = [threading.Thread(target=_spin, args=(n,)) for _ in range(threads - 1)]
    t0 = time.perf_counter()
    for t in pool:
        t.start()
    _spin(n)
    for t in pool:
        t.join()
    return time.perf_counter() - t0


def _own_kernel(steps: int = 300) -> tuple[float, float]:
    """(seconds per batch step of ``venv.step``, of its compiled ``step_rows`` alone), one thread, the same
    stabilised flight: what the environment's Python adds to the compiled work."""
    from ahv.gym.vector import step_rows

    venv = FlexibleAHVVectorEnv(num_envs=N_ENVS, threads=1)
    obs, _ = venv.reset(seed=0)
    actions, env_s = [], 0.0
    for _ in range(steps):
        a = stabilising(obs, venv.trim_actions)
        actions.append(a)
        t0 = time.perf_counter()
        obs = venv.step(a)[0]
        env_s += (time.perf_counter() - t0) / steps
    venv.reset(seed=0)
    task = venv._task  # noqa: SLF001 - the kernel's own arguments, as step() passes them
    args = (*venv._shared, venv._timing, *venv._plain_rows, venv._steps_per_action)  # noqa: SLF001
    t0 = time.perf_counter()
    for a in actions:
        task.actions[:] = a
        step_rows(0, N_ENVS, *args)
    kernel_s = (time.perf_counter() - t0) / steps
    venv.close()
    return env_s, kernel_s


def _compiled_env():
    """A timer of one environment flown by :func:`stabilising` inside one compiled call (the single
    environment's agent step in a compiled loop, the policy compiled too): the same physics steps,
    observations and rewards as a batched sub-environment's, without the batch. ``timer(n)`` flies ``n``
    agent steps (a new episode, untimed, when the current one could end) and returns the seconds."""
    from ahv._jit import kernel
    from ahv.gym.task import agent_step
    from ahv.sim.closed_loop import PAUSED

    @kernel(cache=False)
    def fly(loop_t, steps_per_action, agent_t, trim_action, n):
        a, a_prev, obs = agent_t[0], agent_t[1], agent_t[4]
        for _ in range(n):
            a_prev[0], a_prev[1] = a[0], a[1]
            a[0] = trim_action[0] + 0.5 * obs[2] + 0.5 * obs[3]  # stabilising(), compiled
            a[1] = trim_action[1] - 0.2 * obs[0]
            p, d, c, cm, ap, dist, run, state, scratch, out = loop_t  # agent_step is inlined: no *args
            st, _ = agent_step(p, d, c, cm, ap, dist, run, state, scratch, out, steps_per_action, agent_t)
            if st != PAUSED:
                return st
        return PAUSED

    env = FlexibleAHVEnv()
    left = [0]

    def timer(n: int) -> float:
        if left[0] < n:
            env.reset(seed=0)
            left[0] = int(env.config.episode_s / env.config.agent_step_s) - 1
        args = env._args  # noqa: SLF001 - agent_step's own arguments, as step() passes them
        trim = np.asarray(env.trim_action, dtype=np.float64)
        t0 = time.perf_counter()
        st = fly(args[:10], args[10], args[11], trim, n)
        seconds = time.perf_counter() - t0
        assert st == PAUSED, st  # the episode went on: all n agent steps were flown
        left[0] -= n
        return seconds

    timer(1)  # compile
    return timer


def _sync(steps: int = 60) -> float:
    venv = gymnasium.vector.SyncVectorEnv([FlexibleAHVEnv for _ in range(N_ENVS)])
    obs, _ = venv.reset(seed=0)
    trims = np.array(venv.get_attr("trim_action"))
    obs = venv.step(stabilising(obs, trims))[0]
    t0 = time.perf_counter()
    for _ in range(steps):
        obs = venv.step(stabilising(obs, trims))[0]
    return N_ENVS * steps / (time.perf_counter() - t0)


def _kernel_per_physics_step() -> float:
    """Seconds per 1-ms physics step of the compiled closed loop holding the trim inputs (one long call)."""
    from ahv.sim.engine import ClosedLoop
    from ahv.sim.scenario import load_scenario

    s = load_scenario("fig3").model_copy(update={"duration_s": 200.0, "save_rate_hz": 0.005})
    loop = ClosedLoop.from_scenario(s)
    de, ph = loop.trim.u
    loop.step(de, ph, 1000)  # warm
    t0 = time.perf_counter()
    loop.step(de, ph, 100_000)
    return (time.perf_counter() - t0) / 100_000


def main() -> dict:
    threads = os.cpu_count() or 1
    out: dict = {"num_envs": N_ENVS, "threads": threads}
    out["single_random_steps_per_s"] = round(_single(random=True))
    out["single_stabilised_steps_per_s"] = round(_single(random=False))
    one, many, compiled_env, machine_scaling, independent = _scaling(threads)
    out["batch_env_steps_per_s"] = {"1_thread": round(one), f"{threads}_threads": round(many)}
    out["batch_scaling"] = round(many / one, 2)
    out["machine_scaling"] = round(machine_scaling, 2)
    out["independent_scaling"] = round(independent / one, 2)
    out["batch_random_env_steps_per_s"] = round(_batch(threads, random=True))
    kernel = _kernel_per_physics_step()
    out["kernel_us_per_physics_step"] = round(1e6 * kernel, 3)
    out["batch_over_kernel"] = round((1.0 / one) / (10 * kernel), 3)
    out["compiled_env_us_per_agent_step"] = round(1e6 * compiled_env, 3)
    out["batch_over_compiled_env"] = round((1.0 / one) / compiled_env, 3)
    env_s, kernel_s = _own_kernel()
    out["batch_step_ms"], out["batch_kernel_ms"] = round(1e3 * env_s, 3), round(1e3 * kernel_s, 3)
    out["batch_over_own_kernel"] = round(env_s / kernel_s, 3)
    sync = _sync()
    out["sync_vector_env_steps_per_s"] = round(sync)
    out["batch_over_sync"] = round(many / sync, 2)
    out["targets"] = {
        "single_random_steps_per_s": 10_000,
        "batch_scaling": 1.8,
        "batch_over_own_kernel": 1.15,
        "batch_over_compiled_env": 1.15,
        "batch_over_sync": 2.5,
    }
    out["load_average"] = round(os.getloadavg()[0], 2)
    print(json.dumps(out))
    return out


if __name__ == "__main__":
    main()
