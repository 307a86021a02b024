"""The DQN loop's state: DQNLoop, the one tree it carries (and a checkpoint saves as it is), and
DQNRun, what a run works with besides it (the population's functions, the learner, the envs,
the staging of chunks, the evaluation records, the phase clock, the bar and the checkpoints).
The loop itself is train/dqn_trainer.py; `bundle` and `unbundle` put the tree, the learner's
snapshot (train/learner_engines.py), the records and the clock into a checkpoint and take them
out."""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import jax
import numpy as np

from jaxlander.agents import replay
from jaxlander.agents.dqn_learner import Metrics, Population
from jaxlander.env.rollout import VecRollout
from jaxlander.lander import OBS_DIM
from jaxlander.train.dqn_config import DQNConfig
from jaxlander.train.learner_engines import LearnerSnapshot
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


class DQNLoop(NamedTuple):
    """Everything the loop carries from one chunk to the next, and all a checkpoint saves of it
    (the learner's state, `DQNRun.learner`, and the evaluation records, `DQNRun.evaluations`,
    aside): one tree of arrays, seed-major (S, ...), updated with `_replace`. No field is ever
    None, so it saves and restores as it is."""

    actor: dict  # host copy of the parameters acting uses
    act_keys: jax.Array  # (S,) typed PRNG keys for acting
    actor_metrics: Metrics  # the losses of the update `actor` came from: logged, shown
    chunks: np.ndarray  # () int64: chunks staged
    grad_calls: np.ndarray  # () int64: update calls that took gradient steps
    done: np.ndarray  # (S,) bool: the seed has stopped
    stop_step: np.ndarray  # (S,) int64: its env steps when it stopped on a solve; -1: did not
    last_eval_step: np.ndarray  # (S,) int64: its env steps at its last evaluation
    best: np.ndarray  # (S,) int64: index of its best evaluation so far; -1: none yet
    solved: np.ndarray  # (S,) int64: index of its first evaluation >= solve_score; -1: none
    best_params: dict  # host tree (S, ...): the parameters of each seed's best evaluation


def fresh_loop(params: dict, metrics: Metrics, act_keys, num_seeds: int) -> DQNLoop:
    """The loop before its first step: the initial parameters (host arrays) act and stand in as
    the best."""
    none = np.full(num_seeds, -1, np.int64)
    return DQNLoop(
        actor=params,
        act_keys=act_keys,
        actor_metrics=metrics,
        chunks=np.zeros((), np.int64),
        grad_calls=np.zeros((), np.int64),
        done=np.zeros(num_seeds, bool),
        stop_step=none,
        last_eval_step=np.full(num_seeds, -(10**18), np.int64),
        best=none,
        solved=none,
        best_params=params,
    )


@dataclass
class DQNRun:
    """What one training run works with besides its loop state: the population's functions (for
    acting), the learner, the envs and their rollout, the per-seed logs, the clock, the bar and
    the checkpoints."""

    config: DQNConfig
    seeds: tuple[int, ...]
    pop: Population
    learner: object  # train/learner_engines: a LocalLearner or a ProcessLearner
    env: object  # the vector env
    rollout: VecRollout
    stager: Stager
    evaluations: list[list[dict]]  # per seed, the records of its evaluations during training
    timer: Timer
    bar: Progress
    evals: object  # train/training_evals: where the evaluations during training run
    checkpoints: LoopCheckpoints
    start: float  # perf_counter at the start of the run (resumed: less the time before)
    engine: str  # where the learner runs (learner_engines.ENGINES)

    @property
    def backend(self) -> str:
        return getattr(self.env, "backend_name", "gymnasium")

    def counted(self, loop: DQNLoop) -> int:
        """Mean env steps per seed that count toward the budget (the bar's position)."""
        return counted_steps(self.rollout.group_steps, stop_steps(loop), self.config.total_steps)


def stop_steps(loop: DQNLoop) -> list[int | None]:
    """Each seed's env steps when it stopped on a solve, or None."""
    return [None if s < 0 else int(s) for s in loop.stop_step]


def finite_by_seed(tree) -> np.ndarray:
    """(S,) whether every leaf of a seed-major host pytree is finite."""
    leaves = jax.tree.leaves(tree)
    return np.all(
        [np.isfinite(np.asarray(x)).reshape(len(x), -1).all(axis=1) for x in leaves], axis=0
    )


# The tree a checkpoint holds; 1 was the loop state before it was one tree, 2 that tree with the
# learner state inside it (3 keeps it apart: it may live in another process).
LOOP_FORMAT = 3


def bundle(run: DQNRun, loop: DQNLoop) -> tuple[dict, dict]:
    """(tree, meta entries) a checkpoint saves: the loop as it is, the learner's snapshot, the
    evaluation records and the phase clock."""
    tree = {"loop": loop, "learner": run.learner.snapshot()}
    return tree, {"evaluations": run.evaluations, "timer": run.timer.total}


def unbundle(run: DQNRun, fresh: DQNLoop) -> DQNLoop:
    """The loop of the newest good checkpoint, `fresh` its template; the learner restored, the
    evaluation records and the clock back in the run, the rollout replayed to where it was."""
    template = {"loop": fresh, "learner": run.learner.snapshot()}
    tree, meta = run.checkpoints.restore(lambda meta: template)
    run.evaluations = [list(records) for records in meta["evaluations"]]
    run.timer.total = dict(meta["timer"])
    run.start = time.perf_counter() - float(meta["wall_s"])
    loop = tree["loop"]
    host = ("actor", "best_params", "actor_metrics")
    loop = loop._replace(**{name: host_copy(getattr(loop, name)) for name in host})
    snapshot = tree["learner"]
    run.learner.restore(LearnerSnapshot(snapshot.state, host_copy(snapshot.metrics)))
    return loop
