"""The evaluation protocol: greedy policy, 100 episodes, held-out env seeds, mean with 95% CI.

An agent is anything with `act(obs (B, 8) float32) -> (B,) ints in 0..3`; stateful agents
also have `reset(mask=None)`, which clears memory of the sub-envs where mask is True (all
when None). Episodes are split evenly over sub-envs, and each sub-env counts only its own
quota, so short episodes are not over-represented.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jaxlander.env.make import make_vec_env
from jaxlander.env.options import EnvOptions
from jaxlander.env.rollout import VecRollout
from jaxlander.env.seeding import eval_env_seeds, final_eval_seed
from jaxlander.stats import MeanCI, mean_ci

DEFAULT_EVAL_ENVS = 20


@dataclass(frozen=True)
class EvalResult:
    returns: np.ndarray  # (episodes,) in sub-env-major order
    lengths: np.ndarray  # (episodes,)
    seed: int

    @property
    def score(self) -> MeanCI:
        return mean_ci(self.returns)

    @property
    def solved_share(self) -> float:
        return float(np.mean(self.returns >= 200))

    def as_dict(self) -> dict:
        s = self.score
        return {
            "mean": s.mean,
            "ci_low": s.low,
            "ci_high": s.high,
            "episodes": s.n,
            "eval_seed": self.seed,
            "share_ge_200": self.solved_share,
            "mean_length": float(np.mean(self.lengths)),
        }


def episode_quotas(episodes: int, num_envs: int) -> np.ndarray:
    quota = np.full(num_envs, episodes // num_envs)
    quota[: episodes % num_envs] += 1
    return quota


def greedy_steps(agent, rollout: VecRollout, quota: np.ndarray):
    """Steps `rollout` with the agent's actions until every sub-env has ended `quota[i]`
    episodes, yielding (actions, transition) per step; a stateful agent's memory is cleared at
    the start and wherever a new episode starts."""
    ended = np.zeros(rollout.num_envs, dtype=np.int64)
    reset = getattr(agent, "reset", None)
    if reset is not None:
        reset(None)
    while (ended < quota).any():
        actions = np.asarray(agent.act(rollout.obs.astype(np.float32)))
        step = rollout.step(actions)
        ended += step.terminated | step.truncated
        yield actions, step
        if reset is not None and step.reset_step.any():
            reset(step.reset_step)  # new episodes start on the autoreset step


def evaluate(
    agent,
    episodes: int = 100,
    seed: int = 0,
    num_envs: int | None = None,
    *,
    options: EnvOptions | None = None,
    backend: str = "auto",
    **condition,
) -> EvalResult:
    """Greedy returns of `agent` over `episodes` held-out episodes under `options` (or the
    condition's keywords, as make_vec_env takes them)."""
    if not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an int >= 1, got {episodes!r}")
    num_envs = min(episodes, num_envs or DEFAULT_EVAL_ENVS)
    env = make_vec_env(num_envs, options=EnvOptions.of(options, **condition), backend=backend)
    try:
        rollout = VecRollout(env, eval_env_seeds(seed, num_envs))
        quota = episode_quotas(episodes, num_envs)
        for _ in greedy_steps(agent, rollout, quota):
            pass
    finally:
        env.close()
    log = rollout.episodes()
    sel = first_episodes(log.env, quota)
    return EvalResult(returns=log.ret[sel], lengths=log.length[sel], seed=seed)


def first_episodes(env_of_episode: np.ndarray, quota: np.ndarray) -> np.ndarray:
    """Indices into an episode log (episodes in the order they ended, `env_of_episode` their
    sub-envs) of each sub-env's first quota[e] episodes, by sub-env, then by time: the episodes
    a quota run counts, not those its sub-envs played past their share."""
    order = np.lexsort((np.arange(env_of_episode.size), env_of_episode))
    keep = np.zeros(env_of_episode.size, dtype=bool)
    seen = np.zeros(len(quota), dtype=np.int64)
    for k in order:
        e = env_of_episode[k]
        keep[k] = seen[e] < quota[e]
        seen[e] += 1
    return order[keep[order]]


def evaluate_population(
    agents: dict[int, object],
    episodes: int = 100,
    num_envs: int | None = None,
    *,
    options: EnvOptions | None = None,
    backend: str = "auto",
    **condition,
) -> dict[int, EvalResult]:
    """The final evaluation of a population, {training seed: agent}: each agent on evaluation
    seed `final_eval_seed(training seed)` (its own training seed). The one rule of `train
    sarsa`, `train dqn` and the sweeps."""
    options = EnvOptions.of(options, **condition)  # built once for every agent
    return {
        seed: evaluate(
            agent,
            episodes=episodes,
            seed=final_eval_seed(int(seed)),
            num_envs=num_envs,
            options=options,
            backend=backend,
        )
        for seed, agent in agents.items()
    }
