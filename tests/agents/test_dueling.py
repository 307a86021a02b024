"""The dueling Q-network: Q = V + A - mean(A), its hashed config, saved files and a probe."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlander.agents import replay
from jaxlander.agents.dqn_agent import DQNAgent
from jaxlander.agents.dqn_learner import LearnerSpec, make_learner
from jaxlander.agents.qnetwork import QNetwork, flatten_params, init_params
from jaxlander.agents.saved import AgentFileError, load_agent, save_agent, save_agent_object
from jaxlander.train.dqn_config import DQNConfig


def dueling_params(seed=0):
    return init_params(QNetwork(hidden=(16, 16), dueling=True), jax.random.key(seed))


def test_q_is_the_value_plus_the_advantage_less_its_mean():
    params = dueling_params()
    flat = flatten_params(params)
    assert {k.split("/")[1] for k in flat} == {"Dense_0", "Dense_1", "value", "advantage"}
    obs = np.random.default_rng(0).normal(size=(5, 8)).astype(np.float32)
    h = obs
    for layer in ("Dense_0", "Dense_1"):
        h = np.maximum(h @ flat[f"params/{layer}/kernel"] + flat[f"params/{layer}/bias"], 0)
    value = h @ flat["params/value/kernel"] + flat["params/value/bias"]
    advantage = h @ flat["params/advantage/kernel"] + flat["params/advantage/bias"]
    q = np.asarray(QNetwork(hidden=(16, 16), dueling=True).apply(params, obs))
    np.testing.assert_allclose(q, value + advantage - advantage.mean(1, keepdims=True), atol=1e-5)
    np.testing.assert_allclose(q.mean(1), value[:, 0], atol=1e-5)


def test_the_plain_network_keeps_its_hash_and_dueling_must_be_a_bool():
    assert "dueling" not in DQNConfig().to_dict()  # the cells hashed before it keep their hash
    assert DQNConfig(dueling=True).to_dict()["dueling"] is True
    with pytest.raises(ValueError, match="dueling must be true or false, got 'yes'"):
        LearnerSpec(dueling="yes")


def test_a_saved_dueling_agent_loads_as_one_and_a_plain_one_as_before(tmp_path):
    agent = DQNAgent(dueling_params(), (16, 16), info={"seed": 3}, dueling=True)
    loaded = load_agent(save_agent_object(tmp_path / "d.npz", agent))
    obs = np.random.default_rng(1).normal(size=(20, 8)).astype(np.float32)
    assert loaded.dueling and loaded.meta() == {"hidden": [16, 16], "dueling": True, "seed": 3}
    np.testing.assert_allclose(loaded.q_values(obs), agent.q_values(obs), atol=1e-6)
    plain = make_learner(LearnerSpec(hidden=(16, 16), buffer_size=8)).init(jax.random.key(0))
    plain_agent = DQNAgent(plain.params, (16, 16))
    assert "dueling" not in plain_agent.meta()
    assert not load_agent(save_agent_object(tmp_path / "p.npz", plain_agent)).dueling
    # a header that says plain over a dueling network's arrays is refused, not half-loaded
    save_agent(tmp_path / "lie.npz", "dqn", agent.arrays(), {"hidden": [16, 16]})
    with pytest.raises(AgentFileError):
        load_agent(tmp_path / "lie.npz")


@pytest.mark.slow
def test_a_dueling_learner_learns_the_two_step_probe():
    """s0 -> s1 -> end, reward 0 then 1, every action alike: Q(s1) = 1, Q(s0) = gamma."""
    s0, s1, end = np.zeros(8), np.ones(8), np.full(8, 2.0)
    batch = replay.Batch(
        obs=np.stack([s0] * 4 + [s1] * 4).astype(np.float32),
        action=np.arange(8, dtype=np.int32) % 4,
        reward=np.array([0] * 4 + [1] * 4, np.float32),
        next_obs=np.stack([s1] * 4 + [end] * 4).astype(np.float32),
        terminated=np.array([False] * 4 + [True] * 4),
    )
    spec = LearnerSpec(
        hidden=(16, 16),
        buffer_size=256,
        dueling=True,
        lr=1e-2,
        gamma=0.5,
        grad_steps=800,
        batch_size=32,
        target_update=20,
        loss="mse",
    )
    learner = make_learner(spec)
    valid = jnp.ones(8, bool)
    state = learner.store(learner.init(jax.random.key(0)), batch, valid)
    state, _ = jax.jit(learner.update)(state, batch, jnp.zeros(8, bool))
    q = DQNAgent(state.params, (16, 16), dueling=True).q_values
    np.testing.assert_allclose(q(s1[None].astype(np.float32)), 1.0, atol=0.05)
    np.testing.assert_allclose(q(s0[None].astype(np.float32)), 0.5, atol=0.05)


@pytest.mark.slow
def test_train_dqn_dueling_saves_a_dueling_agent(tmp_path):
    from tiny_runs import train_tiny_dqn

    config, agent = train_tiny_dqn(tmp_path / "run", "--dueling")
    assert config["dueling"] is True
    assert agent.dueling and agent.act(np.zeros((3, 8), np.float32)).shape == (3,)
