"""REPORT.md's section on sweep robust: the generalist DQN against the best specialist per
condition.

Reads sweep robust's summary rows (one per condition x variant: the generalist attempts, the DQN
trained clean, the DQN retrained in the condition) and says, per condition, whether the chosen
generalist wins, lies inside the best specialist's 95% CI, or loses, and by how much; then the
issue's targets, each met or not with the measured figure; then every attempt.

Which conditions lie outside an attempt's training mixture is read from its train cell (the
mixture's `covers`), not from the condition's label: attempts differ in what they trained on.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from jaxlander.env.mixture import NO_FORCE, Condition, ConditionMixture

SPECIALISTS = {"vanilla": "trained clean", "retrained": "retrained in the condition"}
GENERALIST_PREFIX = "generalist"
Outside = dict[str, set[str]]  # per attempt, the conditions its training mixture cannot draw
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


def _evaluated(row: dict) -> Condition | None:
    """The condition a row evaluates in, or None where no mixture can draw it (wind)."""
    if float(row.get("env.wind") or 0) > 0:
        return None
    return Condition(
        noise=float(row.get("env.noise") or 0),
        failure=float(row.get("env.failure") or 0),
        force=row.get("env.force") or NO_FORCE,
    )


def outside_of(folder: Path, rows: list[dict]) -> Outside:
    """Per attempt, the conditions outside the mixture its train cell trained over."""
    out = {}
    for attempt in attempts(rows):
        cell = training(folder, rows, attempt)
        if cell is None:
            continue
        mixture = ConditionMixture.build(list(cell["settings"]["env"]["mixture"]))
        out[attempt] = {
            r["condition"]
            for r in rows
            if r["variant"] == attempt and ((c := _evaluated(r)) is None or not mixture.covers(c))
        }
    return out


def _common(rows: list[dict], outside: Outside) -> list[str]:
    """The conditions inside every attempt's mixture (the robustness matrix's), in row order."""
    beyond = set().union(*outside.values())
    return [c for c in _by_condition(rows) if c not in beyond]


def mean_inside(rows: list[dict], outside: Outside, attempt: str) -> float:
    """The attempt's mean over the conditions inside every attempt's mixture."""
    table = _by_condition(rows)
    common = _common(rows, outside)
    means = [float(table[c][attempt]["mean"]) for c in common if attempt in table[c]]
    return sum(means) / len(means) if means else float("-inf")


def chosen(rows: list[dict], outside: Outside | None = None) -> str | None:
    """The attempt that misses the fewest of the issue's targets; among those, the one with the
    highest mean over the conditions inside every attempt's mixture (the first on a tie)."""
    outside = outside or {}

    def rank(attempt):
        return (missed(rows, attempt, outside), -mean_inside(rows, outside, attempt))

    return min(attempts(rows), key=rank, default=None)


def versus(rows: list[dict], generalist: str) -> list[Versus]:
    out = []
    for condition, by_variant in _by_condition(rows).items():
        rivals = {v: Score.of(r) for v, r in by_variant.items() if v in SPECIALISTS}
        if generalist not in by_variant or not rivals:
            continue
        best = max(rivals, key=lambda v: rivals[v].mean)
        out.append(Versus(condition, Score.of(by_variant[generalist]), best, rivals[best]))
    return out


