"""Fast env backends: bit-identical to the gymnasium backend, NEXT_STEP autoreset, selection
rules."""

from __future__ import annotations

import json

import numpy as np
import pytest

from jaxlander.env.backends import AUTO_ORDER, choose_backend
from jaxlander.env.backends.streams import Streams, std_normal, uniform01
from jaxlander.env.heuristic import HeuristicAgent
from jaxlander.env.make import make_vec_env
from jaxlander.env.options import EnvOptions

UNCERTAINTIES = [
    {},
    {"noise": 0.1},
    {"noise": (0.1, 0.05, 0.0, 0.2, 0.0, 0.01, 0.0, 0.0)},
    {"failure": 0.3},
    {"force": "medium"},
    {"force": "regular_11"},
    {"noise": 0.05, "failure": 0.2, "force": "large"},
]
# A condition drawn per episode (tests/env/test_mixture.py compares lean with gymnasium under it)
MIXTURE = [
    {"weight": 2, "force": "large"},
    {"noise": [0.0, 0.1], "failure": [0.0, 0.3], "force": ["none", "medium"]},
]


def _assert_same_trajectory(opts, *, n, steps, heuristic, seeds, backend="lean"):
    """Step gymnasium and `backend` side by side; every output equal at every step."""
    ref = make_vec_env(n, backend="gymnasium", **opts)
    fast = make_vec_env(n, backend=backend, **opts)
    assert fast.backend_name == backend and ref.backend_name == "gymnasium"
    obs_r, _ = ref.reset(seed=seeds)
    obs_f, _ = fast.reset(seed=seeds)
    np.testing.assert_array_equal(obs_r, obs_f)
    rng = np.random.default_rng(seeds[0])
    agent = HeuristicAgent()
    episodes = truncations = landings = 0
    for t in range(steps):
        actions = agent.act(obs_r) if heuristic else rng.integers(0, 4, size=n)
        out_r, out_f = ref.step(actions), fast.step(actions)
        for name, a, b in zip(("obs", "reward", "terminated", "truncated"), out_r[:4], out_f[:4]):
            assert a.dtype == b.dtype, (name, a.dtype, b.dtype)
            np.testing.assert_array_equal(a, b, err_msg=f"{name} differs at step {t} with {opts}")
        if "executed_action" in out_r[4]:
            m = out_r[4]["_executed_action"]
            np.testing.assert_array_equal(m, out_f[4]["_executed_action"])
            np.testing.assert_array_equal(
                out_r[4]["executed_action"][m], out_f[4]["executed_action"][m]
            )
        episodes += int((out_r[2] | out_r[3]).sum())
        truncations += int(out_r[3].sum())
        landings += int((out_r[2] & (out_r[1] == 100.0)).sum())
        obs_r = out_r[0]
    ref.close()
    fast.close()
    return episodes, truncations, landings


@pytest.mark.parametrize("opts", UNCERTAINTIES, ids=lambda o: ",".join(o) or "clean")
def test_lean_equals_gymnasium_random_actions(opts):
    episodes, _, _ = _assert_same_trajectory(
        opts, n=6, steps=400, heuristic=False, seeds=list(range(40, 46))
    )
    assert episodes >= 12  # random episodes are short: many resets were compared too


@pytest.mark.parametrize(
    "opts", [UNCERTAINTIES[i] for i in (0, 1, 3, 5, 6)], ids=lambda o: ",".join(o) or "clean"
)
def test_lean_equals_gymnasium_heuristic(opts):
    # 1010 steps: every episode ends (landed at rest, crashed, or at the time limit) and restarts
    episodes, _, landings = _assert_same_trajectory(
        opts, n=3, steps=1010, heuristic=True, seeds=[3, 17, 2024]
    )
    assert episodes >= 3
    if not opts:
        assert landings >= 2  # the +100 "at rest" branch was compared


