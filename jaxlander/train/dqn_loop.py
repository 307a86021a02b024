"""The DQN loop's state: DQNLoop, the one tree it carries (and a checkpoint saves), and
DQNRun, what a run works with besides it (the population's functions, the envs, the staging of
chunks, the per-seed evaluation logs, the phase clock, the bar and the checkpoints). The loop
itself is train/dqn_trainer.py; `bundle` and `unbundle` are the loop state as a checkpoint holds
it."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import jax
import numpy as np

from jaxlander.agents import replay
from jaxlander.agents.dqn_learner import DQNState, Metrics, Population
from jaxlander.env.rollout import VecRollout
from jaxlander.lander import OBS_DIM
from jaxlander.train.dqn_config import DQNConfig
from jaxlander.train.loop_checkpoints import LoopCheckpoints
from jaxlander.train.progress import Progress, counted_steps


def host_copy(tree):
    return jax.tree.map(np.array, tree)  # np.array copies: safe against later donation


def seed_slice(tree, g: int):
    return jax.tree.map(lambda x: x[g], tree)


class Stager:
    """numpy staging of `train_every` vector steps, handed to the update as (S, M*E, ...)."""

    def __init__(self, steps: int, num_seeds: int, envs: int):
        self.steps, self.num_seeds, self.envs = steps, num_seeds, envs
        self.filled = 0  # vector steps staged so far
        self._new()

    def _new(self):  # fresh arrays each chunk: an update in flight may still read the last ones
        m, n = self.steps, self.num_seeds * self.envs
        self.obs = np.empty((m, n, OBS_DIM), np.float32)
        self.next_obs = np.empty((m, n, OBS_DIM), np.float32)
        self.action = np.empty((m, n), np.int32)
        self.reward = np.empty((m, n), np.float32)
        self.terminated = np.empty((m, n), bool)
        self.valid = np.empty((m, n), bool)

    def put(self, obs, action, step) -> bool:
        """Stage one vector step; whether the chunk is full."""
        t = self.filled
        self.obs[t], self.action[t], self.next_obs[t] = obs, action, step.obs
        self.reward[t], self.terminated[t] = step.reward, step.terminated
        self.valid[t] = ~step.reset_step
        self.filled += 1
        return self.filled == self.steps

    def take(self) -> tuple[replay.Batch, np.ndarray]:
        m, s, e = self.steps, self.num_seeds, self.envs

        def seed_major(x):  # (M, S*E, ...) -> (S, M*E, ...)
            x = x.reshape(m, s, e, *x.shape[2:]).swapaxes(0, 1)
            return x.reshape(s, m * e, *x.shape[3:])

        columns = (self.obs, self.action, self.reward, self.next_obs, self.terminated)
        batch = replay.Batch(*(seed_major(a) for a in columns))
        valid = seed_major(self.valid)
        self.filled = 0
        self._new()
        return batch, valid


class Timer:
    """Accumulated seconds per phase of the loop (env, act, update, wait, eval)."""

    def __init__(self):
        self.total: dict[str, float] = {}
        self._t = time.perf_counter()

    def lap(self, name: str):
        now = time.perf_counter()
        self.total[name] = self.total.get(name, 0.0) + now - self._t
        self._t = now


class Best(NamedTuple):
    """A seed's best evaluation during training so far."""

    mean: float  # its mean return
    params: object  # the seed's parameters it evaluated (a host pytree)
    record: dict  # the evaluation record


class SeedLog:
    """Per-seed evaluations, the best-evaluated parameters and the stop decision."""

    def __init__(self, seed: int):
        self.seed = seed
        self.evaluations: list[dict] = []
        self.best: Best | None = None
        self.solved: dict | None = None
        self.stop_step: int | None = None
        self.last_eval_step = -(10**18)

    def to_meta(self) -> dict:
        """The log as a checkpoint's meta holds it (the best parameters go in its tree)."""
        return {
            "evaluations": self.evaluations,
            "solved": self.solved,
            "stop_step": self.stop_step,
            "last_eval_step": self.last_eval_step,
            "best": None if self.best is None else [self.best.mean, self.best.record],
        }

    def restore(self, saved: dict, best_params) -> None:
        """Back to what `to_meta` saved, `best_params` the tree's best parameters (or None)."""
        self.evaluations = list(saved["evaluations"])
        self.solved, self.stop_step = saved["solved"], saved["stop_step"]
        self.last_eval_step = saved["last_eval_step"]
        if saved["best"] is not None:
            self.best = Best(saved["best"][0], best_params, saved["best"][1])


