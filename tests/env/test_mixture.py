"""Condition mixtures (domain randomisation): parsing and its errors, the draws' statistics and
streams, bit-identity across backends and with the fixed condition a mixture concentrates on,
the episode's condition in the rollout and returns.csv, the CLI flag and the sweep key."""

from __future__ import annotations

import csv
import io

import numpy as np
import pytest

import jaxlander as jl
from jaxlander.env.mixture import DRAWS_PER_EPISODE, ConditionMixture, MixtureComponent
from jaxlander.env.options import EnvOptions
from jaxlander.env.rollout import VecRollout

MIX = [
    {"weight": 2, "force": "large"},
    {"noise": [0.0, 0.1], "failure": [0.0, 0.3], "force": ["none", "medium", "regular_11"]},
    {"noise": 0.05, "failure": 0.2},
]
INLINE = (
    '[{weight = 2, force = "large"}, {noise = [0.0, 0.1], failure = [0.0, 0.3], '
    'force = ["none", "medium", "regular_11"]}, {noise = 0.05, failure = 0.2}]'
)
CONDITION_KEYS = ("condition_noise", "condition_failure", "condition_force")


# --- the spec ------------------------------------------------------------------------------


def test_one_spelling_in_python_inline_toml_and_files(tmp_path):
    m = ConditionMixture.build(MIX)
    assert ConditionMixture.parse(INLINE) == m
    (tmp_path / "list.toml").write_text(f"mixture = {INLINE}\n")
    (tmp_path / "tables.toml").write_text(
        '[[mixture]]\nweight = 2\nforce = "large"\n\n[[mixture]]\n'
        "noise = [0.0, 0.1]\nfailure = [0.0, 0.3]\n"
        'force = ["none", "medium", "regular_11"]\n\n'
        "[[mixture]]\nnoise = 0.05\nfailure = 0.2\n"
    )
    assert ConditionMixture.parse(str(tmp_path / "list.toml")) == m
    assert ConditionMixture.parse(str(tmp_path / "tables.toml")) == m
    assert ConditionMixture.build(m.to_list()) == m  # the canonical list reads back
    assert m.components[0] == MixtureComponent(weight=2, force="large")  # loose spelling accepted
    assert m.weights == (0.5, 0.25, 0.25)
    assert m.force_names == ("none", "regular_11", "medium", "large")
    assert (m.may_noise, m.may_fail, m.may_force) == (True, True, True)
    one = ConditionMixture.parse("{noise = [0, 0.1]}")  # one table: a one-component mixture
    assert one.components == (MixtureComponent(noise=(0.0, 0.1)),) and not one.may_force
    assert jl.ConditionMixture is ConditionMixture


@pytest.mark.parametrize(
    "spec, needles",
    [
        ('[{force = "huge"}]', ["mixture[0].force", "'huge'", "regular_00", "large", "none"]),
        (
            "[{noise = 0.1}, {noise = [0.2, 0.1]}]",
            ["mixture[1].noise", "[0.2, 0.1]", "low <= high"],
        ),
        ("[{failure = 1.5}]", ["mixture[0].failure", "1.5", "<= 1"]),
        ("[{weight = 0}]", ["mixture[0].weight", "0", "> 0"]),
        ("[{nosie = 0.1}]", ["'nosie'", "weight, noise, failure, force"]),
        ("[]", ["non-empty list of tables"]),
        ("noise=0.1", ["'noise=0.1'", "inline TOML list of tables"]),
        ("[{noise = }]", ["'[{noise = }]'", "not an inline TOML list of tables"]),
        ("missing.toml", ["cannot read mixture file 'missing.toml'"]),
    ],
)
def test_bad_specs_name_the_value_and_what_is_allowed(spec, needles):
    with pytest.raises(ValueError) as err:
        ConditionMixture.parse(spec)
    for needle in needles:
        assert needle in str(err.value), (needle, str(err.value))


def test_a_mixture_replaces_the_fixed_options():
    with pytest.raises(
        ValueError, match=r"not also as fixed options \(got noise=0.1, force='medium'\)"
    ):
        EnvOptions.build(noise=0.1, force="medium", mixture=MIX)
    options = EnvOptions.build(mixture=MIX, gravity=-8.0)  # gymnasium kwargs still combine
    assert options.describe()["mixture"] == ConditionMixture.build(MIX).to_list()
    assert "mixture" not in EnvOptions.build(noise=0.1).describe()  # old outputs unchanged


def test_envpool_refuses_a_mixture(monkeypatch):
    import sys
    import types

    from jaxlander.env.backends.envpool_backend import envpool_why_not

    monkeypatch.setitem(sys.modules, "envpool", types.ModuleType("envpool"))  # installed or not
    assert "mixture" in envpool_why_not(2, EnvOptions.build(mixture=MIX), None)


