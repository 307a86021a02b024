"""REPORT.md's lines on a generalist attempt trained again on other seeds."""

import pytest

from jaxlander.stats import mean_ci
from jaxlander.sweep.generalist_seeds import lines, pooled, read_rows, seed_scores


def row(condition, variant, scores):
    s = mean_ci(list(scores.values()))
    return {
        "condition": condition,
        "variant": variant,
        "mean": str(s.mean),
        "ci_low": str(s.low),
        "ci_high": str(s.high),
        **{f"score_seed{k}": str(v) for k, v in scores.items()},
    }


FIRST = [
    row("clean", "generalist a", {0: 230.0, 1: 220.0, 2: 240.0}),
    row("clean", "vanilla", {0: 235.0, 1: 230.0, 2: 240.0}),
    row("large", "generalist a", {0: 120.0, 1: 110.0, 2: 130.0}),
    row("large", "vanilla", {0: 80.0, 1: 70.0, 2: 90.0}),
]
AGAIN = [
    row("clean", "generalist a", {3: 190.0, 4: 200.0, 5: 180.0}),
    row("large", "generalist a", {3: 90.0, 4: 100.0, 5: 80.0}),
]


def test_the_pooled_score_is_over_every_seed_mean_of_both_runs():
    assert seed_scores(FIRST[0]) == {0: 230.0, 1: 220.0, 2: 240.0}
    both = pooled(FIRST[0], AGAIN[0])
    expected = mean_ci([230.0, 220.0, 240.0, 190.0, 200.0, 180.0])
    assert float(both["mean"]) == pytest.approx(210.0)
    assert float(both["ci_low"]) == pytest.approx(expected.low)
    with pytest.raises(ValueError, match=r"repeats training seeds \[0\]"):
        pooled(FIRST[0], row("clean", "generalist a", {0: 1.0, 3: 2.0}))


def test_the_targets_are_judged_again_on_the_pooled_means():
    text = "\n".join(lines(FIRST, [("reseed", AGAIN)], {}))
    assert (
        "**generalist a**, trained and evaluated again on training seeds 3, 4, 5 (`reseed/`)"
        in text
    )
    assert "| large | 120.0 [95.2, 144.8] | 90.0 [65.2, 114.8] | 105.0" in text
    # on seeds 0-2 alone large (120) meets >= 110; pooled (105) it does not, clean (210) does
    assert "| >= 110 under large | **no** | 105.0 |" in text
    assert "| >= 200 under clean | yes | 210.0 |" in text
    assert lines(FIRST, [], {}) == []


def test_every_reseed_folder_is_a_column_and_all_pool(tmp_path):
    import csv

    third = [
        row("clean", "generalist a", {6: 210.0, 7: 210.0, 8: 210.0}),
        row("large", "generalist a", {6: 105.0, 7: 105.0, 8: 105.0}),
    ]
    assert read_rows(tmp_path) == []
    for name, rows in (("reseed", AGAIN), ("reseed-6-8", third)):
        (tmp_path / name).mkdir()
        with (tmp_path / name / "summary.csv").open("w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=sorted({k for r in rows for k in r}))
            w.writeheader()
            w.writerows(rows)
    sets = read_rows(tmp_path)
    assert [(name, len(s)) for name, s in sets] == [("reseed", 2), ("reseed-6-8", 2)]
    text = "\n".join(lines(FIRST, sets, {}))
    assert (
        "| condition | seeds 0, 1, 2 | seeds 3, 4, 5 | seeds 6, 7, 8 | all seeds pooled |" in text
    )
    assert "| >= 110 under large | **no** | 105.0 |" in text  # (120 + 90 + 105) / 3
    assert "| >= 200 under clean | yes | 210.0 |" in text
