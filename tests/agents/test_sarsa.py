"""Sarsa engine: batched update vs a NumPy loop, masking, probes, determinism, populations,
saved agents, CLI."""

import csv
import json

import chex
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlander.agents.discretize import SCHEMES, scheme_from_dict
from jaxlander.agents.sarsa_agent import SarsaAgent
from jaxlander.agents.sarsa_learner import (
    epsilon,
    first_input,
    init_state,
    make_population_step,
    pack,
    sarsa_update,
)
from jaxlander.agents.saved import AgentFileError, load_agent, save_agent_object
from jaxlander.env.options import EnvOptions
from jaxlander.train.sarsa_trainer import SarsaConfig, train_sarsa


def numpy_update(q, prev_s, prev_a, reward, terminated, valid, s, a, alpha, gamma):
    """Reference: per seed, each cell moves by alpha * mean of the TD errors hitting it."""
    q = q.astype(np.float64)
    out = q.copy()
    for g in range(q.shape[0]):
        tds: dict = {}
        for e in range(s.shape[1]):
            if not valid[g, e]:
                continue
            boot = 0.0 if terminated[g, e] else q[g, s[g, e], a[g, e]]
            td = reward[g, e] + gamma * boot - q[g, prev_s[g, e], prev_a[g, e]]
            tds.setdefault((prev_s[g, e], prev_a[g, e]), []).append(td)
        for (cs, ca), lst in tds.items():
            out[g, cs, ca] += alpha * np.mean(lst)
    return out


def test_batched_update_equals_numpy_loop_with_duplicates():
    rng = np.random.default_rng(0)
    S, E, n = 3, 16, 5  # few states: many envs of a seed hit the same cell
    q = rng.normal(size=(S, n, 4)).astype(np.float32)
    args = dict(
        prev_s=rng.integers(0, n, (S, E)),
        prev_a=rng.integers(0, 4, (S, E)),
        reward=rng.normal(size=(S, E)).astype(np.float32),
        terminated=rng.random((S, E)) < 0.3,
        valid=rng.random((S, E)) < 0.8,
        s=rng.integers(0, n, (S, E)),
        a=rng.integers(0, 4, (S, E)),
    )
    got = sarsa_update(jnp.asarray(q), *(jnp.asarray(v) for v in args.values()), 0.3, 0.95)
    want = numpy_update(q, *args.values(), 0.3, 0.95)
    np.testing.assert_allclose(np.asarray(got), want, rtol=1e-5, atol=1e-5)


def test_terminal_truncated_and_masked():
    q = jnp.zeros((1, 3, 4)).at[0, 2, 1].set(10.0)
    one = lambda v, dt=jnp.int32: jnp.asarray([[v]], dt)  # noqa: E731
    common = dict(prev_s=one(0), prev_a=one(3), reward=one(1.0, jnp.float32), s=one(2), a=one(1))
    term = sarsa_update(
        q, **common, terminated=one(True, bool), valid=one(True, bool), alpha=0.5, gamma=0.9
    )
    trunc = sarsa_update(
        q, **common, terminated=one(False, bool), valid=one(True, bool), alpha=0.5, gamma=0.9
    )
    masked = sarsa_update(
        q, **common, terminated=one(False, bool), valid=one(False, bool), alpha=0.5, gamma=0.9
    )
    assert float(term[0, 0, 3]) == pytest.approx(0.5 * 1.0)  # no bootstrap
    assert float(trunc[0, 0, 3]) == pytest.approx(0.5 * (1.0 + 0.9 * 10.0))  # bootstraps
    np.testing.assert_array_equal(np.asarray(masked), np.asarray(q))  # reset step: untouched


def test_epsilon_schedules():
    eps = lambda sched, n: float(epsilon(sched, jnp.asarray(n)))  # noqa: E731
    assert [
        eps("paper", n) for n in (0, 99, 100, 499, 500, 2499, 2500, 7499, 7500, 10**6)
    ] == pytest.approx([0.5, 0.5, 0.2, 0.2, 0.1, 0.1, 0.01, 0.01, 0.0, 0.0])
    assert [eps("code", n) for n in (199, 200, 2000, 5000, 7500)] == pytest.approx(
        [0.5, 0.1, 0.05, 0.01, 0.0]
    )
    with pytest.raises(ValueError, match="epsilon_schedule must be one of"):
        SarsaConfig(scheme="5x4y", episodes=1, epsilon_schedule="linear")


TWO_STATES = {
    "name": "two",
    "base": "1x1y",
    "x": {"step": 1.0, "low": 0, "high": 1},
    "rest": {"low": 0, "high": 0},
    "left_leg": {"high": 0},
    "right_leg": {"high": 0},
}


