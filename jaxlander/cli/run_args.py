"""The `train` flags shared by every algorithm: --checkpoint-every, --resume, and the run folder.

Settings flags are registered with default None (their real defaults live in a dict) so that a
resumed run can tell the flags the user gave from the ones left out: left out, the checkpoint's
value is used; given, it must equal the checkpoint's or the resume is refused.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from jaxlander.arguments import add_documented_command, int_range, parse_seeds, positive_int
from jaxlander.cli.errors import UsageError, refused, writable_folder
from jaxlander.env.flags import add_env_args
from jaxlander.env.seeding import MAX_ENVS_PER_SEED
from jaxlander.train.resume import (
    CHECKPOINT_NAME,
    DEFAULT_CHECKPOINT_EVERY,
    CheckpointEvery,
    RunDir,
    resume_hint,
)
from jaxlander.train.run_checkpoints import checkpoint_files, run_settings

ENV_DEFAULTS = {
    "noise": 0.0,
    "failure": 0.0,
    "force": None,
    "mixture": None,
    "wind": None,
    "backend": "auto",
}


# The end of every `train ALGO` description: the files besides the algorithm's own, and the run
# folder while it runs.
RUN_FOLDER_FILES = """\
  config.json, provenance.json   the settings; the command, code revision, versions, machine
While it runs: metrics.csv (one row per finished episode), checkpoint.npz and the one before
it (checkpoint.prev.npz), and run.json (the settings). Ctrl-C saves a checkpoint and stops;
`--resume OUT` continues the run exactly where it stopped (from the previous checkpoint if the
last one is damaged)."""


def add_train_parser(algos, name: str, summary: str, description: str, epilog: str):
    """The parser of `train NAME` (`summary`: its line in `train --help`), with the flags every
    algorithm starts with: --out, --seeds."""
    p = add_documented_command(algos, name, summary, description, epilog)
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
    return p


def add_eval_episodes(p) -> None:
    """--eval-episodes, the final evaluation's episodes of every `train ALGO`."""
    p.add_argument(
        "--eval-episodes",
        type=positive_int,
        metavar="N",
        help="episodes of the final greedy evaluation, per seed (default 100)",
    )


def add_envs_per_seed(p, more_help: str) -> None:
    """--envs-per-seed; `more_help` ends its help line (its default and what it changes)."""
    p.add_argument(
        "--envs-per-seed",
        type=int_range(1, MAX_ENVS_PER_SEED),
        metavar="N",
        help="episodes each seed plays side by side" + more_help,
    )


def _every(text: str) -> CheckpointEvery:
    import argparse

    try:
        return CheckpointEvery.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_run_args(p, defaults: dict, run) -> None:
    """The flags every `train ALGO` ends with: --no-progress, the env flags, --checkpoint-every,
    --resume, --tensorboard; `defaults`: the settings flags' dests and real defaults; `run`: the
    command's function."""
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_env_args(p)
    g = p.add_argument_group("checkpoints and resuming")
    g.add_argument(
        "--checkpoint-every",
        type=_every,
        default=None,
        metavar="WHEN",
        help=f"save OUT/{CHECKPOINT_NAME} every '5m' (minutes), '30s', '1000ep' (episodes "
        f"finished, all seeds together) or '5m,1000ep' (whichever comes first); 'off': "
        f"only on Ctrl-C (default {DEFAULT_CHECKPOINT_EVERY})",
    )
    g.add_argument(
        "--resume",
        metavar="DIR",
        default=None,
        help=f"continue the interrupted run in DIR (its --out, holding {CHECKPOINT_NAME}) with "
        f"its settings; other flags may be left out, or must agree with them (default: "
        f"start a new run)",
    )
    t = p.add_argument_group("logging")
    t.add_argument(
        "--tensorboard",
        metavar="DIR",
        default=None,
        help="also write metrics.csv's values as TensorBoard scalars under DIR/seedK "
        "(charts/episodic_return, losses/td_loss, charts/SPS, ...; view with "
        'tensorboard --logdir DIR); needs pip install "jaxlander[tensorboard]" '
        "(default: no TensorBoard files)",
    )
    p.set_defaults(
        **{k: None for k in {**defaults, **ENV_DEFAULTS}}, _settings_defaults=dict(defaults)
    )
    p.set_defaults(run=run)


def _jsonable(v):
    return json.loads(json.dumps(v))


