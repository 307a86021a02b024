"""filter.py: the scalar Kalman filter on x against the Kalman steady state."""

import numpy as np
import pytest

from jaxlander.agents.filter import (
    KalmanFilter,
    kalman_init,
    kalman_reset,
    kalman_step,
    steady_state_var,
)


def _track(num_envs, steps, sd, q, seed=0):
    """Constant-velocity tracks in observation units with process noise q: (x, vx, z) (T, B)."""
    rng = np.random.default_rng(seed)
    vx = np.broadcast_to(rng.uniform(-0.5, 0.5, size=num_envs), (steps, num_envs))
    x = np.cumsum(vx / 100 + rng.normal(0, np.sqrt(q), size=(steps, num_envs)), axis=0)
    z = x + rng.normal(0, sd, size=x.shape)
    return x, vx, z


def _run(x, vx, z, sd, q):
    state, means, vars_ = kalman_init(x.shape[1]), [], []
    for t in range(x.shape[0]):
        state = kalman_step(state, z[t], vx[t], sd, q)
        means.append(state.mean)
        vars_.append(state.var)
    return np.array(means), np.array(vars_)


def test_error_variance_matches_the_steady_state_and_beats_the_measurement():
    sd, q = 0.05, 1e-6
    x, vx, z = _track(2000, 400, sd, q)
    means, vars_ = _run(x, vx, z, sd, q)
    p_inf = steady_state_var(sd, q)
    err = (means - x)[200:]  # past the transient (~sqrt(R/q) = 50 steps)
    assert err.var() == pytest.approx(p_inf, rel=0.05)
    assert abs(err.mean()) < 0.05 * np.sqrt(p_inf)  # unbiased
    np.testing.assert_allclose(vars_[-1], p_inf, rtol=1e-6)  # the filter knows its own variance
    assert err.var() < 0.05 * sd**2  # well below the measurement variance
    # the raw observation's error is the measurement variance
    assert (z - x).var() == pytest.approx(sd**2, rel=0.02)


def test_first_observation_starts_the_belief():
    state = kalman_step(
        kalman_init(3), np.array([0.1, -0.2, 0.3]), np.array([5.0, 0, 0]), 0.05, 1e-7
    )
    np.testing.assert_array_equal(state.mean, [0.1, -0.2, 0.3])
    np.testing.assert_allclose(state.var, 0.05**2)
    assert state.started.all()


def test_zero_noise_passes_the_observation_through():
    x, vx, z = _track(5, 50, 0.0, 1e-6)
    means, vars_ = _run(x, vx, z, 0.0, 1e-6)
    np.testing.assert_allclose(means, x, atol=1e-12)
    assert (vars_ == 0).all()


def test_transient_without_process_noise_is_the_running_mean():
    sd = 0.1
    x, vx, z = _track(3, 30, sd, 0.0, seed=3)
    means, vars_ = _run(x, vx, z, sd, 0.0)
    # with exact dynamics the estimate is the mean of the motion-corrected observations
    offset = x - x[0]
    expected = np.cumsum(z - offset, axis=0) / np.arange(1, 31)[:, None] + offset
    np.testing.assert_allclose(means, expected, atol=1e-10)
    np.testing.assert_allclose(vars_[:, 0], sd**2 / np.arange(1, 31))


def test_reset_mask_clears_only_the_masked_sub_envs():
    f = KalmanFilter(0.05, 1e-7)
    obs = np.zeros((4, 8), np.float32)
    for t in range(10):
        obs[:, 0] = 0.01 * t
        f.update(obs)
    before = f.state
    f.reset(np.array([False, True, False, True]))
    np.testing.assert_array_equal(f.state.started, [True, False, True, False])
    obs[:, 0] = [0.5, 0.6, 0.7, 0.8]
    after = f.update(obs)
    np.testing.assert_allclose(after.mean[[1, 3]], [0.6, 0.8], rtol=1e-6)  # restarted from z
    np.testing.assert_allclose(after.var[[1, 3]], 0.05**2)
    assert (after.var[[0, 2]] < before.var[[0, 2]]).all()  # kept their history
    f.reset()
    assert not f.state.started.any()
    with pytest.raises(ValueError, match="mask"):
        kalman_reset(f.state, np.ones(3, bool))


@pytest.mark.parametrize("sd,q", [(-0.1, 0.0), (0.1, -1.0), (float("nan"), 0.0)])
def test_bad_parameters_are_named(sd, q):
    with pytest.raises(ValueError, match="noise_sd|process_var"):
        KalmanFilter(sd, q)
