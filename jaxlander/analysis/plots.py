"""Figures. matplotlib is imported inside the functions (headless Agg backend).

Every line and marker carries a label, and legends sit outside the axes (right of them), so
they never cover a curve. The paper's own values are drawn on the same axes where a figure
reproduces one of its figures (`Reference`): a reader sees agreement or disagreement at once.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from jaxlander.analysis.colors import hue_color
from jaxlander.analysis.curves import BLOCK, WINDOW, band, block_for
from jaxlander.analysis.score_bars import Bar, draw_bars, refuse_two_bars_on_one_spot
from jaxlander.io import atomic_write_figure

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


def _draw_groups(ax, groups, *, curve: str, block: int, named: bool) -> tuple[dict, bool]:
    """One line per group (mean over its seeds with `block` episodes or more) with a 95% CI band
    when it has 2 seeds or more; `named`: each label says what the curve is (the y axis then
    says only "return"). Returns ({group: its line's colour}, whether a band was drawn)."""
    colors, banded = {}, False
    many = len(groups) > 10  # the axes' 10-colour cycle would repeat: a tab20 colour each
    for j, (label, per_seed) in enumerate(groups.items()):
        per_seed = [
            np.asarray(r) for r in per_seed if len(r) >= (block if curve == "blocks" else 1)
        ]
        if not per_seed:
            continue
        x, mean, lo, hi = band(per_seed, curve, block)
        seeds = "seed" if len(per_seed) == 1 else "seeds"
        what = f": {_ylabel(curve, block)}" if named else ""
        style = {"color": hue_color(j, len(groups))} if many else {}
        (line,) = ax.plot(
            x,
            mean,
            label=f"{label}{what} (n={len(per_seed)} {seeds})",
            lw=1.4,
            **style,
        )
        colors[label] = line.get_color()
        if len(per_seed) > 1:
            ax.fill_between(x, lo, hi, color=line.get_color(), alpha=0.2, lw=0)
            banded = True
    return colors, banded


def _block_note(curve: str, block: int) -> str:
    """The title's note when a 'blocks' curve is not of the paper's 100-episode blocks."""
    if curve != "blocks" or block == BLOCK:
        return ""
    if block == 1:
        return "\n(each episode's return: fewer than 20 episodes)"
    return f"\n(means of {block}-episode blocks: fewer than {BLOCK} episodes)"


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
    colors, banded = _draw_groups(ax, groups, curve=curve, block=block, named=bool(points))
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
    ax.set_xlabel("training episode")
    ax.set_ylabel("return" if points else _ylabel(curve, block))
    ax.set_title(title + _block_note(curve, block), fontsize=10)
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
    refuse_two_bars_on_one_spot(bars, title)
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

    draw_bars(ax, bars, hues=hues, words=words, position=position, width=width, ylim=ylim)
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
