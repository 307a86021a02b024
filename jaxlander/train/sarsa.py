"""Train a population of tabular Sarsa agents on the gymnasium vector env.

S seeds x E envs per seed run as one SyncVectorEnv of S * E sub-envs (seed-major); each env
step is one `env.step` and one jitted Sarsa call for the whole population (sarsa.py). A seed
stops learning after `config.episodes` episodes while the others finish; its later episodes
are dropped from its log.

Envs per seed: E = 1 is exactly the paper's sequential Sarsa (one update per env step, epsilon
by episode). E > 1 shares one table over E envs (updates of a batch hitting one cell average
their TD errors; epsilon by the seed's episodes over all its envs) and amortises the jitted
call over E env steps. Default E = 16: at 10,000 episodes, 3 seeds, the greedy scores of E = 16
(154.6 [108.6, 200.6]) and E = 4 (155.4 [124.6, 186.3]) agree (results/sarsa/README.md), and
one jitted call costs about as much as 4-6 env steps, so E = 16 trains faster.
"""

from __future__ import annotations

import json
import time
from dataclasses import asdict, dataclass, field

import jax
import jax.numpy as jnp
import numpy as np

from jaxlander.agents.discretize import get_scheme
from jaxlander.agents.sarsa import (
    EPSILON_SCHEDULES,
    SarsaParams,
    first_input,
    init_state,
    make_population_step,
    pack,
)
from jaxlander.agents.sarsa_agent import SarsaAgent
from jaxlander.env.backends import BackendName
from jaxlander.env.make import make_vec_env
from jaxlander.env.options import EnvOptions
from jaxlander.env.rollout import Episodes, VecRollout
from jaxlander.env.seeding import population_env_seeds
from jaxlander.lander import N_ACTIONS
from jaxlander.train.result import SeedRun, TrainResult
from jaxlander.train.resume import (
    ActionLog,
    RunDir,
    TrainingInterrupted,
    check_replay,
    replay_actions,
)
from jaxlander.train.xla_threads import configure_for_env_loop, pool_threads

DEFAULT_ENVS_PER_SEED = 16


@dataclass(frozen=True, kw_only=True)
class SarsaConfig:
    """Tabular Sarsa settings (defaults: the paper's)."""

    scheme: str | dict = "5x4y"  # a name in discretize.SCHEMES or a dict (scheme_from_dict)
    episodes: int = 10_000  # training episodes per seed
    alpha: float = 0.3  # constant step size
    gamma: float = 0.95  # discount
    epsilon_schedule: str = "paper"  # "paper" or "code" (NOTES.md)
    extra: dict = field(default_factory=dict)  # free-form labels carried into the outputs

    def __post_init__(self):
        get_scheme(self.scheme)  # raises for an unknown scheme
        if (
            not isinstance(self.episodes, int)
            or isinstance(self.episodes, bool)
            or self.episodes < 1
        ):
            raise ValueError(f"SarsaConfig.episodes must be an int >= 1, got {self.episodes!r}")
        if not 0 < self.alpha <= 1:
            raise ValueError(f"SarsaConfig.alpha must be in (0, 1], got {self.alpha!r}")
        if not 0 <= self.gamma <= 1:
            raise ValueError(f"SarsaConfig.gamma must be in [0, 1], got {self.gamma!r}")
        if self.epsilon_schedule not in EPSILON_SCHEDULES:
            raise ValueError(
                f"SarsaConfig.epsilon_schedule must be one of {sorted(EPSILON_SCHEDULES)}, "
                f"got {self.epsilon_schedule!r}"
            )

    @property
    def scheme_obj(self):
        return get_scheme(self.scheme)

    def params(self) -> SarsaParams:
        return SarsaParams(
            scheme=self.scheme_obj,
            episodes=self.episodes,
            alpha=self.alpha,
            gamma=self.gamma,
            epsilon_schedule=self.epsilon_schedule,
        )

    def as_dict(self) -> dict:
        d = asdict(self)
        d["scheme"] = self.scheme_obj.describe()
        return d


def _first_episodes(log: Episodes, n: int) -> Episodes:
    return Episodes(*(col[:n] for col in log))


