"""What a sweep writes under results/NAME/ once its cells are finished (all atomically).

summary.csv      one row per cell: its settings, mean, 95% CI over per-seed means, per-seed scores
curves.png and each [[figures]] entry: sweep/figures.py
provenance.json  the latest run (command, git revision, seeds, versions, machine, wall time),
                 every earlier run, and where each cell came from (write_provenance)
"""

from __future__ import annotations

import json
import math
from pathlib import Path

from jaxlander.analysis.train_outputs import csv_text
from jaxlander.io import atomic_write_json, atomic_write_text
from jaxlander.provenance import provenance, recorded_path

SETTING_COLUMNS = (
    "env.noise",
    "env.failure",
    "env.force",
    "env.wind",
    "trained_in.noise",
    "trained_in.failure",
    "trained_in.force",
    "trained_in.wind",
    "agent.policy",
    "eval.episodes",
)


def cell_view(cell) -> dict:
    """A cell's settings as the flat keys a sweep file uses (plus its grid point)."""
    s = cell.settings
    view = {"label": cell.label, "kind": s["kind"], "algorithm": s["algorithm"]}
    view.update({f"{s['algorithm']}.{k}": v for k, v in s["config"].items()})
    view.update({f"env.{k}": v for k, v in s["env"].items()})
    view.update({f"eval.{k}": v for k, v in s["eval"].items()})
    if cell.source is not None:
        view.update({f"trained_in.{k}": v for k, v in cell.source.settings["env"].items()})
        view.update({f"agent.{k}": v for k, v in s["agent"].items()})
    view.update({k: v for k, v in cell.point.items() if k not in view})  # free axis names only
    return view


def fmt(value, digits: bool = False) -> str:
    """Settings as written in sweep files (0.05, 128,128); scores with 4 decimals (digits)."""
    if isinstance(value, float):
        return "" if math.isnan(value) else (f"{value:.4f}" if digits else f"{value:g}")
    if isinstance(value, list):
        return ",".join(map(str, value))
    return "" if value is None else str(value)


def _varying_config_keys(cells) -> list[str]:
    keys = {}
    for c in cells:
        for k, v in cell_view(c).items():
            if k.startswith(("sarsa.", "dqn.", "random.")):
                keys.setdefault(k, set()).add(repr(v))
    return sorted(k for k, vals in keys.items() if len(vals) > 1)


def summary_rows(cells, records: dict) -> tuple[list[str], list[list[str]]]:
    config_keys = _varying_config_keys(cells)
    axes = [
        a
        for a in dict.fromkeys(a for c in cells for a in c.point)
        if a not in SETTING_COLUMNS and a not in config_keys
    ]
    seeds = sorted({s for c in cells for s in c.seeds})
    header = [
        "label",
        "hash",
        "kind",
        "algorithm",
        *axes,
        *config_keys,
        *SETTING_COLUMNS,
        "seeds",
        "n_seeds",
        "mean",
        "ci_low",
        "ci_high",
        *[f"score_seed{s}" for s in seeds],
        "train_episodes",
        "env_steps",
    ]
    rows = []
    for c in cells:
        r = records[c.hash]
        view = cell_view(c)
        per_seed = dict(zip((int(s) for s in r["seeds"]), r["seed_means"]))
        settings = [
            c.label,
            c.hash,
            c.kind,
            c.algorithm,
            *(c.point.get(a, "") for a in axes),
            *(view.get(k, "") for k in config_keys),
            *(view.get(k, "") for k in SETTING_COLUMNS),
            ";".join(map(str, r["seeds"])),
            len(r["seeds"]),
        ]
        numbers = [
            r["mean"],
            _nan(r["ci_low"]),
            _nan(r["ci_high"]),
            *(per_seed.get(s, float("nan")) for s in seeds),
        ]
        rows.append(
            [fmt(x) for x in settings]
            + [fmt(float(x), digits=True) for x in numbers]
            + [str(r.get("train_episodes", 0)), str(r.get("env_steps", 0))]
        )
    return header, rows


def _nan(v):
    return float("nan") if v is None else float(v)


def write_summary(path, cells, records) -> Path:
    header, rows = summary_rows(cells, records)
    return atomic_write_text(path, csv_text(header, rows))


def time_by_kind(cells, records) -> dict:
    """Worker seconds per (kind, algorithm): where a sweep's time went."""
    out: dict[str, dict] = {}
    for c in cells:
        r = records[c.hash]
        t = out.setdefault(
            f"{c.kind} {c.algorithm}", {"cells": 0, "wall_s": 0.0, "train_s": 0.0, "cpu_s": 0.0}
        )
        t["cells"] += 1
        t["wall_s"] = round(t["wall_s"] + float(r.get("wall_time_s") or 0), 2)
        t["train_s"] = round(t["train_s"] + float(r.get("train_wall_time_s") or 0), 2)
        t["cpu_s"] = round(t["cpu_s"] + float(r.get("cpu_time_s") or 0), 2)
    return out


