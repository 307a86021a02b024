"""Where a DQN population learns: in this process on an XLA CPU device, or in a process of its
own on the other core.

The loop (train/dqn_trainer.py) sees one interface, whichever engine runs it:
`store(batch, valid)` and `update(batch, valid)` send a chunk; `latest()` gives (parameters, the
last update's losses) as host arrays after every chunk sent so far, waiting for them; `lagged()`
gives them after every update but the last one sent (what acting uses with overlap: the fixed
one-update delay); `snapshot()` and `restore(snapshot)` take the whole learner out (a checkpoint's
LearnerSnapshot) and put it back (a resume).

- `LocalLearner`: the state on one device of this process (jitted calls, dispatched
  asynchronously). With two devices (`acting_and_learning_devices`) the update runs beside the
  act calls, but in the same process: the env loop's Python, the act calls and the update share
  one XLA thread pool and the GIL.
- `ProcessLearner`: the state in a child process (train/learner_worker.py, kept for the next
  run) with synchronous dispatch and one XLA pool thread. Its only work is the updates, so
  while it takes one, this process acts and steps the envs on the other core; the next chunk
  is sent before the answer to the last is read, so it never waits on a round trip. (The
  evaluations during training then run beside both, train/training_evals.py.) It computes what
  LocalLearner computes, the same compiled programs on the same CPU, so the two give the same
  parameters bit for bit (tests/train/test_learner_engines.py).

The engine is `JAXLANDER_DQN_ENGINE`: "process" (the default where this process may run on two
cores or more; one core falls back to "one-device"), "two-devices" or "one-device"."""

from __future__ import annotations

import os
from typing import NamedTuple

import jax
import numpy as np

from jaxlander.agents.dqn_learner import DQNState, Metrics, make_population
from jaxlander.agents.dqn_spec import LearnerSpec
from jaxlander.train.worker_process import WorkerProcess, WorkerProcessError, worker

ENGINE_ENV = "JAXLANDER_DQN_ENGINE"
ENGINES = ("process", "two-devices", "one-device")


def engine_setting() -> str:
    """The engine JAXLANDER_DQN_ENGINE names (default "process"), or ValueError."""
    value = os.environ.get(ENGINE_ENV, "process")
    if value not in ENGINES:
        raise ValueError(f"{ENGINE_ENV} must be one of {ENGINES}, got {value!r}")
    return value


def usable_cores() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()


def chosen_engine() -> str:
    """The engine this run takes: the setting, except that "process" needs two cores (a sweep
    worker pinned to one would only add the messages' cost) and falls back to "one-device",
    and on Windows (no pass_fds) to "two-devices"."""
    engine = engine_setting()
    if engine == "process" and os.name == "nt":  # no file descriptors to hand a subprocess
        return "two-devices"
    return "one-device" if engine == "process" and usable_cores() < 2 else engine


def to_host(tree):
    """A pytree as numpy arrays, typed PRNG keys as their key data (what a pipe can carry)."""

    def leaf(x):
        if _is_key(x):
            return np.array(jax.random.key_data(x))
        return np.array(x)  # a copy: safe against a later donation of the buffer

    return jax.tree.map(leaf, tree)


def _is_key(x) -> bool:
    return isinstance(x, jax.Array) and jax.dtypes.issubdtype(x.dtype, jax.dtypes.prng_key)


def from_host(state: DQNState, device=None) -> DQNState:
    """A learner state from to_host's form (or a checkpoint's, keys typed already), on `device`."""
    key = state.key if _is_key(state.key) else jax.random.wrap_key_data(np.asarray(state.key))
    return jax.device_put(state._replace(key=key), device)


class LearnerSnapshot(NamedTuple):
    """All of a learner a checkpoint saves: its state and its last update's losses."""

    state: DQNState
    metrics: Metrics


def zero_metrics(num_seeds: int) -> Metrics:
    return Metrics(*(np.zeros(num_seeds, np.float32) for _ in Metrics._fields))


class LocalLearner:
    """The population's state on an XLA device of this process."""

    def __init__(self, spec: LearnerSpec, init_keys, device):
        self.pop, self.device = make_population(spec), device
        self._state = jax.device_put(self.pop.init(init_keys), device)  # updates follow it
        self._metrics = zero_metrics(len(init_keys))
        self._lagged = self.latest()

    def store(self, batch, valid) -> None:
        self._state = self.pop.store(self._state, batch, valid)

    def update(self, batch, valid) -> None:
        # the state is donated to the update: what lagged() gives is copied out first (this
        # waits for the update before, as acting would next)
        self._lagged = self.latest()
        self._state, self._metrics = self.pop.update(self._state, batch, valid)

    def latest(self) -> tuple[dict, Metrics]:
        return to_host(self._state.params), to_host(self._metrics)

    def lagged(self) -> tuple[dict, Metrics]:
        return self._lagged

    def snapshot(self) -> LearnerSnapshot:
        return LearnerSnapshot(self._state, to_host(self._metrics))

    def restore(self, snapshot: LearnerSnapshot) -> None:
        self._state, self._metrics = from_host(snapshot.state, self.device), snapshot.metrics
        self._lagged = self.latest()

    def close(self) -> None:
        pass


class LearnerProcessError(WorkerProcessError):
    """The learner process failed; the message carries its traceback."""


class ProcessLearner:
    """The population's state in a child process; one request at a time, answered in order."""

    def __init__(self, spec: LearnerSpec, init_keys):
        self.server = _server()
        self.pending = 0  # updates sent whose parameters have not come back
        keys = np.asarray(jax.random.key_data(init_keys))
        self._latest = self.server.call("init", spec, keys)

    def store(self, batch, valid) -> None:
        self.server.send("store", batch, valid)

    def update(self, batch, valid) -> None:
        self.server.send("update", batch, valid)
        self.pending += 1

    def latest(self) -> tuple[dict, Metrics]:
        return self._received(leave=0)

    def lagged(self) -> tuple[dict, Metrics]:
        """The answer to the update before the last: the last one stays queued in the learner
        process, which starts it as soon as it is free."""
        return self._received(leave=1)

    def _received(self, leave: int) -> tuple[dict, Metrics]:
        while self.pending > leave:
            self._latest = self.server.receive()
            self.pending -= 1
        return self._latest

    def snapshot(self) -> LearnerSnapshot:
        self.latest()
        state = from_host(DQNState(*self.server.call("state")))
        return LearnerSnapshot(state, self._latest[1])

    def restore(self, snapshot: LearnerSnapshot) -> None:
        self.latest()
        params = self.server.call("restore", tuple(to_host(snapshot.state)))
        self._latest = (params, to_host(snapshot.metrics))

    def close(self) -> None:
        """Nothing left in flight, so the server can take the next run of its spec; a server
        that failed is shut down (the next run starts a fresh one)."""
        try:
            self.latest()
        except LearnerProcessError:
            self.server.close()


LEARNER_MODULE = "jaxlander.train.learner_worker"


def _server() -> WorkerProcess:
    return worker(LEARNER_MODULE, "the DQN learner process", LearnerProcessError)


def open_learner(spec: LearnerSpec, init_keys, engine: str, learning_device=None):
    """The learner of one run: its engine's, its state initialised from `init_keys` (S,)."""
    if engine == "process":
        return ProcessLearner(spec, init_keys)
    return LocalLearner(spec, init_keys, learning_device)
