"""The reference env: gymnasium's own LunarLander-v3 under jaxlander's wrappers, one or a
SyncVectorEnv."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from jaxlander.env.options import EnvOptions
from jaxlander.env.wrappers import EngineFailure, NoisyObservation, RandomForce, wrap_mixture
from jaxlander.lander import ENV_ID

AUTORESET_MODE = AutoresetMode.NEXT_STEP


def wrap(env: gym.Env, options: EnvOptions) -> gym.Env:
    """Stack the perturbations: force nearest the physics, observation noise outermost (under a
    mixture, the condition's draw outside them all)."""
    if options.mixture is not None:
        return wrap_mixture(env, options.mixture)
    if options.force is not None:
        env = RandomForce(env, options.force)
    if options.failure > 0:
        env = EngineFailure(env, options.failure)
    if options.noisy:
        env = NoisyObservation(env, np.array(options.noise))
    return env


def make_single(options: EnvOptions, render_mode=None, disable_env_checker=False) -> gym.Env:
    base = gym.make(
        ENV_ID,
        render_mode=render_mode,
        disable_env_checker=disable_env_checker,
        **options.gym_kwargs,
    )
    return wrap(base, options)


def gymnasium_vec_env(num_envs: int, options: EnvOptions, render_mode=None) -> SyncVectorEnv:
    """The reference backend: gymnasium's SyncVectorEnv over make_env's stack, not yet reset."""
    fns = [
        (lambda: make_single(options, render_mode=render_mode, disable_env_checker=True))
        for _ in range(num_envs)
    ]
    env = SyncVectorEnv(fns, autoreset_mode=AUTORESET_MODE)
    env.backend_name = "gymnasium"
    return env
