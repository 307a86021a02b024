"""The uniform random agent: the paper's floor.

gymnasium's hand-written controller, the other reference, is env/heuristic.py."""

from __future__ import annotations

import numpy as np

from jaxlander.lander import N_ACTIONS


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
