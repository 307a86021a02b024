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


def _loop_and_run(stop_on_solve: bool = True):
    from types import SimpleNamespace

    from jaxlander.train.dqn_config import preset
    from jaxlander.train.dqn_loop import fresh_loop
    from jaxlander.train.learner_engines import zero_metrics
    from jaxlander.train.progress import Progress

    params = jax.tree.map(lambda x: np.stack([x, x]), _params(0))  # two seeds
    loop = fresh_loop(params, zero_metrics(2), None, 2)
    run = SimpleNamespace(
        config=preset("fast", stop_on_solve=stop_on_solve),
        evaluations=[[], []],
        bar=Progress(False, 10, "test", unit="step"),
        seeds=(0, 1),
        start=time.perf_counter(),
    )
    return run, loop


def _record(mean: float) -> dict:
    return {"mean": mean, "ci_low": mean, "ci_high": mean, "episodes": 3}


def test_a_late_solve_stops_its_seed_at_the_evaluated_step_and_drops_what_came_after():
    from jaxlander.train.dqn_trainer import _take_result

    run, loop = _loop_and_run()
    loop = _take_result(run, loop, _job(1, 1000, 100), _record(150.0))
    loop = _take_result(run, loop, _job(1, 1001, 200), _record(230.0))  # solves
    assert loop.done.tolist() == [False, True] and loop.stop_step.tolist() == [-1, 200]
    assert (loop.solved[1], loop.best[1]) == (1, 1)
    # asked for at 300 env steps, before the loop knew of the solve: training had ended at 200
    loop = _take_result(run, loop, _job(1, 1002, 300), _record(260.0))
    assert [r["env_steps"] for r in run.evaluations[1]] == [100, 200]
    assert (loop.best[1], loop.stop_step[1]) == (1, 200)
    np.testing.assert_array_equal(  # the best parameters are the solving job's
        loop.best_params["params"]["Dense_0"]["kernel"][1],
        _job(1, 1001, 200).params["params"]["Dense_0"]["kernel"],
    )
    assert run.evaluations[0] == [] and not loop.done[0]


def test_a_final_evaluation_that_scores_200_marks_the_solve_but_no_stop():
    from jaxlander.train.dqn_trainer import _take_result

    run, loop = _loop_and_run()
    loop = _take_result(run, loop, _job(0, 1000, 500, final=True), _record(210.0))
    assert loop.solved[0] == 0 and loop.stop_step[0] == -1
    run, loop = _loop_and_run(stop_on_solve=False)
    loop = _take_result(run, loop, _job(0, 1000, 500), _record(210.0))
    assert loop.solved[0] == 0 and loop.stop_step[0] == -1 and not loop.done[0]


def test_the_bar_names_the_seeds_evaluated_beside_training_until_their_results_come(capsys):
    from jaxlander.train.progress import Progress

    bar = Progress(True, 100, "dqn x3", unit="step")
    record = {"env_steps": 10, "mean": 1.0, "ci_low": 0.0, "ci_high": 2.0, "episodes": 5}
    bar.evaluating(0, 10, 5, beside=True)
    bar.evaluating(2, 10, 5, beside=True)
    assert bar.bar.desc == "dqn x3 (evaluating seed 0, 2 beside training)"
    bar.evaluated(0, record, solved=False)
    assert bar.bar.desc == "dqn x3 (evaluating seed 2 beside training)"
    bar.evaluated(2, record, solved=False)
    assert bar.bar.desc == "dqn x3"
    bar.evaluating(1, 10, 5)  # inline: the loop pauses for it
    assert bar.bar.desc == "dqn x3: evaluating seed 1 (5 greedy episodes)"
    bar.evaluated(1, record, solved=True)
    bar.evaluating(1, 20, 5, beside=True)  # asked for before the loop knew of the solve
    bar.stopped(10, "stopped: solved")
    err = capsys.readouterr().err
    assert err.count("greedy evaluation at 10 env steps") == 3
    last = [f for f in err.replace("\r", "\n").split("\n") if "stopped: solved" in f][-1]
    assert last.startswith("dqn x3: ") and "beside" not in last
