"""train_dqn: the Python env loop around the vmapped DQN population.

Per vector step: one jitted call acts for every env of every seed; the step's transitions
are staged in numpy (autoreset steps masked out). Every `train_every` vector steps one jitted
call appends the chunk to each seed's replay buffer and takes `grad_steps` gradient steps.
With `overlap`, acting uses the parameters of the previous update call, so the update runs
(asynchronously, on the other core) while Python steps the envs. Greedy 100-episode
evaluations run when a seed's recent training mean passes `eval_threshold`; their time
counts in the wall-clock. The progress bar (train/progress.py) shows each evaluation as it
happens and ends where training stopped, saying why.
"""

from __future__ import annotations

import json
import time

import jax
import numpy as np

from jaxlander.agents import replay
from jaxlander.agents.dqn import Metrics, make_population
from jaxlander.agents.dqn_agent import DQNAgent
from jaxlander.env.backends import BackendName
from jaxlander.env.make import make_vec_env
from jaxlander.env.options import EnvOptions
from jaxlander.env.rollout import Episodes, VecRollout
from jaxlander.env.seeding import (
    DURING_TRAINING_EVAL_SEED,
    during_training_eval_seed,
    population_env_seeds,
)
from jaxlander.lander import OBS_DIM
from jaxlander.train.dqn_config import (  # noqa: F401 - re-exported: the config lives beside the loop
    EPSILON_SCHEDULES,
    PRESETS,
    DQNConfig,
    epsilon,
    preset,
)
from jaxlander.train.evaluate import evaluate
from jaxlander.train.progress import DQNProgress, stop_reason
from jaxlander.train.result import SeedRun, TrainResult
from jaxlander.train.resume import (
    ActionLog,
    RunDir,
    TrainingInterrupted,
    check_replay,
    replay_actions,
)


def _host_copy(tree):
    return jax.tree.map(np.array, tree)  # np.array copies: safe against later donation


def _seed_slice(tree, g: int):
    return jax.tree.map(lambda x: x[g], tree)


class _Stager:
    """numpy staging of `train_every` vector steps, handed to the update as (S, M*E, ...)."""

    def __init__(self, steps: int, num_seeds: int, envs: int):
        self.m, self.s, self.e = steps, num_seeds, envs
        self.t = 0
        self._new()

    def _new(self):  # fresh arrays each chunk: an update in flight may still read the last ones
        n = self.s * self.e
        self.obs = np.empty((self.m, n, OBS_DIM), np.float32)
        self.next_obs = np.empty((self.m, n, OBS_DIM), np.float32)
        self.action = np.empty((self.m, n), np.int32)
        self.reward = np.empty((self.m, n), np.float32)
        self.terminated = np.empty((self.m, n), bool)
        self.valid = np.empty((self.m, n), bool)

    def put(self, obs, action, step) -> bool:
        t = self.t
        self.obs[t], self.action[t], self.next_obs[t] = obs, action, step.obs
        self.reward[t], self.terminated[t], self.valid[t] = (
            step.reward,
            step.terminated,
            ~step.reset_step,
        )
        self.t += 1
        return self.t == self.m

    def take(self) -> tuple[replay.Batch, np.ndarray]:
        def seed_major(x):  # (M, S*E, ...) -> (S, M*E, ...)
            x = x.reshape(self.m, self.s, self.e, *x.shape[2:]).swapaxes(0, 1)
            return x.reshape(self.s, self.m * self.e, *x.shape[3:])

        batch = replay.Batch(
            *(
                seed_major(a)
                for a in (self.obs, self.action, self.reward, self.next_obs, self.terminated)
            )
        )
        valid = seed_major(self.valid)
        self.t = 0
        self._new()
        return batch, valid


def _make_agent(params, config: DQNConfig, seed: int, info: dict) -> DQNAgent:
    return DQNAgent(params, config.hidden, info={"seed": seed, **info})


