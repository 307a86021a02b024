"""n-step transitions: the windows against a brute-force n-step sum over random episodes (ends
by termination and by truncation, autoreset steps), their checkpoint round trip, the learner's
use of the stored discount, and a config at n = 1 keeping its hashed form."""

from dataclasses import replace

import jax
import numpy as np
import pytest

from jaxlander.agents import replay
from jaxlander.agents.dqn_learner import LearnerSpec, make_learner
from jaxlander.env.rollout import Transition
from jaxlander.lander import OBS_DIM
from jaxlander.train.dqn_config import DQNConfig
from jaxlander.train.nstep import NStepWindows

GAMMA = 0.9


def random_steps(num_envs: int, steps: int, seed: int):
    """(obs, action, Transition) per vector step with gymnasium's NEXT_STEP autoreset: the step
    after an episode's end is a reset step (reward 0, no transition)."""
    rng = np.random.default_rng(seed)
    obs = rng.normal(size=(num_envs, OBS_DIM)).astype(np.float32)
    reset_next = np.zeros(num_envs, bool)
    out = []
    for _ in range(steps):
        action = rng.integers(0, 4, num_envs).astype(np.int32)
        end = rng.random(num_envs) < 0.15
        terminated = end & (rng.random(num_envs) < 0.5) & ~reset_next
        truncated = end & ~terminated & ~reset_next
        nxt = rng.normal(size=(num_envs, OBS_DIM)).astype(np.float32)
        reward = np.where(reset_next, 0.0, rng.normal(size=num_envs)).astype(np.float32)
        step = Transition(nxt, reward, terminated, truncated, reset_next.copy(), {})
        out.append((obs, action, step))
        obs, reset_next = nxt, terminated | truncated
    return out


def brute_force(steps, env: int, n: int):
    """Every complete n-step transition of sub-env `env`, in start order."""
    real = [t for t, (_, _, s) in enumerate(steps) if not s.reset_step[env]]
    want = []
    for t in real:
        ret, k, u = 0.0, 0, t
        while True:
            s = steps[u][2]
            ret += GAMMA**k * float(s.reward[env])
            k += 1
            if s.terminated[env] or s.truncated[env] or k == n:
                break
            u += 1
            if u == len(steps):
                break
        if k < n and not (s.terminated[env] or s.truncated[env]):
            continue  # still waiting when the steps ran out
        obs = steps[t][0][env]
        want.append((obs, steps[t][1][env], ret, s.obs[env], bool(s.terminated[env]), GAMMA**k))
    return want


def emitted(windows: NStepWindows, steps):
    got = {e: [] for e in range(windows.num_envs)}
    for obs, action, step in steps:
        rows, valid = windows.push(obs, action, step)
        for i in np.flatnonzero(valid):
            got[i // windows.n].append(tuple(col[i] for col in rows))
    return got


@pytest.mark.parametrize("n", [2, 3, 5])
def test_windows_match_a_brute_force_n_step_sum(n):
    steps = random_steps(num_envs=3, steps=60, seed=n)
    got = emitted(NStepWindows(n, GAMMA, 3), steps)
    for env in range(3):
        want = brute_force(steps, env, n)
        assert len(want) > 20
        # one transition per real step, each start once (order: when it left the window)
        key = lambda row: row[0].tobytes()  # noqa: E731 - the start's observation names it
        got_env, want_env = sorted(got[env], key=key), sorted(want, key=key)
        assert len(got_env) == len(want_env)
        for g, w in zip(got_env, want_env):
            np.testing.assert_array_equal(g[0], w[0])
            assert g[1] == w[1] and g[4] == w[4]
            np.testing.assert_allclose(g[2], w[2], rtol=1e-5, atol=1e-6)
            np.testing.assert_array_equal(g[3], w[3])
            np.testing.assert_allclose(g[5], w[5], rtol=1e-6)
    # a truncated episode's last starts bootstrap with fewer than n rewards' discount
    assert any(not row[4] and row[5] > GAMMA**n * 1.0001 for rows in got.values() for row in rows)


def test_windows_state_round_trip_continues_identically():
    steps = random_steps(num_envs=2, steps=40, seed=7)
    a = NStepWindows(3, GAMMA, 2)
    emitted(a, steps[:17])
    arrays, slot = a.state()
    b = NStepWindows(3, GAMMA, 2)
    b.restore(arrays, slot)
    rest_a, rest_b = emitted(a, steps[17:]), emitted(b, steps[17:])
    for env in range(2):
        assert len(rest_a[env]) == len(rest_b[env]) > 0
        for ra, rb in zip(rest_a[env], rest_b[env]):
            for x, y in zip(ra, rb):
                np.testing.assert_array_equal(x, y)


def test_windows_refuse_n_below_two():
    with pytest.raises(ValueError, match="n >= 2"):
        NStepWindows(1, GAMMA, 2)


def test_td_target_uses_the_stored_discount():
    spec = LearnerSpec(hidden=(16,), gamma=GAMMA, n_step=3)
    learner = make_learner(spec)
    params = learner.init(jax.random.key(0)).params
    rng = np.random.default_rng(0)
    batch = replay.Batch(
        obs=rng.normal(size=(4, OBS_DIM)).astype(np.float32),
        action=np.zeros(4, np.int32),
        reward=np.ones(4, np.float32),
        next_obs=rng.normal(size=(4, OBS_DIM)).astype(np.float32),
        terminated=np.zeros(4, bool),
        discount=np.array([0.0, GAMMA, GAMMA**2, GAMMA**3], np.float32),
    )
    got = np.asarray(learner.td_target(params, params, batch))
    one_step = np.asarray(learner.td_target(params, params, batch._replace(discount=None)))
    np.testing.assert_allclose(got[0], 1.0)  # discount 0: the reward alone
    np.testing.assert_allclose(got[1], one_step[1], rtol=1e-6)  # discount gamma: one-step's
    v = (one_step - 1.0) / GAMMA  # the bootstrapped value itself
    np.testing.assert_allclose(got[2:], 1.0 + batch.discount[2:] * v[2:], rtol=1e-5)
    assert learner.init(jax.random.key(0)).replay.data.discount.shape == (spec.buffer_size,)


def test_n_step_one_keeps_the_hashed_config_and_the_one_step_buffer():
    assert "n_step" not in DQNConfig().to_dict()
    assert DQNConfig(n_step=3).to_dict()["n_step"] == 3
    assert (
        make_learner(LearnerSpec(hidden=(16,))).init(jax.random.key(0)).replay.data.discount is None
    )
    with pytest.raises(ValueError, match="n_step"):
        replace(DQNConfig(), n_step=0)
