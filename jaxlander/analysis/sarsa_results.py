"""The Sarsa deliverables from finished runs: random baseline, figures, the chosen saved agent.

    python -m jaxlander.analysis.sarsa_results random --episodes 10000 --seeds 0,1,2
    python -m jaxlander.analysis.sarsa_results figures
    python -m jaxlander.analysis.sarsa_results agent [--run DIR --name NAME]
    python -m jaxlander.analysis.sarsa_results curves results/sarsa/5x4y [more run folders]

Runs live under results/sarsa/<scheme>/ (written by `python -m jaxlander train sarsa`).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np

from jaxlander.analysis.train_outputs import csv_text, read_returns, returns_csv
from jaxlander.arguments import documented_parser
from jaxlander.io import atomic_write_json, atomic_write_text
from jaxlander.provenance import provenance

ROOT = Path("results")
SARSA = ROOT / "sarsa"
ENVS_PER_SEED = 4


def run_random(seeds, episodes: int) -> None:
    """results/sarsa/random/: the random baseline's training returns (returns.csv, as `train`
    writes it) on the training env seeds, ENVS_PER_SEED sub-envs per seed."""
    from jaxlander.env.options import EnvOptions
    from jaxlander.train.random_baseline import train_random

    result = train_random(seeds, episodes=episodes, num_envs=ENVS_PER_SEED, env=EnvOptions())
    out = SARSA / "random"
    atomic_write_text(out / "returns.csv", returns_csv(result))
    atomic_write_json(
        out / "provenance.json",
        provenance(
            seeds=list(seeds),
            episodes=episodes,
            envs_per_seed=ENVS_PER_SEED,
            actions="uniform, from np.random.default_rng([seed, 1]) (train/random_baseline.py)",
            wall_time_s=round(result.wall_time_s, 2),
            env_steps=result.env_steps,
            mean_return={str(run.seed): float(run.episodes.ret.mean()) for run in result.runs},
        ),
    )


def returns_by_seed(folder: Path) -> dict[int, np.ndarray]:
    """A run folder's training returns.csv as {seed: returns in episode order}, seeds sorted."""
    return dict(sorted(read_returns(folder).items()))


def returns_of_seeds(folder: Path) -> list[np.ndarray]:
    """A run folder's training returns, one array per seed, seeds sorted."""
    return list(returns_by_seed(folder).values())


def figure(path: Path, names: list[str], title: str) -> None:
    from jaxlander.analysis.plots import compare_curves_figure

    groups, sources = {}, {}
    for name in names:
        folder = SARSA / name
        if (folder / "returns.csv").is_file():
            groups[name] = returns_of_seeds(folder)
            prov = json.loads((folder / "provenance.json").read_text())
            sources[name] = {
                k: prov.get(k) for k in ("command", "git_revision", "seeds", "wall_time_s", "date")
            }
    compare_curves_figure(path, groups, curve="blocks", title=title)
    atomic_write_json(
        path.with_suffix(".json"),
        provenance(
            figure=path.name,
            curve="means of 100-episode blocks, mean over seeds, 95% t-interval band",
            sources=sources,
            missing=[n for n in names if n not in groups],
        ),
    )


def run_figures() -> None:
    figure(
        SARSA / "ours_vs_naive_vs_random.png",
        ["5x4y", "naive", "random"],
        "Sarsa: 5x4y vs naive discretisation vs random",
    )
    figure(
        SARSA / "schemes.png",
        ["5x4y", "7x5y", "3x3y", "1x1y", "naive"],
        "Sarsa: discretisation schemes",
    )


def block_stats(returns: np.ndarray, block: int = 100) -> dict[str, float]:
    """What a training curve of 100-episode block means says: its best block (the kind of
    figure a single-run paper reports), its last block, and the mean of the last 10 blocks."""
    n = returns.size // block
    blocks = returns[: n * block].reshape(n, block).mean(axis=1)
    return {
        "best_block": float(blocks.max()),
        "best_block_index": int(blocks.argmax()),
        "last_block": float(blocks[-1]),
        "last_10_blocks": float(blocks[-10:].mean()),
    }