# --- the draws -----------------------------------------------------------------------------


def test_draws_follow_the_weights_ranges_and_choices():
    m = ConditionMixture.build(MIX)
    rng = np.random.default_rng(0)
    draws = [m.draw(rng) for _ in range(20000)]
    large = np.mean([d.force == "large" for d in draws])
    fixed = [d for d in draws if d.noise == 0.05 and d.failure == 0.2]
    ranged = [d for d in draws if d.force != "large" and d not in fixed]
    assert abs(large - 0.5) < 0.02 and abs(len(fixed) / len(draws) - 0.25) < 0.02
    assert all(d.force == "none" for d in fixed) and len(ranged) + len(fixed) + large * len(
        draws
    ) == len(draws)
    noise, failure = np.array([d.noise for d in ranged]), np.array([d.failure for d in ranged])
    assert 0 <= noise.min() and noise.max() <= 0.1 and abs(noise.mean() - 0.05) < 0.002
    assert 0 <= failure.min() and failure.max() <= 0.3 and abs(failure.mean() - 0.15) < 0.005
    counts = {
        f: sum(d.force == f for d in ranged) / len(ranged) for f in ("none", "medium", "regular_11")
    }
    assert all(abs(c - 1 / 3) < 0.02 for c in counts.values()), counts


def test_covers_says_which_conditions_a_draw_can_give():
    from jaxlander.env.mixture import Condition

    m = ConditionMixture.build(MIX)
    assert m.covers(Condition(0.0, 0.0, "large")) and m.covers(Condition(0.05, 0.2, "none"))
    assert m.covers(Condition(0.1, 0.3, "medium"))  # the ranges' ends are inside
    assert not m.covers(Condition(0.15, 0.0, "none"))  # noise past every range
    assert not m.covers(Condition(0.0, 0.0, "regular_00"))  # a force no component names
    assert not m.covers(Condition(0.05, 0.2, "large"))  # large is drawn only without perturbations
    rng = np.random.default_rng(1)
    assert all(m.covers(m.draw(rng)) for _ in range(200))


def test_every_draw_takes_the_same_four_uniforms():
    for spec in (MIX, [{"noise": 0.05}]):
        a, b = np.random.default_rng(3), np.random.default_rng(3)
        ConditionMixture.build(spec).draw(a)
        b.random(DRAWS_PER_EPISODE)
        assert a.random() == b.random()


# --- the env -------------------------------------------------------------------------------


def _trajectory(env, seeds, steps, seed=0):
    """Every output of `steps` random-action steps (and the conditions in info, if any)."""
    obs, info = env.reset(seed=seeds)
    rng = np.random.default_rng(seed)
    out = [obs]
    conditions = (
        [tuple(info[k].tolist() for k in CONDITION_KEYS)] if "condition_force" in info else []
    )
    for _ in range(steps):
        o, r, te, tr, info = env.step(rng.integers(0, 4, size=env.num_envs))
        out += [o, r, te, tr]
        if "condition_force" in info:
            conditions.append(tuple(info[k].tolist() for k in CONDITION_KEYS))
    env.close()
    return out, conditions


def _assert_same(a, b):
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert x.dtype == y.dtype
        np.testing.assert_array_equal(x, y)


@pytest.mark.parametrize(
    "fixed",
    [{}, {"noise": 0.05, "failure": 0.2, "force": "regular_11"}, {"force": "large"}],
    ids=["clean", "combined", "large"],
)
@pytest.mark.parametrize("backend", ["gymnasium", "lean"])
def test_a_mixture_on_one_condition_is_bit_identical_to_that_fixed_condition(fixed, backend):
    """The mixture's draws come from a stream of their own: they shift neither the physics'
    stream nor the perturbations' streams."""
    one = [
        {
            "noise": fixed.get("noise", 0.0),
            "failure": fixed.get("failure", 0.0),
            "force": fixed.get("force", "none"),
        }
    ]
    seeds = [5, 6, 7]
    want, _ = _trajectory(jl.make_vec_env(3, backend=backend, **fixed), seeds, 300)
    got, conditions = _trajectory(jl.make_vec_env(3, backend=backend, mixture=one), seeds, 300)
    _assert_same(want, got)
    assert {c[2][0] for c in conditions} == {fixed.get("force", "none")}


@pytest.mark.parametrize("backend", ["gymnasium", "lean"])
def test_a_mixture_is_deterministic_under_a_seed_and_the_seed_matters(backend):
    a, ca = _trajectory(jl.make_vec_env(3, backend=backend, mixture=MIX), [1, 2, 3], 250)
    b, cb = _trajectory(jl.make_vec_env(3, backend=backend, mixture=MIX), [1, 2, 3], 250)
    _assert_same(a, b)
    assert ca == cb
    _, cc = _trajectory(jl.make_vec_env(3, backend=backend, mixture=MIX), [4, 5, 6], 250)
    assert cc != ca


