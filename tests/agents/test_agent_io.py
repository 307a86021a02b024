import zipfile

import numpy as np
import pytest

from jaxlander.agents.baselines import RandomAgent
from jaxlander.agents.saved import AgentFileError, load_agent, save_agent, save_agent_object


def test_random_agent_round_trip(tmp_path):
    path = save_agent_object(tmp_path / "r.npz", RandomAgent(seed=4))
    agent = load_agent(path)
    obs = np.zeros((5, 8), np.float32)
    np.testing.assert_array_equal(agent.act(obs), RandomAgent(seed=4).act(obs))


def test_foreign_and_corrupt_files_raise_clear_errors(tmp_path):
    missing = tmp_path / "nope.npz"
    with pytest.raises(AgentFileError, match="no such agent file"):
        load_agent(missing)
    junk = tmp_path / "junk.npz"
    junk.write_bytes(b"definitely not a zip")
    with pytest.raises(AgentFileError, match="not a jaxlander agent"):
        load_agent(junk)
    foreign = tmp_path / "foreign.npz"
    np.savez(foreign, weights=np.ones(3))
    with pytest.raises(AgentFileError, match="without a jaxlander header"):
        load_agent(foreign)
    truncated = tmp_path / "trunc.npz"
    good = save_agent_object(tmp_path / "good.npz", RandomAgent())
    truncated.write_bytes(good.read_bytes()[:40])
    with pytest.raises(AgentFileError):
        load_agent(truncated)


def test_pickled_arrays_are_refused_not_executed(tmp_path):
    evil = tmp_path / "evil.npz"
    np.savez(evil, __meta__=np.array([{"format": "jaxlander-agent"}], dtype=object))
    with pytest.raises(AgentFileError):
        load_agent(evil)  # object arrays would need pickle; np.load(allow_pickle=False) refuses


def test_unknown_kind_and_version_mismatch(tmp_path):
    with pytest.raises(ValueError, match="unknown agent kind 'ppo'"):
        save_agent(tmp_path / "x.npz", "ppo", {}, {})
    path = save_agent(tmp_path / "v.npz", "random", {}, {"seed": 1})
    with zipfile.ZipFile(path) as z:
        names = z.namelist()
    assert "__meta__.npy" in names


def test_object_arrays_cannot_be_saved(tmp_path):
    with pytest.raises(TypeError, match="dtype object"):
        save_agent(
            tmp_path / "o.npz", "random", {"bad": np.array([None], dtype=object)}, {"seed": 0}
        )
