"""REPORT.md's lines on a generalist attempt trained again on other seeds (sweep robust with
`--seeds 3,4,5 --out results/robust/reseed`): per condition, the first seeds' score, the new
seeds' and all of them pooled, and the issue's targets judged on the pooled means.

The attempts are compared (and the generalist chosen) on the first seeds alone, which every
attempt has; the pooled figures say how far that comparison can be trusted.
"""

from __future__ import annotations

import csv
from pathlib import Path

from jaxlander.stats import mean_ci
from jaxlander.sweep.generalist import Outside, Score, attempts, targets

RESEED_FOLDER = "reseed"  # under sweep robust's folder
SEED_COLUMN = "score_seed"  # summary.csv's per-seed score columns: score_seed0, score_seed1, ...


def read_rows(folder: Path) -> list[dict]:
    """The reseed's summary rows, or [] when it has not run."""
    path = folder / RESEED_FOLDER / "summary.csv"
    if not path.is_file():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def seed_scores(row: dict) -> dict[int, float]:
    """{training seed: its greedy mean} of a summary row."""
    return {
        int(k[len(SEED_COLUMN) :]): float(v)
        for k, v in row.items()
        if k.startswith(SEED_COLUMN) and v not in ("", None)
    }


def pooled(first: dict, again: dict) -> dict:
    """`first` with its mean and CI over the per-seed means of both rows' seeds (a seed in both
    rows is an error: the reseed's seeds must be new)."""
    a, b = seed_scores(first), seed_scores(again)
    if set(a) & set(b):
        raise ValueError(f"the reseed repeats training seeds {sorted(set(a) & set(b))}")
    s = mean_ci(list(a.values()) + list(b.values()))
    return {**first, "mean": str(s.mean), "ci_low": str(s.low), "ci_high": str(s.high)}


def _seeds(rows: list[dict]) -> str:
    seeds = sorted({s for r in rows for s in seed_scores(r)})
    return ", ".join(map(str, seeds))


def lines(rows: list[dict], again: list[dict], outside: Outside) -> list[str]:
    """The Markdown lines for every attempt the reseed trained (nothing when it has not run)."""
    out = []
    for attempt in (a for a in attempts(again) if a in attempts(rows)):
        first = {r["condition"]: r for r in rows if r["variant"] == attempt}
        new = {r["condition"]: r for r in again if r["variant"] == attempt}
        both = [c for c in first if c in new]
        merged = [
            pooled(r, new[r["condition"]])
            if r["variant"] == attempt and r["condition"] in new
            else r
            for r in rows
        ]
        seeds_first = _seeds([first[c] for c in both])
        seeds_new = _seeds([new[c] for c in both])
        out += [
            "",
            f"**{attempt}**, trained and evaluated again on training seeds {seeds_new} "
            f"(`{RESEED_FOLDER}/`), beside seeds {seeds_first}: greedy, 100 held-out episodes "
            "per seed, mean [95% CI over the seed means]. The attempts above are compared on "
            f"seeds {seeds_first} alone, which every attempt has.",
            "",
            f"| condition | seeds {seeds_first} | seeds {seeds_new} | all seeds pooled |",
            "|---|---|---|---|",
        ]
        pooled_by = {r["condition"]: r for r in merged if r["variant"] == attempt}
        for c in both:
            out.append(
                f"| {c} | {Score.of(first[c]).text()} | {Score.of(new[c]).text()} | "
                f"{Score.of(pooled_by[c]).text()} |"
            )
        judged = targets(merged, attempt, outside)
        met = sum(ok for _, ok, _ in judged)
        out += [
            "",
            f"On all seeds pooled it meets {met} of the {len(judged)} targets (the specialists "
            f"it is judged against were trained on seeds {seeds_first} only):",
            "",
            "| target | met | measured (all seeds pooled) |",
            "|---|---|---|",
            *(f"| {t} | {'yes' if ok else '**no**'} | {fig} |" for t, ok, fig in judged),
        ]
    return out
