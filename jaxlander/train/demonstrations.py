"""Demonstrations: gymnasium's hand-written controller's own episodes, as transitions a DQN
learns from beside its replay (DQfD, Hester et al. 2018: a share of every minibatch, with a
large-margin loss toward the demonstrated action; agents/dqn_learner.py).

Why the controller: under the medium and large forces it holds a still, centred hover that no
DQN we trained learns (results/robust/README.md, behaviour/). It plays the training env's own
conditions with observation noise and engine failure turned off, in every mixture component
too: it acts on the true x, and it expects its engines to fire (under failure 0.2 it scores
about 33), so those episodes would demonstrate crashes. One set serves every seed of a run; its
episodes play their own env seeds (seeding.demonstration_env_seeds), disjoint from training's
and evaluation's, so a seed's run does not depend on the other seeds beside it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from jaxlander.agents import replay
from jaxlander.env.heuristic import HeuristicAgent
from jaxlander.env.make import make_vec_env
from jaxlander.env.mixture import ConditionMixture
from jaxlander.env.rollout import VecRollout
from jaxlander.env.seeding import DEMONSTRATION_SEED_BASE, demonstration_env_seeds
from jaxlander.train.eval_protocol import episode_quotas, first_episodes, greedy_steps

DEMONSTRATION_ENVS = 16  # sub-envs the controller plays at once


def demonstration_options(env_options: dict, forces: tuple[str, ...] = ()) -> dict:
    """The training env's options with observation noise and engine failure off (module
    docstring); forces, wind and every other option as they are. With `forces`, only those
    regimes: a mixture keeps the components that draw one of them, each drawing only those
    (weights kept); a fixed force must be one of them."""
    options = {**env_options, "noise": 0.0, "failure": 0.0}
    mixture = options.get("mixture")
    if mixture is None:
        force = options.get("force") or "none"
        if forces and force not in forces:
            raise ValueError(
                f"demonstration forces {list(forces)} are not trained in: the training force "
                f"is {force!r}"
            )
        return options
    components = [
        replace(c, noise=(0.0, 0.0), failure=(0.0, 0.0))
        for c in ConditionMixture.build(mixture).components
    ]
    if forces:
        components = [
            replace(c, force=tuple(f for f in c.force if f in forces))
            for c in components
            if set(c.force) & set(forces)
        ]
        if not components:
            raise ValueError(
                f"demonstration forces {list(forces)}: no component of the training mixture "
                f"draws any of them"
            )
    options["mixture"] = [c.to_dict() for c in components]
    return options


def collect_demonstrations(
    episodes: int,
    env_options: dict,
    *,
    backend="auto",
    num_envs: int | None = None,
    forces: tuple[str, ...] = (),
) -> tuple[replay.Batch, dict]:
    """(the transitions of `episodes` controller episodes under demonstration_options (with
    `forces`), as numpy arrays; a summary for the run's record). Autoreset steps are left out,
    and so is every step of a sub-env past its share of the episodes; a time-limit step
    bootstraps, as in replay."""
    if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
        raise ValueError(f"demonstration episodes must be an int >= 1, got {episodes!r}")
    num_envs = min(episodes, num_envs or DEMONSTRATION_ENVS)
    options = demonstration_options(env_options, forces)
    env = make_vec_env(num_envs, backend=backend, **options)
    rows = []  # per step: the kept rows of (obs, action, reward, next_obs, terminated)
    try:
        rollout = VecRollout(env, demonstration_env_seeds(num_envs))
        quota = episode_quotas(episodes, num_envs)
        ended = np.zeros(num_envs, dtype=np.int64)  # before each step: whose rows still count
        obs = rollout.obs.astype(np.float32)
        for actions, step in greedy_steps(HeuristicAgent(), rollout, quota):
            keep = ~step.reset_step & (ended < quota)
            columns = (obs, actions, step.reward, step.obs, step.terminated)
            rows.append(tuple(np.asarray(v)[keep] for v in columns))
            ended += step.terminated | step.truncated
            obs = step.obs.astype(np.float32)
    finally:
        env.close()
    dtypes = (np.float32, np.int32, np.float32, np.float32, bool)  # replay.Batch's, one-step
    batch = replay.Batch(*(np.concatenate(c).astype(d) for c, d in zip(zip(*rows), dtypes)))
    log = rollout.episodes()
    returns = log.ret[first_episodes(log.env, quota)]
    summary = {
        "episodes": episodes,
        "transitions": int(batch.action.size),
        "mean_return": round(float(returns.mean()), 3),
        "env_seeds_from": DEMONSTRATION_SEED_BASE,
        "env_options": {k: v for k, v in options.items() if k != "backend"},
    }
    return batch, summary
