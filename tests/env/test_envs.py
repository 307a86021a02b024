import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import jaxlander as jl
from jaxlander.env.forces import ForceSpec, engine_power

OPTION_VALUES = {"noise": (0.0, 0.05), "failure": (0.0, 0.2), "force": (None, "regular_11")}
COMBOS = [dict(zip(OPTION_VALUES, vals)) for vals in itertools.product(*OPTION_VALUES.values())]


def _rollout(env, actions, seed):
    obs, _ = env.reset(seed=seed)
    out = [obs]
    for a in actions:
        obs, reward, terminated, truncated, _ = env.step(int(a))
        out.append(np.append(obs, reward))
        if terminated or truncated:
            break
    return out


@pytest.mark.parametrize(
    "options", COMBOS, ids=lambda o: ",".join(f"{k}={v}" for k, v in o.items())
)
def test_check_env_passes_for_every_combination(options):
    env = jl.make_env(**options)
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert env.observation_space.contains(obs)


def test_zero_strength_is_identity_against_plain_gymnasium():
    rng = np.random.default_rng(0)
    actions = rng.integers(0, 4, size=300)
    plain = _rollout(gym.make("LunarLander-v3"), actions, seed=11)
    ours = _rollout(jl.make_env(noise=0.0, failure=0.0, force=None), actions, seed=11)
    assert len(plain) == len(ours)
    for a, b in zip(plain, ours):
        np.testing.assert_array_equal(a, b)


def test_zero_strength_wrappers_are_identity_too():
    # the wrappers themselves at zero strength, not just their absence
    from jaxlander.env.wrappers import EngineFailure, NoisyObservation, RandomForce

    rng = np.random.default_rng(1)
    actions = rng.integers(0, 4, size=300)
    plain = _rollout(gym.make("LunarLander-v3"), actions, seed=5)
    wrapped = NoisyObservation(EngineFailure(gym.make("LunarLander-v3"), 0.0), np.zeros(8))
    ours = _rollout(wrapped, actions, seed=5)
    for a, b in zip(plain, ours):
        np.testing.assert_array_equal(a, b)
    # a zero force is applied without waking the body; physics stays identical
    forced = _rollout(
        RandomForce(gym.make("LunarLander-v3"), ForceSpec(mean=(0.0, 0.0), sd=(0.0, 0.0))),
        actions,
        seed=5,
    )
    for a, b in zip(plain, forced):
        np.testing.assert_array_equal(a, b)


def test_noise_on_x_has_the_requested_mean_and_sd_and_leaves_other_dims_exact():
    sd = 0.1
    noisy, clean = jl.make_env(noise=sd), jl.make_env()
    diffs = []
    for seed in range(20):
        o_n, _ = noisy.reset(seed=seed)
        o_c, _ = clean.reset(seed=seed)
        diffs.append(o_n - o_c)  # the reset observation is noisy too
        for _ in range(400):
            o_n, _, t, tr, _ = noisy.step(0)
            o_c, *_ = clean.step(0)
            diffs.append(o_n - o_c)
            if t or tr:
                break
    d = np.array(diffs)
    assert d.shape[0] > 1000
    assert abs(d[:, 0].mean()) < 4 * sd / np.sqrt(len(d))
    assert d[:, 0].std() == pytest.approx(sd, rel=0.08)
    np.testing.assert_array_equal(d[:, 1:], 0.0)
    assert abs(d[0, 0]) > 0  # reset observation perturbed