def fill_settings(args, algorithm: str) -> None:
    """Fill the settings on `args`: their defaults, or on --resume the checkpoint's (flags given
    must agree with it). Reads the checkpoint's metadata, writes nothing; raises UsageError or
    CheckpointError. The command then checks the settings, and only then opens the run folder
    (`train_in_run_dir`), so a refused run leaves no folder behind."""
    defaults = {**args._settings_defaults, **ENV_DEFAULTS}
    if getattr(args, "tensorboard", None) is not None:
        from jaxlander.train.tensorboard import require_tensorboardx

        refused(require_tensorboardx)  # before anything is written
    if args.resume is None:
        if args.out is None:
            raise UsageError(
                "--out DIR is required: the folder the run writes into (or --resume DIR "
                "to continue an interrupted run)"
            )
        writable_folder(args.out)
        if checkpoint_files(args.out):
            raise UsageError(
                f"{args.out} holds an interrupted run's {CHECKPOINT_NAME}: continue it "
                f"with --resume {args.out}, or choose another --out"
            )
        for k, v in defaults.items():
            if getattr(args, k) is None:
                setattr(args, k, v)
        return
    if args.out is not None and Path(args.out).resolve() != Path(args.resume).resolve():
        raise UsageError(
            f"--out {args.out} differs from --resume {args.resume}; a resumed run "
            f"writes into its own folder (leave --out out)"
        )
    if not checkpoint_files(args.resume):
        raise UsageError(
            f"--resume {args.resume}: no {CHECKPOINT_NAME} there (nothing to resume; "
            f"give the --out folder of an interrupted run)"
        )
    saved = run_settings(args.resume, algorithm)  # run.json's (or the newest readable checkpoint's)
    args.out = args.resume
    conflicts = []
    for k in defaults:
        given = getattr(args, k)
        if given is None:
            setattr(args, k, saved.get(k, defaults[k]))
        elif _jsonable(given) != saved.get(k):
            conflicts.append(
                f"--{k.replace('_', '-')} {given!r} (the checkpoint has {saved.get(k)!r})"
            )
    if conflicts:
        raise UsageError(
            f"cannot resume {args.resume}: "
            + "; ".join(conflicts)
            + ". Leave those flags out to continue with the checkpoint's settings."
        )
    for k in args._settings_defaults:  # JSON lists back to the tuples the parsers make
        if isinstance(getattr(args, k), list):
            setattr(args, k, tuple(getattr(args, k)))
    # What the run recorded is what its checkpoints are checked against: a run started before a
    # setting existed recorded none for it (and ran with its default, filled in above).
    args._recorded_settings = saved


def open_run(args, algorithm: str) -> RunDir:
    """The run folder of settings filled by `fill_settings` (created, or reopened on --resume)."""
    every = args.checkpoint_every or CheckpointEvery.parse(DEFAULT_CHECKPOINT_EVERY)
    defaults = {**args._settings_defaults, **ENV_DEFAULTS}
    return RunDir(
        args.out,
        every,
        algorithm=algorithm,
        resume=args.resume is not None,
        tensorboard=getattr(args, "tensorboard", None),
        settings=getattr(args, "_recorded_settings", None)
        or {k: _jsonable(getattr(args, k)) for k in defaults},
    )


def train_in_run_dir(args, algorithm: str, trainer, config, options, **trainer_options):
    """Open the run folder (after the settings were filled and checked), train with
    `trainer(config, args.seeds, options, progress=..., backend=..., run_dir=...,
    **trainer_options)`, and turn the ways training stops early into exit codes: (result,
    run_dir, None) on success, (None, run_dir, exit code) otherwise. A CheckpointError (a resume
    that does not replay) propagates: main reports it as the user's mistake."""
    from jaxlander.train.resume import NonFiniteError, TrainingInterrupted

    run_dir = open_run(args, algorithm)
    try:
        result = trainer(
            config,
            args.seeds,
            options,
            progress=not args.no_progress,
            backend=args.backend,
            run_dir=run_dir,
            **trainer_options,
        )
        return result, run_dir, None
    except (TrainingInterrupted, NonFiniteError) as exc:
        return None, run_dir, report_stop(exc, algorithm, args.out)
    finally:
        run_dir.close()


def report_stop(exc, algorithm: str, out) -> int:
    """Print why training stopped early; the exit code."""
    from jaxlander.train.resume import NonFiniteError, TrainingInterrupted

    if isinstance(exc, TrainingInterrupted):
        print(f"interrupted: checkpoint saved to {exc.checkpoint}", file=sys.stderr)
        print(resume_hint(algorithm, out), file=sys.stderr)
        return 130
    if isinstance(exc, NonFiniteError):
        print(f"error: {exc}", file=sys.stderr)
        return 3
    raise exc


def evaluate_and_write(args, result, run_dir: RunDir, options, *, curve: str, name: str):
    """After training: each seed's final greedy evaluation (--eval-episodes episodes on held-out
    env seeds), the outputs written into --out, the checkpoints removed. (evaluations by seed,
    the outputs' summary)."""
    from jaxlander.analysis.train_outputs import write_training_outputs
    from jaxlander.train.eval_protocol import evaluate_population

    finals = evaluate_population(
        {run.seed: run.agent for run in result.runs},
        episodes=args.eval_episodes,
        backend=args.backend,
        options=options,
    )
    summary = write_training_outputs(args.out, result, final_evals=finals, curve=curve, name=name)
    finish_run(run_dir)
    return finals, summary


def finish_run(run_dir: RunDir) -> None:
    """After the outputs are written: the checkpoints are no longer needed."""
    run_dir.close()
    run_dir.remove_checkpoints()
