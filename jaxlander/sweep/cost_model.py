"""The cost model's measured figures, as data: sweeps/cost_model.json, derived from committed cells.

    python -m jaxlander.sweep.measure_costs [RESULTS]    (rewrites its measured part)

A cell's cost (cells.py) and its progress curve (eta.py) rest on figures measured from the cells
of the committed paper sweeps. They live in the JSON file, not in code:
  calibration  the cost units per seed of each part of a cell and the DQN step units, fitted by
               hand to the committed cells' wall times (tests/data/paper-cell-times.csv) and
               checked by tests/sweep/test_eta.py; kept as they are when the command runs.
  cells        which committed cells each measured figure is read from (by hash, per role).
  measured     what the command reads from those cells under RESULTS: their wall times in
               whole seconds (cell.json), the share of the Sarsa cells' env steps behind them
               after each twentieth of their episodes (returns.csv), and the figures derived
               from them (sarsa_shared_at_16, rounded to the 0.01 it is known to).
cost_figures() reads it into the figures cells.py and eta.py compute with (a force regime's
factor is its seconds over the regular forces').
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass
from pathlib import Path

from jaxlander.sweep.catalog import SWEEPS_DIR

COST_MODEL = SWEEPS_DIR / "cost_model.json"


@dataclass(frozen=True)
class CostFigures:
    """The figures cells.py and eta.py compute with, from the committed cost model."""

    cost_units: dict[str, float]  # per seed: sarsa_episode, random_episode, eval_episode
    dqn_step_units: dict[str, float]  # env_step, act_call, update_call, grad_step_64
    force_step_factor: float  # how much dearer an env step under a regular force is
    force_regime_factor: dict[str, float]  # medium, large: their seconds over the regulars'
    sarsa_shared_at_16: float  # share of a 16-env Sarsa episode's cost its envs share
    sarsa_time_at_episodes: tuple[float, ...]  # time share after each twentieth of the episodes
    unit_seconds: float  # seconds a cost unit takes on the reference machine, one cell per core


def cost_model(path: Path = COST_MODEL) -> dict:
    """The committed cost model (calibration, cells, measured)."""
    return json.loads(Path(path).read_text(encoding="utf-8"))


@functools.cache
def cost_figures(path: Path = COST_MODEL) -> CostFigures:
    """The cost model's figures, read once (when a cell's cost is first asked for)."""
    model = cost_model(path)
    calibration, measured = model["calibration"], model["measured"]
    seconds = measured["seconds"]
    regular = seconds["force_regular"]
    return CostFigures(
        cost_units=calibration["cost_units"],
        dqn_step_units=calibration["dqn_step_units"],
        force_step_factor=calibration["force_step_factor"],
        force_regime_factor={
            "medium": seconds["force_medium"] / regular,
            "large": seconds["force_large"] / regular,
        },
        sarsa_shared_at_16=measured["sarsa_shared_at_16"],
        sarsa_time_at_episodes=tuple(measured["sarsa_time_at_episodes"]),
        unit_seconds=calibration["unit_seconds"],
    )
