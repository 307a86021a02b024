"""The DQN engines (train/learner_engines.py) give the same numbers, bit for bit: learning on
the acting XLA device, on a second device of the same process, or in a process of its own. The
device count is fixed per process, so each run is a process of its own."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

RUN = """
import hashlib, json
import jax, numpy as np
from jaxlander.env.options import EnvOptions
from jaxlander.train.dqn_trainer import train_dqn
from jaxlander.train.dqn_config import preset
digest, out = hashlib.sha256(), {}
# evaluations every 1000 env steps to the end; then a first evaluation that solves and stops
for name, solve in (("to the end", 1e9), ("stop on a solve", -1e9)):
    config = preset("fast", total_steps=3000, learning_starts=500, eval_threshold=-1e9,
                    eval_gap=1000, eval_episodes=2, solve_score=solve)
    result = train_dqn(config, [0, 1], EnvOptions(), progress=False)
    for run in result.runs:
        for leaf in jax.tree.leaves(run.agent.arrays()):
            digest.update(np.asarray(leaf).tobytes())
        digest.update(run.episodes.ret.tobytes())
    out[name] = {
        "evaluations": [[{k: v for k, v in e.items() if not k.endswith("_s")}
                         for e in r.evaluations] for r in result.runs],
        "solve": {k: v and v["env_steps"] for k, v in result.extra["solve"].items()},
    }
print(json.dumps({"digest": digest.hexdigest(), "devices": len(jax.devices("cpu")),
                  "engine": result.extra["engine"], **out}))
