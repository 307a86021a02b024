"""jaxlander: RL agents on gymnasium's LunarLander under the uncertainties of Gadgil, Xin, Xu
(2020).

The public API, imported on first use so that `import jaxlander` (and every command's --help)
stays fast: make_env, make_vec_env, EnvOptions, ConditionMixture, FORCE_REGIMES, ForceSpec,
load_agent, save_agent_object, evaluate, EvalResult.

Layout (imports point down this list; the shared top-level modules lander, io, provenance,
stats and arguments (the command-line vocabulary) import nothing of jaxlander's):
  cli/        python -m jaxlander SUBCOMMAND
  sweep/      python -m jaxlander.sweep          bench/   python -m jaxlander.bench
  analysis/   outputs, plots, robustness, render
  train/      the env loop around a learner: trainers, presets, evaluation, checkpoints
  agents/     pure learners over arrays          env/     LunarLander + the paper's uncertainties
"""

from __future__ import annotations

import importlib

_API = {
    "make_env": "jaxlander.env.make",
    "make_vec_env": "jaxlander.env.make",
    "EnvOptions": "jaxlander.env.options",
    "ConditionMixture": "jaxlander.env.mixture",
    "FORCE_REGIMES": "jaxlander.env.forces",
    "ForceSpec": "jaxlander.env.forces",
    "load_agent": "jaxlander.agents.saved",
    "save_agent_object": "jaxlander.agents.saved",
    "evaluate": "jaxlander.train.eval_protocol",
    "EvalResult": "jaxlander.train.eval_protocol",
}
__all__ = sorted(_API)


def __getattr__(name: str):
    if name not in _API:
        raise AttributeError(f"module 'jaxlander' has no attribute {name!r}")
    value = getattr(importlib.import_module(_API[name]), name)
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__():
    return sorted(list(globals()) + __all__)
