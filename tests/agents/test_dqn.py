"""DQN engine: scan vs sequential updates, TD targets against NumPy, probe envs, determinism,
population slices, saved agents and the CLI."""

import json
import re
from dataclasses import replace

import chex
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlander.agents import replay
from jaxlander.agents.dqn_agent import DQNAgent
from jaxlander.agents.dqn_learner import LearnerSpec, make_learner
from jaxlander.agents.saved import AgentFileError, load_agent, save_agent_object
from jaxlander.env.options import EnvOptions
from jaxlander.train.dqn_trainer import DQNConfig, epsilon, preset, train_dqn

SMALL = dict(hidden=(16, 16), buffer_size=256)
# The learner's defaults are the tuned preset's; these tests were written for plain SGD steps.
PLAIN = dict(max_grad_norm=0.0)


def filled(learner, transitions: replay.Batch, key=0):
    state = learner.init(jax.random.key(key))
    return learner.store(state, transitions, jnp.ones(transitions.action.shape[0], bool))


def random_batch(n=32, seed=0):
    rng = np.random.default_rng(seed)
    return replay.Batch(
        obs=rng.normal(size=(n, 8)).astype(np.float32),
        action=rng.integers(0, 4, n).astype(np.int32),
        reward=rng.normal(size=n).astype(np.float32),
        next_obs=rng.normal(size=(n, 8)).astype(np.float32),
        terminated=rng.random(n) < 0.3,
    )


@pytest.mark.slow
def test_scan_of_k_updates_equals_k_sequential_steps():
    spec = LearnerSpec(grad_steps=3, batch_size=8, target_update=2, **PLAIN, **SMALL)
    learner = make_learner(spec)
    state = learner.init(jax.random.key(0))
    batch, valid = random_batch(), jnp.ones(32, bool)
    scanned, _ = jax.jit(learner.update)(state, batch, valid)
    seq = learner.store(state, batch, valid)
    key, sub = jax.random.split(seq.key)
    seq = seq._replace(key=key)
    for k in jax.random.split(sub, 3):
        seq, _ = jax.jit(learner.grad_step)(seq, k)
    for a, b in zip(jax.tree.leaves(scanned), jax.tree.leaves(seq)):
        if jnp.issubdtype(a.dtype, jax.dtypes.prng_key):
            a, b = jax.random.key_data(a), jax.random.key_data(b)
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=1e-5, atol=1e-6)
    assert int(scanned.grad_steps) == 3
    # target copied at step 2 only: equals the online params of step 2, not of step 3
    assert not np.allclose(
        jax.tree.leaves(scanned.target_params)[0], jax.tree.leaves(scanned.params)[0]
    )


@pytest.mark.slow
def test_paper_shaped_population_update_writes_the_ring_in_place_and_matches_the_learner():
    """One seed, one row stored and one gradient step per call (the paper preset's shape): the
    jitted, vmapped, donating update must not copy the ring (XLA did, every call, so its cost
    grew with capacity) and gives what the plain learner gives, ring and parameters."""
    from jaxlander.agents.dqn_learner import make_population
    from jaxlander.bench.replay_timing import ring_copies

    spec = LearnerSpec(
        hidden=(16, 16),
        buffer_size=5,
        batch_size=8,
        grad_steps=1,
        target_update=0,
        double=False,
        loss="mse",
        **PLAIN,
    )
    learner, pop = make_learner(spec), make_population(spec)
    ref = learner.init(jax.random.key(0))
    state = jax.tree.map(lambda x: x[None], ref)  # a population of one, the same seed
    ref_update = jax.jit(learner.update)
    valid = np.ones((1, 1), bool)
    compiled = pop.update.lower(
        state, jax.tree.map(lambda x: x[None, :1], random_batch()), valid
    ).compile()
    assert ring_copies(compiled.as_text(), 1, 5) == 0
    for step in range(12):  # wraps around the 5-row ring twice
        batch = random_batch(1, seed=step)
        state, metrics = pop.update(state, jax.tree.map(lambda x: x[None], batch), valid)
        ref, ref_metrics = ref_update(ref, batch, valid[0])
        for a, b in zip(jax.tree.leaves(state.replay), jax.tree.leaves(ref.replay)):
            np.testing.assert_array_equal(np.asarray(a)[0], np.asarray(b))
        for a, b in zip(jax.tree.leaves(state.params), jax.tree.leaves(ref.params)):
            np.testing.assert_allclose(np.asarray(a)[0], np.asarray(b), rtol=1e-6, atol=1e-7)
        np.testing.assert_allclose(
            np.asarray(metrics.td_loss)[0], np.asarray(ref_metrics.td_loss), rtol=1e-6
        )
    assert int(state.replay.size[0]) == 5 and int(state.grad_steps[0]) == 12


