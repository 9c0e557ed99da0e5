"""ahv.gym: Gymnasium's own checker on the environment, seeded determinism, the batched environment against
the single one, terminations, the paper's controller as a policy, and bad options.

The judge of the API is ``gymnasium.utils.env_checker.check_env``; the oracle of the physics is
``simulate()`` (the paper's controller flown through the environment at a 1-ms agent step reproduces fig3
within the fingerprints' tolerance, tests/test_fingerprints.py).
"""

from __future__ import annotations

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

import ahv.gym  # noqa: E402 - after the skip: registers the environment
from ahv.errors import ConfigError  # noqa: E402
from ahv.gym.env import FlexibleAHVEnv  # noqa: E402
from ahv.gym.policies import ControllerPolicy, make_policy  # noqa: E402
from ahv.gym.vector import FlexibleAHVVectorEnv  # noqa: E402
from compare import assert_ulp  # noqa: E402

NEAR_TRIM = np.array([0.436, 0.0546])
"""An action near the M 8 / 26 km trim (elevator 13.1 deg, Phi ~0.29 of a 0.55 limit)."""


@pytest.mark.parametrize(
    "options", [{}, {"dispersions": True}, {"measure_flex": True, "task": "velocity_alpha"}]
)
def test_gymnasiums_checker_passes(options):
    from gymnasium.utils.env_checker import check_env

    check_env(FlexibleAHVEnv(episode_s=1.0, **options), skip_render_check=True)
    env = gymnasium.make(ahv.gym.ENV_ID, episode_s=1.0, **options)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert env.observation_space.contains(obs) and set(info) >= {"measurements", "commands", "draw"}


def _episode(env, seed, actions):
    out = []
    obs, _ = env.reset(seed=seed)
    out.append(obs)
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, term, trunc))
        if term or trunc:
            break
    return out


def test_the_same_seed_gives_the_same_episode():
    actions = NEAR_TRIM + np.random.default_rng(0).uniform(-0.05, 0.05, (300, 2))
    a = _episode(FlexibleAHVEnv(dispersions=True), 5, actions)
    b = _episode(FlexibleAHVEnv(dispersions=True), 5, actions)
    assert len(a) == len(b) > 100
    np.testing.assert_array_equal(a[0], b[0])
    for x, y in zip(a[1:], b[1:], strict=True):
        np.testing.assert_array_equal(x[0], y[0])
        assert x[1:] == y[1:]
    c = _episode(FlexibleAHVEnv(dispersions=True), 6, actions)  # another seed: another episode
    assert not np.array_equal(a[0], c[0])


def test_each_sub_environment_is_the_single_environment_bit_for_bit():
    """reset(seed=s) of the batched env seeds sub-environment i with s + i: it gives the episode of the single
    env reset with s + i -- observations, rewards, terminations -- through an episode's end and the
    autoreset that follows (Gymnasium's NEXT_STEP mode). Bit for bit on this machine (the batched kernel
    calls the single env's compiled agent step with the same flags, no fast-math); asserted within
    :data:`compare.MAX_ULP` ulps, like every comparison of separately compiled kernels (tests/compare.py)."""
    n, seed = 3, 40
    venv = gymnasium.make_vec(ahv.gym.ENV_ID, num_envs=n, vectorization_mode="vector_entry_point",
                              episode_s=1.0, dispersions=True)  # fmt: skip
    assert isinstance(venv.unwrapped, FlexibleAHVVectorEnv)
    singles = [FlexibleAHVEnv(episode_s=1.0, dispersions=True) for _ in range(n)]
    rng = np.random.default_rng(1)
    obs, _ = venv.reset(seed=seed)
    sobs = [env.reset(seed=seed + i)[0] for i, env in enumerate(singles)]
    assert_ulp(obs, np.array(sobs))
    done = np.zeros(n, dtype=bool)
    ends = 0
    for _ in range(230):  # 1-s episodes of 100 agent steps: two autoresets each
        actions = NEAR_TRIM + rng.uniform(-0.3, 0.3, (n, 2))
        obs, rew, term, trunc, info = venv.step(actions)
        for i, env in enumerate(singles):
            if done[i]:  # the batched env restarted it at this step: the single env's next episode
                o, _ = env.reset()
                r, te, tr = 0.0, False, False
            else:
                o, r, te, tr, sinfo = env.step(actions[i])
                if te:
                    assert info["termination"][i] == sinfo["termination"]
            assert_ulp(obs[i], o)
            assert_ulp(rew[i], r)
            assert (term[i], trunc[i]) == (te, tr)
        done = term | trunc
        ends += int(done.sum())
    assert ends >= 2 * n