def targets(
    rows: list[dict], generalist: str, outside: Outside | None = None
) -> list[tuple[str, bool, str]]:
    """(target, met?, the measured figure) for each of the issue's targets; the last ones are
    the conditions outside the generalist's mixture (`outside`), against the agent trained
    clean."""
    beyond = (outside or {}).get(generalist, set())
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
        c for c in table if c in beyond and generalist in table[c] and "vanilla" in table[c]
    ):
        clean = float(table[condition]["vanilla"]["mean"])
        out.append(
            (
                f"above the agent trained clean under {condition} (outside the mixture)",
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


# what a history attempt acts on besides (agents/history.py), per history_change
HISTORY_NOTES = {
    "all": ", with its change since the last step and the last action",
    "velocities": ", with its velocities' change since the last step and the last action",
}


def _acts_on(rows: list[dict], attempt: str) -> str:
    """What the attempt's agent acts on: the observation, or the Kalman-filtered belief of x
    (the evaluate cells' agent.policy "filter", for the condition's noise sd)."""
    policy = next((r.get("agent.policy") for r in rows if r["variant"] == attempt), None)
    return "filtered belief of x" if policy == "filter" else "observation"


def _demonstrations(cell: dict) -> str:
    """What the attempt learnt from besides its own episodes (train/demonstrations.py)."""
    record = cell.get("train_extra", {}).get("demonstrations")
    if record is None:
        return "none"
    config = cell["settings"]["config"]
    forces = config.get("demo_forces")
    where = f" under {' and '.join(forces)} only" if forces else ""
    return (
        f"{record['episodes']} controller episodes{where} ({record['transitions']:,} "
        f"transitions, mean {record['mean_return']:.1f}), {config['demo_share']:g} of each "
        f"minibatch"
    )


def training_rows(folder: Path, rows: list[dict]) -> list[str]:
    """One line per attempt: its width, budget, the mixture it trained over, its cost."""
    lines = [
        "| attempt | hidden | TD target | gamma | acts on | demonstrations | env steps per seed | "
        "episodes per seed | train wall time (s, all seeds) | training mixture | train cell |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for attempt in attempts(rows):
        cell = training(folder, rows, attempt)
        if cell is None:
            lines.append(f"| {attempt} | not run | | | | | | | | | |")
            continue
        config, env = cell["settings"]["config"], cell["settings"]["env"]
        episodes = "-".join(
            str(n)
            for n in sorted(
                {min(cell["train_episodes_per_seed"]), max(cell["train_episodes_per_seed"])}
            )
        )
        lines.append(
            f"| {attempt} | {'-'.join(map(str, config['hidden']))}"
            f"{', dueling' if config.get('dueling') else ''} | "
            f"{config.get('n_step', 1)}-step | {config['gamma']} | {_acts_on(rows, attempt)}"
            f"{HISTORY_NOTES[config.get('history_change', 'all')] if config.get('history') else ''}"
            " | "
            f"{_demonstrations(cell)} | {config['total_steps']:,} | {episodes} | "
            f"{cell['train_wall_time_s']:.0f} | "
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


def missed(rows: list[dict], generalist: str, outside: Outside) -> int:
    """How many of the issue's targets the attempt misses."""
    return sum(not ok for _, ok, _ in targets(rows, generalist, outside))


def _outside_note(condition: str, attempt: str, outside: Outside) -> str:
    return " (outside its mixture)" if condition in outside.get(attempt, ()) else ""


def section(
    rows: list[dict], folder: Path | None = None, outside: Outside | None = None
) -> list[str]:
    """The Markdown lines of REPORT.md's generalist section (nothing when sweep robust has no
    rows). Without `folder` (the sweep's results folder, for the train cells) every condition
    counts as inside every mixture; `outside`, when given, is outside_of(folder, rows) read
    already."""
    if outside is None:
        outside = outside_of(folder, rows) if folder is not None else {}
    generalist = chosen(rows, outside)
    if generalist is None:
        return []
    common = _common(rows, outside)
    lines = [
        "The generalist is the attempt that misses the fewest of the issue's targets; among "
        f"those, the one with the highest mean over the {len(common)} conditions inside every "
        f"attempt's training mixture: **{generalist}**. Each condition's best specialist is the "
        "better of the fast DQN 128 trained clean and the one retrained in that condition "
        "(sweeps forces, noise, failure, combined and hidden, and robust itself for the three "
        "conditions past the robustness matrix, which only that specialist trained in). Greedy, "
        "100 held-out episodes per seed, mean over seeds [95% CI]."
        + _filter_note(rows, generalist),
        "",
        "| condition | generalist | best specialist | margin | verdict |",
        "|---|---|---|---|---|",
    ]
    for v in versus(rows, generalist):
        lines.append(
            f"| {v.condition}{_outside_note(v.condition, generalist, outside)} | "
            f"{v.generalist.text()} | {SPECIALISTS[v.specialist]}: "
            f"{v.best.text()} | {v.margin:+.1f} | {v.verdict} |"
        )
    lines += ["", "| target | met | measured |", "|---|---|---|"]
    lines += [
        f"| {t} | {'yes' if ok else '**no**'} | {fig} |"
        for t, ok, fig in targets(rows, generalist, outside)
    ]
    if folder is not None:
        lines += [
            "",
            "The attempts' training (one cell each, every seed at once in one process; wall times "
            "on this project's 2-core machine while 1-5 other jobs shared it, so pessimistic; "
            "results/robust/README.md says what ran beside each):",
            "",
            *training_rows(folder, rows),
        ]
    return lines + _attempts_table(rows, outside)


def _attempts_table(rows: list[dict], outside: Outside) -> list[str]:
    """Every attempt side by side: targets missed, the mean inside every mixture, and each
    condition's score (+ where the condition lies outside that attempt's mixture)."""
    names = attempts(rows)
    lines = [
        "",
        "Every attempt: targets missed, the mean over the conditions inside every mixture, and "
        "the greedy mean over seeds per condition (+ marks a condition outside that attempt's "
        "mixture):",
        "",
        "| condition | " + " | ".join(names) + " |",
        "|---|" + "---|" * len(names),
        "| targets missed | " + " | ".join(str(missed(rows, n, outside)) for n in names) + " |",
        "| mean inside every mixture | "
        + " | ".join(f"{mean_inside(rows, outside, n):.1f}" for n in names)
        + " |",
    ]
    for condition, by_variant in _by_condition(rows).items():
        cells = [
            Score.of(by_variant[n]).text() + ("+" if condition in outside.get(n, ()) else "")
            if n in by_variant
            else "not run"
            for n in names
        ]
        lines.append(f"| {condition} | " + " | ".join(cells) + " |")
    return lines
