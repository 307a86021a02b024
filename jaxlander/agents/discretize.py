"""State discretisation for tabular Sarsa: obs (N, 8) -> int32 state index (N,).

Every scheme is one general rule applied per observation variable (NOTES.md):

    bin = clip(int((v + offset) / step), low, high)

with Python's `int()` (truncation toward zero), so with offset 0 bin 0 is twice as wide as
the others: step 0.05 puts (-0.05, 0.05) in bin 0. A variable with low == high is ignored
(one bin). The state index is the mixed-radix number of the 8 bins, x most significant,
right leg least.

The jnp function matches the Python formula exactly, float for float: at construction each
variable's bin edges are found as the smallest float32 value whose Python bin reaches the
next level, so the jitted code only compares against edges (no float32 division that could
round across a multiple of the step). Schemes are frozen dataclasses and can be built from a
plain dict (a sweep TOML table), see `scheme_from_dict`. Only the call imports JAX: the CLI
reads SCHEMES before JAX starts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from functools import cached_property

import numpy as np

VARIABLES = ("x", "y", "vx", "vy", "angle", "angular_velocity", "left_leg", "right_leg")


@dataclass(frozen=True, kw_only=True)
class Bins:
    """One variable's rule: bin = clip(int((v + offset) / step), low, high)."""

    step: float = 1.0  # bin width (> 0)
    offset: float = 0.0  # added before dividing (the naive scheme's half-step shift)
    low: int = 0  # smallest bin after clipping
    high: int = 0  # largest bin after clipping (low == high: variable ignored)

    def __post_init__(self):
        if not (isinstance(self.step, (int, float)) and math.isfinite(self.step) and self.step > 0):
            raise ValueError(f"Bins.step must be a finite number > 0, got {self.step!r}")
        if not (isinstance(self.offset, (int, float)) and math.isfinite(self.offset)):
            raise ValueError(f"Bins.offset must be a finite number, got {self.offset!r}")
        for name in ("low", "high"):
            v = getattr(self, name)
            if not isinstance(v, int) or isinstance(v, bool):
                raise ValueError(f"Bins.{name} must be an int, got {v!r}")
        if self.low > self.high:
            raise ValueError(f"Bins.low must be <= Bins.high, got low={self.low}, high={self.high}")

    @property
    def size(self) -> int:
        return self.high - self.low + 1

    def py_bin(self, v: float) -> int:
        """The reference formula in plain Python (float64 arithmetic on the value)."""
        return min(self.high, max(self.low, int((float(v) + self.offset) / self.step)))

    def edges(self) -> np.ndarray:
        """float32 e_k, k = low+1..high: py_bin(v) >= k exactly when v >= e_k (v float32)."""
        out = []
        for k in range(self.low + 1, self.high + 1):
            # trunc(z) >= k  <=>  z >= k (k >= 1)  or  z > k - 1 (k <= 0)
            guess = np.float32((k if k >= 1 else k - 1) * self.step - self.offset)
            lo = np.nextafter(guess, np.float32(-np.inf), dtype=np.float32)
            for _ in range(64):  # walk down below bin k, then up to its first value
                if self.py_bin(lo) < k:
                    break
                lo = np.nextafter(lo, np.float32(-np.inf), dtype=np.float32)
            else:
                raise ValueError(f"cannot place the edge of bin {k} for {self!r}")
            e = lo
            while self.py_bin(e) < k:
                e = np.nextafter(e, np.float32(np.inf), dtype=np.float32)
            out.append(e)
        return np.asarray(out, dtype=np.float32)


def _signed(step: float, half: int) -> Bins:
    return Bins(step=step, low=-half, high=half)


LEG = Bins(step=1.0, low=0, high=1)
IGNORED = Bins()


@dataclass(frozen=True, kw_only=True)
class Scheme:
    """A discretisation: one Bins per observation variable (in VARIABLES order)."""

    name: str
    bins: tuple[Bins, ...] = field(default=())

    def __post_init__(self):
        if len(self.bins) != len(VARIABLES) or not all(isinstance(b, Bins) for b in self.bins):
            raise ValueError(
                f"Scheme {self.name!r} needs {len(VARIABLES)} Bins ({', '.join(VARIABLES)}), "
                f"got {self.bins!r}"
            )

    @property
    def n_states(self) -> int:
        return int(np.prod([b.size for b in self.bins]))

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(b.size for b in self.bins)

    @cached_property
    def _tables(self):
        width = max(1, max(b.size - 1 for b in self.bins))
        edges = np.full((len(self.bins), width), np.inf, dtype=np.float32)  # inf: never crossed
        for i, b in enumerate(self.bins):
            e = b.edges()
            edges[i, : e.size] = e
        radix = np.cumprod((1,) + self.shape[:0:-1])[::-1].astype(np.int32)  # x most significant
        return edges, radix

    def __call__(self, obs):
        """obs (N, 8) -> (N,) int32 state index in [0, n_states) (a jax.Array)."""
        import jax.numpy as jnp  # here, so the schemes' names and rules load without JAX

        edges, radix = self._tables
        obs = jnp.asarray(obs, dtype=jnp.float32)
        level = jnp.sum(obs[..., :, None] >= edges, axis=-1, dtype=jnp.int32)  # (N, 8) in 0..size-1
        return jnp.sum(level * radix, axis=-1, dtype=jnp.int32)

    def py_index(self, o) -> int:
        """The reference state index of one observation, in plain Python."""
        idx = 0
        for b, v in zip(self.bins, o):
            idx = idx * b.size + (b.py_bin(v) - b.low)
        return idx

    def describe(self) -> dict:
        return {
            "name": self.name,
            "n_states": self.n_states,
            "bins": {
                v: {f.name: getattr(b, f.name) for f in fields(b)}
                for v, b in zip(VARIABLES, self.bins)
            },
        }


