"""A one-step observation history: the agent's input is the observation, its change since the
previous observation and the previous action.

Why: engine failure turns an action into a no-op step by step, with a probability drawn per
episode under a mixture, and one observation cannot show whether the last firing pushed. The
change since the last step beside the action that was chosen can: a main-engine step that
failed leaves vy falling by gravity alone (a change of -0.027 per step in observation units,
against +0.016 on average when it fires: clean LunarLander-v3, random actions, seed 3, 3000
steps in flight). The change is scaled by DELTA_SCALE so it reaches the network at about the
observation's own scale. At an episode's first step there is no previous step: the change
and the action are zeros. Which observation columns the change covers is HISTORY_CHANGES'
choice: "all" eight, or "velocities" (vx, vy and the angular velocity), the ones a firing
engine moves; the change of an x observed with noise (sd up to 0.1, x10) is mostly noise.

Measured in `sweep robust` (results/robust/README.md): neither layout helped the generalist
under engine failure, with or without the controller's demonstrations.

`ObservationHistory` keeps one sub-env's previous observation and action per row, in numpy.
Training (train/dqn_trainer.py) and the demonstrations call `features` before acting and
`advance` after the env step; the greedy agent (dqn_agent.py) calls `features` and `record`,
and the evaluation protocol its `reset` on the autoreset step: the same sequence.
"""

from __future__ import annotations

import numpy as np

from jaxlander.lander import N_ACTIONS, OBS_DIM

# the "all" layout's width: observation, scaled change of every column, one-hot last action
HISTORY_DIM = 2 * OBS_DIM + N_ACTIONS
DELTA_SCALE = 10.0  # per-step changes are ~0.01-0.05; x10 brings them near the inputs' scale
# the observation columns whose change the features hold
HISTORY_CHANGES = {"all": tuple(range(OBS_DIM)), "velocities": (2, 3, 5)}


def check_change(change: str) -> str:
    if change not in HISTORY_CHANGES:
        raise ValueError(
            f"history change must be one of {list(HISTORY_CHANGES)} (the observation columns "
            f"whose change since the last step the network sees), got {change!r}"
        )
    return change


def input_dim(history: bool, change: str = "all") -> int:
    """The network's input width with or without the history features."""
    if not history:
        return OBS_DIM
    return OBS_DIM + len(HISTORY_CHANGES[check_change(change)]) + N_ACTIONS


class ObservationHistory:
    """Per sub-env: the previous observation and action, and whether the episode has one."""

    def __init__(self, num_envs: int, change: str = "all"):
        self.columns = list(HISTORY_CHANGES[check_change(change)])
        self.prev_obs = np.zeros((num_envs, OBS_DIM), np.float32)
        self.prev_action = np.zeros(num_envs, np.int32)
        self.started = np.zeros(num_envs, bool)

    @property
    def num_envs(self) -> int:
        return self.started.shape[0]

    def reset(self, mask=None) -> None:
        """Forget the sub-envs where mask is True (all when None): their next step is a first."""
        if mask is None:
            self.started[:] = False
        else:
            self.started &= ~np.asarray(mask, bool)

    def features(self, obs) -> np.ndarray:
        """(B, input_dim) float32 inputs for observations `obs` (B, 8); the state unchanged."""
        obs = np.asarray(obs, np.float32)
        if obs.shape != self.prev_obs.shape:
            raise ValueError(
                f"observation history of {self.num_envs} sub-envs got observations of shape "
                f"{obs.shape}, expected {self.prev_obs.shape}"
            )
        started = self.started[:, None]
        change = (obs - self.prev_obs)[:, self.columns]
        delta = np.where(started, change * DELTA_SCALE, 0.0)
        action = np.where(started, np.eye(N_ACTIONS, dtype=np.float32)[self.prev_action], 0.0)
        return np.concatenate([obs, delta, action], axis=1).astype(np.float32)

    def record(self, obs, action) -> None:
        """The step's observation and the action chosen on it become the previous ones."""
        self.prev_obs = np.array(obs, np.float32)
        self.prev_action = np.asarray(action, np.int32).reshape(-1).copy()
        self.started[:] = True

    def advance(self, obs, action, next_obs, reset_step) -> np.ndarray:
        """After acting `action` on `obs` and the env step: record them, forget the sub-envs
        that start a new episode (gymnasium's autoreset step), and give the features of
        `next_obs`."""
        self.record(obs, action)
        self.reset(reset_step)
        return self.features(next_obs)

    def state(self) -> dict:
        """The arrays a checkpoint keeps."""
        return {"prev_obs": self.prev_obs, "prev_action": self.prev_action, "started": self.started}

    def restore(self, arrays: dict) -> None:
        self.prev_obs = np.array(arrays["prev_obs"], np.float32)
        self.prev_action = np.array(arrays["prev_action"], np.int32)
        self.started = np.array(arrays["started"], bool)


class NoHistory:
    """The plain observation: what a network without history features acts on."""

    def reset(self, mask=None) -> None:
        pass

    def features(self, obs) -> np.ndarray:
        return np.asarray(obs, np.float32)

    def advance(self, obs, action, next_obs, reset_step) -> np.ndarray:
        return self.features(next_obs)


def make_history(history: bool, num_envs: int, change: str = "all"):
    """An ObservationHistory of `num_envs` sub-envs (the change of `change`'s columns), or
    NoHistory."""
    return ObservationHistory(num_envs, change) if history else NoHistory()
