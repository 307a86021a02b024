"""Figures. matplotlib is imported inside the functions (headless Agg backend).

Every line and marker carries a label, and legends sit outside the axes (right of them), so
they never cover a curve. The paper's own values are drawn on the same axes where a figure
reproduces one of its figures (`Reference`): a reader sees agreement or disagreement at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from jaxlander.io import atomic_write_figure
from jaxlander.stats import block_means, rolling_mean, t975

BLOCK = 100  # the paper's Sarsa curves: means of 100-episode blocks
SHORT_BLOCK = 10  # runs of under 100 episodes: 10-episode blocks (the paper's evaluation blocks)
WINDOW = 100  # DQN curves: mean of the previous 100 episodes
SOLVED = 200.0

_REFERENCE_STYLES = (("*", "crimson"), ("D", "darkorange"), ("P", "purple"), ("X", "saddlebrown"))
_LINE_COLORS = ("black", "crimson", "darkorange", "purple")


@dataclass(frozen=True)
class Reference:
    """A value from the paper: a horizontal line at `y` (in the colour of curve `group` if
    given), or markers at x categories (`values`, scores figures; on the bars of `hue`)."""

    label: str
    y: float | None = None
    values: dict = field(default_factory=dict)  # x category -> value
    hue: str | None = None
    group: str | None = None


@dataclass(frozen=True)
class Points:
    """Scores with 95% CIs at positions on a curve's x axis (greedy evaluations)."""

    label: str
    x: np.ndarray
    y: np.ndarray
    low: np.ndarray  # NaN where undefined (one episode)
    high: np.ndarray
    marker: str = "o"
    color: str = "black"


@dataclass(frozen=True)
class Bar:
    """One bar of a scores figure: its x category, hue, mean, 95% CI and per-seed scores."""

    x: str
    hue: str
    mean: float
    low: float  # NaN without a CI (one seed)
    high: float
    seed_means: tuple[float, ...] = ()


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


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _legend(ax, extra=(), first=()) -> None:
    """Outside the axes, right of them (the saved figure is cropped to fit it); none if empty.
    `extra`: proxy artists for things that have no line of their own (CI bands); the labels in
    `first` are listed first, in that order."""
    handles, labels = ax.get_legend_handles_labels()
    handles, labels = handles + list(extra), labels + [h.get_label() for h in extra]
    first = list(first)
    order = sorted(
        range(len(labels)),
        key=lambda i: first.index(labels[i]) if labels[i] in first else len(first),
    )
    handles, labels = [handles[i] for i in order], [labels[i] for i in order]
    if handles:
        ax.legend(
            handles,
            labels,
            fontsize=8,
            loc="upper left",
            bbox_to_anchor=(1.02, 1.0),
            borderaxespad=0.0,
            frameon=False,
        )


def _ylabel(curve: str, block: int) -> str:
    if curve == "rolling":
        return f"mean of previous {WINDOW} episodes"
    return "return of each episode" if block == 1 else f"mean of {block}-episode blocks"


def draw_references(ax, references, *, colors: dict | None = None, position=None) -> None:
    """The paper's values: lines at `y`; markers at `position(x, hue)` for `values`."""
    colors = colors or {}
    lines = iter(_LINE_COLORS)
    styles = iter(_REFERENCE_STYLES)
    for ref in references:
        if ref.y is not None:
            color = colors.get(ref.group) or next(lines, "black")
            ax.axhline(ref.y, color=color, ls="--", lw=1.3, label=ref.label, zorder=2.5)
        if ref.values and position is not None:
            marker, color = next(styles, ("*", "crimson"))
            at = [(position(x, ref.hue), v) for x, v in ref.values.items()]
            at = [(p, v) for p, v in at if p is not None]
            if at:
                ax.scatter(
                    [p for p, _ in at],
                    [v for _, v in at],
                    marker=marker,
                    s=110,
                    color=color,
                    edgecolor="black",
                    lw=0.6,
                    zorder=4,
                    label=ref.label,
                )


def _errorbars(ax, pts: Points) -> None:
    y = np.asarray(pts.y, float)
    lo = np.nan_to_num(y - np.asarray(pts.low, float), nan=0.0)
    hi = np.nan_to_num(np.asarray(pts.high, float) - y, nan=0.0)
    ax.errorbar(
        pts.x,
        y,
        yerr=[lo, hi],
        fmt=pts.marker,
        color=pts.color,
        ms=5,
        capsize=3,
        lw=1,
        zorder=3,
        label=pts.label,
    )


