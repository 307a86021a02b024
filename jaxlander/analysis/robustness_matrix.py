"""The robustness matrix: trained agents under every test condition -> CSV + heatmap.

A row is an AgentSource: a saved agent file, or a sweep cell's agents, one per training seed
(built by jaxlander.sweep.cell_agents). Each entry is the evaluation protocol (eval_protocol.py:
greedy, held-out env seeds), applied by the one rule of evaluate_population: each seed's agent
on its own evaluation seed; the entry is the mean over seeds with a 95% t-interval over the seed
means, or, for a row of one agent, the mean with a 95% t-interval over its episodes. Stateful
agents (the filtered ones) are reset per episode by `evaluate`. Conditions are make_env keyword
arguments; CONDITIONS holds the issue-5 set: clean, each of the paper's uncertainties, their
combination, and gymnasium's own wind at wind_power 15, which no agent trained on.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from jaxlander.env.forces import FORCE_REGIMES
from jaxlander.io import atomic_write_json, atomic_write_text
from jaxlander.stats import mean_ci

CONDITIONS: dict[str, dict] = {
    "clean": {},
    "noise_0.05": {"noise": 0.05},
    "noise_0.1": {"noise": 0.1},
    "failure_0.2": {"failure": 0.2},
    **{f"force_{name}": {"force": name} for name in FORCE_REGIMES},
    "combined": {"noise": 0.05, "failure": 0.2, "force": "regular_11"},
    "wind_15": {"enable_wind": True, "wind_power": 15.0},
}

# Where a row came from: a saved agent file (`--agents`) or a sweep cell's agents (`--cells`).
ABOUT = (
    "source",
    "sweep",
    "cell",
    "cell_label",
    "algorithm",
    "trained_in",
    "budget",
    "env_steps_per_seed",
)
COLUMNS = (
    "agent",
    "kind",
    "condition",
    "mean",
    "ci_low",
    "ci_high",
    "ci_over",
    "seeds",
    "seed_means",
    "episodes",
    "share_ge_200",
    "mean_length",
    "eval_seeds",
    *ABOUT,
    "wall_s",
    "path",
)
NUMBERS = ("mean", "ci_low", "ci_high", "share_ge_200", "mean_length", "wall_s")


@dataclass(frozen=True)
class AgentSource:
    """One row of the matrix: its label, the agent file of each training seed, the file or cell
    folder `path` records, and the ABOUT columns that say where the agents came from."""

    label: str
    agents: dict[int, Path]  # training seed -> agent file; each plays its own evaluation seed
    path: Path
    about: dict = field(default_factory=dict)


def select_conditions(names=None) -> dict[str, dict]:
    """The named conditions (all when None), in CONDITIONS order."""
    if names is None:
        return dict(CONDITIONS)
    unknown = [n for n in names if n not in CONDITIONS]
    if unknown or not names:
        raise ValueError(
            f"unknown condition(s) {unknown or names!r}; known: {', '.join(CONDITIONS)}"
        )
    return {n: CONDITIONS[n] for n in CONDITIONS if n in names}


def agent_label(path) -> str:
    return Path(path).name.removesuffix(".npz")


def agent_labels(paths) -> list[str]:
    """File stems; where stems repeat, prefixed by the run folder (".../RUN/agents/NAME.npz")."""
    stems = [agent_label(p) for p in paths]
    labels = [
        f"{Path(p).parent.parent.name}/{s}"
        if stems.count(s) > 1 and Path(p).parent.name == "agents"
        else s
        for p, s in zip(paths, stems)
    ]
    if len(set(labels)) != len(labels):
        raise ValueError(
            f"agent files must have distinct names (they label the matrix), got {labels}"
        )
    return labels


def file_sources(paths, seed: int = 0) -> list[AgentSource]:
    """Saved agent files, one row each, labelled by file name; each plays evaluation seed `seed`
    (as `evaluate --seed` does), so its interval is over that seed's episodes."""
    return [
        AgentSource(label, {seed: Path(p)}, Path(p), {"source": "file"})
        for p, label in zip(paths, agent_labels(paths))
    ]


