"""REPORT.md's section on sweep robust: the generalist DQN against the best specialist per
condition.

Reads sweep robust's summary rows (one per condition x variant: the generalist attempts, the DQN
trained clean, the DQN retrained in the condition) and says, per condition, whether the chosen
generalist wins, lies inside the best specialist's 95% CI, or loses, and by how much; then the
issue's targets, each met or not with the measured figure; then every attempt.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

SPECIALISTS = {"vanilla": "trained clean", "retrained": "retrained in the condition"}
GENERALIST_PREFIX = "generalist"
OUTSIDE = "(never trained on)"  # the conditions outside the training mixture say so in their label
# The targets: at least this greedy mean in these conditions.
FLOORS = {
    **{
        c: 200.0
        for c in (
            "clean",
            "noise 0.05",
            "noise 0.1",
            "failure 0.2",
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
    def of(cls, row: dict) -> Score:
        return cls(
            float(row["mean"]), float(row["ci_low"] or "nan"), float(row["ci_high"] or "nan")
        )

    def text(self) -> str:
        return f"{self.mean:.1f} [{self.low:.1f}, {self.high:.1f}]"


@dataclass(frozen=True)
class Versus:
    """One condition: the generalist beside the best specialist evaluated there."""

    condition: str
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


def _by_condition(rows: list[dict]) -> dict[str, dict[str, dict]]:
    table: dict[str, dict[str, dict]] = {}
    for r in rows:
        table.setdefault(r["condition"], {})[r["variant"]] = r
    return table


def attempts(rows: list[dict]) -> list[str]:
    """The generalist variants, in the sweep's order."""
    return list(
        dict.fromkeys(r["variant"] for r in rows if r["variant"].startswith(GENERALIST_PREFIX))
    )


def chosen(rows: list[dict]) -> str | None:
    """The attempt with the highest mean over the conditions inside the training mixture."""
    table = _by_condition(rows)
    inside = [c for c in table if OUTSIDE not in c]

    def mean_inside(variant):
        means = [float(table[c][variant]["mean"]) for c in inside if variant in table[c]]
        return sum(means) / len(means) if means else float("-inf")

    return max(attempts(rows), key=mean_inside, default=None)


def versus(rows: list[dict], generalist: str) -> list[Versus]:
    out = []
    for condition, by_variant in _by_condition(rows).items():
        rivals = {v: Score.of(r) for v, r in by_variant.items() if v in SPECIALISTS}
        if generalist not in by_variant or not rivals:
            continue
        best = max(rivals, key=lambda v: rivals[v].mean)
        out.append(Versus(condition, Score.of(by_variant[generalist]), best, rivals[best]))
    return out


def targets(rows: list[dict], generalist: str) -> list[tuple[str, bool, str]]:
    """(target, met?, the measured figure) for each of the issue's targets."""
    table = _by_condition(rows)
    mean = {c: float(v[generalist]["mean"]) for c, v in table.items() if generalist in v}
    out = []
    for condition, floor in FLOORS.items():
        if condition in mean:
            out.append(
                (
                    f">= {floor:.0f} under {condition}",
                    mean[condition] >= floor,
                    f"{mean[condition]:.1f}",
                )
            )
    lost = [v for v in versus(rows, generalist) if v.verdict == "loses"]
    out.append(
        (
            "at least the best specialist's mean, or inside its 95% CI, in every condition",
            not lost,
            "lost in " + ", ".join(f"{v.condition} ({v.margin:+.1f})" for v in lost)
            if lost
            else "every condition",
        )
    )
    for condition in (
        c for c in table if OUTSIDE in c and generalist in table[c] and "vanilla" in table[c]
    ):
        clean = float(table[condition]["vanilla"]["mean"])
        out.append(
            (
                f"above the agent trained clean under {condition}",
                mean[condition] > clean,
                f"{mean[condition]:.1f} against {clean:.1f}",
            )
        )
    return out


def training(folder: Path, rows: list[dict], attempt: str) -> dict | None:
    """The train cell behind an attempt (the source of its evaluate cells): its cell.json."""
    row = next((r for r in rows if r["variant"] == attempt), None)
    try:
        evaluated = json.loads(
            (folder / "cells" / row["hash"] / "cell.json").read_text(encoding="utf-8")
        )
        source = evaluated["settings"]["source"]
        return json.loads((folder / "cells" / source / "cell.json").read_text(encoding="utf-8"))
    except (TypeError, OSError, ValueError, KeyError):
        return None


