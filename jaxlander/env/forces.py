"""The paper's six random-force regimes (NOTES.md), in engine-power units.

The x axis is measured in SIDE_ENGINE_POWER (0.6) and the y axis in MAIN_ENGINE_POWER (13.0),
as in the authors' code; their "variance" is the normal's standard deviation.
"""

from __future__ import annotations

from dataclasses import dataclass
from numbers import Real


def engine_power() -> tuple[float, float]:
    """(x, y) Newton per engine-power unit: gymnasium's SIDE_ENGINE_POWER and MAIN_ENGINE_POWER.

    Read on use, not at import: the command line lists FORCE_REGIMES without loading Box2D."""
    from gymnasium.envs.box2d.lunar_lander import MAIN_ENGINE_POWER, SIDE_ENGINE_POWER

    return (SIDE_ENGINE_POWER, MAIN_ENGINE_POWER)


@dataclass(frozen=True, kw_only=True)
class ForceSpec:
    """A Gaussian force per axis, in engine-power units of that axis."""

    mean: tuple[float, float]  # (x, y) means, engine-power units
    sd: tuple[float, float]  # (x, y) standard deviations, engine-power units
    name: str = "custom"

    def __post_init__(self):
        for field in ("mean", "sd"):
            value = getattr(self, field)
            if (
                not isinstance(value, tuple)
                or len(value) != 2
                or not all(isinstance(v, Real) and not isinstance(v, bool) for v in value)
            ):
                raise ValueError(f"force.{field} must be a pair of numbers (x, y), got {value!r}")
        if any(s < 0 for s in self.sd):
            raise ValueError(f"force.sd must be >= 0 on both axes, got {self.sd!r}")

    @property
    def mean_newtons(self) -> tuple[float, float]:
        return tuple(m * p for m, p in zip(self.mean, engine_power()))

    @property
    def sd_newtons(self) -> tuple[float, float]:
        return tuple(s * p for s, p in zip(self.sd, engine_power()))


def _regime(name: str, mean: float | tuple[float, float], sd: float) -> ForceSpec:
    pair = mean if isinstance(mean, tuple) else (mean, mean)
    return ForceSpec(mean=pair, sd=(sd, sd), name=name)


FORCE_REGIMES: dict[str, ForceSpec] = {
    spec.name: spec
    for spec in (
        _regime("regular_00", 0.0, 1 / 3),
        _regime("regular_01", (0.0, 1 / 6), 1 / 3),
        _regime("regular_10", (1 / 6, 0.0), 1 / 3),
        _regime("regular_11", 1 / 6, 1 / 3),
        _regime("medium", 1.0, 3.0),
        _regime("large", 2.0, 5.0),
    )
}


def resolve_force(force) -> ForceSpec | None:
    """None, a regime name, a ForceSpec, or ((mean_x, sd_x), (mean_y, sd_y)) -> ForceSpec."""
    if force is None or isinstance(force, ForceSpec):
        return force
    if isinstance(force, str):
        if force not in FORCE_REGIMES:
            raise ValueError(
                f"force must be one of {sorted(FORCE_REGIMES)} or "
                f"((mean_x, sd_x), (mean_y, sd_y)), got {force!r}"
            )
        return FORCE_REGIMES[force]
    try:
        (mx, sx), (my, sy) = force
    except (TypeError, ValueError):
        raise ValueError(
            f"force must be None, a regime name from {sorted(FORCE_REGIMES)}, a ForceSpec or "
            f"((mean_x, sd_x), (mean_y, sd_y)) in engine-power units, got {force!r}"
        ) from None
    return ForceSpec(mean=(mx, my), sd=(sx, sy))
