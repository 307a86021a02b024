"""The robustness matrix: every saved agent under every test condition -> CSV + heatmap.

Each cell is the evaluation protocol (evaluate.py: greedy, held-out env seeds, mean with a 95%
t-interval over episodes). Stateful agents (the filtered ones) are reset per episode by
`evaluate`. Conditions are make_env keyword arguments; CONDITIONS holds the issue-5 set:
clean, each of the paper's uncertainties, their combination, and gymnasium's own wind at
wind_power 15, which no agent trained on.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from jaxlander.env.forces import FORCE_REGIMES
from jaxlander.io import atomic_write_json, atomic_write_text

CONDITIONS: dict[str, dict] = {
    "clean": {},
    "noise_0.05": {"noise": 0.05},
    "noise_0.1": {"noise": 0.1},
    "failure_0.2": {"failure": 0.2},
    **{f"force_{name}": {"force": name} for name in FORCE_REGIMES},
    "combined": {"noise": 0.05, "failure": 0.2, "force": "regular_11"},
    "wind_15": {"enable_wind": True, "wind_power": 15.0},
}

COLUMNS = ("agent", "kind", "condition", "mean", "ci_low", "ci_high", "episodes", "share_ge_200",
           "mean_length", "eval_seed", "wall_s", "path")


def select_conditions(names=None) -> dict[str, dict]:
    """The named conditions (all when None), in CONDITIONS order."""
    if names is None:
        return dict(CONDITIONS)
    unknown = [n for n in names if n not in CONDITIONS]
    if unknown or not names:
        raise ValueError(f"unknown condition(s) {unknown or names!r}; known: {', '.join(CONDITIONS)}")
    return {n: CONDITIONS[n] for n in CONDITIONS if n in names}


def agent_label(path) -> str:
    return Path(path).name.removesuffix(".npz")


def agent_labels(paths) -> list[str]:
    """File stems; where stems repeat, prefixed by the run folder (".../RUN/agents/NAME.npz")."""
    stems = [agent_label(p) for p in paths]
    labels = [f"{Path(p).parent.parent.name}/{s}" if stems.count(s) > 1 and Path(p).parent.name == "agents"
              else s for p, s in zip(paths, stems)]
    if len(set(labels)) != len(labels):
        raise ValueError(f"agent files must have distinct names (they label the matrix), got {labels}")
    return labels


def evaluate_cell(agent, condition: dict, *, episodes: int, seed: int, num_envs: int | None) -> dict:
    from jaxlander.train.evaluate import evaluate

    t0 = time.perf_counter()
    result = evaluate(agent, episodes=episodes, seed=seed, num_envs=num_envs, **condition)
    d = result.as_dict()
    return {"mean": d["mean"], "ci_low": d["ci_low"], "ci_high": d["ci_high"], "episodes": d["episodes"],
            "share_ge_200": d["share_ge_200"], "mean_length": d["mean_length"], "eval_seed": seed,
            "wall_s": round(time.perf_counter() - t0, 2)}


def read_rows(path) -> list[dict]:
    """Rows of an existing robustness.csv (numbers as floats), [] when there is none."""
    import csv

    path = Path(path)
    if not path.is_file():
        return []
    with open(path) as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for c in ("mean", "ci_low", "ci_high", "share_ge_200", "mean_length", "wall_s"):
            r[c] = float(r[c])
        r["episodes"], r["eval_seed"] = int(r["episodes"]), int(r["eval_seed"])
    return rows


def reusable(done, *, episodes: int, seed: int) -> dict[tuple[str, str], dict]:
    """The rows of `done` a rerun keeps, by (recorded agent path, condition): same episodes and
    eval seed, and an agent file whose recorded path names it (an `<outside>/NAME`, which two
    folders can share, is evaluated again)."""
    from jaxlander.provenance import OUTSIDE

    return {(r["path"], r["condition"]): r for r in done
            if r["episodes"] == episodes and r["eval_seed"] == seed and not r["path"].startswith(OUTSIDE)}


def robustness_rows(agent_paths, conditions: dict[str, dict], *, episodes: int = 100, seed: int = 0,
                    num_envs: int | None = None, log=print, done=()) -> list[dict]:
    """One row per (agent, condition): the evaluation protocol's figures. Rows in `done` with
    the same agent file, condition, episodes and eval seed are reused (see `reusable`), not
    re-evaluated. The file is recorded by provenance.recorded_path."""
    from jaxlander.agents.saved import load_agent
    from jaxlander.provenance import recorded_path

    paths = [Path(p) for p in agent_paths]
    labels = agent_labels(paths)
    reuse = reusable(done, episodes=episodes, seed=seed)
    agents = [load_agent(path) for path in paths]  # every file is checked before any cell runs
    rows = []
    for path, label, agent in zip(paths, labels, agents):
        for name, condition in conditions.items():
            if (recorded_path(path), name) in reuse:
                rows.append({**reuse[(recorded_path(path), name)], "agent": label})
                continue
            row = {"agent": label, "kind": agent.kind, "condition": name,
                   **evaluate_cell(agent, condition, episodes=episodes, seed=seed, num_envs=num_envs),
                   "path": recorded_path(path)}
            rows.append(row)
            if log:
                log(f"{label:28s} {name:18s} {row['mean']:8.1f} [{row['ci_low']:.1f}, {row['ci_high']:.1f}]")
    return rows


def rows_csv(rows: list[dict]) -> str:
    from jaxlander.analysis.outputs import csv_text

    def fmt(v):
        return f"{v:.4f}" if isinstance(v, float) else v

    return csv_text(list(COLUMNS), ([fmt(r[c]) for c in COLUMNS] for r in rows))


def matrix(rows: list[dict]):
    """(agents, conditions, means (A, C)) in first-seen order; NaN where a cell is missing."""
    agents = list(dict.fromkeys(r["agent"] for r in rows))
    conds = list(dict.fromkeys(r["condition"] for r in rows))
    m = np.full((len(agents), len(conds)), np.nan)
    for r in rows:
        m[agents.index(r["agent"]), conds.index(r["condition"])] = r["mean"]
    return agents, conds, m


def heatmap_figure(path, rows: list[dict], title: str = "greedy return (mean of 100 episodes)"):
    from jaxlander.io import atomic_write_figure
    from jaxlander.analysis.plots import _pyplot

    plt = _pyplot()
    agents, conds, m = matrix(rows)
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


def write_robustness(out_dir, rows: list[dict], conditions: dict[str, dict], **settings) -> Path:
    """robustness.csv, robustness.png and provenance.json under out_dir."""
    from jaxlander.provenance import provenance

    out = Path(out_dir)
    atomic_write_text(out / "robustness.csv", rows_csv(rows))
    heatmap_figure(out / "robustness.png", rows)
    atomic_write_json(out / "provenance.json", provenance(conditions=conditions, **settings))
    return out


def run_robustness(agent_paths, out_dir, *, conditions=None, episodes: int = 100, seed: int = 0,
                   num_envs: int | None = None, log=print, resume: bool = False) -> list[dict]:
    """The matrix; with resume, cells already in out_dir/robustness.csv (same agent file,
    condition, episodes and eval seed) are kept instead of re-evaluated."""
    conds = select_conditions(conditions)
    t0 = time.perf_counter()
    done = read_rows(Path(out_dir) / "robustness.csv") if resume else []
    rows = robustness_rows(agent_paths, conds, episodes=episodes, seed=seed, num_envs=num_envs, log=log,
                           done=done)
    kept = reusable(done, episodes=episodes, seed=seed)
    write_robustness(out_dir, rows, conds, agents=[str(p) for p in agent_paths], episodes=episodes,
                     reused_cells=sum(1 for r in rows if (r["path"], r["condition"]) in kept),
                     eval_seed=seed, num_envs=num_envs, wall_time_s=round(time.perf_counter() - t0, 1))
    return rows
