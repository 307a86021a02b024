"""make_env / make_vec_env: gymnasium's LunarLander-v3 with the paper's uncertainties.

Options compose; each perturbation is a wrapper with its own RNG (see wrappers.py):
  noise    sd of Gaussian noise on the observed x (a float), or a sequence of 8 sds, one per
           observation dimension. Paper 0.05, authors' code 0.1.
  failure  probability per step that the executed action is no-op.
  force    a regime from FORCE_REGIMES, a ForceSpec, or ((mean_x, sd_x), (mean_y, sd_y)) in
           engine-power units.
Vector envs use gymnasium's NEXT_STEP autoreset: the step after an episode ends resets that
sub-env, ignores its action and returns reward 0. Learners mask that step (rollout.py).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from numbers import Real
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, SyncVectorEnv

from jaxlander.forces import ForceSpec, resolve_force
from jaxlander.wrappers import EngineFailure, NoisyObservation, RandomForce

ENV_ID = "LunarLander-v3"
OBS_DIM = 8
N_ACTIONS = 4
AUTORESET_MODE = AutoresetMode.NEXT_STEP


def _is_number(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def _noise_vector(noise) -> tuple[float, ...]:
    if _is_number(noise):
        sd = (float(noise),) + (0.0,) * (OBS_DIM - 1)
    else:
        try:
            sd = tuple(noise)
        except TypeError:
            sd = None
        if sd is None or len(sd) != OBS_DIM or not all(_is_number(s) for s in sd):
            raise ValueError(
                f"noise must be a number (sd on x) or a sequence of {OBS_DIM} numbers "
                f"(sd per observation dimension), got {noise!r}"
            )
        sd = tuple(float(s) for s in sd)
    if any(not np.isfinite(s) or s < 0 for s in sd):
        raise ValueError(f"noise must be finite and >= 0 (a standard deviation), got {noise!r}")
    return sd


@dataclass(frozen=True, kw_only=True)
class EnvOptions:
    """The uncertainty settings of one env, validated."""

    noise: tuple[float, ...] = (0.0,) * OBS_DIM  # sd per observation dimension
    failure: float = 0.0  # probability the executed action is no-op
    force: ForceSpec | None = None  # random force before each physics step
    gym_kwargs: dict[str, Any] = field(default_factory=dict)  # passed to gym.make

    @classmethod
    def build(cls, *, noise=0.0, failure=0.0, force=None, **gym_kwargs) -> "EnvOptions":
        if not _is_number(failure) or not 0.0 <= failure <= 1.0:
            raise ValueError(f"failure must be a probability in [0, 1], got {failure!r}")
        return cls(
            noise=_noise_vector(noise),
            failure=float(failure),
            force=resolve_force(force),
            gym_kwargs=dict(gym_kwargs),
        )

    @property
    def noisy(self) -> bool:
        return any(s > 0 for s in self.noise)

    def describe(self) -> dict[str, Any]:
        """A JSON-friendly summary for provenance files."""
        return {
            "noise": list(self.noise),
            "failure": self.failure,
            "force": None if self.force is None else {
                "name": self.force.name, "mean": list(self.force.mean), "sd": list(self.force.sd)
            },
            **self.gym_kwargs,
        }


def wrap(env: gym.Env, options: EnvOptions) -> gym.Env:
    """Stack the perturbations: force nearest the physics, observation noise outermost."""
    if options.force is not None:
        env = RandomForce(env, options.force)
    if options.failure > 0:
        env = EngineFailure(env, options.failure)
    if options.noisy:
        env = NoisyObservation(env, np.array(options.noise))
    return env


def _make_single(options: EnvOptions, render_mode=None, disable_env_checker=False) -> gym.Env:
    base = gym.make(
        ENV_ID, render_mode=render_mode, disable_env_checker=disable_env_checker,
        **options.gym_kwargs,
    )
    return wrap(base, options)


def make_env(*, noise=0.0, failure=0.0, force=None, seed=None, render_mode=None, **gym_kwargs) -> gym.Env:
    """One LunarLander-v3 with the given uncertainties; reset once with `seed` if given."""
    options = EnvOptions.build(noise=noise, failure=failure, force=force, **gym_kwargs)
    env = _make_single(options, render_mode=render_mode)
    if seed is not None:
        env.reset(seed=seed)
    return env


def make_vec_env(num_envs: int, *, noise=0.0, failure=0.0, force=None, seed=None,
                 render_mode=None, backend="auto", **gym_kwargs) -> gym.vector.VectorEnv:
    """`num_envs` sub-envs with NEXT_STEP autoreset.

    With `seed`, the env is reset once with seeds seed, seed+1, ... per sub-env.
    `backend`: "gymnasium" (a SyncVectorEnv over make_env's stack), a fast backend of
    jaxlander.backends, or "auto" (the fastest that supports the options); the one used is
    `env.backend_name`.
    """
    if not isinstance(num_envs, int) or isinstance(num_envs, bool) or num_envs < 1:
        raise ValueError(f"num_envs must be an int >= 1, got {num_envs!r}")
    options = EnvOptions.build(noise=noise, failure=failure, force=force, **gym_kwargs)
    from jaxlander.backends import choose_backend, make_backend_vec_env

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


def gymnasium_vec_env(num_envs: int, options: EnvOptions, render_mode=None) -> SyncVectorEnv:
    """The reference backend: gymnasium's SyncVectorEnv over make_env's stack, not yet reset."""
    fns = [
        (lambda: _make_single(options, render_mode=render_mode, disable_env_checker=True))
        for _ in range(num_envs)
    ]
    env = SyncVectorEnv(fns, autoreset_mode=AUTORESET_MODE)
    env.backend_name = "gymnasium"
    return env