def numpy_q(params, obs):
    p = params["params"]
    x = obs
    n = len(p)
    for i in range(n):
        x = x @ np.asarray(p[f"Dense_{i}"]["kernel"]) + np.asarray(p[f"Dense_{i}"]["bias"])
        if i < n - 1:
            x = np.maximum(x, 0)
    return x


@pytest.mark.parametrize("double", [True, False])
@pytest.mark.parametrize("target_update", [0, 10])
def test_td_target_matches_numpy_reference(double, target_update):
    spec = LearnerSpec(double=double, target_update=target_update, gamma=0.9, **SMALL)
    learner = make_learner(spec)
    online = learner.init(jax.random.key(1)).params
    target = learner.init(jax.random.key(2)).params
    b = random_batch(64, seed=3)
    got = np.asarray(learner.td_target(online, target, b))
    boot = target if target_update else online
    q_next = numpy_q(boot, b.next_obs)
    if double:
        v = q_next[np.arange(64), numpy_q(online, b.next_obs).argmax(1)]
    else:
        v = q_next.max(1)
    want = b.reward + 0.9 * (1 - b.terminated) * v
    np.testing.assert_allclose(got, want, rtol=1e-5, atol=1e-5)
    if double and target_update:  # the two choices differ somewhere on random nets
        assert not np.allclose(got, b.reward + 0.9 * (1 - b.terminated) * q_next.max(1))


def train_probe(transitions, gamma, steps=400, loss="mse"):
    spec = LearnerSpec(
        lr=1e-2,
        gamma=gamma,
        grad_steps=steps,
        batch_size=32,
        target_update=20,
        loss=loss,
        **PLAIN,
        **SMALL,
    )
    learner = make_learner(spec)
    state, _ = jax.jit(learner.update)(
        filled(learner, transitions), transitions, jnp.zeros(transitions.action.shape[0], bool)
    )
    return lambda obs: numpy_q(state.params, np.asarray(obs, np.float32))


def probe(obs, next_obs, reward, terminated):
    n = len(reward)
    return replay.Batch(
        obs=np.asarray(obs, np.float32),
        action=np.arange(n, dtype=np.int32) % 4,
        reward=np.asarray(reward, np.float32),
        next_obs=np.asarray(next_obs, np.float32),
        terminated=np.asarray(terminated),
    )


@pytest.mark.slow
def test_probe_one_step_reward_gives_q_one():
    obs = np.zeros((8, 8))
    q = train_probe(probe(obs, obs + 1, np.ones(8), np.ones(8, bool)), gamma=0.99)
    np.testing.assert_allclose(q(obs[:1]), 1.0, atol=0.05)


@pytest.mark.slow
@pytest.mark.parametrize("loss", ["mse", "huber"])
def test_probe_two_step_discounting(loss):
    s0, s1, end = np.zeros(8), np.ones(8), np.full(8, 2.0)
    obs = np.stack([s0] * 4 + [s1] * 4)
    nxt = np.stack([s1] * 4 + [end] * 4)
    q = train_probe(
        probe(obs, nxt, [0] * 4 + [1] * 4, [False] * 4 + [True] * 4),
        gamma=0.5,
        steps=800,
        loss=loss,
    )
    np.testing.assert_allclose(q(s1[None]), 1.0, atol=0.05)
    np.testing.assert_allclose(q(s0[None]), 0.5, atol=0.05)


