"""A CSV of metrics written as they happen, so a long run can be watched with any tool.

Rows are appended and flushed one by one (a log, not a result: a torn last line after a
SIGKILL is possible, and readers should tolerate it). Columns are fixed by the first row.
"""

from __future__ import annotations

import csv
from pathlib import Path


class MetricsLog:
    def __init__(self, path, columns: tuple[str, ...], *, append: bool = False):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.columns = tuple(columns)
        fresh = not (append and self.path.exists())
        self._file = open(self.path, "w" if fresh else "a", newline="")
        self._writer = csv.DictWriter(self._file, fieldnames=self.columns, extrasaction="raise")
        if fresh:
            self._writer.writeheader()
            self._file.flush()

    def write(self, **row) -> None:
        unknown = set(row) - set(self.columns)
        if unknown:
            raise ValueError(
                f"unknown metric columns {sorted(unknown)}; log has {list(self.columns)}"
            )
        self._writer.writerow(row)
        self._file.flush()

    def close(self) -> None:
        self._file.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