def run_curves(folders: list[Path], out: Path) -> list[dict]:
    """One row per run folder and seed: block_stats of its training curve beside its held-out
    greedy score (evaluation.json), written to `out` (CSV) with provenance beside it."""
    rows = []
    for folder in folders:
        ev = json.loads((folder / "evaluation.json").read_text())
        for seed, rets in returns_by_seed(folder).items():
            rows.append(
                {
                    "run": str(folder),
                    "seed": seed,
                    "episodes": rets.size,
                    **block_stats(rets),
                    "greedy_heldout": ev["per_seed"][str(seed)]["mean"],
                }
            )
    cols = list(rows[0]) if rows else ["run"]
    atomic_write_text(
        out,
        csv_text(
            cols,
            ([r[c] if not isinstance(r[c], float) else f"{r[c]:.2f}" for c in cols] for r in rows),
        ),
    )
    atomic_write_json(
        out.with_suffix(".json"),
        provenance(
            table=out.name,
            runs=[str(f) for f in folders],
            columns="best/last 100-episode block mean of the training returns, mean of the last 10 "
            "blocks, and the held-out greedy mean over 100 episodes",
        ),
    )
    return rows


def run_agent(scheme: str = "5x4y", run: Path | None = None, name: str | None = None) -> None:
    """Copy the seed with the best held-out greedy mean of a run folder (default
    results/sarsa/<scheme>) to results/agents/<name>.npz (default sarsa-<scheme>)."""
    folder = run or SARSA / scheme
    ev = json.loads((folder / "evaluation.json").read_text())
    scores = {seed: d["mean"] for seed, d in ev["per_seed"].items()}
    best = max(scores, key=scores.get)
    dest = ROOT / "agents" / f"{name or 'sarsa-' + scheme}.npz"
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.name}.tmp")
    shutil.copyfile(folder / ev["agent_files"][best], tmp)
    tmp.replace(dest)
    train_prov = json.loads((folder / "provenance.json").read_text())
    atomic_write_json(
        dest.with_suffix(".json"),
        provenance(
            agent=dest.name,
            chosen_seed=int(best),
            choice="the seed with the highest greedy mean over its 100 held-out evaluation "
            "episodes",
            per_seed=ev["per_seed"],
            mean_over_seeds=ev["mean_over_seeds"],
            ci_over_seeds=[ev["ci_low_over_seeds"], ev["ci_high_over_seeds"]],
            source=str(folder / ev["agent_files"][best]),
            training={
                k: train_prov.get(k)
                for k in ("command", "git_revision", "seeds", "wall_time_s", "date")
            },
        ),
    )


def main(argv=None) -> int:
    from jaxlander.arguments import parse_seeds
    from jaxlander.provenance import pin_revision

    pin_revision()  # the code this command started with, whatever HEAD is when it finishes

    p = documented_parser("python -m jaxlander.analysis.sarsa_results", __doc__)
    sub = p.add_subparsers(dest="what", required=True)
    r = sub.add_parser("random")
    r.add_argument("--episodes", type=int, default=10_000)
    r.add_argument("--seeds", type=parse_seeds, default=(0, 1, 2))
    sub.add_parser("figures")
    a = sub.add_parser("agent")
    a.add_argument("--scheme", default="5x4y")
    a.add_argument(
        "--run", type=Path, default=None, help="run folder (default results/sarsa/SCHEME)"
    )
    a.add_argument(
        "--name", default=None, help="agent file name without .npz (default sarsa-SCHEME)"
    )
    c = sub.add_parser("curves", help="training-curve block statistics beside held-out scores")
    c.add_argument("folders", nargs="+", type=Path, help="run folders of `train sarsa`")
    c.add_argument("--out", type=Path, default=SARSA / "curve_stats.csv")
    args = p.parse_args(argv)
    if args.what == "random":
        run_random(args.seeds, args.episodes)
    elif args.what == "figures":
        run_figures()
    elif args.what == "curves":
        for row in run_curves(args.folders, args.out):
            print(
                f"{row['run']} seed {row['seed']}: best block {row['best_block']:.1f}, last 10 "
                f"blocks {row['last_10_blocks']:.1f}, held-out greedy {row['greedy_heldout']:.1f}"
            )
    else:
        run_agent(args.scheme, args.run, args.name)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