@pytest.mark.slow
def test_probe_truncation_bootstraps():
    """A state that loops on itself with reward 1, never terminated: Q = 1 / (1 - gamma)."""
    obs = np.zeros((8, 8))
    q = train_probe(probe(obs, obs, np.ones(8), np.zeros(8, bool)), gamma=0.5, steps=800)
    np.testing.assert_allclose(q(obs[:1]), 2.0, atol=0.1)


def test_epsilon_schedules():
    c = DQNConfig(epsilon_schedule="linear", epsilon_steps=100, epsilon_end=0.1)
    np.testing.assert_allclose(epsilon(c, np.array([0, 0]), np.array([0, 50])), [1.0, 0.55])
    p = preset("paper")
    np.testing.assert_allclose(epsilon(p, np.array([1, 2000]), np.array([0, 0])), [0.996, 0.01])


def test_config_errors_name_the_field():
    with pytest.raises(ValueError, match="loss"):
        DQNConfig(loss="l1")
    with pytest.raises(ValueError, match="epsilon_schedule"):
        DQNConfig(epsilon_schedule="cosine")
    with pytest.raises(ValueError, match="unknown DQN preset"):
        preset("nope")
    with pytest.raises(ValueError, match="hidden"):
        DQNConfig(hidden=())


TINY = DQNConfig(
    hidden=(16, 16),
    batch_size=16,
    grad_steps=2,
    envs_per_seed=2,
    train_every=4,
    learning_starts=64,
    buffer_size=512,
    total_steps=300,
    eval_episodes=0,
    epsilon_steps=200,
    target_update=5,
)


@pytest.mark.slow
def test_training_is_deterministic_and_population_slices_match():
    a = train_dqn(TINY, [3], EnvOptions(), progress=False)
    b = train_dqn(TINY, [3], EnvOptions(), progress=False)
    pop = train_dqn(TINY, [7, 3], EnvOptions(), progress=False)
    pa = a.runs[0].agent.arrays()
    chex.assert_trees_all_equal(pa, b.runs[0].agent.arrays())
    chex.assert_trees_all_equal(a.runs[0].episodes, b.runs[0].episodes)
    slice3 = pop.runs[1]
    assert slice3.seed == 3
    np.testing.assert_allclose(slice3.episodes.ret, a.runs[0].episodes.ret, rtol=1e-6)
    chex.assert_trees_all_close(slice3.agent.arrays(), pa, rtol=1e-4, atol=1e-6)
    p7 = pop.runs[0].agent.arrays()
    assert not np.allclose(p7["params/Dense_0/kernel"], pa["params/Dense_0/kernel"])
    assert a.env_steps >= 300 and a.extra["gradient_steps_per_seed"] > 0


@pytest.mark.slow
def test_overlap_and_eval_paths_run():
    c = replace(
        TINY,
        overlap=True,
        eval_episodes=2,
        eval_threshold=-1e9,
        eval_gap=100,
        stop_on_solve=False,
        total_steps=200,
    )
    r = train_dqn(c, [0], EnvOptions(), progress=False)
    evals = r.runs[0].evaluations
    assert len(evals) >= 2 and {"mean", "env_steps", "wall_s"} <= set(evals[0])
    assert r.runs[0].agent.meta()["params_from"] == "best evaluation during training"


def _bar_frames(err: str) -> list[str]:
    return [f for f in re.split(r"[\r\n]", err) if f.startswith("dqn x1")]


@pytest.mark.slow
def test_progress_bar_shows_evaluations_and_ends_at_the_budget(capsys):
    """The loop checks its budget every 512 env steps here, so it steps past total_steps; the
    bar never counts past the total, shows each evaluation with its CI, and says why it ended."""
    c = replace(
        TINY,
        eval_episodes=2,
        eval_threshold=-1e9,
        eval_gap=100,
        stop_on_solve=False,
        total_steps=600,
    )
    r = train_dqn(c, [0], EnvOptions(), progress=True)
    err = capsys.readouterr().err
    assert r.env_steps > 600
    frames = _bar_frames(err)
    counts = [tuple(map(int, m)) for f in frames for m in re.findall(r"(\d+)/(\d+) \[", f)]
    assert counts and all(n <= t == 600 for n, t in counts)
    last = frames[-1]
    assert "600/600" in last and "stopped: budget of 600 env steps per seed reached" in last
    assert "<" not in last  # no ETA once stopped
    lines = re.findall(
        r"seed 0: greedy evaluation at \d+ env steps: -?\d+\.\d "
        r"\[-?\d+\.\d, -?\d+\.\d\] \(95% CI, 2 episodes\)",
        err,
    )
    assert len(lines) == len(r.runs[0].evaluations) >= 2  # during training and at its end


