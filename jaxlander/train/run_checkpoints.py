"""A training run folder's checkpoints: the last two kept, the run's settings, the one to resume.

  checkpoint.npz       the newest checkpoint
  checkpoint.prev.npz  the one it replaced (checkpoint.save_checkpoint's `previous`)
  run.json             {"algorithm", "cli": the settings the run was started with}

`newest_good` picks what a resume continues from: the newest checkpoint that is whole (every
array reads, CRC-checked), was written by this algorithm with the run's settings, matches the
trainer's own description of the run (`run_meta`) and fits its state. It writes nothing; the
caller moves a failed newer one aside (`set_aside`: checkpoint.damaged-<UTC time>.npz, never
deleted). NumPy only until a template is built: `run_settings` runs before JAX starts.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

from jaxlander.train.checkpoint import CheckpointError, read_checkpoint, read_meta, tree_from

CHECKPOINT_NAME = "checkpoint.npz"
PREVIOUS_NAME = "checkpoint.prev.npz"
RUN_NAME = "run.json"


FORMAT_KEY = "loop_format"  # a trainer's run_meta entry naming the layout of its saved tree


def read_run_meta(checkpoint, algorithm: str) -> dict:
    """A run checkpoint's metadata (NumPy only, nothing written); CheckpointError if another
    algorithm wrote it."""
    meta = read_meta(checkpoint)
    if meta.get("algorithm") != algorithm:
        raise CheckpointError(
            f"{checkpoint} is a {meta.get('algorithm')!r} checkpoint, not {algorithm!r}"
        )
    return meta


def checkpoint_files(folder) -> list[Path]:
    """The checkpoints a run folder holds, newest first."""
    return [
        p for p in (Path(folder) / CHECKPOINT_NAME, Path(folder) / PREVIOUS_NAME) if p.is_file()
    ]


def run_settings(folder, algorithm: str) -> dict:
    """The settings (the CLI's flags) the run in FOLDER was started with: its run.json, or, in a
    folder without a readable one, those of the newest checkpoint that reads. Nothing written."""
    try:
        run = json.loads((Path(folder) / RUN_NAME).read_text(encoding="utf-8"))
        found, settings = run["algorithm"], run["cli"]
    except (OSError, ValueError, KeyError, TypeError):
        pass
    else:
        if found != algorithm:
            raise CheckpointError(f"{folder} holds a {found!r} run, not {algorithm!r}")
        return settings
    errors = []
    for path in checkpoint_files(folder):
        try:
            return read_run_meta(path, algorithm).get("cli", {})
        except CheckpointError as exc:
            errors.append(str(exc))
    raise CheckpointError("; ".join(errors) or f"{folder}: no {CHECKPOINT_NAME}")


def newest_good(folder, *, algorithm: str, settings: dict | None, run_meta: dict, template_fn):
    """(path, tree, meta, [CheckpointError of each newer one that failed]) of the newest good
    checkpoint in FOLDER; CheckpointError naming each one and why it failed if none is."""
    rejected = []
    for path in checkpoint_files(folder):
        try:
            return (
                path,
                *verified(
                    path,
                    algorithm=algorithm,
                    settings=settings,
                    run_meta=run_meta,
                    template_fn=template_fn,
                ),
                rejected,
            )
        except CheckpointError as exc:
            rejected.append(exc)
    why = "; ".join(map(str, rejected)) or f"no {CHECKPOINT_NAME} in {folder}"
    raise CheckpointError(f"no usable checkpoint (the files are left as they are): {why}")


def verified(path: Path, *, algorithm: str, settings: dict | None, run_meta: dict, template_fn):
    """(tree, meta) of checkpoint PATH if it is good for this run (see the module docstring)."""
    checkpoint = read_checkpoint(path)  # whole and readable
    meta = checkpoint[1].get("meta")
    if not isinstance(meta, dict) or meta.get("algorithm") != algorithm:
        got = meta.get("algorithm") if isinstance(meta, dict) else None
        raise CheckpointError(f"{path} is a {got!r} checkpoint, not {algorithm!r}")
    if settings is not None and meta.get("cli") != settings:
        raise CheckpointError(f"{path} is another run's: {_differences(settings, meta.get('cli'))}")
    for k, v in run_meta.items():
        if k == FORMAT_KEY and meta.get(k) != v:
            raise CheckpointError(
                f"{path} holds the loop state in format {meta.get(k, 1)!r}, an older jaxlander's; "
                f"this one reads format {v!r}: start the run afresh, or resume it with the "
                "revision that wrote it"
            )
        if meta.get(k) != v:
            raise CheckpointError(f"{path}: {k} is {meta.get(k)!r}, this run has {v!r}")
    try:
        return tree_from(checkpoint, template_fn(meta), path)
    except CheckpointError:
        raise
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(
            f"{path}: its metadata is incomplete or inconsistent ({exc!r})"
        ) from exc


def _differences(want: dict, got) -> str:
    got = got if isinstance(got, dict) else {}
    keys = sorted(k for k in set(want) | set(got) if want.get(k) != got.get(k))
    return ", ".join(
        f"--{k.replace('_', '-')} {got.get(k)!r} (the run has {want.get(k)!r})" for k in keys
    )


def set_aside(path: Path) -> Path:
    """Move a checkpoint that failed to FOLDER/checkpoint.damaged-<UTC time>[-k].npz; its new
    path."""
    stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime())
    aside, k = path.parent / f"checkpoint.damaged-{stamp}.npz", 1
    while aside.exists():
        aside, k = path.parent / f"checkpoint.damaged-{stamp}-{k}.npz", k + 1
    os.replace(path, aside)
    return aside
