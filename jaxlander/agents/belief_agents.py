"""Agents that act on a belief over x instead of the noisy observed x.

  SarsaPOMDPAgent  "sarsa-pomdp"   the paper's POMDP agent: QMDP over the noise-free Sarsa
                                   table with a per-step Gaussian belief centred on the noisy
                                   observation (belief.py; "integrated" bins or the authors'
                                   10 hypotheses). Stateless.
  SarsaFilterAgent "sarsa-filter"  QMDP over the Kalman-filtered Gaussian belief N(m, P)
                                   (filter.py), carried through the episode.
  DQNFilterAgent   "dqn-filter"    the clean DQN fed the filtered mean m in place of x.
The filtered agents are stateful: `act` must be called once per env step with the new
observation, and `reset(mask)` forgets the sub-envs where mask is True (all when None), as
eval_protocol.py does on gymnasium's autoreset step. Each carries its noise sd (and process
variance) in its saved file. `pomdp_policy` / `filter_policy` wrap a plain trained agent for
an env condition (the sweep's policy hook: fn(agent, env_settings) -> agent).
"""

from __future__ import annotations

from functools import lru_cache

import jax.numpy as jnp
import numpy as np

from jaxlander.agents.belief import check_method, make_qmdp
from jaxlander.agents.discretize import Scheme
from jaxlander.agents.dqn_agent import DQNAgent
from jaxlander.agents.dqn_agent import from_saved as dqn_from_saved
from jaxlander.agents.filter import DEFAULT_PROCESS_VAR, KalmanFilter, check_params
from jaxlander.agents.sarsa_agent import SarsaAgent, scheme_from_description


@lru_cache(maxsize=None)
def _qmdp(scheme: Scheme, method: str):
    return make_qmdp(scheme, method)


def _noise_sd(meta: dict) -> float:
    return float(meta["noise_sd"])


class _TableAgent:
    def __init__(self, q, scheme: Scheme, info: dict | None):
        base = SarsaAgent(q, scheme, info)  # validates the table's shape against the scheme
        self.q, self.scheme, self.info = base.q, base.scheme, base.info
        self._q = jnp.asarray(self.q)

    def plain(self) -> SarsaAgent:
        return SarsaAgent(self.q, self.scheme, self.info)


class SarsaPOMDPAgent(_TableAgent):
    kind = "sarsa-pomdp"

    def __init__(
        self,
        q,
        scheme: Scheme,
        noise_sd: float,
        method: str = "integrated",
        info: dict | None = None,
    ):
        check_params(noise_sd, 0.0)
        super().__init__(q, scheme, info)
        self.noise_sd = float(noise_sd)
        self.method = check_method(method)

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        return np.asarray(_qmdp(self.scheme, self.method)(self._q, obs, obs[:, 0], self.noise_sd))

    def arrays(self) -> dict[str, np.ndarray]:
        return {"q": self.q}

    def meta(self) -> dict:
        return {
            "scheme": self.scheme.describe(),
            "noise_sd": self.noise_sd,
            "belief": self.method,
            "info": self.info,
        }


class SarsaFilterAgent(_TableAgent):
    kind = "sarsa-filter"

    def __init__(
        self,
        q,
        scheme: Scheme,
        noise_sd: float,
        process_var: float = DEFAULT_PROCESS_VAR,
        info: dict | None = None,
        sd_floor: float = 0.0,
    ):
        super().__init__(q, scheme, info)
        self.filter = KalmanFilter(noise_sd, process_var)
        check_params(sd_floor, 0.0)
        self.sd_floor = float(
            sd_floor
        )  # belief sd at least this (a diagnostic: Kalman mean, POMDP blur)

    def reset(self, mask=None) -> None:
        self.filter.reset(mask)

    def act(self, obs: np.ndarray) -> np.ndarray:
        obs = np.asarray(obs, np.float32)
        post = self.filter.update(obs)
        sd = np.maximum(np.sqrt(post.var), self.sd_floor).astype(np.float32)
        return np.asarray(
            _qmdp(self.scheme, "integrated")(self._q, obs, post.mean.astype(np.float32), sd)
        )

    def arrays(self) -> dict[str, np.ndarray]:
        return {"q": self.q}

    def meta(self) -> dict:
        return {
            "scheme": self.scheme.describe(),
            "noise_sd": self.filter.noise_sd,
            "process_var": self.filter.process_var,
            "sd_floor": self.sd_floor,
            "info": self.info,
        }


