"""The one-step observation history: its features, the stateful agent that acts on them, its
saved file, the learner's wider input, and the training loop's and demonstrations' rows."""

from dataclasses import replace

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlander.agents import replay
from jaxlander.agents.belief_agents import filter_agent
from jaxlander.agents.dqn_agent import DQNAgent, HistoryDQNAgent, dqn_agent
from jaxlander.agents.dqn_learner import LearnerSpec, make_learner
from jaxlander.agents.history import (
    DELTA_SCALE,
    HISTORY_DIM,
    NoHistory,
    ObservationHistory,
    make_history,
)
from jaxlander.agents.qnetwork import QNetwork, init_params
from jaxlander.agents.saved import load_agent, save_agent_object
from jaxlander.train.demonstrations import collect_demonstrations
from jaxlander.train.dqn_config import DQNConfig, preset
from jaxlander.train.dqn_trainer import train_dqn
from jaxlander.train.eval_protocol import evaluate


def obs_of(rows, seed=0):
    return np.random.default_rng(seed).normal(size=(rows, 8)).astype(np.float32)


def test_features_are_the_observation_its_scaled_change_and_the_last_action():
    memory = ObservationHistory(3)
    first, second = obs_of(3, 0), obs_of(3, 1)
    f = memory.features(first)
    assert f.shape == (3, HISTORY_DIM) == (3, 20) and f.dtype == np.float32
    np.testing.assert_array_equal(f[:, :8], first)
    assert not f[:, 8:].any()  # no previous step at an episode's first: zeros
    reset_step = np.array([False, True, False])  # sub-env 1 starts a new episode
    g = memory.advance(first, np.array([2, 1, 0]), second, reset_step)
    np.testing.assert_array_equal(g[:, :8], second)
    np.testing.assert_allclose(g[[0, 2], 8:16], (second - first)[[0, 2]] * DELTA_SCALE, rtol=1e-6)
    np.testing.assert_array_equal(g[[0, 2], 16:], np.eye(4)[[2, 0]])
    assert not g[1, 8:].any()  # forgotten on its autoreset step
    assert memory.features(second).tolist() == g.tolist()  # features leave the state alone
    memory.reset(None)
    assert not memory.features(second)[:, 8:].any()


def test_the_history_refuses_observations_of_another_batch_and_no_history_is_the_obs():
    with pytest.raises(
        ValueError, match=r"history of 3 sub-envs got observations of shape \(2, 8\)"
    ):
        ObservationHistory(3).features(obs_of(2))
    plain = make_history(False, 3)
    assert isinstance(plain, NoHistory) and isinstance(make_history(True, 3), ObservationHistory)
    obs = obs_of(3)
    np.testing.assert_array_equal(plain.advance(obs_of(3, 5), [0, 1, 2], obs, [False] * 3), obs)


def history_params(seed=0, hidden=(16, 16)):
    return init_params(QNetwork(hidden=hidden), jax.random.key(seed), HISTORY_DIM)


def test_the_history_agent_acts_on_the_features_of_its_own_last_step_and_forgets_on_reset():
    params = history_params()
    agent = dqn_agent(params, (16, 16), history=True)
    assert isinstance(agent, HistoryDQNAgent)
    first, second = obs_of(4, 0), obs_of(4, 1)
    memory = ObservationHistory(4)
    want_first = agent.greedy(memory.features(first))
    np.testing.assert_array_equal(agent.act(first), want_first)
    memory.record(first, want_first)
    np.testing.assert_array_equal(agent.act(second), agent.greedy(memory.features(second)))
    agent.reset(np.array([True, False, False, False]))
    memory.record(second, agent.greedy(memory.features(second)))
    memory.reset(np.array([True, False, False, False]))
    np.testing.assert_array_equal(agent.act(first), agent.greedy(memory.features(first)))
    with pytest.raises(ValueError):  # a history network does not take the bare observation
        agent.greedy(first)


