"""python -m jaxlander report: claims beside our numbers, from real (tiny) sweep outputs."""

from __future__ import annotations

from pathlib import Path

from jaxlander.sweep import cli as sweep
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
  { label = "5x4y", sarsa.scheme = "5x4y" },
  { label = "naive", sarsa.scheme = "naive" },
  { label = "random", algorithm = "random" },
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
agent = [{ label = "sarsa", algorithm = "sarsa" }]
variant = [{ label = "vanilla", kind = "evaluate" }, { label = "retrained", kind = "train" }]
"""


def test_report_puts_claims_beside_numbers_and_embeds_figures(tmp_path: Path):
    root = tmp_path / "results"
    for name, text in (("discretization", DISCRETIZATION), ("failure", FAILURE)):
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        assert sweep.main([str(path), "--out", str(root / name), "--executor", "inline",
                           "--seeds", "0,1", "--no-progress"]) == 0
    assert cli_main(["report", "--root", str(root)]) == 0
    text = (root / "REPORT.md").read_text()
    assert "Sarsa 5x4y reaches 170+" in text and "Naive discretisation barely beats random" in text
    assert "Vanilla sarsa >= 100 under engine failure" in text
    assert "n=2 seeds: 0,1" in text  # our numbers carry their seeds
    assert "![discretization scores](discretization/scores.png)" in text
    assert "Not run yet: hidden, forces, noise, combined" in text
    assert "## What did not reproduce, and why" in text and "## Faithful and improved variants" in text
    for line in text.splitlines():  # a claim row is either measured or marked not run
        if line.startswith("| Vanilla sarsa"):
            assert "not run" not in line and ("reproduced" in line)


def test_report_lists_full_budget_runs_and_the_robustness_matrix(tmp_path: Path):
    import json

    root = tmp_path / "results"
    run = root / "sarsa" / "5x4y"
    run.mkdir(parents=True)
    (run / "evaluation.json").write_text(json.dumps({"seed_means": [150.0, 160.0], "mean_over_seeds": 155.0,
                                                     "ci_low_over_seeds": 91.5, "ci_high_over_seeds": 218.5}))
    (run / "config.json").write_text(json.dumps({"algorithm": "sarsa"}))
    (run / "provenance.json").write_text(json.dumps({"seeds": [0, 1], "git_revision": "abc123"}))
    (root / "robustness").mkdir()
    (root / "robustness" / "robustness.csv").write_text(
        "agent,condition,mean\nsarsa-5x4y,clean,160.7\nsarsa-5x4y,noise_0.05,108.4\n")
    assert cli_main(["report", "--root", str(root)]) == 0
    text = (root / "REPORT.md").read_text()
    assert "| [sarsa/5x4y](sarsa/5x4y/provenance.json) | sarsa | [0, 1] | 155.0 [91.5, 218.5] | 150.0, 160.0 | `abc123` |" in text
    assert "| agent | clean | noise_0.05 |" in text and "| sarsa-5x4y | 160.7 | 108.4 |" in text


def test_full_budget_claims_judge_each_gamma_and_skip_missing_cells(tmp_path: Path):
    from jaxlander.sweep.report import Sweep, full_budget_claims

    def row(gamma, condition, m, lo, hi):
        return {"gamma": gamma, "condition": condition, "mean": str(m), "ci_low": str(lo), "ci_high": str(hi),
                "n_seeds": "3", "seeds": "0;1;2", "eval.episodes": "100"}

    rows = [row("0.95 (faithful)", "clean", 150, 120, 180), row("0.95 (faithful)", "noise pomdp", 140, 100, 180),
            row("0.95 (faithful)", "noise vanilla", 130, 110, 150), row("0.95 (faithful)", "noise retrained", 60, 40, 80),
            row("0.95 (faithful)", "failure vanilla", 70, 10, 130), row("0.99 (improved)", "clean", 180, 150, 210),
            row("0.99 (improved)", "failure vanilla", 120, 90, 150)]
    assert full_budget_claims(None) == []
    claims = {c: ok for c, _, _, ok in full_budget_claims(Sweep("sarsa-full", tmp_path, rows, {}))}
    assert claims == {
        "Sarsa 5x4y reaches 170+ (10,000 episodes, gamma 0.95 (faithful))": False,
        "Noise sd 0.05: POMDP > vanilla > retrained (Sarsa, 10,000 episodes, gamma 0.95 (faithful))": "weak",
        "Vanilla sarsa >= 100 under engine failure 0.2 (10,000 episodes, gamma 0.95 (faithful))": False,
        "Sarsa 5x4y reaches 170+ (10,000 episodes, gamma 0.99 (improved))": True,
        "Vanilla sarsa >= 100 under engine failure 0.2 (10,000 episodes, gamma 0.99 (improved))": True,
    }  # no noise-order claim for gamma 0.99: its retrained cell is not in the grid


def test_force_claims_compare_each_regular_regime_with_the_authors_table(tmp_path: Path):
    from jaxlander.sweep.report import AUTHORS_FORCE, FORCE_TABLE_CLAIM, Sweep, claim_reasons, claims

    def row(mean, **match):
        return {**match, "mean": str(mean), "ci_low": str(mean - 40), "ci_high": str(mean + 40),
                "budget_note": "", "hash": "none", "n_seeds": "3", "seeds": "0;1;2", "eval.episodes": "100"}

    ours = {"regular_00": 146.3, "regular_01": 143.7, "regular_10": 150.9, "regular_11": 148.0,
            "medium": 63.2, "large": -10.1}
    forces = Sweep("forces", tmp_path / "forces",
                   [row(m, agent="sarsa", variant="vanilla", **{"env.force": f}) for f, m in ours.items()], {})
    disc = Sweep("discretization", tmp_path / "discretization", [row(154.6, agent="5x4y")], {})
    verdicts = {claim: (number, ok) for claim, _, number, ok in claims({"forces": forces, "discretization": disc})}
    number, ok = verdicts[FORCE_TABLE_CLAIM]
    assert ok is False  # regular_01 (-18.3), regular_10 (-19.1), regular_11 (-23.0) miss by more than 15
    assert "regular_00 146.3 (-12.7)" in number and "regular_11 148.0 (-23.0)" in number
    assert verdicts["Regular forces cost little, medium and large a lot (vanilla Sarsa)"][1] is True
    why = claim_reasons({"forces": forces, "discretization": disc})[FORCE_TABLE_CLAIM]
    gap = sum(ours[f] - AUTHORS_FORCE[f] for f in list(AUTHORS_FORCE)[:4]) / 4
    assert f"of the average gap ({gap:+.1f}), -6.4 is the clean table's" in why
    assert "inside our 95% CI over seeds in 4 of 4 regimes" in why  # every CI here is +-40


def test_noise_reason_weighs_each_belief_agent_against_the_seed_spread():
    from jaxlander.sweep.reasons import noise_order

    def row(mean, half):
        return {"mean": str(mean), "ci_low": str(mean - half), "ci_high": str(mean + half)}

    agents = {"authors' POMDP": row(137.1, 77.7), "vanilla": row(143.2, 21.5), "retrained": row(89.9, 45.4)}
    why = noise_order("0.05", row(154.6, 46.0), agents)
    assert "costs the clean table 11.4" in why and "authors' POMDP -6.1" in why
    assert "smaller than every 95% CI half-width (from 21.5 to 77.7)" in why
    assert "retrained scores 89.9, 53.3 below vanilla" in why
    resolved = noise_order("0.1", None, {"filter": row(200.0, 5.0), "vanilla": row(120.0, 5.0)})
    assert "filter +80.0" in resolved and "at least one gap is a measured difference" in resolved
    assert noise_order("0.1", None, {"vanilla": None}) == "the vanilla evaluation has not run"


def test_level_off_names_the_env_steps_of_each_seeds_best_rolling_mean(tmp_path: Path):
    from jaxlander.sweep.report import Sweep, level_off

    cell = tmp_path / "hidden" / "cells" / "abc"
    cell.mkdir(parents=True)
    lines = ["seed,episode,return,length,truncated,env_steps"]
    for seed in (0, 1):  # 300 episodes of 10 steps; seed 0 peaks in episodes 100-199, seed 1 at the end
        for ep in range(300):
            peak = 100 <= ep < 200 if seed == 0 else ep >= 200
            lines.append(f"{seed},{ep},{200.0 if peak else 0.0},10,0,{10 * (ep + 1)}")
    (cell / "returns.csv").write_text("\n".join(lines) + "\n")
    sweep = Sweep("hidden", tmp_path / "hidden", [], {})
    text = level_off(sweep, {"hash": "abc"})
    assert "best reached after 2,500 env steps" in text  # (2,000 + 3,000) / 2
    # at 75% of 3,000 steps (episode 224): episodes 124-223, 76 of them at 200 for seed 0, 24 for seed 1
    assert "rolling-100 100.0 at 75% of the budget, 100.0 at its end (3,000 env steps)" in text
    assert level_off(sweep, {"hash": "missing"}) == ""


def test_divergence_counts_the_seeds_that_end_below_their_first_episodes(tmp_path: Path):
    from jaxlander.sweep.report import Sweep, divergence

    cell = tmp_path / "hidden" / "cells" / "abc"
    cell.mkdir(parents=True)
    lines = ["seed,episode,return,length,truncated,env_steps"]
    for seed, curve in ((0, lambda ep: -100.0 + ep), (1, lambda ep: -100.0 - 5 * ep)):  # learns / diverges
        lines += [f"{seed},{ep},{curve(ep)},10,0,{10 * (ep + 1)}" for ep in range(200)]
    (cell / "returns.csv").write_text("\n".join(lines) + "\n")
    text = divergence(Sweep("hidden", tmp_path / "hidden", [], {}), {"hash": "abc"})
    assert "seed 0: -50 -> best 50 -> 50" in text  # means of episodes 0-99 and 100-199
    assert "seed 1: -348 -> best -348 -> -848" in text
    assert text.endswith("1 of 2 seeds ended below their first 100 episodes (seed 1: diverged)")


def test_target_network_ablation_reads_the_pair_and_says_when_it_has_not_run(tmp_path: Path):
    from jaxlander.sweep.report import Sweep, target_network_ablation

    cell = tmp_path / "dqn-ablation" / "cells" / "tgt"
    cell.mkdir(parents=True)
    lines = ["seed,episode,return,length,truncated,env_steps"]
    lines += [f"0,{ep},{-100.0 + ep},10,0,{10 * (ep + 1)}" for ep in range(200)]  # learns, never falls
    (cell / "returns.csv").write_text("\n".join(lines) + "\n")
    row = {"mean": "240.5", "ci_low": "", "ci_high": "", "n_seeds": "1", "seeds": "0", "eval.episodes": "100"}
    faithful = {**row, "change": "faithful", "hash": "fth", "mean": "-686.0"}
    target = {**row, "change": "target network", "hash": "tgt", "dqn.target_update": "250"}
    text = target_network_ablation(Sweep("dqn-ablation", tmp_path / "dqn-ablation", [faithful, target], {}))
    assert "only a target network added (copied every 250 gradient steps)" in text
    assert "scores 240.5 (n=1 seeds: 0; 100 ep/seed) greedy, against -686.0" in text
    assert text.endswith("0 of 1 seeds ended below their first 100 episodes")
    only_faithful = Sweep("dqn-ablation", tmp_path / "dqn-ablation", [faithful], {})
    assert target_network_ablation(only_faithful) == "the target-network cell of sweep dqn-ablation has not run yet"
    assert "has not run yet" in target_network_ablation(None)
