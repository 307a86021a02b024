"""REPORT.md's section on sweep robust: the generalist DQN beside the best specialist and
gymnasium's controller in each condition, then the targets it was set, met or not.

Reads sweep robust's summary rows (one per condition x variant: the generalist, the DQN trained
clean, the DQN retrained in the condition, the controller), found by the grid's ids
(`condition_id`, `variant_id`), shown by their labels. Which conditions lie outside the
generalist's training mixture is read from its train cell (the mixture's `covers`).
"""

from __future__ import annotations

import csv
import json
from dataclasses import dataclass
from pathlib import Path

from jaxlander.env.mixture import NO_FORCE, Condition, ConditionMixture
from jaxlander.sweep.results import Row

GENERALIST = "generalist"
CONTROLLER = "controller"
SPECIALISTS = {"vanilla": "trained clean", "retrained": "retrained in the condition"}
SEARCH = "robust/README.md"  # the search that chose the generalist, relative to REPORT.md
ATTEMPTS = Path("search") / "attempts.csv"  # its frozen rows, in sweep robust's folder
CHOSEN_ON = "0 1 2"  # the training seeds every attempt was compared on
# The targets the generalist was set: at least this greedy mean in these conditions.
FLOORS = {
    **{
        c: 200.0
        for c in (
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
    },
    "medium": 170.0,
    "large": 110.0,
}


@dataclass(frozen=True)
class Score:
    mean: float
    low: float
    high: float

    @classmethod
    def of(cls, row: Row) -> Score:
        return cls(
            row.mean,
            row.ci_low if row.ci_low is not None else float("nan"),
            row.ci_high if row.ci_high is not None else float("nan"),
        )

    def text(self) -> str:
        return f"{self.mean:.1f} [{self.low:.1f}, {self.high:.1f}]"


@dataclass(frozen=True)
class Versus:
    """One condition: the generalist beside the best specialist evaluated there."""

    condition: str  # its id
    label: str  # what the report shows
    generalist: Score
    specialist: str  # its variant
    best: Score

    @property
    def margin(self) -> float:
        return self.generalist.mean - self.best.mean

    @property
    def verdict(self) -> str:
        if self.margin >= 0:
            return "wins"
        return "inside the specialist's CI" if self.generalist.mean >= self.best.low else "loses"


def _by_condition(rows: list[Row]) -> dict[str, dict[str, Row]]:
    table: dict[str, dict[str, Row]] = {}
    for r in rows:
        table.setdefault(r["condition_id"], {})[r["variant_id"]] = r
    return table


def _evaluated(row: Row) -> Condition | None:
    """The condition a row evaluates in, or None where no mixture can draw it (wind)."""
    if float(row.get("env.wind") or 0) > 0:
        return None
    return Condition(
        noise=float(row.get("env.noise") or 0),
        failure=float(row.get("env.failure") or 0),
        force=row.get("env.force") or NO_FORCE,
    )


def training(folder: Path, rows: list[Row]) -> dict | None:
    """The generalist's train cell (the source of its evaluate cells): its cell.json."""
    row = next((r for r in rows if r["variant_id"] == GENERALIST), None)
    try:
        evaluated = json.loads(
            (folder / "cells" / row["hash"] / "cell.json").read_text(encoding="utf-8")
        )
        source = evaluated["settings"]["source"]
        return json.loads((folder / "cells" / source / "cell.json").read_text(encoding="utf-8"))
    except (TypeError, OSError, ValueError, KeyError):
        return None


def outside_of(folder: Path, rows: list[Row]) -> set[str]:
    """The conditions outside the mixture the generalist's train cell trained over."""
    cell = training(folder, rows)
    if cell is None:
        return set()
    mixture = ConditionMixture.build(list(cell["settings"]["env"]["mixture"]))
    return {
        r["condition_id"]
        for r in rows
        if r["variant_id"] == GENERALIST and ((c := _evaluated(r)) is None or not mixture.covers(c))
    }


def versus(rows: list[Row]) -> list[Versus]:
    out = []
    for condition, by_variant in _by_condition(rows).items():
        rivals = {v: Score.of(r) for v, r in by_variant.items() if v in SPECIALISTS}
        if GENERALIST not in by_variant or not rivals:
            continue
        best = max(rivals, key=lambda v: rivals[v].mean)
        label = by_variant[GENERALIST]["condition"]
        out.append(Versus(condition, label, Score.of(by_variant[GENERALIST]), best, rivals[best]))
    return out


def targets(rows: list[Row], outside: set[str] = frozenset()) -> list[tuple[str, bool, str]]:
    """(target, met?, the measured figure) for each target: the floors, the best specialist in
    every condition, and above the agent trained clean where the condition lies outside the
    generalist's mixture (`outside`)."""
    table = _by_condition(rows)
    mean = {c: v[GENERALIST].mean for c, v in table.items() if GENERALIST in v}
    label = {c: v[GENERALIST]["condition"] for c, v in table.items() if GENERALIST in v}
    out = [
        (f">= {floor:.0f} under {label[c]}", mean[c] >= floor, f"{mean[c]:.1f}")
        for c, floor in FLOORS.items()
        if c in mean
    ]
    lost = [v for v in versus(rows) if v.verdict == "loses"]
    out.append(
        (
            "at least the best specialist's mean, or inside its 95% CI, in every condition",
            not lost,
            "lost in " + ", ".join(f"{v.label} ({v.margin:+.1f})" for v in lost)
            if lost
            else "every condition",
        )
    )
    for c in (c for c in table if c in outside and c in mean and "vanilla" in table[c]):
        clean = table[c]["vanilla"].mean
        out.append(
            (
                f"above the agent trained clean under {label[c]} (outside the mixture)",
                mean[c] > clean,
                f"{mean[c]:.1f} against {clean:.1f}",
            )
        )
    return out


def _seeds(rows: list[Row], variant: str) -> str:
    seeds = next((r["seeds"] for r in rows if r["variant_id"] == variant), "")
    return seeds.replace(";", ", ")


def _attempts(folder: Path | None) -> str:
    """How many attempts the search trained, from its frozen rows."""
    try:
        with (folder / ATTEMPTS).open(newline="") as f:
            cells = {r["train_cell"] for r in csv.DictReader(f) if r["seeds"] == CHOSEN_ON}
        return f"{len(cells)} attempts"
    except (TypeError, OSError, KeyError):
        return "the attempts"


def _about(rows: list[Row], cell: dict | None, folder: Path | None) -> str:
    """What the generalist is and how it was chosen, from its train cell."""
    trained = "a mixture of conditions"
    if cell is not None:
        config = cell["settings"]["config"]
        mixture = ConditionMixture.build(list(cell["settings"]["env"]["mixture"]))
        trained = (
            f"{config['total_steps']:,} env steps per seed over a {mixture.describe()}, "
            f"{'-'.join(map(str, config['hidden']))} units"
        )
    return (
        f"The generalist: one fast DQN trained for {trained}, acting on the Kalman-filtered x "
        f"(the filter told each condition's noise sd). It was chosen among {_attempts(folder)} "
        "on training seeds 0-2, as the one missing the fewest targets "
        f"([the search]({SEARCH})); it is reported here on seeds {_seeds(rows, GENERALIST)}, "
        "which played no part in the choice. The best specialist is the better of the fast DQN "
        f"128 trained clean and the one retrained in the condition (seeds "
        f"{_seeds(rows, 'vanilla')}: never chosen between); gymnasium's hand-written controller "
        f"plays seeds {_seeds(rows, CONTROLLER)}'s held-out episodes, as the generalist does. "
        "Greedy, 100 held-out episodes per seed, mean over seeds [95% CI]."
    )


def section(rows: list[Row], folder: Path | None = None) -> list[str]:
    """The Markdown lines of REPORT.md's generalist section (nothing when sweep robust has no
    generalist rows). Without `folder` (the sweep's results folder, for the train cell) every
    condition counts as inside the mixture."""
    if not any(r["variant_id"] == GENERALIST for r in rows):
        return []
    outside = outside_of(folder, rows) if folder is not None else set()
    controller = {c: v[CONTROLLER] for c, v in _by_condition(rows).items() if CONTROLLER in v}
    lines = [
        _about(rows, training(folder, rows) if folder is not None else None, folder),
        "",
        "| condition | generalist | best specialist | margin | verdict | controller |",
        "|---|---|---|---|---|---|",
    ]
    for v in versus(rows):
        where = " (outside its mixture)" if v.condition in outside else ""
        theirs = Score.of(controller[v.condition]).text() if v.condition in controller else ""
        lines.append(
            f"| {v.label}{where} | {v.generalist.text()} | {SPECIALISTS[v.specialist]}: "
            f"{v.best.text()} | {v.margin:+.1f} | {v.verdict} | {theirs} |"
        )
    judged = targets(rows, outside)
    lines += [
        "",
        f"It meets {sum(ok for _, ok, _ in judged)} of its {len(judged)} targets:",
        "",
        "| target | met | measured |",
        "|---|---|---|",
        *(f"| {t} | {'yes' if ok else '**no**'} | {fig} |" for t, ok, fig in judged),
    ]
    return lines