@pytest.mark.parametrize("n", [1, 2])
def test_lean_equals_gymnasium_few_envs(n):
    # up to streams.SMALL envs lean takes its Python-float paths; check them too
    opts = {"noise": 0.05, "failure": 0.2, "force": "medium"}
    episodes, _, _ = _assert_same_trajectory(
        opts, n=n, steps=500, heuristic=False, seeds=list(range(7, 7 + n))
    )
    assert episodes >= 2 * n
    _assert_same_trajectory({}, n=n, steps=400, heuristic=True, seeds=list(range(50, 50 + n)))


def test_lean_time_limit_truncates_like_gymnasium():
    # under weak gravity gymnasium's heuristic hovers seed 5's lander to the 1000-step limit
    _, truncations, _ = _assert_same_trajectory(
        {"gravity": -1.0}, n=2, steps=1010, heuristic=True, seeds=[5, 6]
    )
    assert truncations == 1


@pytest.mark.slow
@pytest.mark.parametrize(
    "one, two, opts",
    [
        ("lean", "lean_mp", {"noise": 0.05, "failure": 0.2, "force": "medium"}),
        ("gymnasium", "gymnasium_mp", {"noise": 0.05, "failure": 0.2, "force": "medium"}),
        ("gymnasium", "gymnasium_mp", {"enable_wind": True, "wind_power": 15.0}),
        ("lean", "lean_mp", {"mixture": MIXTURE}),
        ("gymnasium", "gymnasium_mp", {"mixture": MIXTURE}),
    ],
    ids=["lean_mp", "gymnasium_mp", "gymnasium_mp-wind", "lean_mp-mixture", "gymnasium_mp-mixture"],
)
def test_two_process_backend_equals_its_one_process_twin_including_info(one, two, opts):
    from jaxlander.env.backends.parallel import applied_forces

    a = make_vec_env(5, backend=one, seed=11, **opts)
    b = make_vec_env(5, backend=two, seed=11, **opts)
    assert b.backend_name == two
    rng = np.random.default_rng(0)
    try:
        for t in range(300):
            act = rng.integers(0, 4, size=5)
            ra, rb = a.step(act), b.step(act)
            for x, y in zip(ra[:4], rb[:4]):
                np.testing.assert_array_equal(x, y, err_msg=f"step {t}")
            assert ra[4].keys() == rb[4].keys()
            for key in ra[4]:  # gymnasium keeps applied_force as an object array of tuples
                want = applied_forces(ra[4], 5) if key == "applied_force" else ra[4][key]
                np.testing.assert_array_equal(want, rb[4][key], err_msg=key)
    finally:
        b.close()
    assert b.closed


@pytest.mark.slow
def test_lean_mp_matches_gymnasium():
    _assert_same_trajectory(
        {"force": "regular_01"}, n=3, steps=150, heuristic=False, seeds=[1, 2, 3], backend="lean_mp"
    )


def test_next_step_autoreset_semantics():
    env = make_vec_env(3, backend="lean")
    obs, info = env.reset(seed=[0, 1, 2])
    assert obs.shape == (3, 8) and obs.dtype == np.float32 and info == {}
    assert env.observation_space.contains(obs)
    done_prev = np.zeros(3, dtype=bool)
    seen_reset = 0
    for _ in range(300):
        obs, reward, term, trunc, _ = env.step(np.full(3, 2))
        if done_prev.any():
            seen_reset += 1
            assert np.all(reward[done_prev] == 0.0)
            assert not term[done_prev].any() and not trunc[done_prev].any()
        done_prev = term | trunc
    assert seen_reset > 0
    # the reset step ignores the action: any action gives the same reset observation
    outs = []
    for a in (0, 1, 2, 3):
        e = make_vec_env(1, backend="lean", seed=7)
        while True:
            o, r, te, tr, _ = e.step(np.array([2]))
            if te[0] or tr[0]:
                break
        outs.append(e.step(np.array([a]))[0])
    for o in outs[1:]:
        np.testing.assert_array_equal(outs[0], o)