def read_provenance(path: Path) -> dict:
    """An earlier provenance.json ({} if none); one that does not parse is kept as text."""
    if not path.is_file():
        return {}
    text = path.read_text(encoding="utf-8")
    try:
        previous = json.loads(text)
    except json.JSONDecodeError:
        return {"runs": [{"unreadable_provenance": text}]}
    return previous if isinstance(previous, dict) else {"runs": [{"unreadable_provenance": text}]}


RUN_KEYS = (
    "command",
    "git_revision",
    "date",
    "packages",
    "machine",
    "seeds",
    "quick",
    "executor",
    "workers",
    "wall_time_s",
    "cells",
    "cells_computed",
    "cells_reused",
    "cells_present",
    "cell_wall_time_s",
    "sweep_file",
)


def earlier_runs(previous: dict) -> list[dict]:
    """The runs an earlier provenance.json records, oldest first. A file written before runs
    were kept describes one run: its own top level."""
    if "runs" in previous:
        return list(previous["runs"])
    if previous:
        return [{k: previous[k] for k in RUN_KEYS if k in previous}]
    return []


def _earlier_origins(previous: dict) -> dict:
    if "cell_origins" in previous:
        return dict(previous["cell_origins"])
    # A file from before cell origins: the cells its run timed were computed by it (run 0).
    return {h: {"origin": "computed", "run": 0} for h in previous.get("cell_wall_time_s") or {}}


def cell_origin(cell, record: dict, now: dict | None, earlier: dict | None, run: int) -> dict:
    """Where one cell of this folder came from, with the cell's own provenance and timings.
    `now`: what this run did with it (stats.origin); `earlier`: what provenance.json said."""
    if now is None or now["origin"] == "present":
        where = {k: v for k, v in (earlier or {}).items() if k in ("origin", "run", "from")}
        where = where or {"origin": "present", "run": run}  # here before any run recorded it
    else:
        where = {"origin": now["origin"], "run": run}
        if now.get("from"):
            where["from"] = recorded_path(now["from"])
    return {
        "label": cell.label,
        **where,
        "provenance": record.get("provenance"),
        **{k: record.get(k) for k in ("wall_time_s", "train_wall_time_s", "cpu_time_s")},
    }


def _origin_counts(now: dict[str, dict | None]) -> dict[str, int]:
    """How many of a run's cells it computed, reused (copied) and found present."""
    return {
        kind: sum(1 for o in now.values() if o and o["origin"] == kind)
        for kind in ("computed", "reused", "present")
    }


def write_provenance(
    out: Path,
    spec,
    cells,
    stats,
    *,
    seeds,
    quick: bool,
    executor: str,
    workers: int,
    wall_s: float,
    records: dict,
    store,
    missing: int = 0,
) -> Path:
    """provenance.json: the latest run at the top (command, revision, ...), every run so far
    under `runs` (an earlier file's runs are kept, never overwritten), and under `cell_origins`
    each cell's origin: computed by run i, reused (copied) from another store by run i, or
    present (there before any recorded run), with that cell's own provenance and timings."""
    path = out / "provenance.json"
    previous = read_provenance(path)
    runs = earlier_runs(previous)
    origins_before = _earlier_origins(previous)
    now = {c.hash: stats.origin(c.hash, store) for c in cells}
    origins = {
        c.hash: cell_origin(c, records[c.hash], now[c.hash], origins_before.get(c.hash), len(runs))
        for c in cells
    }
    count = _origin_counts(now)
    if (
        "runs" in previous
        and count["present"] == len(cells)
        and set(origins) == set(origins_before)
        and previous.get("cells_missing", 0) == missing
    ):  # a run that found every cell already here produced nothing: no history entry
        return path
    run = provenance(
        sweep_file=str(spec.path),
        seeds=list(seeds),
        quick=quick,
        executor=executor,
        workers=workers,
        wall_time_s=round(wall_s, 2),
        cells=len(cells),
        cells_missing=missing,
        cells_computed=count["computed"],
        cells_reused=count["reused"] + count["present"],
        cells_present=count["present"],
        cell_wall_time_s={
            c.hash: stats.cell_seconds[c.hash] for c in cells if c.hash in stats.cell_seconds
        },
    )
    kinds = time_by_kind(cells, records)
    body = {**run, "sweep": spec.name, "time_by_kind": kinds, "runs": [*runs, run]}
    return atomic_write_json(path, {**body, "cell_origins": origins})


def provenance_digest(prov: dict) -> dict:
    """For a report: the revisions that computed the cells, the wall time of the runs that
    computed any, and the last such run's command (a rerun that only reused cells is no
    sweep's origin)."""
    runs = [r for r in prov.get("runs", []) if r.get("cells_computed")] or [prov]
    revisions = sorted(
        {
            o["provenance"]["git_revision"]
            for o in (prov.get("cell_origins") or {}).values()
            if o.get("provenance")
        }
        or {r.get("git_revision", "?") for r in runs}
    )
    walls = [r["wall_time_s"] for r in runs if isinstance(r.get("wall_time_s"), (int, float))]
    return {
        "git_revision": ", ".join(revisions),
        "wall_time_s": round(sum(walls), 2) if walls else None,
        "command": runs[-1].get("command", "?"),
        "seeds": prov.get("seeds"),
        "quick": prov.get("quick"),
    }
