"""python -m jaxlander report: claims beside our numbers, from real (tiny) sweep outputs."""

from __future__ import annotations

from pathlib import Path

import pytest

from jaxlander.cli import sweep_cli as sweep
from jaxlander.cli.main import main as cli_main

# The discretization and failure sweeps' shapes, at tiny budgets (real training).
DISCRETIZATION = """
[base]
algorithm = "sarsa"
sarsa.episodes = 3
random.episodes = 3
random.num_envs = 2
eval.episodes = 3
eval.num_envs = 3
[grid]
agent = [
  { id = "5x4y", label = "5x4y", sarsa.scheme = "5x4y" },
  { id = "naive", label = "naive", sarsa.scheme = "naive" },
  { id = "random", label = "random", algorithm = "random" },
]
[[figures]]
name = "scores"
type = "scores"
x = "agent"
"""

FAILURE = """
[base]
algorithm = "sarsa"
sarsa.scheme = "5x4y"
sarsa.episodes = 3
eval.episodes = 3
eval.num_envs = 3
env.failure = 0.2
[grid]
agent = [{ id = "sarsa", label = "sarsa", algorithm = "sarsa" }]
variant = [
  { id = "vanilla", label = "vanilla", kind = "evaluate" },
  { id = "retrained", label = "retrained", kind = "train" },
]
"""


@pytest.mark.slow
def test_report_puts_claims_beside_numbers_and_embeds_figures(tmp_path: Path):
    root = tmp_path / "results"
    for name, text in (("discretization", DISCRETIZATION), ("failure", FAILURE)):
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        assert (
            sweep.main(
                [
                    str(path),
                    "--out",
                    str(root / name),
                    "--executor",
                    "inline",
                    "--seeds",
                    "0,1",
                    "--no-progress",
                ]
            )
            == 0
        )
    assert cli_main(["report", "--root", str(root)]) == 0
    text = (root / "REPORT.md").read_text()
    assert "Sarsa 5x4y reaches 170+" in text and "Naive discretisation barely beats random" in text
    assert "Vanilla Sarsa >= 100 under engine failure" in text
    assert "n=2 seeds: 0,1" in text  # our numbers carry their seeds
    assert "![discretization scores](discretization/scores.png)" in text
    assert "Not run yet: hidden, forces, noise, combined" in text
    assert (
        "## What did not reproduce, and why" in text and "## Faithful and improved variants" in text
    )
    rows = [line for line in text.splitlines() if line.startswith("| Vanilla Sarsa >= 100")]
    assert len(rows) == 1  # one row per claim
    assert "not run" not in rows[0] and rows[0].endswith(
        ("| reproduced |", "| **not reproduced** |")
    )  # measured
    # 3 training episodes give no 100-episode block: the paper's Sarsa measure is not measured,
    # not judged
    (row,) = [line for line in text.splitlines() if line.startswith("| Sarsa 5x4y reaches 170+ |")]
    assert "no curve of 100 episodes" in row and row.endswith("| not measured |")
    assert "Verdicts: *reproduced* when" in text  # the one sentence that explains the vocabulary


def write_training_run(run: Path, config: dict, eval_seeds: list[int]) -> None:
    """A `train` output folder as the report reads it: two seeds, means 150 and 160."""
    import json

    run.mkdir(parents=True)
    per_seed = {str(s): {"eval_seed": e} for s, e in enumerate(eval_seeds)}
    (run / "evaluation.json").write_text(
        json.dumps(
            {
                "seed_means": [150.0, 160.0],
                "mean_over_seeds": 155.0,
                "ci_low_over_seeds": 91.5,
                "ci_high_over_seeds": 218.5,
                "per_seed": per_seed,
            }
        )
    )
    (run / "config.json").write_text(json.dumps(config))
    (run / "provenance.json").write_text(json.dumps({"seeds": [0, 1], "git_revision": "abc123"}))


def test_report_lists_training_runs_and_the_robustness_matrix(tmp_path: Path):
    root = tmp_path / "results"
    sarsa = {"algorithm": "sarsa", "config": {"episodes": 10_000}}
    write_training_run(root / "sarsa" / "5x4y", sarsa, eval_seeds=[0, 1])
    (root / "robustness").mkdir()
    (root / "robustness" / "robustness.csv").write_text(
        "agent,condition,mean\nsarsa-5x4y,clean,160.7\nsarsa-5x4y,noise_0.05,108.4\n"
    )
    assert cli_main(["report", "--root", str(root)]) == 0
    text = (root / "REPORT.md").read_text()
    assert (
        "| [sarsa/5x4y](sarsa/5x4y/provenance.json) | sarsa | 10,000 episodes | [0, 1] | "
        "155.0 [91.5, 218.5] | 150.0, 160.0 | own seed's held-out episodes | `abc123` |" in text
    )
    assert "| agent | clean | noise_0.05 |" in text and "| sarsa-5x4y | 160.7 | 108.4 |" in text


def test_training_runs_say_a_reduced_budget_and_an_earlier_evaluation_rule(tmp_path: Path):
    root = tmp_path / "results"
    short = {"algorithm": "sarsa", "config": {"episodes": 4_000}}
    write_training_run(root / "uncertainty" / "sarsa-clean", short, eval_seeds=[0, 1])
    dqn = {"algorithm": "dqn", "config": {"episodes": None, "total_steps": 200_000}}
    write_training_run(root / "dqn" / "hidden-128", dqn, eval_seeds=[0, 0])
    assert cli_main(["report", "--root", str(root)]) == 0
    text = (root / "REPORT.md").read_text()
    assert "| sarsa | 4,000 episodes (reduced) | [0, 1] |" in text
    assert "| dqn | 200,000 env steps | [0, 1] |" in text
    assert "| earlier rule: eval seeds 0, 0 |" in text
    assert text.count("own seed's held-out episodes |") == 1


def test_the_robustness_note_says_what_an_entry_is_from_the_matrix_itself():
    from jaxlander.report.paper_report import robustness_note

    cell = {"ci_over": "seeds", "episodes": "100"}
    assert robustness_note([cell]).startswith(
        "Each row is a sweep cell's agents: the mean over its seeds"
    )
    assert "95% CIs over seed means" in robustness_note([cell])
    mixed = robustness_note([cell, {"ci_over": "episodes", "episodes": "100"}])
    assert (
        mixed.startswith("A row is a sweep cell's agents")
        and "over episodes or seed means" in mixed
    )
    assert robustness_note([{"agent": "x"}]).startswith(
        "One agent per row; 100 held-out episodes"
    )  # an older CSV