def test_same_seed_same_trajectory_and_seedless_reset_continues():
    a = make_vec_env(2, backend="lean", seed=3, failure=0.2)
    b = make_vec_env(2, backend="lean", seed=3, failure=0.2)
    acts = np.random.default_rng(1).integers(0, 4, size=(200, 2))
    for act in acts:
        np.testing.assert_array_equal(a.step(act)[0], b.step(act)[0])
    c = make_vec_env(2, backend="lean", seed=4)
    assert not np.array_equal(a.reset(seed=3)[0], c.reset(seed=4)[0])


def test_streams_read_ahead_equals_single_draws():
    gens = [np.random.default_rng(9), np.random.default_rng(9)]
    s = Streams(1, uniform01, 5, lambda: None)
    s.seed(0, gens[0])
    got = [s.take(np.array([0]), 2)[0].tolist() for _ in range(7)] + [s.take_one(0, 3)]
    flat = [v for row in got for v in row]
    g = np.random.default_rng(9)
    assert flat == [g.random() for _ in range(17)]
    n = Streams(1, std_normal, 8, lambda: None)
    n.seed(0, np.random.default_rng(2))
    g = np.random.default_rng(2)
    for _ in range(5):
        np.testing.assert_array_equal(n.take(np.array([0]), 3)[0], g.normal(0.0, 1.0, size=3))


def test_uniform_block_equals_scalar_uniforms():
    a, b = np.random.default_rng(5), np.random.default_rng(5)
    assert [a.uniform(-1.0, 1.0) for _ in range(9)] == (b.random(9) * 2.0 - 1.0).tolist()


def test_auto_selection_rules():
    clean = EnvOptions.build()
    assert AUTO_ORDER[0] == "lean"
    assert choose_backend("auto", 8, clean) == "lean"
    assert (
        choose_backend("auto", 8, EnvOptions.build(noise=0.1, failure=0.1, force="large")) == "lean"
    )
    assert choose_backend("auto", 2, clean) == "lean"
    assert choose_backend("auto", 1, clean) == "lean"
    assert choose_backend("lean", 1, clean) == "lean"
    assert choose_backend("auto", 4, EnvOptions.build(enable_wind=True)) == "gymnasium"
    assert choose_backend("auto", 4, EnvOptions.build(continuous=True)) == "gymnasium"
    assert choose_backend("auto", 4, clean, render_mode="rgb_array") == "gymnasium"
    assert choose_backend("gymnasium", 4, EnvOptions.build(enable_wind=True)) == "gymnasium"
    env = make_vec_env(2, enable_wind=True)
    assert env.backend_name == "gymnasium"
    assert make_vec_env(2).backend_name == "lean"
    assert make_vec_env(1).backend_name == "lean"


def test_gravity_kwarg_supported_and_identical():
    _assert_same_trajectory({"gravity": -8.0}, n=2, steps=120, heuristic=False, seeds=[0, 1])


@pytest.mark.parametrize(
    "backend, kwargs, needle",
    [
        ("lean", {"enable_wind": True}, "enable_wind"),
        ("lean", {"continuous": True}, "continuous"),
        ("lean", {"turbulence_power": 1.0}, "turbulence_power"),
        ("lean_mp", {}, "num_envs=1"),
        ("gymnasium_mp", {}, "num_envs=1"),
        ("gymnasium_mp", {"continuous": True}, "continuous"),
        ("envpool", {"force": "medium"}, "envpool"),
    ],
)
def test_unsupported_options_raise_clear_errors(backend, kwargs, needle):
    with pytest.raises(ValueError, match=needle) as err:
        make_vec_env(1, backend=backend, **kwargs)
    assert "backend='gymnasium'" in str(err.value)


def test_unknown_backend_and_bad_actions():
    with pytest.raises(ValueError, match="backend must be one of .*'lean'.*got 'fast'"):
        make_vec_env(2, backend="fast")
    env = make_vec_env(2, backend="lean", seed=0)
    for bad in (np.array([0, 4]), np.array([0, -1]), np.array([0.5, 1.0]), np.array([1])):
        with pytest.raises(ValueError, match="actions must be 2 integers in 0..3"):
            env.step(bad)
    with pytest.raises(ValueError, match="seed must be None, an int or a list of 2"):
        env.reset(seed=[1, 2, 3])


