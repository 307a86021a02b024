"""The evaluations during DQN training (train/training_evals.py): beside training in a process
of their own they give the records they give inline, bit for bit; results that come late still
stop a seed at the evaluated parameters' env step; an interrupted run's evaluations in flight
never reach the next run."""

import time

import jax
import numpy as np
import pytest

from jaxlander.agents.qnetwork import QNetwork, init_params
from jaxlander.env.options import EnvOptions
from jaxlander.train.training_evals import EvalJob, EvalSettings, InlineEvals, ProcessEvals

SETTINGS = EvalSettings(hidden=(16,), episodes=3, options=EnvOptions(), backend="lean")


def _params(seed: int):
    params = init_params(QNetwork(hidden=(16,)), jax.random.key(seed))
    return jax.tree.map(np.asarray, params)


def _job(g: int, eval_seed: int, env_steps: int, final: bool = False) -> EvalJob:
    return EvalJob(g, eval_seed, env_steps, 1, 0.0, _params(g + eval_seed), final)


def test_an_evaluation_beside_training_gives_the_inline_record():
    jobs = [_job(0, 900_000, 100), _job(1, 900_001, 100), _job(0, 900_002, 200)]
    inline, beside = InlineEvals(SETTINGS), ProcessEvals(SETTINGS)
    try:
        for job in jobs:
            inline.submit(job)
            beside.submit(job)
        assert beside.pending(0) == 2 and beside.pending(1) == 1
        here = list(inline.finished(wait=False))
        there = list(beside.finished(wait=True))
    finally:
        beside.close()
    assert [j for j, _ in here] == [j for j, _ in there] == jobs  # in the order submitted
    assert [r for _, r in here] == [r for _, r in there]
    assert {r["episodes"] for _, r in here} == {3}
    assert beside.pending(0) == 0


def test_waiting_stops_where_no_evaluation_left_is_wanted_and_the_next_run_starts_clean():
    beside = ProcessEvals(SETTINGS)
    beside.submit(_job(0, 900_000, 100))
    beside.submit(_job(0, 900_001, 200))  # asked for before the loop knew of a solve at 100
    first = beside.server
    taken = list(beside.finished(wait=True, wanted=lambda job: job.env_steps <= 100))
    assert [j.env_steps for j, _ in taken] == [100]
    assert not beside.jobs  # the unwanted one was abandoned, its process ended
    deadline = time.monotonic() + 5
    while first.alive() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not first.alive()
    again = ProcessEvals(SETTINGS)  # a fresh process: no stale answer comes first
    try:
        job = _job(1, 900_005, 300)
        again.submit(job)
        ((got, record),) = list(again.finished(wait=True))
    finally:
        again.close()
    assert got == job
    assert record == list(_inline(job))[0][1]


def _inline(job):
    inline = InlineEvals(SETTINGS)
    inline.submit(job)
    return inline.finished(wait=True)


def test_a_failure_in_the_evaluation_process_is_raised_here():
    from jaxlander.train.training_evals import EvalProcessError

    beside = ProcessEvals(EvalSettings((16,), 2, EnvOptions(), backend="no-such-backend"))
    beside.submit(_job(0, 900_000, 100))
    with pytest.raises(EvalProcessError, match="the evaluation process failed") as err:
        list(beside.finished(wait=True))
    assert "no-such-backend" in str(err.value)
    beside.jobs.clear()
    beside.close()
