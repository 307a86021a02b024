"""Cells: one resolved sweep point, a population over seeds, named by a hash of its settings.

Two kinds:
  train     train `algorithm` in `env`, then greedy-evaluate each seed's agent in `env`.
  evaluate  take the agents of the train cell "same algorithm and config, trained in
            `trained_in`" (its `source`, run first) and evaluate them in `env`, optionally
            through a policy wrapper (`agent.policy`, e.g. the POMDP agent of issue 5).
The hash covers everything that changes the numbers (kind, algorithm, the full resolved
config with defaults, env, evaluation protocol, policy, source, seeds) and nothing that does
not (the label). It does not cover the code: after changing a trainer, use --rerun.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field

from jaxlander.sweep.cost_model import cost_figures
from jaxlander.sweep.schema import (
    ALGORITHMS,
    FIXED_AGENTS,
    KINDS,
    SECTIONS,
    AgentSettings,
    EnvSettings,
    EvalSettings,
    SettingsError,
    build_algorithm_config,
    build_dataclass,
    config_dict,
)

HASH_VERSION = 1
TOP_KEYS = {
    "kind": KINDS,
    "algorithm": ALGORITHMS,
    "label": "any string",
    "seeds": "an array of seeds",
}


@dataclass(frozen=True)
class CellSpec:
    kind: str
    algorithm: str
    label: str
    settings: dict  # canonical resolved settings (what the hash covers, less the seeds)
    seeds: tuple[int, ...]
    hash: str
    # grid axis -> value label, for tables; <axis>_id -> its stable id where the file gives one
    point: dict = field(default_factory=dict)
    source: "CellSpec | None" = None  # the train cell an evaluate cell reads agents from

    @property
    def cost(self) -> float:
        """A rough relative cost, to start the longest cells first and to estimate the ETA."""
        return sum(self._cost_parts())

    @property
    def eval_cost(self) -> float:
        """The part of `cost` that is the final greedy evaluation."""
        return self._cost_parts()[1]

    def _cost_parts(self) -> tuple[float, float]:
        # a trainer's options (Sarsa's envs_per_seed) change the cost as much as its config
        config = {**self.settings.get("train_options", {}), **self.settings["config"]}
        return cost_parts(
            self.kind,
            self.algorithm,
            config,
            self.settings["eval"]["episodes"],
            len(self.seeds),
            env=self.settings.get("env"),
        )


# The cost model: cost units per seed of each part of a cell (a Sarsa training episode, a random
# agent's episode, a greedy evaluation episode, a DQN env step), chosen so that one unit takes
# about the same time in every kind of cell, and how much a random force and a Sarsa table's envs
# per seed change them. Its figures are data, measured from the committed cells
# (sweeps/cost_model.json, cost_model.py); the ETA (eta.py) calibrates units to seconds per kind
# as cells finish.


def _force_step_factor(force: str) -> float:
    """A pushed lander stays awake in Box2D (each step costs more), and medium and large forces
    make the greedy and learning episodes longer (more steps)."""
    if force == "none":
        return 1.0
    figures = cost_figures()
    return figures.force_step_factor * figures.force_regime_factor.get(force, 1.0)


def env_step_factor(env: dict | None) -> float:
    """How much dearer an env step of a cell is in `env` than in the clean env (under a mixture,
    the mean over its components' forces, by weight: a guess until mixture cells are timed)."""
    env = env or {}
    if env.get("mixture"):
        comps = env["mixture"]
        total = sum(c["weight"] for c in comps)
        return (
            sum(
                c["weight"] * sum(map(_force_step_factor, c["force"])) / len(c["force"])
                for c in comps
            )
            / total
        )
    return _force_step_factor(env.get("force", "none"))


def dqn_step_units(config: dict, step_factor: float = 1.0) -> float:
    """Cost units of one DQN env step per seed under `config` (DQNConfig's defaults: fast): the
    step itself, its share of one act call per vector step, and its share of one update call
    every train_every vector steps (a fixed dispatch cost plus one unit per gradient step of 64
    samples)."""
    u = cost_figures().dqn_step_units
    envs, every = config.get("envs_per_seed", 8), config.get("train_every", 2)
    grad = config.get("grad_steps", 4) * config.get("batch_size", 128) / 64
    update = (u["update_call"] + u["grad_step_64"] * grad) / (envs * every)
    return u["env_step"] * step_factor + u["act_call"] / envs + update


def sarsa_env_share(envs_per_seed: int) -> float:
    """Cost of a Sarsa episode with `envs_per_seed` envs per seed, relative to 16 envs: a vector
    step has a fixed cost (one jitted update call and the Python around it) that the envs of a
    seed share."""
    shared = cost_figures().sarsa_shared_at_16
    return 1.0 - shared + shared * 16 / envs_per_seed


def cost_parts(
    kind: str,
    algorithm: str,
    config: dict,
    eval_episodes: int,
    n_seeds: int,
    env: dict | None = None,
) -> tuple[float, float]:
    """(training, final evaluation) cost units of a cell."""
    units, f = 0.0, env_step_factor(env)
    units_of = cost_figures().cost_units
    if kind == "train":
        if algorithm == "dqn":
            units = dqn_step_units(config, f) * config.get("total_steps", 100_000)
        elif algorithm in FIXED_AGENTS:
            units = 0.0  # nothing to train: the cell is its evaluation
        else:
            units = units_of[f"{algorithm}_episode"] * config.get("episodes", 100) * f
            if algorithm == "sarsa":
                units *= sarsa_env_share(config.get("envs_per_seed", 16))
    return n_seeds * units, n_seeds * units_of["eval_episode"] * eval_episodes * f


def cell_cost(*cell, **env) -> float:
    """A cell's whole cost in units: the sum of cost_parts (which takes the same arguments)."""
    return sum(cost_parts(*cell, **env))


def _hashed(settings: dict) -> dict:
    """The settings as hashed: a trainer's `backend` only when it can change the numbers (the
    bit-identical backends change speed only, so cells run on any of them are shared)."""
    from jaxlander.env.backends import BITWISE_BACKENDS

    options = settings.get("train_options", {})
    if options.get("backend", "auto") in BITWISE_BACKENDS:
        options = {k: v for k, v in options.items() if k != "backend"}
    return {**settings, "train_options": options} if "train_options" in settings else settings


def cell_hash(settings: dict, seeds) -> str:
    blob = json.dumps(
        {"v": HASH_VERSION, "settings": _hashed(settings), "seeds": list(seeds)},
        sort_keys=True,
        separators=(",", ":"),
    )
    return hashlib.sha256(blob.encode("utf-8")).hexdigest()[:16]


def split_sections(flat: dict) -> tuple[dict, dict[str, dict]]:
    top, sections = {}, {}
    for key, value in flat.items():
        head, _, rest = key.partition(".")
        if not rest:
            top[key] = value
        else:
            sections.setdefault(head, {})[rest] = value
    return top, sections


def _check_top(top: dict) -> None:
    for key, value in top.items():
        if key not in TOP_KEYS:
            allowed = ", ".join(list(TOP_KEYS) + [f"{s}.*" for s in (*SECTIONS, *ALGORITHMS)])
            raise SettingsError(f"unknown key {key!r}; allowed: {allowed}")
        choices = TOP_KEYS[key]
        if key == "seeds":
            _check_seeds(value)
            continue
        if not isinstance(value, str):
            raise SettingsError(f"{key} must be a string, got {value!r}")
        if isinstance(choices, tuple) and value not in choices:
            raise SettingsError(f"{key} must be one of {list(choices)}, got {value!r}")


def _check_seeds(value) -> None:
    ok = (
        isinstance(value, (list, tuple))
        and value
        and all(isinstance(s, int) and not isinstance(s, bool) and s >= 0 for s in value)
    )
    if not ok or len(set(value)) != len(value):
        raise SettingsError(
            f"seeds must be a non-empty array of distinct integers >= 0, got {value!r}"
        )


def build_config(algorithm: str, values: dict):
    return build_algorithm_config(algorithm, values)


def _check_sections(sections: dict[str, dict]) -> None:
    for name in sections:
        if name not in SECTIONS and name not in ALGORITHMS:
            raise SettingsError(
                f"unknown section {name!r} (key {name}.{next(iter(sections[name]))}); sections: "
                f"{', '.join([*SECTIONS, *ALGORITHMS])}"
            )


def _algorithm_config(top: dict, sections: dict[str, dict]) -> tuple[str, object, dict]:
    """(algorithm, its config, its trainer options); the other algorithms' sections are checked
    too (a typo in their budgets)."""
    if "algorithm" not in top:
        raise SettingsError(f"missing key 'algorithm'; one of {list(ALGORITHMS)}")
    algorithm = top["algorithm"]
    config, options = build_config(algorithm, sections.get(algorithm, {}))
    for other in ALGORITHMS:  # catch typos in the other algorithms' budgets too
        if other != algorithm and other in sections:
            try:
                build_config(other, sections[other])
            except SettingsError as exc:
                if "not available" not in str(exc):
                    raise
    return algorithm, config, options


def _check_train_cell(sections: dict[str, dict], agent: AgentSettings) -> None:
    if "trained_in" in sections:
        raise SettingsError("trained_in.* is for kind = 'evaluate' (a train cell trains in env.*)")
    if agent.policy != "greedy":
        raise SettingsError(
            f"agent.policy {agent.policy!r} is for kind = 'evaluate'; train cells evaluate greedily"
        )


def _source_cell(flat: dict, sections: dict[str, dict], seeds: tuple) -> CellSpec:
    """The train cell an evaluate cell reads its agents from: its settings, trained in
    `trained_in`."""
    src_flat = {
        k: v
        for k, v in flat.items()
        if not k.startswith(("env.", "trained_in.", "agent.")) and k not in ("kind", "label")
    }
    src_flat.update({f"env.{k}": v for k, v in sections.get("trained_in", {}).items()})
    return resolve_cell(src_flat, seeds)


def resolve_cell(flat: dict, seeds, point: dict | None = None) -> CellSpec:
    """Validate a flat settings dict by building every config object; SettingsError if bad."""
    top, sections = split_sections(flat)
    _check_top(top)
    _check_sections(sections)
    kind = top.get("kind", "train")
    algorithm, config, options = _algorithm_config(top, sections)
    if algorithm in FIXED_AGENTS and kind != "train":
        raise SettingsError(
            f"algorithm {algorithm!r} learns nothing and saves no agent: use kind = 'train' "
            "(it is evaluated in env.*)"
        )
    env = build_dataclass(EnvSettings, sections.get("env", {}), "env")
    evals = build_dataclass(EvalSettings, sections.get("eval", {}), "eval")
    agent = build_dataclass(AgentSettings, sections.get("agent", {}), "agent")
    trained_in = build_dataclass(EnvSettings, sections.get("trained_in", {}), "trained_in")
    # A row that names its seeds keeps them (a population chosen on others is reported on these)
    seeds = tuple(top.get("seeds", seeds))
    settings = {
        "kind": kind,
        "algorithm": algorithm,
        "config": config_dict(config),
        "train_options": options,
        "env": config_dict(env),
        "eval": config_dict(evals),
    }
    source = None
    if kind == "train":
        _check_train_cell(sections, agent)
    else:
        source = _source_cell(flat, sections, seeds)
        settings.update(agent=config_dict(agent), source=source.hash)
    label = top.get("label") or default_label(kind, algorithm, env, trained_in, agent)
    return CellSpec(
        kind=kind,
        algorithm=algorithm,
        label=label,
        settings=settings,
        seeds=seeds,
        hash=cell_hash(settings, seeds),
        point=dict(point or {}),
        source=source,
    )


def env_label(env: EnvSettings) -> str:
    parts = []
    if env.noise:
        parts.append(f"noise {env.noise:g}")
    if env.failure:
        parts.append(f"failure {env.failure:g}")
    if env.force != "none":
        parts.append(env.force)
    if env.wind:
        parts.append(f"wind {env.wind:g}")
    if env.mixture:
        from jaxlander.env.mixture import ConditionMixture

        parts.append(ConditionMixture.build(list(env.mixture)).describe())
    return " + ".join(parts) or "clean"


def default_label(kind, algorithm, env, trained_in, agent) -> str:
    if kind == "train":
        return f"{algorithm} trained+evaluated {env_label(env)}"
    policy = "" if agent.policy == "greedy" else f" ({agent.policy})"
    return f"{algorithm}{policy} trained {env_label(trained_in)}, evaluated {env_label(env)}"


def env_settings(settings: dict, key: str = "env") -> EnvSettings:
    return EnvSettings(**settings[key])
