"""Vector-env backends for make_vec_env, and the rule that picks one.

  gymnasium  the reference: gymnasium's SyncVectorEnv over gym.make("LunarLander-v3") + wrappers.py.
             Supports every option. Always available.
  lean       backends/lean.py: the same physics, random streams and wrappers, batched, bit-identical
             to gymnasium for the same seed and actions. Discrete actions, gravity, noise, failure,
             force and mixtures of them (env/mixture.py); no continuous actions, wind or rendering.
  lean_mp    lean split over two processes (backends/parallel.py): this process steps the first
             half of the sub-envs while a worker process steps the second half. Same results as
             lean; uses the second core. Needs num_envs >= 2.
  gymnasium_mp  gymnasium's own SyncVectorEnv split over two processes the same way: the reference
             code on both cores, bit-identical to gymnasium. Every option but rendering and
             continuous actions (wind included). Needs num_envs >= 2.
  envpool    EnvPool's C++ LunarLander-v3 (optional extra `pip install jaxlander[envpool]`), one
             thread. Statistically, not bitwise, equivalent (its own RNG). Clean env only: it has
             no body access, so no force and no wind; noise and failure are not implemented here.

backend="auto" picks the first of AUTO_ORDER that is available and supports the options (lean
measured no slower than gymnasium from 1 env up: python -m jaxlander.bench env); the chosen
name is on the returned env as `env.backend_name` (trainers record it in provenance). lean_mp,
gymnasium_mp and envpool are never picked automatically: the two-process ones only pay when a
core is idle (measure with the bench), envpool is not bitwise equivalent.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, get_args

BackendName = Literal["auto", "gymnasium", "lean", "lean_mp", "gymnasium_mp", "envpool"]
BACKEND_NAMES = get_args(BackendName)
# Backends whose results are bit-identical to gymnasium's for the same seeds and actions: the
# choice among them changes speed only (sweep cells do not hash it).
BITWISE_BACKENDS = ("auto", "gymnasium", "lean", "lean_mp", "gymnasium_mp")
AUTO_ORDER = ("lean", "gymnasium")


@dataclass(frozen=True, kw_only=True)
class Backend:
    name: str
    why_not: Callable  # (num_envs, options, render_mode) -> reason it cannot run them, or None
    make: Callable  # (num_envs, options) -> VectorEnv


def _lean_why_not(num_envs, options, render_mode) -> str | None:
    if render_mode is not None:
        return f"render_mode={render_mode!r} (it does not render)"
    unsupported = sorted(set(options.gym_kwargs) - {"gravity", "enable_wind", "continuous"})
    if unsupported:
        return f"gym_kwargs {unsupported} (it supports gravity only)"
    if options.gym_kwargs.get("enable_wind"):
        return "enable_wind=True (wind is not implemented)"
    if options.gym_kwargs.get("continuous"):
        return "continuous=True (discrete actions only)"
    return None


def _two_process_why_not(num_envs) -> str | None:
    if num_envs < 2:
        return f"num_envs={num_envs} (it splits the sub-envs over 2 processes, needs >= 2)"
    return None


def _lean_mp_why_not(num_envs, options, render_mode) -> str | None:
    return _two_process_why_not(num_envs) or _lean_why_not(num_envs, options, render_mode)


def _gymnasium_mp_why_not(num_envs, options, render_mode) -> str | None:
    if render_mode is not None:
        return f"render_mode={render_mode!r} (it does not render)"
    if options.gym_kwargs.get("continuous"):
        return "continuous=True (discrete actions only)"
    return _two_process_why_not(num_envs)


def _make_lean(num_envs, options):
    from jaxlander.env.backends.lean import LeanLunarLanderVec

    return LeanLunarLanderVec(num_envs, options)


def _make_lean_mp(num_envs, options):
    from jaxlander.env.backends.parallel import TwoProcessVec

    return TwoProcessVec(num_envs, options, kind="lean")


def _make_gymnasium_mp(num_envs, options):
    from jaxlander.env.backends.parallel import TwoProcessVec

    return TwoProcessVec(num_envs, options, kind="gymnasium")


def _make_envpool(num_envs, options):
    from jaxlander.env.backends.envpool_backend import make_envpool

    return make_envpool(num_envs, options)


def _envpool_why_not(num_envs, options, render_mode) -> str | None:
    from jaxlander.env.backends.envpool_backend import envpool_why_not

    return envpool_why_not(num_envs, options, render_mode)


BACKENDS: dict[str, Backend] = {
    "lean": Backend(name="lean", why_not=_lean_why_not, make=_make_lean),
    "lean_mp": Backend(name="lean_mp", why_not=_lean_mp_why_not, make=_make_lean_mp),
    "gymnasium_mp": Backend(
        name="gymnasium_mp", why_not=_gymnasium_mp_why_not, make=_make_gymnasium_mp
    ),
    "envpool": Backend(name="envpool", why_not=_envpool_why_not, make=_make_envpool),
}


def choose_backend(backend: str, num_envs: int, options, render_mode=None) -> str:
    """The backend that will run these options: `backend` itself, or for "auto" the fastest that
    can.

    Raises ValueError for an unknown name, or a named backend that cannot run the options.
    """
    if backend not in BACKEND_NAMES:
        raise ValueError(f"backend must be one of {list(BACKEND_NAMES)}, got {backend!r}")
    if backend == "gymnasium":
        return backend
    if backend == "auto":
        for name in AUTO_ORDER:
            if name == "gymnasium":
                return name
            if BACKENDS[name].why_not(num_envs, options, render_mode) is None:
                return name
        return "gymnasium"
    reason = BACKENDS[backend].why_not(num_envs, options, render_mode)
    if reason is not None:
        raise ValueError(
            f"backend={backend!r} cannot run these options: {reason}; use backend='gymnasium' "
            f"(supports every option) or backend='auto' (falls back to it)"
        )
    return backend


def make_backend_vec_env(name: str, num_envs: int, options):
    """Build a non-gymnasium backend's vector env (after choose_backend accepted it)."""
    env = BACKENDS[name].make(num_envs, options)
    env.backend_name = name
    return env