def test_the_first_reset_and_the_physics_stream_ignore_the_draws():
    """Without noise the first reset observation is the plain env's, whatever condition was
    drawn."""
    plain, _ = jl.make_vec_env(4, backend="gymnasium").reset(seed=[10, 11, 12, 13])
    obs, info = jl.make_vec_env(
        4, backend="gymnasium", mixture=[{"force": ["none", "large"], "failure": 0.3}]
    ).reset(seed=[10, 11, 12, 13])
    np.testing.assert_array_equal(plain, obs)
    assert set(info["condition_force"].tolist()) <= {"none", "large"}


@pytest.mark.parametrize("n", [6, 2], ids=["batched", "few-envs"])
def test_lean_equals_gymnasium_under_a_mixture_conditions_included(n):
    seeds = list(range(40, 40 + n))
    want, cw = _trajectory(jl.make_vec_env(n, backend="gymnasium", mixture=MIX), seeds, 400)
    got, cg = _trajectory(jl.make_vec_env(n, backend="lean", mixture=MIX), seeds, 400)
    _assert_same(want, got)
    assert cw == cg
    assert len({c for step in cw for c in step[2]}) >= 3  # several forces were drawn and compared
    assert any(0 < x < 0.1 and x != 0.05 for step in cw for x in step[0])  # and ranged noise


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["lean_mp", "gymnasium_mp"])
def test_two_process_backends_equal_gymnasium_under_a_mixture(backend):
    seeds = [1, 2, 3]
    want, cw = _trajectory(jl.make_vec_env(3, backend="gymnasium", mixture=MIX), seeds, 200)
    got, cg = _trajectory(jl.make_vec_env(3, backend=backend, mixture=MIX), seeds, 200)
    _assert_same(want, got)
    assert cw == cg


def test_single_env_under_a_mixture_draws_per_episode():
    env = jl.make_env(mixture=[{"force": ["none", "medium"], "noise": [0.0, 0.1]}])
    seen = set()
    obs, info = env.reset(seed=0)
    for _ in range(12):
        seen.add((info["condition_force"], info["condition_noise"]))
        assert env.observation_space.contains(obs)
        obs, info = env.reset()
    assert len({s[1] for s in seen}) == 12 and {s[0] for s in seen} == {"none", "medium"}


# --- the rollout and returns.csv -----------------------------------------------------------


def _rollout(mixture, steps=500, seeds=(0, 1)):
    env = jl.make_vec_env(2 * len(seeds), mixture=mixture)
    from jaxlander.env.seeding import population_env_seeds

    rollout = VecRollout(env, population_env_seeds(seeds, 2), num_groups=len(seeds))
    rng = np.random.default_rng(0)
    ends = []  # (env, condition) from the info at each episode's end
    for _ in range(steps):
        step = rollout.step(rng.integers(0, 4, size=env.num_envs))
        done = np.flatnonzero(step.terminated | step.truncated)
        if mixture is not None:
            ends += [(int(i), tuple(step.info[k][i] for k in CONDITION_KEYS)) for i in done]
    env.close()
    return rollout, ends


def test_the_rollout_keeps_each_episode_s_condition():
    rollout, ends = _rollout(MIX)
    ep = rollout.episodes()
    assert ep.ret.size == len(ends) > 10
    assert (
        list(zip(ep.env.tolist(), zip(ep.noise.tolist(), ep.failure.tolist(), ep.force.tolist())))
        == ends
    )
    g1 = rollout.episodes(1)
    assert g1.force.size == g1.ret.size and set(g1.env.tolist()) <= {2, 3}
    replay, _ = _rollout(MIX)  # resume's replay of the same actions rebuilds the same conditions
    np.testing.assert_array_equal(replay.episodes().force, ep.force)
    plain = _rollout(None)[0].episodes()
    assert (
        np.isnan(plain.noise).all()
        and (plain.force == "").all()
        and plain.force.size == plain.ret.size
    )


def _result(mixture):
    from jaxlander.agents.baselines import RandomAgent
    from jaxlander.train.result import SeedRun, TrainResult

    rollout, _ = _rollout(mixture)
    runs = tuple(
        SeedRun(seed=s, agent=RandomAgent(s), episodes=rollout.episodes(g))
        for g, s in enumerate((0, 1))
    )
    return TrainResult(
        algorithm="random",
        config={},
        env_options=EnvOptions.build(mixture=mixture).describe(),
        runs=runs,
        wall_time_s=1.0,
        env_steps=int(rollout.group_steps.sum()),
    )


