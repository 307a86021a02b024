"""The paper's claims beside our numbers (jaxlander.report.claims), and the measures and reasons
they are judged by (measures, reasons): from summary rows and returns.csv curves written here, and
from the committed results."""

from __future__ import annotations

from pathlib import Path

import pytest

from jaxlander.sweep.results import Row


def row(mean, **match):
    """A summary.csv row as the report reads it: +-40 CIs, three seeds, no curve unless `hash` has
    one."""
    return Row.parse(
        {
            "hash": "none",
            **match,
            "mean": str(mean),
            "ci_low": str(mean - 40),
            "ci_high": str(mean + 40),
            "n_seeds": "3",
            "seeds": "0;1;2",
            "eval.episodes": "100",
        }
    )


FORCE_MEANS = {
    "regular_00": 146.3,
    "regular_01": 143.7,
    "regular_10": 150.9,
    "regular_11": 148.0,
    "medium": 63.2,
    "large": -10.1,
}


def force_sweeps(tmp_path: Path) -> dict:
    from jaxlander.sweep.results import Sweep

    forces = Sweep(
        "forces",
        tmp_path / "forces",
        [
            row(m, agent_id="sarsa", variant_id="vanilla", **{"env.force": f})
            for f, m in FORCE_MEANS.items()
        ],
        {},
    )
    return {
        "forces": forces,
        "discretization": Sweep(
            "discretization", tmp_path / "discretization", [row(154.6, agent_id="5x4y")], {}
        ),
    }


def test_full_budget_sweep_adds_only_its_labelled_variant_not_the_faithful_claims_again(
    tmp_path: Path,
):
    from jaxlander.report.claims import Verdict, paper_claims
    from jaxlander.sweep.results import Sweep

    rows = [
        row(m, gamma_id=g.split()[0], condition_id=c.replace(" ", "-"))
        for g, c, m in (
            ("0.95 (faithful)", "clean", 150),
            ("0.95 (faithful)", "noise pomdp", 140),
            ("0.95 (faithful)", "noise vanilla", 130),
            ("0.95 (faithful)", "noise retrained", 60),
            ("0.95 (faithful)", "failure vanilla", 70),
            ("0.99 (improved)", "clean", 180),
            ("0.99 (improved)", "failure vanilla", 120),
        )
    ]
    full = Sweep("sarsa-full", tmp_path / "sarsa-full", rows, {})
    without = {(c.id, c.verdict) for c in paper_claims({})}
    claims = paper_claims({"sarsa-full": full})
    added = [c for c in claims if (c.id, c.verdict) not in without]
    assert [(c.id, c.statement, c.verdict) for c in added] == [
        (
            "failure-sarsa-gamma0.99",
            "Vanilla Sarsa >= 100 under engine failure 0.2",
            Verdict.REPRODUCED,
        )
    ]
    assert added[0].variant.startswith("gamma 0.99 instead of 0.95") and "120.0" in added[0].ours
    assert all(
        c.verdict is Verdict.NOT_MEASURED for c in claims if c not in added
    )  # nothing else is measured


def test_no_claim_is_stated_twice_and_a_repeat_is_refused(tmp_path: Path, monkeypatch):
    from jaxlander.report import claims as module

    claims = module.paper_claims(force_sweeps(tmp_path))
    rows = [(c.statement, c.variant) for c in claims]
    assert len(set(rows)) == len(rows) and len({c.id for c in claims}) == len(claims)
    # each of the three claims once stated twice is one row of the paper's setting (variants apart)
    for statement in (
        "Sarsa 5x4y reaches 170+",
        "Noise sd 0.05: POMDP > vanilla > retrained (Sarsa)",
        "Vanilla Sarsa >= 100 under engine failure 0.2",
    ):
        assert (
            next(c.variant for c in claims if c.statement == statement) == ""
        )  # the paper's setting first
        assert sum(1 for c in claims if c.statement == statement and not c.variant) == 1
    twice = module.naive_barely_beats_random
    monkeypatch.setattr(module, "naive_barely_beats_random", lambda d: twice(d) * 2)
    with pytest.raises(ValueError, match=r"claims stated twice \(id\): \['naive-vs-random'\]"):
        module.paper_claims({})


def test_force_claims_compare_each_regular_regime_with_the_authors_table(tmp_path: Path):
    from jaxlander.report.claims import AUTHORS_FORCE, Verdict, paper_claims

    claims = {c.id: c for c in paper_claims(force_sweeps(tmp_path))}
    table = claims["forces-table"]
    assert (
        table.verdict is Verdict.NOT_REPRODUCED
    )  # regular_01 (-18.3), regular_10 (-19.1), regular_11 (-23.0) miss by more than 15
    assert "regular_00 146.3 (-12.7)" in table.ours and "regular_11 148.0 (-23.0)" in table.ours
    assert "within 15 points" in table.measure
    assert claims["forces-shape"].verdict is Verdict.REPRODUCED
    gap = sum(FORCE_MEANS[f] - AUTHORS_FORCE[f] for f in list(AUTHORS_FORCE)[:4]) / 4
    assert f"of the average gap ({gap:+.1f}), -6.4 is the clean table's" in table.reason
    assert "inside our 95% CI over seeds in 4 of 4 regimes" in table.reason  # every CI here is +-40


