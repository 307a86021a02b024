"""A DQN run that acts on one XLA CPU device and learns on another gives the same numbers, bit
for bit, as one that does both on one device (train/xla_threads.acting_and_learning_devices):
the device count is fixed per process, so each run is a process of its own."""

import json
import os
import subprocess
import sys

import pytest

RUN = """
import hashlib, json
import jax, numpy as np
from jaxlander.env.options import EnvOptions
from jaxlander.train.dqn_trainer import train_dqn
from jaxlander.train.dqn_config import preset
config = preset("fast", total_steps=3000, learning_starts=500, eval_threshold=-1e9,
                eval_gap=1000, eval_episodes=2)
result = train_dqn(config, [0, 1], EnvOptions(), progress=False)
digest = hashlib.sha256()
for run in result.runs:
    for leaf in jax.tree.leaves(run.agent.arrays()):
        digest.update(np.asarray(leaf).tobytes())
    digest.update(run.episodes.ret.tobytes())
print(json.dumps({"digest": digest.hexdigest(), "devices": len(jax.devices("cpu")),
                  "evaluations": [len(r.evaluations) for r in result.runs]}))
"""


def _run(devices: str) -> dict:
    env = {**os.environ, "JAXLANDER_DQN_DEVICES": devices}
    out = subprocess.run(
        [sys.executable, "-c", RUN], env=env, capture_output=True, text=True, check=True
    )
    return json.loads(out.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_acting_and_learning_on_two_devices_changes_no_number():
    one, two = _run("1"), _run("2")
    assert (one["devices"], two["devices"]) == (1, 2)
    assert one["digest"] == two["digest"] and one["evaluations"] == two["evaluations"]
    assert min(two["evaluations"]) >= 2  # evaluations during training ran, on both


def test_the_device_setting_refuses_a_bad_value(monkeypatch):
    from jaxlander.train.xla_threads import DEVICES_ENV, devices_setting

    monkeypatch.setenv(DEVICES_ENV, "3")
    with pytest.raises(ValueError, match=r"JAXLANDER_DQN_DEVICES must be one of \('1', '2'\)"):
        devices_setting()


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