def axby(name: str, *, x: Bins, y: Bins, rest: Bins = _signed(0.1, 2)) -> Scheme:
    """The paper's aXbY family: own rules for x and y; vx, vy, angle, angular velocity share
    `rest` (clip(int(v / 0.1), -2, 2) by default); the legs are 0/1 flags."""
    return Scheme(name=name, bins=(x, y, rest, rest, rest, rest, LEG, LEG))


def naive(
    name: str = "naive",
    *,
    position: Bins = Bins(step=0.3, offset=0.15, low=-4, high=5),
    velocity: Bins = Bins(step=0.2, offset=0.1, low=-4, high=5),
) -> Scheme:
    """The paper's naive "10 equal steps" baseline. The authors did not clip; a table needs a
    finite range, so the bins are clipped to the 10 equal steps covering [-1.35, 1.65) for x, y
    and [-0.9, 1.1) for the rest, where nearly every visited state lies. 10^6 * 4 states."""
    return Scheme(
        name=name, bins=(position, position, velocity, velocity, velocity, velocity, LEG, LEG)
    )


SCHEMES: dict[str, Scheme] = {
    "5x4y": axby("5x4y", x=_signed(0.05, 2), y=Bins(step=0.1, low=-1, high=2)),
    "7x5y": axby("7x5y", x=_signed(0.05, 3), y=Bins(step=0.1, low=-1, high=3)),
    "3x3y": axby("3x3y", x=_signed(0.1, 1), y=_signed(0.1, 1)),
    "1x1y": axby("1x1y", x=IGNORED, y=IGNORED),
    "naive": naive(),
}


def scheme_from_dict(spec: dict, name: str | None = None) -> Scheme:
    """A scheme from a plain dict, e.g. a sweep TOML table:

        {"name": "5x6y-fine", "base": "5x4y", "y": {"step": 0.05, "low": -1, "high": 4}}

    `base` (default "5x4y") gives the variables not named; each named variable is a dict of
    Bins fields (step, offset, low, high) replacing the base's fields it names. `rest` applies
    to vx, vy, angle and angular_velocity at once.
    """
    spec = dict(spec)
    name = spec.pop("name", name)
    base_name = spec.pop("base", "5x4y")
    if base_name not in SCHEMES:
        raise ValueError(f"unknown base scheme {base_name!r}; known: {sorted(SCHEMES)}")
    if not name:
        raise ValueError("a scheme defined by a dict needs a 'name'")
    bins = dict(zip(VARIABLES, SCHEMES[base_name].bins))
    rest = spec.pop("rest", None)
    if rest is not None:
        spec = {**{v: rest for v in VARIABLES[2:6]}, **spec}
    allowed = {f.name for f in fields(Bins)}
    for var, fields_ in spec.items():
        if var not in bins:
            raise ValueError(
                f"unknown variable {var!r} in scheme {name!r}; known: {', '.join(VARIABLES)}, rest"
            )
        if not isinstance(fields_, dict) or not set(fields_) <= allowed:
            raise ValueError(
                f"scheme {name!r} variable {var!r} must be a table of {sorted(allowed)}, "
                f"got {fields_!r}"
            )
        bins[var] = replace(bins[var], **fields_)
    return Scheme(name=name, bins=tuple(bins[v] for v in VARIABLES))


def get_scheme(scheme) -> Scheme:
    """A Scheme from a Scheme, a registered name, or a dict (see scheme_from_dict)."""
    if isinstance(scheme, Scheme):
        return scheme
    if isinstance(scheme, dict):
        return scheme_from_dict(scheme)
    if scheme in SCHEMES:
        return SCHEMES[scheme]
    raise ValueError(f"unknown discretisation scheme {scheme!r}; known: {', '.join(SCHEMES)}")
