import numpy as np
import pytest

import jaxlander as jl
from jaxlander.agents.baselines import RandomAgent
from jaxlander.env.heuristic import HeuristicAgent
from jaxlander.env.options import EnvOptions
from jaxlander.env.seeding import DURING_TRAINING_EVAL_SEED, eval_env_seeds, final_eval_seed
from jaxlander.stats import block_means, mean_ci, rolling_mean
from jaxlander.train.eval_protocol import evaluate, evaluate_population


def test_evaluation_counts_exactly_the_requested_episodes_and_is_deterministic():
    a = evaluate(HeuristicAgent(), episodes=7, seed=3, num_envs=3)
    b = evaluate(HeuristicAgent(), episodes=7, seed=3, num_envs=3)
    assert a.returns.shape == (7,)
    np.testing.assert_array_equal(a.returns, b.returns)
    c = evaluate(HeuristicAgent(), episodes=7, seed=4, num_envs=3)
    assert not np.array_equal(a.returns, c.returns)


def test_first_episode_of_each_sub_env_uses_the_held_out_seed():
    result = evaluate(HeuristicAgent(), episodes=2, seed=0, num_envs=2)
    env = jl.make_env()
    obs, _ = env.reset(seed=eval_env_seeds(0, 2)[0])
    agent, ret, done = HeuristicAgent(), 0.0, False
    while not done:
        obs, r, term, trunc, _ = env.step(int(agent.act(obs[None])[0]))
        ret, done = ret + r, term or trunc
    assert result.returns[0] == pytest.approx(ret, abs=1e-3)


def test_heuristic_beats_random_and_env_options_reach_the_env():
    heur = evaluate(HeuristicAgent(), episodes=10, seed=1)
    rand = evaluate(RandomAgent(0), episodes=10, seed=1)
    assert heur.score.mean > rand.score.mean + 100
    failing = evaluate(HeuristicAgent(), episodes=10, seed=1, failure=1.0)  # engine never fires
    assert failing.score.mean < 0


class CountingStatefulAgent:
    """Remembers steps per sub-env; reset(mask) must clear exactly the new episodes."""

    def __init__(self):
        self.count = None
        self.max_seen = 0

    def reset(self, mask=None):
        if mask is None or self.count is None:
            self.count = None
        else:
            self.count[mask] = 0

    def act(self, obs):
        if self.count is None:
            self.count = np.zeros(len(obs), dtype=int)
        self.count += 1
        self.max_seen = max(self.max_seen, int(self.count.max()))
        return np.zeros(len(obs), dtype=int)


def test_stateful_agents_are_reset_per_sub_env_at_episode_starts():
    agent = CountingStatefulAgent()
    result = evaluate(agent, episodes=6, seed=0, num_envs=2)
    assert agent.max_seen <= result.lengths.max() + 1


def test_mean_ci_matches_t_interval():
    ci = mean_ci([1.0, 2.0, 3.0])
    assert ci.mean == 2.0
    assert ci.half_width == pytest.approx(4.303 * 1.0 / np.sqrt(3), rel=1e-3)
    big = mean_ci(np.arange(100.0))
    assert big.half_width == pytest.approx(1.984 * np.arange(100.0).std(ddof=1) / 10, rel=2e-3)


def test_curve_smoothings():
    np.testing.assert_array_equal(block_means(np.arange(250.0), 100), [49.5, 149.5])
    r = rolling_mean(np.array([1.0, 3.0, 5.0, 7.0]), window=2)
    np.testing.assert_allclose(r, [1.0, 2.0, 4.0, 6.0])


def test_bad_episode_count():
    with pytest.raises(ValueError, match="episodes"):
        evaluate(RandomAgent(), episodes=0)


def test_one_final_evaluation_rule_each_agent_on_its_own_training_seed():
    """train sarsa, train dqn and the sweeps all evaluate through it."""
    agents = {
        0: HeuristicAgent(),
        2: HeuristicAgent(),
    }  # one deterministic policy: the episodes alone differ
    results = evaluate_population(agents, episodes=3, num_envs=3)
    assert [(s, r.seed) for s, r in results.items()] == [(0, 0), (2, 2)]
    for seed, result in results.items():
        np.testing.assert_array_equal(
            result.returns, evaluate(agents[seed], episodes=3, seed=seed, num_envs=3).returns
        )
    assert not np.array_equal(results[0].returns, results[2].returns)  # seed 2 meets other episodes
    assert final_eval_seed(0) == 0  # seed 0 is evaluated as it always was
    with pytest.raises(ValueError, match="training seed"):
        final_eval_seed(-1)


def test_dqn_seeds_stay_below_the_evaluations_during_training():
    """A final evaluation never plays the episodes that chose the agent's parameters."""
    from jaxlander.train.dqn_config import DQNConfig
    from jaxlander.train.dqn_trainer import train_dqn

    with pytest.raises(
        ValueError, match=f"DQN seeds must be in \\[0, {DURING_TRAINING_EVAL_SEED}\\)"
    ):
        train_dqn(DQNConfig(), [0, DURING_TRAINING_EVAL_SEED], EnvOptions(), progress=False)
