"""Resumable training runs: checkpoint cadence, the env replay, Ctrl-C, the non-finite guard,
metrics.csv.

Env state. Box2D worlds cannot be serialised, so a checkpoint does not hold the envs: it holds
the actions every sub-env was given since the run started (int8, one row per vector step).
Resuming rebuilds the vector env from the run's env seeds and replays those actions through a
fresh VecRollout (env stepping only, no learning). The env, its RNG streams (np_random and the
perturbation generators, whatever the backend) and the rollout's bookkeeping (episode log,
counters, current observation) are then exactly where they were, because every env backend is
deterministic given its seeds and actions. The trainer's own state (tables or networks,
optimizer, replay buffer, PRNG keys, schedules, counters, evaluations) comes from the
checkpoint. The cost: resuming re-steps the envs once (the bare env speed, no learning), and the
action log grows by one byte per sub-env step. A replay that does not land on the checkpoint's
episode counts raises CheckpointError instead of continuing from a different state.

Checkpoints are written only at the trainers' check points (every few hundred vector steps,
between two steps, with nothing half-done), atomically (jaxlander.train.checkpoint), when due by
`CheckpointEvery`; Ctrl-C asks for one at the next check point, then raises TrainingInterrupted.
A non-finite Q-value or loss raises NonFiniteError naming the step, the seed and the last good
checkpoint (a non-finite state is never saved).

The last two are kept: checkpoint.npz and checkpoint.prev.npz (the one it replaced). A fresh run
records the settings it was started with in run.json. Resuming takes the newest good checkpoint
(run_checkpoints.py: whole, this algorithm's, run.json's settings, fits the trainer's state); a
newer one that fails is named on one line and moved aside (checkpoint.damaged-<UTC time>.npz,
never deleted). If none is good, CheckpointError says why for each, and nothing in the folder
has been changed. A checkpoint or metrics row that cannot be written (a full disk) raises
io.WriteError naming the file, and leaves both checkpoints as they were.

metrics.csv (one row per finished training episode, flushed at each check point) is truncated
back to its length at the checkpoint on resume, then appended, so it never holds rows twice.
With `tensorboard=DIR` every row also goes to TensorBoard (train/tensorboard.py).
"""

from __future__ import annotations

import re
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from jaxlander.io import WriteError, atomic_copy, atomic_write_text, json_text, temporary_files
from jaxlander.train.checkpoint import CheckpointError, save_checkpoint
from jaxlander.train.metrics_log import MetricsLog
from jaxlander.train.run_checkpoints import (
    CHECKPOINT_NAME,
    PREVIOUS_NAME,
    RUN_NAME,
    newest_good,
    set_aside,
)

METRICS_NAME = "metrics.csv"
METRICS_COLUMNS = (
    "seed",
    "episode",
    "env_steps",
    "return",
    "length",
    "truncated",
    "epsilon",
    "td_loss",
    "q_mean",
    "steps_per_s",
    "wall_s",
)
DEFAULT_CHECKPOINT_EVERY = "5m"


class TrainingInterrupted(Exception):
    """Ctrl-C during training: a checkpoint was saved at `checkpoint`."""

    def __init__(self, checkpoint: Path, step: int):
        super().__init__(f"interrupted at vector step {step}; checkpoint {checkpoint}")
        self.checkpoint, self.step = checkpoint, step


class NonFiniteError(RuntimeError):
    """A non-finite Q-value or loss: training stopped, nothing saved."""


@dataclass(frozen=True, kw_only=True)
class CheckpointEvery:
    """When to checkpoint: every `minutes` of wall-clock and/or every `episodes` finished
    episodes (over the population), whichever comes first; both None: only on Ctrl-C."""

    minutes: float | None = 5.0
    episodes: int | None = None

    @classmethod
    def parse(cls, text: str) -> "CheckpointEvery":
        """'5m', '30s', '1000ep', '5m,1000ep', or 'off' (checkpoint on Ctrl-C only)."""
        text = str(text).strip().lower()
        if text in ("off", "0", "none"):
            return cls(minutes=None, episodes=None)
        minutes = episodes = None
        for part in text.split(","):
            m = re.fullmatch(r"\s*(\d+(?:\.\d+)?)\s*(m|min|s|ep)\s*", part)
            if m is None or float(m.group(1)) <= 0:
                raise ValueError(
                    f"checkpoint interval must look like '5m', '30s', '1000ep', "
                    f"'5m,1000ep' or 'off', got {text!r}"
                )
            value, unit = float(m.group(1)), m.group(2)
            if unit == "ep":
                if not value.is_integer():
                    raise ValueError(f"checkpoint episodes must be a whole number, got {part!r}")
                episodes = int(value)
            else:
                minutes = value / 60 if unit == "s" else value
        return cls(minutes=minutes, episodes=episodes)

    def describe(self) -> str:
        parts = ([f"{self.minutes:g}m"] if self.minutes else []) + (
            [f"{self.episodes}ep"] if self.episodes else []
        )
        return ",".join(parts) or "off"


