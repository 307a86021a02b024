"""The scheduler: run every cell of a sweep not finished yet, longest first, on an executor.

It submits every cell whose source is finished (evaluate cells of finished agents first, as they
take a minute each; then the longest first, see run_order), commits each result to the
cell stores that want it as soon as it arrives, and then submits the evaluate cells that were
waiting on it. First each store is prepared: a cell in it that does not verify is moved aside
(store.py), one line each, and computed again. A cell already finished in one of the stores
(or in one of the `cache` stores: the project's other sweeps under the same results folder) is
copied, not recomputed, unless `rerun`; a damaged one in a cache store is passed over, one
line each. Where each cell came from is logged and kept in RunStats. One count runs through the
log: the grid's cells plus the sources they evaluate = cells to compute + cells reused.
"""

from __future__ import annotations

import shutil
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from jaxlander.sweep.display import display_path, episodes_text, interval_text
from jaxlander.sweep.executors import make_executor
from jaxlander.sweep.run import cell_payload
from jaxlander.sweep.store import CellStore, find_elsewhere
from jaxlander.sweep.sweep_options import SweepOptions


@dataclass
class Job:
    cell: object  # CellSpec
    stores: list[CellStore] = field(default_factory=list)  # where the finished cell goes
    in_grid: bool = False  # a cell of a sweep's grid (else only the source of one)


def collect_jobs(cells_by_store: list[tuple[CellStore, list]]) -> dict[str, Job]:
    """Unique cells by hash, each with every store that needs it (sources included)."""
    jobs: dict[str, Job] = {}

    def add(cell, store, in_grid):
        job = jobs.setdefault(cell.hash, Job(cell))
        if in_grid and not job.in_grid:  # a grid cell that is also a source: its grid label
            job.cell, job.in_grid = cell, True
        if all(s.root != store.root for s in job.stores):
            job.stores.append(store)
        if cell.source is not None:
            add(cell.source, store, False)

    for store, cells in cells_by_store:
        for cell in cells:
            add(cell, store, True)
    return jobs


@dataclass
class RunStats:
    computed: int = 0  # cells trained/evaluated in this run
    reused: int = 0  # cells not recomputed: already there, or copied from another store
    present: int = 0  # of those, cells every store that wants them already had
    wall_s: float = 0.0
    episodes: int = 0
    cell_seconds: dict = field(default_factory=dict)  # hash -> worker wall time (computed cells)
    # (hash, store root) -> {"origin": "computed" | "present" | "reused", "from": store root}
    origins: dict = field(default_factory=dict)

    def origin(self, cell_hash: str, store: CellStore) -> dict | None:
        return self.origins.get((cell_hash, str(store.root)))


def _reuse(
    h: str, job: Job, cache: list[CellStore], stats: RunStats, log
) -> tuple[bool, CellStore | None]:
    """Copy a finished cell into every store of the job that lacks it: (found, the store it
    was copied from, None when every store already had it)."""
    missing = [s for s in job.stores if not s.done(h)]
    holder = None
    if missing:
        holder = find_elsewhere(job.stores, h) or find_elsewhere(cache, h, log)
        if holder is None:
            return False, None
        files = holder.files(h)
        for store in missing:
            store.commit(h, files)
            stats.origins[(h, str(store.root))] = {"origin": "reused", "from": str(holder.root)}
    for store in job.stores:
        stats.origins.setdefault((h, str(store.root)), {"origin": "present", "from": None})
    return True, holder


def _plan_lines(
    jobs: dict[str, Job], todo: list[str], copied: dict[str, CellStore], present: list[str]
) -> list[str]:
    """What this run will do, in one count: grid cells + their sources = compute + reuse."""
    grid = sum(j.in_grid for j in jobs.values())
    sources = len(jobs) - grid
    total = (
        f"{grid} cells in the grid + {sources} source cell{'s' * (sources != 1)} whose trained "
        f"agents the grid evaluates = {len(jobs)} cells"
        if sources
        else f"{grid} cells in the grid"
    )
    lines = [f"{total}: {len(todo)} to compute, {len(copied) + len(present)} reused"]
    by_store: dict[str, int] = {}
    for h in present:
        root = display_path(jobs[h].stores[0].root)
        by_store[root] = by_store.get(root, 0) + 1
    lines += [f"  {n} already in {root}" for root, n in by_store.items()]
    lines += [
        f"  reused {jobs[h].cell.label} ({h}) from {display_path(store.root)}"
        for h, store in copied.items()
    ]
    return lines


def _log_to_stderr(msg: str) -> None:
    print(msg, file=sys.stderr, flush=True)