def test_a_saved_history_agent_loads_as_one_and_acts_the_same_through_an_episode(tmp_path):
    agent = dqn_agent(history_params(1), (16, 16), info={"seed": 2}, history=True)
    loaded = load_agent(save_agent_object(tmp_path / "h.npz", agent))
    assert isinstance(loaded, HistoryDQNAgent)
    assert loaded.meta() == {"hidden": [16, 16], "history": True, "seed": 2}
    assert (
        "history"
        not in DQNAgent(init_params(QNetwork(hidden=(16, 16)), jax.random.key(0)), (16, 16)).meta()
    )
    a = evaluate(agent, episodes=4, seed=3, num_envs=2)
    b = evaluate(loaded, episodes=4, seed=3, num_envs=2)
    np.testing.assert_array_equal(a.returns, b.returns)
    plain = DQNAgent(init_params(QNetwork(hidden=(16, 16)), jax.random.key(0)), (16, 16))
    meta = {**plain.meta(), "history": True}  # a header that lies about the input width
    from jaxlander.agents.dqn_agent import from_saved

    with pytest.raises(ValueError, match="Dense_0/kernel has shape"):
        from_saved(plain.arrays(), meta)


def test_the_filter_policy_over_a_history_agent_forgets_both_memories():
    agent = filter_agent(dqn_agent(history_params(), (16, 16), history=True), noise_sd=0.05)
    agent.act(obs_of(2))
    agent.reset(None)
    assert agent.dqn._memory is None
    # the same agent twice over the same episodes: the memories really are cleared
    first = evaluate(agent, episodes=2, seed=0, num_envs=2, noise=0.05).returns
    np.testing.assert_array_equal(
        first, evaluate(agent, episodes=2, seed=0, num_envs=2, noise=0.05).returns
    )


def test_history_is_left_out_of_the_hashed_dict_and_must_be_a_bool():
    assert "history" not in DQNConfig().to_dict()
    assert DQNConfig(history=True).to_dict()["history"] is True
    assert LearnerSpec().obs_dim == 8 and LearnerSpec(history=True).obs_dim == HISTORY_DIM
    with pytest.raises(ValueError, match="history must be true or false, got 1"):
        LearnerSpec(history=1)


def probe_batch():
    """Two starts with the same observation; which action pays shows only in the change since
    the last step (columns 8-15): a plain network cannot tell them apart."""
    obs = np.zeros((8, HISTORY_DIM), np.float32)
    obs[:4, 8] = 1.0
    obs[4:, 8] = -1.0
    action = np.tile(np.arange(4, dtype=np.int32), 2)
    good = np.where(np.arange(8) < 4, 0, 1)
    return replay.Batch(
        obs=obs,
        action=action,
        reward=(action == good).astype(np.float32),
        next_obs=np.zeros_like(obs),
        terminated=np.ones(8, bool),
    )


@pytest.mark.slow
def test_a_history_learner_learns_what_only_the_change_since_the_last_step_shows():
    spec = LearnerSpec(
        hidden=(16, 16), history=True, buffer_size=64, lr=1e-2, grad_steps=400, batch_size=32
    )
    learner = make_learner(spec)
    batch = probe_batch()
    state = learner.store(learner.init(jax.random.key(0)), batch, jnp.ones(8, bool))
    state, _ = jax.jit(learner.update)(state, batch, jnp.zeros(8, bool))
    q = np.asarray(QNetwork(hidden=(16, 16)).apply(state.params, batch.obs[[0, 4]]))
    assert q.argmax(axis=1).tolist() == [0, 1]
    np.testing.assert_allclose(q[[0, 1], [0, 1]], 1.0, atol=0.1)
    with pytest.raises(AssertionError):  # the bare observation is refused, not broadcast
        jax.jit(learner.update)(state, replace_obs(batch, 8), jnp.ones(8, bool))


def replace_obs(batch, width):
    return batch._replace(obs=batch.obs[:, :width], next_obs=batch.next_obs[:, :width])


def test_the_demonstrations_rows_are_history_features_of_the_controllers_own_steps():
    plain, _ = collect_demonstrations(2, {}, num_envs=2)
    rows, _ = collect_demonstrations(2, {}, num_envs=2, history=True)
    assert rows.obs.shape == (plain.obs.shape[0], HISTORY_DIM)
    np.testing.assert_array_equal(rows.obs[:, :8], plain.obs)
    np.testing.assert_array_equal(rows.action, plain.action)
    # every next input holds the change from its own start and the action taken there
    np.testing.assert_allclose(
        rows.next_obs[:, 8:16], (rows.next_obs[:, :8] - rows.obs[:, :8]) * DELTA_SCALE, atol=1e-5
    )
    np.testing.assert_array_equal(rows.next_obs[:, 16:].argmax(axis=1), rows.action)
    firsts = ~rows.obs[:, 16:].any(axis=1)  # each sub-env's episodes' first steps
    assert firsts.sum() == 2 and not rows.obs[firsts, 8:].any()


