"""The driver of one command: load sweep files into plans, lock their output folders, run every
cell once on one executor (schedule.run_jobs), then write each sweep's outputs.

The command line builds a SweepOptions (sweep_options.py) from its arguments
(cli.sweep_cli.sweep_options); nothing here reads argparse.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass
from pathlib import Path

from jaxlander.sweep.catalog import FILE_SWEEPS
from jaxlander.sweep.display import display_path
from jaxlander.sweep.schedule import RunStats, collect_jobs, run_jobs
from jaxlander.sweep.store import CellStore, project_stores
from jaxlander.sweep.sweep_options import SweepOptions


@dataclass(frozen=True)
class SweepPlan:
    """One sweep file of the command: its spec, output folder, cell store and grid cells."""

    spec: object  # config.SweepSpec
    out: Path
    store: CellStore
    cells: list  # CellSpec


def _log(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def load_plans(
    paths: list[Path], root: Path | None, options: SweepOptions, single_out: Path | None
) -> list[SweepPlan]:
    """Validate every cell of every file (and the figures it asks for) before anything runs."""
    from jaxlander.sweep.config import load_sweep
    from jaxlander.sweep.figures import check_figures

    plans = []
    for path in paths:
        spec = load_sweep(path)
        out = single_out or (root / spec.name)
        cells = spec.cells(options.seeds, quick=options.quick)
        # --quick drops categories the paper's values name
        check_figures(spec, cells, quick=options.quick)
        plans.append(SweepPlan(spec, out, CellStore(out / "cells"), cells))
    return plans


def run_sweeps(
    paths: list[Path], root: Path | None, options: SweepOptions, *, single_out: Path | None = None
) -> tuple[list[Path], int]:
    """Validate every cell of every file, lock the output folders, run all the cells on one
    executor, then write each sweep's outputs: (the output folders, grid cells missing)."""
    from jaxlander.io import temporary_files
    from jaxlander.sweep.lock import SweepLocks

    start = time.perf_counter()
    plans = load_plans(paths, root, options, single_out)
    with SweepLocks([plan.out for plan in plans], log=_log):
        for plan in plans:  # half-written outputs of a killed run (summary.csv, figures)
            for tmp in temporary_files(plan.out):
                tmp.unlink(missing_ok=True)
        jobs = collect_jobs([(plan.store, plan.cells) for plan in plans])
        # Reuse only from the project's own results: the shipped sweeps' stores beside OUT.
        cache = project_stores(
            single_out.parent if single_out else root,
            FILE_SWEEPS,
            exclude=[plan.store.root for plan in plans],
        )
        _log(_start_line(plans, single_out or root, options, cache))
        stats = run_jobs(jobs, options, cache=cache, log=_log)
        wall = time.perf_counter() - start
        missing = sum(write_outputs(plan, stats, options, wall) for plan in plans)
    _log(f"{len(jobs)} cells: {stats.computed} computed, {stats.reused} reused, {wall:.1f}s")
    return [plan.out for plan in plans], missing


def _start_line(plans: list[SweepPlan], out: Path, options: SweepOptions, cache) -> str:
    """'sweep NAME -> OUT: seeds [0, 1, 2], local executor, 2 worker(s); reusing ...'."""
    names = ", ".join(plan.spec.name for plan in plans)
    reusing = (
        f"; reusing finished cells from {', '.join(display_path(s.root) for s in cache)}"
        if cache
        else ""
    )
    return (
        f"sweep{'s' * (len(plans) > 1)} {names} -> {display_path(out)}: seeds "
        f"{list(options.seeds)}, {options.where.executor} executor, {options.where.workers} "
        f"worker(s){reusing}"
    )


def write_outputs(plan: SweepPlan, stats: RunStats, options: SweepOptions, wall: float) -> int:
    """summary.csv, the figures and provenance.json of one sweep from the cells it has; the
    number of its grid cells missing (none unless --outputs-only)."""
    from jaxlander.sweep.figures import write_figures
    from jaxlander.sweep.sweep_outputs import write_provenance, write_summary

    spec, out, store = plan.spec, plan.out, plan.store
    grid = len(plan.cells)
    lost = [c for c in plan.cells if not store.done(c.hash)]
    if lost:
        _log(
            f"{spec.name}: cannot use {len(lost)} of {grid} cells (not computed yet, or damaged "
            f"and moved aside): " + ", ".join(f"{c.label} ({c.hash})" for c in lost)
        )
    cells = [c for c in plan.cells if c not in lost]
    partial = (
        f" [partial: {grid - len(cells)} of {grid} cells not run yet]" if len(cells) < grid else ""
    )
    records = {c.hash: store.record(c.hash) for c in cells}
    write_summary(out / "summary.csv", cells, records)
    write_figures(out, spec, cells, records, store, quick=options.quick, note=partial)
    write_provenance(
        out,
        spec,
        cells,
        stats,
        seeds=options.seeds,
        quick=options.quick,
        store=store,
        executor=options.where.executor,
        workers=options.where.workers,
        wall_s=wall,
        records=records,
        missing=grid - len(cells),
    )
    _log(f"{spec.name}: {len(cells)} grid cells{partial} -> {display_path(out)}/summary.csv")
    return len(lost)
