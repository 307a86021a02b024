"""Tabular Sarsa's settings, SarsaConfig: each declared once, with its default (the paper's) and
its help (the flag of `train sarsa`, jaxlander/cli/config_flags.py) in the field's metadata.

The jitted step (sarsa_learner.py) closes over a SarsaConfig; the trainer (train/sarsa_trainer.py)
takes one, with its own keyword options beside it (envs_per_seed, ...: not fields, so the sweep's
cell hashes keep them apart). No JAX here: `train sarsa --help` reads these fields before JAX
starts.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from jaxlander.agents.discretize import SCHEMES, get_scheme
from jaxlander.arguments import float_range, json_object, positive_int

# (episode boundaries, epsilon values): epsilon = values[number of boundaries <= episodes done]
EPSILON_SCHEDULES = {
    "paper": ((100, 500, 2500, 7500), (0.5, 0.2, 0.1, 0.01, 0.0)),
    "code": ((200, 2000, 5000, 7500), (0.5, 0.1, 0.05, 0.01, 0.0)),
}

# The trainer's envs_per_seed default (a keyword option of train_sarsa, not a field; why 16:
# train/sarsa_trainer.py).
DEFAULT_ENVS_PER_SEED = 16


@dataclass(frozen=True, kw_only=True)
class SarsaConfig:
    """Tabular Sarsa settings (defaults: the paper's). The field order is the one config.json
    has always had."""

    episodes: int = field(
        default=10_000,
        metadata={
            "help": "training episodes per seed (a seed stops learning after them)",
            "parse": positive_int,
            "metavar": "N",
        },
    )
    alpha: float = field(
        default=0.3,
        metadata={
            "help": "learning rate (constant step size), in (0, 1]",
            "parse": float_range(0.0, 1.0, low_open=True, what="a step size"),
        },
    )
    gamma: float = field(
        default=0.95,
        metadata={
            "help": "discount factor, in [0, 1]",
            "parse": float_range(0.0, 1.0, what="a discount"),
        },
    )
    epsilon_schedule: str = field(
        default="paper",
        metadata={
            "help": "how exploration falls over the episodes: 'paper' (as the paper describes) "
            "or 'code' (as the authors' code did)",
            "choices": tuple(EPSILON_SCHEDULES),
        },
    )
    # a name in discretize.SCHEMES, or (sweeps) a dict for discretize.scheme_from_dict
    scheme: str | dict = field(
        default="5x4y",
        metadata={
            "help": "how the state is discretised: the paper's aXbY schemes cut x into a bins and "
            "y into b; 'naive' is its 10-equal-steps baseline",
            "choices": tuple(SCHEMES),
        },
    )
    extra: dict = field(
        default_factory=dict,
        metadata={
            "help": "free-form labels carried into the outputs (config.json), a JSON object",
            "parse": json_object,
            "metavar": "JSON",
        },
    )

    def __post_init__(self):
        get_scheme(self.scheme)  # raises for an unknown scheme
        name = type(self).__name__
        episodes = self.episodes
        if not isinstance(episodes, int) or isinstance(episodes, bool) or episodes < 1:
            raise ValueError(f"{name}.episodes must be an int >= 1, got {episodes!r}")
        if not 0 < self.alpha <= 1:
            raise ValueError(f"{name}.alpha must be in (0, 1], got {self.alpha!r}")
        if not 0 <= self.gamma <= 1:
            raise ValueError(f"{name}.gamma must be in [0, 1], got {self.gamma!r}")
        if self.epsilon_schedule not in EPSILON_SCHEDULES:
            raise ValueError(
                f"{name}.epsilon_schedule must be one of {sorted(EPSILON_SCHEDULES)}, "
                f"got {self.epsilon_schedule!r}"
            )

    @property
    def scheme_obj(self):
        """The discretize.Scheme the name (or dict) stands for."""
        return get_scheme(self.scheme)

    def as_dict(self) -> dict:
        d = asdict(self)
        d["scheme"] = self.scheme_obj.describe()
        return d
