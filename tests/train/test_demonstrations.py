"""Learning from demonstrations: the large-margin loss, the minibatch's demonstration rows, the
settings' checks and hashes, the controller's transitions, and a run that uses them."""

import json

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlander.agents import replay
from jaxlander.agents.dqn_agent import DQNAgent
from jaxlander.agents.dqn_learner import (
    LearnerSpec,
    _loss,
    demo_weight_at,
    make_learner,
    make_population,
    margin_loss,
)
from jaxlander.agents.qnetwork import QNetwork, init_params
from jaxlander.env import seeding
from jaxlander.env.heuristic import HeuristicAgent
from jaxlander.train.demonstrations import collect_demonstrations, demonstration_options
from jaxlander.train.dqn_config import DQNConfig

MIXTURE = [
    {"weight": 1},
    {"weight": 2, "noise": [0.0, 0.1], "failure": [0.0, 0.3], "force": ["none", "regular_00"]},
    {"weight": 1, "noise": [0.0, 0.1], "failure": [0.0, 0.2], "force": "large"},
]


def random_batch(n=32, seed=0, action=None):
    rng = np.random.default_rng(seed)
    return replay.Batch(
        obs=rng.normal(size=(n, 8)).astype(np.float32),
        action=(rng.integers(0, 4, n) if action is None else np.full(n, action)).astype(np.int32),
        reward=rng.normal(size=n).astype(np.float32),
        next_obs=rng.normal(size=(n, 8)).astype(np.float32),
        terminated=rng.random(n) < 0.3,
    )


def test_margin_loss_is_zero_once_the_demonstrated_action_leads_by_the_margin():
    q = jnp.array([[1.0, 2.0, 0.0, 0.5], [3.0, 2.5, 0.0, 0.0]])
    action = jnp.array([1, 1])
    # row 0: a_E leads by 1.0 >= 0.8 -> 0; row 1: max(3 + 0.8, 2.5) - 2.5 = 1.3
    np.testing.assert_allclose(margin_loss(q, action, 0.8), (0.0 + 1.3) / 2, rtol=1e-6)
    np.testing.assert_allclose(margin_loss(q, action, 0.0), (0.0 + 0.5) / 2, rtol=1e-6)


def test_the_margin_weight_falls_linearly_to_zero_over_demo_decay_steps():
    spec = LearnerSpec(demo_share=0.25, demo_weight=2.0, demo_decay=100)
    weights = [float(demo_weight_at(spec, jnp.asarray(t))) for t in (0, 50, 100, 200)]
    assert weights == [2.0, 1.0, 0.0, 0.0]
    assert demo_weight_at(LearnerSpec(demo_share=0.25), 10**6) == 1.0  # no decay: it stays
    # once decayed, the loss is the TD loss alone, the demonstration rows still in it
    net = QNetwork(hidden=(8,))
    params = init_params(net, jax.random.key(0))
    batch = random_batch(16)
    total, (td, _) = _loss(net, spec, params, params, batch, 4, steps=jnp.asarray(100))
    np.testing.assert_allclose(total, td, rtol=1e-7)
    early, _ = _loss(net, spec, params, params, batch, 4, steps=jnp.asarray(0))
    assert float(early) > float(td)


def test_settings_refuse_what_cannot_work_and_name_it():
    with pytest.raises(ValueError, match=r"demo_share must be in \[0, 1\), got 1.0"):
        LearnerSpec(demo_share=1.0)
    with pytest.raises(ValueError, match="needs n_step 1, got n_step 3"):
        LearnerSpec(demo_share=0.25, n_step=3)
    with pytest.raises(ValueError, match="gives 0 demonstration rows; it must give 1 to 63"):
        LearnerSpec(demo_share=0.001)
    with pytest.raises(ValueError, match="demo_margin must be >= 0, got -1"):
        LearnerSpec(demo_share=0.25, demo_margin=-1.0)
    with pytest.raises(ValueError, match="demo_decay must be an int >= 0"):
        LearnerSpec(demo_share=0.25, demo_decay=-5)
    with pytest.raises(ValueError, match="demo_episodes 10, demo_share 0.0"):
        DQNConfig(demo_episodes=10)
    with pytest.raises(ValueError, match="demo_episodes 0, demo_share 0.25"):
        DQNConfig(demo_share=0.25)