def compare_curves_figure(
    path,
    groups: dict[str, list[np.ndarray]],
    *,
    curve: str,
    title: str,
    hline: float | None = SOLVED,
    references=(),
    points=(),
):
    """One line per group (mean over its seeds) with a 95% CI band over seeds; `points`
    (greedy evaluations) and the paper's `references` on the same axes.

    A 'blocks' curve of runs shorter than 100 episodes uses a shorter block (block_for) and
    says so in the title; seeds without a finished episode are left out, and a figure with
    nothing to draw says that on its axes."""
    from matplotlib.patches import Patch

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(7, 4.2))
    lengths = [len(r) for g in groups.values() for r in g if len(r)]
    block = block_for(min(lengths)) if curve == "blocks" and lengths else BLOCK
    colors, banded = {}, False
    for label, per_seed in groups.items():
        per_seed = [
            np.asarray(r) for r in per_seed if len(r) >= (block if curve == "blocks" else 1)
        ]
        if not per_seed:
            continue
        x, mean, lo, hi = band(per_seed, curve, block)
        seeds = "seed" if len(per_seed) == 1 else "seeds"
        what = f": {_ylabel(curve, block)}" if points else ""  # the y label is then "return"
        (line,) = ax.plot(x, mean, label=f"{label}{what} (n={len(per_seed)} {seeds})", lw=1.4)
        colors[label] = line.get_color()
        if len(per_seed) > 1:
            ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
            banded = True
    for pts in points:
        _errorbars(ax, pts)
    if hline is not None:
        ax.axhline(hline, color="grey", ls=":", lw=1, label=f"solved ({hline:g})")
    draw_references(ax, references, colors=colors)
    if not colors and not points:
        ax.text(
            0.5,
            0.5,
            "no training episode finished: no curve to draw",
            ha="center",
            va="center",
            transform=ax.transAxes,
        )
    note = ""
    if curve == "blocks" and block != BLOCK:
        note = (
            "\n(each episode's return: fewer than 20 episodes)"
            if block == 1
            else f"\n(means of {block}-episode blocks: fewer than {BLOCK} episodes)"
        )
    ax.set_xlabel("training episode")
    ax.set_ylabel("return" if points else _ylabel(curve, block))
    ax.set_title(title + note, fontsize=10)
    ax.grid(alpha=0.3)
    _legend(
        ax, [Patch(color="grey", alpha=0.3, label="shaded: 95% CI over seeds")] if banded else ()
    )
    atomic_write_figure(path, fig)
    plt.close(fig)


def evaluation_points(records, *, label: str, marker: str = "o", color: str = "black") -> Points:
    """Points from records with x (training episodes), mean, ci_low, ci_high (None: no CI)."""

    def col(k):
        return np.array([np.nan if r.get(k) is None else float(r[k]) for r in records], float)

    return Points(
        label=label,
        x=col("x"),
        y=col("mean"),
        low=col("ci_low"),
        high=col("ci_high"),
        marker=marker,
        color=color,
    )


def training_curve_figure(
    path, per_seed: list[np.ndarray], *, curve: str, title: str, evaluations=(), finals=()
):
    """One run's training curve beside its greedy evaluations (records with x = training
    episodes at the evaluation, mean, ci_low, ci_high): those during training and the final
    evaluation of each seed's saved agent."""
    points = []
    if evaluations:
        points.append(
            evaluation_points(
                evaluations,
                label="greedy evaluations during training (95% CI)",
                marker="o",
                color="tab:green",
            )
        )
    if finals:
        points.append(
            evaluation_points(
                finals,
                label="final greedy evaluation of the saved agent (95% CI)",
                marker="s",
                color="black",
            )
        )
    compare_curves_figure(
        path, {"training return": per_seed}, curve=curve, title=title, points=points
    )


def scores_figure(
    path,
    bars: list[Bar],
    *,
    title: str,
    xs: list[str],
    hues: list[str],
    hue_title: str | None = None,
    hue_labels: dict | None = None,
    x_labels: dict | None = None,
    references=(),
    ylabel: str | None = None,
    ylim=None,
):
    """Bars of mean greedy score with 95% CIs per x category (one colour per hue), each
    seed's score as a dot, the 200 line, and the paper's values as markers or lines.

    One bar per (x, hue): two bars on one spot are refused (ValueError naming them). A hue's
    legend entry is its words in `hue_labels`, else "hue_title: hue"; an x category's tick is its
    words in `x_labels`, else the category. With `ylim` the axis stays
    there and what lies outside it (a mean, a CI, a seed) is written beside its bar."""
    spots = [(b.x, b.hue) for b in bars]
    twice = sorted({s for s in spots if spots.count(s) > 1})
    if twice:
        raise ValueError(
            f"{title!r}: two or more bars on one (x, hue): {twice}; one bar must be one result"
        )
    hue_labels = hue_labels or {}
    words = {
        h: hue_labels.get(h) or (f"{hue_title}: {h}" if hue_title is not None else None)
        for h in hues
    }
    plt = _pyplot()
    fig, ax = plt.subplots(
        figsize=(min(20, max(6, 1.1 * len(xs) * max(1, len(hues)) ** 0.5 + 2)), 4.2)
    )
    width = 0.8 / len(hues)

    def position(x, hue=None):
        if x not in xs:
            return None
        j = hues.index(hue) if hue in hues else (len(hues) - 1) / 2
        return xs.index(x) - 0.4 + width * (j + 0.5)

    labelled = set()
    for b in bars:
        j = hues.index(b.hue)
        pos = position(b.x, b.hue)
        err = None if np.isnan(b.low) else [[b.mean - b.low], [b.high - b.mean]]
        ax.bar(
            pos,
            b.mean,
            width * 0.9,
            yerr=err,
            capsize=3,
            color=f"C{j}",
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
    ax.set_xticks(range(len(xs)))
    ax.set_xticklabels(
        [(x_labels or {}).get(x, x) for x in xs], rotation=20, ha="right", fontsize=8
    )
    ax.axhline(0, color="grey", lw=0.8)
    ax.axhline(SOLVED, color="grey", ls=":", lw=1, label=f"solved ({SOLVED:g})")
    draw_references(ax, references, position=position)
    if ylim is not None:
        ax.set_ylim(*ylim)
        title += (
            f"\n(y axis clipped to [{ylim[0]:g}, {ylim[1]:g}]: what lies outside is written as "
            "numbers)"
        )
    ax.set_ylabel(ylabel or "greedy return (mean over seeds, 95% CI)")
    ax.set_title(title, fontsize=10)
    ax.grid(alpha=0.3, axis="y")
    _legend(ax, first=[w for w in words.values() if w])
    atomic_write_figure(path, fig)
    plt.close(fig)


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
