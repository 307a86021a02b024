"""train_dqn: the Python env loop around the vmapped DQN population.

Per vector step: one jitted call acts for every env of every seed; the step's transitions
are staged in numpy (autoreset steps masked out). Every `train_every` vector steps one jitted
call appends the chunk to each seed's replay buffer and takes `grad_steps` gradient steps.
With `overlap`, acting uses the parameters of the previous update call, so the update runs
(asynchronously, on the other core) while Python steps the envs. Greedy 100-episode
evaluations are asked for when a seed's recent training mean passes `eval_threshold`; with
the process engine they run beside training in a process of their own
(train/training_evals.py), elsewhere at once, and either way a solve stops its seed at the
evaluated parameters' env step, with the same records. Their time counts in the wall-clock.
The progress bar (train/progress.py) shows each evaluation as its result comes and ends where
training stopped, saying why.

The loop carries one named tree, DQNLoop (train/dqn_loop.py), and reads as its phases: act
and step the envs (`_act_and_step`), learn from a full chunk (`_learn`), and every
CHECK_EVERY_CHUNKS chunks ask for evaluations, take in their results and stop seeds
(`_check_seeds`, `_settle`), report progress
(`_show_progress`) and checkpoint (`_check_point`, through the trainers' one path in
train/loop_checkpoints.py, which saves what dqn_loop.bundle gives and resumes through
dqn_loop.unbundle).
"""

from __future__ import annotations

import os
import time

import jax
import numpy as np

from jaxlander.agents.dqn_agent import DQNAgent
from jaxlander.agents.dqn_learner import make_population
from jaxlander.env.backends import BackendName, choose_backend
from jaxlander.env.make import make_vec_env
from jaxlander.env.options import EnvOptions
from jaxlander.env.rollout import Episodes, VecRollout
from jaxlander.env.seeding import (
    DURING_TRAINING_EVAL_SEED,
    during_training_eval_seed,
    population_env_seeds,
)
from jaxlander.lander import OBS_DIM
from jaxlander.train.dqn_config import (  # noqa: F401 - re-exported: the config beside the loop
    EPSILON_SCHEDULES,
    PRESETS,
    DQNConfig,
    epsilon,
    preset,
)
from jaxlander.train.dqn_loop import (
    LOOP_FORMAT,
    DQNLoop,
    DQNRun,
    Stager,
    Timer,
    bundle,
    finite_by_seed,
    fresh_loop,
    host_copy,
    seed_slice,
    stop_steps,
    unbundle,
)
from jaxlander.train.eval_protocol import DEFAULT_EVAL_ENVS
from jaxlander.train.learner_engines import chosen_engine, open_learner
from jaxlander.train.loop_checkpoints import Health, LoopCheckpoints, checked_seeds, run_meta
from jaxlander.train.progress import Progress, stop_reason
from jaxlander.train.result import SeedRun, TrainResult
from jaxlander.train.resume import RunDir
from jaxlander.train.training_evals import EvalJob, EvalSettings, open_evals
from jaxlander.train.xla_threads import (
    acting_and_learning_devices,
    client_exists,
    configure_for_env_loop,
)

CHECK_EVERY_CHUNKS = 64  # update chunks between check points (evaluations, progress, checkpoint)


def train_dqn(
    config: DQNConfig,
    seeds,
    env: EnvOptions,
    *,
    progress: bool = True,
    backend: BackendName = "auto",
    run_dir: RunDir | None = None,
    on_progress=None,
) -> TrainResult:
    """Train one DQN per seed (a vmapped population) on LunarLander-v3 under `env`.

    With `run_dir` (resume.RunDir) the run writes metrics.csv, checkpoints at its check points
    (every 64 update chunks), guards against non-finite losses and parameters and saves on
    Ctrl-C; a RunDir opened with resume=True continues from its checkpoint (resume.py).
    `backend`: make_vec_env's (the one used is recorded in the result and its provenance).
    `on_progress`, if given, is called at each check point with the share of the env-step
    budget behind the population (a sweep's ETA reads it)."""
    seeds = _checked_dqn_seeds(seeds)
    options = EnvOptions.of(env)
    run, loop = _start(config, seeds, options, progress=progress, backend=backend, run_dir=run_dir)
    try:
        if run.checkpoints.resuming:
            loop = unbundle(run, loop)
        stepped, loop_start = int(run.rollout.group_steps.sum()), time.perf_counter()
        loop = _train(run, loop, on_progress)
        # the loop's own pace: no setup before it, no final evaluations after it
        loop_s = time.perf_counter() - loop_start
        loop_steps = int(run.rollout.group_steps.sum()) - stepped
        loop = _settle(run, loop, wait=True)  # the evaluations still running beside training
        run.bar.stopped(run.counted(loop), stop_reason(seeds, stop_steps(loop), config.total_steps))
        loop = _final_checks(run, loop)
        wall = time.perf_counter() - run.start
        result = _result(run, loop, options, wall=wall, loop_steps=loop_steps, loop_s=loop_s)
    finally:
        run.learner.close()
        run.evals.close()
        run.env.close()
        run.bar.close()
    return result


