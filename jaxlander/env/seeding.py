"""Env seeds: training and evaluation draw from disjoint ranges.

Training seed s, sub-env j -> env seed s * 1000 + j (s < 10**6, j < 1000).
Evaluation seed s, episode slot j -> 10**9 + s * 1000 + j, never reached by training.

Which evaluation seed: the final evaluation of the agent trained with seed s plays evaluation
seed s (`final_eval_seed`, the one rule of `train sarsa`, `train dqn` and the sweeps), so
agents of different seeds meet different episodes and a seed's score depends on that seed
alone. Evaluations during training (DQN's choice of its best parameters) play evaluation seeds
from DURING_TRAINING_EVAL_SEED up, so no final score is measured on the episodes that chose
the agent; training seeds stay below it.
"""

from __future__ import annotations

MAX_ENVS_PER_SEED = 1000
EVAL_SEED_BASE = 10**9
DURING_TRAINING_EVAL_SEED = 1000


def _check(seed: int, num_envs: int) -> None:
    if not isinstance(seed, int) or isinstance(seed, bool) or not 0 <= seed < 10**6:
        raise ValueError(f"seed must be an int in [0, 1000000), got {seed!r}")
    if not 1 <= num_envs <= MAX_ENVS_PER_SEED:
        raise ValueError(f"num_envs per seed must be in [1, {MAX_ENVS_PER_SEED}], got {num_envs!r}")


def training_env_seeds(seed: int, num_envs: int) -> list[int]:
    _check(seed, num_envs)
    return [seed * MAX_ENVS_PER_SEED + j for j in range(num_envs)]


def eval_env_seeds(seed: int, num_envs: int) -> list[int]:
    _check(seed, num_envs)
    return [EVAL_SEED_BASE + seed * MAX_ENVS_PER_SEED + j for j in range(num_envs)]


def final_eval_seed(training_seed: int) -> int:
    """The evaluation seed of the final evaluation of the agent trained with `training_seed`."""
    if not isinstance(training_seed, int) or isinstance(training_seed, bool) or training_seed < 0:
        raise ValueError(f"training seed must be an int >= 0, got {training_seed!r}")
    return training_seed


def during_training_eval_seed(index: int) -> int:
    """The evaluation seed of a seed's index-th evaluation during training."""
    return DURING_TRAINING_EVAL_SEED + index


def population_env_seeds(seeds, envs_per_seed: int) -> list[int]:
    """Sub-env seeds of a population: seed-major, so sub-env g * E + j belongs to seeds[g]."""
    return [s for seed in seeds for s in training_env_seeds(seed, envs_per_seed)]
