"""The condition inputs of a condition-aware DQN (agents/condition_input.py): what the estimator
reads off an episode, the oracle's features, and the same inputs in training and in the agent."""

import numpy as np
import pytest

from jaxlander.agents.condition_input import (
    ESTIMATE_DIM,
    ORACLE_DIM,
    ConditionTracker,
    estimator_features,
    input_dim,
    oracle_features,
)
from jaxlander.env.forces import FORCE_REGIMES
from jaxlander.env.make import make_vec_env
from jaxlander.env.options import EnvOptions

REGIMES = {name: (spec.mean, spec.sd) for name, spec in FORCE_REGIMES.items()}


def _statistics(options: EnvOptions, steps: int = 150, envs: int = 16) -> np.ndarray:
    """The estimator's features after `steps` random actions (the trainer's order of calls),
    averaged over the sub-envs still in their first episode."""
    env = make_vec_env(envs, options=options, backend="lean")
    obs, _ = env.reset(seed=list(range(envs)))
    tracker, rng = ConditionTracker("estimated"), np.random.default_rng(0)
    tracker.augment(obs)
    alive = np.ones(envs, bool)
    for _ in range(steps):
        actions = rng.integers(0, 4, envs)
        tracker.acted(actions)
        obs, _, terminated, truncated, _ = env.step(actions)
        alive &= ~(terminated | truncated)
        features = tracker.augment(obs)[:, 8:]
    env.close()
    return features[alive].mean(axis=0) if alive.any() else features.mean(axis=0)


def test_the_estimator_reads_engine_failure_and_force_off_the_episode():
    clean = _statistics(EnvOptions.build())
    failing = _statistics(EnvOptions.build(failure=0.5))
    large = _statistics(EnvOptions.build(force="large"))
    # features: noop mean dvx, dvy, sd dvx, sd dvy, main mean dvy, sd, side mean turn, sd, counts
    assert failing[4] < 0.75 * clean[4]  # the main engine pushes less often
    assert failing[6] < 0.75 * clean[6]  # the side engines turn less often
    # the no-op steps spread out in y (x forces are in side-engine units: 0.6 N, not 13)
    assert large[3] > 5 * clean[3]
    assert large[1] > clean[1] + 0.1  # the force's mean (up) offsets part of gravity
    assert np.all(clean[8:] > 0)  # every kind of action was counted


def test_reset_forgets_only_the_masked_sub_envs():
    tracker = ConditionTracker("estimated")
    obs = np.zeros((2, 8), np.float32)
    tracker.augment(obs)
    tracker.acted([0, 0])
    obs[:, 3] = -0.03  # a no-op step's fall
    before = tracker.augment(obs)[:, 8:]
    assert before[0, 8] > 0 and before[1, 8] > 0  # one no-op step counted on each
    tracker.reset(np.array([True, False]))
    after = estimator_features(tracker.state)
    np.testing.assert_array_equal(after[0], np.zeros(ESTIMATE_DIM))
    np.testing.assert_array_equal(after[1], before[1])


def test_the_oracle_reads_the_mixture_info_or_a_given_condition():
    assert (input_dim("none"), input_dim("oracle"), input_dim("estimated")) == (8, 14, 19)
    tracker = ConditionTracker("oracle", REGIMES)
    info = {
        "condition_noise": np.array([0.1, 0.0]),
        "condition_failure": np.array([0.0, 0.3]),
        "condition_force": np.array(["large", "none"], dtype=object),
    }
    tracker.observe_info(info)
    got = tracker.augment(np.zeros((2, 8), np.float32))[:, 8:]
    np.testing.assert_allclose(got[0], [1.0, 0.0, 1.0, 1.0, 1.0, 1.0])  # large: mean 2, sd 5
    np.testing.assert_allclose(got[1], [0.0, 0.9, 0, 0, 0, 0])
    fixed = ConditionTracker("oracle")
    fixed.given(0.05, 0.2, FORCE_REGIMES["medium"].mean, FORCE_REGIMES["medium"].sd)
    np.testing.assert_allclose(
        fixed.augment(np.zeros((3, 8), np.float32))[:, 8:],
        np.tile(oracle_features([0.05], [0.2], [(1.0, 1.0)], [(3.0, 3.0)]), (3, 1)),
    )
    assert ORACLE_DIM == 6
    with pytest.raises(ValueError, match="needs the episode's condition"):
        ConditionTracker("oracle").augment(np.zeros((1, 8), np.float32))
    with pytest.raises(ValueError, match="needs the force regimes"):
        ConditionTracker("oracle").observe_info(info)
    with pytest.raises(ValueError, match=r"condition_input must be one of \('none', 'oracle'"):
        ConditionTracker("true")


