"""REPORT.md's generalist section: per condition, the generalist beside the best specialist."""

from jaxlander.sweep.generalist import (
    attempts,
    chosen,
    mean_inside,
    outside_of,
    section,
    targets,
    versus,
)


def row(condition, variant, mean, low, high):
    return {
        "condition": condition,
        "variant": variant,
        "mean": str(mean),
        "ci_low": str(low),
        "ci_high": str(high),
        "hash": f"{condition}-{variant}",
    }


ROWS = [
    row("clean", "generalist 128", 230, 220, 240),
    row("clean", "generalist 256", 240, 230, 250),
    row("clean", "vanilla", 235, 225, 245),
    row("clean", "retrained", 235, 225, 245),
    row("large", "generalist 128", 100, 80, 120),
    row("large", "generalist 256", 120, 100, 140),
    row("large", "vanilla", 80, 60, 100),
    row("large", "retrained", 150, 130, 170),
    row("medium", "generalist 256", 171, 160, 180),
    row("medium", "vanilla", 175, 165, 185),
    row("wind 15", "generalist 256", 150, 120, 180),
    row("wind 15", "vanilla", 115, 90, 140),
]


OUTSIDE = {"generalist 128": {"wind 15"}, "generalist 256": {"wind 15"}}


def test_the_generalist_misses_the_fewest_targets_then_has_the_best_mean_inside_every_mixture():
    assert attempts(ROWS) == ["generalist 128", "generalist 256"]
    # generalist 256 misses one target (it loses under large), 128 misses two (>= 110 under
    # large, and it loses there)
    assert chosen(ROWS, OUTSIDE) == "generalist 256"
    # a tie on targets missed goes to the higher mean over the conditions inside every mixture
    tied = [r for r in ROWS if r["condition"] != "medium"] + [
        row("clean", "generalist 300", 240, 230, 250),
        row("large", "generalist 300", 120, 100, 140),
        row("wind 15", "generalist 300", 100, 90, 110),
    ]
    outside = {**OUTSIDE, "generalist 300": set()}  # it trained on wind: wind 15 counts nowhere
    assert chosen(tied, outside) == "generalist 256"  # 180 against 180: the first stays
    assert mean_inside(tied, outside, "generalist 300") == 180.0
    fewer = [
        dict(r, mean="260") if r["variant"] == "generalist 300" and r["condition"] == "clean" else r
        for r in tied
    ]
    assert chosen(fewer, outside) == "generalist 300"  # 190 inside, the same targets missed


def test_each_condition_names_its_best_specialist_and_the_verdict():
    got = {
        v.condition: (v.specialist, round(v.margin, 1), v.verdict)
        for v in versus(ROWS, "generalist 256")
    }
    assert got == {
        "clean": ("vanilla", 5.0, "wins"),
        "large": ("retrained", -30.0, "loses"),
        "medium": ("vanilla", -4.0, "inside the specialist's CI"),
        "wind 15": ("vanilla", 35.0, "wins"),
    }


def test_the_targets_are_judged_on_the_measured_means():
    met = {t: (ok, fig) for t, ok, fig in targets(ROWS, "generalist 256", OUTSIDE)}
    assert met[">= 200 under clean"] == (True, "240.0")
    assert met[">= 170 under medium"] == (True, "171.0") and met[">= 110 under large"] == (
        True,
        "120.0",
    )
    assert met["at least the best specialist's mean, or inside its 95% CI, in every condition"] == (
        False,
        "lost in large (-30.0)",
    )
    assert met["above the agent trained clean under wind 15 (outside the mixture)"] == (
        True,
        "150.0 against 115.0",
    )
    inside = {t for t, _, _ in targets(ROWS, "generalist 256", {"generalist 256": set()})}
    assert not any("outside" in t for t in inside)  # a condition it trained on is no such target


def test_the_section_lists_every_attempt_and_nothing_without_rows():
    text = "\n".join(section(ROWS))
    assert (
        "**generalist 256**" in text
        and "| large | 120.0 [100.0, 140.0] | retrained in the condition: 150.0" in text
    )
    assert "| medium | not run | 171.0 [160.0, 180.0] |" in text
    assert section([row("clean", "vanilla", 1, 0, 2)]) == []


