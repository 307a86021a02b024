"""python -m jaxlander train sarsa: a population of tabular Sarsa agents (the paper's first agent).

The settings flags are SarsaConfig's fields (jaxlander/agents/sarsa_config.py: each field's
metadata holds its help and how it parses, config_flags.py makes the flags); --envs-per-seed and
--bench-steps are the trainer's keyword options. None of it imports JAX.
"""

from __future__ import annotations

from jaxlander.agents.sarsa_config import DEFAULT_ENVS_PER_SEED, SarsaConfig
from jaxlander.arguments import nonnegative_int
from jaxlander.cli import config_flags, run_args
from jaxlander.cli.errors import checked_env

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
    settings = config_flags.add_config_flags(p.add_argument_group("settings"), SarsaConfig)
    run_args.add_envs_per_seed(
        p,
        f", all updating its one table (default {DEFAULT_ENVS_PER_SEED}: faster; 1 is the "
        f"paper's one-episode-at-a-time Sarsa exactly)",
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
    defaults = {
        "seeds": (0,),
        "envs_per_seed": DEFAULT_ENVS_PER_SEED,
        "eval_episodes": 100,
        "bench_steps": 0,
        **settings,
    }
    run_args.add_run_args(p, defaults, run)


def build_config(args) -> SarsaConfig:
    """The config of the settings flags (after run_args.fill_settings); UsageError for a value
    SarsaConfig refuses."""
    return config_flags.build(SarsaConfig(), args, SarsaConfig)


def run(args) -> int:
    from jaxlander.train.eval_protocol import DEFAULT_EVAL_ENVS

    # Everything is checked before the run folder is opened, the cheap checks before JAX starts.
    # The settings: defaults, or the checkpoint's on --resume; nothing written yet.
    run_args.fill_settings(args, "sarsa")
    config = build_config(args)
    options = checked_env(
        args, len(args.seeds) * args.envs_per_seed, min(args.eval_episodes, DEFAULT_EVAL_ENVS)
    )
    from jaxlander.train.sarsa_trainer import train_sarsa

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
