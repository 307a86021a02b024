"""The env's command-line flags, which every command that makes an env shares: --noise,
--failure, --force, --mixture, --wind, --backend, and the make_env options they name.

Like jaxlander.arguments (the `type=` functions), nothing here imports JAX or gymnasium, so
`--help` and argument errors stay fast.
"""

from __future__ import annotations

import argparse

from jaxlander.arguments import float_range, noise_sd, probability
from jaxlander.env.forces import FORCE_REGIMES
from jaxlander.env.mixture import ConditionMixture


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
    "records each episode's). SPEC is a .toml file holding `mixture = [...]` (or [[mixture]] "
    "tables), or that "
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