def test_a_claims_reason_travels_with_its_record_not_its_words(tmp_path: Path):
    import dataclasses

    from jaxlander.report import paper_report as report
    from jaxlander.report.claims import paper_claims

    table = next(c for c in paper_claims(force_sweeps(tmp_path)) if c.id == "forces-table")
    reworded = dataclasses.replace(table, statement="The authors' force table, reworded")
    (line,) = report.misses([reworded])
    assert (
        line == f"- **The authors' force table, reworded**: {table.reason}"
        and "average gap" in line
    )
    assert not hasattr(report, "claim_reasons")  # no table of reasons keyed by a claim's sentence


def write_curve(
    folder: Path, cell: str, per_seed: dict[int, list[float]], steps_per_episode: int = 500
):
    path = folder / "cells" / cell
    path.mkdir(parents=True)
    lines = ["seed,episode,return,length,truncated,env_steps"]
    for seed, returns in per_seed.items():
        lines += [
            f"{seed},{ep},{r},10,0,{steps_per_episode * (ep + 1)}" for ep, r in enumerate(returns)
        ]
    (path / "returns.csv").write_text("\n".join(lines) + "\n")


def test_dqn_claims_judge_the_paper_preset_on_its_rolling_mean_and_label_the_tuned_one(
    tmp_path: Path,
):
    """The paper preset's rolling-100 training mean carries the claim; the tuned preset, whose
    greedy score is high but whose training stops early, is a labelled variant judged on the same
    measure."""
    from jaxlander.report.claims import FAST_DQN, Verdict, paper_claims
    from jaxlander.sweep.results import Sweep

    folder = tmp_path / "hidden"
    write_curve(
        folder, "paper128", {s: [-100.0] * 100 + [200.0] * 300 for s in (0, 1, 2)}
    )  # best rolling 200
    write_curve(
        folder, "fast128", {s: [-100.0] * 150 + [50.0] * 100 for s in (0, 1, 2)}
    )  # stops at 250 episodes
    rows = [
        row(-50.0, hash="paper128", preset_id="paper", **{"dqn.hidden": "128,128"}),
        row(234.9, hash="fast128", preset_id="fast", **{"dqn.hidden": "128,128"}),
    ]
    claims = [
        c
        for c in paper_claims({"hidden": Sweep("hidden", folder, rows, {})})
        if c.statement == "DQN 128 hidden units: rolling-100 training mean 205"
    ]
    faithful, tuned = claims
    assert faithful.variant == "" and faithful.id == "dqn-128-rolling"
    assert faithful.measure.startswith("best rolling-100 training mean")
    assert faithful.ours.startswith(
        "200.0 (seeds: 200@ep200, 200@ep200, 200@ep200)"
    )  # first full window of 200s
    assert faithful.verdict is Verdict.REPRODUCED  # 200 >= 205 - 20, though its greedy score is -50
    assert "greedy -50.0" in faithful.context
    assert (
        tuned.variant == FAST_DQN and tuned.verdict is Verdict.NOT_REPRODUCED
    )  # 50 < 185, greedy 234.9
    assert tuned.ours.startswith("50.0") and "greedy 234.9" in tuned.context
    assert tuned.reason.startswith(
        "it stops once a greedy evaluation reaches 200: after 250 training episodes "
        "(125,000 env steps) per seed"
    )


RESULTS = Path(__file__).resolve().parents[2] / "results"


@pytest.mark.skipif(
    not (RESULTS / "hidden" / "summary.csv").is_file(), reason="no committed results"
)
def test_committed_claims_are_each_stated_once_and_judged_on_their_measure():
    from jaxlander.report.claims import PAPER_DQN, Verdict, paper_claims
    from jaxlander.report.measures import best_rolling_value, load_paper_sweeps
    from jaxlander.sweep.catalog import PAPER_SWEEPS

    sweeps = load_paper_sweeps(RESULTS, PAPER_SWEEPS + ("sarsa-full",))
    claims = paper_claims(sweeps)
    rows = [(c.statement, c.variant) for c in claims]
    assert len(set(rows)) == len(rows)
    h = sweeps["hidden"]
    for units, paper in PAPER_DQN:
        (faithful,) = [c for c in claims if c.id == f"dqn-{units.split(',')[0]}-rolling"]
        best = best_rolling_value(h, h.find(preset_id="paper", dqn__hidden=units))
        assert faithful.ours.startswith(
            f"{best:.1f} (seeds:"
        )  # the paper preset's rolling-100, not greedy
        # no rolling-mean claim reads reproduced below 85% of the paper's value
        assert faithful.verdict is not Verdict.REPRODUCED or best >= 0.85 * paper