def drive_chain(episodes, length, num_envs=1, gamma=0.9):
    """A fake chain env through the real jitted step: states 0..length-1 (obs x = state, here
    0 or 1), reward 1 only on the last step, which terminates."""
    scheme = scheme_from_dict(TWO_STATES)
    assert scheme.n_states == 2
    config = SarsaConfig(scheme=scheme, episodes=episodes, gamma=gamma, alpha=0.3)
    step, state = make_population_step(config), init_state(scheme, [0], num_envs)
    pos = np.zeros(num_envs, int)
    obs = lambda: np.pad(pos[:, None].astype(np.float32), ((0, 0), (0, 7)))  # noqa: E731
    inp = first_input(obs(), 1)
    reset = np.zeros(num_envs, bool)
    for _ in range(episodes * (length + 1) + 5):
        state, a = step(state, inp)
        done = pos == length - 1
        reward = np.where(done & ~reset, 1.0, 0.0)
        pos = np.where(reset, 0, np.minimum(pos + 1, length - 1))
        inp = pack(obs(), reward, done & ~reset, np.zeros(num_envs), reset, 1)
        reset = done & ~reset
    return np.asarray(state.q[0]), int(state.episodes[0])


def test_probe_two_state_chain_learns_values():
    q, n = drive_chain(episodes=300, length=2)
    assert n == 300
    np.testing.assert_allclose(q[1], 1.0, atol=0.02)  # last step: reward 1, terminal
    np.testing.assert_allclose(q[0], 0.9, atol=0.03)  # one step before: gamma * 1


def test_probe_with_several_envs_sharing_a_table():
    q, n = drive_chain(episodes=200, length=2, num_envs=4)
    assert n == 200
    np.testing.assert_allclose(q[1], 1.0, atol=0.02)


def tiny(seeds, episodes=4, **kw):
    return train_sarsa(
        SarsaConfig(episodes=episodes),
        seeds,
        EnvOptions.build(**kw.pop("env", {})),
        progress=False,
        **kw,
    )


def tables(result):
    return [run.agent.q for run in result.runs]


@pytest.mark.slow
def test_determinism_and_seeds_differ():
    a, b, c = tiny([3]), tiny([3]), tiny([4])
    np.testing.assert_array_equal(tables(a)[0], tables(b)[0])
    np.testing.assert_array_equal(a.runs[0].episodes.ret, b.runs[0].episodes.ret)
    assert not np.array_equal(tables(a)[0], tables(c)[0])


@pytest.mark.slow
@pytest.mark.parametrize("envs_per_seed", [1, 2])
def test_population_slice_equals_single_seed(envs_per_seed):
    pop = tiny([0, 1, 2], episodes=5, envs_per_seed=envs_per_seed)
    alone = tiny([1], episodes=5, envs_per_seed=envs_per_seed)
    chex.assert_trees_all_equal(tables(pop)[1], tables(alone)[0])  # bit-identical

    def seen_by_the_seed(ep):  # group and env number the member's place in the population
        return (ep.ret, ep.length, ep.truncated, ep.end_step)

    chex.assert_trees_all_equal(
        seen_by_the_seed(pop.runs[1].episodes), seen_by_the_seed(alone.runs[0].episodes)
    )
    assert [r.episodes.ret.size for r in pop.runs] == [5, 5, 5]
    assert pop.env_steps == sum(int(r.episodes.length.sum()) for r in pop.runs) or envs_per_seed > 1


@pytest.mark.slow
def test_speed_figures_are_consistent():
    x = tiny([0, 1], episodes=4, envs_per_seed=2, bench_steps=50).extra
    assert x["sub_env_steps"] == x["vector_env_steps"] * 4
    assert 0 < x["env_step_s"] and 0 < x["env_share"] < 1  # the learner's share is the rest
    assert x["bench_steps"] == 50 and x["bare_env_steps_per_s"] > 0
    assert x["train_vs_bare"] == pytest.approx(
        x["train_env_steps_per_s"] / x["bare_env_steps_per_s"]
    )


@pytest.mark.slow
def test_learns_from_intended_action_under_engine_failure():
    result = tiny([0], episodes=3, env={"failure": 1.0})  # every executed action is no-op
    q = tables(result)[0]
    assert np.abs(q[:, 1:]).sum() > 0  # the chosen (explored) actions were updated


def test_agent_round_trip_and_corrupt_file(tmp_path):
    scheme = SCHEMES["3x3y"]
    q = np.random.default_rng(0).normal(size=(scheme.n_states, 4)).astype(np.float32)
    agent = SarsaAgent(q, scheme, info={"seed": 7})
    path = save_agent_object(tmp_path / "a.npz", agent)
    loaded = load_agent(path)
    obs = np.random.default_rng(1).normal(0, 0.2, (64, 8)).astype(np.float32)
    np.testing.assert_array_equal(loaded.act(obs), agent.act(obs))
    assert loaded.act(obs).shape == (64,) and loaded.scheme == scheme and loaded.info["seed"] == 7
    assert (
        SarsaAgent(np.zeros((scheme.n_states, 4)), scheme).act(obs).tolist() == [0] * 64
    )  # ties -> 0
    bad = tmp_path / "bad.npz"
    bad.write_bytes(path.read_bytes()[:200])
    with pytest.raises(AgentFileError, match="bad.npz"):
        load_agent(bad)
    with pytest.raises(ValueError, match="does not fit scheme"):
        SarsaAgent(np.zeros((10, 4)), scheme)


