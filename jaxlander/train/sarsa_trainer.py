"""Train a population of tabular Sarsa agents on the gymnasium vector env.

S seeds x E envs per seed run as one SyncVectorEnv of S * E sub-envs (seed-major); each env
step is one `env.step` and one jitted Sarsa call for the whole population (sarsa_learner.py). A seed
stops learning after `config.episodes` episodes while the others finish; its later episodes
are dropped from its log.

Envs per seed: E = 1 is exactly the paper's sequential Sarsa (one update per env step, epsilon
by episode). E > 1 shares one table over E envs (updates of a batch hitting one cell average
their TD errors; epsilon by the seed's episodes over all its envs) and amortises the jitted
call over E env steps. Default E = 16: at 10,000 episodes, 3 seeds, the greedy scores of E = 16
(154.6 [108.6, 200.6]) and E = 4 (155.4 [124.6, 186.3]) agree (results/sarsa/README.md), and
one jitted call costs about as much as 4-6 env steps, so E = 16 trains faster
(DEFAULT_ENVS_PER_SEED, with the settings in agents/sarsa_config.py: envs_per_seed is this
trainer's keyword option, not a SarsaConfig field).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from jaxlander.agents.sarsa_agent import SarsaAgent
from jaxlander.agents.sarsa_config import DEFAULT_ENVS_PER_SEED, SarsaConfig
from jaxlander.agents.sarsa_learner import (
    EPSILON_SCHEDULES,
    SarsaState,
    first_input,
    init_state,
    make_population_step,
    pack,
)
from jaxlander.env.backends import BackendName
from jaxlander.env.make import make_vec_env
from jaxlander.env.options import EnvOptions
from jaxlander.env.rollout import Episodes, VecRollout
from jaxlander.env.seeding import population_env_seeds
from jaxlander.lander import N_ACTIONS
from jaxlander.train.loop_checkpoints import Health, LoopCheckpoints, checked_seeds, run_meta
from jaxlander.train.progress import Progress
from jaxlander.train.result import SeedRun, TrainResult
from jaxlander.train.resume import RunDir
from jaxlander.train.xla_threads import configure_for_env_loop, pool_threads


def _first_episodes(log: Episodes, n: int) -> Episodes:
    return Episodes(*(col[:n] for col in log))


def bare_steps_per_second(
    num_envs: int, options: EnvOptions, steps: int, seed: int = 0, backend: BackendName = "auto"
) -> float:
    """Sub-env steps/s of the same vector env stepped with uniform random actions."""
    env = make_vec_env(num_envs, options=options, backend=backend)
    try:
        rollout = VecRollout(env, population_env_seeds([seed], num_envs))
        rng = np.random.default_rng(seed)
        actions = rng.integers(0, N_ACTIONS, size=(steps, num_envs))
        t0 = time.perf_counter()
        for t in range(steps):
            rollout.step(actions[t])
        return steps * num_envs / (time.perf_counter() - t0)
    finally:
        env.close()


CHECK_EVERY = 256  # vector steps between check points (metrics rows, guard, checkpoint, Ctrl-C)


def _host_epsilon(schedule: str, episodes: np.ndarray) -> np.ndarray:
    bounds, values = EPSILON_SCHEDULES[schedule]
    return np.asarray(values)[np.sum(episodes[:, None] >= np.asarray(bounds), axis=1)]


class SarsaLoop(NamedTuple):
    """Everything the loop carries from one vector step to the next (what a checkpoint saves,
    with the rollout's actions), updated with `_replace`."""

    state: SarsaState  # the population's tables, exploration draws, counters
    inp: np.ndarray  # the next jitted call's input, packed from the last env step (pack)
    vec_steps: int  # vector env steps taken


@dataclass
class _SarsaRun:
    """What one training run works with besides its loop state."""

    config: SarsaConfig
    seeds: tuple[int, ...]
    backend: str  # the env backend used
    step: object  # the population's jitted step (compiled before the loop)
    rollout: VecRollout
    bar: Progress
    checkpoints: LoopCheckpoints
    started: float  # perf_counter at the start of the run (resumed: less the time before)
    env_s: float = 0.0  # seconds in env.step, this process's part of the loop
    loop_s: float = 0.0  # seconds in the loop, this process's part


def train_sarsa(
    config: SarsaConfig,
    seeds,
    env: EnvOptions,
    *,
    progress: bool = True,
    envs_per_seed: int = DEFAULT_ENVS_PER_SEED,
    bench_steps: int = 0,
    backend: BackendName = "auto",
    run_dir: RunDir | None = None,
    on_progress=None,
) -> TrainResult:
    """Train one Sarsa agent per seed (a population, in one process) under `env`.

    bench_steps > 0 afterwards steps the same vector env that many times with random actions and
    records training vs bare env steps/s in `extra`. `backend`: make_vec_env's (the one used is
    recorded in the result and its provenance). With `run_dir` (resume.RunDir) the run
    writes metrics.csv, checkpoints, guards against non-finite Q-values and saves on Ctrl-C;
    a RunDir opened with resume=True continues from its checkpoint (resume.py). `on_progress`,
    if given, is called every CHECK_EVERY vector steps with the share of the episodes behind the
    population (a sweep's ETA reads it)."""
    seeds = checked_seeds(seeds)
    if not isinstance(envs_per_seed, int) or envs_per_seed < 1:
        raise ValueError(f"envs_per_seed must be an int >= 1, got {envs_per_seed!r}")
    options = EnvOptions.of(env)
    xla = configure_for_env_loop()  # process-wide, if before JAX's first computation
    num_seeds, n = len(seeds), len(seeds) * envs_per_seed
    step = make_population_step(config)
    state = init_state(config.scheme_obj, seeds, envs_per_seed)
    vec_env = make_vec_env(n, options=options, backend=backend)
    used = getattr(vec_env, "backend_name", "gymnasium")
    meta = run_meta(
        config=config.as_dict(),
        seeds=list(seeds),
        envs_per_seed=envs_per_seed,
        env_options=options.describe(),
        backend=used,
    )
    label, episodes = f"sarsa {config.scheme_obj.name}", num_seeds * config.episodes
    bar = Progress(progress, episodes, label, unit="ep", smoothing=0.1)
    loop_start = time.perf_counter()
    try:
        rollout = VecRollout(
            vec_env, population_env_seeds(seeds, envs_per_seed), num_groups=num_seeds
        )
        checkpoints = LoopCheckpoints(run_dir, meta, rollout, seeds)
        run = _SarsaRun(config, seeds, used, step, rollout, bar, checkpoints, started=loop_start)
        loop = _start(run, SarsaLoop(state, first_input(rollout.obs, num_seeds), 0))
        loop_start = time.perf_counter()
        loop = _run_episodes(run, loop, on_progress)
    finally:
        loop_s = time.perf_counter() - loop_start
        bar.close()
        vec_env.close()
    run.loop_s = loop_s
    if checkpoints.enabled:
        _check_point(run, loop, final=True)
    wall = time.perf_counter() - run.started
    result = _result(run, loop, options, wall=wall, xla=xla)
    if bench_steps > 0:
        _add_bench(result.extra, n, options, bench_steps, backend)
    return result


def _add_bench(extra: dict, num_envs: int, options: EnvOptions, steps: int, backend) -> None:
    """Training vs bare env steps/s: the same vector env stepped `steps` times at random."""
    bare = bare_steps_per_second(num_envs, options, steps, backend=backend)
    extra.update(
        bare_env_steps_per_s=bare,
        bench_steps=steps,
        train_vs_bare=extra["train_env_steps_per_s"] / bare,
    )


def _start(run: _SarsaRun, fresh: SarsaLoop) -> SarsaLoop:
    """The first loop state: `fresh`, or, resuming, the newest good checkpoint's; the step
    compiled outside the timed loop; the clock started (resumed: less the time before)."""
    loop, before = fresh, 0.0
    if run.checkpoints.resuming:
        tree, meta = run.checkpoints.restore(lambda m: {"state": fresh.state, "inp": fresh.inp})
        loop = SarsaLoop(tree["state"], np.asarray(tree["inp"]), int(meta["vec_steps"]))
        before = float(meta["wall_s"])
    run.step = run.step.lower(loop.state, loop.inp).compile()
    run.started = time.perf_counter() - before
    return loop


def _run_episodes(run: _SarsaRun, loop: SarsaLoop, on_progress) -> SarsaLoop:
    """Act, learn and step until every seed has its episodes; the check points in between."""
    episodes, rollout, n = run.config.episodes, run.rollout, run.rollout.num_envs
    while True:
        state, actions = run.step(loop.state, loop.inp)
        loop = loop._replace(state=state)
        actions = np.asarray(actions).reshape(n)
        if (rollout.episodes_done >= episodes).all():
            return loop
        loop = _env_step(run, loop, actions)
        _show_progress(run, loop)
        at_check = loop.vec_steps % CHECK_EVERY == 0
        if on_progress is not None and at_check:
            on_progress(float(np.minimum(rollout.episodes_done, episodes).mean()) / episodes)
        run.checkpoints.record(actions)
        if run.checkpoints.enabled and at_check:
            _check_point(run, loop)


def _env_step(run: _SarsaRun, loop: SarsaLoop, actions: np.ndarray) -> SarsaLoop:
    """Step the envs with the chosen actions; the next call's input."""
    t_env = time.perf_counter()
    t = run.rollout.step(actions)  # the env may execute another action (engine failure);
    run.env_s += time.perf_counter() - t_env  # the agent learns from the one it chose
    inp = pack(t.obs, t.reward, t.terminated, t.truncated, t.reset_step, len(run.seeds))
    return loop._replace(inp=inp, vec_steps=loop.vec_steps + 1)


def _show_progress(run: _SarsaRun, loop: SarsaLoop) -> None:
    """The bar over the population's episodes: mean return of the last 100, env steps/s."""
    bar = run.bar
    if not bar.enabled:  # nothing per step on the hot path when the bar is off
        return
    done = int(np.minimum(run.rollout.episodes_done, run.config.episodes).sum())
    if not bar.due(0.5) and done < bar.total:
        return
    env_steps = loop.vec_steps * run.rollout.num_envs
    ret = f"{run.rollout.recent_mean_return(100):.1f}"
    bar.update(done, {"ret": ret, "sps": f"{env_steps / bar.elapsed():.0f}"})


_finite_rows = jax.jit(lambda q: jnp.isfinite(q).all(axis=(1, 2)))


def _check_point(run: _SarsaRun, loop: SarsaLoop, final: bool = False) -> None:
    """metrics rows, the non-finite guard, then a checkpoint when due (or on Ctrl-C)."""
    wall = time.perf_counter() - run.started
    c = run.config
    eps = _host_epsilon(c.epsilon_schedule, np.minimum(run.rollout.episodes_done, c.episodes))
    sps = loop.vec_steps * run.rollout.num_envs / max(wall, 1e-9)
    health = Health(np.asarray(_finite_rows(loop.state.q)), "Q-value", loop.vec_steps)
    run.checkpoints.check_point(
        {"epsilon": eps, "steps_per_s": sps},
        health,
        lambda: ({"state": loop.state, "inp": loop.inp}, {}),
        wall=wall,
        final=final,
    )


def _result(run: _SarsaRun, loop: SarsaLoop, options: EnvOptions, *, wall, xla) -> TrainResult:
    c, seeds, n = run.config, run.seeds, run.rollout.num_envs
    envs_per_seed = n // len(seeds)
    q = np.asarray(jax.device_get(loop.state.q))
    updates = np.asarray(loop.state.updates)
    scheme, info = c.scheme_obj, {"episodes": c.episodes, "env_options": options.describe()}
    runs = tuple(
        SeedRun(
            seed=seed,
            agent=SarsaAgent(q[g], scheme, info={"seed": seed, **info}),
            episodes=_first_episodes(run.rollout.episodes(g), c.episodes),
        )
        for g, seed in enumerate(seeds)
    )
    vec_steps = loop.vec_steps
    extra = {
        "envs_per_seed": envs_per_seed,
        "vector_env_steps": vec_steps,
        "sub_env_steps": vec_steps * n,
        "train_env_steps_per_s": vec_steps * n / wall,
        "learned_transitions_per_s": float(updates.sum()) / wall,
        # the share of the loop's time spent stepping the env: training steps/s over the
        # same env stepping the very same actions (no reset-rate bias, unlike bench_steps)
        "env_step_s": run.env_s,
        "env_share": run.env_s / max(run.loop_s, 1e-9),
        **xla,
        "xla_pool_threads": pool_threads(),
    }
    return TrainResult(
        algorithm="sarsa",
        config={**c.as_dict(), "envs_per_seed": envs_per_seed},
        env_options=options.describe(),
        runs=runs,
        wall_time_s=wall,
        env_steps=int(updates.sum()),
        backend=run.backend,
        extra=extra,
    )
