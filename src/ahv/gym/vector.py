"""The batched environment: ``num_envs`` copies of ``ahv/FlexibleAHV-v0`` advanced in one compiled call.

``gymnasium.make_vec("ahv/FlexibleAHV-v0", num_envs=N, vectorization_mode="vector_entry_point")``. Each
sub-environment's closed loop is prepared like the single environment's (:func:`ahv.gym.env.new_episode`:
the same draws from the same seed) and its bundles (:meth:`ahv.sim.engine.ClosedLoop.bundles`) are copied
into arrays stacked along a leading axis. :func:`step_rows` then advances the sub-environments, blocks of
them on the cores at once (it releases the GIL; ``threads`` threads, default one per core: the caller's and
persistent workers that wait for the next step spinning in compiled code, :mod:`ahv.gym.workers`): the
action map, the loop's own kernel
(:func:`ahv.sim.closed_loop.run_steps` on views of the stacked arrays, the same compiled specialisation
the single environment runs) and the observation and reward (:func:`ahv.gym.task.observe`). No Python runs
per sub-environment on a step; only an episode's end (its reset) does.

Seeding and autoreset as Gymnasium's vector environments: ``reset(seed=s)`` seeds sub-environment ``i``
with ``s + i`` (so it gives, bit for bit, the episode the single environment gives with ``reset(seed=s +
i)``), and a sub-environment whose episode ended is reset by the next ``step`` (``AutoresetMode.NEXT_STEP``:
that step returns its first observation with reward 0, neither terminated nor truncated).
"""

from __future__ import annotations

import os
from typing import Any, NamedTuple

import numpy as np
from gymnasium.spaces import Box
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ahv._jit import kernel, plain
from ahv.errors import OK
from ahv.gym.env import make_config, new_episode, termination_info
from ahv.gym.task import N_REWARD_TERMS, OBS_CLIP, REWARD_TERMS, agent_step, observe
from ahv.gym.workers import DONE, POSTED, SPIN_LOADS, STOP, Workers, load_acquire, store_release
from ahv.sim.closed_loop import (
    PAUSED,
    LoopState,
    Scratch,
)

__all__ = ["FlexibleAHVVectorEnv", "step_rows"]

INERT = (0.0, np.inf, np.inf, 0.0)
"""A command-profile row that never acts (a step at t = inf): pads each sub-environment's profiles to one
shape (``command_at`` adds nothing for it, so the arithmetic is the single environment's)."""


class Stacked(NamedTuple):
    """The sub-environments' bundles stacked along a leading axis (one row per sub-environment)."""

    dp: np.ndarray
    base: np.ndarray
    velocity: np.ndarray
    alpha: np.ndarray
    altitude: np.ndarray
    dist: np.ndarray
    z_init: np.ndarray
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
    k1: np.ndarray
    k2: np.ndarray
    zt: np.ndarray
    u: np.ndarray
    out: np.ndarray


class Task(NamedTuple):
    """Per sub-environment: the trim, the actions and the step's outputs (and the shared task parameters)."""

    trim: np.ndarray
    actions: np.ndarray
    """The actions given to :meth:`FlexibleAHVVectorEnv.step` (input)."""
    a: np.ndarray
    """The action applied at the last step (the trim's at a reset)."""
    a_prev: np.ndarray
    tp: np.ndarray
    obs: np.ndarray
    terms: np.ndarray
    reward: np.ndarray
    status: np.ndarray
    restart: np.ndarray
    """The sub-environments whose episode begins at this step (their action is ignored; input)."""
    terminated: np.ndarray
    truncated: np.ndarray