def _clip_episodes(ep: Episodes, stop_step: int | None) -> Episodes:
    if stop_step is None:
        return ep
    keep = ep.end_step <= stop_step
    return Episodes(*(a[keep] for a in ep))


class _Timer:
    """Accumulated seconds per phase of the loop (env, act, update, wait, eval)."""

    def __init__(self):
        self.total: dict[str, float] = {}
        self._t = time.perf_counter()

    def lap(self, name: str):
        now = time.perf_counter()
        self.total[name] = self.total.get(name, 0.0) + now - self._t
        self._t = now


class _SeedLog:
    """Per-seed evaluations, the best-evaluated parameters and the stop decision."""

    def __init__(self, seed: int):
        self.seed = seed
        self.evaluations: list[dict] = []
        self.best: tuple[float, object, dict] | None = None
        self.solved: dict | None = None
        self.stop_step: int | None = None
        self.last_eval_step = -(10**18)


def _evaluate_seed(
    log: _SeedLog,
    params,
    config: DQNConfig,
    env_options: dict,
    *,
    env_steps: int,
    episodes: int,
    wall_s: float,
    progress: DQNProgress,
) -> dict:
    progress.evaluating(log.seed, env_steps, config.eval_episodes)
    agent = DQNAgent(params, config.hidden)
    ev = evaluate(
        agent,
        episodes=config.eval_episodes,
        seed=during_training_eval_seed(len(log.evaluations)),
        **env_options,
    )
    record = {
        **ev.as_dict(),
        "index": len(log.evaluations),
        "env_steps": int(env_steps),
        "train_episodes": int(episodes),
        "wall_s": round(wall_s, 3),
    }
    log.evaluations.append(record)
    log.last_eval_step = env_steps
    if log.best is None or record["mean"] > log.best[0]:
        log.best = (record["mean"], params, record)
    solved_now = log.solved is None and record["mean"] >= config.solve_score
    if solved_now:
        log.solved = record
    progress.evaluated(log.seed, record, solved=solved_now)
    return record


