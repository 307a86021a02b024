"""robustness.py and `python -m jaxlander robustness` on a tiny budget: saved agent files and
sweep cells (a tiny fake cell of random agents, one per seed) as rows."""

import csv
import json

import numpy as np
import pytest

from jaxlander.agents.baselines import RandomAgent
from jaxlander.agents.belief_agents import SarsaFilterAgent
from jaxlander.agents.discretize import SCHEMES
from jaxlander.agents.saved import save_agent_object
from jaxlander.analysis.robustness_matrix import COLUMNS, CONDITIONS, matrix, select_conditions
from jaxlander.cli.main import main


def read_csv(path) -> list[dict]:
    with open(path) as f:
        return list(csv.DictReader(f))


TINY_BUDGET = ("--episodes", "2", "--num-envs", "2")  # 2 evaluation episodes on 2 envs


def robustness(*argv) -> int:
    """The exit code of `python -m jaxlander robustness ARGV` (paths as they print)."""
    return main(["robustness", *map(str, argv)])


@pytest.fixture
def agents(tmp_path):
    scheme = SCHEMES["5x4y"]
    a = save_agent_object(tmp_path / "random.npz", RandomAgent(seed=3))
    b = save_agent_object(
        tmp_path / "noop-filter.npz",  # a zero table: always no-op, falls fast
        SarsaFilterAgent(np.zeros((scheme.n_states, 4), np.float32), scheme, 0.05),
    )
    return [a, b]


def test_conditions_cover_the_papers_uncertainties_and_wind():
    assert list(CONDITIONS)[:4] == ["clean", "noise_0.05", "noise_0.1", "failure_0.2"]
    assert sum(name.startswith("force_") for name in CONDITIONS) == 6
    assert CONDITIONS["combined"] == {"noise": 0.05, "failure": 0.2, "force": "regular_11"}
    assert CONDITIONS["wind_15"] == {"enable_wind": True, "wind_power": 15.0}
    with pytest.raises(ValueError, match="unknown condition.*known: clean"):
        select_conditions(["clean", "hail"])