class ActionLog:
    """The actions of every vector step, int8 (N,) rows in preallocated blocks."""

    BLOCK = 16384

    def __init__(self, num_envs: int, initial: np.ndarray | None = None):
        self.n = num_envs
        self.blocks: list[np.ndarray] = []
        self.t = 0  # rows written
        if initial is not None and len(initial):
            self.blocks.append(np.array(initial, np.int8))
            self.t = len(initial)
        self._cur, self._i = None, self.BLOCK

    def append(self, actions) -> None:
        if self._i == self.BLOCK:
            self._cur, self._i = np.empty((self.BLOCK, self.n), np.int8), 0
            self.blocks.append(self._cur)
        self._cur[self._i] = actions
        self._i += 1
        self.t += 1

    def array(self) -> np.ndarray:
        if not self.blocks:
            return np.zeros((0, self.n), np.int8)
        return np.concatenate(self.blocks)[: self.t]


def replay_actions(rollout, actions: np.ndarray) -> None:
    """Step `rollout` (fresh, just reset with the run's env seeds) through the recorded actions."""
    for row in actions:
        rollout.step(row.astype(np.int64))


def check_replay(rollout, meta: dict, path) -> None:
    for name in ("group_steps", "episodes_done"):
        got, want = getattr(rollout, name).tolist(), meta["rollout"][name]
        if got != want:
            raise CheckpointError(
                f"{path}: replaying the recorded actions gave {name} {got}, the "
                f"checkpoint has {want} (a different env backend or version?)"
            )


class _Interrupt:
    """SIGINT sets a flag (the loop saves at its next check point); a second Ctrl-C aborts."""

    def __init__(self):
        self.requested = False
        self._old = None

    def install(self):
        try:
            self._old = signal.signal(signal.SIGINT, self._handle)
        except ValueError:  # not the main thread: leave Ctrl-C alone
            self._old = None
        return self

    def _handle(self, signum, frame):
        if self.requested:
            raise KeyboardInterrupt
        self.requested = True

    def restore(self):
        if self._old is not None:
            signal.signal(signal.SIGINT, self._old)
            self._old = None