class _Progress:
    """tqdm bar over the population's episodes: mean return of the last 100, env steps/s."""

    def __init__(self, enabled: bool, total: int, label: str):
        self.bar = None
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, unit="ep", desc=label, smoothing=0.1)
        self.t0 = self.last = time.perf_counter()
        self.n = 0

    def update(self, rollout: VecRollout, episodes: int, env_steps: int):
        if self.bar is None:  # nothing per step on the hot path when the bar is off
            return
        now = time.perf_counter()
        done = int(np.minimum(rollout.episodes_done, episodes).sum())
        if now - self.last < 0.5 and done < self.bar.total:
            return
        self.last = now
        self.bar.update(done - self.n)
        self.n = done
        self.bar.set_postfix(
            ret=f"{rollout.recent_mean_return(100):.1f}",
            sps=f"{env_steps / (now - self.t0):.0f}",
            refresh=False,
        )

    def close(self):
        if self.bar is not None:
            self.bar.close()


def bare_steps_per_second(
    num_envs: int, env_options: dict, steps: int, seed: int = 0, backend: BackendName = "auto"
) -> float:
    """Sub-env steps/s of the same vector env stepped with uniform random actions."""
    env = make_vec_env(num_envs, backend=backend, **env_options)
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


def train_sarsa(
    config: SarsaConfig,
    seeds,
    env_options: dict,
    *,
    progress: bool = True,
    envs_per_seed: int = DEFAULT_ENVS_PER_SEED,
    bench_steps: int = 0,
    backend: BackendName = "auto",
    run_dir: RunDir | None = None,
    on_progress=None,
) -> TrainResult:
    """Train one Sarsa agent per seed (a population, in one process) under `env_options`.

    bench_steps > 0 afterwards steps the same vector env that many times with random actions and
    records training vs bare env steps/s in `extra`. `backend`: make_vec_env's (the one used is
    recorded in the result and its provenance). With `run_dir` (resume.RunDir) the run
    writes metrics.csv, checkpoints, guards against non-finite Q-values and saves on Ctrl-C;
    a RunDir opened with resume=True continues from its checkpoint (resume.py). `on_progress`,
    if given, is called every CHECK_EVERY vector steps with the share of the episodes behind the
    population (a sweep's ETA reads it)."""
    seeds = tuple(int(s) for s in seeds)
    if not seeds or len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds must be distinct ints, got {seeds!r}")
    if not isinstance(envs_per_seed, int) or envs_per_seed < 1:
        raise ValueError(f"envs_per_seed must be an int >= 1, got {envs_per_seed!r}")
    options = EnvOptions.build(**env_options)
    xla = configure_for_env_loop()  # process-wide, if before JAX's first computation
    num_seeds, n = len(seeds), len(seeds) * envs_per_seed
    scheme = config.scheme_obj
    step = make_population_step(config.params())
    state = init_state(scheme, seeds, envs_per_seed)
    env = make_vec_env(n, backend=backend, **env_options)
    requested, backend = backend, getattr(env, "backend_name", "gymnasium")
    run_meta = {
        "config": config.as_dict(),
        "seeds": list(seeds),
        "envs_per_seed": envs_per_seed,
        "env_options": options.describe(),
        "backend": backend,
    }
    run_meta = json.loads(json.dumps(run_meta))  # as it reads back from a checkpoint
    bar = _Progress(progress, total=num_seeds * config.episodes, label=f"sarsa {scheme.name}")
    t0 = time.perf_counter()
    loop_start, env_s = time.perf_counter(), 0.0  # this process's part of the loop
    try:
        rollout = VecRollout(env, population_env_seeds(seeds, envs_per_seed), num_groups=num_seeds)
        inp = first_input(rollout.obs, num_seeds)
        vec_steps, done_before = 0, 0.0
        actions_log = ActionLog(n) if run_dir is not None else None
        if run_dir is not None and run_dir.resume:
            state, inp, vec_steps, done_before, actions_log = _restore(
                run_dir, run_meta, state, inp, rollout, n
            )
        step = step.lower(state, inp).compile()  # compile outside the timed loop
        t0 = time.perf_counter() - done_before
        since_check = vec_steps % CHECK_EVERY
        loop_start = time.perf_counter()
        while True:
            state, actions = step(state, inp)
            actions = np.asarray(actions).reshape(n)
            if (rollout.episodes_done >= config.episodes).all():
                break
            t_env = time.perf_counter()
            t = rollout.step(actions)  # the env may execute another action (engine failure);
            env_s += time.perf_counter() - t_env
            vec_steps += 1  # the agent learns from the one it chose
            inp = pack(t.obs, t.reward, t.terminated, t.truncated, t.reset_step, num_seeds)
            bar.update(rollout, config.episodes, vec_steps * n)
            if on_progress is not None and vec_steps % CHECK_EVERY == 0:
                on_progress(
                    float(np.minimum(rollout.episodes_done, config.episodes).mean())
                    / config.episodes
                )
            if actions_log is None:
                continue
            actions_log.append(actions)
            since_check += 1
            if since_check == CHECK_EVERY:
                since_check = 0
                _check_point(
                    run_dir,
                    run_meta,
                    config,
                    seeds,
                    state,
                    inp,
                    rollout,
                    actions_log,
                    vec_steps,
                    time.perf_counter() - t0,
                )
    finally:
        loop_s = time.perf_counter() - loop_start
        bar.close()
        env.close()
    if run_dir is not None:
        _check_point(
            run_dir,
            run_meta,
            config,
            seeds,
            state,
            inp,
            rollout,
            actions_log,
            vec_steps,
            time.perf_counter() - t0,
            final=True,
        )
    wall = time.perf_counter() - t0
    q = np.asarray(jax.device_get(state.q))
    updates = np.asarray(state.updates)
    runs = tuple(
        SeedRun(
            seed=seed,
            agent=SarsaAgent(
                q[g],
                scheme,
                info={"seed": seed, "episodes": config.episodes, "env_options": options.describe()},
            ),
            episodes=_first_episodes(rollout.episodes(g), config.episodes),
        )
        for g, seed in enumerate(seeds)
    )
    extra = {
        "envs_per_seed": envs_per_seed,
        "vector_env_steps": vec_steps,
        "sub_env_steps": vec_steps * n,
        "train_env_steps_per_s": vec_steps * n / wall,
        "learned_transitions_per_s": float(updates.sum()) / wall,
        # the share of the loop's time spent stepping the env: training steps/s over the
        # same env stepping the very same actions (no reset-rate bias, unlike bench_steps)
        "env_step_s": env_s,
        "env_share": env_s / max(loop_s, 1e-9),
        **xla,
        "xla_pool_threads": pool_threads(),
    }
    if bench_steps > 0:
        bare = bare_steps_per_second(n, env_options, bench_steps, backend=requested)
        extra.update(
            bare_env_steps_per_s=bare,
            bench_steps=bench_steps,
            train_vs_bare=extra["train_env_steps_per_s"] / bare,
        )
    return TrainResult(
        algorithm="sarsa",
        config={**config.as_dict(), "envs_per_seed": envs_per_seed},
        env_options=options.describe(),
        runs=runs,
        wall_time_s=wall,
        env_steps=int(updates.sum()),
        backend=backend,
        extra=extra,
    )


