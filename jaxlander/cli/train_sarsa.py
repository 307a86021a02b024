"""python -m jaxlander train sarsa: a population of tabular Sarsa agents (the paper's first agent).

The parser names the schemes, schedules and defaults below without importing the modules that
define them (they import JAX); tests/test_cli.py checks each against its source.
"""

from __future__ import annotations

import argparse

from jaxlander.arguments import (
    float_range,
    int_range,
    nonnegative_int,
    parse_seeds,
    positive_int,
)
from jaxlander.cli.errors import checked_env, refused
from jaxlander.cli.run_args import add_run_args, fill_settings, finish_run, train_in_run_dir
from jaxlander.env.flags import add_env_args
from jaxlander.env.seeding import MAX_ENVS_PER_SEED

SCHEMES = ("5x4y", "7x5y", "3x3y", "1x1y", "naive")  # jaxlander.agents.discretize.SCHEMES
EPSILON_SCHEDULES = ("paper", "code")  # jaxlander.agents.sarsa.EPSILON_SCHEDULES
ENVS_PER_SEED = 16  # jaxlander.train.sarsa.DEFAULT_ENVS_PER_SEED

DESCRIPTION = """\
Train tabular Sarsa agents (the paper's first agent: a Q-table over a discretised state), one
per seed, all seeds at once; then score each greedily on --eval-episodes episodes it never
trained on (mean with a 95% confidence interval).

Writes into --out:
  agents/sarsa-SCHEME-seedK.npz  the trained agents (for evaluate, render and robustness)
  evaluation.json                the scores: per seed, and the mean over seeds with a 95% CI
  returns.csv                    the return of every training episode
  curve.png                      the training curve: means of 100-episode blocks, over seeds
  config.json, provenance.json   the settings; the command, code revision, versions, machine
While it runs: metrics.csv (one row per finished episode), checkpoint.npz and the one before
it (checkpoint.prev.npz), and run.json (the settings). Ctrl-C saves a checkpoint and stops;
`--resume OUT` continues the run exactly where it stopped (from the previous checkpoint if the
last one is damaged)."""

EPILOG = """\
examples:
  python -m jaxlander train sarsa --episodes 2000 --seeds 0,1,2 --out results/sarsa-2k
  python -m jaxlander train sarsa --noise 0.05 --out results/sarsa-noisy      # train under noise
  python -m jaxlander train sarsa --resume results/sarsa-2k                 # after Ctrl-C"""


def add_parser(algos) -> None:
    p = algos.add_parser(
        "sarsa",
        help="tabular Sarsa over a discretised state (the paper's agent)",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    d = {
        "scheme": "5x4y",
        "episodes": 10_000,
        "seeds": (0,),
        "alpha": 0.3,
        "gamma": 0.95,
        "epsilon_schedule": "paper",
        "envs_per_seed": ENVS_PER_SEED,
        "eval_episodes": 100,
        "bench_steps": 0,
    }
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
        "--episodes",
        type=positive_int,
        metavar="N",
        help="training episodes per seed (default 10000, the paper's)",
    )
    p.add_argument(
        "--scheme",
        choices=SCHEMES,
        metavar="SCHEME",
        help=f"how the state is discretised: the paper's aXbY schemes cut x into a bins and y "
        f"into b; 'naive' is its 10-equal-steps baseline; one of {', '.join(SCHEMES)} "
        f"(default 5x4y, the paper's choice)",
    )
    p.add_argument(
        "--alpha",
        type=float_range(0.0, 1.0, low_open=True, what="a step size"),
        help="learning rate, in (0, 1] (default 0.3, the paper's)",
    )
    p.add_argument(
        "--gamma",
        type=float_range(0.0, 1.0, what="a discount"),
        help="discount factor, in [0, 1] (default 0.95, the paper's)",
    )
    p.add_argument(
        "--epsilon-schedule",
        choices=EPSILON_SCHEDULES,
        help="how exploration falls over the episodes: 'paper' (as the paper describes; "
        "the default) or 'code' (as the authors' code did)",
    )
    p.add_argument(
        "--envs-per-seed",
        type=int_range(1, MAX_ENVS_PER_SEED),
        metavar="N",
        help=f"episodes each seed plays side by side, all updating its one table (default "
        f"{ENVS_PER_SEED}: faster; 1 is the paper's one-episode-at-a-time Sarsa exactly)",
    )
    p.add_argument(
        "--eval-episodes",
        type=positive_int,
        metavar="N",
        help="episodes of the final greedy evaluation, per seed (default 100)",
    )
    p.add_argument(
        "--bench-steps",
        type=nonnegative_int,
        metavar="N",
        help="for speed measurements: after training, step the same envs N times with "
        "random actions and record training vs bare env steps/s in provenance.json "
        "(default 0: off)",
    )
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_env_args(p)
    add_run_args(p, d)
    p.set_defaults(run=run)


def run(args) -> int:
    from jaxlander.train.evaluate import DEFAULT_EVAL_ENVS, evaluate_population

    # Everything is checked before the run folder is opened, the cheap checks before JAX starts.
    fill_settings(args, "sarsa")  # defaults, or the checkpoint's on --resume; nothing written yet
    options = checked_env(
        args, len(args.seeds) * args.envs_per_seed, min(args.eval_episodes, DEFAULT_EVAL_ENVS)
    )
    from jaxlander.analysis.outputs import write_training_outputs
    from jaxlander.train.sarsa import SarsaConfig, train_sarsa

    config = refused(
        SarsaConfig,
        scheme=args.scheme,
        episodes=args.episodes,
        alpha=args.alpha,
        gamma=args.gamma,
        epsilon_schedule=args.epsilon_schedule,
    )

    def train(run_dir):
        return train_sarsa(
            config,
            args.seeds,
            options,
            progress=not args.no_progress,
            envs_per_seed=args.envs_per_seed,
            bench_steps=args.bench_steps,
            backend=args.backend,
            run_dir=run_dir,
        )

    result, run_dir, code = train_in_run_dir(args, "sarsa", train)
    if code is not None:
        return code
    final = evaluate_population(
        {run.seed: run.agent for run in result.runs},
        episodes=args.eval_episodes,
        backend=args.backend,
        **options,
    )
    summary = write_training_outputs(
        args.out, result, final_evals=final, curve="blocks", name=f"sarsa-{args.scheme}"
    )
    finish_run(run_dir)
    for seed, ev in sorted(final.items()):
        print(f"seed {seed}: greedy {ev.score}")
    print(
        f"mean over seeds {summary['mean_over_seeds']:.1f}; "
        f"{result.env_steps} transitions in {result.wall_time_s:.0f} s -> {args.out}"
    )
    return 0
