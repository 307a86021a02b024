"""The greedy DQN agent: argmax of the Q-network, saved as named float32 arrays (no pickle).

A condition-aware DQN (`condition_input` "oracle" or "estimated", agents/condition_input.py)
carries its tracker: `reset(mask)` starts episodes, `act(obs)` appends the condition inputs to
the 8 observations, so a plain gymnasium loop can drive it."""

from __future__ import annotations

from functools import partial

import jax
import jax.numpy as jnp
import numpy as np

from jaxlander.agents.condition_input import ConditionTracker, input_dim
from jaxlander.agents.dqn_spec import check_hidden
from jaxlander.agents.qnetwork import QNetwork, flatten_params, unflatten_params


@partial(jax.jit, static_argnums=0)
def _greedy(net: QNetwork, params, obs):
    return jnp.argmax(net.apply(params, obs), axis=-1)


class DQNAgent:
    """act(obs (B, 8) float32) -> (B,) int64 greedy actions; reset(mask) starts episodes (a
    no-op unless the agent reads a condition input)."""

    kind = "dqn"

    def __init__(
        self,
        params,
        hidden,
        info: dict | None = None,
        condition_input: str = "none",
        regimes: dict | None = None,
    ):
        """`regimes`: an oracle's force regimes, {name: (mean, sd)} in engine-power units (the
        trainer passes env/forces.py's; a saved oracle keeps them in its header)."""
        self.hidden = check_hidden(hidden)
        self.net = QNetwork(hidden=self.hidden)
        self.params = jax.tree.map(jnp.asarray, params)
        self.info = dict(info or {})
        self.condition = ConditionTracker(condition_input, regimes)
        self.obs_dim = input_dim(condition_input)

    @property
    def condition_input(self) -> str:
        return self.condition.kind

    def reset(self, mask=None) -> None:
        self.condition.reset(mask)

    def observe_info(self, info: dict) -> None:
        """The env's info after a step (an oracle reads the episode's condition from it)."""
        self.condition.observe_info(info)

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = self.condition.augment(np.asarray(obs, dtype=np.float32).reshape(-1, 8))
        actions = np.asarray(_greedy(self.net, self.params, obs)).astype(np.int64)
        self.condition.acted(actions)
        return actions

    def q_values(self, obs: np.ndarray) -> np.ndarray:
        """Q-values of network inputs (B, obs_dim): the observations with any condition input."""
        return np.asarray(self.net.apply(self.params, jnp.asarray(obs, jnp.float32)))

    def arrays(self) -> dict[str, np.ndarray]:
        return flatten_params(self.params)

    def meta(self) -> dict:
        extra = {} if self.condition_input == "none" else {"condition_input": self.condition_input}
        if self.condition_input == "oracle" and self.condition.regimes is not None:
            regimes = self.condition.regimes.items()
            extra["force_regimes"] = {k: [list(m), list(s)] for k, (m, s) in regimes}
        return {"hidden": list(self.hidden), **extra, **self.info}


def from_saved(arrays: dict, meta: dict) -> DQNAgent:
    hidden = check_hidden(meta["hidden"])
    kind = str(meta.get("condition_input", "none"))
    params = unflatten_params(
        {k: np.asarray(v) for k, v in arrays.items()}, hidden, input_dim(kind)
    )
    own = ("hidden", "condition_input", "force_regimes")
    info = {k: v for k, v in meta.items() if k not in own}
    regimes = meta.get("force_regimes")
    if regimes is not None:
        regimes = {str(k): (tuple(m), tuple(s)) for k, (m, s) in regimes.items()}
    return DQNAgent(params, hidden, info=info, condition_input=kind, regimes=regimes)