def train_dqn(
    config: DQNConfig,
    seeds,
    env_options: dict,
    *,
    progress: bool = True,
    backend: BackendName = "auto",
    run_dir: RunDir | None = None,
    on_progress=None,
) -> TrainResult:
    """Train one DQN per seed (a vmapped population) on LunarLander-v3 under `env_options`.

    With `run_dir` (resume.RunDir) the run writes metrics.csv, checkpoints at its check points
    (every 64 update chunks), guards against non-finite losses and parameters and saves on
    Ctrl-C; a RunDir opened with resume=True continues from its checkpoint (resume.py).
    `backend`: make_vec_env's (the one used is recorded in the result and its provenance).
    `on_progress`, if given, is called at each check point with the share of the env-step
    budget behind the population (a sweep's ETA reads it)."""
    seeds = tuple(int(s) for s in seeds)
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct ints, got {seeds!r}")
    if max(seeds) >= DURING_TRAINING_EVAL_SEED or min(seeds) < 0:
        raise ValueError(
            f"DQN seeds must be in [0, {DURING_TRAINING_EVAL_SEED}), got {seeds!r}: a seed's final "
            f"evaluation plays its own eval seed, and the evaluations during training play eval "
            f"seeds {DURING_TRAINING_EVAL_SEED} and up"
        )
    c, num_seeds, envs = config, len(seeds), config.envs_per_seed
    options = EnvOptions.build(**env_options)
    eval_options = {**env_options, "backend": backend}  # the evaluations use the same backend
    start = time.perf_counter()
    pop = make_population(c.learner_spec)
    keys = jax.vmap(lambda s: jax.random.split(jax.random.key(s)))(np.array(seeds))  # (S, 2)
    state = pop.init(keys[:, 0])
    act_keys = keys[:, 1]
    actor = _host_copy(state.params)
    env = make_vec_env(num_seeds * envs, backend=backend, **env_options)
    rollout = VecRollout(env, population_env_seeds(seeds, envs), num_groups=num_seeds)
    stager = _Stager(c.train_every, num_seeds, envs)
    logs = [_SeedLog(s) for s in seeds]
    done = np.zeros(num_seeds, bool)
    timer, chunks, grad_calls, metrics, shown = _Timer(), 0, 0, None, None
    bar = DQNProgress(progress, c.total_steps, f"dqn x{num_seeds}")
    run_meta = json.loads(
        json.dumps(
            {
                "config": c.to_dict(),
                "seeds": list(seeds),
                "env_options": options.describe(),
                "backend": getattr(env, "backend_name", "gymnasium"),
            }
        )
    )
    actions_log = ActionLog(num_seeds * envs) if run_dir is not None else None
    if run_dir is not None and run_dir.resume:
        r = _restore(
            run_dir,
            run_meta,
            rollout,
            logs,
            done,
            timer,
            dict(state=state, actor=actor, act_keys=act_keys),
        )
        state, actor, act_keys, metrics, shown, chunks, grad_calls, actions_log, elapsed = r
        start = time.perf_counter() - elapsed
    obs = rollout.obs
    try:
        while not done.all():
            eps = epsilon(c, rollout.episodes_done, rollout.group_steps)
            actions, act_keys = pop.act(actor, obs.reshape(num_seeds, envs, OBS_DIM), act_keys, eps)
            actions = np.asarray(actions).reshape(-1)
            timer.lap("act")
            step = rollout.step(actions)
            timer.lap("env")
            if actions_log is not None:
                actions_log.append(actions)
            full = stager.put(obs, actions, step)
            obs = step.obs
            if not full:
                continue
            chunks += 1
            batch, valid = stager.take()
            if rollout.group_steps.min() < c.learning_starts:
                state = pop.store(state, batch, valid)
                timer.lap("update")
            else:
                if c.overlap:
                    actor = _host_copy(state.params)  # waits for the previous update only
                    shown = metrics
                    timer.lap("wait")
                state, metrics = pop.update(state, batch, valid)
                grad_calls += 1
                timer.lap("update")
                if not c.overlap:
                    actor = _host_copy(state.params)
                    shown = metrics
                    timer.lap("wait")
            if chunks % 64 == 0:
                _check_seeds(logs, done, rollout, state, c, eval_options, start, timer, bar)
                if on_progress is not None:
                    on_progress(
                        bar.counted(rollout.group_steps, [log.stop_step for log in logs])
                        / c.total_steps
                    )
                if bar.enabled:
                    post = {
                        "ret100": f"{rollout.recent_mean_return():.0f}",
                        "eps": f"{eps.mean():.3f}",
                    }
                    if shown is not None:
                        post["td_loss"] = f"{float(np.mean(shown.td_loss)):.3f}"
                    bar.update(rollout.group_steps, [log.stop_step for log in logs], post)
                if run_dir is not None:
                    _check_point(
                        run_dir,
                        run_meta,
                        seeds,
                        c,
                        rollout,
                        logs,
                        done,
                        timer,
                        start,
                        eps,
                        dict(
                            state=state,
                            actor=actor,
                            act_keys=act_keys,
                            metrics=metrics,
                            shown=shown,
                            chunks=chunks,
                            grad_calls=grad_calls,
                        ),
                        actions_log,
                    )
                timer.lap("bookkeeping")
        stops = [log.stop_step for log in logs]
        bar.stopped(rollout.group_steps, stops, stop_reason(seeds, stops, c.total_steps))
        _final_checks(logs, rollout, state, c, eval_options, start, timer, bar)
    finally:
        env.close()
        bar.close()
    wall = time.perf_counter() - start
    params = _host_copy(state.params)
    runs = tuple(_seed_run(log, g, params, c, rollout) for g, log in enumerate(logs))
    env_steps = int(rollout.group_steps.sum())
    extra = {
        "steps_per_s": round(env_steps / wall, 1),
        "update_calls": grad_calls,
        "gradient_steps_per_seed": grad_calls * c.grad_steps,
        "seconds_by_phase": {k: round(v, 3) for k, v in timer.total.items()},
        "solve": {str(log.seed): log.solved for log in logs},
        "async_dispatch": bool(jax.config.read("jax_cpu_enable_async_dispatch")),
    }
    return TrainResult(
        algorithm="dqn",
        config=c.to_dict(),
        env_options=options.describe(),
        runs=runs,
        wall_time_s=wall,
        env_steps=env_steps,
        backend=getattr(env, "backend_name", "gymnasium"),
        extra=extra,
    )