@pytest.mark.slow
def test_training_on_the_history_stores_features_and_saves_history_agents():
    config = replace(
        preset("fast", total_steps=1200, learning_starts=300, eval_episodes=2, eval_gap=600),
        hidden=(16, 16),
        history=True,
        eval_threshold=-1e9,
        envs_per_seed=2,
    )
    result = train_dqn(config, [0, 1], {}, progress=False)
    agents = [run.agent for run in result.runs]
    assert all(isinstance(a, HistoryDQNAgent) for a in agents)
    assert all(run.evaluations for run in result.runs)
    assert result.runs[0].agent.params["params"]["Dense_0"]["kernel"].shape == (HISTORY_DIM, 16)
    again = train_dqn(config, [0, 1], {}, progress=False)  # determinism under the seeds
    for a, b in zip(agents, (run.agent for run in again.runs)):
        for k, v in a.arrays().items():
            np.testing.assert_array_equal(v, b.arrays()[k])


@pytest.mark.slow
def test_train_dqn_history_flag_saves_a_history_agent(tmp_path):
    from tiny_runs import train_tiny_dqn

    config, agent = train_tiny_dqn(tmp_path / "run", "--history")
    assert config["history"] is True
    assert isinstance(agent, HistoryDQNAgent) and agent.act(obs_of(3)).shape == (3,)


def test_bench_dqn_micro_times_the_history_step_beside_the_act_call():
    from jaxlander.bench.dqn_solve import micro

    small = {"hidden": (8, 8), "envs_per_seed": 2}
    figures = micro(preset("fast", history=True, **small), repeats=2)
    assert figures["history_step_2envs_us"] > 0 and figures["act_call_2envs_us"] > 0
    assert "history_step_2envs_us" not in micro(preset("fast", **small), repeats=2)


def test_the_velocities_change_holds_only_vx_vy_and_the_angular_velocity():
    memory = ObservationHistory(2, "velocities")
    first, second = obs_of(2, 0), obs_of(2, 1)
    memory.record(first, [3, 1])
    f = memory.features(second)
    assert (
        f.shape == (2, 8 + 3 + 4)
        and LearnerSpec(history=True, history_change="velocities").obs_dim == 15
    )
    np.testing.assert_allclose(f[:, 8:11], (second - first)[:, [2, 3, 5]] * DELTA_SCALE, rtol=1e-6)
    np.testing.assert_array_equal(f[:, 11:], np.eye(4)[[3, 1]])
    with pytest.raises(ValueError, match=r"must be one of \['all', 'velocities'\].*got 'x'"):
        ObservationHistory(2, "x")
    with pytest.raises(ValueError, match="history_change 'velocities' needs history true"):
        LearnerSpec(history_change="velocities")
    assert "history_change" not in DQNConfig(history=True).to_dict()
    assert (
        DQNConfig(history=True, history_change="velocities").to_dict()["history_change"]
        == "velocities"
    )


def test_a_saved_velocities_history_agent_keeps_its_layout(tmp_path):
    params = init_params(QNetwork(hidden=(16, 16)), jax.random.key(0), 15)
    agent = dqn_agent(params, (16, 16), history=True, history_change="velocities")
    loaded = load_agent(save_agent_object(tmp_path / "v.npz", agent))
    assert loaded.meta() == {"hidden": [16, 16], "history": True, "history_change": "velocities"}
    obs = obs_of(3)
    np.testing.assert_array_equal(agent.act(obs), loaded.act(obs))
    np.testing.assert_array_equal(agent.act(obs * 2), loaded.act(obs * 2))
    rows, _ = collect_demonstrations(1, {}, num_envs=1, history=True, history_change="velocities")
    assert rows.obs.shape[1] == 15
