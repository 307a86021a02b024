"""The command-line vocabulary every command shares: bounded numbers, seeds, hidden sizes, and
the parsers whose description and epilog are printed as written (line breaks kept).

Each `type=` function here refuses a bad value while argparse parses it, so a mistake is
reported (one line naming the value and what is allowed, exit 2) before anything is imported,
trained or written. Nothing here imports JAX: `--help` and argument errors stay fast. The env's
flags (--noise, --failure, --force, --mixture, --wind, --backend) are in jaxlander.env.flags.
"""

from __future__ import annotations

import argparse
import json
import math


def int_range(low: int, high: int | None = None):
    """An argparse type: an int in [low, high] (no upper bound when high is None)."""
    allowed = f"an int >= {low}" if high is None else f"an int from {low} to {high}"

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = None
        if value is None or value < low or (high is not None and value > high):
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}")
        return value

    return parse


def float_range(
    low: float | None = None,
    high: float | None = None,
    *,
    low_open: bool = False,
    what: str = "a number",
):
    """An argparse type: a finite float in [low, high] ((low, high] with low_open); None:
    unbounded."""
    left = "(" if low_open else "["
    if low is not None and high is not None:
        allowed = f"{what} in {left}{low:g}, {high:g}]"
    elif low is not None:
        allowed = f"{what} {'>' if low_open else '>='} {low:g}"
    elif high is not None:
        allowed = f"{what} <= {high:g}"
    else:
        allowed = f"a finite {what.removeprefix('a ')}"

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            value = math.nan
        ok = (
            math.isfinite(value)
            and (high is None or value <= high)
            and (low is None or (value > low if low_open else value >= low))
        )
        if not ok:
            raise argparse.ArgumentTypeError(f"must be {allowed}, got {text!r}")
        return value

    return parse


positive_int = int_range(1)
nonnegative_int = int_range(0)
seed_int = int_range(0, 10**6 - 1)  # jaxlander.env.seeding: seeds are in [0, 10**6)
noise_sd = float_range(0.0, what="a standard deviation")
probability = float_range(0.0, 1.0, what="a probability")


positive_float = float_range(0.0, low_open=True)


def names_from(allowed, what: str):
    """An argparse type: a comma-separated list of distinct names from `allowed`."""

    def parse(text: str) -> tuple[str, ...]:
        names = tuple(t.strip() for t in text.split(",") if t.strip())
        bad = [n for n in names if n not in allowed]
        if not names or bad or len(set(names)) != len(names):
            raise argparse.ArgumentTypeError(
                f"{what} must be distinct names from {list(allowed)}, got {text!r}"
            )
        return names

    return parse


def positive_ints(text: str) -> tuple[int, ...]:
    """An argparse type: comma-separated ints >= 1, e.g. '8,16,32'."""
    try:
        return tuple(positive_int(t) for t in text.split(","))
    except argparse.ArgumentTypeError:
        raise argparse.ArgumentTypeError(
            f"must be comma-separated ints >= 1, got {text!r}"
        ) from None


def json_object(text: str) -> dict:
    """An argparse type: a JSON object, e.g. '{"note": "rerun"}'."""
    try:
        value = json.loads(text)
    except ValueError:
        value = None
    if not isinstance(value, dict):
        raise argparse.ArgumentTypeError(
            f'must be a JSON object such as \'{{"note": "rerun"}}\', got {text!r}'
        )
    return value


def parse_seeds(text: str) -> tuple[int, ...]:
    """'0,1,2' or '0-4' -> (0, 1, 2[, 3, 4])."""
    seeds: list[int] = []
    try:
        for part in text.split(","):
            part = part.strip()
            if "-" in part:
                lo, hi = part.split("-")
                seeds.extend(range(int(lo), int(hi) + 1))
            elif part:
                seeds.append(int(part))
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"seeds must look like '0,1,2' or '0-4', got {text!r}"
        ) from None
    if not seeds or len(set(seeds)) != len(seeds) or min(seeds) < 0 or max(seeds) >= 10**6:
        raise argparse.ArgumentTypeError(
            f"seeds must be distinct ints from 0 to 999999, got {text!r}"
        )
    return tuple(seeds)


def parse_hidden(text: str) -> tuple[int, ...]:
    """'128' -> (128, 128) (the paper's two layers); '64,32' -> (64, 32)."""
    try:
        sizes = tuple(int(p) for p in text.split(","))
    except ValueError:
        sizes = ()
    if not sizes or min(sizes) < 1:
        raise argparse.ArgumentTypeError(
            f"--hidden must look like '128' or '128,128', got {text!r}"
        )
    return sizes * 2 if len(sizes) == 1 else sizes


def add_agent_path(parser: argparse.ArgumentParser) -> None:
    """The positional AGENT.npz of the commands that take one saved agent."""
    parser.add_argument(
        "path",
        metavar="AGENT.npz",
        help="a saved agent: OUT/agents/*.npz of `python -m jaxlander train`",
    )


def documented_parser(prog: str, description: str, **options) -> argparse.ArgumentParser:
    """A command's parser that prints its description (and any epilog) as written."""
    return argparse.ArgumentParser(
        prog=prog,
        description=description,
        formatter_class=argparse.RawDescriptionHelpFormatter,
        **options,
    )


def add_documented_command(
    subparsers, name: str, summary: str, description: str, epilog: str | None = None
) -> argparse.ArgumentParser:
    """Subcommand `name` (`summary`: its line in the parent's --help), printing its description
    and epilog as written."""
    return subparsers.add_parser(
        name,
        help=summary,
        description=description,
        epilog=epilog,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
