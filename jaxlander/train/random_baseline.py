"""The uniform random agent's 'training': it plays its episodes, learning nothing.

One loop for every random baseline (a sweep's random cells, results/sarsa/random/): each seed
draws its actions from np.random.default_rng([seed, 1]), `num_envs` at a time.
"""

from __future__ import annotations

import time

import numpy as np

from jaxlander.agents.baselines import RandomAgent
from jaxlander.env.make import make_vec_env
from jaxlander.env.options import EnvOptions
from jaxlander.env.rollout import Episodes, VecRollout
from jaxlander.env.seeding import population_env_seeds
from jaxlander.lander import N_ACTIONS
from jaxlander.train.result import SeedRun, TrainResult

PROGRESS_EVERY_STEPS = 256  # vector-env steps between on_progress calls


def train_random(
    seeds, *, episodes: int, num_envs: int, env: EnvOptions, on_progress=None
) -> TrainResult:
    """`episodes` episodes per seed of uniform random play on `num_envs` sub-envs per seed (the
    training env seeds); on_progress(share of the episodes done) every PROGRESS_EVERY_STEPS."""
    start = time.perf_counter()
    vec_env = make_vec_env(num_envs * len(seeds), options=env)
    try:
        rollout = VecRollout(vec_env, population_env_seeds(seeds, num_envs), num_groups=len(seeds))
        rngs = [np.random.default_rng([seed, 1]) for seed in seeds]
        steps = 0
        while (rollout.episodes_done < episodes).any():
            rollout.step(np.concatenate([r.integers(0, N_ACTIONS, size=num_envs) for r in rngs]))
            steps += 1
            if on_progress is not None and steps % PROGRESS_EVERY_STEPS == 0:
                on_progress(float(np.minimum(rollout.episodes_done, episodes).mean()) / episodes)
    finally:
        vec_env.close()
    runs = []
    for group, seed in enumerate(seeds):
        played = Episodes(*(a[:episodes] for a in rollout.episodes(group)))
        runs.append(SeedRun(seed=seed, agent=RandomAgent(seed), episodes=played))
    return TrainResult(
        algorithm="random",
        config={"episodes": episodes, "num_envs": num_envs},
        env_options=env.describe(),
        runs=tuple(runs),
        wall_time_s=time.perf_counter() - start,
        env_steps=int(rollout.group_steps.sum()),
    )
