"""python -m jaxlander train ALGO ...: each algorithm registers its own sub-subcommand.

An algorithm module exposes `add_parser(algo_subparsers)` and sets `run=` on its parser.
"""

from __future__ import annotations

import importlib

from jaxlander.arguments import add_documented_command

ALGORITHM_MODULES = (
    "jaxlander.cli.train_sarsa",
    "jaxlander.cli.train_dqn",
)

SUMMARY = "train agents (one per seed), score them and save them"
DESCRIPTION = """\
Train agents, one per seed (all seeds at once, in one process), score each greedily on
episodes it never trained on, and save everything into --out: the trained agents, every
training episode's return, a training curve, the scores, and the settings and command that
made them.

ALGO is `sarsa` (the paper's tabular agent) or `dqn` (a neural network; by default each seed
stops once it scores 200). Each has its own options: python -m jaxlander train ALGO --help."""

EPILOG = """\
examples:
  python -m jaxlander train dqn --seeds 0 --out results/quickstart
  python -m jaxlander train sarsa --episodes 2000 --seeds 0,1,2 --out results/sarsa-2k
  python -m jaxlander train sarsa --resume results/sarsa-2k     # after Ctrl-C"""


def add_parser(sub) -> None:
    p = add_documented_command(sub, "train", SUMMARY, DESCRIPTION, EPILOG)
    algos = p.add_subparsers(dest="algorithm", metavar="ALGO", required=True)
    for name in ALGORITHM_MODULES:
        try:
            module = importlib.import_module(name)
        except ModuleNotFoundError as exc:
            if exc.name != name:
                raise
            continue  # an algorithm not written yet
        module.add_parser(algos)
