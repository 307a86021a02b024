"""Means with 95% confidence intervals (Student's t), and the paper's curve smoothings."""

from __future__ import annotations

import math
from dataclasses import dataclass
from statistics import NormalDist

import numpy as np

# Two-sided 95% quantiles of Student's t, t_{0.975, df}, df = 1..30; beyond 30 the normal.
_T975 = (
    12.706,
    4.303,
    3.182,
    2.776,
    2.571,
    2.447,
    2.365,
    2.306,
    2.262,
    2.228,
    2.201,
    2.179,
    2.160,
    2.145,
    2.131,
    2.120,
    2.110,
    2.101,
    2.093,
    2.086,
    2.080,
    2.074,
    2.069,
    2.064,
    2.060,
    2.056,
    2.052,
    2.048,
    2.045,
    2.042,
)


def t975(df: int) -> float:
    if df < 1:
        return math.nan
    if df <= len(_T975):
        return _T975[df - 1]
    z = NormalDist().inv_cdf(0.975)  # Cornish-Fisher expansion, error < 1e-4 for df > 30
    return z + (z**3 + z) / (4 * df) + (5 * z**5 + 16 * z**3 + 3 * z) / (96 * df**2)


@dataclass(frozen=True)
class MeanCI:
    mean: float
    low: float
    high: float
    n: int

    @property
    def half_width(self) -> float:
        return (self.high - self.low) / 2

    def __str__(self) -> str:
        return f"{self.mean:.1f} ± {self.half_width:.1f} (95% CI, n={self.n})"


def as_float(value) -> float:
    """A number read back from strict JSON: null (an undefined value, such as the CI of one
    seed) as NaN."""
    return math.nan if value is None else float(value)


def mean_ci(values) -> MeanCI:
    values = np.asarray(values, dtype=np.float64).ravel()
    n = values.size
    if n == 0:
        raise ValueError("mean_ci needs at least one value")
    mean = float(values.mean())
    if n == 1:
        return MeanCI(mean, math.nan, math.nan, 1)
    half = t975(n - 1) * float(values.std(ddof=1)) / math.sqrt(n)
    return MeanCI(mean, mean - half, mean + half, n)


def block_means(values, block: int = 100) -> np.ndarray:
    """Means of consecutive blocks (the paper's Sarsa curves); a trailing partial block is
    dropped."""
    values = np.asarray(values, dtype=np.float64)
    n = values.size // block
    return values[: n * block].reshape(n, block).mean(axis=1)


def rolling_mean(values, window: int = 100) -> np.ndarray:
    """Mean of the previous `window` values at each index (fewer at the start); counts every
    episode."""
    values = np.asarray(values, dtype=np.float64)
    csum = np.concatenate([[0.0], np.cumsum(values)])
    idx = np.arange(1, values.size + 1)
    lo = np.maximum(0, idx - window)
    return (csum[idx] - csum[lo]) / (idx - lo)


def ends_below_start(values, window: int = 100) -> bool:
    """Whether the mean of the last `window` values lies below that of the first `window`: a
    training curve that fell as it trained (a diverged seed)."""
    values = np.asarray(values, dtype=np.float64)
    return values.size > 0 and float(values[-window:].mean()) < float(values[:window].mean())
