"""A scalar Kalman filter on the lander's x, one per sub-env, batched in numpy.

Only x is observed with noise; vx is observed exactly. In observation units (x scaled by
10 m, vx by 5 m/s, dt = 1/50 s) the lander moves

    x_{t+1} = x_t + vx_{t+1} / 100 + w_t,      w_t ~ N(0, process_var)

where vx_{t+1} is the horizontal velocity in the SAME observation as x_{t+1}: Box2D
integrates velocities first and then positions with the new velocity (semi-implicit Euler).
Measured on clean LunarLander-v3 rollouts (8 envs x 3000 steps, seeds 100-107):
residual variance of the model with vx_{t+1}: 5.2e-9 (heuristic controller) / 7.1e-8 (random
actions, many crashes); with the previous step's vx_t it is 4x / 2x larger (2.1e-8 / 1.7e-7).
Leg contact and crashes make the residual heavy-tailed (up to ~1e-2 on impacts).

The observation is z_t = x_t + v_t, v_t ~ N(0, noise_sd^2). Each step (`kalman_step`, given
the new observation): predict m += vx/100, P += process_var; update with gain
K = P / (P + R), m += K (z - m), P *= (1 - K). A sub-env that has not started (after `reset`)
takes its first observation as the mean with variance R (a flat prior: nothing about the
start state is assumed). With process_var q the posterior variance settles at

    P_inf = (-q + sqrt(q^2 + 4 q R)) / 2        (steady_state_var)

DEFAULT_PROCESS_VAR = 3e-8 was chosen by measurement (results/uncertainty/filter_process_var.json,
by the uncertainty study at bf8e057): on clean tracks (heuristic 8 x 2000 steps, random
8 x 1000) with synthetic x noise, it had the lowest RMSE of the filtered x over the grid
0..1e-5 averaged over both controllers and sd 0.05 / 0.1 (RMSE 0.18 x sd for the heuristic,
0.24 x sd for random play, dominated by each episode's first steps, where P ~ R / t), and an
honest variance (mean err^2 / P = 1.01 for the heuristic at sd 0.05). Values 0..3e-7 were
within 1% of each other in RMSE; 1e-5 was 10-25% worse.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np

VX_SCALE = 100.0  # x_{t+1} - x_t = vx_{t+1} / VX_SCALE in observation units
DEFAULT_PROCESS_VAR = 3e-8  # chosen by measurement, see the module docstring


class KalmanState(NamedTuple):
    mean: np.ndarray  # (B,) float64 posterior mean of x
    var: np.ndarray  # (B,) float64 posterior variance of x
    started: np.ndarray  # (B,) bool, False until the sub-env's first observation


def check_params(noise_sd: float, process_var: float) -> None:
    if not (isinstance(noise_sd, (int, float)) and math.isfinite(noise_sd) and noise_sd >= 0):
        raise ValueError(f"noise_sd must be a finite number >= 0, got {noise_sd!r}")
    if not (
        isinstance(process_var, (int, float)) and math.isfinite(process_var) and process_var >= 0
    ):
        raise ValueError(f"process_var must be a finite number >= 0, got {process_var!r}")


def kalman_init(num_envs: int) -> KalmanState:
    return KalmanState(
        mean=np.zeros(num_envs), var=np.zeros(num_envs), started=np.zeros(num_envs, dtype=bool)
    )


def kalman_reset(state: KalmanState, mask=None) -> KalmanState:
    """Forget the sub-envs where mask is True (all when None)."""
    if mask is None:
        return kalman_init(state.mean.shape[0])
    mask = np.asarray(mask, dtype=bool)
    if mask.shape != state.started.shape:
        raise ValueError(f"reset mask has shape {mask.shape}, expected {state.started.shape}")
    return state._replace(started=state.started & ~mask)


def kalman_step(state: KalmanState, z, vx, noise_sd: float, process_var: float) -> KalmanState:
    """Fold in one observation: z (B,) the noisy x, vx (B,) the exact velocity of the same step."""
    z = np.asarray(z, dtype=np.float64)
    vx = np.asarray(vx, dtype=np.float64)
    r = float(noise_sd) ** 2
    prior_mean = state.mean + vx / VX_SCALE
    prior_var = state.var + process_var
    total = prior_var + r
    gain = np.divide(prior_var, total, out=np.ones_like(total), where=total > 0)
    mean = prior_mean + gain * (z - prior_mean)
    var = (1.0 - gain) * prior_var
    fresh = ~state.started
    return KalmanState(
        mean=np.where(fresh, z, mean),
        var=np.where(fresh, r, var),
        started=np.ones_like(state.started),
    )


def steady_state_var(noise_sd: float, process_var: float) -> float:
    """The posterior variance the filter converges to with exact velocities."""
    q, r = float(process_var), float(noise_sd) ** 2
    return (-q + math.sqrt(q * q + 4 * q * r)) / 2


class KalmanFilter:
    """The filter's state for B sub-envs; `update(obs)` once per env step, `reset(mask)`."""

    def __init__(self, noise_sd: float, process_var: float = DEFAULT_PROCESS_VAR):
        check_params(noise_sd, process_var)
        self.noise_sd = float(noise_sd)
        self.process_var = float(process_var)
        self.state: KalmanState | None = None

    def reset(self, mask=None) -> None:
        if self.state is not None:
            self.state = kalman_reset(self.state, mask)

    def update(self, obs: np.ndarray) -> KalmanState:
        """obs (B, 8): fold in x (column 0) and vx (column 2); returns the posterior."""
        obs = np.asarray(obs)
        if self.state is None or self.state.mean.shape[0] != obs.shape[0]:
            self.state = kalman_init(obs.shape[0])
        self.state = kalman_step(self.state, obs[:, 0], obs[:, 2], self.noise_sd, self.process_var)
        return self.state
