"""REPORT.md's section on the condition-aware generalist (issue 36's rows of sweep robust): the
generalist DQN that reads the episode's condition, estimated online, beside the generalist that
does not, the oracle bound (the true condition as its input), the best specialist and
gymnasium's controller; then its targets, with the oracle's figure beside each.

Reads sweep robust's summary rows by their grid ids: ADAPTIVE, ORACLE, the generalist section's
GENERALIST, CONTROLLER and specialists, and CLEAN_SAME_SEEDS (the fast DQN 128 trained clean,
on the adaptive generalist's seeds: the yardstick outside the mixture).
"""

from __future__ import annotations

from jaxlander.report.generalist import (
    CONTROLLER,
    GENERALIST,
    SPECIALISTS,
    Score,
    _by_condition,
    _seeds,
)
from jaxlander.sweep.results import Row

ADAPTIVE = "adaptive"
ORACLE = "oracle"
CLEAN_SAME_SEEDS = "vanilla-3-8"
SEARCH = "adaptive/README.md"  # the attempts, relative to REPORT.md
AT_LEAST_200 = (
    "clean",
    "noise-0.05",
    "noise-0.1",
    "failure-0.2",
    "regular_00",
    "regular_01",
    "regular_10",
    "regular_11",
    "combined",
)
OUTSIDE = ("wind-15", "noise-0.15", "failure-0.3")  # outside the training mixture


def _mean(by_variant: dict[str, Row], variant: str) -> float | None:
    row = by_variant.get(variant)
    return None if row is None else row.mean


def _text(value: float | None) -> str:
    return "" if value is None else f"{value:.1f}"


def targets(rows: list[Row]) -> list[tuple[str, bool, str, str]]:
    """(target, met?, the adaptive generalist's figure, the oracle's) for each target issue 36
    set: >= 200 in the conditions of AT_LEAST_200, >= 170 under medium, at least the controller
    under large, and at least the agent trained clean (same seeds) outside the mixture."""
    table = _by_condition(rows)
    out = []

    def add(condition: str, what: str, floor_of) -> None:
        by_variant = table.get(condition, {})
        mine, theirs = _mean(by_variant, ADAPTIVE), _mean(by_variant, ORACLE)
        floor = floor_of(by_variant)
        if mine is None or floor is None:
            return
        label = by_variant[ADAPTIVE]["condition"]
        out.append(
            (what.format(label=label, floor=floor), mine >= floor, _text(mine), _text(theirs))
        )

    for c in AT_LEAST_200:
        add(c, ">= 200 under {label}", lambda _: 200.0)
    add("medium", ">= 170 under {label}", lambda _: 170.0)
    add("large", ">= the controller under {label} ({floor:.1f})", lambda v: _mean(v, CONTROLLER))
    for c in OUTSIDE:
        add(
            c,
            ">= the DQN trained clean under {label}, outside the mixture ({floor:.1f})",
            lambda v: _mean(v, CLEAN_SAME_SEEDS),
        )
    return out


def section(rows: list[Row]) -> list[str]:
    """The Markdown lines of the section (nothing when sweep robust has no ADAPTIVE rows)."""
    if not any(r["variant_id"] == ADAPTIVE for r in rows):
        return []
    table = _by_condition(rows)
    lines = [
        "The condition-aware generalist is the generalist above, trained again with one input "
        "added: running statistics of the episode so far (the velocity changes after each kind "
        "of action, in free flight; `jaxlander/agents/condition_input.py`), from which it reads "
        "the engine failure and the force it cannot observe. The oracle gets the episode's true "
        "condition instead (noise sd, failure probability, the force's mean and sd): a bound on "
        "what the information buys this learner, not an agent to ship. Both were compared with "
        f"the generalist on training seeds 0-2 ([the attempts]({SEARCH})); the condition-aware "
        f"one is reported on seeds {_seeds(rows, ADAPTIVE)}, the oracle on seeds "
        f"{_seeds(rows, ORACLE)}. Greedy, 100 held-out episodes per seed, mean over seeds "
        "[95% CI].",
        "",
        "| condition | condition-aware | generalist | oracle (seeds 0-2) | best specialist | "
        "controller |",
        "|---|---|---|---|---|---|",
    ]
    for by_variant in table.values():
        if ADAPTIVE not in by_variant:
            continue
        cells = [
            Score.of(by_variant[v]).text() if v in by_variant else ""
            for v in (ADAPTIVE, GENERALIST, ORACLE)
        ]
        rivals = [by_variant[v] for v in SPECIALISTS if v in by_variant]
        best = max(rivals, key=lambda r: r.mean) if rivals else None
        cells.append(Score.of(best).text() if best is not None else "")
        cells.append(Score.of(by_variant[CONTROLLER]).text() if CONTROLLER in by_variant else "")
        lines.append(f"| {by_variant[ADAPTIVE]['condition']} | " + " | ".join(cells) + " |")
    judged = targets(rows)
    lines += [
        "",
        f"It meets {sum(ok for _, ok, _, _ in judged)} of its {len(judged)} targets (the "
        "oracle's figure beside each: where it misses too, the target measures the learner, "
        "not the missing information):",
        "",
        "| target | met | condition-aware | oracle |",
        "|---|---|---|---|",
        *(
            f"| {t} | {'yes' if ok else '**no**'} | {mine} | {theirs} |"
            for t, ok, mine, theirs in judged
        ),
    ]
    return lines
