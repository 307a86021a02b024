"""ConditionMixture: a distribution over the paper's conditions, one draw per episode (domain
randomisation).

A mixture is a weighted list of components. At every reset a sub-env picks a component with
probability weight / total weight, then draws inside it:
  noise    sd of the Gaussian noise on the observed x: a number, or [low, high] (uniform)
  failure  probability per step that the executed action is no-op: a number, or [low, high]
  force    a regime of FORCE_REGIMES or "none": one name, or a list of names (uniform choice)
So a single component with ranges is a continuous distribution, several fixed components a
weighted list of discrete conditions, and the two mix:

  [{weight = 2, force = "large"},
   {weight = 1, noise = 0.05, failure = 0.2, force = "regular_11"},
   {noise = [0.0, 0.1], failure = [0.0, 0.3], force = ["none", "regular_00", "medium"]}]

Every draw takes exactly four uniforms from the sub-env's own condition stream (a generator of
its own SeedSequence spawn key, wrappers.MIXTURE_STREAM), whatever the mixture, so runs are
reproducible and the physics' and perturbations' streams are untouched. A perturbation that
is off in an episode draws nothing from its stream in that episode, so a mixture concentrated
on one condition gives exactly the env of that fixed condition.

Parsed from TOML text or data (the same spelling in `train --mixture`, a sweep file's
`env.mixture` and Python's `ConditionMixture.build`). Imports numpy and forces.py only: the
command line parses a mixture without loading gymnasium.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from numbers import Real
from pathlib import Path
from typing import NamedTuple

from jaxlander.env.forces import FORCE_REGIMES

NO_FORCE = "none"
FORCE_NAMES = (NO_FORCE, *FORCE_REGIMES)  # what a component's force may name
COMPONENT_KEYS = ("weight", "noise", "failure", "force")
DRAWS_PER_EPISODE = 4  # uniforms per draw: component, noise, failure, force


class Condition(NamedTuple):
    """One episode's condition, as drawn."""

    noise: float  # sd on the observed x
    failure: float  # probability per step of a no-op
    force: str  # a regime name or "none"


# A vector env's info keys for the episode's condition: condition_noise, _failure and _force.
CONDITION_INFO_KEYS = tuple(f"condition_{name}" for name in Condition._fields)


def _number(value) -> bool:
    return isinstance(value, Real) and not isinstance(value, bool) and math.isfinite(value)


def _interval(value, where: str, field: str, high: float | None) -> tuple[float, float]:
    bound = "0 <= low <= high" + ("" if high is None else f" <= {high:g}")
    allowed = f"a number or a range [low, high] with {bound}"
    pair = (value, value) if _number(value) else value
    if (
        not isinstance(pair, (list, tuple))
        or len(pair) != 2
        or not all(_number(v) for v in pair)
        or not 0 <= pair[0] <= pair[1]
        or (high is not None and pair[1] > high)
    ):
        raise ValueError(f"{where}.{field} must be {allowed}, got {value!r}")
    return (float(pair[0]), float(pair[1]))


def _forces(value, where: str) -> tuple[str, ...]:
    names = (value,) if value is None or isinstance(value, str) else value
    if not isinstance(names, (list, tuple)) or not names:
        raise ValueError(
            f"{where}.force must be a name or a non-empty list of names from "
            f"{', '.join(FORCE_NAMES)}, got {value!r}"
        )
    out = []
    for name in names:
        name = NO_FORCE if name is None else name
        if name not in FORCE_NAMES:
            raise ValueError(
                f"{where}.force: {name!r} is not a force regime; allowed: {', '.join(FORCE_NAMES)}"
            )
        out.append(name)
    return tuple(out)


