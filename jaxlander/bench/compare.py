"""Whether two output folders hold the same result: what `bench soak` checks a killed and
resumed run against an uninterrupted one with.

Every file is compared (hidden ones too: a temporary left behind is a difference) but
provenance.json (when, where and with what command a run ran). JSON and CSV are compared
without timings: keys and columns ending in _s (the project's name for seconds: wall_s,
steps_per_s, wall_time_s) and VOLATILE; .npz files array by array, bit for bit, the JSON
header of jaxlander's agent and checkpoint files without its timings. Anything else, byte for byte.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path

import numpy as np

SKIPPED = {"provenance.json"}  # when, where and with what command a run ran
# A share of seconds; when and where a cell ran; whether the cell was the first of its worker
# process (train/xla_threads.py: the XLA pool is set once per process, before any computation).
VOLATILE = {"env_share", "provenance", "date", "xla_pool_set_here"}


def _timing(key: str) -> bool:
    return key.endswith("_s") or key in VOLATILE  # _s: seconds (wall_s, steps_per_s)


def timing_free(obj):
    """OBJ without what differs from run to run: keys ending in _s and VOLATILE, at any depth."""
    if isinstance(obj, dict):
        return {k: timing_free(v) for k, v in obj.items() if not _timing(k)}
    if isinstance(obj, list):
        return [timing_free(v) for v in obj]
    return obj


def _csv_rows(data: bytes) -> list[list[str]]:
    rows = list(csv.reader(io.StringIO(data.decode("utf-8"))))
    keep = [i for i, name in enumerate(rows[0] if rows else []) if not _timing(name)]
    return [[row[i] for i in keep if i < len(row)] for row in rows]


def _npz(data: bytes) -> dict:
    with np.load(io.BytesIO(data), allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    if "__meta__" in arrays:  # the JSON header of jaxlander's agent and checkpoint files
        arrays["__meta__"] = timing_free(json.loads(arrays["__meta__"].tobytes()))
    return arrays


def same_file(name: str, a: bytes, b: bytes) -> bool:
    if a == b:
        return True
    if name.endswith(".json"):
        return timing_free(json.loads(a)) == timing_free(json.loads(b))
    if name.endswith(".csv"):
        return _csv_rows(a) == _csv_rows(b)
    if name.endswith(".npz"):
        x, y = _npz(a), _npz(b)
        return x.keys() == y.keys() and all(
            (x[k] == y[k])
            if k == "__meta__"
            else (x[k].dtype == y[k].dtype and np.array_equal(x[k], y[k]))
            for k in x
        )
    return False


def compare(clean: Path, killed: Path) -> tuple[list[str], int]:
    """(differences, files compared) between two output folders."""

    def files(root):
        return {
            p.relative_to(root).as_posix(): p
            for p in root.rglob("*")
            if p.is_file() and p.name not in SKIPPED
        }

    a, b = files(clean), files(killed)
    diffs = [f"only in the uninterrupted run: {k}" for k in sorted(a.keys() - b.keys())]
    diffs += [f"only in the killed run: {k}" for k in sorted(b.keys() - a.keys())]
    diffs += [
        f"differs: {k}"
        for k in sorted(a.keys() & b.keys())
        if not same_file(k, a[k].read_bytes(), b[k].read_bytes())
    ]
    return diffs, len(a.keys() & b.keys())