"""


def _run(engine: str) -> dict:
    env = {**os.environ, "JAXLANDER_DQN_ENGINE": engine}
    out = subprocess.run(
        [sys.executable, "-c", RUN], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_the_three_engines_give_the_same_numbers():
    one, two, process = _run("one-device"), _run("two-devices"), _run("process")
    assert (one["devices"], two["devices"]) == (1, 2)
    assert process["engine"] == "process" or os.cpu_count() < 2
    assert one["digest"] == two["digest"] == process["digest"]
    for name in ("to the end", "stop on a solve"):  # the process engine evaluates beside
        assert one[name] == two[name] == process[name]
    assert min(len(e) for e in one["to the end"]["evaluations"]) >= 3  # 2 during, 1 final
    assert [len(e) for e in one["stop on a solve"]["evaluations"]] == [1, 1]
    assert set(one["stop on a solve"]["solve"].values()) != {None}


def test_the_engine_setting_refuses_a_bad_value(monkeypatch):
    from jaxlander.train.learner_engines import ENGINE_ENV, engine_setting

    monkeypatch.setenv(ENGINE_ENV, "3")
    with pytest.raises(ValueError, match=r"JAXLANDER_DQN_ENGINE must be one of \('process', "):
        engine_setting()


def test_the_process_engine_needs_two_cores(monkeypatch):
    from jaxlander.train import learner_engines

    monkeypatch.delenv(learner_engines.ENGINE_ENV, raising=False)
    monkeypatch.setattr("os.sched_getaffinity", lambda pid: {0, 1})
    assert learner_engines.chosen_engine() == "process"
    monkeypatch.setattr("os.sched_getaffinity", lambda pid: {0})  # a sweep worker, pinned
    assert learner_engines.chosen_engine() == "one-device"
    monkeypatch.setenv(learner_engines.ENGINE_ENV, "two-devices")
    assert learner_engines.chosen_engine() == "two-devices"


def _chunk(n: int, obs_dim: int = 8):
    from jaxlander.agents import replay

    rng = np.random.default_rng(0)
    batch = replay.Batch(
        rng.normal(size=(1, n, obs_dim)).astype(np.float32),
        rng.integers(0, 4, size=(1, n)).astype(np.int32),
        rng.normal(size=(1, n)).astype(np.float32),
        rng.normal(size=(1, n, obs_dim)).astype(np.float32),
        np.zeros((1, n), bool),
    )
    return batch, np.ones((1, n), bool)


def test_the_learner_process_matches_the_local_learner_and_restores_its_snapshot():
    import jax

    from jaxlander.agents.dqn_spec import LearnerSpec
    from jaxlander.train.learner_engines import LocalLearner, ProcessLearner

    spec = LearnerSpec(hidden=(16,), batch_size=8, buffer_size=64)
    keys = jax.random.split(jax.random.key(3), 1)
    local, remote = LocalLearner(spec, keys, jax.devices("cpu")[0]), ProcessLearner(spec, keys)
    try:
        for learner in (local, remote):
            learner.store(*_chunk(16))
            learner.update(*_chunk(16))
            learner.update(*_chunk(16))
        lagged_local, lagged_remote = local.lagged(), remote.lagged()  # after the first update
        assert remote.pending == 1  # the second one still in flight
        (p_local, m_local), (p_remote, m_remote) = local.latest(), remote.latest()
        assert remote.pending == 0
        for a, b in zip(jax.tree.leaves(lagged_local), jax.tree.leaves(lagged_remote)):
            np.testing.assert_array_equal(a, b)
        once = LocalLearner(spec, keys, jax.devices("cpu")[0])  # the first update alone
        once.store(*_chunk(16))
        once.update(*_chunk(16))
        for a, b in zip(jax.tree.leaves(once.latest()), jax.tree.leaves(lagged_local)):
            np.testing.assert_array_equal(a, b)
        first, second = lagged_local[0]["params"], p_local["params"]
        assert not np.array_equal(first["Dense_0"]["kernel"], second["Dense_0"]["kernel"])
        for a, b in zip(jax.tree.leaves((p_local, m_local)), jax.tree.leaves((p_remote, m_remote))):
            np.testing.assert_array_equal(a, b)
        snapshot = remote.snapshot()  # back in: the next update continues from it, on both
        remote.update(*_chunk(16))
        remote.restore(snapshot)
        local.update(*_chunk(16))
        remote.update(*_chunk(16))
        for a, b in zip(jax.tree.leaves(local.latest()), jax.tree.leaves(remote.latest())):
            np.testing.assert_array_equal(a, b)
    finally:
        remote.close()


def test_a_failure_in_the_learner_process_is_raised_here_with_its_traceback():
    import jax

    from jaxlander.agents.dqn_spec import LearnerSpec
    from jaxlander.train.learner_engines import LearnerProcessError, ProcessLearner

    spec = LearnerSpec(hidden=(16,), batch_size=8, buffer_size=64)
    remote = ProcessLearner(spec, jax.random.split(jax.random.key(3), 1))
    batch, valid = _chunk(16, obs_dim=5)  # not the lander's 8 observations
    remote.update(batch, valid)
    with pytest.raises(LearnerProcessError, match="the DQN learner process failed") as err:
        remote.latest()
    assert "Traceback" in str(err.value)
    remote.close()
    again = ProcessLearner(spec, jax.random.split(jax.random.key(3), 1))  # a fresh process
    again.update(*_chunk(16))
    assert again.latest()[0] is not None
    again.close()


def test_the_evaluations_during_training_step_lean_over_two_processes(monkeypatch):
    from types import SimpleNamespace

    from jaxlander.env.options import EnvOptions
    from jaxlander.train.dqn_config import preset
    from jaxlander.train.dqn_trainer import _eval_backend

    fast, clean = preset("fast"), EnvOptions()
    monkeypatch.setattr("os.sched_getaffinity", lambda pid: {0, 1})
    assert _eval_backend(SimpleNamespace(backend_name="lean"), clean, fast) == "lean_mp"
    one_env = preset("fast", eval_episodes=1)  # one sub-env: no second process to split over
    assert _eval_backend(SimpleNamespace(backend_name="lean"), clean, one_env) == "lean"
    gym = SimpleNamespace(backend_name="gymnasium")
    assert _eval_backend(gym, clean, fast) == "gymnasium"
    monkeypatch.setattr("os.sched_getaffinity", lambda pid: {0})  # a worker pinned to one core
    assert _eval_backend(SimpleNamespace(backend_name="lean"), clean, fast) == "lean"
