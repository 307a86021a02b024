"""EnvOptions: the uncertainty settings of one env (noise, failure, force or a mixture of them,
gymnasium kwargs), validated."""

from __future__ import annotations

from dataclasses import dataclass, field
from numbers import Real
from typing import Any

import numpy as np

from jaxlander.env.forces import ForceSpec, resolve_force
from jaxlander.env.mixture import ConditionMixture
from jaxlander.lander import OBS_DIM


def _is_number(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool)


def _noise_vector(noise) -> tuple[float, ...]:
    if _is_number(noise):
        sd = (float(noise),) + (0.0,) * (OBS_DIM - 1)
    else:
        try:
            sd = tuple(noise)
        except TypeError:
            sd = None
        if sd is None or len(sd) != OBS_DIM or not all(_is_number(s) for s in sd):
            raise ValueError(
                f"noise must be a number (sd on x) or a sequence of {OBS_DIM} numbers "
                f"(sd per observation dimension), got {noise!r}"
            )
        sd = tuple(float(s) for s in sd)
    if any(not np.isfinite(s) or s < 0 for s in sd):
        raise ValueError(f"noise must be finite and >= 0 (a standard deviation), got {noise!r}")
    return sd


@dataclass(frozen=True, kw_only=True)
class EnvOptions:
    """The uncertainty settings of one env, validated."""

    noise: tuple[float, ...] = (0.0,) * OBS_DIM  # sd per observation dimension
    failure: float = 0.0  # probability the executed action is no-op
    force: ForceSpec | None = None  # random force before each physics step
    mixture: ConditionMixture | None = (
        None  # a condition drawn per episode instead of the three above
    )
    gym_kwargs: dict[str, Any] = field(default_factory=dict)  # passed to gym.make

    @classmethod
    def build(
        cls, *, noise=0.0, failure=0.0, force=None, mixture=None, **gym_kwargs
    ) -> "EnvOptions":
        if not _is_number(failure) or not 0.0 <= failure <= 1.0:
            raise ValueError(f"failure must be a probability in [0, 1], got {failure!r}")
        options = cls(
            noise=_noise_vector(noise),
            failure=float(failure),
            force=resolve_force(force),
            mixture=None if mixture is None else ConditionMixture.build(mixture),
            gym_kwargs=dict(gym_kwargs),
        )
        if options.mixture is not None and (
            options.noisy or options.failure > 0 or options.force is not None
        ):
            given = {
                "noise": options.noisy,
                "failure": options.failure > 0,
                "force": options.force is not None,
            }
            fixed = ", ".join(
                f"{k}={v!r}"
                for k, v in (("noise", noise), ("failure", failure), ("force", force))
                if given[k]
            )
            raise ValueError(
                f"a mixture draws noise, failure and force per episode: give them inside the "
                f"mixture, not also as fixed options (got {fixed})"
            )
        return options

    @classmethod
    def of(cls, options: "EnvOptions | None" = None, **condition) -> "EnvOptions":
        """`options` as they are, or built from the condition's keywords: one of the two."""
        if options is None:
            return cls.build(**condition)
        if not isinstance(options, cls):
            raise TypeError(f"options must be an EnvOptions, got {type(options).__name__}")
        if condition:
            raise ValueError(
                f"give the condition as options or as keywords, not both (got {sorted(condition)})"
            )
        return options

    @property
    def noisy(self) -> bool:
        return any(s > 0 for s in self.noise)

    @property
    def may_noise(self) -> bool:
        """Some episode has observation noise (fixed, or drawn by the mixture)."""
        return self.noisy or (self.mixture is not None and self.mixture.may_noise)

    @property
    def may_fail(self) -> bool:
        return self.failure > 0 or (self.mixture is not None and self.mixture.may_fail)

    @property
    def may_force(self) -> bool:
        return self.force is not None or (self.mixture is not None and self.mixture.may_force)

    def describe(self) -> dict[str, Any]:
        """A JSON-friendly summary for provenance files."""
        return {
            "noise": list(self.noise),
            "failure": self.failure,
            "force": None
            if self.force is None
            else {
                "name": self.force.name,
                "mean": list(self.force.mean),
                "sd": list(self.force.sd),
            },
            **({} if self.mixture is None else {"mixture": self.mixture.to_list()}),
            **self.gym_kwargs,
        }
