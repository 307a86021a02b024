"""The command-line vocabulary every command shares: seeds, hidden sizes, env options, backends.

Each `type=` function here refuses a bad value while argparse parses it, so a mistake is
reported (one line naming the value and what is allowed, exit 2) before anything is imported,
trained or written. Nothing here imports JAX: `--help` and argument errors stay fast.
"""

from __future__ import annotations

import argparse
import math

from jaxlander.env.forces import FORCE_REGIMES
from jaxlander.env.mixture import ConditionMixture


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
    """An argparse type: a finite float in [low, high] ((low, high] with low_open); None: unbounded."""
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


def mixture_spec(text: str) -> list[dict]:
    """--mixture: a .toml file or an inline TOML list of tables -> the mixture's canonical list
    (JSON-friendly, so a checkpoint can store it and --resume compare it)."""
    try:
        return ConditionMixture.parse(text).to_list()
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


MIXTURE_HELP = (
    "draw every episode's condition from a mixture: each sub-env draws its noise, failure and "
    "force afresh at each reset, from a seeded stream of its own (a training run's returns.csv "
    "records each episode's). SPEC is a .toml file holding `mixture = [...]` (or [[mixture]] tables), or that "
    'list inline: \'[{weight = 2, force = "large"}, {noise = [0, 0.1], failure = [0, 0.3], '
    'force = ["none", "medium"]}]\'. Each table: weight (default 1), noise (an sd on x, or '
    "[low, high] drawn uniformly; default 0), failure (a probability or [low, high]; default 0), "
    "force (a regime, 'none', or a list to pick from uniformly; default 'none'). Replaces --noise, "
    "--failure and --force (default: no mixture)"
)


def add_env_args(parser: argparse.ArgumentParser, backend: bool = True) -> None:
    g = parser.add_argument_group(
        "environment (the paper's uncertainties; they combine; default: none)"
    )
    g.add_argument(
        "--noise",
        type=noise_sd,
        default=0.0,
        metavar="SD",
        help="add Gaussian noise with this standard deviation to the x position the agent "
        "sees (paper 0.05, the authors' code 0.1; default 0)",
    )
    g.add_argument(
        "--failure",
        type=probability,
        default=0.0,
        metavar="P",
        help="each step, the engine does nothing with probability P (paper 0.2; default 0)",
    )
    g.add_argument(
        "--force",
        default=None,
        metavar="REGIME",
        choices=tuple(FORCE_REGIMES),
        help=f"push the lander with a random force each step; REGIME is one of "
        f"{', '.join(FORCE_REGIMES)} (the paper's, weakest to strongest; default: none)",
    )
    g.add_argument("--mixture", type=mixture_spec, default=None, metavar="SPEC", help=MIXTURE_HELP)
    g.add_argument(
        "--wind",
        type=float_range(None),
        default=None,
        metavar="POWER",
        help="gymnasium's own wind at this power (gymnasium suggests 0 to 20; default: no wind)",
    )
    if backend:
        from jaxlander.env.backends import BACKEND_NAMES

        g.add_argument(
            "--backend",
            choices=BACKEND_NAMES,
            default="auto",
            help="which simulator steps the episodes; all but envpool give identical "
            "results, so this changes speed only: 'auto' (default: 'lean' where it "
            "supports the options, else 'gymnasium'), 'gymnasium' (the reference), "
            "'lean' (the same physics, faster), 'lean_mp' / 'gymnasium_mp' (split over "
            "2 processes), 'envpool' (needs pip install \".[envpool]\"; clean env only; "
            "statistically, not bitwise, equal)",
        )


def env_options(args: argparse.Namespace) -> dict:
    """The make_env keyword arguments named by the CLI flags (validated by make_env); the
    backend is separate (args.backend)."""
    options = {"noise": args.noise, "failure": args.failure, "force": args.force}
    if getattr(args, "mixture", None) is not None:
        options["mixture"] = args.mixture
    if getattr(args, "wind", None) is not None:
        options.update(enable_wind=True, wind_power=args.wind)
    return options