@kernel(releases_gil=True)
def step_rows(lo, hi, model, forces_t, design_t, ctrl_t, prefilter_s, ap, timing, stacked_t, task_t,
              steps_per_action):  # fmt: skip
    """One agent step of the sub-environments ``lo`` to ``hi - 1``: :func:`ahv.gym.task.agent_step` on
    each one's views of the stacked arrays (module docstring). Writes the reward, ``terminated``,
    ``truncated`` and the loop's status; a sub-environment in ``task.restart`` (its episode begins now, the
    NEXT_STEP autoreset) keeps its first observation, reward 0. Releases the GIL: the environment's threads
    run blocks of rows on the cores at once. The bundles (the force arrays, the design model, the
    controller, :class:`Stacked`, :class:`Task`) arrive as plain tuples (:func:`ahv._jit.plain`), and each
    row's are passed on as plain tuples, the single environment's specialisation of the agent step.
    """
    s, task = Stacked(*stacked_t), Task(*task_t)
    dt, n_steps, save_every = timing
    for i in range(lo, hi):
        if task.restart[i]:
            task.reward[i] = 0.0
            task.terminated[i] = False
            task.truncated[i] = False
            continue
        a, a_prev = task.a[i], task.a_prev[i]
        a_prev[0], a_prev[1] = a[0], a[1]
        a[0], a[1] = task.actions[i, 0], task.actions[i, 1]
        plant = (model, s.dp[i], forces_t)
        cmds = (s.base[i], s.velocity[i], s.alpha[i], s.altitude[i], prefilter_s)
        run = (dt, n_steps, save_every, s.z_init[i])
        state = (s.z[i], s.c[i], s.cdot[i], s.pre[i], s.cmd[i], s.diag[i], s.y[i], s.r[i], s.apw[i],
                 s.ints[i], s.cache[i], s.cwork[i])  # fmt: skip
        scratch = (s.k1[i], s.k2[i], s.zt[i], s.u[i])
        agent = (a, a_prev, task.trim[i], task.tp, task.obs[i], task.terms[i])
        st, reward = agent_step(plant, design_t, ctrl_t, cmds, ap, s.dist[i], run, state, scratch, s.out[i],
                                steps_per_action, agent)  # fmt: skip
        task.status[i] = st
        task.reward[i] = reward
        task.terminated[i] = st != OK and st != PAUSED
        task.truncated[i] = st == OK


@kernel(releases_gil=True)
def serve_rows(flags, done, lo, hi, args):
    """A worker thread's loop (:class:`ahv.gym.workers.Workers`): wait (spinning, the GIL released) for a
    posted step, run :func:`step_rows` on rows ``lo`` to ``hi - 1``, store the step as done, wait again.
    Returns the last completed generation after :data:`~ahv.gym.workers.SPIN_LOADS` idle loads (the thread
    then sleeps), or ``STOP``."""
    idle = 0
    while True:
        g = load_acquire(flags, POSTED)
        if g == STOP:
            return STOP
        if g != done:
            step_rows(lo, hi, *args)
            done = g
            store_release(flags, DONE, g)
            idle = 0
        else:
            idle += 1
            if idle >= SPIN_LOADS:
                return done


def _stack(loops, n_rows: int) -> Stacked:
    """Empty stacked arrays shaped like the bundles of ``loops[0]`` (profiles padded to ``n_rows``)."""
    b = loops[0].bundles()
    n = len(loops)
    st = b.state

    def like(x):
        return np.zeros((n, *np.shape(x)), dtype=np.asarray(x).dtype)

    prof = np.empty((n, n_rows, 4))
    prof[:] = INERT
    return Stacked(
        dp=like(b.plant.dp), base=like(b.cmds.base), velocity=prof.copy(), alpha=prof.copy(),
        altitude=prof.copy(), dist=like(b.dist), z_init=like(b.run.z_init), z=like(st.z), c=like(st.c),
        cdot=like(st.cdot), pre=like(st.pre), cmd=like(st.cmd), diag=like(st.diag), y=like(st.y),
        r=like(st.r), apw=like(st.apw), ints=like(st.ints), cache=like(st.cache), cwork=like(st.cwork),
        k1=like(b.scratch.k1), k2=like(b.scratch.k2), zt=like(b.scratch.zt), u=like(b.scratch.u),
        out=like(b.out),
    )  # fmt: skip