def _acts_on(rows: list[dict], attempt: str) -> str:
    """What the attempt's agent acts on: the observation, or the Kalman-filtered belief of x
    (the evaluate cells' agent.policy "filter", for the condition's noise sd)."""
    policy = next((r.get("agent.policy") for r in rows if r["variant"] == attempt), None)
    return "filtered belief of x" if policy == "filter" else "observation"


def training_rows(folder: Path, rows: list[dict]) -> list[str]:
    """One line per attempt: its width, budget, the mixture it trained over, its cost."""
    from jaxlander.env.mixture import ConditionMixture

    lines = [
        "| attempt | hidden | TD target | acts on | env steps per seed | episodes per seed | "
        "train wall time (s, all seeds) | training mixture | train cell |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for attempt in attempts(rows):
        cell = training(folder, rows, attempt)
        if cell is None:
            lines.append(f"| {attempt} | not run | | | | | | | |")
            continue
        config, env = cell["settings"]["config"], cell["settings"]["env"]
        episodes = "-".join(
            str(n)
            for n in sorted(
                {min(cell["train_episodes_per_seed"]), max(cell["train_episodes_per_seed"])}
            )
        )
        lines.append(
            f"| {attempt} | {'-'.join(map(str, config['hidden']))} | "
            f"{config.get('n_step', 1)}-step | {_acts_on(rows, attempt)} | "
            f"{config['total_steps']:,} | {episodes} | {cell['train_wall_time_s']:.0f} | "
            f"{ConditionMixture.build(list(env['mixture'])).describe()} | `{cell['hash']}` |"
        )
    return lines


def _filter_note(rows: list[dict], generalist: str) -> str:
    """A sentence for a generalist that acts on the filtered belief: what the filter is told."""
    if _acts_on(rows, generalist) == "observation":
        return ""
    return (
        " It acts on the Kalman-filtered belief of x, the filter told each condition's noise sd "
        "(as the paper's POMDP agent is told 0.05; with no noise x passes through unchanged), so "
        "it is not blind to the condition's noise level; its train cell and its agents are those "
        "of the attempt without the filter, whose row is beside it."
    )


def section(rows: list[dict], folder: Path | None = None) -> list[str]:
    """The Markdown lines of REPORT.md's generalist section (nothing when sweep robust has no
    rows)."""
    generalist = chosen(rows)
    if generalist is None:
        return []
    table = _by_condition(rows)
    lines = [
        "The generalist is the attempt with the highest mean over the conditions inside its "
        f"training mixture: **{generalist}**. Each condition's best specialist is the better of "
        "the fast DQN 128 trained clean and the one retrained in that condition (sweeps forces, "
        "noise, failure, combined and hidden, and robust itself for the three conditions outside "
        "the mixture, which only that specialist trained in). Greedy, 100 held-out episodes per "
        f"seed, mean over seeds [95% CI].{_filter_note(rows, generalist)}",
        "",
        "| condition | generalist | best specialist | margin | verdict |",
        "|---|---|---|---|---|",
    ]
    for v in versus(rows, generalist):
        lines.append(
            f"| {v.condition} | {v.generalist.text()} | {SPECIALISTS[v.specialist]}: "
            f"{v.best.text()} | {v.margin:+.1f} | {v.verdict} |"
        )
    lines += ["", "| target | met | measured |", "|---|---|---|"]
    lines += [
        f"| {t} | {'yes' if ok else '**no**'} | {fig} |" for t, ok, fig in targets(rows, generalist)
    ]
    names = attempts(rows)
    if folder is not None:
        lines += [
            "",
            "The attempts' training (one cell each, every seed at once in one process; wall times "
            "on this project's 2-core machine while 1-5 other jobs shared it, so pessimistic; "
            "results/robust/README.md says what ran beside each):",
            "",
            *training_rows(folder, rows),
        ]
    lines += [
        "",
        "Every attempt (greedy mean over seeds per condition):",
        "",
        "| condition | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
    ]
    for condition, by_variant in table.items():
        cells = [Score.of(by_variant[n]).text() if n in by_variant else "not run" for n in names]
        lines.append(f"| {condition} | " + " | ".join(cells) + " |")
    return lines