def _checked_dqn_seeds(seeds) -> tuple[int, ...]:
    seeds = checked_seeds(seeds)
    if max(seeds) >= DURING_TRAINING_EVAL_SEED or min(seeds) < 0:
        raise ValueError(
            f"DQN seeds must be in [0, {DURING_TRAINING_EVAL_SEED}), got {seeds!r}: a seed's "
            f"final evaluation plays its own eval seed, and the evaluations during training "
            f"play eval seeds {DURING_TRAINING_EVAL_SEED} and up"
        )
    return seeds


def _start(config: DQNConfig, seeds, options: EnvOptions, *, progress, backend, run_dir):
    """(the run, its first loop state): fresh learners, envs reset, nothing stepped."""
    c, num_seeds, envs = config, len(seeds), config.envs_per_seed
    start = time.perf_counter()
    engine = chosen_engine()
    acting, learning = _devices(engine)
    keys = jax.vmap(lambda s: jax.random.split(jax.random.key(s)))(np.array(seeds))  # (S, 2)
    learner = open_learner(c.learner_spec, keys[:, 0], engine, learning)
    try:
        params, metrics = learner.latest()
        loop = fresh_loop(params, metrics, jax.device_put(keys[:, 1], acting), num_seeds)
        env = make_vec_env(num_seeds * envs, options=options, backend=backend)
    except BaseException:
        learner.close()
        raise
    rollout = VecRollout(env, population_env_seeds(seeds, envs), num_groups=num_seeds)
    meta = run_meta(
        loop_format=LOOP_FORMAT,
        config=c.to_dict(),
        seeds=list(seeds),
        env_options=options.describe(),
        backend=getattr(env, "backend_name", "gymnasium"),
    )
    run = DQNRun(
        config=c,
        seeds=seeds,
        pop=make_population(c.learner_spec),
        learner=learner,
        env=env,
        rollout=rollout,
        stager=Stager(c.train_every, num_seeds, envs),
        evaluations=[[] for _ in seeds],
        timer=Timer(),
        bar=Progress(progress, c.total_steps, f"dqn x{num_seeds}", unit="step", mininterval=1.0),
        evals=_open_evals(engine, env, options, c),
        checkpoints=LoopCheckpoints(run_dir, meta, rollout, seeds),
        start=start,
        engine=engine,
    )
    return run, loop


def _devices(engine: str):
    """(acting device, learning device) of this process for `engine` (learner_engines.py). The
    process engine's act calls run in this process alone: synchronous dispatch and one pool
    thread suit them, where the process has not started JAX yet."""
    if engine == "two-devices":
        return acting_and_learning_devices()
    if engine == "process" and not client_exists():
        configure_for_env_loop()
    device = jax.devices("cpu")[0]
    return device, device


def _open_evals(engine: str, env, options: EnvOptions, config: DQNConfig):
    """The run's evaluations: beside training in a process of their own where the learner has
    one (the process engine: two cores), else here, on _eval_backend's backend."""
    beside = engine == "process"
    # beside: the training env's own backend (its process is the parallelism lean_mp gives inline)
    trained_on = getattr(env, "backend_name", "gymnasium")
    backend = trained_on if beside else _eval_backend(env, options, config)
    settings = EvalSettings(config.hidden, config.eval_episodes, options, backend)
    return open_evals(settings, beside=beside and config.eval_episodes > 0)


