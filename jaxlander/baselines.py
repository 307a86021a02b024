"""Baseline controllers: the uniform random agent (the paper's floor) and gymnasium's heuristic."""

from __future__ import annotations

import numpy as np
from gymnasium.envs.box2d.lunar_lander import heuristic

from jaxlander.envs import N_ACTIONS


class RandomAgent:
    """Uniform over the 4 actions, from its own seeded generator."""

    kind = "random"

    def __init__(self, seed: int = 0):
        self.seed = seed
        self._rng = np.random.default_rng(seed)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self._rng.integers(0, N_ACTIONS, size=len(obs))

    def arrays(self) -> dict[str, np.ndarray]:
        return {}

    def meta(self) -> dict:
        return {"seed": self.seed}


def random_from_saved(arrays: dict, meta: dict) -> RandomAgent:
    return RandomAgent(seed=int(meta["seed"]))


class _Discrete:
    """Stands in for the env argument of gymnasium's `heuristic`, which reads only this flag."""

    class unwrapped:  # noqa: N801 - mirrors gymnasium's attribute name
        continuous = False


class HeuristicAgent:
    """gymnasium's hand-written PID controller (`lunar_lander.heuristic`), batched."""

    kind = "heuristic"

    def act(self, obs: np.ndarray) -> np.ndarray:
        return np.array([heuristic(_Discrete, o) for o in obs], dtype=np.int64)
