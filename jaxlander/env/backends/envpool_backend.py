"""The optional `envpool` backend: EnvPool's C++ LunarLander-v3 on one thread (`pip install
jaxlander[envpool]`).

EnvPool has its own physics build and random streams, so it is statistically, not bitwise,
equivalent to gymnasium. It cannot reach the lander body, so force regimes and wind are
impossible; noise and failure are not implemented on top of it here. Requests for them raise a
ValueError naming the option (backend="auto" never picks envpool). Its autoreset is NEXT_STEP
like gymnasium's. Seeds: EnvPool seeds sub-env i with seed + i at construction, so reset(seed=)
takes an int or a list of consecutive ints and rebuilds the pool.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode

from jaxlander.env.backends.spaces import set_lunar_lander_spaces


def envpool_why_not(num_envs, options, render_mode) -> str | None:
    try:
        import envpool  # noqa: F401
    except ImportError as err:
        return f"envpool is not installed ({err}; pip install 'jaxlander[envpool]')"
    if options.mixture is not None:
        return "mixture (conditions drawn per episode are not implemented on the envpool backend)"
    if options.force is not None:
        return f"force={options.force.name!r} (EnvPool has no access to the lander body)"
    if options.gym_kwargs:
        return f"gym_kwargs {sorted(options.gym_kwargs)} (EnvPool's LunarLander-v3 takes none here)"
    if options.noisy or options.failure > 0:
        return "noise/failure (not implemented on the envpool backend)"
    if render_mode is not None:
        return f"render_mode={render_mode!r}"
    return None


class EnvPoolVec(gym.vector.VectorEnv):
    """EnvPool's LunarLander-v3 behind the VectorEnv calls VecRollout makes."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}
    backend_name = "envpool"

    def __init__(self, num_envs: int):
        set_lunar_lander_spaces(self, num_envs)
        self.render_mode = None
        self._pool = None
        self._seed = int(np.random.SeedSequence().generate_state(1)[0] >> 1)

    def _build(self, seed: int) -> None:
        import envpool

        self._pool = envpool.make_gymnasium(
            "LunarLander-v3", num_envs=self.num_envs, num_threads=1, seed=seed
        )
        self._seed = seed

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            seeds = (
                [seed + i for i in range(self.num_envs)] if isinstance(seed, int) else list(seed)
            )
            if seeds != [seeds[0] + i for i in range(self.num_envs)]:
                raise ValueError(
                    "the envpool backend needs consecutive seeds (seed, seed+1, ...), "
                    f"got {seeds!r}"
                )
            self._build(int(seeds[0]))
        elif self._pool is None:
            self._build(self._seed)
        obs, _ = self._pool.reset()
        return obs, {}

    def step(self, actions):
        obs, reward, terminated, truncated, _ = self._pool.step(np.asarray(actions, dtype=np.int32))
        return obs, reward.astype(np.float64), terminated, truncated, {}

    def close(self, **kwargs):
        if self._pool is not None:
            self._pool.close()
            self._pool = None
        self.closed = True


def make_envpool(num_envs: int, options) -> EnvPoolVec:
    return EnvPoolVec(num_envs)
