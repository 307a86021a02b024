"""A finished sweep's outputs, read once: summary.csv into typed rows, provenance.json, and the
train cells' returns.csv columns.

A Row keeps every column as written (row["env.force"], row.get("agent.policy")) and holds the
numbers the readers compute with as numbers (row.mean, row.ci_low, row.seeds, row.seed_scores),
so no reader parses a score of its own.
"""

from __future__ import annotations

import csv
import functools
import json
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from jaxlander.analysis.train_outputs import read_returns_columns

SEED_COLUMN = "score_seed"  # summary.csv's per-seed score columns: score_seed0, score_seed1, ...


def _number(text: str | None) -> float | None:
    return float(text) if text not in (None, "") else None


@dataclass(frozen=True)
class Row:
    """One summary.csv row: its columns as written, and its numbers parsed."""

    columns: dict[str, str]
    mean: float  # NaN where the summary has none
    ci_low: float | None  # None for one seed (no interval)
    ci_high: float | None
    seeds: tuple[int, ...]
    seed_scores: dict[int, float]  # {training seed: its greedy mean}
    train_episodes: int
    env_steps: int
    note: str = ""  # what a reader must say beside its score (a reduced budget)

    @classmethod
    def parse(cls, columns: dict[str, str]) -> Row:
        return cls(
            columns=dict(columns),
            mean=float(columns.get("mean") or "nan"),
            ci_low=_number(columns.get("ci_low")),
            ci_high=_number(columns.get("ci_high")),
            seeds=tuple(int(s) for s in (columns.get("seeds") or "").split(";") if s),
            seed_scores={
                int(k[len(SEED_COLUMN) :]): float(v)
                for k, v in columns.items()
                if k.startswith(SEED_COLUMN) and v not in ("", None)
            },
            train_episodes=int(columns.get("train_episodes") or 0),
            env_steps=int(columns.get("env_steps") or 0),
        )

    def __getitem__(self, key: str) -> str:
        return self.columns[key]

    def get(self, key: str, default=None):
        return self.columns.get(key, default)


@dataclass
class Sweep:
    name: str
    folder: Path
    rows: list[Row]
    provenance: dict = field(default_factory=dict)

    def find(self, **match) -> Row | None:
        """The first row whose columns equal `match` (a `__` in a key stands for a dot)."""
        for row in self.rows:
            if all(row.get(k.replace("__", ".")) == v for k, v in match.items()):
                return row
        return None


def read_rows(path: Path) -> list[Row]:
    with Path(path).open(newline="") as f:
        return [Row.parse(r) for r in csv.DictReader(f)]


def load_sweeps(root: Path, names) -> dict[str, Sweep]:
    """{name: its Sweep} of each NAME whose folder under ROOT holds a summary.csv."""
    found = {}
    for name in names:
        folder = Path(root) / name
        if (folder / "summary.csv").is_file():
            prov_path = folder / "provenance.json"
            prov = json.loads(prov_path.read_text()) if prov_path.is_file() else {}
            found[name] = Sweep(name, folder, read_rows(folder / "summary.csv"), prov)
    return found


def seed_column(
    sweep: Sweep | None, row: Row | None, column: str = "return"
) -> dict[str, np.ndarray] | None:
    """{seed: one returns.csv column in episode order} of a train cell (the training returns by
    default); None when the cell or its curve is missing."""
    if sweep is None or row is None:
        return None
    path = sweep.folder / "cells" / row["hash"] / "returns.csv"
    if not path.is_file():
        return None
    return _returns_columns(str(path), path.stat().st_mtime_ns)[column]


@functools.lru_cache(maxsize=8)
def _returns_columns(path: str, mtime_ns: int) -> dict[str, dict[str, np.ndarray]]:
    """{column: {seed: values in episode order}} of one returns.csv, read once per report (the
    paper-DQN rows ask five questions of each curve); mtime_ns keys out a rewritten file."""
    return {
        column: {str(seed): values for seed, values in seeds.items()}
        for column, seeds in read_returns_columns(path).items()
    }
