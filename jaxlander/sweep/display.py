"""How the sweep's log lines and the report show a path, a confidence interval and a cell's
episodes."""

from __future__ import annotations

import math
from pathlib import Path

from jaxlander.stats import as_float


def display_path(path) -> str:
    """A path as the user would type it: relative to the working directory when inside it."""
    path = Path(path)
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def interval_text(low, high) -> str:
    """[low, high], or [n/a] where the CI is undefined (one seed: null in strict JSON)."""
    low, high = as_float(low), as_float(high)
    return "[n/a]" if math.isnan(low) or math.isnan(high) else f"[{low:.1f}, {high:.1f}]"


def episodes_text(record: dict) -> str:
    """'trained 20 episodes per seed, evaluated 10 per seed' (training and evaluation apart)."""
    seeds = max(len(record.get("seeds", ())), 1)
    per_seed = record.get("train_episodes_per_seed")
    train = int(record.get("train_episodes", 0))
    evals = int(record.get("eval_episodes", 0))
    ev = f"{evals // seeds}" if evals % seeds == 0 else f"{evals / seeds:.1f} (mean)"
    if record.get("kind") == "evaluate" or (not train and not per_seed):
        return f"no training (evaluates trained agents), evaluated {ev} episodes per seed"
    if per_seed and min(per_seed) != max(per_seed):
        tr = f"{min(per_seed)}-{max(per_seed)}"
    elif per_seed:
        tr = f"{per_seed[0]}"
    else:
        tr = f"{train // seeds}" if train % seeds == 0 else f"{train / seeds:.1f} (mean)"
    return f"trained {tr} episodes per seed, evaluated {ev} per seed"
