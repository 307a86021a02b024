"""The paper's uncertainties as gymnasium wrappers over LunarLander.

Each wrapper owns a `np.random.Generator` seeded from `reset(seed=...)` (through a
SeedSequence spawn key of its own), so drawing from it never shifts the inner env's
stream: at zero strength a wrapper is the identity against the plain env, and draws nothing.

ConditionMixtureWrapper (domain randomisation, env/mixture.py) sits outside the three: at every
reset it draws the episode's condition from a stream of its own and sets their strengths.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from jaxlander.env.forces import FORCE_REGIMES, ForceSpec
from jaxlander.env.mixture import CONDITION_INFO_KEYS, NO_FORCE, Condition, ConditionMixture

# Distinct spawn keys keep the perturbation streams and the mixture's draws independent.
_NOISE_STREAM, _FAILURE_STREAM, _FORCE_STREAM, MIXTURE_STREAM = 1, 2, 3, 4


def _own_rng(seed: int | None, stream: int) -> np.random.Generator:
    """A generator for one perturbation: reproducible from `seed`, fresh entropy when None."""
    if seed is None:
        return np.random.default_rng()
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(stream,)))


class NoisyObservation(gym.ObservationWrapper, gym.utils.RecordConstructorArgs):
    """Adds N(0, sd_i) to observation dimension i (the paper: x only, sd 0.05).

    Reward and physics use the true state; the reset observation is noisy too.
    """

    def __init__(self, env: gym.Env, sd: np.ndarray):
        gym.utils.RecordConstructorArgs.__init__(self, sd=sd)
        gym.ObservationWrapper.__init__(self, env)
        self.set_sd(sd)
        self._rng = _own_rng(None, _NOISE_STREAM)

    def set_sd(self, sd) -> None:
        self.sd = np.asarray(sd, dtype=np.float64)  # (8,)
        self._on = bool((self.sd > 0).any())  # all zero: the identity, drawing nothing

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._rng = _own_rng(seed, _NOISE_STREAM)
        return super().reset(seed=seed, options=options)

    def observation(self, observation):
        if not self._on:
            return observation
        noise = self._rng.normal(0.0, 1.0, size=self.sd.shape) * self.sd
        return (observation + noise).astype(observation.dtype)


class EngineFailure(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """With probability p per step the executed action is no-op (0), whatever was asked.

    `info["executed_action"]` reports what the engine did; the agent learns from its intent.
    """

    def __init__(self, env: gym.Env, p: float):
        gym.utils.RecordConstructorArgs.__init__(self, p=p)
        gym.Wrapper.__init__(self, env)
        self.p = float(p)
        self._rng = _own_rng(None, _FAILURE_STREAM)

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._rng = _own_rng(seed, _FAILURE_STREAM)
        return super().reset(seed=seed, options=options)

    def step(self, action):
        failed = self.p > 0 and self._rng.random() < self.p  # p = 0 draws nothing
        executed = 0 if failed else action
        obs, reward, terminated, truncated, info = self.env.step(executed)
        info = dict(info, executed_action=int(executed), engine_failed=bool(failed))
        return obs, reward, terminated, truncated, info


class RandomForce(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Applies a Gaussian force to the lander's centre before every physics step.

    fx ~ N(mean_x, sd_x), fy ~ N(mean_y, sd_y) in Newtons (already scaled by engine power).
    Box2D clears applied forces after each world step, so the force lasts one step. A sleeping
    (landed, at rest) lander is not woken: otherwise it could never come to rest and the
    episode could only end by crash or time limit. `force=None` (a mixture's episode without a
    force) applies and draws nothing and reports a (0, 0) force.
    """

    def __init__(self, env: gym.Env, force: ForceSpec | None):
        gym.utils.RecordConstructorArgs.__init__(self, force=force)
        gym.Wrapper.__init__(self, env)
        self.set_force(force)
        self._rng = _own_rng(None, _FORCE_STREAM)

    def set_force(self, force: ForceSpec | None) -> None:
        self.force = force
        if force is not None:
            self._mean = np.array(force.mean_newtons, dtype=np.float64)
            self._sd = np.array(force.sd_newtons, dtype=np.float64)

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._rng = _own_rng(seed, _FORCE_STREAM)
        return super().reset(seed=seed, options=options)

    def step(self, action):
        if self.force is None:
            obs, reward, terminated, truncated, info = self.env.step(action)
            return obs, reward, terminated, truncated, dict(info, applied_force=(0.0, 0.0))
        fx, fy = self._mean + self._sd * self._rng.normal(size=2)
        # wake=False: a lander at rest stays at rest, so landing can still end the episode.
        self.env.unwrapped.lander.ApplyForceToCenter((float(fx), float(fy)), False)
        obs, reward, terminated, truncated, info = self.env.step(action)
        info = dict(info, applied_force=(float(fx), float(fy)))
        return obs, reward, terminated, truncated, info


class ConditionMixtureWrapper(gym.Wrapper, gym.utils.RecordConstructorArgs):
    """Draws each episode's condition from `mixture` at reset and sets the inner wrappers to it.

    `noise`, `failure`, `force`: the NoisyObservation, EngineFailure and RandomForce inside this
    wrapper (None where the mixture never draws that perturbation). The draws come from a
    generator of their own (spawn key MIXTURE_STREAM), so the env's and the perturbations'
    streams are untouched. Every reset and step reports the episode's condition in `info`:
    condition_noise (sd on x), condition_failure, condition_force (a regime name or "none").
    """

    def __init__(
        self, env: gym.Env, mixture: ConditionMixture, *, noise=None, failure=None, force=None
    ):
        gym.utils.RecordConstructorArgs.__init__(self, mixture=mixture)
        gym.Wrapper.__init__(self, env)
        self.mixture = mixture
        self._noise, self._failure, self._force = noise, failure, force
        self._rng = _own_rng(None, MIXTURE_STREAM)
        self.condition: Condition | None = None

    def reset(self, *, seed=None, options=None):
        if seed is not None:
            self._rng = _own_rng(seed, MIXTURE_STREAM)
        c = self.condition = self.mixture.draw(self._rng)
        if self._noise is not None:
            self._noise.set_sd(np.array([c.noise] + [0.0] * (len(self._noise.sd) - 1)))
        if self._failure is not None:
            self._failure.p = c.failure
        if self._force is not None:
            self._force.set_force(None if c.force == NO_FORCE else FORCE_REGIMES[c.force])
        obs, info = super().reset(seed=seed, options=options)
        return obs, dict(info, **self._info())

    def step(self, action):
        obs, reward, terminated, truncated, info = self.env.step(action)
        return obs, reward, terminated, truncated, dict(info, **self._info())

    def _info(self) -> dict:
        """The episode's condition in the info (CONDITION_INFO_KEYS)."""
        return dict(zip(CONDITION_INFO_KEYS, self.condition))


def wrap_mixture(env: gym.Env, mixture: ConditionMixture) -> gym.Env:
    """The three perturbations the mixture can draw (force nearest the physics, noise outermost),
    all off until the mixture wrapper around them draws the first condition."""
    force = failure = noise = None
    if mixture.may_force:
        env = force = RandomForce(env, None)
    if mixture.may_fail:
        env = failure = EngineFailure(env, 0.0)
    if mixture.may_noise:
        env = noise = NoisyObservation(env, np.zeros(env.observation_space.shape))
    return ConditionMixtureWrapper(env, mixture, noise=noise, failure=failure, force=force)
