"""REPORT.md's generalist section: per condition, the generalist beside the best specialist and
gymnasium's controller, then its targets."""

import json

from jaxlander.report.generalist import outside_of, section, targets, versus
from jaxlander.sweep.results import Row


def row(condition, variant, mean, low, high, seeds="3;4;5", **columns):
    """A summary row of sweep robust: its ids are the labels with spaces as dashes."""
    return Row.parse(
        {
            "condition": condition,
            "condition_id": condition.replace(" ", "-"),
            "variant": variant,
            "variant_id": variant,
            "mean": str(mean),
            "ci_low": str(low),
            "ci_high": str(high),
            "seeds": seeds,
            "hash": f"{condition}-{variant}",
            **columns,
        }
    )


ROWS = [
    row("clean", "generalist", 240, 230, 250),
    row("clean", "vanilla", 235, 225, 245, "0;1;2"),
    row("clean", "retrained", 235, 225, 245, "0;1;2"),
    row("clean", "controller", 220, 210, 230),
    row("large", "generalist", 120, 100, 140),
    row("large", "vanilla", 80, 60, 100, "0;1;2"),
    row("large", "retrained", 150, 130, 170, "0;1;2"),
    row("medium", "generalist", 171, 160, 180),
    row("medium", "vanilla", 175, 165, 185, "0;1;2"),
    row("wind 15", "generalist", 150, 120, 180),
    row("wind 15", "vanilla", 115, 90, 140, "0;1;2"),
]


def test_each_condition_names_its_best_specialist_and_the_verdict():
    got = {v.condition: (v.specialist, round(v.margin, 1), v.verdict) for v in versus(ROWS)}
    assert got == {
        "clean": ("vanilla", 5.0, "wins"),
        "large": ("retrained", -30.0, "loses"),
        "medium": ("vanilla", -4.0, "inside the specialist's CI"),
        "wind-15": ("vanilla", 35.0, "wins"),
    }


def test_the_targets_are_judged_on_the_measured_means():
    met = {t: (ok, fig) for t, ok, fig in targets(ROWS, {"wind-15"})}
    assert met[">= 200 under clean"] == (True, "240.0")
    assert met[">= 170 under medium"] == (True, "171.0")
    assert met[">= 110 under large"] == (True, "120.0")
    assert met["at least the best specialist's mean, or inside its 95% CI, in every condition"] == (
        False,
        "lost in large (-30.0)",
    )
    assert met["above the agent trained clean under wind 15 (outside the mixture)"] == (
        True,
        "150.0 against 115.0",
    )
    inside = {t for t, _, _ in targets(ROWS, set())}
    assert not any("outside" in t for t in inside)  # a condition it trained on is no such target


def test_the_section_is_one_table_with_the_controller_and_nothing_without_a_generalist():
    text = "\n".join(section(ROWS))
    assert (
        "| large | 120.0 [100.0, 140.0] | retrained in the condition: 150.0 [130.0, 170.0] | "
        "-30.0 | loses |  |" in text
    )
    assert (
        "| clean | 240.0 [230.0, 250.0] | trained clean: 235.0 [225.0, 245.0] | +5.0 | wins | "
        "220.0 [210.0, 230.0] |" in text  # the controller's column
    )
    assert "reported here on seeds 3, 4, 5" in text and "(seeds 0, 1, 2: never chosen" in text
    assert "It meets 3 of its 4 targets" in text  # no folder: wind 15 counts as inside
    assert section([row("clean", "vanilla", 1, 0, 2)]) == []


def test_what_lies_outside_the_mixture_is_read_from_its_train_cell(tmp_path):
    def cell(name, settings, **record):
        (tmp_path / "cells" / name).mkdir(parents=True)
        text = json.dumps({"settings": settings, "hash": name, **record})
        (tmp_path / "cells" / name / "cell.json").write_text(text)

    mixture = [{"noise": [0.0, 0.1], "failure": [0.0, 0.2]}]
    config = {"hidden": [128, 128], "total_steps": 1000}
    cell("train", {"env": {"mixture": mixture}, "config": config})
    rows = []
    for condition, env in (
        ("clean", {}),
        ("failure 0.3", {"env.failure": "0.3"}),
        ("wind 15", {"env.wind": "15"}),
        ("large", {"env.force": "large"}),
    ):
        for variant in ("generalist", "vanilla"):
            r = row(condition, variant, 100, 90, 110, **env)
            if variant == "generalist":
                cell(r["hash"], {"source": "train"})
            rows.append(r)
    assert outside_of(tmp_path, rows) == {"failure-0.3", "wind-15", "large"}
    (tmp_path / "search").mkdir()
    (tmp_path / "search" / "attempts.csv").write_text(
        "attempt,seeds,train_cell\na,0 1 2,h1\na filtered,0 1 2,h1\nb,0 1 2,h2\na,3 4 5,h3\n"
    )
    text = "\n".join(section(rows, tmp_path))
    assert "| failure 0.3 (outside its mixture) | 100.0 [90.0, 110.0] |" in text
    assert "1,000 env steps per seed over" in text and "128-128 units" in text
    assert "chosen among 2 attempts on training seeds 0-2" in text  # train cells, not rows


def test_renaming_a_label_changes_no_verdict_and_only_the_words_shown():
    renamed = [
        Row.parse(
            {**r.columns, "condition": r["condition"].upper(), "variant": "x " + r["variant"]}
        )
        for r in ROWS
    ]
    assert [ok for _, ok, _ in targets(renamed, {"wind-15"})] == [
        ok for _, ok, _ in targets(ROWS, {"wind-15"})
    ]
    assert [(v.condition, v.verdict, v.margin) for v in versus(renamed)] == [
        (v.condition, v.verdict, v.margin) for v in versus(ROWS)
    ]
    assert "| LARGE | 120.0" in "\n".join(section(renamed))
