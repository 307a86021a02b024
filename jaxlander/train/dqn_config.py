"""DQN training settings: DQNConfig, the presets (the paper's, the authors' code's, a tuned
one) and the exploration schedules."""

from __future__ import annotations

from dataclasses import asdict, dataclass, fields, replace

import numpy as np

from jaxlander.agents.dqn_learner import LearnerSpec

EPSILON_SCHEDULES = ("episode", "step", "linear")


@dataclass(frozen=True, kw_only=True)
class DQNConfig(LearnerSpec):
    """One DQN training setup: the learner's settings (LearnerSpec's fields, first, declared
    there) and the training loop's. See PRESETS for the paper's and the tuned values.

    The defaults are the tuned preset's ("fast"); three of them differ from a bare LearnerSpec's,
    so they are given again here: batch_size 128 (LearnerSpec: 64), grad_steps 4 (1),
    max_grad_norm 10.0 (0.0)."""

    batch_size: int = 128  # the tuned default (see the class docstring)
    grad_steps: int = 4  # the tuned default
    max_grad_norm: float = 10.0  # the tuned default
    envs_per_seed: int = 8  # sub-envs per seed
    train_every: int = 2  # vector steps between update calls
    learning_starts: int = 5_000  # env steps per seed before the first gradient step
    # "episode" (x decay per episode), "step" (per env step), "linear"
    epsilon_schedule: str = "linear"
    epsilon_start: float = 1.0
    epsilon_end: float = 0.05
    epsilon_decay: float = 0.996  # factor per episode / env step ("episode", "step")
    epsilon_steps: int = 50_000  # env steps per seed from start to end ("linear")
    total_steps: int = 300_000  # env steps per seed
    eval_episodes: int = 100  # greedy episodes per evaluation during training (0 = none)
    # the training mean over the last `eval_window` episodes that triggers an evaluation
    eval_threshold: float = 150.0
    eval_window: int = 20  # episodes in that trigger mean (the rolling-100 lags the greedy policy)
    eval_gap: int = 10_000  # least env steps between two evaluations of a seed
    solve_score: float = 200.0  # an evaluation mean at least this solves the seed
    stop_on_solve: bool = True  # a seed stops (and keeps those parameters) once solved
    overlap: bool = True  # act with the previous update's parameters (update runs meanwhile)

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
