"""What `train` writes under its --out folder, every file atomically.

returns.csv        seed, episode, return, length, truncated, env_steps (every episode); trained
                   under a condition mixture, also noise, failure, force: the condition the
                   episode ran in. Written by returns_csv (for train, sweep cells and the
                   random baseline alike), read by read_returns / read_returns_columns
evaluations.csv    greedy evaluations during training, if the trainer made any
evaluation.json    final greedy evaluation per seed and the across-seed mean with 95% CI
curve.png          the paper's curve ("blocks": means of 100-episode blocks; "rolling":
                   mean of the previous 100 episodes), mean over seeds with a 95% CI band,
                   beside the greedy evaluations (during training, and the final one) with CIs
agents/NAME-seedK.npz   each seed's saved agent (load with jaxlander.load_agent)
config.json, provenance.json
"""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from jaxlander.agents.saved import save_agent_object
from jaxlander.io import atomic_write_json, atomic_write_text
from jaxlander.provenance import provenance
from jaxlander.stats import mean_ci
from jaxlander.train.result import TrainResult

CURVES = ("blocks", "rolling")


def csv_text(header: list[str], rows) -> str:
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(header)
    writer.writerows(rows)
    return buffer.getvalue()


def dict_rows_csv(rows: list[dict], columns) -> str:
    """`columns` of each row as CSV, floats to 4 decimals."""

    def fmt(v):
        return f"{v:.4f}" if isinstance(v, float) else v

    return csv_text(list(columns), ([fmt(r[c]) for c in columns] for r in rows))


RETURNS_COLUMNS = ["seed", "episode", "return", "length", "truncated", "env_steps"]
CONDITION_COLUMNS = ["noise", "failure", "force"]  # under a mixture: the episode's condition


def returns_rows(result: TrainResult, conditions: bool = False):
    """returns.csv's rows: RETURNS_COLUMNS, and with `conditions` CONDITION_COLUMNS after them."""
    for run in result.runs:
        ep = run.episodes
        for i in range(ep.ret.size):
            row = (
                run.seed,
                i,
                f"{ep.ret[i]:.4f}",
                int(ep.length[i]),
                int(ep.truncated[i]),
                int(ep.end_step[i]),
            )
            if conditions:
                row += (f"{ep.noise[i]:.6g}", f"{ep.failure[i]:.6g}", str(ep.force[i]))
            yield row


def returns_csv(result: TrainResult) -> str:
    """returns.csv of a run; the condition columns when it trained under a mixture."""
    conditions = bool(result.env_options.get("mixture"))
    header = RETURNS_COLUMNS + (CONDITION_COLUMNS if conditions else [])
    return csv_text(header, returns_rows(result, conditions))


NOT_NUMBERS = ("seed", "force")  # the key of every column; a mixture episode's regime name


def read_returns_columns(path) -> dict[str, dict[int, np.ndarray]]:
    """{column: {seed: values in episode order}} of one returns.csv file: every column but the
    seed and the force name, as floats (older files have fewer columns); seeds in file order."""
    per_seed: dict[str, dict[int, list[float]]] = {}
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            seed = int(row["seed"])
            for column, value in row.items():
                if column not in NOT_NUMBERS:
                    per_seed.setdefault(column, {}).setdefault(seed, []).append(float(value))
    return {
        column: {seed: np.array(values) for seed, values in seeds.items()}
        for column, seeds in per_seed.items()
    }


def read_returns(folder, column: str = "return") -> dict[int, np.ndarray]:
    """{seed: one column of the returns.csv in a run or cell folder, in episode order}: the
    training returns, or e.g. "env_steps" (the seed's env steps when each episode ended); {}
    when the folder has no returns.csv."""
    path = Path(folder) / "returns.csv"
    if not path.is_file():
        return {}
    return read_returns_columns(path).get(column, {})


def evaluation_summary(final_evals: dict) -> dict:
    """Per-seed greedy scores and the across-seed mean with its 95% CI (over per-seed means)."""
    per_seed = {str(seed): ev.as_dict() for seed, ev in sorted(final_evals.items())}
    means = [ev.score.mean for _, ev in sorted(final_evals.items())]
    across = mean_ci(means)
    return {
        "per_seed": per_seed,
        "seed_means": means,
        "mean_over_seeds": across.mean,
        "ci_low_over_seeds": across.low,
        "ci_high_over_seeds": across.high,
        "seeds_solved": int(sum(m >= 200 for m in means)),
        "protocol": "greedy, 100 episodes per seed unless stated, held-out env seeds, "
        "95% t-interval",
    }


def write_training_outputs(
    out_dir, result: TrainResult, *, final_evals: dict, curve: str, name: str
) -> dict:
    """Write everything about one training run; returns the evaluation summary."""
    if curve not in CURVES:
        raise ValueError(f"curve must be one of {CURVES}, got {curve!r}")
    out = Path(out_dir)
    atomic_write_text(out / "returns.csv", returns_csv(result))
    evals = [dict(seed=run.seed, **e) for run in result.runs for e in run.evaluations]
    if evals:
        keys = sorted({k for e in evals for k in e})
        atomic_write_text(
            out / "evaluations.csv", csv_text(keys, ([e.get(k, "") for k in keys] for e in evals))
        )
    agent_files = {}
    for run in result.runs:
        path = save_agent_object(out / "agents" / f"{name}-seed{run.seed}.npz", run.agent)
        agent_files[str(run.seed)] = str(path.relative_to(out))
    summary = evaluation_summary(final_evals)
    summary["agent_files"] = agent_files
    atomic_write_json(out / "evaluation.json", summary)
    atomic_write_json(
        out / "config.json",
        {"algorithm": result.algorithm, "config": result.config, "env_options": result.env_options},
    )
    atomic_write_json(
        out / "provenance.json",
        provenance(
            seeds=list(result.seeds),
            wall_time_s=round(result.wall_time_s, 2),
            env_steps=result.env_steps,
            backend=result.backend,
            **result.extra,
        ),
    )
    from jaxlander.analysis.plots import training_curve_figure

    during, finals = curve_evaluations(result, final_evals)
    training_curve_figure(
        out / "curve.png",
        [run.episodes.ret for run in result.runs],
        curve=curve,
        title=f"{name}: {len(result.runs)} seed(s)",
        evaluations=during,
        finals=finals,
    )
    return summary


def curve_evaluations(result: TrainResult, final_evals: dict) -> tuple[list[dict], list[dict]]:
    """The greedy evaluations to draw on curve.png, x = training episodes at the time: those
    made during training (evaluations.csv), and each seed's final evaluation, placed where its
    saved agent's parameters come from (DQN keeps its best-evaluated ones) or at the end."""
    during = [
        {"x": e["train_episodes"], **e}
        for run in result.runs
        for e in run.evaluations
        if "train_episodes" in e and "mean" in e
    ]
    finals = []
    for run in result.runs:
        ev = final_evals.get(run.seed)
        if ev is None:
            continue
        source = (getattr(run.agent, "info", None) or {}).get("evaluation") or {}
        x = source.get("train_episodes", run.episodes.ret.size)
        finals.append({"x": x, **ev.as_dict()})
    return during, finals