class RunDir:
    """A training run's folder: its checkpoints, metrics.csv, cadence and Ctrl-C handling.

    `settings`: the CLI's settings, recorded in run.json by a fresh run and in every checkpoint.
    `resume=True`: `restore` loads the newest good checkpoint (see the module's docstring) and
    metrics.csv is appended to from there. `tensorboard`: a folder for the same rows as
    TensorBoard scalars (needs tensorboardX). `log`: where a fallback is reported (stderr)."""

    def __init__(
        self,
        path,
        every: CheckpointEvery,
        *,
        algorithm: str,
        resume: bool = False,
        tensorboard=None,
        settings: dict | None = None,
        log=None,
    ):
        self.path = Path(path)
        self.every = every
        self.algorithm = algorithm
        self.checkpoint = self.path / CHECKPOINT_NAME
        self.previous = self.path / PREVIOUS_NAME
        self.metrics_path = self.path / METRICS_NAME
        self.resume = resume
        self.settings = settings
        self.extra_meta: dict = (
            {"cli": settings} if settings is not None else {}
        )  # in every checkpoint
        self.log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self.meta: dict | None = None  # the checkpoint resumed from, once restored
        self.last_good: Path | None = None
        self.tensorboard_dir, self.tensorboard, self.metrics = tensorboard, None, None
        self.logged = 0  # episodes in metrics.csv
        self.saved_episodes = 0
        if not resume:
            if settings is not None:
                self._write(
                    self.path / RUN_NAME,
                    lambda p: atomic_write_text(
                        p, json_text({"algorithm": algorithm, "cli": settings})
                    ),
                )
            self._open_logs(None)
        self.saved_at = time.monotonic()
        self.interrupt = _Interrupt().install()

    def restore(self, run_meta: dict, template_fn):
        """(tree, meta) of the newest good checkpoint (run_checkpoints.newest_good: `run_meta`
        must equal its own entries, `template_fn(meta)` builds a template of the saved tree).
        CheckpointError, naming each checkpoint and why it failed, if none is: nothing changed."""
        path, tree, meta, rejected = newest_good(
            self.path,
            algorithm=self.algorithm,
            settings=self.settings,
            run_meta=run_meta,
            template_fn=template_fn,
        )
        if rejected:  # checkpoint.npz failed and the previous one is good
            aside = self._write(self.checkpoint, set_aside)
            self.log(
                f"checkpoint not usable: {rejected[0]}; moved it to {aside.name} and resumed from "
                f"the one before it, {path.name}"
            )
        if path != self.checkpoint:  # checkpoint.npz is the newest good one again
            self._write(self.checkpoint, lambda p: atomic_copy(path, p))
        self._adopt(meta)
        return tree, meta

    def _adopt(self, meta: dict) -> None:
        """Continue from this checkpoint: metrics.csv cut back to its length, logs reopened."""
        self.meta, self.last_good = meta, self.checkpoint
        size = int(meta.get("metrics_bytes", 0))
        if self.metrics_path.exists() and self.metrics_path.stat().st_size > size:
            with open(self.metrics_path, "r+b") as f:
                f.truncate(size)
        self._open_logs(meta)
        self.logged = int(meta.get("metrics_episodes", 0))
        self.saved_at, self.saved_episodes = time.monotonic(), int(meta.get("episodes_total", 0))

    def _open_logs(self, meta: dict | None) -> None:
        for tmp in temporary_files(self.path, recursive=True):  # what killed writes left
            tmp.unlink(missing_ok=True)
        if self.tensorboard_dir is not None:
            from jaxlander.train.tensorboard import TensorBoardLog

            purge = None
            if meta is not None:  # the steps after the checkpoint are logged again
                steps = meta["rollout"]["group_steps"]
                purge = {int(s): int(n) + 1 for s, n in zip(meta["seeds"], steps)}
            self.tensorboard = TensorBoardLog(self.tensorboard_dir, purge_steps=purge)
        self.metrics = self._write(
            self.metrics_path, lambda p: MetricsLog(p, METRICS_COLUMNS, append=meta is not None)
        )

    def _write(self, path: Path, write):
        """write(path), an OSError from it as WriteError naming PATH and what is kept."""
        try:
            return write(path)
        except WriteError as exc:
            raise exc.with_hint(self._kept()) from None
        except OSError as exc:
            raise WriteError(path, exc, self._kept()) from None

    def _kept(self) -> str:
        if self.last_good is None:
            return (
                "no checkpoint of this run was written yet; run the same command again once the "
                "folder can be written"
            )
        return (
            f"the last good checkpoint, {self.last_good}, is unchanged; once the folder can be "
            f"written: "
            f"{resume_hint(self.algorithm, self.path)}"
        )

    def due(self, episodes_total: int) -> bool:
        if self.interrupt.requested:
            return True
        e = self.every
        if e.minutes is not None and time.monotonic() - self.saved_at >= 60 * e.minutes:
            return True
        return e.episodes is not None and episodes_total - self.saved_episodes >= e.episodes

    def save(self, tree, meta: dict, *, episodes_total: int) -> Path:
        """Write checkpoint.npz, the one it replaces kept as checkpoint.prev.npz."""
        size = self.metrics_path.stat().st_size if self.metrics_path.exists() else 0
        meta = {
            **meta,
            **self.extra_meta,
            "algorithm": self.algorithm,
            "episodes_total": int(episodes_total),
            "metrics_bytes": size,
            "metrics_episodes": self.logged,
        }
        self._write(
            self.checkpoint, lambda p: save_checkpoint(p, tree, meta, previous=self.previous)
        )
        self.last_good = self.checkpoint
        self.saved_at, self.saved_episodes = time.monotonic(), int(episodes_total)
        return self.checkpoint

    def log_episodes(self, rollout, seeds, step_of_run: dict) -> None:
        """metrics.csv rows for the episodes finished since the last call. `step_of_run` holds
        per-seed arrays (epsilon, td_loss, q_mean: (S,) or None) and run-wide steps_per_s,
        wall_s."""
        counts: dict[int, int] = getattr(self, "_counts", None) or {}
        if not counts:  # episode index per seed, from what is already logged
            for episode in rollout.finished(0, self.logged):
                counts[int(episode.group)] = counts.get(int(episode.group), 0) + 1
        for episode in rollout.finished(self.logged):
            g = int(episode.group)
            row = {
                "seed": seeds[g],
                "episode": counts.get(g, 0),
                "env_steps": int(episode.end_step),
                "return": f"{episode.ret:.4f}",
                "length": int(episode.length),
                "truncated": int(episode.truncated),
                "steps_per_s": f"{step_of_run['steps_per_s']:.0f}",
                "wall_s": f"{step_of_run['wall_s']:.1f}",
            }
            for k in ("epsilon", "td_loss", "q_mean"):
                v = step_of_run.get(k)
                row[k] = "" if v is None else f"{float(v[g]):.6g}"
            try:
                self.metrics.write(**row)
            except OSError as exc:  # a full disk
                raise WriteError(self.metrics_path, exc, self._kept()) from None
            if self.tensorboard is not None:
                self.tensorboard.write(row)
            counts[g] = counts.get(g, 0) + 1
        self._counts = counts
        self.logged = rollout.num_finished
        if self.tensorboard is not None:
            self.tensorboard.flush()

    def nonfinite(
        self, what: str, bad_seeds, step: int, unit: str = "vector step"
    ) -> NonFiniteError:
        where = self.last_good if self.last_good is not None else "none yet"
        return NonFiniteError(
            f"non-finite {what} for seed(s) {list(bad_seeds)} at {unit} {step}; "
            f"training stopped; last good checkpoint: {where}"
        )

    def close(self) -> None:
        self.interrupt.restore()
        if self.metrics is not None:
            self.metrics.close()
        if self.tensorboard is not None:
            self.tensorboard.close()

    def remove_checkpoints(self) -> None:
        """Once the run's outputs are written: its checkpoints and run.json are not needed."""
        for path in (self.previous, self.checkpoint, self.path / RUN_NAME):
            path.unlink(missing_ok=True)


def resume_hint(algorithm: str, out: str) -> str:
    return f"resume with: python -m jaxlander train {algorithm} --resume {out}"
