"""What every trainer returns: one SeedRun per population member, plus run-wide figures."""

from __future__ import annotations

from dataclasses import dataclass, field

from jaxlander.env.rollout import Episodes


@dataclass(frozen=True)
class SeedRun:
    """One population member's outcome."""

    seed: int
    agent: object  # has .kind, .act(obs), .arrays(), .meta() (see agent_io.save_agent_object)
    episodes: Episodes  # its training episodes, in the order they ended
    evaluations: tuple[
        dict, ...
    ] = ()  # greedy evaluations during training (EvalResult.as_dict + step info)


@dataclass(frozen=True)
class TrainResult:
    algorithm: str  # "sarsa" | "dqn"
    config: dict  # the resolved config, JSON-friendly
    env_options: dict  # EnvOptions.describe() of the training env
    runs: tuple[SeedRun, ...]
    wall_time_s: float
    env_steps: int  # real transitions over the whole population
    backend: str = "gymnasium"
    extra: dict = field(default_factory=dict)  # algorithm-specific figures (steps/s, ...)

    @property
    def seeds(self) -> tuple[int, ...]:
        return tuple(r.seed for r in self.runs)