def test_an_envelope_exit_terminates_and_names_the_variable():
    env = FlexibleAHVEnv()
    env.reset(seed=1)
    for _ in range(500):  # full nose-up elevator: alpha leaves the table
        obs, r, term, trunc, info = env.step(np.array([-1.0, 0.0]))
        if term or trunc:
            break
    assert term and not trunc
    t = info["termination"]
    assert t["reason"] == "envelope" and t["variable"] in (
        "alpha_deg",
        "eta_f",
        "eta_a",
        "mach",
        "altitude_m",
    )
    assert t["value"] > t["valid_range"][1] or t["value"] < t["valid_range"][0]
    assert info["reward_terms"]["terminal"] == -10.0
    with pytest.raises(gymnasium.error.ResetNeeded):
        env.step(np.zeros(2))


def test_a_full_length_episode_is_truncated_not_terminated():
    env = FlexibleAHVEnv(episode_s=0.5, command=(0.0, 0.0))
    obs, info = env.reset(seed=0)
    policy = make_policy("ptsmc")
    policy.reset(env)
    n = 0
    while True:
        obs, r, term, trunc, info = env.step(policy(obs, info))
        n += 1
        if term or trunc:
            break
    assert trunc and not term and n == 50 and info["t_s"] == pytest.approx(0.5)
    assert "termination" not in info


@pytest.mark.slow
def test_the_paper_controller_as_a_policy_flies_fig3():
    """fig3's condition and commands, a 1-ms agent step: the paper's controller through the environment
    (its commands mapped to actions and back) reproduces ``simulate(fig3)`` within the closed-loop tests'
    tolerance: every pinned channel of tests/test_fingerprints.py (V and alpha among them) at the
    fingerprint times within ``RTOL`` = 1e-7 of its scale. Measured: <= 2.7e-10, the size of the two-ulp
    spread there (3.2e-10). Between 72 and 85 s fig3 amplifies last bits (a two-ulp change of V0 moves
    alpha by 6e-7 of its range there, the action map's per-step roundings by 6e-6), so the whole record is
    not compared sample by sample."""
    from ahv.sim.scenario import load_scenario
    from ahv.sim.simulate import simulate
    from test_fingerprints import CHANNELS, RTOL, fingerprint

    env = FlexibleAHVEnv(task="velocity_alpha", command=(50.0, 1.0), agent_step_s=0.001, episode_s=100.0,
                         save_rate_hz=100.0)  # fmt: skip
    obs, info = env.reset(seed=0)
    policy = ControllerPolicy("ptsmc")
    policy.reset(env)
    while True:
        obs, r, term, trunc, info = env.step(policy(obs, info))
        if term or trunc:
            break
    assert trunc
    flown, ref = fingerprint(env.loop.result()), fingerprint(simulate(load_scenario("fig3")))
    assert flown["t_s"] == ref["t_s"] == [1.0, 10.0, 50.0, 100.0]
    for c in CHANNELS:
        np.testing.assert_allclose(flown[c]["values"], ref[c]["values"], rtol=0, atol=RTOL * ref[c]["scale"],
                                   err_msg=c)  # fmt: skip


@pytest.mark.parametrize(
    ("options", "needle"),
    [
        ({"task": "pitch"}, "task: Input should be 'velocity_altitude' or 'velocity_alpha'"),
        ({"agent_step_s": 0.0015}, "agent_step_s=0.0015 must be a positive multiple of dt_s=0.001"),
        ({"dh_range_m": (-500.0, 15_000.0)}, "h_cmd = 41000 m is outside the force table's altitude range"),
        ({"dV_range_m_s": (-100.0, 1_000.0)}, "dV_range_m_s: V_cmd = 3392.45 m/s (Mach 11.3)"),
        ({"dh_range_m": (100.0, -100.0)}, "dh_range_m=(100, -100) must be finite with low <= high"),
        ({"reward": {"V": -1.0}}, "reward.V: Input should be greater than or equal to 0"),
        ({"volume": 3}, "volume: Extra inputs are not permitted"),
    ],
)
def test_bad_options_are_one_line_naming_the_option(options, needle):
    with pytest.raises(ConfigError, match="ahv/FlexibleAHV-v0") as info:
        gymnasium.make(ahv.gym.ENV_ID, **options)
    assert needle in str(info.value) and "\n" not in str(info.value)
    with pytest.raises(ConfigError, match="num_envs=0"):
        FlexibleAHVVectorEnv(num_envs=0)
    with pytest.raises(ConfigError, match="policy controller='pid'"):
        ControllerPolicy("pid")


def test_the_vector_env_declares_its_autoreset_mode():
    from gymnasium.vector import AutoresetMode

    venv = FlexibleAHVVectorEnv(num_envs=2, episode_s=0.1)
    assert venv.metadata["autoreset_mode"] is AutoresetMode.NEXT_STEP
    obs, info = venv.reset(seed=0)
    assert obs.shape == (2, 13) and venv.observation_space.contains(obs)
    venv.close()


