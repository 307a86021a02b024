"""The `lean` backend: gymnasium's LunarLander-v3 + jaxlander's wrappers in one batched vector env.

Same seed and actions give bit-identical observations, rewards, terminations and truncations to
`make_vec_env(..., backend="gymnasium")` (tests/env/test_backends.py checks this step by step):
  * the physics is gymnasium 1.4's, rebuilt in lander_physics.py;
  * every random stream is the one gymnasium and wrappers.py use (the env's np_random seeded by
    `gymnasium.utils.seeding.np_random(seed)`, and one generator per perturbation from
    `wrappers._own_rng(seed, stream)`), read ahead in blocks (streams.py);
  * observation scaling and reward shaping are the same float64 operations, done with numpy
    over all sub-envs at once; the 1000-step time limit is a counter array.
NEXT_STEP autoreset as gymnasium's SyncVectorEnv: the step after an episode ends resets that
sub-env, ignores its action and returns reward 0 (seedless reset: the streams carry on).
Each sub-env's episode condition (noise sd, failure probability, force) lives in arrays
(conditions.py): fixed, or under a ConditionMixture drawn at every reset exactly as the
reference wrapper draws it; a perturbation that is off in an episode draws nothing, as in
wrappers.py.
Supported: discrete actions, gravity, noise, failure, force, mixtures of them. Not supported:
continuous actions, wind, rendering (backends/__init__.py falls back to gymnasium for those).
"""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
from gymnasium.envs.box2d.lunar_lander import FPS, LEG_DOWN, SCALE, VIEWPORT_H, VIEWPORT_W
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode

from jaxlander.env.backends.conditions import EpisodeConditions
from jaxlander.env.backends.lander_physics import (
    HELIPAD_Y,
    RESET_DRAWS,
    Definitions,
    Lander,
    step_landers,
)
from jaxlander.env.backends.spaces import set_lunar_lander_spaces
from jaxlander.env.backends.streams import SMALL, Streams, std_normal, uniform01
from jaxlander.env.wrappers import _FAILURE_STREAM, _FORCE_STREAM, _NOISE_STREAM, _own_rng

MAX_EPISODE_STEPS = 1000  # LunarLander-v3's TimeLimit
_BLOCK = 256  # values read ahead per stream and env
# LunarLander.step's state scaling per column: ((raw - _OFF) * _MUL) / _DIV
_OFF = np.array(
    [VIEWPORT_W / SCALE / 2, HELIPAD_Y + LEG_DOWN / SCALE, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]
)
_OFF_Y = HELIPAD_Y + LEG_DOWN / SCALE
_HALF_W, _HALF_H = VIEWPORT_W / SCALE / 2, VIEWPORT_H / SCALE / 2
_MUL = np.array([1.0, 1.0, VIEWPORT_W / SCALE / 2, VIEWPORT_H / SCALE / 2, 1.0, 20.0, 1.0, 1.0])
_SHAPING = np.array([-100.0, -100.0, -100.0, 10.0, 10.0])  # LunarLander.step's shaping weights
_FUEL = np.array([0.0, 0.03, 0.30, 0.03])  # fuel cost per executed action: side 0.03, main 0.30
_FUEL_LIST = _FUEL.tolist()
_DIV = np.array([VIEWPORT_W / SCALE / 2, VIEWPORT_H / SCALE / 2, FPS, FPS, 1.0, FPS, 1.0, 1.0])


def _unseeded_env_rng() -> np.random.Generator:
    return seeding.np_random(None)[0]