def test_noise_on_other_dimensions_as_an_option():
    sds = (0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    noisy, clean = jl.make_env(noise=sds), jl.make_env()
    o_n, _ = noisy.reset(seed=3)
    o_c, _ = clean.reset(seed=3)
    d = [o_n - o_c]
    for _ in range(200):
        o_n, *_ = noisy.step(0)
        o_c, *_ = clean.step(0)
        d.append(o_n - o_c)
    d = np.array(d)
    assert d[:, 1].std() == pytest.approx(0.2, rel=0.25)
    np.testing.assert_array_equal(d[:, [0, 2, 3, 4, 5, 6, 7]], 0.0)


def test_engine_failure_rate_and_executed_action():
    p = 0.2
    env = jl.make_env(failure=p, seed=0)
    failed = asked = 0
    for _ in range(5000):
        _, _, t, tr, info = env.step(2)
        asked += 1
        failed += info["executed_action"] == 0
        assert info["executed_action"] in (0, 2)
        assert info["engine_failed"] == (info["executed_action"] == 0)
        if t or tr:
            env.reset()
    rate = failed / asked
    assert abs(rate - p) < 4 * np.sqrt(p * (1 - p) / asked)


def _lander_mass(env):
    u = env.unwrapped
    return u.lander.mass + sum(leg.mass for leg in u.legs)


@pytest.mark.parametrize("regime", ["regular_01", "regular_11", "medium"])
def test_force_regimes_change_velocity_by_the_expected_mean_per_step(regime):
    spec = jl.FORCE_REGIMES[regime]
    forced, clean = jl.make_env(force=regime, seed=2), jl.make_env(seed=2)
    mass = _lander_mass(clean)
    dvs = []
    for _ in range(25):  # free flight: same seed and actions, so the difference is the force
        v_before = np.subtract(
            forced.unwrapped.lander.linearVelocity, clean.unwrapped.lander.linearVelocity
        )
        forced.step(0)
        clean.step(0)
        v_after = np.subtract(
            forced.unwrapped.lander.linearVelocity, clean.unwrapped.lander.linearVelocity
        )
        dvs.append(v_after - v_before)
    dvs = np.array(dvs)
    expected_mean = np.array(spec.mean_newtons) / mass / 50.0
    expected_sd = np.array(spec.sd_newtons) / mass / 50.0
    tol = 4 * expected_sd / np.sqrt(len(dvs)) + 1e-6
    assert np.all(np.abs(dvs.mean(axis=0) - expected_mean) < tol)
    assert dvs[:, 1].std() == pytest.approx(expected_sd[1], rel=0.5)


def test_force_units_are_engine_powers_per_axis():
    spec = jl.FORCE_REGIMES["large"]
    assert spec.mean_newtons == pytest.approx((2 * engine_power()[0], 2 * engine_power()[1]))
    assert spec.sd_newtons == pytest.approx((5 * 0.6, 5 * 13.0))
    assert set(jl.FORCE_REGIMES) == {
        "regular_00",
        "regular_01",
        "regular_10",
        "regular_11",
        "medium",
        "large",
    }


@pytest.mark.parametrize("options", [COMBOS[-1], {"noise": 0.1}], ids=["combined", "noise"])
def test_same_seed_same_trajectory_different_seed_differs(options):
    actions = np.random.default_rng(2).integers(0, 4, size=200)
    a = _rollout(jl.make_env(**options), actions, seed=7)
    b = _rollout(jl.make_env(**options), actions, seed=7)
    c = _rollout(jl.make_env(**options), actions, seed=8)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x, y)
    assert not np.array_equal(a[0], c[0])


def test_vector_env_is_next_step_autoreset_and_seeded_per_sub_env():
    env = jl.make_vec_env(3, noise=0.05, seed=10)
    assert env.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    obs, _ = env.reset(seed=10)
    single = jl.make_env(noise=0.05)
    for i in range(3):
        o, _ = single.reset(seed=10 + i)
        np.testing.assert_array_equal(obs[i], o)
    assert env.single_observation_space.contains(obs[0])


@pytest.mark.parametrize(
    "kwargs, names",
    [
        (dict(noise=-0.1), ["noise", "-0.1", ">= 0"]),
        (dict(noise="big"), ["noise", "'big'"]),
        (dict(noise=(0.1, 0.2)), ["noise", "8"]),
        (dict(failure=1.5), ["failure", "1.5", "[0, 1]"]),
        (dict(failure=-0.01), ["failure", "-0.01"]),
        (dict(failure="0.2"), ["failure", "'0.2'"]),
        (dict(force="hurricane"), ["force", "'hurricane'", "regular_00", "large"]),
        (dict(force=((0, -1), (0, 1))), ["force.sd", ">= 0"]),
        (dict(force=42), ["force", "42"]),
    ],
)
def test_bad_values_raise_value_error_naming_parameter_value_and_allowed(kwargs, names):
    with pytest.raises(ValueError) as info:
        jl.make_env(**kwargs)
    for name in names:
        assert name in str(info.value)


def test_bad_num_envs():
    with pytest.raises(ValueError, match="num_envs"):
        jl.make_vec_env(0)