def _eval_backend(env, options: EnvOptions, config: DQNConfig) -> str:
    """The evaluations' backend: the training env's, or lean_mp where training steps lean (the
    same episodes bit for bit, over two processes: the learner's core idles while they run)."""
    used = getattr(env, "backend_name", "gymnasium")
    envs = min(config.eval_episodes, DEFAULT_EVAL_ENVS)
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if used == "lean" and envs > 0 and cores >= 2:  # a sweep worker pinned to one core: not
        try:
            return choose_backend("lean_mp", envs, options)
        except ValueError:  # fewer envs than two processes need
            pass
    return used


def _train(run: DQNRun, loop: DQNLoop, on_progress) -> DQNLoop:
    """Act, step and learn until every seed has stopped; the check points in between."""
    c, rollout, timer = run.config, run.rollout, run.timer
    obs = rollout.obs
    while not loop.done.all():
        eps = epsilon(c, rollout.episodes_done, rollout.group_steps)
        loop, actions, step = _act_and_step(run, loop, obs, eps)
        full = run.stager.put(obs, actions, step)
        obs = step.obs
        if not full:
            continue
        loop = _learn(run, loop)
        if loop.chunks % CHECK_EVERY_CHUNKS == 0:
            loop = _check_seeds(run, loop)
            _show_progress(run, loop, eps, on_progress)
            if run.checkpoints.enabled:
                if run.checkpoints.save_due():  # a checkpoint holds no evaluation in flight
                    loop = _settle(run, loop, wait=True)
                _check_point(run, loop, eps)
            timer.lap("bookkeeping")
    return loop


def _act_and_step(run: DQNRun, loop: DQNLoop, obs, eps):
    """(loop, actions, the env step): every seed acts epsilon-greedily, the envs step."""
    num_seeds, envs = len(run.seeds), run.config.envs_per_seed
    actions, act_keys = run.pop.act(
        loop.actor, obs.reshape(num_seeds, envs, OBS_DIM), loop.act_keys, eps
    )
    actions = np.asarray(actions).reshape(-1)
    run.timer.lap("act")
    step = run.rollout.step(actions)
    run.timer.lap("env")
    run.checkpoints.record(actions)
    return loop._replace(act_keys=act_keys), actions, step


def _learn(run: DQNRun, loop: DQNLoop) -> DQNLoop:
    """The full chunk into the replay buffers, and an update call once learning has started."""
    c, learner, timer = run.config, run.learner, run.timer
    loop = loop._replace(chunks=loop.chunks + 1)
    batch, valid = run.stager.take()
    if run.rollout.group_steps.min() < c.learning_starts:
        learner.store(batch, valid)
        timer.lap("update")
        return loop
    learner.update(batch, valid)
    loop = loop._replace(grad_calls=loop.grad_calls + 1)
    timer.lap("update")
    # with overlap, act with the previous update's parameters: this update stays in flight
    params, metrics = learner.lagged() if c.overlap else learner.latest()
    timer.lap("wait")
    return loop._replace(actor=params, actor_metrics=metrics)


def _start_evaluation(
    run: DQNRun, loop: DQNLoop, g: int, *, env_steps: int, episodes: int, final: bool = False
) -> DQNLoop:
    """The loop after asking for a greedy evaluation of seed g's current parameters (it runs at
    once, or beside training: train/training_evals.py)."""
    c = run.config
    run.timer.lap("bookkeeping")
    index = len(run.evaluations[g]) + run.evals.pending(g)
    run.bar.evaluating(run.seeds[g], env_steps, c.eval_episodes, beside=run.evals.beside)
    job = EvalJob(
        g=g,
        eval_seed=during_training_eval_seed(index),
        env_steps=int(env_steps),
        train_episodes=int(episodes),
        wall_s=time.perf_counter() - run.start,
        params=seed_slice(run.learner.latest()[0], g),
        final=final,
    )
    run.evals.submit(job)
    run.timer.lap("eval")
    return loop._replace(last_eval_step=_set(loop.last_eval_step, g, env_steps))


