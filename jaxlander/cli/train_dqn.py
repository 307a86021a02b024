"""python -m jaxlander train dqn: train a population of DQN seeds, evaluate and save them.

The settings flags are DQNConfig's fields (jaxlander/train/dqn_config.py: each field's metadata
holds its help and how it parses, config_flags.py makes the flags), each defaulting to the
--preset's value; --preset picks from dqn_config.PRESETS. Neither imports JAX.
"""

from __future__ import annotations

import sys

from jaxlander.cli import config_flags, run_args
from jaxlander.cli.errors import checked_env, refused
from jaxlander.train.dqn_config import DEFAULT_PRESET, PRESET_NOTES, PRESETS, DQNConfig, preset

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


def add_parser(algos) -> None:
    p = run_args.add_train_parser(algos, "dqn", SUMMARY, DESCRIPTION, EPILOG)
    presets = ", ".join(f"'{name}' ({PRESET_NOTES.get(name, 'see PRESETS')})" for name in PRESETS)
    p.add_argument(
        "--preset",
        choices=tuple(PRESETS),
        help=f"the settings to start from: {presets} (default {DEFAULT_PRESET})",
    )
    g = p.add_argument_group("settings (each flag left out keeps the preset's value)")
    settings = config_flags.add_config_flags(g, DQNConfig, PRESETS)
    run_args.add_eval_episodes(p)
    p.add_argument(
        "--sync-dispatch",
        action="store_true",
        help="run each JAX computation on the calling thread (JAX's CPU async dispatch "
        "off); changes speed, not results",
    )
    defaults = {"preset": DEFAULT_PRESET, "seeds": (0,), "eval_episodes": 100, **settings}
    run_args.add_run_args(p, defaults, run)


def build_config(args) -> DQNConfig:
    """The preset with the settings flags given (after run_args.fill_settings); UsageError for a
    value DQNConfig refuses."""
    return config_flags.build(refused(preset, args.preset), args, DQNConfig)


def run(args) -> int:
    # Everything is checked before the run folder is opened, the cheap checks before JAX starts.
    # The settings: defaults, or the checkpoint's on --resume; nothing written yet.
    run_args.fill_settings(args, "dqn")
    config = build_config(args)
    from jaxlander.train.dqn_trainer import train_dqn
    from jaxlander.train.eval_protocol import DEFAULT_EVAL_ENVS
    from jaxlander.train.learner_engines import engine_setting
    from jaxlander.train.xla_threads import set_async_dispatch

    refused(engine_setting)  # JAXLANDER_DQN_ENGINE, before anything is written
    if args.sync_dispatch:
        set_async_dispatch(False)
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
