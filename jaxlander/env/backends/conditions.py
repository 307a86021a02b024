"""Each sub-env's current condition in a batched backend: the arrays lean steps with.

Without a mixture the arrays hold the options' fixed condition for every sub-env. Under a
ConditionMixture each sub-env draws its next episode's condition at every reset from its own
generator (wrappers.MIXTURE_STREAM, seeded as the reference wrapper seeds it) with the very
`ConditionMixture.draw` the reference wrapper calls, so the draws are the same numbers.
"""

from __future__ import annotations

import numpy as np

from jaxlander.env.forces import FORCE_REGIMES
from jaxlander.env.mixture import CONDITION_INFO_KEYS, NO_FORCE
from jaxlander.env.wrappers import MIXTURE_STREAM, _own_rng


class EpisodeConditions:
    """Noise sd, failure probability and force of every sub-env's current episode."""

    def __init__(self, num_envs: int, options):
        n, force = num_envs, options.force
        self.mixture = options.mixture
        self.may_noise, self.may_fail, self.may_force = (
            options.may_noise,
            options.may_fail,
            options.may_force,
        )
        self.noise_sd = np.tile(np.array(options.noise, dtype=np.float64), (n, 1))  # (N, 8)
        self.noise_on = np.full(n, options.noisy)  # (N,) bool
        self.p = np.full(n, options.failure)  # (N,) failure probability
        self.force_on = np.full(n, force is not None)  # (N,) bool
        self.force_mean = np.zeros((n, 2)) + (
            force.mean_newtons if force is not None else 0.0
        )  # (N, 2) newtons
        self.force_sd = np.zeros((n, 2)) + (
            force.sd_newtons if force is not None else 0.0
        )  # (N, 2) newtons
        self.force_name = np.full(
            n, NO_FORCE if force is None else force.name, dtype=object
        )  # (N,) str
        if self.mixture is not None:
            self._regimes = {
                name: (np.array(spec.mean_newtons), np.array(spec.sd_newtons))
                for name, spec in FORCE_REGIMES.items()
                if name in self.mixture.force_names
            }
            self._draws = [_own_rng(None, MIXTURE_STREAM) for _ in range(n)]

    def seed(self, i: int, seed: int) -> None:
        if self.mixture is not None:
            self._draws[i] = _own_rng(seed, MIXTURE_STREAM)

    def start_episode(self, i: int) -> None:
        """Sub-env i's next episode condition: under a mixture, drawn from its own generator."""
        if self.mixture is None:
            return
        c = self.mixture.draw(self._draws[i])
        self.noise_sd[i, 0] = c.noise
        self.noise_on[i] = c.noise > 0
        self.p[i] = c.failure
        self.force_on[i] = c.force != NO_FORCE
        if c.force != NO_FORCE:
            self.force_mean[i], self.force_sd[i] = self._regimes[c.force]
        self.force_name[i] = c.force

    def on(self, rows: np.ndarray, on: np.ndarray) -> np.ndarray:
        """The `rows` whose perturbation `on` (noise_on, force_on, p > 0) is on this episode;
        without a mixture, all of them."""
        return rows if self.mixture is None else rows[on[rows]]

    def info(self) -> dict:
        """The conditions as a vector env's info (every sub-env has one: masks all true); {}
        without a mixture."""
        if self.mixture is None:
            return {}
        values = (self.noise_sd[:, 0].copy(), self.p.copy(), self.force_name.copy())
        info = {}
        for key, value in zip(CONDITION_INFO_KEYS, values):
            info[key], info["_" + key] = value, np.ones(len(value), dtype=bool)
        return info
