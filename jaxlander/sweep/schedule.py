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
from dataclasses import dataclass, field
from pathlib import Path

from jaxlander.sweep.display import display_path, interval_text
from jaxlander.sweep.executors import make_executor
from jaxlander.sweep.run import cell_payload
from jaxlander.sweep.store import CellStore, find_elsewhere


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


def run_jobs(
    jobs: dict[str, Job],
    *,
    executor: str = "local",
    workers: int = 2,
    address: str | None = None,
    rerun: bool = False,
    cache: list[CellStore] = (),
    progress: bool = True,
    log=None,
    refresh_s: float = 5.0,
    compute: bool = True,
    status_every_s: float = 600.0,
) -> RunStats:
    """Run every job not finished yet; commit each result as it arrives. With compute=False,
    only copy finished cells from the cache and say what is left to compute. Without a
    progress bar, a line every `status_every_s` says what is running and the ETA."""
    from jaxlander.sweep.eta import Eta, eta_cells

    log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
    stats = RunStats()
    start = time.perf_counter()
    for store in {str(s.root): s for job in jobs.values() for s in job.stores}.values():
        store.clean_temporaries()
    then = "computing it again" if compute else "a run without --outputs-only computes it again"
    for h, job in jobs.items():
        for store in job.stores:
            store.prepare(h, job.cell.label, log, then)
    finished, copied, present = set(), {}, []
    if not rerun:
        for h, job in jobs.items():
            found, holder = _reuse(h, job, list(cache), stats, log)
            if not found:
                continue
            finished.add(h)
            if holder is None:
                present.append(h)
            else:
                copied[h] = holder
    stats.reused, stats.present = len(finished), len(present)
    todo = run_order([h for h in jobs if h not in finished], jobs, finished)
    for line in _plan_lines(jobs, todo, copied, present):
        log(line)
    if not todo or not compute:
        return stats
    eta = Eta(eta_cells({h: jobs[h] for h in todo}), todo, workers if executor != "inline" else 1)
    bar = _bar(len(todo), progress)
    runner = make_executor(executor, workers, address)
    # Running cells report their progress through files only where we share their disk.
    # (in the first store, not /tmp: a killed sweep's is removed by the next run's clean_temporaries)
    reports = jobs[todo[0]].stores[0].progress_folder() if executor == "local" else None
    running: dict = {}
    interrupted = False
    last_status = time.perf_counter()
    try:
        while todo or running:
            for h in [h for h in todo if _ready(jobs[h].cell, finished)]:
                todo.remove(h)
                cell = jobs[h].cell
                agents = None
                if cell.source is not None:
                    agents = jobs[cell.source.hash].stores[0].agent_files(cell.source.hash)
                payload = cell_payload(cell, agents)
                if reports is not None:
                    payload["progress_file"] = str(reports / f"{h}.json")
                running[runner.submit(payload)] = h
                eta.submitted(h, time.perf_counter())
            if not running:
                raise RuntimeError(f"cells waiting on sources that never finish: {todo}")
            for handle in runner.wait(list(running), timeout=refresh_s):
                h = running.pop(handle)
                files = runner.result(handle)
                for store in jobs[h].stores:
                    store.commit(h, files)
                    stats.origins[(h, str(store.root))] = {"origin": "computed", "from": None}
                finished.add(h)
                stats.computed += 1
                record = jobs[h].stores[0].record(h)
                eta.finished(h, time.perf_counter(), record.get("wall_time_s"))
                _report(jobs[h], record, stats, eta, bar, log)
            shares = _read_reports(eta, reports, list(running.values()))
            if bar is not None:
                bar.set_postfix_str(_eta_text(eta), refresh=True)
            elif time.perf_counter() - last_status >= status_every_s:
                last_status = time.perf_counter()
                log(_status_line(jobs, shares, eta))
    except BaseException:
        interrupted = True
        raise
    finally:
        runner.shutdown(interrupted=interrupted)
        if bar is not None:
            bar.close()
        if reports is not None:
            shutil.rmtree(reports, ignore_errors=True)
        stats.wall_s = time.perf_counter() - start
    return stats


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
        log(
            f"{line} [{stats.computed}/{stats.computed + len(eta.pending) + len(eta.queued) + len(eta.running)} "
            f"cells, {_eta_text(eta)}]"
        )
