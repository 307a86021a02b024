"""What a condition-aware DQN appends to the lander's 8 observations: the episode's condition,
true ("oracle") or estimated from the episode so far ("estimated").

- oracle (ORACLE_DIM numbers): noise sd on x, engine-failure probability, and the force regime's
  mean and sd per axis in engine-power units (forces.py), scaled to about [0, 1]. A measurement
  of what knowing the condition buys, not an agent to ship: it reads the simulator's condition.
- estimated (ESTIMATE_DIM numbers): running statistics of the velocity changes the agent has
  seen this episode, split by the action it chose (no-op, main engine, side engines), over
  the steps in free flight (no leg in contact before or after). Under a force the no-op steps'
  mean change shifts and their spread grows; under engine failure the main engine's mean push
  and the side engines' mean turn shrink. The network reads the condition off them. Velocities
  carry no observation noise (only x does), so the statistics read the same through the
  Kalman filter on x.

The estimator is a pure function of its state (EstimatorState, numpy, one row per sub-env):
`observe` takes the newest observations (adding the transition from the previous ones under
the action chosen there), `acted` records the actions chosen on them, `reset` forgets the
sub-envs whose episode starts afresh. The trainer (train/dqn_trainer.py) and the saved agent
(dqn_agent.DQNAgent) both drive it in that order, so training and evaluation see the same
numbers.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from jaxlander.lander import OBS_DIM

CONDITION_INPUTS = ("none", "oracle", "estimated")
ORACLE_DIM = 6
ESTIMATE_DIM = 11
DV_SCALE = 20.0  # one step's velocity change in observation units is ~0.03: to ~1
DV_CLIP = 0.2  # contacts and crashes jump further; clipped, they do not swamp the means
COUNT_SCALE = 7.0  # log1p(1000 steps) ~ 6.9
_VX, _VY, _OMEGA, _LEGS = 2, 3, 5, slice(6, 8)


def check_condition_input(kind: str) -> str:
    if kind not in CONDITION_INPUTS:
        raise ValueError(f"condition_input must be one of {CONDITION_INPUTS}, got {kind!r}")
    return kind


def input_dim(kind: str) -> int:
    """The network's input width for `kind`: the 8 observations and what is appended."""
    extra = {"none": 0, "oracle": ORACLE_DIM, "estimated": ESTIMATE_DIM}
    return OBS_DIM + extra[check_condition_input(kind)]


def oracle_features(noise, failure, force_mean, force_sd) -> np.ndarray:
    """(N, ORACLE_DIM) float32: the true condition of N episodes: noise sd, failure probability
    (N,), the force's mean and sd per axis (N, 2) in engine-power units (zeros: no force)."""
    noise = np.atleast_1d(np.asarray(noise, np.float64))
    out = np.zeros((len(noise), ORACLE_DIM), np.float32)
    out[:, 0] = noise * 10.0  # noise sd <= 0.15
    out[:, 1] = np.asarray(failure, np.float64) * 3.0  # failure <= 0.3
    out[:, 2:4] = np.asarray(force_mean, np.float64).reshape(-1, 2) / 2.0  # means <= 2 units
    out[:, 4:6] = np.asarray(force_sd, np.float64).reshape(-1, 2) / 5.0  # sds <= 5 units
    return out


class EstimatorState(NamedTuple):
    """Per sub-env: the last observation and action, and the sums behind the statistics."""

    prev_obs: np.ndarray  # (N, 8) float32
    prev_action: np.ndarray  # (N,) int64; -1: no action on prev_obs yet
    noop: np.ndarray  # (N, 5): count, sum dvx, sum dvy, sum dvx^2, sum dvy^2
    main: np.ndarray  # (N, 3): count, sum dvy, sum dvy^2
    side: np.ndarray  # (N, 3): count, sum of the turn toward the engine's side, its square


def estimator_init(num_envs: int) -> EstimatorState:
    return EstimatorState(
        prev_obs=np.zeros((num_envs, OBS_DIM), np.float32),
        prev_action=np.full(num_envs, -1, np.int64),
        noop=np.zeros((num_envs, 5), np.float32),
        main=np.zeros((num_envs, 3), np.float32),
        side=np.zeros((num_envs, 3), np.float32),
    )


def estimator_reset(state: EstimatorState, mask=None) -> EstimatorState:
    """The state with the sub-envs where `mask` is True (all when None) forgotten."""
    fresh = estimator_init(len(state.prev_action))
    if mask is None:
        return fresh
    mask = np.asarray(mask, bool)
    return EstimatorState(
        *(
            np.where(mask.reshape(-1, *([1] * (old.ndim - 1))), new, old)
            for old, new in zip(state, fresh)
        )
    )