def test_noise_reason_weighs_each_belief_agent_against_the_seed_spread():
    from jaxlander.report.reasons import noise_order

    def row(mean, half):
        return Row.parse(
            {
                "mean": str(mean),
                "ci_low": str(mean - half),
                "ci_high": str(mean + half),
                "seeds": "",
            }
        )

    agents = {
        "authors' POMDP": row(137.1, 77.7),
        "vanilla": row(143.2, 21.5),
        "retrained": row(89.9, 45.4),
    }
    why = noise_order("0.05", row(154.6, 46.0), agents)
    assert "costs the clean table 11.4" in why and "authors' POMDP -6.1" in why
    assert "smaller than every 95% CI half-width (from 21.5 to 77.7)" in why
    assert "retrained scores 89.9, 53.3 below vanilla" in why
    resolved = noise_order("0.1", None, {"filter": row(200.0, 5.0), "vanilla": row(120.0, 5.0)})
    assert "filter +80.0" in resolved and "at least one gap is a measured difference" in resolved
    assert noise_order("0.1", None, {"vanilla": None}) == "the vanilla evaluation has not run"


def test_level_off_names_the_env_steps_of_each_seeds_best_rolling_mean(tmp_path: Path):
    from jaxlander.report.measures import level_off
    from jaxlander.sweep.results import Sweep

    cell = tmp_path / "hidden" / "cells" / "abc"
    cell.mkdir(parents=True)
    lines = ["seed,episode,return,length,truncated,env_steps"]
    for seed in (
        0,
        1,
    ):  # 300 episodes of 10 steps; seed 0 peaks in episodes 100-199, seed 1 at the end
        for ep in range(300):
            peak = 100 <= ep < 200 if seed == 0 else ep >= 200
            lines.append(f"{seed},{ep},{200.0 if peak else 0.0},10,0,{10 * (ep + 1)}")
    (cell / "returns.csv").write_text("\n".join(lines) + "\n")
    sweep = Sweep("hidden", tmp_path / "hidden", [], {})
    text = level_off(sweep, {"hash": "abc"})
    assert "best reached after 2,500 env steps" in text  # (2,000 + 3,000) / 2
    # at 75% of 3,000 steps (episode 224): episodes 124-223, 76 of them at 200 for seed 0, 24 for
    # seed 1
    assert "rolling-100 100.0 at 75% of the budget, 100.0 at its end (3,000 env steps)" in text
    assert level_off(sweep, {"hash": "missing"}) == ""


def test_divergence_counts_the_seeds_that_end_below_their_first_episodes(tmp_path: Path):
    from jaxlander.report.measures import divergence
    from jaxlander.sweep.results import Sweep

    cell = tmp_path / "hidden" / "cells" / "abc"
    cell.mkdir(parents=True)
    lines = ["seed,episode,return,length,truncated,env_steps"]
    for seed, curve in (
        (0, lambda ep: -100.0 + ep),
        (1, lambda ep: -100.0 - 5 * ep),
    ):  # learns / diverges
        lines += [f"{seed},{ep},{curve(ep)},10,0,{10 * (ep + 1)}" for ep in range(200)]
    (cell / "returns.csv").write_text("\n".join(lines) + "\n")
    text = divergence(Sweep("hidden", tmp_path / "hidden", [], {}), {"hash": "abc"})
    assert "seed 0: -50 -> best 50 -> 50" in text  # means of episodes 0-99 and 100-199
    assert "seed 1: -348 -> best -348 -> -848" in text
    assert text.endswith("1 of 2 seeds ended below their first 100 episodes (seed 1: diverged)")


def test_target_network_ablation_reads_the_pair_and_says_when_it_has_not_run(tmp_path: Path):
    from jaxlander.report.reasons import target_network_ablation
    from jaxlander.sweep.results import Sweep

    cell = tmp_path / "dqn-ablation" / "cells" / "tgt"
    cell.mkdir(parents=True)
    lines = ["seed,episode,return,length,truncated,env_steps"]
    lines += [
        f"0,{ep},{-100.0 + ep},10,0,{10 * (ep + 1)}" for ep in range(200)
    ]  # learns, never falls
    (cell / "returns.csv").write_text("\n".join(lines) + "\n")
    row = {
        "mean": "240.5",
        "ci_low": "",
        "ci_high": "",
        "n_seeds": "1",
        "seeds": "0",
        "eval.episodes": "100",
    }
    faithful = Row.parse(
        {**row, "change": "faithful", "change_id": "faithful", "hash": "fth", "mean": "-686.0"}
    )
    target = Row.parse(
        {
            **row,
            **{"change": "target network", "change_id": "target-network", "hash": "tgt"},
            "dqn.target_update": "250",
        }
    )
    text = target_network_ablation(
        Sweep("dqn-ablation", tmp_path / "dqn-ablation", [faithful, target], {})
    )
    assert "only a target network added (copied every 250 gradient steps)" in text
    assert "scores 240.5 (n=1 seeds: 0; 100 ep/seed) greedy, against -686.0" in text
    assert text.endswith("0 of 1 seeds ended below their first 100 episodes")
    only_faithful = Sweep("dqn-ablation", tmp_path / "dqn-ablation", [faithful], {})
    assert (
        target_network_ablation(only_faithful)
        == "the target-network cell of sweep dqn-ablation has not run yet"
    )
    assert "has not run yet" in target_network_ablation(None)
