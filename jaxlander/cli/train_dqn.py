"""python -m jaxlander train dqn: train a population of DQN seeds, evaluate and save them.

The parser names the presets and their defaults below without importing the module that
defines them (it imports JAX and Flax); tests/test_cli.py checks them against PRESETS.
"""

from __future__ import annotations

import argparse
import sys

from jaxlander.arguments import (
    int_range,
    parse_hidden,
    parse_seeds,
    positive_int,
)
from jaxlander.cli.errors import checked_env, refused
from jaxlander.cli.run_args import add_run_args, fill_settings, finish_run, train_in_run_dir
from jaxlander.env.flags import add_env_args
from jaxlander.env.seeding import MAX_ENVS_PER_SEED

# jaxlander.train.dqn_config.PRESETS: the settings the help text quotes
PRESETS = {
    "fast": {"hidden": (128, 128), "envs_per_seed": 8, "total_steps": 300_000},
    "paper": {"hidden": (128, 128), "envs_per_seed": 1, "total_steps": 300_000},
    "paper-code": {"hidden": (128, 128), "envs_per_seed": 1, "total_steps": 300_000},
}

DESCRIPTION = """\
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
  config.json, provenance.json   the settings; the command, code revision, versions, machine
While it runs: metrics.csv (one row per finished episode), checkpoint.npz and the one before
it (checkpoint.prev.npz), and run.json (the settings). Ctrl-C saves a checkpoint and stops;
`--resume OUT` continues the run exactly where it stopped (from the previous checkpoint if the
last one is damaged)."""

EPILOG = """\
examples:
  python -m jaxlander train dqn --seeds 0 --out results/quickstart
  python -m jaxlander train dqn --preset paper --hidden 64 --seeds 0,1,2 --out results/dqn-64
  python -m jaxlander train dqn --failure 0.2 --out results/dqn-failure     # train under failures"""


def _per_preset(field: str) -> str:
    values = {name: p[field] for name, p in PRESETS.items()}
    if field == "hidden":
        values = {name: "-".join(map(str, v)) for name, v in values.items()}
    if len(set(values.values())) == 1:
        return str(next(iter(values.values())))
    return ", ".join(f"{name} {v}" for name, v in values.items())


def add_parser(algos) -> None:
    p = algos.add_parser(
        "dqn",
        help="DQN: a neural network with experience replay",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument(
        "--out",
        metavar="DIR",
        help="the folder to write into (created if missing); required unless --resume",
    )
    p.add_argument(
        "--seeds",
        type=parse_seeds,
        metavar="SEEDS",
        help="one agent per seed, e.g. 0,1,2 or 0-4 (default 0)",
    )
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
        help=f"stop a seed after this many env steps at most (default {_per_preset('total_steps')})",
    )
    p.add_argument(
        "--envs-per-seed",
        type=int_range(1, MAX_ENVS_PER_SEED),
        metavar="N",
        help=f"episodes each seed plays side by side (default: the preset's, "
        f"{_per_preset('envs_per_seed')})",
    )
    p.add_argument(
        "--no-stop-on-solve",
        action="store_true",
        help="keep training a seed after it scores 200, to --total-steps",
    )
    p.add_argument(
        "--eval-episodes",
        type=positive_int,
        metavar="N",
        help="episodes of the final greedy evaluation, per seed (default 100)",
    )
    p.add_argument(
        "--sync-dispatch",
        action="store_true",
        help="run each JAX computation on the calling thread (JAX's CPU async dispatch "
        "off); changes speed, not results",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_env_args(p)
    add_run_args(
        p,
        {
            "preset": "fast",
            "hidden": None,
            "seeds": (0,),
            "total_steps": None,
            "envs_per_seed": None,
            "no_stop_on_solve": False,
            "eval_episodes": 100,
        },
    )
    p.set_defaults(run=run)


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
    fill_settings(args, "dqn")  # defaults, or the checkpoint's on --resume; nothing written yet
    from jaxlander.analysis.outputs import write_training_outputs
    from jaxlander.train.dqn import preset, train_dqn
    from jaxlander.train.evaluate import DEFAULT_EVAL_ENVS, evaluate_population
    from jaxlander.train.xla_threads import set_async_dispatch

    if args.sync_dispatch:
        set_async_dispatch(False)
    config = refused(preset, args.preset, **overrides(args))
    options = checked_env(
        args, len(args.seeds) * config.envs_per_seed, min(args.eval_episodes, DEFAULT_EVAL_ENVS)
    )

    def train(run_dir):
        return train_dqn(
            config,
            args.seeds,
            options,
            progress=not args.no_progress,
            backend=args.backend,
            run_dir=run_dir,
        )

    result, run_dir, code = train_in_run_dir(args, "dqn", train)
    if code is not None:
        return code
    if not args.no_progress:
        print(
            f"final evaluation of seeds {list(args.seeds)}: {args.eval_episodes} greedy episodes each "
            f"on held-out env seeds ...",
            file=sys.stderr,
            flush=True,
        )
    finals = evaluate_population(
        {run.seed: run.agent for run in result.runs},
        episodes=args.eval_episodes,
        backend=args.backend,
        **options,
    )
    name = "dqn-" + "-".join(str(h) for h in config.hidden)
    summary = write_training_outputs(
        args.out, result, final_evals=finals, curve="rolling", name=name
    )
    finish_run(run_dir)
    for seed, ev in sorted(finals.items()):
        solve = result.extra["solve"][str(seed)]
        when = (
            f"solved at {solve['wall_s']:.1f} s, {solve['env_steps']} steps"
            if solve
            else "not solved in training"
        )
        print(f"seed {seed}: greedy {ev.score} over {ev.returns.size} episodes ({when})")
    print(
        f"mean over seeds {summary['mean_over_seeds']:.1f}, {summary['seeds_solved']}/{len(finals)} "
        f"solved, {result.wall_time_s:.1f} s, {result.extra['steps_per_s']:.0f} env steps/s -> {args.out}"
    )
    return 0
