"""robustness.py and `python -m jaxlander robustness` on a tiny budget."""

import csv
import json

import numpy as np
import pytest

from jaxlander.agents.saved import save_agent_object
from jaxlander.agents.baselines import RandomAgent
from jaxlander.agents.belief_agents import SarsaFilterAgent
from jaxlander.cli.main import main
from jaxlander.agents.discretize import SCHEMES
from jaxlander.analysis.robustness import CONDITIONS, COLUMNS, matrix, select_conditions


@pytest.fixture
def agents(tmp_path):
    scheme = SCHEMES["5x4y"]
    a = save_agent_object(tmp_path / "random.npz", RandomAgent(seed=3))
    b = save_agent_object(tmp_path / "noop-filter.npz",  # a zero table: always no-op, falls fast
                          SarsaFilterAgent(np.zeros((scheme.n_states, 4), np.float32), scheme, 0.05))
    return [a, b]


def test_conditions_cover_the_issue():
    assert list(CONDITIONS)[:4] == ["clean", "noise_0.05", "noise_0.1", "failure_0.2"]
    assert sum(name.startswith("force_") for name in CONDITIONS) == 6
    assert CONDITIONS["combined"] == {"noise": 0.05, "failure": 0.2, "force": "regular_11"}
    assert CONDITIONS["wind_15"] == {"enable_wind": True, "wind_power": 15.0}
    with pytest.raises(ValueError, match="unknown condition.*known: clean"):
        select_conditions(["clean", "hail"])


def test_cli_writes_csv_heatmap_and_provenance(tmp_path, agents, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the agents are recorded relative to it, so --resume finds their rows
    out = tmp_path / "rob"
    rc = main(["robustness", "--agents", *map(str, agents), "--out", str(out),
               "--conditions", "wind_15,clean", "--episodes", "2", "--num-envs", "2"])
    assert rc == 0
    with open(out / "robustness.csv") as f:
        rows = list(csv.DictReader(f))
    assert tuple(rows[0]) == COLUMNS
    assert [(r["agent"], r["condition"]) for r in rows] == [
        ("random", "clean"), ("random", "wind_15"), ("noop-filter", "clean"), ("noop-filter", "wind_15")]
    assert {r["kind"] for r in rows} == {"random", "sarsa-filter"}
    assert {r["path"] for r in rows} == {"random.npz", "noop-filter.npz"}
    for r in rows:
        assert int(r["episodes"]) == 2
        assert float(r["ci_low"]) <= float(r["mean"]) <= float(r["ci_high"])
    assert (out / "robustness.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["episodes"] == 2 and set(prov["conditions"]) == {"clean", "wind_15"}
    assert "git_revision" in prov
    assert "4 cells" in capsys.readouterr().out
    # resume: the existing cells are kept as they are, only the new condition is evaluated
    before = (out / "robustness.csv").read_text().splitlines()
    assert main(["robustness", "--agents", *map(str, agents), "--out", str(out), "--resume",
                 "--conditions", "wind_15,clean,failure_0.2", "--episodes", "2", "--num-envs", "2"]) == 0
    after = (out / "robustness.csv").read_text().splitlines()
    assert len(after) == 7 and set(before) <= set(after)
    assert json.loads((out / "provenance.json").read_text())["reused_cells"] == 4


def test_an_agent_outside_the_repository_and_working_directory_is_never_reused(tmp_path, agents):
    """Its recorded path is `<outside>/NAME`, which another folder's agent can share."""
    from jaxlander.analysis.robustness import robustness_rows

    clean = {"clean": CONDITIONS["clean"]}
    first = robustness_rows(agents[:1], clean, episodes=2, num_envs=2, log=None)
    assert first[0]["path"] == "<outside>/random.npz"
    other = save_agent_object(tmp_path / "elsewhere" / "random.npz", RandomAgent(seed=4))
    again = robustness_rows([other], clean, episodes=2, num_envs=2, log=None, done=first)
    assert again[0]["path"] == "<outside>/random.npz" and again[0]["mean"] != first[0]["mean"]


def test_cli_rejects_an_unknown_condition(tmp_path, agents, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["robustness", "--agents", str(agents[0]), "--out", str(tmp_path / "x"),
              "--conditions", "hail"])
    assert exc.value.code == 2
    assert "unknown condition(s) hail; known: clean" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_repeated_file_names_are_labelled_by_their_run_folder():
    from jaxlander.analysis.robustness import agent_labels

    paths = ["t/sarsa-clean/agents/s-seed0.npz", "t/sarsa-noise/agents/s-seed0.npz", "results/agents/x.npz"]
    assert agent_labels(paths) == ["sarsa-clean/s-seed0", "sarsa-noise/s-seed0", "x"]
    with pytest.raises(ValueError, match="distinct"):
        agent_labels(["a/x.npz", "b/x.npz"])


def test_matrix_keeps_order_and_marks_missing_cells():
    rows = [{"agent": "b", "condition": "clean", "mean": 1.0},
            {"agent": "a", "condition": "noise_0.1", "mean": 2.0}]
    agents, conds, m = matrix(rows)
    assert agents == ["b", "a"] and conds == ["clean", "noise_0.1"]
    assert m[0, 0] == 1.0 and m[1, 1] == 2.0 and np.isnan(m[0, 1]) and np.isnan(m[1, 0])
