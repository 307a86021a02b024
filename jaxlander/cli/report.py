"""python -m jaxlander report: results/REPORT.md, the paper's claims beside our sweep numbers."""

from __future__ import annotations

from pathlib import Path

from jaxlander.arguments import add_documented_command
from jaxlander.cli.errors import UsageError

SUMMARY = "write results/REPORT.md: the paper's claims beside our sweep results"
DESCRIPTION = """\
Write a Markdown report of the paper's claims beside this project's numbers, with a verdict
for each, from the outputs of the paper's sweeps (python -m jaxlander.sweep paper) under
--root. Sweeps not run yet are listed as missing. Runs nothing; reads ROOT/*/summary.csv and
provenance.json and writes one file, ROOT/REPORT.md unless --out says otherwise."""


def add_parser(sub) -> None:
    p = add_documented_command(sub, "report", SUMMARY, DESCRIPTION)
    p.add_argument(
        "--root",
        type=Path,
        default=Path("results"),
        metavar="DIR",
        help="the folder holding one folder per sweep (default results; results/quick for "
        "sweeps run with --quick)",
    )
    p.add_argument(
        "--out",
        type=Path,
        default=None,
        metavar="FILE.md",
        help="where to write the report (default ROOT/REPORT.md)",
    )
    p.set_defaults(run=run)


def run(args) -> int:
    from jaxlander.report.paper_report import write_report

    if not args.root.is_dir():
        raise UsageError(
            f"--root {args.root}: no such folder; give the folder holding the sweeps' "
            f"outputs (results, or results/quick for --quick sweeps)"
        )
    path = write_report(args.root, out=args.out)
    print(f"report -> {path}")
    return 0
