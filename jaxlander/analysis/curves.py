"""Training curves as numbers: the paper's smoothings of one seed's returns, the block a short
run gets, and the mean over seeds with its 95% CI band (the figures in plots.py draw them).
"""

from __future__ import annotations

import numpy as np

from jaxlander.stats import block_means, rolling_mean, t975

BLOCK = 100  # the paper's Sarsa curves: means of 100-episode blocks
SHORT_BLOCK = 10  # runs of under 100 episodes: 10-episode blocks (the paper's evaluation blocks)
WINDOW = 100  # DQN curves: mean of the previous 100 episodes


def smooth(returns: np.ndarray, curve: str, block: int = BLOCK) -> tuple[np.ndarray, np.ndarray]:
    """(x = episode index at the end of each point, y) for one seed's returns."""
    if curve == "blocks":
        y = block_means(returns, block)
        return (np.arange(y.size) + 1) * block, y
    if curve == "rolling":
        y = rolling_mean(returns, WINDOW)
        return np.arange(1, y.size + 1), y
    raise ValueError(f"curve must be 'blocks' or 'rolling', got {curve!r}")


def block_for(shortest: int) -> int:
    """The block of a 'blocks' curve whose shortest seed has `shortest` episodes: the paper's
    100, 10 below 100 episodes, 1 (each episode's return) below 20."""
    return BLOCK if shortest >= BLOCK else SHORT_BLOCK if shortest >= 2 * SHORT_BLOCK else 1


def band(per_seed: list[np.ndarray], curve: str, block: int = BLOCK):
    """Mean over seeds and its 95% CI band, truncated to the shortest seed."""
    smoothed = [smooth(np.asarray(r), curve, block) for r in per_seed]
    n = min(len(y) for _, y in smoothed)
    x = smoothed[0][0][:n]
    ys = np.stack([y[:n] for _, y in smoothed])  # (seeds, points)
    mean = ys.mean(axis=0)
    if len(ys) > 1:
        half = t975(len(ys) - 1) * ys.std(axis=0, ddof=1) / np.sqrt(len(ys))
    else:
        half = np.zeros_like(mean)
    return x, mean, mean - half, mean + half
