"""python -m jaxlander robustness --cells CELL ... --agents A.npz ... --out DIR: the robustness
matrix."""

from __future__ import annotations

import argparse
import textwrap

from jaxlander.analysis.robustness_matrix import CONDITIONS
from jaxlander.arguments import add_documented_command, parse_seeds, positive_int, seed_int
from jaxlander.cli.errors import UsageError, refused, writable_folder

SUMMARY = "score saved agents under every test condition: a CSV and a heatmap"
DESCRIPTION = f"""\
Score trained agents under every test condition, as `evaluate` does (greedy, unseen
episodes), and write into --out:
  robustness.csv    one row per matrix row and condition: mean, 95% CI, each seed's mean, share
                    >= 200, mean length, and where the agents came from (sweep, cell, cell
                    label, training condition, training budget)
  robustness.png    a heatmap of the means, rows by conditions
  provenance.json   the command, code revision, versions, machine and settings

A row is a sweep cell (--cells results/SWEEP/cells/HASH: a finished train cell, one agent per
training seed) or a saved agent file (--agents). A cell's row evaluates each seed's agent on its
own held-out evaluation seed (the project's one rule) and reports the mean over seeds with a 95%
CI over the seed means; it is labelled with the cell's label, training condition, budget and
SWEEP/HASH. A file's row is one agent on evaluation seed --seed, its CI over episodes.

{textwrap.fill("The conditions: " + ", ".join(CONDITIONS) + ".", 92)}
(noise: sd of the noise on the x position seen; failure: probability the engine does nothing;
force_*: the paper's random-force regimes; combined: noise 0.05 + failure 0.2 + regular_11;
wind_15: gymnasium's own wind at power 15, which no agent trained on.)"""

EPILOG = """\
examples:
  python -m jaxlander robustness --cells results/forces/cells/* --out /tmp/forces-matrix
  python -m jaxlander robustness --agents results/agents/*.npz --out /tmp/agents-matrix"""


def _conditions(text: str) -> list[str]:
    names = [c.strip() for c in text.split(",") if c.strip()]
    unknown = [n for n in names if n not in CONDITIONS]
    if unknown or not names:
        raise argparse.ArgumentTypeError(
            f"unknown condition(s) {', '.join(unknown) or repr(text)}; "
            f"known: {', '.join(CONDITIONS)}"
        )
    return names


def add_parser(sub) -> None:
    p = add_documented_command(sub, "robustness", SUMMARY, DESCRIPTION, EPILOG)
    _add_source_args(p)
    _add_evaluation_args(p)
    p.set_defaults(run=run)


def _add_source_args(p: argparse.ArgumentParser) -> None:
    """The matrix's rows (--cells, --agents) and where it is written (--out)."""
    p.add_argument(
        "--cells",
        nargs="+",
        default=[],
        metavar="CELL",
        help="finished sweep train cells (results/SWEEP/cells/HASH), one row each: every "
        "seed's agent, the mean over seeds; their rows come first (default none; "
        "--cells and/or --agents is required)",
    )
    p.add_argument(
        "--agents",
        nargs="+",
        default=[],
        metavar="AGENT.npz",
        help="saved agents (OUT/agents/*.npz of `python -m jaxlander train`), one row each; "
        "their file names label the rows, so they must differ (default none)",
    )
    p.add_argument(
        "--out", required=True, metavar="DIR", help="the folder to write into (created if missing)"
    )


def _add_evaluation_args(p: argparse.ArgumentParser) -> None:
    """The matrix's columns (--conditions) and how each entry is scored."""
    p.add_argument(
        "--conditions",
        type=_conditions,
        default=None,
        metavar="LIST",
        help="a comma-separated subset of the conditions above (default: all)",
    )
    p.add_argument(
        "--episodes",
        type=positive_int,
        default=100,
        metavar="N",
        help="episodes per agent and condition (default 100)",
    )
    p.add_argument(
        "--seed",
        type=seed_int,
        default=0,
        help="which set of unseen episodes an --agents file plays, as in `evaluate` (default 0)",
    )
    p.add_argument(
        "--seeds",
        type=parse_seeds,
        default=None,
        metavar="LIST",
        help="which of each cell's training seeds to evaluate, e.g. 0 (default: all the cell "
        "has); a row of one seed has its CI over that seed's episodes",
    )
    p.add_argument(
        "--num-envs",
        type=positive_int,
        default=None,
        metavar="N",
        help="sub-envs the episodes are spread over (default 20, as in `evaluate`)",
    )
    p.add_argument(
        "--resume",
        action="store_true",
        help="keep the entries already in OUT/robustness.csv for the same cell or agent "
        "file, condition, seeds and --episodes; score only the missing ones",
    )


def sources(args) -> list:
    """The rows asked for: the cells, then the agent files; UsageError (one line) for a folder
    that is not a finished train cell, a seed a cell lacks, or repeated file names."""
    from jaxlander.analysis.robustness_matrix import AgentSource, check_labels, file_sources
    from jaxlander.sweep.cell_agents import cell_sources

    if not args.cells and not args.agents:
        raise UsageError(
            "nothing to score: give --cells (sweep cells) and/or --agents (saved agent files)"
        )
    rows = refused(cell_sources, args.cells)
    if args.seeds is not None:
        for row in rows:
            lacking = sorted(set(args.seeds) - set(row.agents))
            if lacking:
                raise UsageError(
                    f"--seeds {','.join(map(str, args.seeds))}: cell {row.path} has seeds "
                    f"{sorted(row.agents)}, not {lacking}"
                )
        rows = [
            AgentSource(r.label, {s: r.agents[s] for s in args.seeds}, r.path, r.about)
            for r in rows
        ]
    rows += refused(
        file_sources, args.agents, args.seed
    )  # file names label the matrix: they must differ
    refused(check_labels, rows)
    return rows


def run(args) -> int:
    from jaxlander.analysis.robustness_matrix import run_robustness

    writable_folder(args.out)
    rows = run_robustness(
        sources(args),
        args.out,
        conditions=args.conditions,
        episodes=args.episodes,
        num_envs=args.num_envs,
        resume=args.resume,
    )
    print(f"{len(rows)} entries -> {args.out}/robustness.csv, robustness.png")
    return 0
