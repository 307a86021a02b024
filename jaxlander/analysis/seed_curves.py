"""Training curves with one thin line per seed, in panels, on env steps or training episodes.

For runs whose seeds differ too much for a mean and a band to say anything (one seed that
falls to -1,500 flattens every other curve): each seed is its own line in its curve's colour,
a seed that ends below its first 100 episodes is drawn dash-dotted and named as diverged, the y
axis stays where the curves live (`ylim`), and a seed that leaves it is marked where it leaves
and named with the value it reaches. The paper's lines sit in the panel of the curve they
describe, in its colour.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from jaxlander.analysis.colors import hue_color
from jaxlander.analysis.curves import WINDOW, smooth
from jaxlander.analysis.plots import SOLVED, _pyplot
from jaxlander.io import atomic_write_figure
from jaxlander.stats import ends_below_start


@dataclass(frozen=True)
class SeedCurve:
    """One seed's training returns, and where they are drawn."""

    panel: str  # the axes it is drawn on
    hue: str  # its colour and legend entry, in words
    group: str  # the curve (cell) it belongs to: a Reference's `group` names it
    seed: int
    returns: np.ndarray  # (episodes,)
    steps: np.ndarray | None = (
        None  # (episodes,) env steps when each episode ended; None: x is the episode
    )


def _xy(c: SeedCurve, curve: str) -> tuple[np.ndarray, np.ndarray]:
    episodes, y = smooth(c.returns, curve)
    return (episodes if c.steps is None else np.asarray(c.steps)[episodes - 1]), y


def _seed_label(c: SeedCurve, y: np.ndarray, ylim, x_unit: str, x_left: float | None) -> str | None:
    """A seed's own legend entry when it diverged or leaves the axis; None for the others."""
    words = []
    if ends_below_start(c.returns, WINDOW):
        words.append(
            f"diverged (first {WINDOW} episodes {c.returns[:WINDOW].mean():.0f}, "
            f"last {WINDOW} {c.returns[-WINDOW:].mean():.0f})"
        )
    if x_left is not None:
        low = float(y.min()) < ylim[0]
        at = (
            f"{x_left / 1000:,.0f}k env steps"
            if x_unit == "env steps"
            else f"episode {x_left:,.0f}"
        )
        words.append(
            f"{'below' if low else 'above'} the axis from {at}, "
            f"{'down' if low else 'up'} to {(y.min() if low else y.max()):.0f}"
        )
    return f"{c.hue}, seed {c.seed}: " + "; ".join(words) if words else None


def draw(
    path,
    curves: list[SeedCurve],
    *,
    title: str,
    curve: str = "rolling",
    ylim=None,
    references=(),
    panel_titles: dict | None = None,
    x_label: str = "training episode",
    hline: float | None = SOLVED,
) -> None:
    """One axes per panel (shared y), one thin line per seed, the paper's `references`."""
    plt = _pyplot()
    panels = list(dict.fromkeys(c.panel for c in curves))
    hues = list(dict.fromkeys(c.hue for c in curves))
    colors = {h: hue_color(j, len(hues)) for j, h in enumerate(hues)}
    fig, axes = plt.subplots(
        1, len(panels), sharey=True, squeeze=False, figsize=(1.5 + 5 * len(panels), 4.4)
    )
    axes = dict(zip(panels, axes[0]))
    for c in curves:
        _draw_seed(axes[c.panel], c, curve, colors[c.hue], ylim)
    _draw_references(axes, references, {c.group: c for c in curves}, colors)
    for panel, ax in axes.items():
        _finish(ax, (panel_titles or {}).get(panel, panel), x_label, ylim, hline)
    next(iter(axes.values())).set_ylabel(
        f"mean of previous {WINDOW} episodes"
        if curve == "rolling"
        else "mean of 100-episode blocks"
    )
    if ylim is not None:
        title += (
            f"\n(y axis clipped to [{ylim[0]:g}, {ylim[1]:g}]; a triangle marks where a seed "
            "leaves it)"
        )
    fig.subplots_adjust(top=0.9 - 0.045 * (title.count("\n") + 1))
    fig.suptitle(title, fontsize=10, y=0.98, va="top")
    _one_legend(list(axes.values()), hues)
    atomic_write_figure(path, fig)
    plt.close(fig)


def _draw_seed(ax, c: SeedCurve, curve: str, color: str, ylim) -> None:
    """A thin line; dash-dotted and named when it diverged, marked where it leaves `ylim`."""
    x, y = _xy(c, curve)
    outside = (
        np.flatnonzero((y < ylim[0]) | (y > ylim[1])) if ylim is not None else np.array([], int)
    )
    x_left = float(x[outside[0]]) if outside.size else None
    own = _seed_label(c, y, ylim, "env steps" if c.steps is not None else "episodes", x_left)
    ax.plot(
        x,
        y,
        color=color,
        lw=0.9,
        alpha=0.85,
        ls="-." if own and "diverged" in own else "-",
        label=own or f"{c.hue} (each seed one line)",
    )
    if x_left is not None:
        edge = ylim[0] if y[outside[0]] < ylim[0] else ylim[1]
        ax.scatter(
            [x_left],
            [edge],
            marker="v" if edge == ylim[0] else "^",
            s=45,
            color=color,
            edgecolor="black",
            zorder=4,
            clip_on=False,
        )


def _draw_references(axes: dict, references, groups: dict, colors: dict) -> None:
    """The paper's lines: one naming a curve (`group`) in that curve's panel and colour, the
    others in every panel."""
    for ref in references:
        if ref.y is None:
            continue
        of = groups.get(ref.group)
        for panel, ax in axes.items():
            if of is None or of.panel == panel:
                ax.axhline(
                    ref.y,
                    color=colors[of.hue] if of else "black",
                    ls="--",
                    lw=1.3,
                    label=ref.label,
                    zorder=2.5,
                )


def _finish(ax, title: str, x_label: str, ylim, hline) -> None:
    from matplotlib.ticker import FuncFormatter

    if hline is not None:
        ax.axhline(hline, color="grey", ls=":", lw=1, label=f"solved ({hline:g})")
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.set_title(title, fontsize=9)
    ax.set_xlabel(x_label)
    if x_label.startswith("env steps"):
        ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v / 1000:,.0f}k" if v else "0"))
    ax.grid(alpha=0.3)


def _one_legend(axes: list, hues: list[str]) -> None:
    """One legend for every panel, right of the last, each entry once: the curves, then the
    seeds named on their own, then the paper's lines and the rest."""
    entries = {}
    for ax in axes:
        for handle, label in zip(*ax.get_legend_handles_labels()):
            entries.setdefault(label, handle)
    rank = {f"{h} (each seed one line)": 0 for h in hues} | {
        lb: 1 for lb in entries if ", seed " in lb
    }
    entries = dict(sorted(entries.items(), key=lambda e: rank.get(e[0], 2)))
    axes[-1].legend(
        list(entries.values()),
        list(entries),
        fontsize=7.5,
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        borderaxespad=0.0,
        frameon=False,
    )
