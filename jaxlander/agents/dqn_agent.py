"""The greedy DQN agent: argmax of the Q-network, saved as named float32 arrays (no pickle)."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxlander.agents.dqn_spec import check_hidden
from jaxlander.agents.qnetwork import QNetwork, flatten_params, unflatten_params


@partial(jax.jit, static_argnums=0)
def _greedy(net: QNetwork, params, obs):
    return jnp.argmax(net.apply(params, obs), axis=-1)


class DQNAgent:
    """act(obs (B, 8) float32) -> (B,) int64 greedy actions."""

    kind = "dqn"

    def __init__(self, params, hidden, info: dict | None = None):
        self.hidden = check_hidden(hidden)
        self.net = QNetwork(hidden=self.hidden)
        self.params = jax.tree.map(jnp.asarray, params)
        self.info = dict(info or {})

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32).reshape(-1, 8)
        return np.asarray(_greedy(self.net, self.params, obs)).astype(np.int64)

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(self.net.apply(self.params, jnp.asarray(obs, jnp.float32)))

    def arrays(self) -> dict[str, np.ndarray]:
        return flatten_params(self.params)

    def meta(self) -> dict:
        return {"hidden": list(self.hidden), **self.info}


def from_saved(arrays: dict, meta: dict) -> DQNAgent:
    hidden = check_hidden(meta["hidden"])
    params = unflatten_params({k: np.asarray(v) for k, v in arrays.items()}, hidden)
    return DQNAgent(params, hidden, info={k: v for k, v in meta.items() if k != "hidden"})
