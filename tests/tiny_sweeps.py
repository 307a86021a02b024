"""The tiny real sweeps the sweep tests share, and the helpers that run and read them.

TINY_GRID: Sarsa (1x1y) and the random agent, 4 episodes each, clean and under engine failure 0.2,
4 greedy evaluation episodes (each test file adds its figures). TINY is that grid with a
description and a scores figure; TINY_EVAL an evaluate cell beside the train cells it reads.
Budgets are tiny (a few episodes) but every cell really trains and evaluates."""

import csv
import json
import sys
from pathlib import Path

from jaxlander.cli import sweep_cli as sweep
from jaxlander.sweep.config import load_sweep
from jaxlander.sweep.schedule import collect_jobs, run_jobs
from jaxlander.sweep.store import CellStore
from jaxlander.sweep.sweep_options import ExecutorChoice, SweepOptions

REPO = Path(__file__).resolve().parents[1]  # the repository: sweeps/, results/, pyproject.toml
PY = sys.executable
# The tests' runs of run_jobs: seeds 0 and 1, in this process, no progress bar
# (dataclasses.replace it for another executor or --rerun).
INLINE = SweepOptions(seeds=(0, 1), where=ExecutorChoice(executor="inline"), progress=False)

TINY_GRID = """
[base]
sarsa.episodes = 4
random.episodes = 4
random.num_envs = 2
eval.episodes = 4
eval.num_envs = 2
[grid]
agent = [
  { label = "sarsa", algorithm = "sarsa", sarsa.scheme = "1x1y" },
  { label = "random", algorithm = "random" },
]
"env.failure" = [0.0, 0.2]
"""

# Real but tiny: Sarsa 4 episodes per seed, the random agent, 4 greedy evaluation episodes.
TINY = (
    'description = "tiny"\n'
    + TINY_GRID
    + """
[[figures]]
name = "scores"
type = "scores"
x = "agent"
hue = "env.failure"
"""
)

# An evaluate cell (vanilla: trained clean, evaluated under failure) next to its train cells.
TINY_EVAL = """
[base]
algorithm = "sarsa"
sarsa.scheme = "1x1y"
sarsa.episodes = 3
eval.episodes = 3
eval.num_envs = 3
env.failure = 0.2
[grid]
variant = [{ label = "vanilla", kind = "evaluate" }, { label = "retrained", kind = "train" }]
"""


def write(tmp_path: Path, text: str, name: str = "tiny.toml") -> Path:
    """`text` as the sweep file tmp_path/name."""
    tmp_path.mkdir(parents=True, exist_ok=True)
    path = tmp_path / name
    path.write_text(text)
    return path


def run_spec(text, tmp_path, options: SweepOptions = INLINE, name="tiny.toml"):
    """Run sweep `text` (its cells over options.seeds) into tmp_path: (cells, store, stats)."""
    spec = load_sweep(write(tmp_path, text, name))
    cells = spec.cells(options.seeds, quick=options.quick)
    store = CellStore(tmp_path / name.replace(".toml", "") / "cells")
    stats = run_jobs(collect_jobs([(store, cells)]), options, log=lambda m: None)
    return cells, store, stats


def scores(store, cells):
    return {
        c.hash: (store.record(c.hash)["seed_means"], store.record(c.hash)["per_seed"])
        for c in cells
    }


def read_csv(path: Path) -> list[dict]:
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def strict_json(path: Path):
    def refuse(name):
        raise ValueError(f"{path} is not JSON: {name}")

    return json.loads(path.read_text(), parse_constant=refuse)


def run_cli(tmp_path, out, *extra, seeds="0"):
    return sweep.main(
        [
            str(write(tmp_path, TINY_EVAL)),
            "--out",
            str(out),
            "--executor",
            "inline",
            "--no-progress",
            "--seeds",
            seeds,
            *extra,
        ]
    )
