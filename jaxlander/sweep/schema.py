"""Typed settings of one sweep cell, checked against the dataclasses that will consume them.

A cell's settings are a flat dict of dotted keys (`sarsa.alpha`, `env.force`, ...). Each
section (`sarsa`, `dqn`, `env`, ...) is built into a frozen dataclass; `build_dataclass`
rejects unknown keys, wrong types and values the dataclass's own validation refuses, naming
the key and what is allowed. Nothing here trains anything.
"""

from __future__ import annotations

import dataclasses
import inspect
import types
import typing
from dataclasses import dataclass, field
from numbers import Real
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # imported when a condition is built: reading a sweep file imports no env
    from jaxlander.env.options import EnvOptions

KINDS = ("train", "evaluate")
ALGORITHMS = ("sarsa", "dqn", "random", "heuristic")
# Agents that learn nothing: their train cell plays no training episodes and saves no agent file.
FIXED_AGENTS = ("heuristic",)


def _sarsa_config():
    from jaxlander.train.sarsa_trainer import SarsaConfig

    return SarsaConfig


def _sarsa_trainer():
    from jaxlander.train.sarsa_trainer import train_sarsa

    return train_sarsa


def _dqn_config():
    from jaxlander.train.dqn_config import DQNConfig

    return DQNConfig


def _dqn_trainer():
    from jaxlander.train.dqn_trainer import train_dqn

    return train_dqn


def _dqn_presets():
    from jaxlander.train.dqn_config import PRESETS

    return PRESETS


def _random_config():
    return RandomConfig


def _pomdp_policy():
    from jaxlander.agents.belief_agents import pomdp_policy

    return pomdp_policy


def _pomdp_authors_policy():
    from jaxlander.agents.belief_agents import pomdp_authors_policy

    return pomdp_authors_policy


def _filter_policy():
    from jaxlander.agents.belief_agents import filter_policy

    return filter_policy


# The registries: each entry is a function that imports its object when a cell first needs it
# (so reading a sweep file does not import JAX): call the entry to get the object.
# Each section's config class:
ALGORITHM_CONFIGS = {
    "sarsa": _sarsa_config,
    "dqn": _dqn_config,
    "random": _random_config,
    "heuristic": lambda: HeuristicConfig,
}
# The trainers; their keyword-only options (envs_per_seed, ...) are settable in the same
# section as the config fields (sarsa.envs_per_seed = 8), except the ones listed here.
ALGORITHM_TRAINERS = {
    "sarsa": _sarsa_trainer,
    "dqn": _dqn_trainer,
    "random": None,
    "heuristic": None,
}
# The named base configs a section's `preset` key picks from.
ALGORITHM_PRESETS = {"dqn": _dqn_presets}
NOT_TRAINER_OPTIONS = ("progress", "bench_steps", "on_progress")
# Policies an `evaluate` cell can wrap a trained agent in, called as
# fn(agent, env_settings: EnvSettings) -> agent. "greedy" is the agent itself.
POLICIES = {
    "greedy": None,
    "pomdp": _pomdp_policy,  # the paper's POMDP agent (Sarsa)
    "pomdp-authors": _pomdp_authors_policy,  # the authors' 10 hypotheses
    "filter": _filter_policy,  # Kalman-filtered belief (Sarsa, DQN)
}


class SettingsError(ValueError):
    """A bad key, type or value; the message names the key and what is allowed."""


