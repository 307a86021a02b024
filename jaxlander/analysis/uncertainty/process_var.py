"""python -m jaxlander.analysis.uncertainty.process_var: choose the Kalman filter's process \
variance.

Runs gymnasium's heuristic and the random agent on clean LunarLander-v3, adds synthetic x noise
(so the true x is known), scores each candidate process variance (RMSE, calibration) and writes
every row and the chosen value to OUT (default results/uncertainty/filter_process_var.json).
"""

from __future__ import annotations

import time
from pathlib import Path

from jaxlander.arguments import documented_parser


def main(argv=None) -> int:
    from jaxlander.agents.baselines import RandomAgent
    from jaxlander.analysis.uncertainty.study import (
        best_process_var,
        clean_tracks,
        measure_process_var,
    )
    from jaxlander.env.heuristic import HeuristicAgent
    from jaxlander.io import atomic_write_json
    from jaxlander.provenance import provenance

    p = documented_parser("python -m jaxlander.analysis.uncertainty.process_var", __doc__)
    p.add_argument("--out", type=Path, default=Path("results/uncertainty/filter_process_var.json"))
    args = p.parse_args(argv)
    t0 = time.time()
    tracks = {
        "heuristic": clean_tracks(HeuristicAgent(), num_envs=8, steps=2000, seed=0),
        "random": clean_tracks(RandomAgent(1), num_envs=8, steps=1000, seed=1),
    }
    rows = measure_process_var(tracks)
    best = best_process_var(rows)
    for r in rows:
        print(r)
    print("best", best)
    atomic_write_json(
        args.out,
        provenance(
            rows=rows,
            chosen_process_var=best,
            rule="lowest mean rmse/noise_sd over controllers and noise sds",
            tracks="clean LunarLander-v3, eval env seeds 0 (heuristic, 8 envs x 2000 steps) and 1 "
            "(random, 8 x 1000); synthetic x noise added",
            wall_time_s=round(time.time() - t0, 1),
        ),
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
