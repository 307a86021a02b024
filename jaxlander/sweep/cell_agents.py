"""The trained agents of a finished sweep cell, as a row of the robustness matrix.

A train cell (results/SWEEP/cells/HASH/) keeps one agent per training seed in agents/seedK.npz
and its settings, label and budget in cell.json. `cell_source` reads them into an AgentSource
labelled with the cell's label (the sweep's own label for that hash in its summary.csv, else
the one in cell.json; after the algorithm's name unless it names it), the condition it trained
in, its training budget (Sarsa episodes per seed, DQN env steps per seed) and the sweep and hash
it came from.
"""

from __future__ import annotations

import json
from pathlib import Path

from jaxlander.analysis.robustness_matrix import AgentSource
from jaxlander.sweep.results import read_rows
from jaxlander.sweep.run import CELL_FILE


class CellSourceError(ValueError):
    """A folder given as a cell that is not a finished train cell; the message is one line."""


def _record(folder: Path) -> dict:
    if not folder.is_dir():
        raise CellSourceError(f"{folder}: no such folder (a cell is results/SWEEP/cells/HASH)")
    if not (folder / CELL_FILE).is_file():
        raise CellSourceError(
            f"{folder} is not a sweep cell: it has no {CELL_FILE} (a cell is "
            "results/SWEEP/cells/HASH)"
        )
    try:
        return json.loads((folder / CELL_FILE).read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise CellSourceError(f"{folder / CELL_FILE} cannot be read as JSON ({exc})") from None


def sweep_of(folder: Path) -> str:
    """The sweep a cell folder lies in (results/SWEEP/cells/HASH -> SWEEP), '' elsewhere."""
    return folder.parent.parent.name if folder.parent.name == "cells" else ""


def sweep_label(folder: Path, cell_hash: str) -> str | None:
    """The label the sweep's summary.csv gives the cell, None when it has no row for it."""
    summary = folder.parent.parent / "summary.csv" if sweep_of(folder) else None
    if summary is None or not summary.is_file():
        return None
    return next((r["label"] for r in read_rows(summary) if r.get("hash") == cell_hash), None)


def budget(record: dict) -> str:
    """The training budget in words: Sarsa episodes per seed, DQN env steps per seed."""
    config = record["settings"].get("config", {})
    if record["algorithm"] == "sarsa" and "episodes" in config:
        envs = record["settings"].get("train_options", {}).get("envs_per_seed")
        return f"{config['episodes']:,} episodes/seed" + (f" ({envs} envs)" if envs else "")
    if record["algorithm"] == "dqn" and "total_steps" in config:
        stops = ", stops on solving" if config.get("stop_on_solve") else ""
        return f"{config['total_steps']:,} env steps/seed{stops}"
    return "untrained"


def _row_name(record: dict, label: str, trained_in: str) -> str:
    """What a row is and where it trained. A mixture is named by its width and component count
    (its components would fill the line twice over: the CSV's trained_in column spells them)."""
    mixture = record["settings"]["env"].get("mixture")
    if mixture:
        width = "-".join(map(str, record["settings"]["config"].get("hidden") or ()))
        return f"{record['algorithm']} {width} trained over a mixture of {len(mixture)}"
    named = label if record["algorithm"] in label else f"{record['algorithm']} {label}"
    return f"{named}; trained {trained_in}"


def cell_source(folder) -> AgentSource:
    """The AgentSource of a finished train cell; CellSourceError (one line) for a folder that is
    missing, not a cell, an evaluate cell, or a cell without an agent for each of its seeds."""
    from jaxlander.sweep.cells import env_label
    from jaxlander.sweep.schema import EnvSettings

    folder = Path(folder)
    record = _record(folder)
    if record.get("kind") != "train":
        source = record.get("settings", {}).get("source", "?")
        raise CellSourceError(
            f"{folder} is an evaluate cell: it holds no agents; they are in its source cell "
            f"{source} (results/*/cells/{source})"
        )
    agents = {int(s): folder / "agents" / f"seed{s}.npz" for s in record["seeds"]}
    missing = [p.name for p in agents.values() if not p.is_file()]
    if missing:
        raise CellSourceError(f"{folder}: the cell has no agents/{', agents/'.join(missing)}")
    cell_hash, sweep = record["hash"], sweep_of(folder)
    label = sweep_label(folder, cell_hash) or record["label"]
    trained_in = env_label(EnvSettings(**record["settings"]["env"]))
    words = budget(record)
    steps = record.get("env_steps")
    where = f"{sweep}/{cell_hash}" if sweep else cell_hash
    return AgentSource(
        label=f"{_row_name(record, label, trained_in)}; {words} [{where}]",
        agents=agents,
        path=folder,
        about={
            "source": "cell",
            "sweep": sweep,
            "cell": cell_hash,
            "cell_label": label,
            "algorithm": record["algorithm"],
            "trained_in": trained_in,
            "budget": words,
            "env_steps_per_seed": "" if steps is None else str(round(steps / len(agents))),
        },
    )


def cell_sources(folders) -> list[AgentSource]:
    return [cell_source(f) for f in folders]