def _settle(run: DQNRun, loop: DQNLoop, *, wait: bool) -> DQNLoop:
    """The loop after taking in the evaluations finished (all of them, with `wait`)."""

    def wanted(job: EvalJob) -> bool:  # `loop` as the results taken so far leave it
        return not _after_stop(loop, job)

    for job, result in run.evals.finished(wait, wanted):
        loop = _take_result(run, loop, job, result)
    run.timer.lap("eval")
    return loop


def _after_stop(loop: DQNLoop, job: EvalJob) -> bool:
    """Whether the job's parameters come from after its seed stopped on a solve."""
    return 0 <= loop.stop_step[job.g] < job.env_steps


def _take_result(run: DQNRun, loop: DQNLoop, job: EvalJob, result: dict) -> DQNLoop:
    """The loop after one evaluation's result: its record kept in the run; the seed's best, its
    first solve and, with stop_on_solve, its stop at the evaluated parameters' env step. An
    evaluation of parameters from after the seed's stop (asked for before the loop knew of
    the solve) is dropped: training had ended there."""
    c, g, records = run.config, job.g, run.evaluations[job.g]
    if _after_stop(loop, job):
        return loop
    index = len(records)
    record = {
        **result,
        "index": index,
        "env_steps": job.env_steps,
        "train_episodes": job.train_episodes,
        "wall_s": round(job.wall_s, 3),
        "result_wall_s": round(time.perf_counter() - run.start, 3),
    }
    records.append(record)
    if loop.best[g] < 0 or record["mean"] > records[loop.best[g]]["mean"]:
        best_params = jax.tree.map(lambda all, one: _set(all, g, one), loop.best_params, job.params)
        loop = loop._replace(best=_set(loop.best, g, index), best_params=best_params)
    solved_now = loop.solved[g] < 0 and record["mean"] >= c.solve_score
    if solved_now:
        loop = loop._replace(solved=_set(loop.solved, g, index))
        if c.stop_on_solve and not job.final:
            loop = loop._replace(
                done=_set(loop.done, g, True), stop_step=_set(loop.stop_step, g, job.env_steps)
            )
    run.bar.evaluated(run.seeds[g], record, solved=solved_now)
    return loop


def _set(array: np.ndarray, g: int, value) -> np.ndarray:
    """A copy of `array` with seed g's entry set to `value`."""
    out = np.array(array)
    out[g] = value
    return out


def _check_seeds(run: DQNRun, loop: DQNLoop) -> DQNLoop:
    """Ask for evaluations of seeds whose rolling mean passed the threshold, take in those
    finished (a solve stops its seed), and mark the seeds at the end of their budget."""
    c = run.config
    for g in range(len(run.seeds)):
        steps = int(run.rollout.group_steps[g])
        if loop.done[g] or not c.eval_episodes or steps - loop.last_eval_step[g] < c.eval_gap:
            continue
        ep = run.rollout.episodes(g)
        if ep.ret.size and np.mean(ep.ret[-c.eval_window :]) >= c.eval_threshold:
            loop = _start_evaluation(run, loop, g, env_steps=steps, episodes=ep.ret.size)
    loop = _settle(run, loop, wait=False)
    at_budget = run.rollout.group_steps >= c.total_steps
    return loop._replace(done=loop.done | at_budget)


def _final_checks(run: DQNRun, loop: DQNLoop) -> DQNLoop:
    """Evaluate the final parameters of seeds that did not stop on a solve."""
    if not run.config.eval_episodes:
        return loop
    for g in range(len(run.seeds)):
        if loop.stop_step[g] < 0:
            steps, episodes = run.rollout.group_steps[g], run.rollout.episodes_done[g]
            loop = _start_evaluation(
                run, loop, g, env_steps=int(steps), episodes=int(episodes), final=True
            )
    return _settle(run, loop, wait=True)


def _show_progress(run: DQNRun, loop: DQNLoop, eps, on_progress) -> None:
    """The share of the budget to `on_progress`; the bar's position and figures."""
    if on_progress is not None:
        on_progress(run.counted(loop) / run.config.total_steps)
    if run.bar.enabled:
        post = {"ret100": f"{run.rollout.recent_mean_return():.0f}", "eps": f"{eps.mean():.3f}"}
        if (losses := _acted_losses(run, loop)) is not None:
            post["td_loss"] = f"{float(np.mean(losses.td_loss)):.3f}"
        run.bar.update(run.counted(loop), post)


