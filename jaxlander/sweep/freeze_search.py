"""Freeze the generalist search (sweep robust's attempts before it became the product's generalist
sweep) into one CSV: a row per attempt and seed set, its train cell, the git revision that ran
it, and its greedy means per condition.

python -m jaxlander.sweep.freeze_search results/robust results/robust/search/attempts.csv

A one-off: it reads the 700-cell summary.csv and the reseed-* folders as they stood at the
revision that ran it (named in the CSV's README), and leaves the package with them.
"""

from __future__ import annotations

import csv
import io
import json
import sys
from pathlib import Path

from jaxlander.io import atomic_write_text
from jaxlander.sweep.generalist import (
    SPECIALISTS,
    attempts,
    chosen,
    mean_inside,
    missed,
    outside_of,
    training,
)

FAMILIES = (  # (what the label holds, the family), first match wins
    (("history", "demonstrations"), "observation history with demonstrations"),
    (("history",), "observation history"),
    (("demonstrations",), "controller demonstrations"),
    (("4M",), "longer budget (4M env steps)"),
    (("gamma",), "learner settings on the chosen mixture"),
    (("dueling",), "learner settings on the chosen mixture"),
    (("grad steps",), "learner settings on the chosen mixture"),
    (("to 0.3",), "failure drawn up to 0.3 (the chosen mixture)"),
    (("failure-heavy",), "failure-heavy mixture (failure 0.2 weighted x2)"),
    (("step-balanced",), "step-balanced mixture"),
    ((), "first mixtures (width, weights, budget)"),
)


def family(attempt: str) -> str:
    return next(name for keys, name in FAMILIES if all(k in attempt for k in keys))


def _cell(folder: Path, rows: list[dict], attempt: str) -> tuple[str, str]:
    cell = training(folder, rows, attempt)
    if cell is None:
        return "", ""
    return cell["hash"], cell["provenance"]["git_revision"]


def frozen_rows(folder: Path) -> tuple[list[str], list[list]]:
    with (folder / "summary.csv").open(newline="") as f:
        rows = list(csv.DictReader(f))
    conditions = list(dict.fromkeys(r["condition"] for r in rows))
    outside = outside_of(folder, rows)
    best = chosen(rows, outside)
    specialists = [r for r in rows if r["variant"] in SPECIALISTS]
    sets = [(folder, rows)]
    for path in sorted(folder.glob("reseed*/summary.csv")):
        with path.open(newline="") as f:
            sets.append((path.parent, specialists + list(csv.DictReader(f))))
    header = ["attempt", "family", "acts_on", "chosen", "seeds", "train_cell", "git_revision"]
    header += ["targets_missed", "mean_inside_every_mixture", *conditions]
    out = []
    for where, set_rows in sets:
        for attempt in attempts(set_rows):
            mine = {r["condition"]: r for r in set_rows if r["variant"] == attempt}
            first = next(iter(mine.values()))
            out.append(
                [
                    attempt,
                    family(attempt),
                    "filtered belief of x" if first["agent.policy"] == "filter" else "observation",
                    "yes" if attempt == best else "",
                    first["seeds"].replace(";", " "),
                    *_cell(where, set_rows, attempt),
                    missed(set_rows, attempt, outside),
                    f"{mean_inside(set_rows, outside, attempt):.1f}",
                    *(f"{float(mine[c]['mean']):.1f}" if c in mine else "" for c in conditions),
                ]
            )
    return header, out


def main(argv=None) -> int:
    folder, out = (Path(a) for a in (argv or sys.argv[1:]))
    header, rows = frozen_rows(folder)
    text = io.StringIO()
    writer = csv.writer(text, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    out.parent.mkdir(parents=True, exist_ok=True)
    atomic_write_text(out, text.getvalue())
    print(f"{len(rows)} attempt rows -> {out}; {json.dumps(header[:9])} + conditions")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