def evaluate_row(
    agents: dict[int, object], condition: dict, *, episodes: int, num_envs: int | None
) -> dict:
    """The evaluation protocol for one row and condition: each seed's agent on its own held-out
    evaluation seed (evaluate_population); the mean over seeds with a 95% CI over the seed
    means, or with one seed its mean with a 95% CI over its episodes (`ci_over` says which)."""
    from jaxlander.train.eval_protocol import evaluate_population

    t0 = time.perf_counter()
    evals = evaluate_population(agents, episodes=episodes, num_envs=num_envs, **condition)
    seeds = sorted(evals)
    means = [evals[s].score.mean for s in seeds]
    score = evals[seeds[0]].score if len(seeds) == 1 else mean_ci(means)
    returns = np.concatenate([evals[s].returns for s in seeds])
    lengths = np.concatenate([evals[s].lengths for s in seeds])
    return {
        "mean": score.mean,
        "ci_low": score.low,
        "ci_high": score.high,
        "ci_over": "episodes" if len(seeds) == 1 else "seeds",
        "seeds": ";".join(map(str, seeds)),
        "seed_means": ";".join(f"{m:.4f}" for m in means),
        "episodes": episodes,
        "share_ge_200": float(np.mean(returns >= 200)),
        "mean_length": float(np.mean(lengths)),
        "eval_seeds": ";".join(str(evals[s].seed) for s in seeds),
        "wall_s": round(time.perf_counter() - t0, 2),
    }


def read_rows(path) -> list[dict]:
    """Rows of an existing robustness.csv (numbers as floats); [] when there is none or when it
    has other columns (a matrix of an earlier layout is not reused)."""
    import csv

    path = Path(path)
    if not path.is_file():
        return []
    with open(path) as f:
        reader = csv.DictReader(f)
        rows = list(reader)
    if tuple(reader.fieldnames or ()) != COLUMNS:
        return []
    for r in rows:
        for c in NUMBERS:
            r[c] = float(r[c])
        r["episodes"] = int(r["episodes"])
    return rows


def reusable(done, *, episodes: int) -> dict[tuple[str, str, str], dict]:
    """The rows of `done` a rerun keeps, by (recorded path, condition, seeds): same episodes, and
    a file or cell whose recorded path names it (an `<outside>/NAME`, which two folders can
    share, is evaluated again)."""
    from jaxlander.provenance import OUTSIDE

    return {
        (r["path"], r["condition"], r["seeds"]): r
        for r in done
        if r["episodes"] == episodes and not r["path"].startswith(OUTSIDE)
    }


def check_labels(sources: list[AgentSource]) -> None:
    """ValueError naming the labels given to more than one row (the same cell or file twice)."""
    labels = [s.label for s in sources]
    twice = sorted({x for x in labels if labels.count(x) > 1})
    if twice:
        raise ValueError(
            f"each row must have its own label; given more than once: {twice} "
            f"(the same cell or agent file named twice?)"
        )


def robustness_rows(
    sources: list[AgentSource],
    conditions: dict[str, dict],
    *,
    episodes: int = 100,
    num_envs: int | None = None,
    log=print,
    done=(),
    on_entry=None,
) -> list[dict]:
    """One row per (source, condition): the evaluation protocol's figures (evaluate_row). Rows
    in `done` with the same recorded path, condition, seeds and episodes are reused (see
    `reusable`), not re-evaluated; `on_entry(rows so far)` after each one evaluated. Paths are
    recorded by provenance.recorded_path."""
    from jaxlander.agents.saved import load_agent
    from jaxlander.provenance import recorded_path

    check_labels(sources)
    reuse = reusable(done, episodes=episodes)
    loaded = [
        {seed: load_agent(p) for seed, p in s.agents.items()} for s in sources
    ]  # all checked first
    rows = []
    for src, agents in zip(sources, loaded):
        path, seeds = recorded_path(src.path), ";".join(map(str, sorted(agents)))
        kind = next(iter(agents.values())).kind
        about = {c: src.about.get(c, "") for c in ABOUT}
        for name, condition in conditions.items():
            if (path, name, seeds) in reuse:
                rows.append({**reuse[(path, name, seeds)], "agent": src.label, **about})
                continue
            row = {
                "agent": src.label,
                "kind": kind,
                "condition": name,
                **about,
                "path": path,
                **evaluate_row(agents, condition, episodes=episodes, num_envs=num_envs),
            }
            rows.append(row)
            if on_entry:
                on_entry(rows)
            if log:
                log(
                    f"{src.label[:60]:60s} {name:18s} {row['mean']:8.1f} "
                    f"[{row['ci_low']:.1f}, {row['ci_high']:.1f}] over {row['ci_over']}"
                )
    return rows


