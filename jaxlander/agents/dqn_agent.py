"""The greedy DQN agent: argmax of the Q-network, saved as named float32 arrays (no pickle).

A network trained on the observation history (agents/history.py) acts through
`HistoryDQNAgent`, which is stateful: `act` once per env step, `reset(mask)` where a new
episode starts (as eval_protocol.py does on gymnasium's autoreset step)."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxlander.agents.history import ObservationHistory, check_change, input_dim
from jaxlander.agents.qnetwork import QNetwork, check_hidden, flatten_params, unflatten_params


@partial(jax.jit, static_argnums=0)
def _greedy(net: QNetwork, params, obs):
    return jnp.argmax(net.apply(params, obs), axis=-1)


class DQNAgent:
    """act(obs (B, 8) float32) -> (B,) int64 greedy actions."""

    kind = "dqn"
    history = False
    history_change = "all"

    def __init__(self, params, hidden, info: dict | None = None, *, dueling: bool = False):
        self.hidden = check_hidden(hidden)
        self.dueling = bool(dueling)
        self.net = QNetwork(hidden=self.hidden, dueling=self.dueling)
        self.params = jax.tree.map(jnp.asarray, params)
        self.info = dict(info or {})

    def greedy(self, inputs: np.ndarray) -> np.ndarray:
        """(B,) int64 argmax actions for network inputs (B, input width)."""
        width = input_dim(self.history, self.history_change)
        inputs = np.asarray(inputs, dtype=np.float32).reshape(-1, width)
        return np.asarray(_greedy(self.net, self.params, inputs)).astype(np.int64)

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.greedy(obs)

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(self.net.apply(self.params, jnp.asarray(obs, jnp.float32)))

    def arrays(self) -> dict[str, np.ndarray]:
        return flatten_params(self.params)

    def meta(self) -> dict:
        # "dueling" and "history" only when true (and "history_change" when not "all"): files
        # saved before them read the same
        return {
            "hidden": list(self.hidden),
            **({"dueling": True} if self.dueling else {}),
            **({"history": True} if self.history else {}),
            **({"history_change": self.history_change} if self.history_change != "all" else {}),
            **self.info,
        }


class HistoryDQNAgent(DQNAgent):
    """A DQN on the observation history: it remembers each sub-env's last observation and
    action. `q_values` takes the network's inputs (history features), as `greedy` does."""

    history = True

    def __init__(
        self,
        params,
        hidden,
        info: dict | None = None,
        *,
        dueling: bool = False,
        history_change: str = "all",
    ):
        super().__init__(params, hidden, info, dueling=dueling)
        self.history_change = check_change(history_change)
        self._memory: ObservationHistory | None = None  # sized at the first act

    def reset(self, mask=None) -> None:
        if mask is None or self._memory is None:
            self._memory = None
        else:
            self._memory.reset(mask)

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, dtype=np.float32).reshape(-1, 8)
        if self._memory is None or self._memory.num_envs != obs.shape[0]:
            self._memory = ObservationHistory(obs.shape[0], self.history_change)
        actions = self.greedy(self._memory.features(obs))
        self._memory.record(obs, actions)
        return actions


def dqn_agent(
    params,
    hidden,
    info=None,
    *,
    dueling: bool = False,
    history: bool = False,
    history_change: str = "all",
):
    """The greedy agent of a network: a HistoryDQNAgent if it was trained on the history."""
    if history:
        return HistoryDQNAgent(params, hidden, info, dueling=dueling, history_change=history_change)
    return DQNAgent(params, hidden, info, dueling=dueling)


# a saved header's network entries; the rest is info
NETWORK_KEYS = ("hidden", "dueling", "history", "history_change")


def from_saved(arrays: dict, meta: dict) -> DQNAgent:
    hidden = check_hidden(meta["hidden"])
    flags = {name: meta.get(name, False) for name in ("dueling", "history")}
    for name, value in flags.items():
        if not isinstance(value, bool):
            raise ValueError(f"the header's {name} must be true or false, got {value!r}")
    change = check_change(meta.get("history_change", "all"))
    params = unflatten_params(
        {k: np.asarray(v) for k, v in arrays.items()},
        hidden,
        flags["dueling"],
        input_dim(flags["history"], change),
    )
    info = {k: v for k, v in meta.items() if k not in NETWORK_KEYS}
    return dqn_agent(params, hidden, info=info, history_change=change, **flags)