def test_a_config_without_demonstrations_keeps_its_dict_and_one_with_them_names_them():
    plain = DQNConfig().to_dict()
    assert not {"demo_episodes", "demo_share", "demo_margin", "demo_weight", "demo_decay",
                "demo_forces"} & set(plain)  # fmt: skip
    with_demos = DQNConfig(demo_episodes=5, demo_share=0.25).to_dict()
    assert with_demos["demo_episodes"] == 5 and with_demos["demo_share"] == 0.25
    assert {k: v for k, v in with_demos.items() if not k.startswith("demo_")} == plain
    assert DQNConfig(demo_episodes=5, demo_share=0.25).learner_spec.demo_rows == 32


def test_the_update_refuses_demonstrations_its_spec_does_not_draw_and_the_reverse():
    batch = random_batch(8)
    plain = make_learner(LearnerSpec(hidden=(8,), buffer_size=16, batch_size=8))
    state = plain.init(jax.random.key(0))
    with pytest.raises(ValueError, match="demonstrations need demo_share > 0"):
        plain.update(state, batch, jnp.ones(8, bool), random_batch(4))
    drawing = make_learner(LearnerSpec(hidden=(8,), buffer_size=16, batch_size=8, demo_share=0.5))
    with pytest.raises(ValueError, match="demo_share 0.5 needs demonstrations"):
        drawing.update(drawing.init(jax.random.key(0)), batch, jnp.ones(8, bool))


@pytest.mark.slow
def test_the_margin_loss_turns_the_greedy_action_to_the_demonstrated_one():
    """Replay of random transitions; demonstrations that always take action 2 on their own
    states: with the margin loss the greedy action there becomes 2, without it (demo_weight 0,
    the same rows drawn) it stays whatever TD learning makes of random rewards."""
    replayed, demos = random_batch(64, seed=1), random_batch(64, seed=2, action=2)

    def greedy_on_demos(weight):
        spec = LearnerSpec(
            hidden=(32,), buffer_size=64, batch_size=32, grad_steps=300, lr=3e-3,
            demo_share=0.5, demo_margin=1.0, demo_weight=weight,
        )  # fmt: skip
        learner = make_learner(spec)
        state = learner.store(learner.init(jax.random.key(0)), replayed, jnp.ones(64, bool))
        state, _ = jax.jit(learner.update)(state, replayed, jnp.zeros(64, bool), demos)
        return DQNAgent(state.params, (32,)).act(demos.obs)

    assert (greedy_on_demos(1.0) == 2).mean() == 1.0
    assert (greedy_on_demos(0.0) == 2).mean() < 0.6


def test_a_population_draws_each_seeds_rows_from_one_shared_set():
    """Two seeds' population update with demonstrations equals each seed's own update."""
    spec = LearnerSpec(hidden=(8,), buffer_size=32, batch_size=8, grad_steps=3, demo_share=0.25)
    learner, pop = make_learner(spec), make_population(spec)
    keys = jax.random.split(jax.random.key(3), 2)
    refs = [learner.init(k) for k in keys]
    state = jax.tree.map(lambda *x: jnp.stack(x), *refs)
    chunks = [random_batch(8, seed=10 + g) for g in range(2)]
    demos = jax.tree.map(jnp.asarray, random_batch(16, seed=5))
    valid = np.ones((2, 8), bool)
    state, _ = pop.update(state, jax.tree.map(lambda *x: np.stack(x), *chunks), valid, demos)
    for g in range(2):
        ref, _ = jax.jit(learner.update)(refs[g], chunks[g], valid[g], demos)
        for a, b in zip(jax.tree.leaves(state.params), jax.tree.leaves(ref.params)):
            np.testing.assert_allclose(np.asarray(a)[g], np.asarray(b), rtol=1e-5, atol=1e-6)


def test_demonstration_options_turn_noise_and_failure_off_and_keep_the_rest():
    fixed = demonstration_options({"noise": 0.1, "failure": 0.2, "force": "medium", "wind": 15})
    assert fixed == {"noise": 0.0, "failure": 0.0, "force": "medium", "wind": 15}
    mixed = demonstration_options({"mixture": MIXTURE})["mixture"]
    assert [c["weight"] for c in mixed] == [1.0, 2.0, 1.0]
    assert [c["force"] for c in mixed] == [["none"], ["none", "regular_00"], ["large"]]
    assert all(c["noise"] == [0.0, 0.0] and c["failure"] == [0.0, 0.0] for c in mixed)


