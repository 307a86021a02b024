"""Figures and tables of the issue-5 study (experiments.run_study's cache).

Each figure has one panel per algorithm and groups of bars per condition, one bar per agent
variant: the mean over training seeds of each seed's 100-episode greedy mean, a 95% CI over
seeds as the error bar, and each seed's mean as a dot. Training curves compare the clean
population with the one retrained under each condition (means of 100-episode blocks, CI
bands over seeds), as the paper's "trained Q" curves.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from jaxlander.analysis.plots import _pyplot
from jaxlander.io import atomic_write_figure, atomic_write_text
from jaxlander.stats import as_float

VARIANT_LABELS = {
    "vanilla": "vanilla (trained clean)",
    "retrained": "retrained in condition",
    "pomdp": "POMDP (integrated bins)",
    "pomdp-authors": "POMDP (authors' 10 points)",
    "filter": "filtered belief (Kalman)",
    "filter-blur": "Kalman mean, belief sd >= noise sd",
}
VARIANT_COLORS = {
    "vanilla": "tab:blue",
    "retrained": "tab:orange",
    "pomdp": "tab:green",
    "pomdp-authors": "tab:olive",
    "filter": "tab:purple",
    "filter-blur": "tab:pink",
}
ALGO_TITLES = {"sarsa": "Sarsa 5X4Y", "dqn": "DQN 128-128"}


def _panel(ax, cache: dict, algorithm: str, conditions, variants):
    width = 0.8 / len(variants)
    for j, var in enumerate(variants):
        for i, cond in enumerate(conditions):
            cell = cache.get(f"{algorithm}|{var}|{cond}")
            if cell is None:
                continue
            x = i - 0.4 + width * (j + 0.5)
            m, lo, hi = (
                as_float(cell[k])
                for k in ("mean_over_seeds", "ci_low_over_seeds", "ci_high_over_seeds")
            )
            err = None if not np.isfinite(lo) else [[m - lo], [hi - m]]
            ax.bar(
                x,
                m,
                width * 0.92,
                color=VARIANT_COLORS[var],
                yerr=err,
                capsize=2,
                label=VARIANT_LABELS[var]
                if i
                == next(k for k, c in enumerate(conditions) if f"{algorithm}|{var}|{c}" in cache)
                else None,
            )
            ax.scatter(
                np.full(len(cell["seed_means"]), x),
                cell["seed_means"],
                s=6,
                color="black",
                zorder=3,
            )
    ax.axhline(0, color="grey", lw=0.8)
    ax.axhline(200, color="grey", ls=":", lw=0.8)
    ax.set_xticks(range(len(conditions)), [c.replace("force_", "") for c in conditions], fontsize=8)
    ax.set_title(ALGO_TITLES.get(algorithm, algorithm), fontsize=10)
    ax.grid(axis="y", alpha=0.3)


def bars_figure(
    path, cache: dict, *, conditions, variants, title: str, algorithms=("sarsa", "dqn")
):
    plt = _pyplot()
    algorithms = [a for a in algorithms if any(k.startswith(a + "|") for k in cache)]
    if not algorithms:
        return None
    fig, axes = plt.subplots(
        1,
        len(algorithms),
        figsize=(1.2 + 1.3 * len(conditions) * len(algorithms), 4.2),
        squeeze=False,
        sharey=True,
    )
    for ax, algorithm in zip(axes[0], algorithms):
        _panel(ax, cache, algorithm, conditions, variants)
        ax.legend(
            fontsize=7,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.09),
            frameon=False,
            ncol=2 if len(conditions) > 2 else 1,
        )
    axes[0][0].set_ylabel("greedy return, 100 episodes per seed\n(mean over seeds, 95% CI)")
    fig.suptitle(title, fontsize=11)
    atomic_write_figure(path, fig)
    plt.close(fig)
    return path


def training_curves_figure(path, algorithm: str, runs: dict[str, Path]):
    """Training curves of the populations in runs {label: `train` output folder}."""
    from jaxlander.analysis.plots import compare_curves_figure
    from jaxlander.analysis.train_outputs import read_returns

    groups = {}
    for label, folder in runs.items():
        if (Path(folder) / "returns.csv").is_file():
            groups[label] = list(read_returns(folder).values())
    if len(groups) < 2:
        return None
    curve = "blocks" if algorithm == "sarsa" else "rolling"
    compare_curves_figure(
        path,
        groups,
        curve=curve,
        title=f"{ALGO_TITLES.get(algorithm, algorithm)} training: clean vs retrained",
    )
    return path


SUMMARY_COLUMNS = (
    "algorithm",
    "variant",
    "condition",
    "mean_over_seeds",
    "ci_low_over_seeds",
    "ci_high_over_seeds",
    "seed_means",
    "n_seeds",
    "paired_diff_vs_vanilla",
    "paired_diff_ci_low",
    "paired_diff_ci_high",
)


def paired_difference(cache: dict, cell: dict):
    """Mean and 95% CI over seeds of (this cell - vanilla in the same condition), seed by seed."""
    from jaxlander.stats import mean_ci

    base = cache.get(f"{cell['algorithm']}|vanilla|{cell['condition_name']}")
    if base is None or cell["variant"] == "vanilla":
        return None
    seeds = sorted(set(cell["per_seed"]) & set(base["per_seed"]))
    if not seeds:
        return None
    return mean_ci([cell["per_seed"][s]["mean"] - base["per_seed"][s]["mean"] for s in seeds])


def summary_csv(path, cache: dict):
    from jaxlander.analysis.train_outputs import csv_text

    rows = []
    for cell in cache.values():
        diff = paired_difference(cache, cell)
        paired = (
            ("", "", "")
            if diff is None
            else (f"{diff.mean:.2f}", f"{diff.low:.2f}", f"{diff.high:.2f}")
        )
        rows.append(
            (
                cell["algorithm"],
                cell["variant"],
                cell["condition_name"],
                f"{cell['mean_over_seeds']:.2f}",
                f"{as_float(cell['ci_low_over_seeds']):.2f}",
                f"{as_float(cell['ci_high_over_seeds']):.2f}",
                " ".join(f"{m:.1f}" for m in cell["seed_means"]),
                len(cell["seed_means"]),
                *paired,
            )
        )
    atomic_write_text(path, csv_text(list(SUMMARY_COLUMNS), rows))


def summary_markdown(path, cache: dict):
    """One table per algorithm: conditions x variants, mean over seeds [95% CI]."""
    from jaxlander.analysis.robustness_matrix import CONDITIONS

    lines = [
        "# Issue-5 study: greedy return, mean over training seeds 0-2 [95% CI over seeds]",
        "",
        "Each seed: 100 held-out greedy episodes. Generated from study.json by "
        "`python -m jaxlander.analysis.uncertainty`.",
        "",
    ]
    for algorithm in ("sarsa", "dqn"):
        cells = {k: c for k, c in cache.items() if c["algorithm"] == algorithm}
        if not cells:
            continue
        variants = [v for v in VARIANT_LABELS if any(c["variant"] == v for c in cells.values())]
        lines += [
            f"## {ALGO_TITLES[algorithm]}",
            "",
            "| condition | " + " | ".join(variants) + " |",
            "|---" * (len(variants) + 1) + "|",
        ]
        for cond in CONDITIONS:
            row = []
            for v in variants:
                c = cells.get(f"{algorithm}|{v}|{cond}")
                if c is None:
                    row.append("")
                    continue
                low, high = as_float(c["ci_low_over_seeds"]), as_float(c["ci_high_over_seeds"])
                row.append(f"{c['mean_over_seeds']:.1f} [{low:.0f}, {high:.0f}]")
            if any(row):
                lines.append(f"| {cond} | " + " | ".join(row) + " |")
        lines.append("")
    atomic_write_text(path, "\n".join(lines))


def write_figures(out_dir, cache: dict, train_dir) -> list[Path]:
    from jaxlander.analysis.uncertainty.study import (
        FORCE_CONDITIONS,
        NOISE_CONDITIONS,
        clean_agents,
    )

    out = Path(out_dir)
    made = [
        bars_figure(
            out / "noise.png",
            cache,
            conditions=("clean", *NOISE_CONDITIONS),
            variants=("vanilla", "retrained", "pomdp", "pomdp-authors", "filter", "filter-blur"),
            title="Noisy x observations: vanilla vs retrained vs belief agents",
        ),
        bars_figure(
            out / "failure.png",
            cache,
            conditions=("clean", "failure_0.2"),
            variants=("vanilla", "retrained"),
            title="Engine failure p = 0.2",
        ),
        bars_figure(
            out / "forces.png",
            cache,
            conditions=("clean", *FORCE_CONDITIONS),
            variants=("vanilla", "retrained"),
            title="Random force regimes",
        ),
        bars_figure(
            out / "combined.png",
            cache,
            conditions=("clean", "combined"),
            variants=("vanilla", "retrained", "filter"),
            title="Combined: noise 0.05 + failure 0.2 + regular_11 force",
        ),
    ]
    retrained = {
        "noise 0.05": "noise0.05",
        "noise 0.1": "noise0.1",
        "failure 0.2": "failure0.2",
        "combined": "combined",
        "medium force": "medium",
        "large force": "large",
    }
    for algorithm in ("sarsa", "dqn"):
        clean_dir = clean_agents(algorithm, train_dir)[1]
        runs = {"clean": Path(clean_dir or "-")}
        runs.update({label: Path(train_dir) / f"{algorithm}-{f}" for label, f in retrained.items()})
        made.append(training_curves_figure(out / f"training_{algorithm}.png", algorithm, runs))
    summary_csv(out / "summary.csv", cache)
    summary_markdown(out / "summary.md", cache)
    return [p for p in made if p is not None]
