"""python -m jaxlander train sarsa: a population of tabular Sarsa agents (the paper's first agent).

The parser names the schemes, schedules and defaults below without importing the modules that
define them (they import JAX); tests/cli/test_cli.py checks each against its source.
"""

from __future__ import annotations

from jaxlander.arguments import (
    float_range,
    nonnegative_int,
    positive_int,
)
from jaxlander.cli import run_args
from jaxlander.cli.errors import checked_env, refused

SCHEMES = ("5x4y", "7x5y", "3x3y", "1x1y", "naive")  # jaxlander.agents.discretize.SCHEMES
EPSILON_SCHEDULES = ("paper", "code")  # jaxlander.agents.sarsa_learner.EPSILON_SCHEDULES
ENVS_PER_SEED = 16  # jaxlander.train.sarsa_trainer.DEFAULT_ENVS_PER_SEED

# The settings flags' defaults (run_args.add_run_args: a resumed run tells the flags given
# from these)
SETTINGS_DEFAULTS = {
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

SUMMARY = "tabular Sarsa over a discretised state (the paper's agent)"  # its line in `train --help`

DESCRIPTION = (
    """\
Train tabular Sarsa agents (the paper's first agent: a Q-table over a discretised state), one
per seed, all seeds at once; then score each greedily on --eval-episodes episodes it never
trained on (mean with a 95% confidence interval).

Writes into --out:
  agents/sarsa-SCHEME-seedK.npz  the trained agents (for evaluate, render and robustness)
  evaluation.json                the scores: per seed, and the mean over seeds with a 95% CI
  returns.csv                    the return of every training episode
  curve.png                      the training curve: means of 100-episode blocks, over seeds
"""
    + run_args.RUN_FOLDER_FILES
)

EPILOG = """\
examples:
  python -m jaxlander train sarsa --episodes 2000 --seeds 0,1,2 --out results/sarsa-2k
  python -m jaxlander train sarsa --noise 0.05 --out results/sarsa-noisy      # train under noise
  python -m jaxlander train sarsa --resume results/sarsa-2k                 # after Ctrl-C"""


def add_parser(algos) -> None:
    p = run_args.add_train_parser(algos, "sarsa", SUMMARY, DESCRIPTION, EPILOG)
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
    run_args.add_envs_per_seed(
        p,
        f", all updating its one table (default {ENVS_PER_SEED}: faster; 1 is the paper's "
        f"one-episode-at-a-time Sarsa exactly)",
    )
    run_args.add_eval_episodes(p)
    p.add_argument(
        "--bench-steps",
        type=nonnegative_int,
        metavar="N",
        help="for speed measurements: after training, step the same envs N times with "
        "random actions and record training vs bare env steps/s in provenance.json "
        "(default 0: off)",
    )
    run_args.add_run_args(p, SETTINGS_DEFAULTS, run)


def run(args) -> int:
    from jaxlander.train.eval_protocol import DEFAULT_EVAL_ENVS

    # Everything is checked before the run folder is opened, the cheap checks before JAX starts.
    # The settings: defaults, or the checkpoint's on --resume; nothing written yet.
    run_args.fill_settings(args, "sarsa")
    options = checked_env(
        args, len(args.seeds) * args.envs_per_seed, min(args.eval_episodes, DEFAULT_EVAL_ENVS)
    )
    from jaxlander.train.sarsa_trainer import SarsaConfig, train_sarsa

    fields = ("scheme", "episodes", "alpha", "gamma", "epsilon_schedule")  # flags of one name
    config = refused(SarsaConfig, **{field: getattr(args, field) for field in fields})

    result, run_dir, code = run_args.train_in_run_dir(
        args,
        "sarsa",
        train_sarsa,
        config,
        options,
        envs_per_seed=args.envs_per_seed,
        bench_steps=args.bench_steps,
    )
    if code is not None:
        return code
    final, summary = run_args.evaluate_and_write(
        args, result, run_dir, options, curve="blocks", name=f"sarsa-{args.scheme}"
    )
    for seed, ev in sorted(final.items()):
        print(f"seed {seed}: greedy {ev.score}")
    print(
        f"mean over seeds {summary['mean_over_seeds']:.1f}; "
        f"{result.env_steps} transitions in {result.wall_time_s:.0f} s -> {args.out}"
    )
    return 0
