"""Where the greedy evaluations during DQN training run: here and at once (`InlineEvals`), or
in a process of their own beside training (`ProcessEvals`, train/eval_worker.py), so that the
acting and learning go on while the episodes play.

Either way an evaluation plays the parameters of one seed as they were when it was asked for,
on its own eval seed, with the protocol of train/eval_protocol.py: the same episodes and the
same record, bit for bit. Only when the loop learns the result differs, and the loop
(train/dqn_trainer.py) lets nothing but a seed's stop depend on it, so the stop names the
evaluated parameters' env step either way.

The interface: `submit(job)`; `finished(wait, wanted)` yields the (job, result) pairs in hand,
in the order submitted (with wait=True, all of them but those left that `wanted` turns down,
asked as they come); `pending(g)` counts seed g's jobs not yet given back; `close()`.
"""

from __future__ import annotations

from collections import deque
from typing import Iterator, NamedTuple

from jaxlander.env.options import EnvOptions
from jaxlander.train.worker_process import WorkerProcessError, worker

EVAL_MODULE = "jaxlander.train.eval_worker"


class EvalJob(NamedTuple):
    """One evaluation of one seed's parameters, as the loop asked for it."""

    g: int  # the seed's place in the population
    eval_seed: int  # the evaluation's env seed (env/seeding.during_training_eval_seed)
    env_steps: int  # the seed's env steps when its parameters were taken
    train_episodes: int  # its finished training episodes then
    wall_s: float  # the run's seconds then
    params: dict  # the seed's parameters then (host arrays)
    final: bool  # the evaluation of the final parameters, after training


class EvalSettings(NamedTuple):
    """What every evaluation of a run shares."""

    hidden: tuple[int, ...]
    episodes: int
    options: EnvOptions
    backend: str


def evaluate_job(settings: EvalSettings, params, eval_seed: int) -> dict:
    """The evaluation record (eval_protocol.EvalResult.as_dict) of one job's parameters."""
    from jaxlander.agents.dqn_agent import DQNAgent
    from jaxlander.train.eval_protocol import evaluate

    agent = DQNAgent(params, settings.hidden)
    return evaluate(
        agent,
        episodes=settings.episodes,
        seed=eval_seed,
        options=settings.options,
        backend=settings.backend,
    ).as_dict()


class InlineEvals:
    """Each evaluation runs when submitted, in this process."""

    beside = False  # the loop pauses for each one

    def __init__(self, settings: EvalSettings):
        self.settings, self._done = settings, []

    def submit(self, job: EvalJob) -> None:
        self._done.append((job, evaluate_job(self.settings, job.params, job.eval_seed)))

    def finished(self, wait: bool, wanted=None) -> Iterator[tuple[EvalJob, dict]]:
        done, self._done = self._done, []
        yield from done

    def pending(self, g: int) -> int:
        return 0

    def close(self) -> None:
        pass


class EvalProcessError(WorkerProcessError):
    """The evaluation process failed; the message carries its traceback."""


class ProcessEvals:
    """The evaluations run in a child process, one after another, while the loop goes on."""

    beside = True

    def __init__(self, settings: EvalSettings):
        self.settings = settings
        self.server = worker(EVAL_MODULE, "the evaluation process", EvalProcessError)
        self.jobs: deque[EvalJob] = deque()

    def submit(self, job: EvalJob) -> None:
        self.server.send("evaluate", self.settings, job.params, job.eval_seed)
        self.jobs.append(job)

    def finished(self, wait: bool, wanted=None) -> Iterator[tuple[EvalJob, dict]]:
        """With `wanted` (a job -> bool), waiting stops where no job left is wanted: those are
        abandoned (their process ended), not waited for."""
        while self.jobs:
            if not self.server.ready():
                if not wait:
                    return
                if wanted is not None and not any(map(wanted, self.jobs)):
                    self.close()
                    return
            result = self.server.receive()
            yield self.jobs.popleft(), result

    def pending(self, g: int) -> int:
        return sum(job.g == g for job in self.jobs)

    def close(self) -> None:
        """Evaluations still running (an interrupted run) would answer the next run's first
        requests: their process is ended instead, and the next run starts a fresh one."""
        if self.jobs:
            self.server.kill()
            self.jobs.clear()


def open_evals(settings: EvalSettings, beside: bool):
    """A run's evaluations: in a process beside training, or inline."""
    return ProcessEvals(settings) if beside else InlineEvals(settings)
