"""python -m jaxlander.sweep NAME: run sweep NAME (or a sweep file) and write its results.

Each cell of the sweep file's grid is a population over --seeds (one train_* call with all
of them), run on a pool of --workers processes (or Ray tasks with --executor ray). Finished
cells are kept under OUT/cells/<hash>/ and skipped on the next run (--rerun recomputes), so
an interrupted sweep resumes where it stopped. A cell whose files do not verify against its
cell.json is named, moved to OUT/cells/.damaged/ and computed again. `paper` runs every sweep,
then the report.
`python -m jaxlander.sweep NAME --help` shows that sweep's grid, budgets and output folder.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from jaxlander.sweep.catalog import (
    FILE_SWEEPS,
    SWEEP_HELP,
    SWEEP_NAMES,
    UnknownSweep,
    default_root,
    is_path,
    paper_paths,
    sweep_path,
)
from jaxlander.train.arguments import parse_seeds

PROG = "python -m jaxlander.sweep"


def build_parser() -> argparse.ArgumentParser:
    listing = "\n".join(f"  {name:<15} {text}" for name, text in SWEEP_HELP.items())
    p = argparse.ArgumentParser(
        prog=PROG,
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog=f"sweeps:\n{listing}\n\nA path to a .toml sweep file is accepted as NAME too "
        f"(write your own grid).\n{PROG} NAME --help shows that sweep's grid, budgets and "
        f"output folder.",
    )
    p.add_argument(
        "name", metavar="NAME", help=f"one of: {', '.join(SWEEP_NAMES)}; or a .toml file"
    )
    p.add_argument(
        "--seeds", type=parse_seeds, default=(0, 1, 2), help="population seeds (default 0,1,2)"
    )
    p.add_argument("--workers", type=int, default=2, help="cells run at once (default 2)")
    p.add_argument(
        "--executor",
        choices=("local", "ray", "inline"),
        default="local",
        help="local: process pool (spawn); ray: Ray tasks; inline: this process",
    )
    p.add_argument(
        "--address", default=None, help="Ray cluster address (default RAY_ADDRESS or a local Ray)"
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        help="output folder (default results/NAME; with --quick results/quick/NAME; "
        "for paper the folder that holds one folder per sweep)",
    )
    p.add_argument(
        "--quick", action="store_true", help="small budgets from each file's [quick] table"
    )
    p.add_argument("--rerun", action="store_true", help="recompute finished cells")
    p.add_argument(
        "--outputs-only",
        action="store_true",
        help="compute nothing: write summary.csv, figures and provenance.json from the cells "
        "finished so far (figure titles and provenance say how many are missing); "
        "exit 2, naming them, if any cell is missing",
    )
    p.add_argument("--no-progress", dest="progress", action="store_false", help="no progress bar")
    return p


def _name_in(argv: list[str], parser: argparse.ArgumentParser) -> str | None:
    """The NAME positional of argv, without parsing (argparse would act on --help first)."""
    takes_value = {
        o for a in parser._actions if a.option_strings and a.nargs != 0 for o in a.option_strings
    }
    tokens = iter(argv)
    for token in tokens:
        if token == "--":
            return next(tokens, None)
        if token.startswith("-"):
            if token in takes_value:
                next(tokens, None)
            continue
        return token
    return None


def _default_out(name: str, path: Path | None, quick: bool) -> Path:
    return default_root(quick) if name == "paper" else default_root(quick) / path.stem


def main(argv: list[str] | None = None) -> int:
    import signal

    from jaxlander.provenance import pin_revision

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    name = _name_in(argv, parser)
    if name is not None and any(a in ("-h", "--help") for a in argv):
        if name == "paper" or name in FILE_SWEEPS or is_path(name):
            from jaxlander.sweep.describe import sweep_help

            try:
                print(sweep_help(name))
            except (UnknownSweep, ValueError) as exc:  # SweepConfigError is a ValueError
                print(f"{PROG}: error: {exc}", file=sys.stderr)
                return 2
            return 0
    pin_revision()
    # A shell starts background jobs with SIGINT ignored, and Python keeps that; restore the
    # handler so `kill -INT` stops a backgrounded sweep as cleanly as Ctrl-C does.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    args = parser.parse_args(argv)
    try:
        paths = paper_paths() if args.name == "paper" else [sweep_path(args.name)]
    except UnknownSweep as exc:
        parser.error(str(exc))
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    from jaxlander.io import WriteError
    from jaxlander.sweep.config import SweepConfigError
    from jaxlander.sweep.executors import pin_worker_env
    from jaxlander.sweep.lock import SweepBusy

    pin_worker_env()  # before jax is imported here (inline executor)
    try:
        if args.name == "paper":
            root = args.out or default_root(args.quick)
            _, missing = run_sweeps(paths, root, args)
            from jaxlander.sweep.report import write_report

            report = write_report(root)
            print(f"report -> {report}", file=sys.stderr)
        else:
            out = args.out or _default_out(args.name, paths[0], args.quick)
            _, missing = run_sweeps(paths, None, args, single_out=out)
    except (SweepConfigError, SweepBusy, WriteError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(
            "interrupted: finished cells are kept; run the same command again to resume",
            file=sys.stderr,
        )
        return 130
    if missing:  # only --outputs-only leaves cells missing
        print(
            f"error: {missing} cell{'s' * (missing > 1)} missing (named above); the outputs hold the "
            f"rest; run without --outputs-only to compute them",
            file=sys.stderr,
        )
        return 2
    return 0


def run_sweeps(
    paths: list[Path], root: Path | None, args, *, single_out: Path | None = None
) -> tuple[list[Path], int]:
    """Validate every cell of every file, lock the output folders, run all the cells on one
    executor, then write each sweep's outputs: (the output folders, grid cells missing)."""
    from jaxlander.io import temporary_files
    from jaxlander.sweep.config import load_sweep
    from jaxlander.sweep.display import display_path
    from jaxlander.sweep.figures import check_figures
    from jaxlander.sweep.lock import SweepLocks
    from jaxlander.sweep.schedule import collect_jobs, run_jobs
    from jaxlander.sweep.store import CellStore, project_stores

    start = time.perf_counter()
    plans = []
    for path in paths:
        spec = load_sweep(path)
        out = single_out or (root / spec.name)
        cells = spec.cells(args.seeds, quick=args.quick)
        check_figures(
            spec, cells, quick=args.quick
        )  # --quick drops categories the paper's values name
        plans.append((spec, out, CellStore(out / "cells"), cells))
    log = lambda msg: print(msg, file=sys.stderr, flush=True)
    with SweepLocks([out for _, out, _, _ in plans], log=log):
        for _, out, _, _ in plans:  # half-written outputs of a killed run (summary.csv, figures)
            for tmp in temporary_files(out):
                tmp.unlink(missing_ok=True)
        jobs = collect_jobs([(store, cells) for _, _, store, cells in plans])
        # Reuse only from the project's own results: the shipped sweeps' stores beside OUT.
        cache = project_stores(
            single_out.parent if single_out else root,
            FILE_SWEEPS,
            exclude=[st.root for _, _, st, _ in plans],
        )
        names = ", ".join(spec.name for spec, _, _, _ in plans)
        log(
            f"sweep{'s' * (len(plans) > 1)} {names} -> "
            f"{display_path(root) if single_out is None else display_path(single_out)}: seeds {list(args.seeds)}, "
            f"{args.executor} executor, {args.workers} worker(s)"
            + (
                f"; reusing finished cells from {', '.join(display_path(s.root) for s in cache)}"
                if cache
                else ""
            )
        )
        stats = run_jobs(
            jobs,
            executor=args.executor,
            workers=args.workers,
            address=args.address,
            rerun=args.rerun,
            cache=cache,
            progress=args.progress,
            log=log,
            compute=not args.outputs_only,
        )
        wall = time.perf_counter() - start
        outs, missing = [], 0
        from jaxlander.sweep.figures import write_figures
        from jaxlander.sweep.outputs import write_provenance, write_summary

        for spec, out, store, cells in plans:
            grid = len(cells)
            lost = [c for c in cells if not store.done(c.hash)]  # none unless --outputs-only
            if lost:
                log(
                    f"{spec.name}: cannot use {len(lost)} of {grid} cells (not computed yet, or damaged "
                    f"and moved aside): " + ", ".join(f"{c.label} ({c.hash})" for c in lost)
                )
                missing += len(lost)
            cells = [c for c in cells if c not in lost]
            partial = (
                f" [partial: {grid - len(cells)} of {grid} cells not run yet]"
                if len(cells) < grid
                else ""
            )
            records = {c.hash: store.record(c.hash) for c in cells}
            write_summary(out / "summary.csv", cells, records)
            write_figures(out, spec, cells, records, store, quick=args.quick, note=partial)
            write_provenance(
                out,
                spec,
                cells,
                stats,
                seeds=args.seeds,
                quick=args.quick,
                store=store,
                executor=args.executor,
                workers=args.workers,
                wall_s=wall,
                records=records,
                missing=grid - len(cells),
            )
            log(f"{spec.name}: {len(cells)} grid cells{partial} -> {display_path(out)}/summary.csv")
            outs.append(out)
    log(f"{len(jobs)} cells: {stats.computed} computed, {stats.reused} reused, {wall:.1f}s")
    return outs, missing


if __name__ == "__main__":
    sys.exit(main())