def rows_csv(rows: list[dict]) -> str:
    from jaxlander.analysis.train_outputs import dict_rows_csv

    return dict_rows_csv(rows, COLUMNS)


def matrix(rows: list[dict]):
    """(agents, conditions, means (A, C)) in first-seen order; NaN where a cell is missing."""
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    conds = list(dict.fromkeys(r["condition"] for r in rows))
    m = np.full((len(agents), len(conds)), np.nan)
    for r in rows:
        m[agents.index(r["agent"]), conds.index(r["condition"])] = r["mean"]
    return agents, conds, m


def heatmap_figure(path, rows: list[dict], title: str | None = None):
    from jaxlander.analysis.plots import _pyplot
    from jaxlander.io import atomic_write_figure

    plt = _pyplot()
    agents, conds, m = matrix(rows)
    if title is None:
        episodes = sorted({int(r["episodes"]) for r in rows})
        title = (
            "greedy return: mean over a row's seeds, each seed's agent on its own held-out "
            f"episodes ({'/'.join(map(str, episodes))} per seed);\na row of one agent: the mean of "
            "its episodes"
        )
    fig, ax = plt.subplots(figsize=(1.0 + 0.85 * len(conds), 1.2 + 0.45 * len(agents)))
    im = ax.imshow(m, cmap="RdYlGn", vmin=-150, vmax=250, aspect="auto")
    for i in range(len(agents)):
        for j in range(len(conds)):
            if np.isfinite(m[i, j]):
                ax.text(j, i, f"{m[i, j]:.0f}", ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(conds)), conds, rotation=40, ha="right", fontsize=8)
    ax.set_yticks(range(len(agents)), agents, fontsize=8)
    ax.set_title(title, fontsize=9)
    fig.colorbar(im, ax=ax, fraction=0.03, pad=0.02)
    atomic_write_figure(path, fig)
    plt.close(fig)


def write_robustness(
    out_dir, rows: list[dict], conditions: dict[str, dict], title: str | None = None, **settings
) -> Path:
    """robustness.csv, robustness.png (titled `title`, else the matrix's protocol) and
    provenance.json under out_dir."""
    from jaxlander.provenance import provenance

    out = Path(out_dir)
    atomic_write_text(out / "robustness.csv", rows_csv(rows))
    heatmap_figure(out / "robustness.png", rows, title)
    atomic_write_json(out / "provenance.json", provenance(conditions=conditions, **settings))
    return out


def run_robustness(
    sources: list[AgentSource],
    out_dir,
    *,
    conditions=None,
    episodes: int = 100,
    num_envs: int | None = None,
    log=print,
    resume: bool = False,
) -> list[dict]:
    """The matrix, one row per source; with resume, entries already in out_dir/robustness.csv
    (same file or cell, condition, seeds and episodes) are kept instead of re-evaluated. The
    CSV is rewritten after each entry, so a killed run resumes where it stopped."""
    from jaxlander.provenance import recorded_path

    conds = select_conditions(conditions)
    t0 = time.perf_counter()
    csv_path = Path(out_dir) / "robustness.csv"
    done = read_rows(csv_path) if resume else []

    def so_far(rows):  # the entries so far, and those of `done` still to come
        have = {(r["path"], r["condition"], r["seeds"]) for r in rows}
        atomic_write_text(
            csv_path,
            rows_csv(
                rows + [d for d in done if (d["path"], d["condition"], d["seeds"]) not in have]
            ),
        )

    rows = robustness_rows(
        sources, conds, episodes=episodes, num_envs=num_envs, log=log, done=done, on_entry=so_far
    )
    kept = reusable(done, episodes=episodes)
    rows_of = [
        {
            "label": s.label,
            "path": recorded_path(s.path),
            **s.about,
            "agents": {str(k): recorded_path(p) for k, p in sorted(s.agents.items())},
        }
        for s in sources
    ]
    write_robustness(
        out_dir,
        rows,
        conds,
        sources=rows_of,
        episodes=episodes,
        reused_entries=sum(1 for r in rows if (r["path"], r["condition"], r["seeds"]) in kept),
        num_envs=num_envs,
        wall_time_s=round(time.perf_counter() - t0, 1),
    )
    return rows
