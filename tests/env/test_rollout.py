import numpy as np

import jaxlander as jl
from jaxlander.env.rollout import VecRollout
from jaxlander.env.seeding import eval_env_seeds, population_env_seeds, training_env_seeds


def test_reset_step_is_marked_and_episode_stats_match_a_single_env():
    env = jl.make_vec_env(2)
    rollout = VecRollout(env, [5, 6], num_groups=2)
    single = jl.make_env()
    single.reset(seed=5)
    ret, length, first_done_at = 0.0, 0, None
    for t in range(400):
        step = rollout.step(np.zeros(2, dtype=int))
        if first_done_at is None:
            _, r, term, trunc, _ = single.step(0)
            ret += r
            length += 1
            if term or trunc:
                first_done_at = t
        elif t == first_done_at + 1:
            assert step.reset_step[0] and step.reward[0] == 0.0  # autoreset step: not a transition
            assert not step.terminated[0] and not step.truncated[0]
    assert first_done_at is not None
    ep = rollout.episodes(group=0)
    assert ep.length[0] == length
    assert ep.ret[0] == np.float64(ret) or abs(ep.ret[0] - ret) < 1e-4
    assert rollout.episodes_done[0] == ep.ret.size
    assert ep.end_step[0] == length  # the group's real transitions when the episode ended


def test_groups_count_their_own_episodes_and_steps():
    env = jl.make_vec_env(4)
    rollout = VecRollout(env, population_env_seeds((0, 1), 2), num_groups=2)
    rng = np.random.default_rng(0)
    resets = np.zeros(4, dtype=int)
    for _ in range(300):
        step = rollout.step(rng.integers(0, 4, size=4))
        resets += step.reset_step
    total = rollout.episodes()
    assert rollout.episodes_done.sum() == total.ret.size
    for g in (0, 1):
        ep = rollout.episodes(group=g)
        assert np.all(ep.group == g)
        assert set(ep.env.tolist()) <= {2 * g, 2 * g + 1}
    real_steps = 300 - resets  # every step but the autoreset ones is a transition
    np.testing.assert_array_equal(rollout.group_steps, real_steps.reshape(2, 2).sum(axis=1))
    for g in (0, 1):
        ep = rollout.episodes(group=g)
        assert ep.length.sum() <= rollout.group_steps[g]
        assert np.all(np.diff(ep.end_step) >= 0)


def test_training_and_evaluation_seeds_are_disjoint():
    train = {s for seed in range(50) for s in training_env_seeds(seed, 32)}
    evals = {s for seed in range(50) for s in eval_env_seeds(seed, 32)}
    assert not train & evals
    assert population_env_seeds((3, 4), 2) == [3000, 3001, 4000, 4001]
