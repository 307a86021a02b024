"""belief_agents.py: POMDP and filtered agents act, reset per sub-env and round-trip files."""

import jax
import numpy as np
import pytest

from jaxlander.agents.belief_agents import (
    DQNFilterAgent,
    SarsaFilterAgent,
    SarsaPOMDPAgent,
    filter_agent,
    filter_policy,
    pomdp_agent,
    pomdp_policy,
)
from jaxlander.agents.discretize import SCHEMES
from jaxlander.agents.dqn_agent import DQNAgent
from jaxlander.agents.filter import KalmanFilter
from jaxlander.agents.qnetwork import QNetwork, init_params
from jaxlander.agents.sarsa_agent import SarsaAgent
from jaxlander.agents.saved import load_agent, save_agent_object
from jaxlander.train.eval_protocol import evaluate

SCHEME = SCHEMES["5x4y"]


@pytest.fixture(scope="module")
def sarsa():
    rng = np.random.default_rng(0)
    q = rng.normal(size=(SCHEME.n_states, 4)).astype(np.float32)
    return SarsaAgent(q, SCHEME, {"trained": "test"})


@pytest.fixture(scope="module")
def dqn():
    hidden = (16, 16)
    return DQNAgent(
        init_params(QNetwork(hidden=hidden), jax.random.key(0)), hidden, {"trained": "test"}
    )


def _obs(n, seed=1):
    rng = np.random.default_rng(seed)
    obs = (rng.normal(size=(n, 8)) * 0.15).astype(np.float32)
    obs[:, 6:] = rng.integers(0, 2, size=(n, 2))
    return obs


def _track(n, steps, seed=2):
    """Observations of landers drifting at constant vx (x moves by vx/100 a step)."""
    base = _obs(n, seed)
    out = []
    for t in range(steps):
        o = base.copy()
        o[:, 0] = base[:, 0] + t * base[:, 2] / 100
        out.append(o)
    return out


def test_zero_noise_belief_agents_act_like_the_plain_agents(sarsa, dqn):
    obs = _obs(64)
    np.testing.assert_array_equal(pomdp_agent(sarsa, 0.0).act(obs), sarsa.act(obs))
    for plain in (sarsa, dqn):
        f = filter_agent(plain, 0.0)
        for o in _track(8, 5):
            np.testing.assert_array_equal(f.act(o), plain.act(o))


def test_filter_agent_acts_on_the_filtered_x(dqn):
    f = DQNFilterAgent(dqn, noise_sd=0.1, process_var=0.0)
    ref = KalmanFilter(0.1, 0.0)
    rng = np.random.default_rng(4)
    for o in _track(6, 40):
        noisy = o.copy()
        noisy[:, 0] += rng.normal(0, 0.1, size=6)
        acts = f.act(noisy)
        seen = noisy.copy()
        seen[:, 0] = ref.update(noisy).mean
        np.testing.assert_array_equal(acts, dqn.act(seen))  # the DQN sees x replaced by the mean
    # after 40 steps the filtered x is far closer than one observation's sd
    assert np.abs(seen[:, 0] - o[:, 0]).max() < 0.1 * 4 / np.sqrt(40)


def test_reset_mask_clears_only_masked_sub_envs(sarsa, dqn):
    for agent in (SarsaFilterAgent(sarsa.q, SCHEME, 0.05), filter_agent(dqn, 0.05)):
        for o in _track(4, 20):
            agent.act(o)
        var_before = agent.filter.state.var.copy()
        agent.reset(np.array([True, False, False, True]))
        np.testing.assert_array_equal(agent.filter.state.started, [False, True, True, False])
        agent.act(_track(4, 21)[-1])
        var = agent.filter.state.var
        np.testing.assert_allclose(var[[0, 3]], 0.05**2)
        assert (var[[1, 2]] < var_before[[1, 2]]).all()


def test_pomdp_agent_differs_from_greedy_near_bin_edges(sarsa):
    obs = _obs(512)
    obs[:, 0] = np.random.default_rng(5).uniform(-0.12, 0.12, 512)
    acts = pomdp_agent(sarsa, 0.1).act(obs)
    assert acts.shape == (512,) and set(np.unique(acts)) <= {0, 1, 2, 3}
    assert (acts != sarsa.act(obs)).mean() > 0.1  # the belief changes decisions


@pytest.mark.parametrize(
    "make",
    [
        lambda s, d: SarsaPOMDPAgent(s.q, SCHEME, 0.05, info=s.info),
        lambda s, d: SarsaPOMDPAgent(s.q, SCHEME, 0.1, method="authors"),
        lambda s, d: SarsaFilterAgent(s.q, SCHEME, 0.05, process_var=3e-7, info=s.info),
        lambda s, d: SarsaFilterAgent(s.q, SCHEME, 0.1, sd_floor=0.1),
        lambda s, d: DQNFilterAgent(d, 0.1, process_var=2e-8),
    ],
)
def test_save_load_round_trip(tmp_path, sarsa, dqn, make):
    agent = make(sarsa, dqn)
    path = save_agent_object(tmp_path / "a.npz", agent)
    loaded = load_agent(path)
    assert type(loaded) is type(agent) and loaded.kind == agent.kind
    assert loaded.meta() == agent.meta()
    for key, arr in agent.arrays().items():
        np.testing.assert_array_equal(loaded.arrays()[key], arr)
    for o in _track(5, 6):  # same decisions step by step, filters included
        np.testing.assert_array_equal(loaded.act(o), agent.act(o))


def test_evaluate_runs_stateful_agents_with_resets(sarsa, dqn):
    for agent in (filter_agent(sarsa, 0.05), filter_agent(dqn, 0.05)):
        result = evaluate(agent, episodes=3, num_envs=2, noise=0.05)
        assert result.returns.shape == (3,) and np.isfinite(result.returns).all()


def test_policy_hooks_read_the_conditions_noise(sarsa, dqn):
    class Env:
        noise = 0.1

    assert pomdp_policy(sarsa, Env).noise_sd == 0.1
    assert filter_policy(dqn, Env).filter.noise_sd == 0.1
    with pytest.raises(ValueError, match="SarsaAgent"):
        pomdp_policy(dqn, Env)
    with pytest.raises(ValueError, match="noise_sd"):
        SarsaPOMDPAgent(sarsa.q, SCHEME, -1.0)
