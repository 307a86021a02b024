"""python -m jaxlander.sweep.publish: a train cell's agent as a file of its own, its origin in the
header."""

import json
import subprocess
import sys

import jax
import numpy as np
import pytest

from jaxlander.agents.dqn_agent import DQNAgent
from jaxlander.agents.qnetwork import QNetwork, init_params
from jaxlander.agents.saved import load_agent, read_agent_file, save_agent_object
from jaxlander.sweep.publish import PublishError, publish

MIXTURE = [{"weight": 1.0, "noise": [0.0, 0.1], "failure": [0.0, 0.2], "force": ["none", "large"]}]


def _cell(tmp_path, kind="train"):
    cell = tmp_path / "cells" / "abc123"
    (cell / "agents").mkdir(parents=True)
    agent = DQNAgent(
        init_params(QNetwork(hidden=(16, 16)), jax.random.key(0)), (16, 16), {"seed": 1}
    )
    save_agent_object(cell / "agents" / "seed1.npz", agent)
    record = {
        "kind": kind,
        "hash": "abc123",
        "label": "generalist",
        "algorithm": "dqn",
        "seeds": [0, 1],
        "settings": {
            "env": {"mixture": MIXTURE},
            "config": {"total_steps": 1000, "hidden": [16, 16]},
        },
    }
    (cell / "cell.json").write_text(json.dumps(record))
    return cell, agent


def test_the_published_agent_acts_as_the_cells_and_its_header_says_what_it_trained_in(tmp_path):
    cell, agent = _cell(tmp_path)
    out = publish(cell, 1, tmp_path / "dqn-robust.npz")
    _, arrays, meta = read_agent_file(out)
    _, source_arrays, _ = read_agent_file(cell / "agents" / "seed1.npz")
    assert arrays.keys() == source_arrays.keys()
    assert all(np.array_equal(arrays[k], source_arrays[k]) for k in arrays)
    origin = meta["origin"]
    assert origin["trained_in"]["mixture"] == MIXTURE and origin["cell_hash"] == "abc123"
    assert origin["published_seed"] == 1 and origin["train_env_steps_per_seed"] == 1000
    obs = np.random.default_rng(0).normal(size=(5, 8)).astype(np.float32)
    assert np.array_equal(load_agent(out).act(obs), agent.act(obs))


@pytest.mark.slow
def test_a_cell_that_cannot_be_published_is_one_line_and_exit_2(tmp_path):
    cell, _ = _cell(tmp_path)
    for bad, why in [
        ([str(cell), "--seed", "7"], "no seed 7"),
        ([str(tmp_path), "--seed", "0"], "not a finished sweep cell"),
        ([str(cell), "--seed", "0"], "seed0.npz: missing"),
    ]:
        done = subprocess.run(
            [
                sys.executable,
                "-m",
                "jaxlander.sweep.publish",
                *bad,
                "--out",
                str(tmp_path / "x.npz"),
            ],
            capture_output=True,
            text=True,
        )
        assert (
            done.returncode == 2
            and why in done.stderr
            and len(done.stderr.strip().splitlines()) == 1
        ), done.stderr
    eval_cell, _ = _cell(tmp_path / "e", kind="evaluate")
    try:
        publish(eval_cell, 1, tmp_path / "y.npz")
    except PublishError as exc:
        assert "publish its source train cell" in str(exc)
    else:
        raise AssertionError("an evaluate cell was published")