@dataclass(frozen=True, kw_only=True)
class MixtureComponent:
    """One weighted component: ranges for noise and failure, a uniform choice of forces."""

    weight: float = 1.0  # relative probability of this component (> 0)
    noise: tuple[float, float] = (0.0, 0.0)  # sd on the observed x, uniform in [low, high]
    failure: tuple[float, float] = (0.0, 0.0)  # no-op probability, uniform in [low, high]
    force: tuple[str, ...] = (NO_FORCE,)  # regimes (or "none") to pick from uniformly

    def __post_init__(self):  # accepts the loose spelling too (a number, a list, one name)
        where = "mixture component"
        if not _number(self.weight) or self.weight <= 0:
            raise ValueError(f"{where}.weight must be a number > 0, got {self.weight!r}")
        object.__setattr__(self, "weight", float(self.weight))
        object.__setattr__(self, "noise", _interval(self.noise, where, "noise", None))
        object.__setattr__(self, "failure", _interval(self.failure, where, "failure", 1.0))
        object.__setattr__(self, "force", _forces(self.force, where))

    @classmethod
    def build(cls, table, where: str = "mixture[0]") -> MixtureComponent:
        """From a table {weight, noise, failure, force} in the loose spelling of the module
        docstring."""
        if not isinstance(table, dict):
            raise ValueError(
                f"{where} must be a table with keys {', '.join(COMPONENT_KEYS)}, got {table!r}"
            )
        unknown = sorted(set(table) - set(COMPONENT_KEYS))
        if unknown:
            raise ValueError(
                f"{where} has unknown key {unknown[0]!r}; allowed: {', '.join(COMPONENT_KEYS)}"
            )
        weight = table.get("weight", 1.0)
        if not _number(weight) or weight <= 0:
            raise ValueError(f"{where}.weight must be a number > 0, got {weight!r}")
        return cls(
            weight=weight,
            noise=_interval(table.get("noise", 0.0), where, "noise", None),
            failure=_interval(table.get("failure", 0.0), where, "failure", 1.0),
            force=_forces(table.get("force", NO_FORCE), where),
        )

    def to_dict(self) -> dict:
        """The canonical table: every key, ranges as [low, high], forces as a list."""
        return {
            "weight": self.weight,
            "noise": list(self.noise),
            "failure": list(self.failure),
            "force": list(self.force),
        }


