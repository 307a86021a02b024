"""jaxlander: RL agents on gymnasium's LunarLander under the uncertainties of Gadgil, Xin, Xu (2020)."""

from jaxlander.agent_io import load_agent, save_agent_object
from jaxlander.envs import EnvOptions, make_env, make_vec_env
from jaxlander.evaluate import EvalResult, evaluate
from jaxlander.forces import FORCE_REGIMES, ForceSpec

__all__ = ["EnvOptions", "EvalResult", "FORCE_REGIMES", "ForceSpec", "evaluate", "load_agent",
           "make_env", "make_vec_env", "save_agent_object"]