def estimator_observe(state: EstimatorState, obs) -> EstimatorState:
    """The state after the observations `obs` (N, 8): the transition from prev_obs under
    prev_action counted where both are in free flight; obs becomes prev_obs, with no action yet."""
    obs = np.asarray(obs, np.float32)[:, :OBS_DIM]
    prev, action = state.prev_obs, state.prev_action
    free = (action >= 0) & ~(prev[:, _LEGS] > 0).any(axis=1) & ~(obs[:, _LEGS] > 0).any(axis=1)
    dv = np.clip(obs - prev, -DV_CLIP, DV_CLIP) * np.float32(DV_SCALE)
    dvx, dvy = dv[:, _VX], dv[:, _VY]
    # the left engine (action 1) turns the lander one way, the right (3) the other
    turn = np.where(action == 1, dv[:, _OMEGA], -dv[:, _OMEGA])
    noop = free & (action == 0)
    main = free & (action == 2)
    side = free & ((action == 1) | (action == 3))
    # float32 throughout: a checkpoint keeps the sums as they are (JAX arrays hold no float64)
    add = lambda sums, on, cols: sums + on[:, None] * np.stack(cols, axis=1)  # noqa: E731
    one = np.ones_like(dvx)
    return EstimatorState(
        prev_obs=obs.copy(),
        prev_action=np.full_like(action, -1),
        noop=add(state.noop, noop, [one, dvx, dvy, dvx**2, dvy**2]),
        main=add(state.main, main, [one, dvy, dvy**2]),
        side=add(state.side, side, [one, turn, turn**2]),
    )


def estimator_acted(state: EstimatorState, actions) -> EstimatorState:
    """The state with the actions chosen on prev_obs recorded."""
    return state._replace(prev_action=np.asarray(actions, np.int64).reshape(-1).copy())


def _mean_sd(count, total, squares):
    n = np.maximum(count, 1.0)
    mean = total / n
    return mean, np.sqrt(np.maximum(squares / n - mean**2, 0.0))


def estimator_features(state: EstimatorState) -> np.ndarray:
    """(N, ESTIMATE_DIM) float32: no-op mean and sd of dvx and dvy, main-engine mean and sd of
    dvy, side-engine mean and sd of the turn, and the three counts (log-scaled)."""
    c0, sx, sy, qx, qy = state.noop.T
    mx, dx = _mean_sd(c0, sx, qx)
    my, dy = _mean_sd(c0, sy, qy)
    c2, s2, q2 = state.main.T
    m2, d2 = _mean_sd(c2, s2, q2)
    c1, s1, q1 = state.side.T
    m1, d1 = _mean_sd(c1, s1, q1)
    counts = [np.log1p(c) / COUNT_SCALE for c in (c0, c2, c1)]
    return np.stack([mx, my, dx, dy, m2, d2, m1, d1, *counts], axis=1).astype(np.float32)


class ConditionTracker:
    """One batch of sub-envs' appended inputs, for the trainer and the agent alike: call
    `reset(mask)` where episodes start, `augment(obs)` on each new observation (the inputs the
    network reads), `acted(actions)` with the actions chosen on it. The oracle reads the
    condition from the env's info (`observe_info`, under a mixture: `regimes` maps the force
    names there to their (mean, sd) pairs) or is given a fixed one (`given`, an evaluation in one
    condition). The env's regimes are passed in, not imported: agents do not import env."""

    def __init__(self, kind: str, regimes: dict | None = None):
        self.kind = check_condition_input(kind)
        self.regimes = regimes
        self.state: EstimatorState | None = None
        self.fixed: np.ndarray | None = None  # (ORACLE_DIM,): the oracle's given condition
        self.oracle: np.ndarray | None = None  # (N, ORACLE_DIM): from the last info

    def given(self, noise: float, failure: float, force_mean=(0.0, 0.0), force_sd=(0.0, 0.0)):
        """A fixed condition (its force's mean and sd in engine-power units)."""
        self.fixed = oracle_features([noise], [failure], [force_mean], [force_sd])[0]

    def reset(self, mask=None) -> None:
        if self.state is not None:
            self.state = estimator_reset(self.state, mask)

    def observe_info(self, info: dict) -> None:
        if self.kind != "oracle" or "condition_force" not in info:
            return
        if self.regimes is None:
            raise ValueError(
                "an oracle DQN under a mixture needs the force regimes: agent.condition.regimes = "
                "{name: (spec.mean, spec.sd) for name, spec in jaxlander.env.forces.FORCE_REGIMES"
                ".items()}"
            )
        none = ((0.0, 0.0), (0.0, 0.0))
        pairs = [self.regimes.get(name, none) for name in info["condition_force"].tolist()]
        mean, sd = (np.array([p[i] for p in pairs], np.float64) for i in (0, 1))
        self.oracle = oracle_features(info["condition_noise"], info["condition_failure"], mean, sd)

    def augment(self, obs) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        if self.kind == "none":
            return obs
        if self.kind == "oracle":
            return np.concatenate([obs, self._oracle(len(obs))], axis=1)
        if self.state is None or len(self.state.prev_action) != len(obs):
            self.state = estimator_init(len(obs))
        self.state = estimator_observe(self.state, obs)
        return np.concatenate([obs, estimator_features(self.state)], axis=1)

    def acted(self, actions) -> None:
        if self.state is not None:
            self.state = estimator_acted(self.state, actions)

    def _oracle(self, n: int) -> np.ndarray:
        if self.oracle is not None and len(self.oracle) == n:
            return self.oracle
        if self.fixed is None:
            raise ValueError(
                "an oracle DQN needs the episode's condition: an env with a mixture (its info "
                "names it) or one given with `given(noise, failure, force)`"
            )
        return np.tile(self.fixed, (n, 1))

    def snapshot(self, num_envs: int) -> EstimatorState:
        """What a checkpoint keeps of it: the estimator's state (fresh where there is none; the
        oracle reads its condition afresh from the next step's info)."""
        return self.state if self.state is not None else estimator_init(num_envs)

    def restore(self, state: EstimatorState) -> None:
        if self.kind == "estimated":
            self.state = EstimatorState(*(np.asarray(x) for x in state))
