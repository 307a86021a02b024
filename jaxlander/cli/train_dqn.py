"""python -m jaxlander train dqn: train a population of DQN seeds, evaluate and save them.

The parser names the presets and their defaults below without importing the module that
defines them (it imports JAX and Flax); tests/cli/test_cli.py checks them against PRESETS.
"""

from __future__ import annotations

import sys

from jaxlander.arguments import (
    parse_hidden,
    positive_int,
)
from jaxlander.cli import run_args
from jaxlander.cli.errors import checked_env, refused

# jaxlander.train.dqn_config.PRESETS: the settings the help text quotes
PRESETS = {
    "fast": {"hidden": (128, 128), "envs_per_seed": 8, "total_steps": 300_000},
    "paper": {"hidden": (128, 128), "envs_per_seed": 1, "total_steps": 300_000},
    "paper-code": {"hidden": (128, 128), "envs_per_seed": 1, "total_steps": 300_000},
}

# The settings flags' defaults (run_args.add_run_args: a resumed run tells the flags given
# from these)
SETTINGS_DEFAULTS = {
    "preset": "fast",
    "hidden": None,
    "seeds": (0,),
    "total_steps": None,
    "envs_per_seed": None,
    "no_stop_on_solve": False,
    "eval_episodes": 100,
}

SUMMARY = "DQN: a neural network with experience replay"  # its line in `train --help`

DESCRIPTION = (
    """\
Train DQN agents (a neural network with experience replay; Double DQN and a target network
in the default preset), one per seed, all seeds at once. Whenever a seed's recent training
returns look promising, its greedy policy is evaluated on 100 unseen episodes; a seed stops
once it scores 200 there (LunarLander's "solved"), unless --no-stop-on-solve. Then each seed
is scored greedily on --eval-episodes episodes it never trained on (mean with a 95%
confidence interval).

Writes into --out:
  agents/dqn-WIDTHS-seedK.npz    the trained agents (e.g. dqn-128-128-seed0.npz; for evaluate,
                                 render and robustness)
  evaluation.json                the final scores: per seed, and the mean over seeds with a 95% CI
  evaluations.csv                the evaluations made during training
  returns.csv                    the return of every training episode
  curve.png                      the training curve: mean of the last 100 episodes, over seeds
"""
    + run_args.RUN_FOLDER_FILES
)

EPILOG = """\
examples:
  python -m jaxlander train dqn --seeds 0 --out results/quickstart
  python -m jaxlander train dqn --preset paper --hidden 64 --seeds 0,1,2 --out results/dqn-64
  python -m jaxlander train dqn --failure 0.2 --out results/dqn-failure     # train under \
failures"""


def _per_preset(field: str) -> str:
    values = {name: p[field] for name, p in PRESETS.items()}
    if field == "hidden":
        values = {name: "-".join(map(str, v)) for name, v in values.items()}
    if len(set(values.values())) == 1:
        return str(next(iter(values.values())))
    return ", ".join(f"{name} {v}" for name, v in values.items())


def add_parser(algos) -> None:
    p = run_args.add_train_parser(algos, "dqn", SUMMARY, DESCRIPTION, EPILOG)
    p.add_argument(
        "--preset",
        choices=tuple(PRESETS),
        help="the settings to start from: 'fast' (the default: tuned to solve quickly on a "
        "CPU), 'paper' (as the paper describes), 'paper-code' (as the authors' code did)",
    )
    p.add_argument(
        "--hidden",
        type=parse_hidden,
        metavar="WIDTHS",
        help=f"hidden layer widths: '128' means two layers of 128, '64,32' one of 64 then one "
        f"of 32 (default {_per_preset('hidden')}; the paper compares 64, 128 and 256)",
    )
    p.add_argument(
        "--total-steps",
        type=positive_int,
        metavar="N",
        help=f"stop a seed after this many env steps at most (default "
        f"{_per_preset('total_steps')})",
    )
    run_args.add_envs_per_seed(p, f" (default: the preset's, {_per_preset('envs_per_seed')})")
    p.add_argument(
        "--no-stop-on-solve",
        action="store_true",
        help="keep training a seed after it scores 200, to --total-steps",
    )
    run_args.add_eval_episodes(p)
    p.add_argument(
        "--sync-dispatch",
        action="store_true",
        help="run each JAX computation on the calling thread (JAX's CPU async dispatch "
        "off); changes speed, not results",
    )
    run_args.add_run_args(p, SETTINGS_DEFAULTS, run)


def overrides(args) -> dict:
    o = {}
    if args.hidden is not None:
        o["hidden"] = args.hidden
    if args.total_steps is not None:
        o["total_steps"] = args.total_steps
    if args.envs_per_seed is not None:
        o["envs_per_seed"] = args.envs_per_seed
    if args.no_stop_on_solve:
        o["stop_on_solve"] = False
    return o


def run(args) -> int:
    # Everything is checked before the run folder is opened, the cheap checks before JAX starts.
    # The settings: defaults, or the checkpoint's on --resume; nothing written yet.
    run_args.fill_settings(args, "dqn")
    from jaxlander.train.dqn_trainer import preset, train_dqn
    from jaxlander.train.eval_protocol import DEFAULT_EVAL_ENVS
    from jaxlander.train.xla_threads import set_async_dispatch

    if args.sync_dispatch:
        set_async_dispatch(False)
    config = refused(preset, args.preset, **overrides(args))
    options = checked_env(
        args, len(args.seeds) * config.envs_per_seed, min(args.eval_episodes, DEFAULT_EVAL_ENVS)
    )

    result, run_dir, code = run_args.train_in_run_dir(args, "dqn", train_dqn, config, options)
    if code is not None:
        return code
    if not args.no_progress:
        print(
            f"final evaluation of seeds {list(args.seeds)}: {args.eval_episodes} greedy "
            f"episodes each on held-out env seeds ...",
            file=sys.stderr,
            flush=True,
        )
    name = "dqn-" + "-".join(str(h) for h in config.hidden)
    finals, summary = run_args.evaluate_and_write(
        args, result, run_dir, options, curve="rolling", name=name
    )
    for seed, ev in sorted(finals.items()):
        solve = result.extra["solve"][str(seed)]
        when = (
            f"solved at {solve['wall_s']:.1f} s, {solve['env_steps']} steps"
            if solve
            else "not solved in training"
        )
        print(f"seed {seed}: greedy {ev.score} over {ev.returns.size} episodes ({when})")
    print(
        f"mean over seeds {summary['mean_over_seeds']:.1f}, "
        f"{summary['seeds_solved']}/{len(finals)} solved, {result.wall_time_s:.1f} s, "
        f"{result.extra['steps_per_s']:.0f} env steps/s -> {args.out}"
    )
    return 0