def _check_point(run: DQNRun, loop: DQNLoop, eps) -> None:
    """metrics rows, the non-finite guard, then a checkpoint when due (or on Ctrl-C)."""
    wall = time.perf_counter() - run.start
    losses = _acted_losses(run, loop)
    metrics = {
        "epsilon": eps,
        "td_loss": None if losses is None else losses.td_loss,
        "q_mean": None if losses is None else losses.q_mean,
        "steps_per_s": run.rollout.group_steps.sum() / max(wall, 1e-9),
    }
    health = _health(run, loop.actor, losses)
    run.checkpoints.check_point(metrics, health, lambda: bundle(run, loop), wall=wall)


def _acted_losses(run: DQNRun, loop: DQNLoop):
    """The losses of the update the acting parameters came from; None before there is one
    (with overlap, the acting parameters lag one update behind)."""
    first = 2 if run.config.overlap else 1
    return host_copy(loop.actor_metrics) if int(loop.grad_calls) >= first else None


def _health(run: DQNRun, actor, losses) -> Health:
    """What the guard checks: the acting parameters, and the losses once there are any."""
    finite, what = finite_by_seed(actor), "network parameters"
    if losses is not None:
        ok = np.isfinite(losses.td_loss) & np.isfinite(losses.q_mean)
        if not ok.all():
            what = "TD loss or Q-value"
        finite = finite & ok
    return Health(finite, what, run.rollout.group_steps, unit="env step (per seed)")


def _clip_episodes(ep: Episodes, stop_step: int | None) -> Episodes:
    if stop_step is None:
        return ep
    keep = ep.end_step <= stop_step
    return Episodes(*(a[keep] for a in ep))


def _seed_run(run: DQNRun, loop: DQNLoop, g: int, params) -> SeedRun:
    """The seed's saved agent: its best-evaluated parameters (evaluations use seeds disjoint
    from the final evaluation's), or its final parameters if it was never evaluated."""
    records, best = run.evaluations[g], int(loop.best[g])
    if best >= 0:
        chosen = seed_slice(loop.best_params, g)
        info = {"params_from": "best evaluation during training", "evaluation": records[best]}
    else:
        chosen, info = seed_slice(params, g), {"params_from": "end of training"}
    agent = DQNAgent(chosen, run.config.hidden, info={"seed": run.seeds[g], **info})
    episodes = _clip_episodes(run.rollout.episodes(g), stop_steps(loop)[g])
    return SeedRun(seed=run.seeds[g], agent=agent, episodes=episodes, evaluations=tuple(records))


def _result(
    run: DQNRun, loop: DQNLoop, options: EnvOptions, *, wall: float, loop_steps: int, loop_s: float
) -> TrainResult:
    """The run's result; `loop_steps` and `loop_s`: the env steps and seconds of this session's
    training loop."""
    c = run.config
    params = run.learner.latest()[0]
    runs = tuple(_seed_run(run, loop, g, params) for g in range(len(run.seeds)))
    env_steps = int(run.rollout.group_steps.sum())
    extra = {
        "steps_per_s": round(env_steps / wall, 1),
        "loop_steps_per_s": round(loop_steps / max(loop_s, 1e-9), 1),
        "loop_s": round(loop_s, 3),
        "update_calls": int(loop.grad_calls),
        "gradient_steps_per_seed": int(loop.grad_calls) * c.grad_steps,
        "seconds_by_phase": {k: round(v, 3) for k, v in run.timer.total.items()},
        "solve": {
            str(seed): run.evaluations[g][i] if (i := int(loop.solved[g])) >= 0 else None
            for g, seed in enumerate(run.seeds)
        },
        "async_dispatch": bool(jax.config.read("jax_cpu_enable_async_dispatch")),
        "engine": run.engine,
    }
    return TrainResult(
        algorithm="dqn",
        config=c.to_dict(),
        env_options=options.describe(),
        runs=runs,
        wall_time_s=wall,
        env_steps=env_steps,
        backend=run.backend,
        extra=extra,
    )
