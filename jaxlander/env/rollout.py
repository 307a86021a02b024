"""The one Python env loop's bookkeeping: autoreset masking and episode statistics.

gymnasium's NEXT_STEP autoreset: after sub-env i ends an episode (terminated or truncated),
the next `step` resets it, ignores its action and returns the first observation of a new
episode with reward 0. That step is not a transition; `Transition.reset_step` marks it so
learners can mask it. Sub-envs are grouped (a population: group g owns sub-envs
g*E .. g*E+E-1), and each group counts its finished episodes separately. Under a condition
mixture each finished episode also keeps the condition it ran in (from the step's info).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxlander.env.mixture import CONDITION_INFO_KEYS


class Transition(NamedTuple):
    """What one vector-env step returned, as numpy arrays over the N sub-envs."""

    obs: np.ndarray  # (N, 8) float32, the observation after the step
    reward: np.ndarray  # (N,) float32
    terminated: np.ndarray  # (N,) bool
    truncated: np.ndarray  # (N,) bool
    reset_step: np.ndarray  # (N,) bool: an autoreset step, not a transition
    info: dict


class Episodes(NamedTuple):
    """Finished episodes in the order they ended."""

    group: np.ndarray  # (n,) int32, which population member
    env: np.ndarray  # (n,) int32, which sub-env
    ret: np.ndarray  # (n,) float64, undiscounted return
    length: np.ndarray  # (n,) int32, steps
    truncated: np.ndarray  # (n,) bool, ended by the time limit
    end_step: np.ndarray  # (n,) int64, the group's env steps when it ended
    # The episode's condition under a mixture (env/mixture.py); NaN and "" where the env draws
    # none. None only in Episodes built by hand.
    noise: np.ndarray | None = None  # (n,) float64, sd on the observed x
    failure: np.ndarray | None = None  # (n,) float64, no-op probability
    force: np.ndarray | None = None  # (n,) str, a regime name or "none"


class EpisodeEnd(NamedTuple):
    """One finished episode, as the rollout logged it when it ended."""

    group: int  # which population member
    env: int  # which sub-env
    ret: float  # undiscounted return
    length: int  # steps
    truncated: bool  # ended by the time limit
    end_step: int  # the group's env steps when it ended


class VecRollout:
    """Steps a NEXT_STEP vector env and keeps per-sub-env returns, lengths and episode logs."""

    def __init__(self, env, env_seeds: list[int], num_groups: int = 1):
        n = env.num_envs
        if len(env_seeds) != n or n % num_groups:
            raise ValueError(
                f"need one seed per sub-env ({n}) and sub-envs divisible by groups ({num_groups}); "
                f"got {len(env_seeds)} seeds"
            )
        self.env = env
        self.num_envs = n
        self.num_groups = num_groups
        self.group_of_env = np.repeat(np.arange(num_groups), n // num_groups)
        obs, _ = env.reset(seed=list(env_seeds))
        self.obs = obs
        self._ret = np.zeros(n)
        self._len = np.zeros(n, dtype=np.int64)
        self._prev_done = np.zeros(n, dtype=bool)
        self.group_steps = np.zeros(num_groups, dtype=np.int64)  # real transitions per group
        self.episodes_done = np.zeros(num_groups, dtype=np.int64)
        self._log: list[EpisodeEnd] = []  # per finished episode, in the order they ended
        self._conditions: list[tuple] = []  # (noise, failure, force) per episode, beside _log

    def step(self, actions: np.ndarray) -> Transition:
        obs, reward, terminated, truncated, info = self.env.step(np.asarray(actions))
        reset_step = self._prev_done
        real = ~reset_step
        self._ret = np.where(real, self._ret + reward, 0.0)
        self._len = np.where(real, self._len + 1, 0)
        self.group_steps += real.reshape(self.num_groups, -1).sum(
            axis=1
        )  # groups are blocks of envs
        done = (terminated | truncated) & real
        if done.any():
            idx = np.flatnonzero(done)
            groups = self.group_of_env[idx]
            np.add.at(self.episodes_done, groups, 1)
            for i, g in zip(idx, groups):
                self._log.append(
                    EpisodeEnd(g, i, self._ret[i], self._len[i], truncated[i], self.group_steps[g])
                )
            self._conditions.extend(_conditions(info, idx))
        self._prev_done = done
        self.obs = obs
        return Transition(
            obs, reward.astype(np.float32), terminated & real, truncated & real, reset_step, info
        )

    def episodes(self, group: int | None = None) -> Episodes:
        rows = [
            (*r, *c)
            for r, c in zip(self._log, self._conditions)
            if group is None or r.group == group
        ]
        cols = list(zip(*rows)) if rows else [()] * 9
        return Episodes(
            group=np.array(cols[0], dtype=np.int32),
            env=np.array(cols[1], dtype=np.int32),
            ret=np.array(cols[2], dtype=np.float64),
            length=np.array(cols[3], dtype=np.int32),
            truncated=np.array(cols[4], dtype=bool),
            end_step=np.array(cols[5], dtype=np.int64),
            noise=np.array(cols[6], dtype=np.float64),
            failure=np.array(cols[7], dtype=np.float64),
            force=np.array(cols[8], dtype=str),
        )

    @property
    def num_finished(self) -> int:
        """Episodes finished so far, all groups together."""
        return len(self._log)

    def finished(self, start: int = 0, stop: int | None = None) -> list[EpisodeEnd]:
        """The finished episodes start..stop (by the order they ended), one EpisodeEnd each."""
        return self._log[start:stop]

    def recent_mean_return(self, window: int = 100) -> float:
        rets = [r.ret for r in self._log[-window:]]
        return float(np.mean(rets)) if rets else float("nan")


def _conditions(info: dict, idx: np.ndarray) -> list[tuple]:
    """(noise, failure, force) of the sub-envs `idx` from a step's info: the episode that just
    ended, since NEXT_STEP autoreset draws the next condition only on the following step."""
    if "condition_force" not in info:
        return [(np.nan, np.nan, "")] * len(idx)
    noise, failure, force = (info[k][idx].tolist() for k in CONDITION_INFO_KEYS)
    return list(zip(noise, failure, force))