def test_what_lies_outside_an_attempt_is_read_from_its_train_cell(tmp_path):
    import json

    def cell(name, settings, **record):
        (tmp_path / "cells" / name).mkdir(parents=True)
        text = json.dumps({"settings": settings, "hash": name, **record})
        (tmp_path / "cells" / name / "cell.json").write_text(text)

    demos = {"episodes": 50, "transitions": 12345, "mean_return": 187.14}
    for name, failure, extra in (("train-a", 0.3, {}), ("train-b", 0.2, {"demonstrations": demos})):
        mixture = [{"noise": [0.0, 0.1], "failure": [0.0, failure]}]
        config = {"hidden": [128, 128], "total_steps": 1000, "gamma": 0.99}
        if extra:
            config.update(demo_episodes=50, demo_share=0.25, history=True)
        cell(
            name,
            {"env": {"mixture": mixture}, "config": config},
            train_episodes_per_seed=[5],
            train_wall_time_s=1.0,
            train_extra=extra,
        )
    rows = []
    for attempt, train in (("generalist a", "train-a"), ("generalist b", "train-b")):
        for condition, env in (
            ("clean", {}),
            ("failure 0.3", {"env.failure": "0.3"}),
            ("noise 0.15", {"env.noise": "0.15"}),
            ("wind 15", {"env.wind": "15"}),
            ("large", {"env.force": "large"}),
        ):
            r = dict(row(condition, attempt, 100, 90, 110), **env)
            cell(r["hash"], {"source": train})
            rows.append(r)
    assert outside_of(tmp_path, rows) == {
        "generalist a": {"noise 0.15", "wind 15", "large"},
        "generalist b": {"failure 0.3", "noise 0.15", "wind 15", "large"},
    }
    text = "\n".join(section(rows, tmp_path))
    assert "mean over the 1 conditions inside every attempt's training mixture" in text
    assert "| failure 0.3 | 100.0 [90.0, 110.0] | 100.0 [90.0, 110.0]+ |" in text
    assert "| generalist a | 128-128 | 1-step | 0.99 | observation | none | 1,000 |" in text
    assert (
        "| generalist b | 128-128 | 1-step | 0.99 | observation, with its change since the last "
        "step and the last action | 50 controller episodes (12,345 transitions, mean 187.1), 0.25 "
        "of each minibatch | 1,000 |"
    ) in text


def test_the_generalist_figure_draws_the_attempt_the_report_picks():
    import csv
    from pathlib import Path

    from jaxlander.sweep.config import load_sweep

    root = Path(__file__).resolve().parents[2]
    with (root / "results" / "robust" / "summary.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    figure = next(
        f
        for f in load_sweep(root / "sweeps" / "robust.toml").figures
        if f["name"] == "fig-generalist"
    )
    drawn = [v for v in figure["where"]["variant"] if v.startswith("generalist")]
    assert drawn == [chosen(rows, outside_of(root / "results" / "robust", rows))]


def test_a_generalist_acting_on_the_filtered_belief_says_what_the_filter_is_told():
    filtered = [
        dict(r, **{"agent.policy": "filter"}) for r in ROWS if r["variant"] == "generalist 256"
    ]
    plain = [dict(r, **{"agent.policy": "greedy"}) for r in ROWS]
    text = "\n".join(section(plain))
    assert "Kalman-filtered" not in text
    renamed = [dict(r, variant="generalist 256, filtered") for r in filtered]
    text = "\n".join(section(plain + renamed))
    assert "**generalist 256, filtered**" not in text  # a tie: the first attempt stays chosen
    bumped = [dict(r, mean=str(float(r["mean"]) + 1)) for r in renamed]
    text = "\n".join(section(plain + bumped))
    assert (
        "**generalist 256, filtered**" in text
        and "the filter told each condition's noise sd" in text
    )