@dataclass(frozen=True, kw_only=True)
class ConditionMixture:
    """A distribution over conditions: each sub-env draws one at every reset (module docstring)."""

    components: tuple[MixtureComponent, ...]

    def __post_init__(self):
        if (
            not isinstance(self.components, tuple)
            or not self.components
            or not all(isinstance(c, MixtureComponent) for c in self.components)
        ):
            raise ValueError(
                f"mixture components must be a non-empty tuple of MixtureComponent, "
                f"got {self.components!r}"
            )

    @classmethod
    def build(cls, spec) -> ConditionMixture:
        """From a ConditionMixture, a list of tables, or one table (a one-component mixture)."""
        if isinstance(spec, ConditionMixture):
            return spec
        if isinstance(spec, MixtureComponent):
            return cls(components=(spec,))
        tables = [spec] if isinstance(spec, dict) else spec
        if not isinstance(tables, (list, tuple)) or not tables:
            raise ValueError(
                f"mixture must be a non-empty list of tables {{weight, noise, failure, "
                f"force}} (or one table), got {spec!r}"
            )
        return cls(
            components=tuple(
                c if isinstance(c, MixtureComponent) else MixtureComponent.build(c, f"mixture[{i}]")
                for i, c in enumerate(tables)
            )
        )

    @classmethod
    def parse(cls, text: str) -> ConditionMixture:
        """From the command line: a TOML file holding `mixture = [...]` (or [[mixture]] tables),
        or the TOML value itself inline: '[{weight = 2, force = "large"}, {noise = [0, 0.1]}]'."""
        text = str(text)
        if not text.lstrip().startswith(("[", "{")):  # not a TOML list or table: a file
            path = Path(text)
            try:
                data = tomllib.loads(path.read_text(encoding="utf-8"))
            except OSError as exc:
                raise ValueError(
                    f"cannot read mixture file {text!r}: {exc.strerror or exc} (a mixture is "
                    f"a .toml file or an inline TOML list of tables like "
                    f"'[{{weight = 2, force = \"large\"}}, {{noise = [0, 0.1]}}]')"
                ) from None
            except tomllib.TOMLDecodeError as exc:
                raise ValueError(f"mixture file {text!r} is not valid TOML: {exc}") from None
            if set(data) != {"mixture"}:
                raise ValueError(
                    f"mixture file {text!r} must hold one key, mixture (a list of tables "
                    f"or [[mixture]] tables), got keys {sorted(data)}"
                )
            return cls.build(data["mixture"])
        try:
            value = tomllib.loads(f"mixture = {text}")["mixture"]
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(
                f"mixture {text!r} is not an inline TOML list of tables like "
                f"'[{{weight = 2, force = \"large\"}}, {{noise = [0, 0.1]}}]' ({exc})"
            ) from None
        return cls.build(value)

    @property
    def weights(self) -> tuple[float, ...]:
        total = math.fsum(c.weight for c in self.components)
        return tuple(c.weight / total for c in self.components)

    @property
    def force_names(self) -> tuple[str, ...]:
        """The forces this mixture can draw, "none" first: a condition's force as a small int."""
        names = {f for c in self.components for f in c.force}
        return tuple(n for n in FORCE_NAMES if n in names)

    @property
    def may_noise(self) -> bool:
        return any(c.noise[1] > 0 for c in self.components)

    @property
    def may_fail(self) -> bool:
        return any(c.failure[1] > 0 for c in self.components)

    @property
    def may_force(self) -> bool:
        return any(f != NO_FORCE for c in self.components for f in c.force)

    def covers(self, condition: Condition) -> bool:
        """Whether some component can draw `condition` (its noise and failure inside the
        component's ranges, its force among the component's names)."""

        def within(value, span):  # a slack for ranges written in decimals
            return span[0] - 1e-9 <= value <= span[1] + 1e-9

        return any(
            within(condition.noise, c.noise)
            and within(condition.failure, c.failure)
            and condition.force in c.force
            for c in self.components
        )

    def draw(self, rng) -> Condition:
        """One episode's condition from `rng` (a numpy Generator): always DRAWS_PER_EPISODE
        uniforms."""
        u_comp, u_noise, u_fail, u_force = rng.random(DRAWS_PER_EPISODE).tolist()
        acc, c = 0.0, self.components[-1]
        for weight, component in zip(self.weights, self.components):
            acc += weight
            if u_comp < acc:
                c = component
                break
        noise = c.noise[0] + (c.noise[1] - c.noise[0]) * u_noise
        failure = c.failure[0] + (c.failure[1] - c.failure[0]) * u_fail
        force = c.force[min(int(u_force * len(c.force)), len(c.force) - 1)]
        return Condition(noise=noise, failure=failure, force=force)

    def to_list(self) -> list[dict]:
        """The canonical, JSON- and TOML-friendly spelling (what build() reads back)."""
        return [c.to_dict() for c in self.components]

    def describe(self) -> str:
        """A short label, e.g. 'mixture of 2: large (weight 2); noise 0-0.1 + none/medium'."""

        def span(name, lo, hi):
            return "" if hi == 0 else f"{name} {lo:g}" if lo == hi else f"{name} {lo:g}-{hi:g}"

        same_weight = len({c.weight for c in self.components}) == 1
        parts = []
        for c in self.components:
            force = "" if c.force == (NO_FORCE,) else "/".join(c.force)
            text = " + ".join(
                b for b in (span("noise", *c.noise), span("failure", *c.failure), force) if b
            )
            parts.append((text or "clean") + ("" if same_weight else f" (weight {c.weight:g})"))
        return (
            f"mixture: {parts[0]}"
            if len(parts) == 1
            else f"mixture of {len(parts)}: " + "; ".join(parts)
        )
