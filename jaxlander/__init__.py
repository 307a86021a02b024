"""jaxlander: RL agents on gymnasium's LunarLander under the uncertainties of Gadgil, Xin, Xu (2020)."""

from jaxlander.envs import EnvOptions, make_env, make_vec_env
from jaxlander.forces import FORCE_REGIMES, ForceSpec

__all__ = ["EnvOptions", "FORCE_REGIMES", "ForceSpec", "make_env", "make_vec_env"]