@pytest.mark.slow
def test_progress_bar_ends_at_the_solve_with_the_reason(capsys):
    c = replace(TINY, eval_episodes=2, eval_threshold=-1e9, solve_score=-1e9, total_steps=5000)
    r = train_dqn(c, [0], EnvOptions(), progress=True)
    err = capsys.readouterr().err
    solve = r.extra["solve"]["0"]["env_steps"]
    last = _bar_frames(err)[-1]
    assert f"{solve}/5000" in last and "stopped: solved" in last and "<" not in last
    assert "-> solved" in err


@pytest.mark.slow
def test_progress_off_prints_nothing(capsys):
    train_dqn(
        replace(TINY, eval_episodes=2, eval_threshold=-1e9), [0], EnvOptions(), progress=False
    )
    assert capsys.readouterr().err == ""


def test_saved_agent_round_trip_and_corrupt_file(tmp_path):
    learner = make_learner(LearnerSpec(**SMALL))
    agent = DQNAgent(learner.init(jax.random.key(0)).params, (16, 16), info={"seed": 4})
    path = save_agent_object(tmp_path / "a.npz", agent)
    loaded = load_agent(path)
    obs = np.random.default_rng(0).normal(size=(50, 8)).astype(np.float32)
    np.testing.assert_array_equal(loaded.act(obs), agent.act(obs))
    assert loaded.act(obs).shape == (50,) and set(loaded.act(obs)) <= {0, 1, 2, 3}
    assert loaded.meta()["seed"] == 4 and loaded.hidden == (16, 16)
    bad = tmp_path / "bad.npz"
    bad.write_bytes(path.read_bytes()[: len(path.read_bytes()) // 2])
    with pytest.raises(AgentFileError, match="bad.npz"):
        load_agent(bad)
    arrays = agent.arrays()
    arrays.pop("params/Dense_2/bias")
    from jaxlander.agents.saved import save_agent

    save_agent(tmp_path / "missing.npz", "dqn", arrays, agent.meta())
    with pytest.raises(AgentFileError, match="inconsistent"):
        load_agent(tmp_path / "missing.npz")


@pytest.mark.slow
def test_cli_tiny_run_writes_files(tmp_path):
    from jaxlander.cli.main import main

    out = tmp_path / "run"
    rc = main(
        [
            "train",
            "dqn",
            "--hidden",
            "16",
            "--seeds",
            "0,1",
            "--total-steps",
            "200",
            "--envs-per-seed",
            "2",
            "--eval-episodes",
            "2",
            "--no-progress",
            "--out",
            str(out),
        ]
    )
    assert rc == 0
    for name in (
        "returns.csv",
        "evaluation.json",
        "config.json",
        "provenance.json",
        "curve.png",
        "agents/dqn-16-16-seed0.npz",
        "agents/dqn-16-16-seed1.npz",
    ):
        assert (out / name).is_file(), name
    header = (out / "returns.csv").read_text().splitlines()[0]
    assert header == "seed,episode,return,length,truncated,env_steps"
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["algorithm"] == "dqn" and cfg["config"]["hidden"] == [16, 16]
    agent = load_agent(out / "agents/dqn-16-16-seed1.npz")
    assert agent.act(np.zeros((3, 8), np.float32)).shape == (3,)
    per_seed = json.loads((out / "evaluation.json").read_text())["per_seed"]
    assert {s: e["eval_seed"] for s, e in per_seed.items()} == {
        "0": 0,
        "1": 1,
    }  # each on its own seed


def test_cli_rejects_bad_hidden(capsys):
    from jaxlander.cli.main import main

    with pytest.raises(SystemExit):
        main(["train", "dqn", "--hidden", "x", "--out", "o"])
    assert "--hidden must look like" in capsys.readouterr().err