def test_config_errors():
    with pytest.raises(ValueError, match="unknown discretisation scheme"):
        SarsaConfig(scheme="9x9y")
    with pytest.raises(ValueError, match="episodes must be an int >= 1"):
        SarsaConfig(episodes=0)
    with pytest.raises(ValueError, match="alpha must be in"):
        SarsaConfig(alpha=0.0)


@pytest.mark.slow
def test_cli_tiny(tmp_path, capsys):
    from jaxlander.cli.main import main

    out = tmp_path / "run"
    assert (
        main(
            [
                "train",
                "sarsa",
                "--scheme",
                "3x3y",
                "--episodes",
                "3",
                "--seeds",
                "0,1",
                "--eval-episodes",
                "2",
                "--bench-steps",
                "10",
                "--no-progress",
                "--out",
                str(out),
            ]
        )
        == 0
    )
    for name in (
        "returns.csv",
        "curve.png",
        "evaluation.json",
        "config.json",
        "provenance.json",
        "agents/sarsa-3x3y-seed0.npz",
        "agents/sarsa-3x3y-seed1.npz",
    ):
        assert (out / name).is_file(), name
    rows = list(csv.DictReader((out / "returns.csv").open()))
    assert len(rows) == 6 and set(rows[0]) >= {"seed", "episode", "return", "length"}
    ev = json.loads((out / "evaluation.json").read_text())
    assert set(ev["per_seed"]) == {"0", "1"} and ev["per_seed"]["0"]["episodes"] == 2
    assert {s: e["eval_seed"] for s, e in ev["per_seed"].items()} == {
        "0": 0,
        "1": 1,
    }  # each on its own seed
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["seeds"] == [0, 1] and "train_vs_bare" in prov
    assert load_agent(out / "agents/sarsa-3x3y-seed1.npz").scheme.name == "3x3y"
    assert "seed 1: greedy" in capsys.readouterr().out


@pytest.mark.slow
def test_cli_backend_flag_is_recorded_and_does_not_change_results(tmp_path):
    from jaxlander.cli.main import main

    runs = {}
    for backend in ("gymnasium", "lean"):
        out = tmp_path / backend
        assert (
            main(
                [
                    "train",
                    "sarsa",
                    "--scheme",
                    "3x3y",
                    "--episodes",
                    "4",
                    "--seeds",
                    "0",
                    "--eval-episodes",
                    "2",
                    "--bench-steps",
                    "0",
                    "--no-progress",
                    "--backend",
                    backend,
                    "--out",
                    str(out),
                ]
            )
            == 0
        )
        prov = json.loads((out / "provenance.json").read_text())
        assert prov["backend"] == backend
        runs[backend] = (
            (out / "returns.csv").read_text(),
            load_agent(out / "agents/sarsa-3x3y-seed0.npz").q,
        )
    assert runs["gymnasium"][0] == runs["lean"][0]  # lean is bit-identical to gymnasium
    np.testing.assert_array_equal(runs["gymnasium"][1], runs["lean"][1])


def test_cli_rejects_unknown_backend(capsys):
    from jaxlander.cli.main import main

    with pytest.raises(SystemExit) as exc:
        main(["train", "sarsa", "--backend", "fastest", "--out", "unused"])
    assert exc.value.code == 2
    err = capsys.readouterr().err
    assert "'fastest'" in err and "gymnasium" in err and "lean" in err


def test_backend_that_cannot_run_the_options_is_refused():
    cfg = SarsaConfig(scheme="3x3y", episodes=1)
    with pytest.raises(ValueError, match="envpool|wind"):
        train_sarsa(
            cfg,
            [0],
            EnvOptions.build(enable_wind=True, wind_power=5.0),
            progress=False,
            backend="lean",
        )


def test_block_stats_pick_best_last_and_recent_blocks():
    from jaxlander.analysis.sarsa_results import block_stats

    rets = np.concatenate([np.full(100, v) for v in [0.0] * 5 + [50.0] + [10.0] * 14]) + 0.0
    rets = np.concatenate([rets, np.full(37, 999.0)])  # an incomplete last block is ignored
    st = block_stats(rets)
    assert st == {
        "best_block": 50.0,
        "best_block_index": 5,
        "last_block": 10.0,
        "last_10_blocks": 10.0,
    }
