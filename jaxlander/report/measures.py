"""The measures the report takes of a sweep's committed outputs (read by sweep/results.py).

The measures: a cell's greedy score as written (score), the paper's Sarsa measure
(best_block: each seed's best 100-episode training block), the paper's DQN measure (best_rolling:
each seed's best rolling-100 training mean), where a long curve got to (level_off) and which seeds
fell as they trained (divergence).
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np

from jaxlander.stats import block_means, ends_below_start, mean_ci, rolling_mean
from jaxlander.sweep.results import Row, Sweep, load_sweeps, seed_column


def load_paper_sweeps(root: Path, names) -> dict[str, Sweep]:
    """The sweeps' outputs (sweep/results.py), each row carrying its sweep's budget note."""
    sweeps = load_sweeps(root, names)
    for sweep in sweeps.values():
        note = reduced_budget(sweep.rows)
        sweep.rows = [replace(r, note=note) for r in sweep.rows]
    return sweeps


PAPER_SARSA_EPISODES = 10_000


def reduced_budget(rows: list[Row]) -> str:
    """' [reduced budget: ...]' when the sweep's Sarsa tables trained fewer episodes per seed than
    the paper's 10,000 (outputs of an earlier run), else ''. Every row of that sweep carries it."""
    per_seed = {
        r.train_episodes // max(len(r.seeds), 1)
        for r in rows
        if r.get("kind") == "train" and r.get("algorithm") == "sarsa"
    }
    low = sorted(e for e in per_seed if e < PAPER_SARSA_EPISODES)
    return (
        f" [reduced budget: Sarsa {low[0]:,} episodes per seed, not the paper's 10,000]"
        if low
        else ""
    )


def score(row: Row | None) -> str:
    if row is None:
        return "not run"
    ci = f" [{row.ci_low:.1f}, {row.ci_high:.1f}]" if row.ci_low is not None else ""
    return (
        f"{row.mean:.1f}{ci} (n={len(row.seeds)} seeds: {','.join(map(str, row.seeds))}; "
        f"{row['eval.episodes']} ep/seed){row.note}"
    )


def mean(row: Row | None) -> float | None:
    return None if row is None else row.mean


def block_bests(sweep: Sweep | None, row: Row | None, block: int = 100) -> dict[str, float]:
    """{seed: its best mean of a `block`-episode training block}; seeds with fewer episodes, or a
    missing cell or curve, give none."""
    returns = seed_column(sweep, row) or {}
    return {
        seed: float(block_means(v, block).max()) for seed, v in returns.items() if len(v) >= block
    }


def best_block(sweep: Sweep | None, row: Row | None, block: int = 100) -> float | None:
    """The paper's Sarsa measure: each seed's best mean of a 100-episode training block, mean over
    seeds (the authors' logs: ~179 for 5x4y); None when the cell or its curve is missing."""
    bests = block_bests(sweep, row, block)
    return float(np.mean(list(bests.values()))) if bests else None


def rolling_bests(
    returns: dict[str, np.ndarray], window: int = 100
) -> tuple[list[float], list[int]]:
    """Each seed's best rolling-`window` training mean (every episode counted) and the episode
    where it ends."""
    bests, where = [], []
    for rets in returns.values():
        curve = (
            rolling_mean(rets, window)[window - 1 :]
            if len(rets) >= window
            else rolling_mean(rets, window)
        )
        bests.append(float(curve.max()))
        where.append(int(np.argmax(curve)) + min(window, len(rets)))
    return bests, where


def best_rolling_value(sweep: Sweep | None, row: Row | None, window: int = 100) -> float | None:
    """The mean over seeds of each seed's best rolling-100 training mean, or None."""
    returns = seed_column(sweep, row)
    return None if not returns else mean_ci(rolling_bests(returns, window)[0]).mean


def best_rolling(sweep: Sweep, row: Row | None, window: int = 100) -> str:
    """Max over training of the rolling-100 mean (every episode counted), mean over seeds."""
    if row is None:
        return "not run"
    returns = seed_column(sweep, row)
    if not returns:
        return "no curve"
    bests, where = rolling_bests(returns, window)
    ci = mean_ci(bests)
    return f"{ci.mean:.1f} (seeds: {', '.join(f'{b:.0f}@ep{w}' for b, w in zip(bests, where))})"


def level_off(sweep: Sweep | None, row: Row | None, window: int = 100) -> str:
    """Where a long DQN curve got to: the env steps (per seed, mean over seeds) at which each seed's
    best rolling-100 mean ended, and the final rolling-100 mean after the whole budget."""
    returns, steps = seed_column(sweep, row), seed_column(sweep, row, "env_steps")
    if not returns or not steps:
        return ""
    _, where = rolling_bests(returns, window)
    at_best = [steps[seed][episode - 1] for seed, episode in zip(returns, where)]
    final = [float(rets[-window:].mean()) for rets in returns.values()]
    total = [float(v[-1]) for v in steps.values()]
    # the rolling mean a quarter of the budget before the end: whether the curve still rises
    earlier = []
    for seed, rets in returns.items():
        end = max(int(np.searchsorted(steps[seed], 0.75 * steps[seed][-1])), min(window, len(rets)))
        earlier.append(float(rets[end - min(window, end) : end].mean()))
    return (
        f"; best reached after {np.mean(at_best):,.0f} env steps (mean over seeds); rolling-100 "
        f"{np.mean(earlier):.1f} at 75% of the budget, {np.mean(final):.1f} at its end "
        f"({np.mean(total):,.0f} env steps)"
    )


def divergence(sweep: Sweep | None, row: Row | None, window: int = 100) -> str:
    """Per seed: the first, best and final rolling-100 training means, and how many seeds ended
    below their own first 100 episodes (a curve that fell as it trained: divergence)."""
    returns = seed_column(sweep, row)
    if not returns:
        return ""
    first = [float(r[:window].mean()) for r in returns.values()]
    bests, _ = rolling_bests(returns, window)
    final = [float(r[-window:].mean()) for r in returns.values()]
    fell = [seed for seed, r in returns.items() if ends_below_start(r, window)]
    per_seed = "; ".join(
        f"seed {seed}: {a:.0f} -> best {b:.0f} -> {c:.0f}"
        for seed, a, b, c in zip(returns, first, bests, final)
    )
    return (
        f"rolling-100 training mean, first 100 episodes -> best -> last 100, {per_seed}; "
        f"{len(fell)} of {len(returns)} seeds ended below their first 100 episodes"
        + (f" (seed{'s' * (len(fell) > 1)} {', '.join(fell)}: diverged)" if fell else "")
    )
