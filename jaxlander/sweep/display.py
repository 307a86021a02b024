"""How the sweep's log lines and the report show a path and a confidence interval."""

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