@dataclass(frozen=True, kw_only=True)
class EnvSettings:
    """An env condition, as make_env keyword arguments (see jaxlander.env.make)."""

    noise: float = 0.0  # sd of Gaussian noise on the observed x
    failure: float = 0.0  # probability per step that the executed action is no-op
    force: str = "none"  # a regime of jaxlander.env.forces.FORCE_REGIMES, or "none"
    wind: float = 0.0  # gymnasium's wind_power; 0 = no wind
    # A condition drawn per episode instead of noise/failure/force (jaxlander.env.mixture): the
    # tables {weight, noise, failure, force}, held in their canonical spelling. Left out of the
    # cell hash while empty, so the cells stored before it existed keep theirs.
    mixture: tuple[dict, ...] = field(default=(), metadata={"omit_default": True})

    def __post_init__(self):
        from jaxlander.env.forces import FORCE_REGIMES
        from jaxlander.env.mixture import ConditionMixture

        if self.mixture:
            object.__setattr__(
                self, "mixture", tuple(ConditionMixture.build(list(self.mixture)).to_list())
            )

        if self.force != "none" and self.force not in FORCE_REGIMES:
            raise ValueError(
                f"force must be 'none' or one of {sorted(FORCE_REGIMES)}, got {self.force!r}"
            )
        if self.wind < 0:
            raise ValueError(f"wind must be >= 0 (gymnasium's wind_power), got {self.wind!r}")
        from jaxlander.env.options import EnvOptions

        # built once: it refuses what EnvOptions refuses, naming it (not a field: not hashed)
        object.__setattr__(self, "_options", EnvOptions.build(**self.make_env_kwargs()))

    def options(self) -> EnvOptions:
        """The condition as the env object every trainer, evaluation and env takes."""
        return self._options

    def make_env_kwargs(self) -> dict:
        kwargs = {
            "noise": self.noise,
            "failure": self.failure,
            "force": None if self.force == "none" else self.force,
        }
        if self.wind > 0:
            kwargs.update(enable_wind=True, wind_power=self.wind)
        if self.mixture:
            kwargs["mixture"] = list(self.mixture)
        return kwargs

    @property
    def clean(self) -> bool:
        return self == EnvSettings()


@dataclass(frozen=True, kw_only=True)
class EvalSettings:
    """The evaluation protocol: greedy, `episodes` held-out episodes per seed."""

    episodes: int = 100  # greedy evaluation episodes per seed (held-out env seeds)
    num_envs: int = 20  # sub-envs the evaluation episodes are spread over

    def __post_init__(self):
        if self.episodes < 1 or self.num_envs < 1:
            raise ValueError(
                f"episodes and num_envs must be >= 1, got {self.episodes}, {self.num_envs}"
            )


@dataclass(frozen=True, kw_only=True)
class AgentSettings:
    """How an `evaluate` cell acts with the trained agent."""

    policy: str = "greedy"  # one of POLICIES

    def __post_init__(self):
        if self.policy not in POLICIES:
            raise ValueError(f"policy must be one of {sorted(POLICIES)}, got {self.policy!r}")
        if POLICIES[self.policy] is not None:
            try:
                POLICIES[self.policy]()
            except (ModuleNotFoundError, AttributeError) as exc:
                raise ValueError(
                    f"policy {self.policy!r} needs {exc.name or 'a module'}, which is not "
                    f"available ({exc})"
                ) from None


@dataclass(frozen=True, kw_only=True)
class RandomConfig:
    """The uniform random agent: `episodes` episodes of play make its 'training' curve."""

    episodes: int = 100  # episodes played per seed for the curve
    num_envs: int = 4  # sub-envs per seed

    def __post_init__(self):
        if self.episodes < 1 or self.num_envs < 1:
            raise ValueError(
                f"episodes and num_envs must be >= 1, got {self.episodes}, {self.num_envs}"
            )


@dataclass(frozen=True, kw_only=True)
class HeuristicConfig:
    """gymnasium's hand-written controller (env/heuristic.py): a reference row with no settings."""


SECTIONS = {
    "env": EnvSettings,
    "trained_in": EnvSettings,
    "eval": EvalSettings,
    "agent": AgentSettings,
}


def algorithm_config_class(algorithm: str):
    try:
        return ALGORITHM_CONFIGS[algorithm]()
    except ModuleNotFoundError as exc:
        raise SettingsError(
            f"algorithm {algorithm!r} needs {exc.name}, which is not available ({exc})"
        ) from exc


def trainer_options(algorithm: str) -> dict[str, tuple[object, object]]:
    """{option: (type, default)} of the trainer's keyword-only parameters."""
    entry = ALGORITHM_TRAINERS[algorithm]
    if entry is None:
        return {}
    fn = entry()
    hints = typing.get_type_hints(fn)
    return {
        name: (hints.get(name, object), p.default)
        for name, p in inspect.signature(fn).parameters.items()
        if p.kind is p.KEYWORD_ONLY and name not in NOT_TRAINER_OPTIONS
    }


