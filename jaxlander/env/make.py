"""make_env / make_vec_env: gymnasium's LunarLander-v3 with the paper's uncertainties.

Options compose; each perturbation is a wrapper with its own RNG (see wrappers.py):
  noise    sd of Gaussian noise on the observed x (a float), or a sequence of 8 sds, one per
           observation dimension. Paper 0.05, authors' code 0.1.
  failure  probability per step that the executed action is no-op.
  force    a regime from FORCE_REGIMES, a ForceSpec, or ((mean_x, sd_x), (mean_y, sd_y)) in
           engine-power units.
  mixture  instead of the three: a ConditionMixture (or its list of tables, env/mixture.py); each
           sub-env draws noise, failure and force afresh at every reset, and reports them in
           info (condition_noise, condition_failure, condition_force).
Vector envs use gymnasium's NEXT_STEP autoreset: the step after an episode ends resets that
sub-env, ignores its action and returns reward 0. Learners mask that step (rollout.py).
"""

from __future__ import annotations

import gymnasium as gym

from jaxlander.env.gymnasium_env import gymnasium_vec_env, make_single
from jaxlander.env.options import EnvOptions


def make_env(
    *, options: EnvOptions | None = None, seed=None, render_mode=None, **condition
) -> gym.Env:
    """One LunarLander-v3 under `options` (or the condition's keywords: noise, failure, force,
    mixture, gymnasium's); reset once with `seed` if given."""
    env = make_single(EnvOptions.of(options, **condition), render_mode=render_mode)
    if seed is not None:
        env.reset(seed=seed)
    return env


def make_vec_env(
    num_envs: int,
    *,
    options: EnvOptions | None = None,
    seed=None,
    render_mode=None,
    backend="auto",
    **condition,
) -> gym.vector.VectorEnv:
    """`num_envs` sub-envs with NEXT_STEP autoreset, under `options` (an EnvOptions built once
    by the caller) or the condition's keywords (noise, failure, force, mixture, gymnasium's).

    With `seed`, the env is reset once with seeds seed, seed+1, ... per sub-env.
    `backend`: "gymnasium" (a SyncVectorEnv over make_env's stack), a fast backend of
    jaxlander.env.backends, or "auto" (the fastest that supports the options); the one used is
    `env.backend_name`.
    """
    if not isinstance(num_envs, int) or isinstance(num_envs, bool) or num_envs < 1:
        raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
    options = EnvOptions.of(options, **condition)
    from jaxlander.env.backends import choose_backend, make_backend_vec_env

    name = choose_backend(backend, num_envs, options, render_mode)
    if name != "gymnasium":
        env = make_backend_vec_env(name, num_envs, options)
        if seed is not None:
            env.reset(seed=seed)
        return env
    env = gymnasium_vec_env(num_envs, options, render_mode)
    if seed is not None:
        env.reset(seed=seed)
    return env