def _check_seeds(
    logs, done, rollout, state, c: DQNConfig, env_options, start, timer, progress: DQNProgress
) -> None:
    """Evaluate seeds whose rolling mean passed the threshold; mark finished seeds."""
    for g, log in enumerate(logs):
        if done[g]:
            continue
        steps = int(rollout.group_steps[g])
        if c.eval_episodes and steps - log.last_eval_step >= c.eval_gap:
            ep = rollout.episodes(g)
            if ep.ret.size and np.mean(ep.ret[-c.eval_window :]) >= c.eval_threshold:
                timer.lap("bookkeeping")
                params = _seed_slice(_host_copy(state.params), g)
                _evaluate_seed(
                    log,
                    params,
                    c,
                    env_options,
                    env_steps=steps,
                    episodes=ep.ret.size,
                    wall_s=time.perf_counter() - start,
                    progress=progress,
                )
                timer.lap("eval")
        if c.stop_on_solve and log.solved is not None:
            done[g], log.stop_step = True, steps
        elif steps >= c.total_steps:
            done[g] = True


def _final_checks(
    logs, rollout, state, c: DQNConfig, env_options, start, timer, progress: DQNProgress
) -> None:
    """Evaluate the final parameters of seeds that did not stop on a solve."""
    if not c.eval_episodes:
        return
    for g, log in enumerate(logs):
        if log.stop_step is None:
            timer.lap("bookkeeping")
            params = _seed_slice(_host_copy(state.params), g)
            _evaluate_seed(
                log,
                params,
                c,
                env_options,
                env_steps=int(rollout.group_steps[g]),
                episodes=int(rollout.episodes_done[g]),
                wall_s=time.perf_counter() - start,
                progress=progress,
            )
            timer.lap("eval")


def _seed_run(log: _SeedLog, g: int, params, c: DQNConfig, rollout: VecRollout) -> SeedRun:
    """The seed's saved agent: its best-evaluated parameters (evaluations use seeds disjoint
    from the final evaluation's), or its final parameters if it was never evaluated."""
    if log.best is not None:
        chosen, record = log.best[1], log.best[2]
        info = {"params_from": "best evaluation during training", "evaluation": record}
    else:
        chosen, info = _seed_slice(params, g), {"params_from": "end of training"}
    agent = _make_agent(chosen, c, log.seed, info)
    episodes = _clip_episodes(rollout.episodes(g), log.stop_step)
    return SeedRun(
        seed=log.seed, agent=agent, episodes=episodes, evaluations=tuple(log.evaluations)
    )


def _finite_by_seed(tree) -> np.ndarray:
    """(S,) whether every leaf of a seed-major host pytree is finite."""
    leaves = jax.tree.leaves(tree)
    return np.all(
        [np.isfinite(np.asarray(x)).reshape(len(x), -1).all(axis=1) for x in leaves], axis=0
    )