class FlexibleAHVVectorEnv(VectorEnv):
    """``num_envs`` flexible AHVs in one compiled call (module docstring; options: :class:`EnvConfig`)."""

    metadata = {"render_modes": [], "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, num_envs: int = 1, threads: int | None = None, **options: Any) -> None:
        from ahv.errors import ConfigError
        from ahv.forces.model import ForceModel

        if not isinstance(num_envs, int) or num_envs < 1:
            raise ConfigError(f"ahv/FlexibleAHV-v0 option num_envs={num_envs!r} must be an integer >= 1")
        threads = threads if threads is not None else min(num_envs, os.cpu_count() or 1)
        if not isinstance(threads, int) or threads < 1:
            raise ConfigError(f"ahv/FlexibleAHV-v0 option threads={threads!r} must be an integer >= 1")
        self.threads = threads
        """Threads that run blocks of sub-environments at once (the kernel releases the GIL): the caller's
        and ``threads - 1`` persistent workers (:class:`ahv.gym.workers.Workers`; more threads than cores
        make them spin against each other)."""
        self._workers: Workers | None = None  # started at the first step (the kernels' arguments exist then)
        bounds = np.linspace(0, num_envs, threads + 1).round().astype(int)
        self._blocks = [(int(lo), int(hi)) for lo, hi in zip(bounds[:-1], bounds[1:], strict=True) if hi > lo]
        self.config = cfg = make_config(options)
        self.num_envs = num_envs
        dtype = np.dtype(cfg.dtype)
        self.single_action_space = Box(-1.0, 1.0, shape=(2,), dtype=dtype)
        self.single_observation_space = Box(-OBS_CLIP, OBS_CLIP, shape=(cfg.n_obs,), dtype=dtype)
        self.action_space = batch_space(self.single_action_space, num_envs)
        self.observation_space = batch_space(self.single_observation_space, num_envs)
        self._force_model = ForceModel()
        self._table = None
        if cfg.force_source == "table":
            from ahv.gym.env import check_envelope
            from ahv.table import cached_table

            self._table = cached_table(self._force_model, progress=False)
            check_envelope(cfg, self._table)
        self._rngs: list[np.random.Generator] = []
        self._stacked: Stacked | None = None
        self.trim_actions = np.zeros((num_envs, 2))
        """Each sub-environment's action that holds its episode's trim inputs."""
        self.loops: list = [None] * num_envs
        """Each sub-environment's ClosedLoop of its current episode (its arrays are copied into the stacks;
        ``loops[i]`` itself is not advanced)."""

    # --- episodes ------------------------------------------------------------------------------------
    def _new(self, i: int) -> None:
        """A new episode of sub-environment ``i`` from its generator, copied into row ``i``."""
        loop, drawn, trim, a = new_episode(self.config, self._rngs[i], self._force_model, self._table)
        self.loops[i] = loop
        if self._stacked is None:
            rows = max(len(loop.bundles().cmds.velocity), 2)
            self._stacked = _stack([loop] * self.num_envs, rows)
            n, cfg = self.num_envs, self.config
            flags = {name: np.zeros(n, dtype=np.bool_) for name in ("restart", "terminated", "truncated")}
            self._task = Task(
                trim=np.zeros((n, 6)), actions=np.zeros((n, 2)), a=np.zeros((n, 2)), a_prev=np.zeros((n, 2)),
                tp=cfg.task_array(), obs=np.zeros((n, cfg.n_obs)), terms=np.zeros((n, N_REWARD_TERMS)),
                reward=np.zeros(n), status=np.zeros(n, dtype=np.int64), **flags,
            )  # fmt: skip
            self._steps_per_action = cfg.steps_per_action
            b = loop.bundles()
            self._shared = (b.plant.model, plain(b.plant.forces), plain(b.design), plain(b.ctrl),
                            b.cmds.prefilter_s, b.ap)  # fmt: skip
            self._timing = (b.run.dt, b.run.n_steps, b.run.save_every)
            self._stacked.dp.setflags(write=False)  # as DynamicModel.dp: the same compiled specialisation
            self._plain_rows = (plain(self._stacked), plain(self._task))  # step_rows' (ahv._jit.plain)
        s, b = self._stacked, loop.bundles()
        s.dp.setflags(write=True)
        s.dp[i] = b.plant.dp
        s.dp.setflags(write=False)
        s.base[i] = b.cmds.base
        for name in ("velocity", "alpha", "altitude"):
            rows = getattr(b.cmds, name)
            getattr(s, name)[i] = INERT
            getattr(s, name)[i, : len(rows)] = rows
        s.dist[i], s.z_init[i] = b.dist, b.run.z_init
        for name in LoopState._fields:
            getattr(s, name)[i] = getattr(b.state, name)
        s.out[i] = b.out
        self.trim_actions[i] = a
        self._task.trim[i] = trim
        self._task.a[i] = a
        self._task.a_prev[i] = a
        self._drawn[i] = drawn
        observe(s.y[i], s.r[i], trim, self._task.a[i], self._task.a_prev[i], False, self._task.tp,
                self._task.obs[i], self._task.terms[i])  # fmt: skip

    def reset(self, *, seed: int | list[int] | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed if isinstance(seed, int) else None)
        if seed is None:
            seeds = [None] * self.num_envs
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = list(seed)
        if len(seeds) != self.num_envs:
            from ahv.errors import ConfigError

            raise ConfigError(f"reset(seed=...): {len(seeds)} seeds for {self.num_envs} environments")
        if not self._rngs or seed is not None:
            self._rngs = [seeding.np_random(s)[0] for s in seeds]
        self._drawn: list[dict] = [{}] * self.num_envs
        for i in range(self.num_envs):
            self._new(i)
        self._task.terminated[:] = False
        self._task.truncated[:] = False
        return self._observations(), {"draw": list(self._drawn)}

    # --- steps ---------------------------------------------------------------------------------------
    def step(self, actions):
        if self._stacked is None:
            from gymnasium.error import ResetNeeded

            raise ResetNeeded("call reset() before step()")
        task = self._task
        restart = task.restart
        np.logical_or(task.terminated, task.truncated, out=restart)
        if restart.any():  # NEXT_STEP autoreset: these sub-environments start a new episode now
            for i in np.flatnonzero(restart):
                self._new(int(i))
        np.copyto(task.actions, actions, casting="unsafe")
        args = (*self._shared, self._timing, *self._plain_rows, self._steps_per_action)
        if len(self._blocks) == 1:
            step_rows(0, self.num_envs, *args)
        else:  # the first block on this thread, the others on the persistent workers
            if self._workers is None:
                self._workers = Workers(serve_rows, step_rows, self._blocks, args)
            self._workers.run()
        terms = task.terms.copy()
        infos: dict[str, Any] = {"reward_terms": {k: terms[:, j] for j, k in enumerate(REWARD_TERMS)}}
        terminated = task.terminated.copy()
        if terminated.any():
            infos["termination"] = [
                self._termination(int(i)) if terminated[i] else None for i in range(self.num_envs)
            ]
            infos["_termination"] = terminated.copy()
        return self._observations(), task.reward.copy(), terminated, task.truncated.copy(), infos

    def _termination(self, i: int) -> dict[str, Any]:
        """``info["termination"]`` of sub-environment ``i`` (the single environment's, from its row)."""
        from ahv.sim.engine import ClosedLoop

        loop: ClosedLoop = self.loops[i]
        b = loop.bundles()
        for name in LoopState._fields:  # bring the row back into the episode's loop to describe its end
            getattr(b.state, name)[...] = getattr(self._stacked, name)[i]
        for name in Scratch._fields:
            getattr(b.scratch, name)[...] = getattr(self._stacked, name)[i]
        return termination_info(loop.describe_stop(int(self._task.status[i])))

    def close(self, **kwargs: Any) -> None:
        if self._workers is not None:
            self._workers.close()
            self._workers = None
        super().close(**kwargs)

    def _observations(self) -> np.ndarray:
        return self._task.obs.astype(self.single_observation_space.dtype)
