"""experiments.py / uncertainty_figures.py: the study pipeline on tiny real training runs."""

import json

import pytest

from jaxlander.analysis.uncertainty.study import (
    best_process_var,
    clean_tracks,
    measure_process_var,
    run_study,
    variant,
)
from jaxlander.analysis.uncertainty.study_figures import write_figures
from jaxlander.cli.main import main
from jaxlander.env.heuristic import HeuristicAgent


@pytest.fixture(scope="module")
def train_dir(tmp_path_factory):
    root = tmp_path_factory.mktemp("train")
    for name, flags in (("clean", []), ("noise0.05", ["--noise", "0.05"])):
        assert (
            main(
                [
                    "train",
                    "sarsa",
                    "--episodes",
                    "3",
                    "--seeds",
                    "0,1",
                    "--eval-episodes",
                    "2",
                    "--bench-steps",
                    "0",
                    "--no-progress",
                    "--out",
                    str(root / f"sarsa-{name}"),
                    *flags,
                ]
            )
            == 0
        )
    return root


@pytest.mark.slow
def test_study_fills_cells_resumes_and_draws(tmp_path, train_dir):
    study = {
        "sarsa": [
            ("clean", "vanilla"),
            ("noise_0.05", "vanilla"),
            ("noise_0.05", "retrained"),
            ("noise_0.05", "pomdp"),
            ("noise_0.05", "filter"),
            ("failure_0.2", "retrained"),
        ],
        "dqn": [("clean", "vanilla")],
    }
    logs = []
    cache = run_study(
        tmp_path / "study.json",
        ("sarsa", "dqn"),
        episodes=2,
        train_dir=train_dir,
        study=study,
        log=logs.append,
    )
    assert set(cache) == {f"sarsa|{v}|{c}" for c, v in study["sarsa"][:5]}  # no failure run, no DQN
    assert any("sarsa|retrained|failure_0.2: agents not there yet" in m for m in logs)
    cell = cache["sarsa|pomdp|noise_0.05"]
    assert cell["seed_means"] == [cell["per_seed"]["0"]["mean"], cell["per_seed"]["1"]["mean"]]
    assert len(cell["returns"]["0"]) == 2
    retrained = json.loads((train_dir / "sarsa-noise0.05" / "evaluation.json").read_text())
    assert cache["sarsa|retrained|noise_0.05"]["seed_means"] == retrained["seed_means"]
    # a second run keeps the cells (nothing re-evaluated)
    again = run_study(
        tmp_path / "study.json",
        ("sarsa",),
        episodes=2,
        train_dir=train_dir,
        study=study,
        log=logs.append,
    )
    assert again == json.loads((tmp_path / "study.json").read_text())
    made = write_figures(tmp_path, cache, train_dir)
    assert {m.name for m in made} >= {"noise.png", "training_sarsa.png"}
    for m in made:
        assert m.read_bytes()[:4] == b"\x89PNG"
    header = (tmp_path / "summary.csv").read_text().splitlines()[0]
    assert header.startswith("algorithm,variant,condition,mean_over_seeds")


def test_variants_take_the_conditions_noise_sd():
    class Plain:  # not a Sarsa or DQN agent
        kind = "x"

    assert variant(Plain, "vanilla", {}) is Plain
    with pytest.raises(ValueError, match="SarsaAgent"):
        variant(Plain, "pomdp", {"noise": 0.1})
    with pytest.raises(ValueError, match="unknown study variant"):
        variant(Plain, "oracle", {})


def test_process_var_measurement_prefers_small_process_noise():
    tracks = {"heuristic": clean_tracks(HeuristicAgent(), num_envs=2, steps=300)}
    rows = measure_process_var(tracks, noise_sds=(0.05,), grid=(0.0, 1e-7, 1e-3))
    by_q = {r["process_var"]: r for r in rows}
    assert by_q[1e-3]["rmse"] > by_q[1e-7]["rmse"]  # a loose filter follows the noise
    assert all(r["rmse"] < 0.05 for r in rows)  # every filter beats the raw observation
    assert best_process_var(rows) in (0.0, 1e-7)