class DQNFilterAgent:
    kind = "dqn-filter"

    def __init__(self, dqn: DQNAgent, noise_sd: float, process_var: float = DEFAULT_PROCESS_VAR):
        self.dqn = dqn
        self.filter = KalmanFilter(noise_sd, process_var)

    def reset(self, mask=None) -> None:
        self.filter.reset(mask)

    def filtered_obs(self, obs: np.ndarray) -> np.ndarray:
        obs = np.array(obs, dtype=np.float32)
        obs[:, 0] = self.filter.update(obs).mean
        return obs

    def act(self, obs: np.ndarray) -> np.ndarray:
        return self.dqn.act(self.filtered_obs(obs))

    def arrays(self) -> dict[str, np.ndarray]:
        return self.dqn.arrays()

    def meta(self) -> dict:
        return {
            "noise_sd": self.filter.noise_sd,
            "process_var": self.filter.process_var,
            "dqn": self.dqn.meta(),
        }


def sarsa_pomdp_from_saved(arrays: dict, meta: dict) -> SarsaPOMDPAgent:
    return SarsaPOMDPAgent(
        arrays["q"],
        scheme_from_description(meta["scheme"]),
        _noise_sd(meta),
        method=str(meta.get("belief", "integrated")),
        info=meta.get("info"),
    )


def sarsa_filter_from_saved(arrays: dict, meta: dict) -> SarsaFilterAgent:
    return SarsaFilterAgent(
        arrays["q"],
        scheme_from_description(meta["scheme"]),
        _noise_sd(meta),
        float(meta["process_var"]),
        info=meta.get("info"),
        sd_floor=float(meta.get("sd_floor", 0.0)),
    )


def dqn_filter_from_saved(arrays: dict, meta: dict) -> DQNFilterAgent:
    return DQNFilterAgent(
        dqn_from_saved(arrays, meta["dqn"]), _noise_sd(meta), float(meta["process_var"])
    )


def _require(agent, cls, what: str):
    if not isinstance(agent, cls):
        raise ValueError(
            f"the {what} policy needs a {cls.__name__} (kind {cls.kind!r}), "
            f"got {type(agent).__name__} (kind {getattr(agent, 'kind', None)!r})"
        )
    return agent


def pomdp_agent(agent: SarsaAgent, noise_sd: float, method: str = "integrated") -> SarsaPOMDPAgent:
    agent = _require(agent, SarsaAgent, "pomdp")
    return SarsaPOMDPAgent(agent.q, agent.scheme, noise_sd, method, info=agent.info)


def filter_agent(agent, noise_sd: float, process_var: float = DEFAULT_PROCESS_VAR):
    """The filtered-belief version of a plain Sarsa or DQN agent."""
    if isinstance(agent, SarsaAgent):
        return SarsaFilterAgent(agent.q, agent.scheme, noise_sd, process_var, info=agent.info)
    if isinstance(agent, DQNAgent):
        return DQNFilterAgent(agent, noise_sd, process_var)
    raise ValueError(
        f"the filter policy needs a SarsaAgent or a DQNAgent, got {type(agent).__name__} "
        f"(kind {getattr(agent, 'kind', None)!r})"
    )


def pomdp_policy(agent, env_settings) -> SarsaPOMDPAgent:
    """Sweep hook: the paper's POMDP agent for the condition's noise sd."""
    return pomdp_agent(agent, float(env_settings.noise))


def pomdp_authors_policy(agent, env_settings) -> SarsaPOMDPAgent:
    return pomdp_agent(agent, float(env_settings.noise), "authors")


def filter_policy(agent, env_settings):
    """Sweep hook: the filtered-belief agent for the condition's noise sd."""
    return filter_agent(agent, float(env_settings.noise))
