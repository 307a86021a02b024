"""Why a paper claim did not reproduce, measured from the cells' own files (REPORT.md).

Each function reads what the sweeps already wrote (summary rows, a cell's evals.csv) and says
what the numbers show; none guesses. A reason that needs a sweep not run yet says so.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from jaxlander.report.measures import divergence, score
from jaxlander.sweep.results import seed_column

TIME_LIMIT = 1000  # LunarLander-v3's TimeLimit: an episode this long hovered until cut off


def greedy_lengths(folder: Path, row: dict | None) -> tuple[float, float] | None:
    """(mean greedy episode length, share cut off by the time limit) of a cell, from its
    evals.csv."""
    if row is None:
        return None
    path = folder / "cells" / row["hash"] / "evals.csv"
    if not path.is_file():
        return None
    with path.open(newline="") as f:
        lengths = [int(r["length"]) for r in csv.DictReader(f)]
    if not lengths:
        return None
    return sum(lengths) / len(lengths), sum(n >= TIME_LIMIT for n in lengths) / len(lengths)


def _lengths_text(folder: Path, row: dict | None, what: str) -> str:
    got = greedy_lengths(folder, row)
    if got is None:
        return ""
    mean_len, cut = got
    return (
        f"{what}: greedy episodes last {mean_len:.0f} steps on average, {cut:.0%} cut off at "
        f"{TIME_LIMIT}"
    )


def table_facts(sweep, row, variant_row) -> str:
    """What the faithful table's cells show beside its training measure: its greedy score and
    episode lengths (the authors' own greedy evaluation gave 161), and the labelled gamma 0.99
    variant beside it."""
    if row is None:
        return "the faithful 5x4y cell has not run"
    parts = [
        f"its greedy score is {row.mean:.1f} (the authors' own greedy evaluation gave 161)",
        _lengths_text(sweep.folder, row, "faithful gamma 0.95"),
    ]
    if variant_row is not None:
        parts.append(
            "the same scheme with gamma 0.99 (labelled variant) scores "
            f"{variant_row.mean:.1f} "
            + _lengths_text(sweep.folder, variant_row, "with").removeprefix("with: ")
        )
    return "; ".join(p for p in parts if p)


def ranking(named_rows: dict[str, dict | None], leader: str) -> str:
    """Whether the CIs separate the leader from the rest: a ranking three seeds cannot resolve."""
    rows = {k: r for k, r in named_rows.items() if r is not None and r.ci_low is not None}
    if leader not in rows:
        return "not run"
    best = max(rows, key=lambda k: rows[k].mean)
    if best == leader:
        return ""
    lead, top = rows[leader], rows[best]
    overlap = lead.ci_high >= top.ci_low
    return (
        f"{best} leads {leader} by {top.mean - lead.mean:.1f} points; the 95% "
        f"CIs {'overlap' if overlap else 'do not overlap'} ({leader} [{lead.ci_low:.1f}, "
        f"{lead.ci_high:.1f}], {best} [{top.ci_low:.1f}, "
        f"{top.ci_high:.1f}]), "
        + ("so 3 seeds do not resolve the ranking" if overlap else "a measured difference")
    )


def ablation(sweep) -> str:
    """One line per changed setting of the sarsa-ablation sweep, 5x4y beside 7x5y."""
    if sweep is None:
        return "the ablation (`python -m jaxlander.sweep sarsa-ablation`) has not run yet"
    changes = dict((r.get("change_id", ""), r.get("change", "")) for r in sweep.rows)
    parts = []
    for change, label in changes.items():
        a = sweep.find(change_id=change, sarsa__scheme="5x4y")
        b = sweep.find(change_id=change, sarsa__scheme="7x5y")
        if a and b:
            parts.append(f"{label}: 5x4y {a.mean:.1f} vs 7x5y {b.mean:.1f}")
    return (
        "ablation (sweep sarsa-ablation): " + "; ".join(parts)
        if parts
        else "the ablation has no finished pairs yet"
    )


def failure_cost(
    clean_folder: Path, clean_row, failure_folder: Path, failure_row, variant_row=None
) -> str:
    """What engine failure does to the faithful table: greedy episode lengths clean vs failing, and
    the labelled gamma 0.99 variant under the same failure when it ran."""
    parts = [
        _lengths_text(clean_folder, clean_row, "clean"),
        _lengths_text(failure_folder, failure_row, "failure 0.2"),
    ]
    if variant_row is not None:
        parts.append(
            f"the gamma 0.99 variant's table scores {variant_row.mean:.1f} under the same failure"
        )
    return "; ".join(p for p in parts if p) or "no evals.csv to measure"


def _half_width(row: dict) -> float | None:
    return (row.ci_high - row.ci_low) / 2 if row.ci_low is not None else None


def noise_order(sd: str, clean_row, agents: dict[str, dict | None]) -> str:
    """Why the noisy-x ordering (belief > vanilla > retrained) missed: what the noise costs the
    clean table, what each belief agent gains over vanilla, and whether those gains exceed the
    seed spread. `agents` maps a name to its summary row, "vanilla" and "retrained" among them."""
    vanilla = agents.get("vanilla")
    if vanilla is None:
        return "the vanilla evaluation has not run"
    v = vanilla.mean
    parts = []
    if clean_row is not None:
        parts.append(
            f"noise sd {sd} costs the clean table {clean_row.mean - v:.1f} "
            f"({clean_row.mean:.1f} clean, {v:.1f} vanilla)"
        )
    beliefs = {
        k: r for k, r in agents.items() if r is not None and k not in ("vanilla", "retrained")
    }
    if beliefs:
        parts.append(
            "over vanilla: " + ", ".join(f"{k} {r.mean - v:+.1f}" for k, r in beliefs.items())
        )
        biggest = max(abs(r.mean - v) for r in beliefs.values())
        widths = [
            w for w in (_half_width(r) for r in (vanilla, *beliefs.values())) if w is not None
        ]
        if widths:
            parts.append(
                f"the largest of these ({biggest:.1f}) is "
                + ("smaller" if biggest < min(widths) else "not smaller")
                + " than every 95% CI half-width "
                + f"(from {min(widths):.1f} to {max(widths):.1f}), so "
                + (
                    "3 seeds do not resolve the belief agents from vanilla"
                    if biggest < min(widths)
                    else "at least one gap is a measured difference"
                )
            )
    retrained = agents.get("retrained")
    if retrained is not None:
        parts.append(
            f"retrained scores {retrained.mean:.1f}, {v - retrained.mean:.1f} below vanilla"
        )
    return "; ".join(parts)


def target_network_ablation(ablation) -> str:
    """What a target network alone does to the paper's DQN at 128 units (sweep dqn-ablation)."""
    if ablation is None:
        return (
            "the target-network ablation (`python -m jaxlander.sweep dqn-ablation`) has not run yet"
        )
    faithful = ablation.find(change_id="faithful")
    target = ablation.find(change_id="target-network")
    if target is None:
        return "the target-network cell of sweep dqn-ablation has not run yet"
    every = target.get("dqn.target_update", "?")
    return (
        "ablation (sweep dqn-ablation, 128 units): the paper's DQN with only a target network "
        f"added (copied every {every} gradient steps) scores {score(target)} greedy, against "
        f"{score(faithful)} without; {divergence(ablation, target)}"
    )


def stopped_on_solving(sweep, row, window: int = 100) -> str:
    """Why a run that stops once a greedy evaluation reaches 200 has a low training mean: where
    it stopped, what its last `window` training episodes averaged, and its saved agent's greedy
    score."""
    returns, steps = seed_column(sweep, row), seed_column(sweep, row, "env_steps")
    if not returns or not steps:
        return ""
    episodes = np.mean([len(r) for r in returns.values()])
    at_end = np.mean([float(r[-window:].mean()) for r in returns.values()])
    return (
        f"it stops once a greedy evaluation reaches 200: after {episodes:,.0f} training episodes "
        f"({np.mean([float(v[-1]) for v in steps.values()]):,.0f} env steps) per seed on average, "
        f"when its last {window} training episodes (epsilon-greedy, as trained) average "
        f"{at_end:.1f}; the saved agent's greedy score is {score(row)}"
    )
