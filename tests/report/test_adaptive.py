"""REPORT.md's condition-aware generalist section: one row per condition beside the generalist,
the oracle, the best specialist and the controller, then issue 36's targets with the oracle's
figure beside each."""

from jaxlander.report.adaptive import section, targets
from jaxlander.sweep.results import Row


def row(condition, variant, mean, seeds="3;4;5;6;7;8"):
    return Row.parse(
        {
            "condition": condition,
            "condition_id": condition.replace(" ", "-"),
            "variant": f"the {variant}",
            "variant_id": variant,
            "mean": str(mean),
            "ci_low": str(mean - 10),
            "ci_high": str(mean + 10),
            "seeds": seeds,
            "hash": f"{condition}-{variant}",
        }
    )


ROWS = [
    row("clean", "adaptive", 210),
    row("clean", "generalist", 205),
    row("clean", "oracle", 220, "0;1;2"),
    row("clean", "vanilla", 230, "0;1;2"),
    row("clean", "retrained", 225, "0;1;2"),
    row("clean", "controller", 240),
    row("large", "adaptive", 90),
    row("large", "generalist", 70),
    row("large", "oracle", 95, "0;1;2"),
    row("large", "controller", 100),
    row("medium", "adaptive", 175),
    row("medium", "oracle", 160, "0;1;2"),
    row("wind 15", "adaptive", 120),
    row("wind 15", "vanilla-3-8", 110),
    row("wind 15", "oracle", 100, "0;1;2"),
]


def test_the_targets_of_issue_36_with_the_oracles_figure():
    got = {t: (ok, mine, theirs) for t, ok, mine, theirs in targets(ROWS)}
    assert got == {
        ">= 200 under clean": (True, "210.0", "220.0"),
        ">= 170 under medium": (True, "175.0", "160.0"),
        ">= the controller under large (100.0)": (False, "90.0", "95.0"),
        ">= the DQN trained clean under wind 15, outside the mixture (110.0)": (
            True,
            "120.0",
            "100.0",
        ),
    }


def test_the_table_names_each_rival_by_its_column():
    lines = section(ROWS)
    clean = next(line for line in lines if line.startswith("| clean |"))
    assert clean == (
        "| clean | 210.0 [200.0, 220.0] | 205.0 [195.0, 215.0] | 220.0 [210.0, 230.0] | "
        "230.0 [220.0, 240.0] | 240.0 [230.0, 250.0] |"
    )
    assert "It meets 3 of its 4 targets" in "\n".join(lines)
    assert "seeds 3, 4, 5, 6, 7, 8" in lines[0] and "oracle on seeds 0, 1, 2" in lines[0]


def test_no_section_without_the_condition_aware_rows():
    assert section([r for r in ROWS if r["variant_id"] != "adaptive"]) == []
