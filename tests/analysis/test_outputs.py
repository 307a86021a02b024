import csv
import json

import numpy as np
import pytest

import jaxlander as jl
from jaxlander.agents.baselines import RandomAgent
from jaxlander.agents.saved import load_agent
from jaxlander.analysis.train_outputs import write_training_outputs
from jaxlander.env.options import EnvOptions
from jaxlander.env.rollout import VecRollout
from jaxlander.env.seeding import population_env_seeds
from jaxlander.train.eval_protocol import evaluate
from jaxlander.train.result import SeedRun, TrainResult


def _random_population_result(seeds=(0, 1), steps=250):
    env = jl.make_vec_env(2 * len(seeds))
    rollout = VecRollout(env, population_env_seeds(seeds, 2), num_groups=len(seeds))
    agent = RandomAgent(0)
    for _ in range(steps):
        rollout.step(agent.act(rollout.obs))
    runs = tuple(
        SeedRun(
            seed=s,
            agent=RandomAgent(s),
            episodes=rollout.episodes(g),
            evaluations=({"env_steps": 100, "mean": -150.0},),
        )
        for g, s in enumerate(seeds)
    )
    return TrainResult(
        algorithm="random",
        config={"steps": steps},
        env_options={},
        runs=runs,
        wall_time_s=1.0,
        env_steps=int(rollout.group_steps.sum()),
    )


def test_training_outputs_are_written_and_consistent(tmp_path):
    result = _random_population_result()
    evals = {
        s: evaluate(run.agent, episodes=4, seed=9) for s, run in zip(result.seeds, result.runs)
    }
    summary = write_training_outputs(
        tmp_path, result, final_evals=evals, curve="rolling", name="random"
    )
    for name in (
        "returns.csv",
        "evaluations.csv",
        "evaluation.json",
        "config.json",
        "provenance.json",
        "curve.png",
    ):
        assert (tmp_path / name).is_file(), name
    rows = list(csv.DictReader(open(tmp_path / "returns.csv")))
    assert {r["seed"] for r in rows} == {"0", "1"}
    assert len(rows) == sum(run.episodes.ret.size for run in result.runs)
    assert float(rows[0]["return"]) == round(result.runs[0].episodes.ret[0], 4)
    written = json.loads((tmp_path / "evaluation.json").read_text())
    assert written["seed_means"] == [evals[0].score.mean, evals[1].score.mean]
    assert summary["mean_over_seeds"] == np.mean(written["seed_means"])
    prov = json.loads((tmp_path / "provenance.json").read_text())
    assert prov["seeds"] == [0, 1] and "git_revision" in prov and "jax" in prov["packages"]
    agent = load_agent(tmp_path / written["agent_files"]["1"])
    assert agent.act(np.zeros((3, 8), np.float32)).shape == (3,)
    assert not list(tmp_path.rglob("*.tmp"))  # atomic writes leave no temporaries


@pytest.mark.slow
def test_trainers_record_the_backend_that_ran(tmp_path):
    from jaxlander.train.dqn_trainer import preset, train_dqn

    config = preset("fast", total_steps=600, learning_starts=200, eval_episodes=0, envs_per_seed=2)
    result = train_dqn(config, (0,), EnvOptions(), progress=False)
    assert result.backend == jl.make_vec_env(2).backend_name == "lean"


def test_one_seed_evaluation_json_is_strict_json_with_null_for_its_undefined_ci(tmp_path):
    """One seed has no CI over seeds (and one episode none over episodes): null, not NaN."""

    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    result = _random_population_result(seeds=(0,), steps=120)
    evals = {0: evaluate(result.runs[0].agent, episodes=1, seed=9)}
    write_training_outputs(tmp_path, result, final_evals=evals, curve="rolling", name="random")
    for name in ("evaluation.json", "config.json", "provenance.json"):
        json.loads((tmp_path / name).read_text(), parse_constant=refuse)
    written = json.loads((tmp_path / "evaluation.json").read_text())
    assert written["ci_low_over_seeds"] is None and written["ci_high_over_seeds"] is None
    assert written["per_seed"]["0"]["ci_low"] is None
    assert written["mean_over_seeds"] == evals[0].score.mean
