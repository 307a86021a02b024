"""gymnasium's hand-written LunarLander controller under every test condition: a reference row.

python -m jaxlander.analysis.heuristic_matrix --out DIR [--conditions a,b] [--seeds 0-2]
    [--episodes 100]

The controller (env/heuristic.py: gymnasium's lunar_lander.heuristic, batched) is a PD law on
the observation, tuned by hand for the clean env; it needs no training and sees what an agent
sees (the noisy x where there is noise). Under a condition where this controller and every
trained agent fall short, the shortfall says something about the condition, not only about the
agents. It plays the evaluation protocol of the robustness matrix (evaluate_row): for each
"seed" S, 100 greedy episodes on evaluation seed S, the episodes a trained agent of training
seed S plays, so its entries sit beside the generalist's (seeds 0-2) episode for episode.
"""

from __future__ import annotations

import argparse
import sys
import time

from jaxlander.analysis.robustness_matrix import (
    ABOUT,
    CONDITIONS,
    evaluate_row,
    select_conditions,
    write_robustness,
)
from jaxlander.arguments import parse_seeds, positive_int
from jaxlander.io import folder_error, written

LABEL = "gymnasium heuristic controller (hand-written, no training)"


def heuristic_rows(conditions: dict[str, dict], seeds, episodes: int, log=print) -> list[dict]:
    from jaxlander.env.heuristic import HeuristicAgent

    controller = HeuristicAgent()
    about = {**{column: "" for column in ABOUT}, "source": "controller", "path": ""}
    rows = []
    for name, condition in conditions.items():
        agents = {seed: controller for seed in seeds}
        row = evaluate_row(agents, condition, episodes=episodes, num_envs=None)
        rows.append({"agent": LABEL, "kind": "heuristic", "condition": name, **about, **row})
        log(
            f"{name:18s} {row['mean']:8.1f} [{row['ci_low']:.1f}, {row['ci_high']:.1f}] "
            f"share>=200 {row['share_ge_200']:.2f}, mean length {row['mean_length']:.0f}"
        )
    return rows


def parse_args(argv):
    p = argparse.ArgumentParser(
        prog="python -m jaxlander.analysis.heuristic_matrix",
        description="Score gymnasium's hand-written controller under the robustness matrix's "
        "conditions; writes DIR/robustness.csv, robustness.png and provenance.json.",
    )
    p.add_argument("--out", required=True, help="output folder")
    p.add_argument(
        "--conditions",
        default=",".join(CONDITIONS),
        help=f"comma-separated, from: {', '.join(CONDITIONS)} (default all)",
    )
    p.add_argument(
        "--seeds", type=parse_seeds, default=(0, 1, 2), help="evaluation seeds (default 0-2)"
    )
    p.add_argument(
        "--episodes", type=positive_int, default=100, help="episodes per seed (default 100)"
    )
    return p.parse_args(argv)


def main(argv=None) -> int:
    args = parse_args(sys.argv[1:] if argv is None else argv)
    try:
        conditions = select_conditions([c.strip() for c in args.conditions.split(",")])
    except ValueError as e:
        print(f"error: {e}", file=sys.stderr)
        return 2
    why = folder_error(args.out)
    if why:
        print(f"error: {why}", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    rows = heuristic_rows(conditions, args.seeds, args.episodes)
    title = (
        f"gymnasium's hand-written controller (no training), greedy: mean over the episodes of "
        f"evaluation seeds {','.join(map(str, args.seeds))}\n({args.episodes} per seed, the "
        "episodes the trained agents of those seeds play)"
    )
    return written(
        lambda: write_robustness(
            args.out,
            rows,
            conditions,
            title=title,
            seeds=args.seeds,
            episodes=args.episodes,
            wall_time_s=round(time.perf_counter() - t0, 1),
        ),
        f"heuristic -> {args.out}/robustness.csv",
    )


if __name__ == "__main__":
    sys.exit(main())