class LeanLunarLanderVec(gym.vector.VectorEnv):
    """`num_envs` LunarLander-v3 sub-envs with the paper's uncertainties; see the module
    docstring."""

    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP}
    backend_name = "lean"

    def __init__(self, num_envs: int, options):
        set_lunar_lander_spaces(self, num_envs)
        self.render_mode = None
        self.options = options
        self.gravity = float(options.gym_kwargs.get("gravity", -10.0))
        self._defs = Definitions()
        self._landers = [Lander() for _ in range(num_envs)]
        n = num_envs
        self._env_stream = Streams(n, uniform01, _BLOCK, _unseeded_env_rng)
        self._noise = Streams(n, std_normal, 8 * 32, lambda: _own_rng(None, _NOISE_STREAM))
        self._failure = Streams(n, uniform01, _BLOCK, lambda: _own_rng(None, _FAILURE_STREAM))
        self._force = Streams(n, std_normal, _BLOCK, lambda: _own_rng(None, _FORCE_STREAM))
        self._cond = EpisodeConditions(n, options)
        self._before = [[0.0, 0.0, 0.0] for _ in range(n)]  # (x, y, angle) after the last step
        self._prev_shaping = np.zeros(n)
        self._elapsed = np.zeros(n, dtype=np.int64)
        self._autoreset = np.zeros(n, dtype=bool)
        self._all = np.arange(n)
        self._started = False

    # -- gymnasium VectorEnv API ------------------------------------------------------------
    def reset(self, *, seed=None, options=None):
        n = self.num_envs
        if seed is None:
            seeds = [None] * n
        elif isinstance(seed, int):
            seeds = [seed + i for i in range(n)]
        else:
            seeds = list(seed)
            if len(seeds) != n:
                raise ValueError(
                    f"seed must be None, an int or a list of {n} seeds, got {len(seeds)} seeds"
                )
        for i, s in enumerate(seeds):
            if s is not None:
                self._seed(i, s)
        self._started = True
        obs, _ = self._advance_any(np.ones(n, dtype=bool), np.zeros(n, dtype=np.int64))
        self._autoreset[:] = False
        return obs, self._cond.info()

    def step(self, actions):
        if not self._started:
            raise RuntimeError("call reset() before step()")
        actions = np.asarray(actions)
        if (
            actions.shape != (self.num_envs,)
            or actions.dtype.kind not in "iu"
            or (actions.size and (actions.min() < 0 or actions.max() > 3))
        ):
            raise ValueError(f"actions must be {self.num_envs} integers in 0..3, got {actions!r}")
        resetting = self._autoreset.copy()
        obs, (reward, terminated, truncated, info) = self._advance_any(
            resetting, actions.astype(np.int64)
        )
        self._autoreset = terminated | truncated
        return obs, reward, terminated, truncated, info

    def close(self, **kwargs):
        self._landers = []
        self.closed = True

    # -- internals --------------------------------------------------------------------------
    def _seed(self, i: int, seed: int) -> None:
        self._env_stream.seed(i, seeding.np_random(seed)[0])
        self._noise.seed(i, _own_rng(seed, _NOISE_STREAM))
        self._failure.seed(i, _own_rng(seed, _FAILURE_STREAM))
        self._force.seed(i, _own_rng(seed, _FORCE_STREAM))
        self._cond.seed(i, seed)

    def _advance_any(self, resetting: np.ndarray, actions: np.ndarray):
        return (self._advance_small if self.num_envs <= SMALL else self._advance)(
            resetting, actions
        )

    def _finish(self, obs, reward, terminated, resetting, info):
        """Time limit, observation noise and the condition's info, shared by both paths."""
        self._elapsed = np.where(resetting, 0, self._elapsed + 1)
        truncated = ~resetting & (self._elapsed >= MAX_EPISODE_STEPS)
        c = self._cond
        if c.may_noise:
            rows = c.on(self._all, c.noise_on)
            if rows.size == self.num_envs:
                z = self._noise.take(self._all, 8)  # (N, 8), reset observations are noisy too
                obs = (obs + z * c.noise_sd).astype(np.float32)
            elif rows.size:
                obs[rows] = (obs[rows] + self._noise.take(rows, 8) * c.noise_sd[rows]).astype(
                    np.float32
                )
        info.update(c.info())
        return obs, (reward, terminated, truncated, info)

    def _build(self, i: int) -> None:
        """Start sub-env i's next episode: its lander, and under a mixture its condition."""
        self._landers[i].build(self._defs, self.gravity, self._env_stream.take_one(i, RESET_DRAWS))
        self._cond.start_episode(i)

    def _advance_small(self, resetting: np.ndarray, actions: np.ndarray):
        """_advance for a few envs: the same draws and float64 operations, on Python lists."""
        n = self.num_envs
        reset_l = resetting.tolist()
        for i, r in enumerate(reset_l):
            if r:
                self._build(i)
        executed = [0 if r else a for r, a in zip(reset_l, actions.tolist())]
        info = {}
        stepping = ~resetting
        c = self._cond
        if c.may_fail and not all(reset_l):
            p = c.p.tolist()
            failed = [
                not r and p[i] > 0 and self._failure.take_one(i, 1)[0] < p[i]
                for i, r in enumerate(reset_l)
            ]
            executed = [0 if f else a for f, a in zip(failed, executed)]
            info.update(
                executed_action=np.array(executed, dtype=np.int64),
                _executed_action=stepping.copy(),
                engine_failed=np.array(failed, dtype=bool),
                _engine_failed=stepping.copy(),
            )
        forces = None
        if c.may_force and not all(reset_l):
            mean, sd, on = c.force_mean.tolist(), c.force_sd.tolist(), c.force_on.tolist()
            forces = [
                None if r or not on[i] else self._force.take_one(i, 2)
                for i, r in enumerate(reset_l)
            ]
            forces = [
                None if z is None else (m[0] + s[0] * z[0], m[1] + s[1] * z[1])
                for z, m, s in zip(forces, mean, sd)
            ]
            info.update(
                applied_force=np.array([f or (0.0, 0.0) for f in forces]),
                _applied_force=stepping.copy(),
            )
        dispersion = [self._env_stream.take_one(i, 2) for i in range(n)]
        flat = step_landers(self._landers, executed, dispersion, self._before, forces)
        rows = [flat[10 * i : 10 * i + 10] for i in range(n)]
        self._before = [[r[0], r[1], r[4]] for r in rows]
        obs, reward, terminated = self._shape_small(rows, executed, reset_l)
        return self._finish(obs, reward, terminated, resetting, info)

    def _advance(self, resetting: np.ndarray, actions: np.ndarray):
        """Reset the `resetting` sub-envs (each takes its reset's own physics step) and step the
        rest."""
        n = self.num_envs
        stepping = ~resetting
        for i in np.flatnonzero(resetting).tolist():
            self._build(i)
        info = {}
        executed = np.where(stepping, actions, 0)
        rows_step = self._all[stepping]
        c = self._cond
        if c.may_fail and rows_step.size:
            failed = np.zeros(n, dtype=bool)
            rows = c.on(rows_step, c.p > 0)
            if rows.size:
                failed[rows] = self._failure.take(rows, 1)[:, 0] < c.p[rows]
            executed = np.where(failed, 0, executed)
            info.update(
                executed_action=executed.copy(),
                _executed_action=stepping.copy(),
                engine_failed=failed,
                _engine_failed=stepping.copy(),
            )
        forces = None
        if c.may_force and rows_step.size:
            applied = np.zeros((n, 2))
            rows = c.on(rows_step, c.force_on)
            if rows.size:
                applied[rows] = c.force_mean[rows] + c.force_sd[rows] * self._force.take(rows, 2)
            pushed = (stepping & c.force_on).tolist()
            forces = [tuple(f) if s else None for f, s in zip(applied.tolist(), pushed)]
            info.update(applied_force=applied, _applied_force=stepping.copy())
        dispersion = self._env_stream.take(self._all, 2).tolist()
        raw = np.array(
            step_landers(self._landers, executed.tolist(), dispersion, self._before, forces),
            dtype=np.float64,
        ).reshape(n, 10)
        self._before = raw[:, [0, 1, 4]].tolist()
        obs, reward, terminated = self._shape(raw, executed, resetting)
        return self._finish(obs, reward, terminated, resetting, info)

    def _shape(self, raw: np.ndarray, executed: np.ndarray, resetting: np.ndarray):
        """Observation, reward and termination from raw Box2D rows, as LunarLander.step computes
        them.

        Each state column is ((raw - off) * mul) / div with the constants of LunarLander.step;
        the identity entries (- 0.0, * 1.0, / 1.0) are exact, so the values are bit-identical.
        """
        state = (raw[:, :8] - _OFF) * _MUL / _DIV  # (N, 8) float64
        sq = state[:, :4] * state[:, :4]
        terms = np.empty((len(raw), 5))
        np.sqrt(sq[:, 0::2] + sq[:, 1::2], out=terms[:, :2])  # |(s0, s1)|, |(s2, s3)|
        np.abs(state[:, 4], out=terms[:, 2])
        terms[:, 3:] = state[:, 6:8]
        terms *= _SHAPING  # a - b == a + (-b) exactly, so the signs can live in the products
        shaping = terms[:, 0] + terms[:, 1] + terms[:, 2] + terms[:, 3] + terms[:, 4]
        reward = (shaping - self._prev_shaping) - _FUEL[
            executed
        ]  # x - 0.0 == x: one fuel term per action
        self._prev_shaping = shaping
        crashed = (raw[:, 9] > 0) | (np.abs(state[:, 0]) >= 1.0)
        rested = raw[:, 8] == 0
        reward = np.where(rested, 100.0, np.where(crashed, -100.0, reward))
        reward[resetting] = 0.0
        terminated = (crashed | rested) & ~resetting
        return state.astype(np.float32), reward, terminated

    def _shape_small(self, rows: list, executed: list[int], resetting: list[bool]):
        """_shape for a few envs: the same float64 operations on Python floats (LunarLander.step's
        own form)."""
        states, rewards, terms = [], [], []
        prev = self._prev_shaping.tolist()
        for (x, y, vx, vy, angle, w, leg0, leg1, awake, game_over), a, r, i in zip(
            rows, executed, resetting, range(len(rows))
        ):
            s = [
                (x - _HALF_W) / _HALF_W,
                (y - _OFF_Y) / _HALF_H,
                vx * _HALF_W / FPS,
                vy * _HALF_H / FPS,
                angle,
                20.0 * w / FPS,
                leg0,
                leg1,
            ]
            shaping = (
                -100 * math.sqrt(s[0] * s[0] + s[1] * s[1])
                - 100 * math.sqrt(s[2] * s[2] + s[3] * s[3])
                - 100 * abs(angle)
                + 10 * leg0
                + 10 * leg1
            )
            reward = shaping - prev[i] - _FUEL_LIST[a]
            prev[i] = shaping
            crashed = game_over > 0 or abs(s[0]) >= 1.0
            if crashed:
                reward = -100.0
            if awake == 0:
                reward = 100.0
            states.append(s)
            rewards.append(0.0 if r else reward)
            terms.append(not r and (crashed or awake == 0))
        self._prev_shaping = np.array(prev)
        return np.array(states, dtype=np.float32), np.array(rewards), np.array(terms, dtype=bool)