def test_the_agent_sees_the_inputs_the_trainer_stored(monkeypatch):
    """The trainer's order of calls (train/dqn_trainer._next_inputs) and the agent's inside an
    evaluation (DQNAgent.act, eval_protocol.greedy_steps) give the same network inputs, step by
    step and across autoresets."""
    import jax

    from jaxlander.agents import dqn_agent
    from jaxlander.agents.dqn_agent import DQNAgent
    from jaxlander.agents.qnetwork import QNetwork, init_params
    from jaxlander.env.rollout import VecRollout
    from jaxlander.train.dqn_trainer import _next_inputs
    from jaxlander.train.eval_protocol import greedy_steps

    params = init_params(QNetwork(hidden=(8,)), jax.random.key(0), input_dim("estimated"))
    agent = DQNAgent(params, (8,), condition_input="estimated")
    seen = []
    real = dqn_agent._greedy
    monkeypatch.setattr(
        dqn_agent, "_greedy", lambda net, p, x: (seen.append(np.array(x)), real(net, p, x))[1]
    )
    options = EnvOptions.build(failure=0.3, force="medium")
    env = make_vec_env(3, options=options, backend="lean")
    rollout = VecRollout(env, [7, 8, 9])
    steps = [(a, s) for a, s in greedy_steps(agent, rollout, np.array([2, 2, 2]))]
    env.close()
    assert any(s.reset_step.any() for _, s in steps)  # episodes ended and restarted

    replay_env = make_vec_env(3, options=options, backend="lean")
    replay = VecRollout(replay_env, [7, 8, 9])
    tracker = ConditionTracker("estimated")
    inputs = [tracker.augment(replay.obs)]
    for actions, _ in steps:
        inputs.append(_next_inputs(tracker, actions, replay.step(actions)))
    replay_env.close()
    np.testing.assert_array_equal(np.stack(seen), np.stack(inputs[: len(seen)]))


def test_a_saved_condition_aware_dqn_drives_a_plain_gymnasium_loop(tmp_path):
    """load_agent gives back the network and its estimator: the same actions, episode after
    episode, from `reset()` and `act(observation)` alone; the file holds no pickle."""
    import jax

    from jaxlander.agents.dqn_agent import DQNAgent
    from jaxlander.agents.qnetwork import QNetwork, init_params
    from jaxlander.agents.saved import load_agent, read_agent_file, save_agent_object
    from jaxlander.env.make import make_env

    params = init_params(QNetwork(hidden=(16,)), jax.random.key(1), input_dim("estimated"))
    agent = DQNAgent(params, (16,), condition_input="estimated")
    path = save_agent_object(tmp_path / "adaptive.npz", agent)
    kind, arrays, meta = read_agent_file(path)
    assert kind == "dqn" and meta["condition_input"] == "estimated"
    assert arrays["params/Dense_0/kernel"].shape == (19, 16)  # 8 observations + 11 inputs
    loaded = load_agent(path)
    assert loaded.condition_input == "estimated"

    def episode(a, seed):
        env = make_env(failure=0.2, force="medium")
        obs, _ = env.reset(seed=seed)
        a.reset()
        actions, done = [], False
        while not done:
            actions.append(int(a.act(obs[None])[0]))
            obs, _, terminated, truncated, _ = env.step(actions[-1])
            done = terminated or truncated
        env.close()
        return actions

    for seed in (11, 12):
        assert episode(agent, seed) == episode(loaded, seed)
    first = episode(loaded, 11)
    assert episode(loaded, 11) == first  # reset() forgets the last episode's statistics


@pytest.mark.slow
def test_a_trained_oracle_is_evaluated_under_the_mixture_as_trained_and_as_saved(tmp_path):
    """The agents a train cell evaluates under its mixture (the trainer's, and the saved file's)
    read each episode's force from the info: they carry the force regimes."""
    from jaxlander.agents.saved import load_agent, save_agent_object
    from jaxlander.train.dqn_config import preset
    from jaxlander.train.dqn_trainer import train_dqn
    from jaxlander.train.eval_protocol import evaluate, evaluate_population

    mixture = EnvOptions.build(
        mixture=[{"noise": [0.0, 0.1], "failure": [0.0, 0.3], "force": ["none", "large"]}]
    )
    config = preset(
        "fast", total_steps=1500, learning_starts=500, eval_episodes=0, condition_input="oracle"
    )
    agent = train_dqn(config, [0], mixture, progress=False).runs[0].agent
    loaded = load_agent(save_agent_object(tmp_path / "oracle.npz", agent))
    assert loaded.condition.regimes == agent.condition.regimes
    assert loaded.condition.regimes["large"] == ((2.0, 2.0), (5.0, 5.0))
    by_seed = evaluate_population({0: agent}, episodes=4, num_envs=2, options=mixture)
    again = evaluate(loaded, episodes=4, num_envs=2, seed=by_seed[0].seed, options=mixture)
    np.testing.assert_array_equal(by_seed[0].returns, again.returns)


def test_the_robustness_matrix_and_render_drive_a_condition_aware_dqn():
    """A matrix entry (each seed's agent on its own evaluation seed) and a rendered episode:
    both reset the agent where episodes start, so the same agent gives the same numbers twice."""
    import jax

    from jaxlander.agents.dqn_agent import DQNAgent
    from jaxlander.agents.qnetwork import QNetwork, init_params
    from jaxlander.analysis.episode_gifs import episode_frames
    from jaxlander.analysis.robustness_matrix import evaluate_row

    params = init_params(QNetwork(hidden=(8,)), jax.random.key(2), input_dim("estimated"))
    agents = {0: DQNAgent(params, (8,), condition_input="estimated")}
    condition = {"failure": 0.2, "force": "medium"}
    first = evaluate_row(agents, condition, episodes=3, num_envs=3)
    again = evaluate_row(agents, condition, episodes=3, num_envs=3)
    assert first["mean"] == again["mean"] and first["episodes"] == 3
    frames, ret = episode_frames(agents[0], seed=5, episode=0, frame_skip=50, failure=0.2)
    frames2, ret2 = episode_frames(agents[0], seed=5, episode=0, frame_skip=50, failure=0.2)
    assert ret == ret2 and len(frames) == len(frames2) >= 2
