"""DQN training settings: DQNConfig, the presets (the paper's, the authors' code's, a tuned
one) and the exploration schedules.

Each setting is declared once, as a field with its default and its help in the field's metadata;
`train dqn`'s flags are made from those fields (jaxlander/cli/config_flags.py). No JAX here, so
`train dqn --help` reads the fields and PRESETS before JAX starts.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields, replace

import numpy as np

from jaxlander.agents.dqn_spec import LearnerSpec
from jaxlander.arguments import int_range, positive_int
from jaxlander.env.seeding import MAX_ENVS_PER_SEED

EPSILON_SCHEDULES = ("episode", "step", "linear")


@dataclass(frozen=True, kw_only=True)
class DQNConfig(LearnerSpec):
    """One DQN training setup: the learner's settings (LearnerSpec's fields, first, declared
    there) and the training loop's. The defaults are the tuned preset's ("fast"); see PRESETS
    for the paper's."""

    envs_per_seed: int = field(
        default=8,
        metadata={
            "help": "episodes each seed plays side by side (its sub-envs)",
            "parse": int_range(1, MAX_ENVS_PER_SEED),
            "metavar": "N",
        },
    )
    train_every: int = field(default=2, metadata={"help": "vector env steps between updates"})
    learning_starts: int = field(
        default=5_000, metadata={"help": "env steps per seed before the first gradient step"}
    )
    epsilon_schedule: str = field(
        default="linear",
        metadata={
            "help": "how exploration falls: 'episode' (x epsilon-decay per episode), 'step' (per "
            "env step), 'linear' (over epsilon-steps)",
            "choices": EPSILON_SCHEDULES,
        },
    )
    epsilon_start: float = field(default=1.0, metadata={"help": "the first exploration rate"})
    epsilon_end: float = field(default=0.05, metadata={"help": "the last exploration rate"})
    epsilon_decay: float = field(
        default=0.996,
        metadata={"help": "factor per episode or env step (epsilon schedules 'episode', 'step')"},
    )
    epsilon_steps: int = field(
        default=50_000,
        metadata={"help": "env steps per seed from start to end (epsilon schedule 'linear')"},
    )
    total_steps: int = field(
        default=300_000,
        metadata={
            "help": "stop a seed after this many env steps at most",
            "parse": positive_int,
            "metavar": "N",
        },
    )
    # (--eval-episodes is the final evaluation's, a flag of every `train ALGO`)
    eval_episodes: int = field(
        default=100,
        metadata={
            "help": "greedy episodes per evaluation during training (0: none)",
            "flag": "--train-eval-episodes",
        },
    )
    eval_threshold: float = field(
        default=150.0,
        metadata={
            "help": "the training mean over the last eval-window episodes that triggers "
            "an evaluation"
        },
    )
    eval_window: int = field(
        default=20,
        metadata={"help": "episodes in that trigger mean (the rolling-100 lags the greedy policy)"},
    )
    eval_gap: int = field(
        default=10_000, metadata={"help": "least env steps between two evaluations of a seed"}
    )
    solve_score: float = field(
        default=200.0, metadata={"help": "an evaluation mean at least this solves the seed"}
    )
    stop_on_solve: bool = field(
        default=True,
        metadata={
            "help": "a seed stops once solved, keeping those parameters "
            "(--no-stop-on-solve: it trains to --total-steps)"
        },
    )
    overlap: bool = field(
        default=True,
        metadata={"help": "act with the previous update's parameters while the update runs"},
    )

    def __post_init__(self):
        if self.epsilon_schedule not in EPSILON_SCHEDULES:
            raise ValueError(
                f"epsilon_schedule must be one of {EPSILON_SCHEDULES}, "
                f"got {self.epsilon_schedule!r}"
            )
        for name in ("envs_per_seed", "train_every", "total_steps", "epsilon_steps", "eval_window"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an int >= 1, got {v!r}")
        for name in ("learning_starts", "eval_episodes", "eval_gap"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 0:
                raise ValueError(f"{name} must be an int >= 0, got {v!r}")
        if not (0 <= self.epsilon_end <= self.epsilon_start <= 1):
            raise ValueError(
                f"need 0 <= epsilon_end <= epsilon_start <= 1, got {self.epsilon_end}, "
                f"{self.epsilon_start}"
            )
        super().__post_init__()  # the learner's fields

    @property
    def learner_spec(self) -> LearnerSpec:
        """The learner's settings alone (what make_population compiles for)."""
        return LearnerSpec(**{f.name: getattr(self, f.name) for f in fields(LearnerSpec)})

    def to_dict(self) -> dict:
        d = asdict(self)
        d["hidden"] = list(self.hidden)
        return d


# The paper's description: 8-128-128-4, Adam 1e-3, batch 64, one minibatch per env step,
# epsilon x0.996 per episode to 0.01, gamma 0.99, replay; MSE against the previous
# parameters (no separate target network), no Double DQN, one env.
_PAPER = DQNConfig(
    lr=1e-3,
    batch_size=64,
    grad_steps=1,
    train_every=1,
    envs_per_seed=1,
    loss="mse",
    double=False,
    target_update=0,
    max_grad_norm=0.0,
    buffer_size=1_000_000,
    learning_starts=64,
    epsilon_schedule="episode",
    epsilon_end=0.01,
    epsilon_decay=0.996,
    total_steps=300_000,
)

PRESETS: dict[str, DQNConfig] = {
    "paper": _PAPER,
    # What the authors' code did instead: epsilon decayed per env step, two minibatches of 32.
    "paper-code": replace(_PAPER, batch_size=32, grad_steps=2, epsilon_schedule="step"),
    # Tuned for wall-clock to solve on a 2-core CPU (see the DQN note in results/dqn).
    "fast": DQNConfig(),
}
DEFAULT_PRESET = "fast"
# What each preset is, in words (`train dqn --help`).
PRESET_NOTES = {
    "fast": "tuned to solve quickly on a CPU",
    "paper": "as the paper describes",
    "paper-code": "as the authors' code did",
}


def preset(name: str, **overrides) -> DQNConfig:
    if name not in PRESETS:
        raise ValueError(f"unknown DQN preset {name!r}; known: {sorted(PRESETS)}")
    return replace(PRESETS[name], **overrides)


def epsilon(config: DQNConfig, episodes: np.ndarray, steps: np.ndarray) -> np.ndarray:
    """(S,) exploration rate from each seed's finished episodes and env steps."""
    c = config
    if c.epsilon_schedule == "episode":
        eps = c.epsilon_start * c.epsilon_decay ** episodes.astype(np.float64)
    elif c.epsilon_schedule == "step":
        eps = c.epsilon_start * c.epsilon_decay ** steps.astype(np.float64)
    else:
        frac = np.minimum(steps / c.epsilon_steps, 1.0)
        eps = c.epsilon_start + frac * (c.epsilon_end - c.epsilon_start)
    return np.maximum(eps, c.epsilon_end).astype(np.float32)
