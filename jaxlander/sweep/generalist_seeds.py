"""REPORT.md's lines on a generalist attempt trained again on other seeds (sweep robust with
`--seeds 3,4,5 --out results/robust/reseed`, and more sets in folders named reseed-*): per
condition, each seed set's score and all of them pooled, and the issue's targets judged on the
pooled means.

The attempts are compared (and the generalist chosen) on the first seeds alone, which every
attempt has; the pooled figures say how far that comparison can be trusted.
"""

from __future__ import annotations

import csv
from pathlib import Path

from jaxlander.stats import mean_ci
from jaxlander.sweep.generalist import Outside, Score, attempts, targets

RESEED_GLOB = "reseed*"  # folders under sweep robust's folder, one per set of training seeds
SEED_COLUMN = "score_seed"  # summary.csv's per-seed score columns: score_seed0, score_seed1, ...


def read_rows(folder: Path) -> list[tuple[str, list[dict]]]:
    """(folder name, its summary rows) of each reseed folder, in name order ([] when none has
    run)."""
    sets = []
    for path in sorted(folder.glob(f"{RESEED_GLOB}/summary.csv")):
        with path.open(newline="") as f:
            sets.append((path.parent.name, list(csv.DictReader(f))))
    return sets


def seed_scores(row: dict) -> dict[int, float]:
    """{training seed: its greedy mean} of a summary row."""
    return {
        int(k[len(SEED_COLUMN) :]): float(v)
        for k, v in row.items()
        if k.startswith(SEED_COLUMN) and v not in ("", None)
    }


def pooled(first: dict, *again: dict) -> dict:
    """`first` with its mean and CI over the per-seed means of every row's seeds (a seed in two
    rows is an error: each reseed's seeds must be new)."""
    scores: dict[int, float] = {}
    for row in (first, *again):
        mine = seed_scores(row)
        if set(mine) & set(scores):
            raise ValueError(f"the reseed repeats training seeds {sorted(set(mine) & set(scores))}")
        scores |= mine
    s = mean_ci(list(scores.values()))
    return {**first, "mean": str(s.mean), "ci_low": str(s.low), "ci_high": str(s.high)}


def _seeds(rows: list[dict]) -> str:
    seeds = sorted({s for r in rows for s in seed_scores(r)})
    return ", ".join(map(str, seeds))


def lines(rows: list[dict], sets: list[tuple[str, list[dict]]], outside: Outside) -> list[str]:
    """The Markdown lines for every attempt a reseed trained (nothing when none has run)."""
    out = []
    for attempt in (a for a in attempts(rows) if any(a in attempts(s) for _, s in sets)):
        first = {r["condition"]: r for r in rows if r["variant"] == attempt}
        trained = [(name, s) for name, s in sets if attempt in attempts(s)]
        again = [{r["condition"]: r for r in s if r["variant"] == attempt} for _, s in trained]
        both = [c for c in first if all(c in new for new in again)]
        merged = [
            pooled(r, *(new[r["condition"]] for new in again))
            if r["variant"] == attempt and r["condition"] in both
            else r
            for r in rows
        ]
        names = [_seeds([first[c] for c in both])] + [
            _seeds([new[c] for c in both]) for new in again
        ]
        where = [f"{n} (`{folder}/`)" for n, (folder, _) in zip(names[1:], trained)]
        out += [
            "",
            f"**{attempt}**, trained and evaluated again on training seeds "
            f"{'; '.join(where)}, beside seeds {names[0]}: greedy, 100 held-out episodes per "
            "seed, mean [95% CI over the seed means]. The attempts above are compared on seeds "
            f"{names[0]} alone, which every attempt has.",
            "",
            "| condition | " + " | ".join(f"seeds {n}" for n in names) + " | all seeds pooled |",
            "|---|" + "---|" * (len(names) + 1),
        ]
        pooled_by = {r["condition"]: r for r in merged if r["variant"] == attempt}
        for c in both:
            scores = [first[c], *(new[c] for new in again), pooled_by[c]]
            out.append(f"| {c} | " + " | ".join(Score.of(r).text() for r in scores) + " |")
        judged = targets(merged, attempt, outside)
        met = sum(ok for _, ok, _ in judged)
        out += [
            "",
            f"On all seeds pooled it meets {met} of the {len(judged)} targets (the specialists "
            f"it is judged against were trained on seeds {names[0]} only):",
            "",
            "| target | met | measured (all seeds pooled) |",
            "|---|---|---|",
            *(f"| {t} | {'yes' if ok else '**no**'} | {fig} |" for t, ok, fig in judged),
        ]
    return out
