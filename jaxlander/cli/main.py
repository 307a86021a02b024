"""python -m jaxlander: train, evaluate and inspect LunarLander agents.

Each subcommand lives in its own module exposing `add_parser(subparsers)`, which registers
the subcommand with `set_defaults(run=...)`. Building the parser and parsing import no JAX,
Flax, matplotlib or Ray: the commands import them in `run` (tests/cli/test_cli.py checks).
A user's mistake ends in one line on stderr and exit code 2 (jaxlander/cli/errors.py).
"""

from __future__ import annotations

import argparse
import importlib
import sys

from jaxlander.cli.errors import Parser, user_errors

# Modules that register subcommands; listed here so `--help` shows them all.
COMMAND_MODULES = (
    "jaxlander.cli.train",
    "jaxlander.cli.evaluate",
    "jaxlander.cli.render",
    "jaxlander.cli.robustness",
    "jaxlander.cli.report",
)

DESCRIPTION = """\
Train and test reinforcement-learning agents on gymnasium's LunarLander-v3 under the
uncertainties of Gadgil, Xin and Xu (2020): noisy position readings, engine failures and
random forces. Learning runs in JAX, on the CPU."""

EPILOG = """\
examples:
  python -m jaxlander train dqn --seeds 0 --out results/quickstart
  python -m jaxlander evaluate results/quickstart/agents/dqn-128-128-seed0.npz --noise 0.05
  python -m jaxlander render results/quickstart/agents/dqn-128-128-seed0.npz --out landing.gif

`python -m jaxlander COMMAND --help` lists a command's options and what it writes.
The paper's experiments and the speed benchmarks have their own commands:
python -m jaxlander.sweep --help and python -m jaxlander.bench --help."""


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(
        prog="python -m jaxlander",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        importlib.import_module(name).add_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    import signal

    from jaxlander.provenance import pin_revision

    parser = build_parser()
    args = parser.parse_args(argv)
    pin_revision()
    # A shell starts background jobs with SIGINT ignored and Python keeps that; restore it so
    # `kill -INT` on a backgrounded run saves a checkpoint as Ctrl-C does.
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        return int(args.run(args) or 0)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if not isinstance(exc, user_errors()):
            raise  # a bug: the traceback is wanted
        prog = " ".join(filter(None, (parser.prog, args.command, getattr(args, "algorithm", None))))
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return 2
