"""The `train` flags shared by every algorithm: --checkpoint-every, --resume, and the run folder.

Settings flags are registered with default None (their real defaults live in a dict) so that a
resumed run can tell the flags the user gave from the ones left out: left out, the checkpoint's
value is used; given, it must equal the checkpoint's or the resume is refused.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from jaxlander.cli.errors import UsageError, refused, writable_folder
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


def _every(text: str) -> CheckpointEvery:
    import argparse

    try:
        return CheckpointEvery.parse(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_run_args(p, defaults: dict) -> None:
    """--checkpoint-every, --resume; `defaults`: the settings flags' dests and real defaults
    (the env flags are added here too)."""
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
    for k in ("seeds", "hidden"):  # JSON lists back to the tuples the parsers make
        if isinstance(getattr(args, k, None), list):
            setattr(args, k, tuple(getattr(args, k)))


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
        settings={k: _jsonable(getattr(args, k)) for k in defaults},
    )


def train_in_run_dir(args, algorithm: str, train):
    """Open the run folder (after the settings were filled and checked), call `train(run_dir)`,
    and turn the ways training stops early into exit codes: (result, run_dir, None) on success,
    (None, run_dir, exit code) otherwise. A CheckpointError (a resume that does not replay)
    propagates: main reports it as the user's mistake."""
    from jaxlander.train.resume import NonFiniteError, TrainingInterrupted

    run_dir = open_run(args, algorithm)
    try:
        return train(run_dir), run_dir, None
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


def finish_run(run_dir: RunDir) -> None:
    """After the outputs are written: the checkpoints are no longer needed."""
    run_dir.close()
    run_dir.remove_checkpoints()
