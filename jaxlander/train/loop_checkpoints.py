"""The one checkpoint-and-resume path of the trainers' env loops.

Like Dopamine's `bundle_and_checkpoint` / `unbundle`, a trainer supplies only its own tree:
at a check point, a `bundle()` of (tree, meta entries) it saves; on resume, a template of that
tree to restore into. Everything else is written once, here: seed validation, the run's meta
(as it reads back from a checkpoint, so that resume.RunDir.restore can compare it), the action
log and its replay through the fresh rollout with its check, the rollout's counters in the
meta, and the check point's sequence: metrics rows -> non-finite guard -> due? -> save -> Ctrl-C
(resume.py's docstring says why and how).
"""

from __future__ import annotations

import json
from typing import Callable, NamedTuple

import numpy as np

from jaxlander.train.resume import (
    ActionLog,
    RunDir,
    TrainingInterrupted,
    check_replay,
    replay_actions,
)


def checked_seeds(seeds) -> tuple[int, ...]:
    """The seeds as a tuple of distinct ints, or ValueError."""
    seeds = tuple(int(s) for s in seeds)
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct ints, got {seeds!r}")
    return seeds


def run_meta(**entries) -> dict:
    """The trainer's description of its run, as it reads back from a checkpoint's JSON: a resume
    continues only from a checkpoint whose entries equal these (in this order)."""
    return json.loads(json.dumps(entries))


def rollout_meta(rollout) -> dict:
    """The rollout's counters, which replaying the checkpoint's actions must land on."""
    return {
        "group_steps": rollout.group_steps.tolist(),
        "episodes_done": rollout.episodes_done.tolist(),
    }


class Health(NamedTuple):
    """What the non-finite guard checks at a check point."""

    finite: np.ndarray  # (S,) bool: every checked value of the seed is finite
    what: str  # what was checked, as the error names it ("Q-value", "TD loss or Q-value")
    step: np.ndarray | int  # the step the error names: per seed (S,), or one for all seeds
    unit: str = "vector step"  # what `step` counts


class LoopCheckpoints:
    """A trainer loop's side of a resumable run: its actions, check points and resume.

    `run_dir` None: no run folder, and `record` and `enabled` say so (nothing is logged)."""

    def __init__(self, run_dir: RunDir | None, run_meta: dict, rollout, seeds):
        self.run_dir, self.run_meta = run_dir, run_meta
        self.rollout, self.seeds = rollout, seeds
        self.actions = ActionLog(rollout.num_envs) if run_dir is not None else None

    @property
    def enabled(self) -> bool:
        return self.run_dir is not None

    @property
    def resuming(self) -> bool:
        return self.run_dir is not None and self.run_dir.resume

    def record(self, actions: np.ndarray) -> None:
        """The actions of one vector step, for a resume to replay."""
        if self.actions is not None:
            self.actions.append(actions)

    def restore(self, template_fn: Callable[[dict], dict]) -> tuple[dict, dict]:
        """(the trainer's tree, meta) of the newest good checkpoint, `template_fn(meta)` its
        template; the rollout has replayed the checkpoint's actions and landed on its counters."""
        n = self.rollout.num_envs

        def template(meta: dict) -> dict:
            return {**template_fn(meta), "actions": np.zeros((meta["vec_steps"], n), np.int8)}

        tree, meta = self.run_dir.restore(self.run_meta, template)
        actions = np.asarray(tree.pop("actions"))
        replay_actions(self.rollout, actions)
        check_replay(self.rollout, meta, self.run_dir.checkpoint)
        self.actions = ActionLog(n, actions)
        return tree, meta

    def check_point(
        self,
        metrics: dict,
        health: Health,
        bundle: Callable[[], tuple[dict, dict]],
        *,
        wall: float,
        final: bool = False,
    ) -> None:
        """metrics rows (`metrics`: RunDir.log_episodes' besides wall_s), the non-finite guard,
        then, when due (or on Ctrl-C) and not `final`, a checkpoint of `bundle()`'s tree and
        meta entries; TrainingInterrupted once it is saved on Ctrl-C."""
        self.run_dir.log_episodes(self.rollout, self.seeds, {**metrics, "wall_s": wall})
        self._guard(health)
        if not final:
            self._save_if_due(bundle, wall)

    def save_due(self) -> bool:
        """Whether the next check point saves a checkpoint (one is due, or Ctrl-C was pressed)."""
        return self.run_dir.due(int(self.rollout.episodes_done.sum()))

    def _save_if_due(self, bundle: Callable[[], tuple[dict, dict]], wall: float) -> None:
        """A checkpoint of `bundle()` when due (or on Ctrl-C, then TrainingInterrupted)."""
        run_dir, total = self.run_dir, int(self.rollout.episodes_done.sum())
        if not self.save_due():
            return
        tree, entries = bundle()
        vec_steps = int(self.actions.t)
        meta = {
            **self.run_meta,
            "vec_steps": vec_steps,
            "wall_s": wall,
            **entries,
            "rollout": rollout_meta(self.rollout),
        }
        tree = {**tree, "actions": self.actions.array()}
        path = run_dir.save(tree, meta, episodes_total=total)
        if run_dir.interrupt.requested:
            raise TrainingInterrupted(path, vec_steps)

    def _guard(self, health: Health) -> None:
        """NonFiniteError naming the seeds and the step where `health` found a non-finite value."""
        bad = np.flatnonzero(~np.asarray(health.finite))
        if bad.size:
            step = np.broadcast_to(health.step, np.shape(health.finite))[bad[0]]
            raise self.run_dir.nonfinite(
                health.what, [self.seeds[g] for g in bad], int(step), unit=health.unit
            )