def _check_point(
    run_dir: RunDir,
    run_meta,
    seeds,
    c: DQNConfig,
    rollout,
    logs,
    done,
    timer,
    start,
    eps,
    loop: dict,
    actions_log: ActionLog,
) -> None:
    """metrics rows, the non-finite guard, then a checkpoint when due (or on Ctrl-C)."""
    wall = time.perf_counter() - start
    shown = loop["shown"]
    losses = None if shown is None else _host_copy(shown)
    run_dir.log_episodes(
        rollout,
        seeds,
        {
            "epsilon": eps,
            "td_loss": None if losses is None else losses.td_loss,
            "q_mean": None if losses is None else losses.q_mean,
            "steps_per_s": rollout.group_steps.sum() / max(wall, 1e-9),
            "wall_s": wall,
        },
    )
    finite = _finite_by_seed(loop["actor"])
    what = "network parameters"
    if losses is not None:
        ok = np.isfinite(losses.td_loss) & np.isfinite(losses.q_mean)
        if not ok.all():
            what = "TD loss or Q-value"
        finite = finite & ok
    if not finite.all():
        bad = [seeds[g] for g in np.flatnonzero(~finite)]
        step = int(rollout.group_steps[np.flatnonzero(~finite)[0]])
        raise run_dir.nonfinite(what, bad, step, unit="env step (per seed)")
    total = int(rollout.episodes_done.sum())
    if not run_dir.due(total):
        return
    tree = {k: loop[k] for k in ("state", "actor", "act_keys")}
    for k in ("metrics", "shown"):
        if loop[k] is not None:
            tree[k] = loop[k]
    tree["best"] = {str(g): log.best[1] for g, log in enumerate(logs) if log.best is not None}
    tree["actions"] = actions_log.array()
    meta = {
        **run_meta,
        "vec_steps": int(actions_log.t),
        "wall_s": wall,
        "chunks": loop["chunks"],
        "grad_calls": loop["grad_calls"],
        "has": sorted(k for k in ("metrics", "shown") if k in tree),
        "done": done.tolist(),
        "timer": timer.total,
        "logs": [
            {
                "evaluations": log.evaluations,
                "solved": log.solved,
                "stop_step": log.stop_step,
                "last_eval_step": log.last_eval_step,
                "best": None if log.best is None else [log.best[0], log.best[2]],
            }
            for log in logs
        ],
        "rollout": {
            "group_steps": rollout.group_steps.tolist(),
            "episodes_done": rollout.episodes_done.tolist(),
        },
    }
    path = run_dir.save(tree, meta, episodes_total=total)
    if run_dir.interrupt.requested:
        raise TrainingInterrupted(path, int(actions_log.t))


def _restore(run_dir: RunDir, run_meta: dict, rollout, logs, done, timer, fresh: dict):
    """Load the newest good checkpoint's learner and loop state and replay its actions through
    the rollout."""
    n = rollout.num_envs
    one = _seed_slice(fresh["actor"], 0)
    zero_metrics = Metrics(*(np.zeros(len(logs), np.float32) for _ in Metrics._fields))

    def template(m):
        t = dict(fresh)
        t.update({k: zero_metrics for k in m["has"]})
        t["best"] = {str(g): one for g, rec in enumerate(m["logs"]) if rec["best"] is not None}
        t["actions"] = np.zeros((m["vec_steps"], n), np.int8)
        return t

    tree, meta = run_dir.restore(run_meta, template)
    for g, (log, rec) in enumerate(zip(logs, meta["logs"])):
        log.evaluations = list(rec["evaluations"])
        log.solved, log.stop_step, log.last_eval_step = (
            rec["solved"],
            rec["stop_step"],
            rec["last_eval_step"],
        )
        if rec["best"] is not None:
            log.best = (rec["best"][0], _host_copy(tree["best"][str(g)]), rec["best"][1])
    done[:] = meta["done"]
    timer.total = dict(meta["timer"])
    actions = np.asarray(tree["actions"])
    replay_actions(rollout, actions)
    check_replay(rollout, meta, run_dir.checkpoint)
    return (
        tree["state"],
        _host_copy(tree["actor"]),
        tree["act_keys"],
        tree.get("metrics"),
        tree.get("shown"),
        int(meta["chunks"]),
        int(meta["grad_calls"]),
        ActionLog(n, actions),
        float(meta["wall_s"]),
    )