def test_bench_argument_errors(capsys):
    from jaxlander.bench.bench_cli import main

    for argv, needle in [
        (["env", "--envs", "0"], "must be comma-separated ints >= 1, got '0'"),
        (["env", "--envs", "a,b"], "ints >= 1, got 'a,b'"),
        (["env", "--duration", "-1"], "must be a number > 0, got '-1'"),
        (["env", "--backends", "lean,warp"], "distinct names from ['gymnasium', 'lean', "),
        (["env", "--backends", "lean,lean"], "got 'lean,lean'"),
        (["env", "--uncertainties", "wind"], "distinct names from ['clean', "),
        (["gpu"], "invalid choice"),
        ([], "required"),
    ]:
        with pytest.raises(SystemExit) as exit_info:
            main(argv)
        assert exit_info.value.code == 2
        assert needle in capsys.readouterr().err


@pytest.mark.slow
def test_bench_env_tiny_run(capsys):
    from jaxlander.bench.bench_cli import main

    assert (
        main(
            [
                "env",
                "--envs",
                "2",
                "--duration",
                "0.02",
                "--rounds",
                "1",
                "--backends",
                "gymnasium,lean",
                "--uncertainties",
                "clean,force",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "steps/s" in out and "x ref" in out
    rows = [line.split() for line in out.splitlines() if line.split()[:1] == ["2"]]
    assert {(r[1], r[2]) for r in rows} == {
        ("reference", "clean"),
        ("gymnasium", "clean"),
        ("gymnasium", "force"),
        ("lean", "clean"),
        ("lean", "force"),
    }


@pytest.mark.slow
def test_bench_e2e_sarsa_same_tables_on_bit_identical_backends(tmp_path, capsys):
    from jaxlander.bench.bench_cli import main

    assert (
        main(
            [
                "e2e",
                "sarsa",
                "--backends",
                "gymnasium,lean",
                "--episodes",
                "6",
                "--scheme",
                "3x3y",
                "--eval-episodes",
                "3",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    report = json.loads((tmp_path / "bench.json").read_text())
    assert [r["backend"] for r in report["rows"]] == ["gymnasium", "lean"]
    assert all(r["same_q_as_baseline"] for r in report["rows"])
    assert report["rows"][0]["greedy"] == report["rows"][1]["greedy"]
    assert report["rows"][0]["sub_env_steps"] == report["rows"][1]["sub_env_steps"] > 0
    assert "speed-up" in capsys.readouterr().out


@pytest.mark.slow
def test_bench_e2e_sarsa_runs_each_xla_pool_setting_in_a_process_of_its_own(tmp_path):
    import os

    from jaxlander.bench.bench_cli import main

    assert (
        main(
            [
                "e2e",
                "sarsa",
                "--backends",
                "lean",
                "--xla-pool",
                "all,one",
                "--episodes",
                "4",
                "--scheme",
                "3x3y",
                "--eval-episodes",
                "2",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    rows = json.loads((tmp_path / "bench.json").read_text())["rows"]
    assert [r["xla_pool"] for r in rows] == ["all", "one"]
    assert [r["xla_pool_threads"] for r in rows] == [len(os.sched_getaffinity(0)), 1]
    assert rows[1]["same_q_as_baseline"] and rows[0]["greedy"] == rows[1]["greedy"]


def test_bench_e2e_rejects_unknown_backend(capsys):
    from jaxlander.bench.bench_cli import main

    with pytest.raises(SystemExit) as exc:
        main(["e2e", "sarsa", "--backends", "gymnasium,warp"])
    assert exc.value.code == 2
    assert "'gymnasium,warp'" in capsys.readouterr().err


def test_bench_e2e_rejects_unknown_xla_pool(capsys):
    from jaxlander.bench.bench_cli import main

    with pytest.raises(SystemExit) as exc:
        main(["e2e", "sarsa", "--xla-pool", "one,two"])
    assert exc.value.code == 2
    assert (
        "xla pools must be distinct names from ['one', 'all'], got 'one,two'"
        in capsys.readouterr().err
    )
