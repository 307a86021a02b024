"""The DQN learner's static settings, LearnerSpec: each declared once, with its default and its
help (the flag of `train dqn`, jaxlander/cli/config_flags.py) in the field's metadata.

No JAX here: `train dqn --help` reads these fields, and the presets (train/dqn_config.py) are
built from them, before JAX starts. The learner itself is dqn_learner.py.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from jaxlander.arguments import parse_hidden

LOSSES = ("huber", "mse")


def check_hidden(hidden) -> tuple[int, ...]:
    """Hidden layer widths as a tuple of ints >= 1, or ValueError."""
    try:
        sizes = tuple(int(h) for h in hidden)
    except (TypeError, ValueError):
        sizes = ()
    if not sizes or any(h < 1 for h in sizes) or len(sizes) != len(tuple(hidden)):
        raise ValueError(
            f"hidden must be a non-empty sequence of ints >= 1 (e.g. (128, 128)), got {hidden!r}"
        )
    return sizes


@dataclass(frozen=True, kw_only=True)
class LearnerSpec:
    """Static learner settings (a change recompiles). The defaults are the tuned preset's
    ("fast", train/dqn_config.PRESETS, which also holds the paper's); the learner is built from a
    DQNConfig's `learner_spec`."""

    hidden: tuple[int, ...] = field(
        default=(128, 128),
        metadata={
            "help": "hidden layer widths: '128' means two layers of 128, '64,32' one of 64 then "
            "one of 32 (the paper compares 64, 128 and 256)",
            "parse": parse_hidden,
            "metavar": "WIDTHS",
        },
    )
    lr: float = field(default=1e-3, metadata={"help": "Adam step size"})
    gamma: float = field(default=0.99, metadata={"help": "discount factor, in [0, 1]"})
    loss: str = field(
        default="huber",
        metadata={"help": "TD loss: 'huber' (delta 1) or 'mse'", "choices": LOSSES},
    )
    double: bool = field(
        default=True,
        metadata={
            "help": "Double DQN: the online network picks the next action, the target "
            "network values it"
        },
    )
    target_update: int = field(
        default=250,
        metadata={
            "help": "gradient steps between hard target-network copies; 0: no target network"
        },
    )
    batch_size: int = field(default=128, metadata={"help": "minibatch size per gradient step"})
    grad_steps: int = field(
        default=4, metadata={"help": "gradient steps per update call (one lax.scan)"}
    )
    max_grad_norm: float = field(
        default=10.0, metadata={"help": "global-norm gradient clipping; 0: off"}
    )
    buffer_size: int = field(default=100_000, metadata={"help": "replay capacity per seed"})

    def __post_init__(self):
        object.__setattr__(self, "hidden", check_hidden(self.hidden))
        if self.loss not in LOSSES:
            raise ValueError(f"loss must be one of {LOSSES}, got {self.loss!r}")
        for name in ("batch_size", "grad_steps", "buffer_size"):
            v = getattr(self, name)
            if not isinstance(v, int) or v < 1:
                raise ValueError(f"{name} must be an int >= 1, got {v!r}")
        if not isinstance(self.target_update, int) or self.target_update < 0:
            raise ValueError(
                f"target_update must be an int >= 0 (0 = no target network), "
                f"got {self.target_update!r}"
            )
        if not 0.0 <= self.gamma <= 1.0:
            raise ValueError(f"gamma must be in [0, 1], got {self.gamma!r}")
        if not self.lr > 0:
            raise ValueError(f"lr must be > 0, got {self.lr!r}")