def run_jobs(
    jobs: dict[str, Job],
    options: SweepOptions,
    *,
    cache: Sequence[CellStore] = (),
    log=None,
) -> RunStats:
    """Run every job not finished yet; commit each result as it arrives. A finished cell is
    copied from another of the jobs' stores or from `cache` (the other stores finished cells
    may be copied from). With outputs_only, only copy finished cells and say what is left to
    compute. Without a progress bar, a line every `status_every_s` says what is running and the
    ETA. The cells are resolved already: run_jobs reads neither seeds nor quick."""
    log = log or _log_to_stderr
    stats = RunStats()
    start = time.perf_counter()
    _prepare_stores(jobs, options.outputs_only, log)
    finished, copied, present = _reuse_finished(jobs, options.rerun, list(cache), stats, log)
    todo = run_order([h for h in jobs if h not in finished], jobs, finished)
    for line in _plan_lines(jobs, todo, copied, present):
        log(line)
    if todo and not options.outputs_only:
        _compute(_start_run(jobs, todo, finished, options, stats, log), start)
    return stats


def _prepare_stores(jobs: dict[str, Job], outputs_only: bool, log) -> None:
    """Remove every store's temporaries of a killed run; move aside each cell that does not
    verify (to be computed again)."""
    for store in {str(s.root): s for job in jobs.values() for s in job.stores}.values():
        store.clean_temporaries()
    then = (
        "a run without --outputs-only computes it again" if outputs_only else "computing it again"
    )
    for h, job in jobs.items():
        for store in job.stores:
            store.prepare(h, job.cell.label, log, then)


def _reuse_finished(
    jobs: dict[str, Job], rerun: bool, cache: list[CellStore], stats: RunStats, log
) -> tuple[set[str], dict[str, CellStore], list[str]]:
    """(every finished cell, those copied from another store -> it, those already present)."""
    finished, copied, present = set(), {}, []
    if not rerun:
        for h, job in jobs.items():
            found, holder = _reuse(h, job, cache, stats, log)
            if not found:
                continue
            finished.add(h)
            if holder is None:
                present.append(h)
            else:
                copied[h] = holder
    stats.reused, stats.present = len(finished), len(present)
    return finished, copied, present


@dataclass
class _Run:
    """The compute phase's state: the cells waiting, running (executor handle -> hash) and
    finished, the ETA, the progress bar (or the time of the last status line), the executor."""

    jobs: dict[str, Job]
    options: SweepOptions
    stats: RunStats
    log: object
    todo: list[str]
    finished: set[str]
    eta: object  # eta.Eta
    bar: object  # tqdm, or None
    runner: object  # an executor of executors.py
    reports: Path | None  # the running cells' progress files (local executor only)
    running: dict = field(default_factory=dict)
    last_status: float = field(default_factory=time.perf_counter)


def _start_run(jobs, todo, finished, options: SweepOptions, stats, log) -> _Run:
    from jaxlander.sweep.eta import Eta, eta_cells

    where = options.where
    workers = where.workers if where.executor != "inline" else 1
    eta = Eta(eta_cells({h: jobs[h] for h in todo}), todo, workers)
    bar = _bar(len(todo), options.progress)
    runner = make_executor(where.executor, where.workers, where.address)
    # Running cells report their progress through files only where we share their disk.
    # (in the first store, not /tmp: a killed sweep's is removed by the next run's
    # clean_temporaries)
    reports = jobs[todo[0]].stores[0].progress_folder() if where.executor == "local" else None
    return _Run(jobs, options, stats, log, todo, finished, eta, bar, runner, reports)


def _compute(run: _Run, start: float) -> None:
    """Submit, wait, commit and show until every cell has run; then tear down."""
    interrupted = False
    try:
        while run.todo or run.running:
            _submit_ready(run)
            _commit_arrived(run)
            _show_status(run)
    except BaseException:
        interrupted = True
        raise
    finally:
        _teardown(run, interrupted)
        run.stats.wall_s = time.perf_counter() - start


def _submit_ready(run: _Run) -> None:
    """Submit every waiting cell whose source has finished (with the source's agents)."""
    for h in [h for h in run.todo if _ready(run.jobs[h].cell, run.finished)]:
        run.todo.remove(h)
        cell = run.jobs[h].cell
        agents = None
        if cell.source is not None:
            agents = run.jobs[cell.source.hash].stores[0].agent_files(cell.source.hash)
        payload = cell_payload(cell, agents)
        if run.reports is not None:
            payload["progress_file"] = str(run.reports / f"{h}.json")
        run.running[run.runner.submit(payload)] = h
        run.eta.submitted(h, time.perf_counter())
    if not run.running:
        raise RuntimeError(f"cells waiting on sources that never finish: {run.todo}")