@pytest.mark.slow
def test_cli_writes_csv_heatmap_and_provenance(tmp_path, agents, capsys, monkeypatch):
    monkeypatch.chdir(
        tmp_path
    )  # the agents are recorded relative to it, so --resume finds their rows
    out = tmp_path / "rob"
    rc = robustness(
        "--agents", *agents, "--out", out, "--conditions", "wind_15,clean", *TINY_BUDGET
    )
    assert rc == 0
    rows = read_csv(out / "robustness.csv")
    assert tuple(rows[0]) == COLUMNS
    assert [(r["agent"], r["condition"]) for r in rows] == [
        ("random", "clean"),
        ("random", "wind_15"),
        ("noop-filter", "clean"),
        ("noop-filter", "wind_15"),
    ]
    assert {r["kind"] for r in rows} == {"random", "sarsa-filter"}
    assert {r["path"] for r in rows} == {"random.npz", "noop-filter.npz"}
    for r in rows:  # a file is one agent on evaluation seed --seed: its CI is over episodes
        assert int(r["episodes"]) == 2 and (
            r["ci_over"],
            r["seeds"],
            r["eval_seeds"],
            r["source"],
        ) == ("episodes", "0", "0", "file")
        assert float(r["ci_low"]) <= float(r["mean"]) <= float(r["ci_high"])
    assert (out / "robustness.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["episodes"] == 2 and set(prov["conditions"]) == {"clean", "wind_15"}
    assert "git_revision" in prov
    assert "4 entries" in capsys.readouterr().out
    # resume: the existing cells are kept as they are, only the new condition is evaluated
    before = (out / "robustness.csv").read_text().splitlines()
    conditions = "wind_15,clean,failure_0.2"
    assert (
        robustness(
            "--agents", *agents, "--out", out, "--resume", "--conditions", conditions, *TINY_BUDGET
        )
        == 0
    )
    after = (out / "robustness.csv").read_text().splitlines()
    assert len(after) == 7 and set(before) <= set(after)
    assert json.loads((out / "provenance.json").read_text())["reused_entries"] == 4


def test_an_agent_outside_the_repository_and_working_directory_is_never_reused(tmp_path, agents):
    """Its recorded path is `<outside>/NAME`, which another folder's agent can share."""
    from jaxlander.analysis.robustness_matrix import file_sources, robustness_rows

    clean = {"clean": CONDITIONS["clean"]}
    first = robustness_rows(file_sources(agents[:1]), clean, episodes=2, num_envs=2, log=None)
    assert first[0]["path"] == "<outside>/random.npz"
    other = save_agent_object(tmp_path / "elsewhere" / "random.npz", RandomAgent(seed=4))
    again = robustness_rows(
        file_sources([other]), clean, episodes=2, num_envs=2, log=None, done=first
    )
    assert again[0]["path"] == "<outside>/random.npz" and again[0]["mean"] != first[0]["mean"]


def test_cli_rejects_an_unknown_condition(tmp_path, agents, capsys):
    with pytest.raises(SystemExit) as exc:
        main(
            [
                "robustness",
                "--agents",
                str(agents[0]),
                "--out",
                str(tmp_path / "x"),
                "--conditions",
                "hail",
            ]
        )
    assert exc.value.code == 2
    assert "unknown condition(s) hail; known: clean" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()


def test_repeated_file_names_are_labelled_by_their_run_folder():
    from jaxlander.analysis.robustness_matrix import agent_labels

    paths = [
        "t/sarsa-clean/agents/s-seed0.npz",
        "t/sarsa-noise/agents/s-seed0.npz",
        "results/agents/x.npz",
    ]
    assert agent_labels(paths) == ["sarsa-clean/s-seed0", "sarsa-noise/s-seed0", "x"]
    with pytest.raises(ValueError, match="distinct"):
        agent_labels(["a/x.npz", "b/x.npz"])


def test_matrix_keeps_order_and_marks_missing_cells():
    rows = [
        {"agent": "b", "condition": "clean", "mean": 1.0},
        {"agent": "a", "condition": "noise_0.1", "mean": 2.0},
    ]
    agents, conds, m = matrix(rows)
    assert agents == ["b", "a"] and conds == ["clean", "noise_0.1"]
    assert m[0, 0] == 1.0 and m[1, 1] == 2.0 and np.isnan(m[0, 1]) and np.isnan(m[1, 0])


def make_cell(
    folder, *, seeds=(0, 1), kind="train", agents=True, summary_label="random, the sweep's label"
):
    """A finished train cell of random agents (seed K's agent drawn from generator K), in
    results/tiny/cells/HASH with the sweep's summary.csv naming it."""
    cell_hash = folder.name
    record = {
        "hash": cell_hash,
        "kind": kind,
        "algorithm": "random",
        "label": "random (cell.json)",
        "seeds": list(seeds),
        "env_steps": 0,
        "settings": {
            "kind": kind,
            "algorithm": "random",
            "config": {},
            "source": "feedfacefeedface",
            "env": {"noise": 0.0, "failure": 0.2, "force": "none", "wind": 0.0},
        },
    }
    folder.mkdir(parents=True)
    (folder / "cell.json").write_text(json.dumps(record))
    for seed in seeds if agents else ():
        save_agent_object(folder / "agents" / f"seed{seed}.npz", RandomAgent(seed=seed))
    (folder.parent.parent / "summary.csv").write_text(
        f'label,hash\n"{summary_label}",{cell_hash}\n'
    )
    return folder


def test_a_cell_is_one_row_each_seed_on_its_own_eval_seed_mean_and_ci_over_seeds(
    tmp_path, agents, monkeypatch
):
    from jaxlander.agents.saved import load_agent
    from jaxlander.stats import mean_ci
    from jaxlander.train.eval_protocol import evaluate

    monkeypatch.chdir(tmp_path)
    cell = make_cell(tmp_path / "results" / "tiny" / "cells" / "abc123")
    out = tmp_path / "rob"
    cells = ("--cells", "results/tiny/cells/abc123")
    assert (
        robustness(
            *cells, "--agents", agents[0], "--out", out, "--conditions", "clean", *TINY_BUDGET
        )
        == 0
    )
    row, file_row = read_csv(out / "robustness.csv")
    assert row["agent"] == "random, the sweep's label; trained failure 0.2; untrained [tiny/abc123]"
    assert (
        row["source"],
        row["sweep"],
        row["cell"],
        row["cell_label"],
        row["trained_in"],
        row["budget"],
    ) == ("cell", "tiny", "abc123", "random, the sweep's label", "failure 0.2", "untrained")
    assert (row["seeds"], row["eval_seeds"], row["ci_over"], row["path"]) == (
        "0;1",
        "0;1",
        "seeds",
        "results/tiny/cells/abc123",
    )
    # seed K's agent on evaluation seed K (the one rule); the entry: mean and CI over the seed means
    own = [
        evaluate(
            load_agent(cell / "agents" / f"seed{k}.npz"), episodes=2, seed=k, num_envs=2
        ).score.mean
        for k in (0, 1)
    ]
    assert [float(m) for m in row["seed_means"].split(";")] == pytest.approx(own, abs=1e-4)
    across = mean_ci(own)
    assert (float(row["mean"]), float(row["ci_low"]), float(row["ci_high"])) == pytest.approx(
        (across.mean, across.low, across.high), abs=1e-3
    )
    assert file_row["agent"] == "random" and file_row["ci_over"] == "episodes"
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["sources"][0]["agents"] == {
        "0": "results/tiny/cells/abc123/agents/seed0.npz",
        "1": "results/tiny/cells/abc123/agents/seed1.npz",
    }
    # --seeds 1: that seed's agent alone, its CI over its episodes
    one_seed = ("--cells", cell, "--seeds", "1")
    assert robustness(*one_seed, "--out", out, "--conditions", "clean", *TINY_BUDGET) == 0
    (one,) = read_csv(out / "robustness.csv")
    assert (one["seeds"], one["eval_seeds"], one["ci_over"]) == ("1", "1", "episodes")
    assert float(one["mean"]) == pytest.approx(own[1], abs=1e-4)


def test_a_cell_without_the_sweeps_summary_keeps_its_own_label(tmp_path):
    from jaxlander.sweep.cell_agents import cell_source

    cell = make_cell(tmp_path / "elsewhere" / "cells" / "abc123")
    (cell.parent.parent / "summary.csv").unlink()
    assert cell_source(cell).about["cell_label"] == "random (cell.json)"


@pytest.mark.parametrize(
    "case, needle",
    [
        ("missing", "no such folder"),
        ("not-a-cell", "is not a sweep cell: it has no cell.json"),
        (
            "evaluate",
            "is an evaluate cell: it holds no agents; they are in its source cell feedfacefeedface",
        ),
        ("no-agents", "the cell has no agents/seed0.npz, agents/seed1.npz"),
        ("bad-seed", "has seeds [0, 1], not [5]"),
        ("twice", "given more than once"),
        ("nothing", "nothing to score: give --cells"),
    ],
)
def test_bad_cells_are_refused_in_one_line_before_anything_is_written(
    tmp_path, capsys, case, needle
):
    cell = tmp_path / "results" / "tiny" / "cells" / "abc123"
    if case == "not-a-cell":
        cell.mkdir(parents=True)
    elif case != "missing":
        make_cell(
            cell, kind="evaluate" if case == "evaluate" else "train", agents=case != "no-agents"
        )
    given = {
        "twice": ["--cells", str(cell), str(cell)],
        "nothing": [],
        "bad-seed": ["--cells", str(cell), "--seeds", "5"],
    }
    out = tmp_path / "rob"
    assert main(["robustness", *given.get(case, ["--cells", str(cell)]), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert (
        err.startswith("python -m jaxlander robustness: error: ")
        and needle in err
        and err.count("\n") == 1
    )
    assert not out.exists()


def test_budget_words_name_sarsa_episodes_and_dqn_env_steps_per_seed():
    from jaxlander.sweep.cell_agents import budget

    sarsa = {
        "algorithm": "sarsa",
        "settings": {"config": {"episodes": 10000}, "train_options": {"envs_per_seed": 16}},
    }
    dqn = {
        "algorithm": "dqn",
        "settings": {"config": {"total_steps": 250000, "stop_on_solve": True}},
    }
    assert budget(sarsa) == "10,000 episodes/seed (16 envs)"
    assert budget(dqn) == "250,000 env steps/seed, stops on solving"


@pytest.mark.slow
def test_a_killed_matrix_resumes_from_the_entries_it_wrote(tmp_path, monkeypatch):
    """The CSV is rewritten after each entry: a run killed in its second entry leaves the first,
    which --resume keeps."""
    from jaxlander.analysis import robustness_matrix as robustness

    monkeypatch.chdir(tmp_path)
    make_cell(tmp_path / "results" / "tiny" / "cells" / "abc123")
    args = [
        "robustness",
        "--cells",
        "results/tiny/cells/abc123",
        "--out",
        "rob",
        "--conditions",
        "clean,failure_0.2",
        "--episodes",
        "2",
        "--num-envs",
        "2",
    ]
    real, calls = robustness.evaluate_row, []

    def dies_second(*a, **k):
        calls.append(1)
        if len(calls) == 2:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(robustness, "evaluate_row", dies_second)
    assert main(args) == 130
    (first,) = read_csv(tmp_path / "rob" / "robustness.csv")
    assert first["condition"] == "clean"
    monkeypatch.setattr(robustness, "evaluate_row", real)
    assert main([*args, "--resume"]) == 0
    rows = read_csv(tmp_path / "rob" / "robustness.csv")
    assert [r["condition"] for r in rows] == ["clean", "failure_0.2"] and rows[0] == first
    assert json.loads((tmp_path / "rob" / "provenance.json").read_text())["reused_entries"] == 1


def test_a_matrix_of_the_earlier_layout_is_not_reused(tmp_path):
    from jaxlander.analysis.robustness_matrix import read_rows

    old = tmp_path / "robustness.csv"
    old.write_text(
        "agent,kind,condition,mean,ci_low,ci_high,episodes,share_ge_200,mean_length,eval_seed,wall_s,path\n"
        "x,dqn,clean,1.0,0.0,2.0,100,0.0,100.0,0,1.0,x.npz\n"
    )
    assert read_rows(old) == []


def test_a_mixture_row_is_named_by_width_and_component_count_not_its_components():
    from jaxlander.sweep.cell_agents import _row_name

    mixed = {
        "algorithm": "dqn",
        "settings": {"env": {"mixture": [{}, {}, {}]}, "config": {"hidden": [256, 256]}},
    }
    spelled = "mixture of 3: clean (weight 1); noise 0-0.1 ..."
    assert _row_name(mixed, "dqn trained+evaluated " + spelled, spelled) == (
        "dqn 256-256 trained over a mixture of 3"
    )
    plain = {"algorithm": "sarsa", "settings": {"env": {}, "config": {}}}
    assert _row_name(plain, "5x4y", "clean") == "sarsa 5x4y; trained clean"
    assert _row_name({**plain, "algorithm": "dqn"}, "dqn / retrained", "failure 0.2") == (
        "dqn / retrained; trained failure 0.2"
    )