def test_the_usual_wrappers_run_on_the_single_and_the_batched_env():
    """TimeLimit, NormalizeObservation and RecordEpisodeStatistics (docs/gym.md): the episode is cut at the
    wrapper's step limit and its statistics are the sum of the rewards and the step count."""
    from gymnasium.wrappers import NormalizeObservation, RecordEpisodeStatistics, TimeLimit
    from gymnasium.wrappers.vector import RecordEpisodeStatistics as VectorRecord

    env = RecordEpisodeStatistics(NormalizeObservation(TimeLimit(gymnasium.make(ahv.gym.ENV_ID), 30)))
    obs, info = env.reset(seed=3)
    total, n, term, trunc = 0.0, 0, False, False
    while not (term or trunc):
        obs, r, term, trunc, info = env.step(NEAR_TRIM)
        total += r
        n += 1
    assert trunc and not term and n == 30
    assert info["episode"]["l"] == 30 and info["episode"]["r"] == pytest.approx(total)
    venv = VectorRecord(
        gymnasium.make_vec(ahv.gym.ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", episode_s=0.1)
    )
    venv.reset(seed=0)
    for _ in range(10):
        obs, r, term, trunc, info = venv.step(np.tile(NEAR_TRIM, (2, 1)))
    assert trunc.all() and list(info["episode"]["l"]) == [10, 10]


def test_linear_policy_at_zero_is_the_trim_hold_and_evaluation_is_seeded(tmp_path):
    """ARS starts from W = 0: that LinearPolicy holds the trim action, so its evaluation equals TrimPolicy's
    episode for episode; a saved policy loads back to the same actions; a bad shape is one clear error."""
    from ahv.gym.evaluate import evaluate
    from ahv.gym.policies import LinearPolicy, TrimPolicy

    n_obs = FlexibleAHVEnv().observation_space.shape[0]
    zero = LinearPolicy(np.zeros((2, n_obs)))
    a, b = (evaluate(p, n_episodes=2, seed=5, tail_s=0.5, episode_s=1.0) for p in (zero, TrimPolicy()))
    for k in a.metrics:
        np.testing.assert_array_equal(a.metrics[k], b.metrics[k], err_msg=k)
    assert a.truncated.all() and a.summary()["flown_to_end"] == 1.0
    assert (a.metrics["return"] > 0).all()  # the tracking terms are positive, nothing ended
    rng = np.random.default_rng(0)
    w = LinearPolicy(rng.normal(size=(2, n_obs)), rng.normal(size=n_obs), rng.uniform(0.5, 2, n_obs))
    w.save(tmp_path / "p.npz")
    back = LinearPolicy.load(tmp_path / "p.npz")
    obs, trim = rng.normal(size=(4, n_obs)), rng.uniform(-0.5, 0.5, (4, 2))
    np.testing.assert_array_equal(back.actions(obs, trim), w.actions(obs, trim))
    with pytest.raises(ConfigError, match=r"shape \(2, n_obs\), not \(3, 13\)"):
        LinearPolicy(np.zeros((3, 13)))


def test_worker_threads_sleep_when_idle_wake_for_the_next_step_and_stop_on_close():
    """The batched env's persistent workers (ahv.gym.workers): a step after the workers fell asleep gives
    what one thread gives (the same compiled rows: asserted within ulps, tests/compare.py), and close()
    ends the threads."""
    import time

    two, one = FlexibleAHVVectorEnv(num_envs=4, threads=2), FlexibleAHVVectorEnv(num_envs=4, threads=1)
    for v in (two, one):
        v.reset(seed=3)
    actions = np.tile(NEAR_TRIM, (4, 1))
    assert_ulp(two.step(actions)[0], one.step(actions)[0])
    workers = two._workers  # noqa: SLF001
    assert workers is not None and all(t.is_alive() for t in workers._threads)  # noqa: SLF001
    deadline = time.monotonic() + 10.0
    while not workers.flags[:, 2].all() and time.monotonic() < deadline:  # asleep after their spin
        time.sleep(0.01)
    assert workers.flags[:, 2].all(), "the idle workers did not go to sleep"
    for _ in range(3):
        assert_ulp(two.step(actions)[0], one.step(actions)[0])
    two.close()
    assert not any(t.is_alive() for t in workers._threads)  # noqa: SLF001


def test_an_error_in_a_worker_block_reaches_the_caller_and_the_workers_go_on():
    """A worker's exception is raised by the step that ran it (never a hang, never lost in a thread); the
    next step runs. A Python serve loop stands in for the compiled one (the same protocol)."""
    from ahv.gym.workers import DONE, POSTED, STOP, Workers

    out, fail = np.zeros(4), [True]

    def step(lo, hi, out):
        if lo > 0 and fail[0]:  # the worker's block, the first time
            fail[0] = False
            raise ValueError("block 1 failed")
        out[lo:hi] += 1.0

    def serve(flags, done, lo, hi, args):
        for _ in range(100_000):
            g = int(flags[POSTED])
            if g == STOP:
                return STOP
            if g != done:
                step(lo, hi, *args)
                flags[DONE] = done = g
        return done

    workers = Workers(serve, step, [(0, 2), (2, 4)], (out,))
    with pytest.raises(ValueError, match="block 1 failed"):
        workers.run()
    workers.run()
    assert out.tolist() == [2.0, 2.0, 1.0, 1.0]
    workers.close()