def _commit_arrived(run: _Run) -> None:
    """Commit each result that arrives within refresh_s to every store of its job."""
    for handle in run.runner.wait(list(run.running), timeout=run.options.refresh_s):
        h = run.running.pop(handle)
        files = run.runner.result(handle)
        for store in run.jobs[h].stores:
            store.commit(h, files)
            run.stats.origins[(h, str(store.root))] = {"origin": "computed", "from": None}
        run.finished.add(h)
        run.stats.computed += 1
        record = run.jobs[h].stores[0].record(h)
        run.eta.finished(h, time.perf_counter(), record.get("wall_time_s"))
        _report(run.jobs[h], record, run.stats, run.eta, run.bar, run.log)


def _show_status(run: _Run) -> None:
    """Pass the running cells' reports to the ETA; show it on the bar, or in a status line
    every status_every_s."""
    shares = _read_reports(run.eta, run.reports, list(run.running.values()))
    if run.bar is not None:
        run.bar.set_postfix_str(_eta_text(run.eta), refresh=True)
    elif time.perf_counter() - run.last_status >= run.options.status_every_s:
        run.last_status = time.perf_counter()
        run.log(_status_line(run.jobs, shares, run.eta))


def _teardown(run: _Run, interrupted: bool) -> None:
    run.runner.shutdown(interrupted=interrupted)
    if run.bar is not None:
        run.bar.close()
    if run.reports is not None:
        shutil.rmtree(run.reports, ignore_errors=True)


def _read_reports(eta, folder: Path | None, running: list[str]) -> dict[str, float]:
    """Pass the running cells' progress files (run.ProgressFile) to the ETA; {hash: fraction}."""
    from jaxlander.sweep.run import read_progress

    shares = {}
    for h in running if folder is not None else ():
        got = read_progress(folder / f"{h}.json")
        if got is not None:
            fraction, elapsed, age = got
            now = time.perf_counter()
            eta.progressed(h, fraction, elapsed, now - age)
            shares[h] = fraction
    return shares


def _status_line(jobs: dict[str, Job], shares: dict[str, float], eta) -> str:
    """'running: A (41% of its training), B; ETA 1h02m, 35% of the work done'."""
    names = [
        f"{jobs[h].cell.label}" + (f" ({shares[h]:.0%} of its training)" if h in shares else "")
        for h in eta.running
    ]
    return f"running: {', '.join(names) or 'nothing'}; {_eta_text(eta)}"


def run_order(todo: list[str], jobs: dict[str, Job], finished: set[str]) -> list[str]:
    """Evaluate cells whose trained agents are already there first (a minute each: a run cut
    short keeps their rows), then the rest longest first (so no long cell starts last)."""

    def key(h):
        cell = jobs[h].cell
        ready_eval = cell.kind == "evaluate" and _ready(cell, finished)
        return (not ready_eval, -cell.cost)

    return sorted(todo, key=key)


def _ready(cell, finished) -> bool:
    return cell.source is None or cell.source.hash in finished


def _bar(total: int, progress: bool):
    if not progress:
        return None
    from tqdm import tqdm

    # The ETA is ours (eta.py: cost-calibrated, per worker), not tqdm's cells-per-second one.
    return tqdm(
        total=total,
        unit="cell",
        desc="cells to compute",
        dynamic_ncols=True,
        file=sys.stderr,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {n_fmt}/{total_fmt} [{elapsed}{postfix}]",
        postfix="ETA once a cell has finished or reported",
    )


def _eta_text(eta) -> str:
    from jaxlander.sweep.eta import format_duration

    now = time.perf_counter()
    left = eta.remaining(now)
    if left is None:
        return "ETA once a cell has finished or reported"
    return f"ETA {format_duration(left)}, {eta.work_done(now):.0%} of the work done"


def _report(job: Job, record: dict, stats: RunStats, eta, bar, log) -> None:
    stats.episodes += int(record.get("train_episodes", 0)) + int(record.get("eval_episodes", 0))
    stats.cell_seconds[job.cell.hash] = record.get("wall_time_s")
    ci = interval_text(record.get("ci_low"), record.get("ci_high"))
    line = (
        f"done {job.cell.label} ({job.cell.hash}): {record['mean']:.1f} {ci} over seeds "
        f"{record['seeds']} in {record['wall_time_s']:.1f}s; {episodes_text(record)}"
    )
    if bar is not None:
        bar.set_postfix_str(_eta_text(eta), refresh=False)
        bar.update(1)
        bar.write(line, file=sys.stderr)
    else:
        cells = stats.computed + len(eta.pending) + len(eta.queued) + len(eta.running)
        log(f"{line} [{stats.computed}/{cells} cells, {_eta_text(eta)}]")