def test_returns_csv_has_the_condition_columns_under_a_mixture_only(tmp_path):
    from jaxlander.analysis.train_outputs import RETURNS_COLUMNS, read_returns, returns_csv

    result = _result(MIX)
    rows = list(csv.DictReader(io.StringIO(returns_csv(result))))
    assert list(rows[0]) == RETURNS_COLUMNS + ["noise", "failure", "force"]
    ep = result.runs[0].episodes
    mine = [r for r in rows if r["seed"] == "0"]
    assert [r["force"] for r in mine] == ep.force.tolist()
    np.testing.assert_allclose([float(r["noise"]) for r in mine], ep.noise, rtol=1e-5)
    np.testing.assert_allclose([float(r["failure"]) for r in mine], ep.failure, rtol=1e-5)
    (tmp_path / "returns.csv").write_text(returns_csv(result))  # the readers that name columns
    assert read_returns(tmp_path)[0].tolist() == [float(r["return"]) for r in mine]
    plain = returns_csv(_result(None))
    assert plain.splitlines()[0] == ",".join(RETURNS_COLUMNS)


@pytest.mark.slow
def test_train_dqn_over_a_mixture_records_the_conditions():
    from jaxlander.analysis.train_outputs import returns_csv
    from jaxlander.train.dqn_trainer import preset, train_dqn

    config = preset("fast", total_steps=600, learning_starts=200, eval_episodes=0, envs_per_seed=2)
    result = train_dqn(config, (0,), EnvOptions.build(mixture=MIX), progress=False)
    ep = result.runs[0].episodes
    assert ep.ret.size > 3 and set(ep.force.tolist()) <= {"none", "regular_11", "medium", "large"}
    assert result.env_options["mixture"] == ConditionMixture.build(MIX).to_list()
    assert returns_csv(result).splitlines()[0].endswith(",noise,failure,force")


# --- the command line and sweep files ------------------------------------------------------


@pytest.mark.parametrize(
    "argv, needles",
    [
        (["--mixture", '[{force = "huge"}]'], ["--mixture", "'huge'", "regular_00", "large"]),
        (["--mixture", "nope.toml"], ["--mixture", "cannot read mixture file 'nope.toml'"]),
        (
            ["--mixture", "[{noise = 0.1}]", "--failure", "0.2"],
            ["not also as fixed options", "failure=0.2"],
        ),
    ],
)
def test_cli_mistakes_are_one_line_exit_2(argv, needles, tmp_path, capsys):
    from jaxlander.cli.main import main

    out = tmp_path / "out"
    try:
        code = main(["train", "dqn", "--out", str(out), *argv])
    except SystemExit as exc:  # argparse refuses a bad value while parsing
        code = exc.code
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and ": error: " in err, err
    for needle in needles:
        assert needle in err, (needle, err)
    assert not out.exists()


def test_cli_flag_gives_the_canonical_list_to_the_trainer(tmp_path):
    from jaxlander.cli.main import build_parser
    from jaxlander.env.flags import env_options

    (tmp_path / "m.toml").write_text(f"mixture = {INLINE}\n")
    for spec in (INLINE, str(tmp_path / "m.toml")):
        args = build_parser().parse_args(["train", "dqn", "--out", "x", "--mixture", spec])
        assert env_options(args)["mixture"] == ConditionMixture.build(MIX).to_list()


def test_sweep_env_mixture_resolves_hashes_canonically_and_leaves_other_cells_alone():
    from jaxlander.sweep.cells import env_step_factor, resolve_cell
    from jaxlander.sweep.schema import SettingsError

    base = {"algorithm": "random", "random.episodes": 3}
    plain = resolve_cell(base, (0,))
    assert "mixture" not in plain.settings["env"]  # the hashes of stored cells do not move
    cell = resolve_cell({**base, "env.mixture": MIX}, (0,))
    same = resolve_cell({**base, "env.mixture": ConditionMixture.build(MIX).to_list()}, (0,))
    assert cell.hash == same.hash != plain.hash
    assert cell.settings["env"]["mixture"] == ConditionMixture.build(MIX).to_list()
    assert "mixture of 3" in cell.label
    assert env_step_factor(cell.settings["env"]) > env_step_factor(plain.settings["env"]) == 1.0
    from jaxlander.sweep.schema import EnvSettings

    kwargs = EnvSettings(**cell.settings["env"]).make_env_kwargs()
    assert EnvOptions.build(**kwargs).mixture == ConditionMixture.build(MIX)
    with pytest.raises(SettingsError, match=r"env: mixture\[0\].force: 'huge'"):
        resolve_cell({**base, "env.mixture": [{"force": "huge"}]}, (0,))
    with pytest.raises(SettingsError, match="not also as fixed options"):
        resolve_cell({**base, "env.mixture": MIX, "env.noise": 0.1}, (0,))
