"""The greedy DQN agent: argmax of the Q-network, saved as named float32 arrays (no pickle)."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxlander.agents.qnetwork import QNetwork, check_hidden, flatten_params, unflatten_params


@partial(jax.jit, static_argnums=0)
def _greedy(net: QNetwork, params, obs):
    return jnp.argmax(net.apply(params, obs), axis=-1)


class DQNAgent:
    """act(obs (B, 8) float32) -> (B,) int64 greedy actions."""

    kind = "dqn"

    def __init__(self, params, hidden, info: dict | None = None, *, dueling: bool = False):
        self.hidden = check_hidden(hidden)
        self.dueling = bool(dueling)
        self.net = QNetwork(hidden=self.hidden, dueling=self.dueling)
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
        # "dueling" only when true: the files saved before the dueling head read the same
        return {
            "hidden": list(self.hidden),
            **({"dueling": True} if self.dueling else {}),
            **self.info,
        }


NETWORK_KEYS = ("hidden", "dueling")  # a saved DQN header's network entries; the rest is info


def from_saved(arrays: dict, meta: dict) -> DQNAgent:
    hidden = check_hidden(meta["hidden"])
    dueling = meta.get("dueling", False)
    if not isinstance(dueling, bool):
        raise ValueError(f"the header's dueling must be true or false, got {dueling!r}")
    params = unflatten_params({k: np.asarray(v) for k, v in arrays.items()}, hidden, dueling)
    info = {k: v for k, v in meta.items() if k not in NETWORK_KEYS}
    return DQNAgent(params, hidden, info=info, dueling=dueling)