_finite_rows = jax.jit(lambda q: jnp.isfinite(q).all(axis=(1, 2)))


def _check_point(
    run_dir: RunDir,
    run_meta,
    config,
    seeds,
    state,
    inp,
    rollout,
    actions_log,
    vec_steps: int,
    wall: float,
    final: bool = False,
) -> None:
    """metrics rows, the non-finite guard, then a checkpoint when due (or on Ctrl-C)."""
    eps = _host_epsilon(config.epsilon_schedule, np.minimum(rollout.episodes_done, config.episodes))
    sps = vec_steps * rollout.num_envs / max(wall, 1e-9)
    run_dir.log_episodes(rollout, seeds, {"epsilon": eps, "steps_per_s": sps, "wall_s": wall})
    finite = np.asarray(_finite_rows(state.q))
    if not finite.all():
        bad = [seeds[g] for g in np.flatnonzero(~finite)]
        raise run_dir.nonfinite("Q-value", bad, vec_steps)
    total = int(rollout.episodes_done.sum())
    if final or not run_dir.due(total):
        return
    meta = {
        **run_meta,
        "vec_steps": int(vec_steps),
        "wall_s": wall,
        "rollout": {
            "group_steps": rollout.group_steps.tolist(),
            "episodes_done": rollout.episodes_done.tolist(),
        },
    }
    path = run_dir.save(
        {"state": state, "inp": inp, "actions": actions_log.array()}, meta, episodes_total=total
    )
    if run_dir.interrupt.requested:
        raise TrainingInterrupted(path, vec_steps)


def _restore(run_dir: RunDir, run_meta: dict, state, inp, rollout, n: int):
    """Load the newest good checkpoint's state and replay its actions through the fresh rollout."""
    tree, meta = run_dir.restore(
        run_meta,
        lambda m: {"state": state, "inp": inp, "actions": np.zeros((m["vec_steps"], n), np.int8)},
    )
    actions = np.asarray(tree["actions"])
    replay_actions(rollout, actions)
    check_replay(rollout, meta, run_dir.checkpoint)
    return (
        tree["state"],
        np.asarray(tree["inp"]),
        int(meta["vec_steps"]),
        float(meta["wall_s"]),
        ActionLog(n, actions),
    )
