"""Measure the cost model's figures from the committed cells: rewrites the `measured` part of
sweeps/cost_model.json (cost_model.py says what each part holds).

    python -m jaxlander.sweep.measure_costs [RESULTS]    (default: results)

Each figure is read from the cells its role names under `cells`: their wall times from cell.json
(the mean, in whole seconds), the Sarsa progress curve from their returns.csv.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np

from jaxlander.io import atomic_write_text
from jaxlander.sweep.catalog import PAPER_SWEEPS
from jaxlander.sweep.cost_model import COST_MODEL

FRACTIONS = np.arange(1, 21) / 20  # 0.05, 0.10, ..., 1.0 of a Sarsa cell's training episodes


def _sweeps(results: Path) -> dict:
    from jaxlander.sweep.results import load_sweeps

    return load_sweeps(results, (*PAPER_SWEEPS, "sarsa-full"))


def _cell_rows(sweeps: dict) -> dict[str, tuple]:
    """hash -> (its sweep, its summary row), the first sweep that has it."""
    found: dict[str, tuple] = {}
    for sweep in sweeps.values():
        for row in sweep.rows:
            found.setdefault(row["hash"], (sweep, row))
    return found


def _step_shares(sweep, row) -> list[float]:
    """Cumulative share of a cell's env steps after each twentieth of its episodes, mean over
    seeds (rounded to 4 places, as tests/data/paper-budget-cells.csv holds it)."""
    from jaxlander.sweep.results import seed_column

    curves = []
    for lengths in seed_column(sweep, row, "length").values():
        cum = np.cumsum(lengths) / np.sum(lengths)
        curves.append([cum[max(int(round(f * len(lengths))) - 1, 0)] for f in FRACTIONS])
    return [round(float(x), 4) for x in np.mean(curves, axis=0)]


def _seconds(rows: dict[str, tuple], hashes: list[str]) -> int:
    """The mean wall time of the cells, in whole seconds, from their cell.json."""
    from jaxlander.sweep.store import CellStore

    times = [CellStore(rows[h][0].folder / "cells").record(h)["wall_time_s"] for h in hashes]
    return round(sum(times) / len(times))


def measure(results: Path, cells: dict[str, list[str]]) -> dict:
    """The measured figures of the cost model from the committed cells under `results`."""
    rows = _cell_rows(_sweeps(results))
    roles = {role: hashes for role, hashes in cells.items() if role != "note"}
    seconds = {
        role: _seconds(rows, hashes) for role, hashes in roles.items() if role != "sarsa_curve"
    }
    shares = np.mean([_step_shares(*rows[h]) for h in roles["sarsa_curve"]], axis=0)
    ratio = seconds["sarsa_1_env"] / seconds["sarsa_16_envs"]
    return {
        "seconds": seconds,
        "sarsa_time_at_episodes": [round(float(x), 3) for x in shares],
        "sarsa_shared_at_16": round((ratio - 1) / 15, 2),
    }


def write(results: Path, path: Path = COST_MODEL) -> Path:
    """Rewrite the measured part of the cost model from the cells it names."""
    model = json.loads(Path(path).read_text(encoding="utf-8"))
    model["measured"] = measure(results, model["cells"])
    return atomic_write_text(path, json.dumps(model, indent=2) + "\n")


def main(argv: list[str] | None = None) -> int:
    from jaxlander.arguments import documented_parser

    parser = documented_parser("python -m jaxlander.sweep.measure_costs", __doc__)
    parser.add_argument(
        "results", nargs="?", type=Path, default=Path("results"), help="(default results)"
    )
    results = parser.parse_args(argv).results
    try:
        path = write(results)
    except KeyError as exc:  # a cell the model names is not among the sweeps under RESULTS
        print(
            f"error: cell {exc.args[0]} of {COST_MODEL.name} is in no paper sweep under "
            f"{results}; give the results folder that holds the committed cells",
            file=sys.stderr,
        )
        return 2
    print(f"cost model -> {path}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