class DQNLoop(NamedTuple):
    """Everything the loop carries from one chunk to the next: what a checkpoint saves (with the
    seed logs), updated with `_replace`."""

    state: DQNState  # the population's learner state, seed-major (S, ...)
    actor: dict  # host copy of the parameters acting uses
    act_keys: jax.Array  # (S,) typed PRNG keys for acting
    metrics: Metrics | None  # the last update's losses; None before learning starts
    actor_metrics: Metrics | None  # the losses of the update `actor` came from: logged, shown
    chunks: int  # chunks staged
    grad_calls: int  # update calls that took gradient steps


@dataclass
class DQNRun:
    """What one training run works with besides its loop state: the population's functions, the
    envs and their rollout, the per-seed logs, the clock, the bar and the checkpoints."""

    config: DQNConfig
    seeds: tuple[int, ...]
    pop: Population
    env: object  # the vector env
    rollout: VecRollout
    stager: Stager
    logs: list[SeedLog]
    done: np.ndarray  # (S,) bool: the seed has stopped
    timer: Timer
    bar: Progress
    eval_options: dict  # the env options of the evaluations (the training backend included)
    checkpoints: LoopCheckpoints
    start: float  # perf_counter at the start of the run (resumed: less the time before)

    @property
    def backend(self) -> str:
        return getattr(self.env, "backend_name", "gymnasium")

    def stop_steps(self) -> list[int | None]:
        return [log.stop_step for log in self.logs]

    def counted(self) -> int:
        """Mean env steps per seed that count toward the budget (the bar's position)."""
        return counted_steps(self.rollout.group_steps, self.stop_steps(), self.config.total_steps)


def finite_by_seed(tree) -> np.ndarray:
    """(S,) whether every leaf of a seed-major host pytree is finite."""
    leaves = jax.tree.leaves(tree)
    return np.all(
        [np.isfinite(np.asarray(x)).reshape(len(x), -1).all(axis=1) for x in leaves], axis=0
    )


_OPTIONAL = {"metrics": "metrics", "shown": "actor_metrics"}  # checkpoint key: DQNLoop field


def bundle(run: DQNRun, loop: DQNLoop) -> tuple[dict, dict]:
    """(tree, meta entries) a checkpoint saves of the loop: the learner and acting state, the
    losses once there are any, each seed's best parameters; the counters and the seed logs."""
    tree = {"state": loop.state, "actor": loop.actor, "act_keys": loop.act_keys}
    has = sorted(key for key, name in _OPTIONAL.items() if getattr(loop, name) is not None)
    tree.update({key: getattr(loop, _OPTIONAL[key]) for key in has})
    tree["best"] = {
        str(g): log.best.params for g, log in enumerate(run.logs) if log.best is not None
    }
    meta = {
        "chunks": loop.chunks,
        "grad_calls": loop.grad_calls,
        "has": has,
        "done": run.done.tolist(),
        "timer": run.timer.total,
        "logs": [log.to_meta() for log in run.logs],
    }
    return tree, meta


def unbundle(run: DQNRun, fresh: DQNLoop) -> DQNLoop:
    """The loop state (and seed logs, stops, clock) of the newest good checkpoint, `fresh`
    shaping its template; the rollout replayed to where it was."""
    one = seed_slice(fresh.actor, 0)
    zero_metrics = Metrics(*(np.zeros(len(run.logs), np.float32) for _ in Metrics._fields))

    def template(meta: dict) -> dict:
        tree = {"state": fresh.state, "actor": fresh.actor, "act_keys": fresh.act_keys}
        tree.update({key: zero_metrics for key in meta["has"]})
        saved_logs = enumerate(meta["logs"])
        tree["best"] = {str(g): one for g, saved in saved_logs if saved["best"] is not None}
        return tree

    tree, meta = run.checkpoints.restore(template)
    for g, (log, saved) in enumerate(zip(run.logs, meta["logs"])):
        best = tree["best"].get(str(g))
        log.restore(saved, None if best is None else host_copy(best))
    run.done[:] = meta["done"]
    run.timer.total = dict(meta["timer"])
    run.start = time.perf_counter() - float(meta["wall_s"])
    return DQNLoop(
        state=tree["state"],
        actor=host_copy(tree["actor"]),
        act_keys=tree["act_keys"],
        metrics=tree.get("metrics"),
        actor_metrics=tree.get("shown"),
        chunks=int(meta["chunks"]),
        grad_calls=int(meta["grad_calls"]),
    )
