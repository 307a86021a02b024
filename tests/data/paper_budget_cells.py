"""Write tests/data/paper-budget-cells.csv from the committed paper-budget cells under results/.

    python tests/data/paper_budget_cells.py [RESULTS]

One row per distinct cell of the paper's sweeps (Sarsa at 10,000 episodes, the DQN cells, their
evaluations): its settings as the cost model reads them, its measured wall time, and, for a
training cell with a fixed budget, how its time is spread over its progress. That spread comes
from returns.csv: the share of the cell's env steps behind it after each twentieth of its
training episodes (mean over seeds), taken as the share of its training time (a Sarsa episode's
cost is its steps). tests/sweep/test_eta.py replays these cells through the ETA.
"""

from __future__ import annotations

import csv
import json
import sys
from pathlib import Path

import numpy as np

SWEEPS = (
    "discretization",
    "hidden",
    "forces",
    "noise",
    "failure",
    "combined",
    "sarsa-ablation",
    "sarsa-full",
)
FRACTIONS = np.arange(1, 21) / 20  # 0.05, 0.10, ..., 1.0 of the training episodes
COLUMNS = [
    "hash",
    "sweep",
    "git_revision",
    "kind",
    "algorithm",
    "config",
    "env",
    "eval_episodes",
    "seeds",
    "source",
    "wall_time_s",
    "train_wall_time_s",
    "step_shares",
]


def step_shares(returns_csv: Path) -> list[float]:
    """Cumulative share of env steps after each twentieth of the episodes, mean over seeds."""
    lengths: dict[str, list[int]] = {}
    with returns_csv.open(newline="") as f:
        for r in csv.DictReader(f):
            lengths.setdefault(r["seed"], []).append(int(r["length"]))
    curves = []
    for v in lengths.values():
        cum = np.cumsum(v) / np.sum(v)
        curves.append([cum[max(int(round(f * len(v))) - 1, 0)] for f in FRACTIONS])
    return [round(float(x), 4) for x in np.mean(curves, axis=0)]


def rows(results: Path):
    seen = set()
    for sweep in SWEEPS:
        for path in sorted((results / sweep / "cells").glob("*/cell.json")):
            cell = json.loads(path.read_text())
            s = cell["settings"]
            if cell["hash"] in seen or (
                cell["algorithm"] == "sarsa" and s["config"].get("episodes") != 10_000
            ):
                continue
            seen.add(cell["hash"])
            fixed = cell["kind"] == "train" and (
                cell["algorithm"] != "dqn" or not s["config"].get("stop_on_solve", True)
            )
            yield {
                "hash": cell["hash"],
                "sweep": sweep,
                "git_revision": cell.get("provenance", {}).get("git_revision", ""),
                "kind": cell["kind"],
                "algorithm": cell["algorithm"],
                "config": json.dumps({**s.get("train_options", {}), **s["config"]}, sort_keys=True),
                "env": json.dumps(s["env"], sort_keys=True),
                "eval_episodes": s["eval"]["episodes"],
                "seeds": len(cell["seeds"]),
                "source": s.get("source") or "",
                "wall_time_s": round(cell["wall_time_s"], 2),
                "train_wall_time_s": round(cell.get("train_wall_time_s", 0.0), 2),
                "step_shares": ";".join(map(str, step_shares(path.parent / "returns.csv")))
                if fixed
                else "",
            }


def main(results: Path, out: Path) -> None:
    with out.open("w", newline="") as f:
        writer = csv.DictWriter(f, COLUMNS)
        writer.writeheader()
        writer.writerows(rows(results))


if __name__ == "__main__":
    here = Path(__file__).resolve().parent
    main(
        Path(sys.argv[1]) if len(sys.argv) > 1 else here.parents[1] / "results",
        here / "paper-budget-cells.csv",
    )