def build_algorithm_config(algorithm: str, values: dict):
    """(config, trainer options) of an algorithm section; `preset` picks a base config from
    the config module's PRESETS; keys that are trainer options go to the trainer."""
    cls = algorithm_config_class(algorithm)
    values = dict(values)
    fields = {f.name for f in dataclasses.fields(cls) if f.init}
    options = {}
    for name, (tp, default) in trainer_options(algorithm).items():
        if name in fields:
            continue
        options[name] = (
            check_type(values.pop(name), tp, f"{algorithm}.{name}") if name in values else default
        )
    base = None
    if "preset" in values:
        presets = ALGORITHM_PRESETS[algorithm]() if algorithm in ALGORITHM_PRESETS else None
        name = values.pop("preset")
        if not presets:
            raise SettingsError(f"{algorithm}.preset: {algorithm} has no presets")
        if name not in presets:
            raise SettingsError(
                f"{algorithm}.preset must be one of {sorted(presets)}, got {name!r}"
            )
        base = presets[name]
    try:
        return build_dataclass(cls, values, algorithm, base=base), options
    except SettingsError as exc:
        if options and "unknown key" in str(exc):
            raise SettingsError(f"{exc}; trainer options: {', '.join(sorted(options))}") from exc
        raise


def _type_name(tp) -> str:
    return getattr(tp, "__name__", None) or str(tp).replace("typing.", "")


def check_type(value, tp, key: str):
    """`value` as type `tp` (lists -> tuples, ints -> floats), or SettingsError naming `key`."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        for arg in args:
            if arg is type(None):
                continue
            try:
                return check_type(value, arg, key)
            except SettingsError:
                pass
        raise SettingsError(
            f"{key} must be {' or '.join(_type_name(a) for a in args if a is not type(None))}, got "
            f"{value!r}"
        )
    if origin is typing.Literal:
        if value not in args:
            raise SettingsError(f"{key} must be one of {list(args)}, got {value!r}")
        return value
    if origin is tuple:
        if not isinstance(value, (list, tuple)):
            raise SettingsError(f"{key} must be an array, got {value!r}")
        if len(args) == 2 and args[1] is Ellipsis:
            return tuple(check_type(v, args[0], f"{key}[{i}]") for i, v in enumerate(value))
        if args and len(args) != len(value):
            raise SettingsError(f"{key} must be an array of {len(args)} items, got {value!r}")
        return (
            tuple(check_type(v, a, f"{key}[{i}]") for i, (v, a) in enumerate(zip(value, args)))
            if args
            else tuple(value)
        )
    if tp is bool:
        if not isinstance(value, bool):
            raise SettingsError(f"{key} must be true or false, got {value!r}")
        return value
    if tp is int:
        if isinstance(value, bool) or not isinstance(value, int):
            raise SettingsError(f"{key} must be an integer, got {value!r}")
        return value
    if tp is float:
        if isinstance(value, bool) or not isinstance(value, Real):
            raise SettingsError(f"{key} must be a number, got {value!r}")
        return float(value)
    if tp is str:
        if not isinstance(value, str):
            raise SettingsError(f"{key} must be a string, got {value!r}")
        return value
    if isinstance(tp, type) and not isinstance(value, tp):
        raise SettingsError(f"{key} must be {_type_name(tp)}, got {value!r}")
    return value


def build_dataclass(cls, values: dict, section: str, base=None):
    """cls(**values) (or `base` with values replaced) after checking every key is a field of
    the right type."""
    fields = {f.name: f for f in dataclasses.fields(cls) if f.init}
    hints = typing.get_type_hints(cls)
    kwargs = {}
    for name, value in values.items():
        key = f"{section}.{name}"
        if name not in fields:
            raise SettingsError(
                f"unknown key {key!r}; {section} takes: {', '.join(sorted(fields))}"
            )
        kwargs[name] = check_type(value, hints[name], key)
    try:
        return dataclasses.replace(base, **kwargs) if base is not None else cls(**kwargs)
    except (ValueError, TypeError) as exc:
        raise SettingsError(f"{section}: {exc}") from exc


def config_dict(obj) -> dict:
    """A built config as JSON-friendly data (tuples -> lists), for hashing and cell.json. A field
    declared with metadata {"omit_default": True} is left out while it holds its default."""

    def plain(v):
        if isinstance(v, (tuple, list)):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {str(k): plain(x) for k, x in v.items()}
        if v is None or isinstance(v, (bool, int, float, str)):
            return v
        return str(v)

    return {
        f.name: plain(getattr(obj, f.name))
        for f in dataclasses.fields(obj)
        if f.init and not (f.metadata.get("omit_default") and getattr(obj, f.name) == f.default)
    }
