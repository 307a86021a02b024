"""n-step transitions from one-step env steps, on the host: per sub-env, the last n steps'
starts wait in a window while their discounted rewards accumulate.

At each vector step every waiting start adds gamma**k * r (k: the rewards it holds so far), and
a start leaves the window as a transition (s, a, R, s', terminated, gamma**k) once it holds n
rewards or its episode ends; an episode's end flushes every start of that episode, each with
its own k, so a time-limit truncation bootstraps from its last observation with the discount of
the rewards actually summed. Sub-envs step in lockstep, so one ring position serves them all.
gymnasium's autoreset steps start nothing.
"""

from __future__ import annotations

import numpy as np

from jaxlander.lander import OBS_DIM

_STATE = ("obs", "action", "ret", "rewards", "waiting")  # the arrays a checkpoint keeps


class NStepWindows:
    """Per sub-env windows of the last n starts; `push` turns one vector step into the
    transitions that leave (n rows per sub-env, a `valid` mask marking the real ones)."""

    def __init__(self, n: int, gamma: float, num_envs: int):
        if not isinstance(n, int) or n < 2:
            raise ValueError(
                f"NStepWindows needs n >= 2 (n = 1 stages env steps directly), got {n!r}"
            )
        self.n, self.gamma, self.num_envs = n, gamma, num_envs
        self.obs = np.zeros((num_envs, n, OBS_DIM), np.float32)
        self.action = np.zeros((num_envs, n), np.int32)
        self.ret = np.zeros((num_envs, n), np.float64)  # discounted reward sum so far
        self.rewards = np.zeros((num_envs, n), np.int64)  # rewards summed so far (k)
        self.waiting = np.zeros((num_envs, n), bool)
        self.slot = 0  # the ring position the next start takes

    @property
    def rows(self) -> int:
        """Rows `push` returns per vector step."""
        return self.num_envs * self.n

    def push(self, obs, action, step) -> tuple[tuple, np.ndarray]:
        """((obs, action, reward, next_obs, terminated, discount) of n rows per sub-env, valid):
        `obs` and `action` are the step's start, `step` the rollout's Transition after it."""
        s, real = self.slot, ~np.asarray(step.reset_step)
        self.obs[:, s], self.action[:, s] = obs, action
        self.ret[:, s], self.rewards[:, s], self.waiting[:, s] = 0.0, 0, real
        reward = np.asarray(step.reward, np.float64)[:, None]
        self.ret += np.where(self.waiting, self.gamma**self.rewards * reward, 0.0)
        self.rewards += self.waiting
        ended = (np.asarray(step.terminated) | np.asarray(step.truncated)) & real
        leave = self.waiting & ((self.rewards == self.n) | ended[:, None])
        m = self.rows
        rows = (
            self.obs.reshape(m, self.obs.shape[-1]).copy(),
            self.action.reshape(m).copy(),
            self.ret.reshape(m).astype(np.float32),
            np.repeat(np.asarray(step.obs, np.float32), self.n, axis=0),
            np.repeat(np.asarray(step.terminated, bool), self.n),
            (self.gamma**self.rewards).reshape(m).astype(np.float32),
        )
        self.waiting &= ~leave
        self.slot = (s + 1) % self.n
        return rows, leave.reshape(m)

    def state(self) -> tuple[dict, int]:
        """(the windows' arrays, the ring position), for a checkpoint."""
        return {name: getattr(self, name).copy() for name in _STATE}, self.slot

    def restore(self, arrays: dict, slot: int) -> None:
        for name in _STATE:
            setattr(self, name, np.array(arrays[name], dtype=getattr(self, name).dtype))
        self.slot = int(slot)
