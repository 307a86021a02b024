"""The greedy Sarsa table agent: argmax_a Q(scheme(obs), a), ties (unseen states) -> action 0."""

from __future__ import annotations

import numpy as np

from jaxlander.agents.discretize import VARIABLES, Bins, Scheme
from jaxlander.lander import N_ACTIONS


class SarsaAgent:
    """A saved or freshly trained Sarsa table. `act` is greedy; the agent keeps no memory."""

    kind = "sarsa"

    def __init__(self, q: np.ndarray, scheme: Scheme, info: dict | None = None):
        q = np.asarray(q, dtype=np.float32)
        if q.shape != (scheme.n_states, N_ACTIONS):
            raise ValueError(
                f"Q-table shape {q.shape} does not fit scheme {scheme.name!r}: "
                f"expected {(scheme.n_states, N_ACTIONS)}"
            )
        self.q = q
        self.scheme = scheme
        self.info = dict(info or {})

    def state_index(self, obs: np.ndarray) -> np.ndarray:
        return np.asarray(self.scheme(np.asarray(obs, np.float32)))

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.q[self.state_index(obs)].argmax(axis=1)  # first max: ties -> 0

    def arrays(self) -> dict[str, np.ndarray]:
        return {"q": self.q}

    def meta(self) -> dict:
        return {"scheme": self.scheme.describe(), **self.info}


def scheme_from_description(desc: dict) -> Scheme:
    return Scheme(name=str(desc["name"]), bins=tuple(Bins(**desc["bins"][v]) for v in VARIABLES))


def from_saved(arrays: dict, meta: dict) -> SarsaAgent:
    scheme = scheme_from_description(meta["scheme"])
    info = {k: v for k, v in meta.items() if k != "scheme"}
    return SarsaAgent(arrays["q"], scheme, info)