def test_demonstration_forces_keep_only_the_components_and_regimes_named():
    mixed = demonstration_options({"mixture": MIXTURE}, ("large", "regular_00"))["mixture"]
    assert [(c["weight"], c["force"]) for c in mixed] == [(2.0, ["regular_00"]), (1.0, ["large"])]
    assert all(c["failure"] == [0.0, 0.0] for c in mixed)
    with pytest.raises(ValueError, match="no component of the training mixture draws any"):
        demonstration_options({"mixture": MIXTURE}, ("medium",))
    with pytest.raises(ValueError, match="the training force is 'none'"):
        demonstration_options({}, ("medium",))
    assert demonstration_options({"force": "medium"}, ("medium",))["force"] == "medium"
    config = DQNConfig(demo_episodes=5, demo_share=0.25, demo_forces=["large"])
    assert config.demo_forces == ("large",) and config.to_dict()["demo_forces"] == ["large"]
    with pytest.raises(ValueError, match="'huge' is not a force regime; allowed: none, "):
        DQNConfig(demo_episodes=5, demo_share=0.25, demo_forces=["huge"])
    with pytest.raises(ValueError, match=r"demo_forces \['large'\] needs demo_episodes > 0"):
        DQNConfig(demo_forces=["large"])


def test_demonstration_seeds_lie_between_training_and_evaluation():
    seeds = seeding.demonstration_env_seeds(16)
    top_training = max(seeding.training_env_seeds(seeding.DURING_TRAINING_EVAL_SEED - 1, 1000))
    assert top_training < min(seeds) and max(seeds) < seeding.EVAL_SEED_BASE


@pytest.mark.slow
def test_the_controllers_transitions_are_its_own_episodes_and_repeat():
    batch, summary = collect_demonstrations(6, {"mixture": MIXTURE}, num_envs=3)
    again, _ = collect_demonstrations(6, {"mixture": MIXTURE}, num_envs=3)
    for a, b in zip(batch, again):
        np.testing.assert_array_equal(a, b)
    assert summary["episodes"] == 6 and summary["transitions"] == batch.action.size
    # the kept rows are exactly the six episodes: their rewards sum to the six returns
    np.testing.assert_allclose(batch.reward.sum() / 6, summary["mean_return"], atol=0.01)
    # each action is the controller's on that row's observation (noise off: the true state)
    np.testing.assert_array_equal(batch.action, HeuristicAgent().act(batch.obs))
    assert summary["env_seeds_from"] == seeding.DEMONSTRATION_SEED_BASE
    assert batch.terminated.sum() <= 6
    with pytest.raises(ValueError, match="demonstration episodes must be an int >= 1, got 0"):
        collect_demonstrations(0, {})


@pytest.mark.slow
def test_train_dqn_with_demonstrations_records_them_and_learns_from_them():
    from jaxlander.train.dqn_trainer import train_dqn

    def run(**demos):
        config = DQNConfig(
            hidden=(16,), total_steps=600, learning_starts=200, envs_per_seed=2,
            eval_episodes=0, **demos,
        )  # fmt: skip
        return train_dqn(config, [0], {"force": "medium"}, progress=False)

    plain, taught = run(), run(demo_episodes=3, demo_share=0.25)
    record = taught.extra["demonstrations"]
    assert record["episodes"] == 3 and record["transitions"] > 0
    assert record["env_options"]["force"] == "medium" and "demonstrations" not in plain.extra
    assert taught.config["demo_episodes"] == 3 and "demo_episodes" not in plain.config
    a, b = (jax.tree.leaves(r.runs[0].agent.params) for r in (plain, taught))
    assert any(not np.array_equal(x, y) for x, y in zip(a, b))  # the same seed, other updates


@pytest.mark.slow
def test_train_dqn_cli_passes_the_demonstration_flags(tmp_path):
    from jaxlander.cli.main import main

    out = tmp_path / "run"
    args = ["train", "dqn", "--hidden", "16", "--total-steps", "100", "--envs-per-seed", "2"]
    args += ["--eval-episodes", "2", "--no-progress", "--out", str(out)]
    assert main([*args, "--demo-episodes", "2", "--demo-share", "0.5"]) == 0
    config = json.loads((out / "config.json").read_text())["config"]
    assert config["demo_episodes"] == 2 and config["demo_share"] == 0.5


def test_train_dqn_refuses_a_demo_share_without_demonstrations(capsys):
    from jaxlander.cli.main import main

    code = main(["train", "dqn", "--demo-share", "0.5", "--out", "unused", "--no-progress"])
    assert code != 0
    assert "demo_episodes 0, demo_share 0.5" in capsys.readouterr().err
