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
from pathlib import Path

from jaxlander.arguments import documented_parser, parse_seeds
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
from jaxlander.sweep.sweep_options import EXECUTORS, ExecutorChoice, SweepOptions

PROG = "python -m jaxlander.sweep"


def build_parser() -> argparse.ArgumentParser:
    listing = "\n".join(f"  {name:<15} {text}" for name, text in SWEEP_HELP.items())
    p = documented_parser(
        PROG,
        __doc__,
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
        choices=EXECUTORS,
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


def sweep_options(args: argparse.Namespace) -> SweepOptions:
    """The parsed command line as the driver's typed options."""
    return SweepOptions(
        seeds=args.seeds,
        quick=args.quick,
        rerun=args.rerun,
        outputs_only=args.outputs_only,
        progress=args.progress,
        where=ExecutorChoice(executor=args.executor, workers=args.workers, address=args.address),
    )


def _sweep_help(argv: list[str], parser: argparse.ArgumentParser) -> int | None:
    """`NAME --help` for a sweep NAME: print its grid, budgets and output folder (exit status);
    None for any other command line."""
    name = _name_in(argv, parser)
    if name is None or not any(a in ("-h", "--help") for a in argv):
        return None
    if not (name == "paper" or name in FILE_SWEEPS or is_path(name)):
        return None
    from jaxlander.sweep.describe import sweep_help

    try:
        print(sweep_help(name))
    except (UnknownSweep, ValueError) as exc:  # SweepConfigError is a ValueError
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    return 0


def _restore_interrupt() -> None:
    """A shell starts background jobs with SIGINT ignored, and Python keeps that; restore the
    handler so `kill -INT` stops a backgrounded sweep as cleanly as Ctrl-C does."""
    import signal

    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)


def main(argv: list[str] | None = None) -> int:
    from jaxlander.provenance import pin_revision

    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser()
    described = _sweep_help(argv, parser)
    if described is not None:
        return described
    pin_revision()
    _restore_interrupt()
    args = parser.parse_args(argv)
    try:
        paths = paper_paths() if args.name == "paper" else [sweep_path(args.name)]
    except UnknownSweep as exc:
        parser.error(str(exc))
    if args.workers < 1:
        parser.error(f"--workers must be >= 1, got {args.workers}")
    from jaxlander.sweep.executors import pin_worker_env

    pin_worker_env()  # before jax is imported here (inline executor)
    return _run(args, paths, sweep_options(args))


def _run(args: argparse.Namespace, paths: list[Path], options: SweepOptions) -> int:
    """Run the sweeps (and, for `paper`, write the report); the exit status."""
    from jaxlander.io import WriteError
    from jaxlander.sweep.config import SweepConfigError
    from jaxlander.sweep.driver import run_sweeps
    from jaxlander.sweep.lock import SweepBusy

    try:
        if args.name == "paper":
            root = args.out or default_root(args.quick)
            _, missing = run_sweeps(paths, root, options)
            from jaxlander.report.paper_report import write_report

            report = write_report(root)
            print(f"report -> {report}", file=sys.stderr)
        else:
            out = args.out or _default_out(args.name, paths[0], args.quick)
            _, missing = run_sweeps(paths, None, options, single_out=out)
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
            f"error: {missing} cell{'s' * (missing > 1)} missing (named above); the outputs "
            f"hold the rest; run without --outputs-only to compute them",
            file=sys.stderr,
        )
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
