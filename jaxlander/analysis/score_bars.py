"""A scores figure's bars (plots.scores_figure): one bar per (x, hue) result with its 95% CI,
each seed's score as a dot, and what lies outside a clipped y axis written beside its bar.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jaxlander.analysis.colors import hue_color


@dataclass(frozen=True)
class Bar:
    """One bar of a scores figure: its x category, hue, mean, 95% CI and per-seed scores."""

    x: str
    hue: str
    mean: float
    low: float  # NaN without a CI (one seed)
    high: float
    seed_means: tuple[float, ...] = ()


def refuse_two_bars_on_one_spot(bars: list[Bar], title: str) -> None:
    """One mark per result: a ValueError naming every (x, hue) that two bars or more share."""
    spots = [(b.x, b.hue) for b in bars]
    twice = sorted({s for s in spots if spots.count(s) > 1})
    if twice:
        raise ValueError(
            f"{title!r}: two or more bars on one (x, hue): {twice}; one bar must be one result"
        )


def draw_bars(ax, bars: list[Bar], *, hues, words, position, width: float, ylim) -> None:
    """Each bar with its CI at position(x, hue), its seeds as dots, and with `ylim` what lies
    outside it (_off_axis); each legend entry (a hue's words, "each seed", an off-axis seed)
    once."""
    labelled = set()
    for b in bars:
        j = hues.index(b.hue)
        color = hue_color(j, len(hues))
        pos = position(b.x, b.hue)
        err = None if np.isnan(b.low) else [[b.mean - b.low], [b.high - b.mean]]
        ax.bar(
            pos,
            b.mean,
            width * 0.9,
            yerr=err,
            capsize=3,
            color=color,
            label=words[b.hue] if b.hue not in labelled else None,
        )
        labelled.add(b.hue)
        if b.seed_means:
            ax.scatter(
                [pos] * len(b.seed_means),
                b.seed_means,
                s=9,
                color="black",
                zorder=3,
                label="each seed" if "seeds" not in labelled else None,
            )
            labelled.add("seeds")
        if ylim is not None and _off_axis(ax, pos, b, ylim, first="off" not in labelled):
            labelled.add("off")


def _off_axis(ax, pos: float, b: Bar, ylim, *, first: bool) -> bool:
    """What of bar `b` lies outside `ylim`: seeds as triangles on the edge, and the mean, CI and
    those seeds written as numbers at the edge they leave by. True if a seed was marked."""
    lo, hi = ylim
    out = [m for m in b.seed_means if not lo <= m <= hi]
    for i, m in enumerate(out):
        ax.scatter(
            [pos],
            [lo if m < lo else hi],
            marker="v" if m < lo else "^",
            s=40,
            color="white",
            edgecolor="black",
            zorder=4,
            clip_on=False,
            label="a seed off the axis (its score written beside it)" if first and i == 0 else None,
        )
    parts = [f"mean {b.mean:.0f}"] if not lo <= b.mean <= hi else []
    has_ci = not np.isnan(b.low)
    if has_ci and (b.low < lo or b.high > hi):
        parts.append(f"CI [{b.low:.0f}, {b.high:.0f}]")
    if out:
        parts.append("seed" + "s" * (len(out) > 1) + " " + ", ".join(f"{m:.0f}" for m in out))
    if parts:
        below = b.mean < lo or any(m < lo for m in out) or (has_ci and b.low < lo)
        ax.text(
            pos,
            lo + 0.06 * (hi - lo) if below else hi - 0.06 * (hi - lo),
            "\n".join(parts),
            fontsize=7,
            ha="center",
            va="bottom" if below else "top",
            zorder=5,
            bbox={"facecolor": "white", "edgecolor": "grey", "alpha": 0.9, "pad": 1.5},
        )
    return bool(out)
