"""python -m jaxlander.bench e2e {sarsa,dqn}: the same training run on each env backend, \
side by side.

Each backend trains the same configuration and seeds in turn (never two at once), the first
backend listed being the baseline every speed-up is measured against:
  sarsa  one `train_sarsa` population per backend (and per --xla-pool setting), each in a fresh
         process, then the greedy held-out evaluation per seed; bit-identical backends must give
         the same Q-tables (the table says whether they did).
  dqn    per seed, `train_dqn` until its first greedy evaluation >= 200 (stop_on_solve);
         seconds to solve per backend.
Prints one row per backend; --out writes bench.json with provenance.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from multiprocessing import get_context

import numpy as np

from jaxlander.arguments import documented_parser, names_from, parse_seeds, positive_int
from jaxlander.env.flags import add_env_args, env_options
from jaxlander.env.options import EnvOptions


def _backends(text: str) -> tuple[str, ...]:
    from jaxlander.env.backends import BACKEND_NAMES

    return names_from(BACKEND_NAMES, "backends")(text)


def _pools(text: str) -> tuple[str, ...]:
    from jaxlander.train.xla_threads import POOL_SETTINGS

    return names_from(POOL_SETTINGS, "xla pools")(text)


def build_parser() -> argparse.ArgumentParser:
    p = documented_parser("python -m jaxlander.bench e2e", __doc__)
    p.add_argument("algorithm", choices=("sarsa", "dqn"))
    p.add_argument(
        "--backends",
        type=_backends,
        default=("gymnasium", "lean"),
        help="comma-separated; the first is the baseline (default gymnasium,lean)",
    )
    p.add_argument("--seeds", type=parse_seeds, default=(0,), help="default 0")
    p.add_argument(
        "--episodes", type=positive_int, default=10_000, help="sarsa: training episodes per seed"
    )
    p.add_argument("--scheme", default="5x4y", help="sarsa: discretisation scheme")
    p.add_argument(
        "--envs-per-seed",
        type=positive_int,
        default=None,
        help="sarsa: sub-envs per seed (default: train_sarsa's)",
    )
    p.add_argument(
        "--total-steps",
        type=positive_int,
        default=None,
        help="dqn: give up after this many env steps",
    )
    p.add_argument(
        "--eval-episodes",
        type=positive_int,
        default=100,
        help="sarsa: held-out greedy episodes per seed",
    )
    p.add_argument(
        "--xla-pool",
        type=_pools,
        default=("one",),
        help="sarsa: comma-separated XLA CPU pool settings to run each backend with, "
        "'one' (the default: one intra-op thread) and/or 'all' (one per core); "
        "see jaxlander/train/xla_threads.py",
    )
    p.add_argument("--out", default=None, help="write bench.json (+ provenance) here")
    add_env_args(p, backend=False)
    return p


def _in_fresh_process(fn, *args):
    """fn(*args) in a new spawned process: XLA's thread settings are fixed per process."""
    with ProcessPoolExecutor(max_workers=1, mp_context=get_context("spawn")) as pool:
        return pool.submit(fn, *args).result()


def _sarsa_row(
    config, seeds, options: dict, envs: int, backend: str, xla_pool: str, eval_episodes: int
):
    """One training run and its held-out evaluation: (Q-tables, row, printable scores)."""
    from jaxlander.train.eval_protocol import evaluate_population
    from jaxlander.train.sarsa_trainer import train_sarsa
    from jaxlander.train.xla_threads import POOL_ENV

    os.environ[POOL_ENV] = xla_pool
    env = EnvOptions.build(**options)
    r = train_sarsa(config, seeds, env, progress=False, envs_per_seed=envs, backend=backend)
    evals = evaluate_population(
        {run.seed: run.agent for run in r.runs}, episodes=eval_episodes, options=env
    )
    row = {
        "backend": r.backend,
        "xla_pool": xla_pool,
        "xla_pool_threads": r.extra["xla_pool_threads"],
        "wall_s": round(r.wall_time_s, 2),
        "sub_env_steps": r.extra["sub_env_steps"],
        "env_steps_per_s": round(r.extra["train_env_steps_per_s"]),
        "env_share": round(r.extra["env_share"], 3),
        "greedy": {str(s): e.as_dict() for s, e in evals.items()},
    }
    scores = ", ".join(f"seed {s} {e.score}" for s, e in evals.items())
    return np.stack([run.agent.q for run in r.runs]), row, scores


def bench_sarsa(args, options: dict) -> list[dict]:
    from jaxlander.train.sarsa_trainer import DEFAULT_ENVS_PER_SEED, SarsaConfig

    config = SarsaConfig(scheme=args.scheme, episodes=args.episodes)
    envs = args.envs_per_seed or DEFAULT_ENVS_PER_SEED
    rows, first_q = [], None
    for backend in args.backends:
        for xla_pool in args.xla_pool:
            q, row, scores = _in_fresh_process(
                _sarsa_row, config, args.seeds, options, envs, backend, xla_pool, args.eval_episodes
            )
            first_q = q if first_q is None else first_q
            row["same_q_as_baseline"] = bool(np.array_equal(q, first_q))
            rows.append(row)
            base = rows[0]
            print(
                f"{row['backend']:12s} xla pool {xla_pool} ({row['xla_pool_threads']} threads) "
                f"{row['wall_s']:8.1f} s  {row['env_steps_per_s']:8d} env steps/s  "
                f"speed-up {base['wall_s'] / row['wall_s']:5.2f}x  greedy {scores}  "
                f"same Q as the first row: {row['same_q_as_baseline']}",
                flush=True,
            )
    return rows


def bench_dqn(args, options: dict) -> list[dict]:
    from jaxlander.bench.dqn_solve import median_seconds_to_solve, solve_fields
    from jaxlander.train.dqn_trainer import preset, train_dqn

    config = replace(
        preset("fast"),
        stop_on_solve=True,
        **({"total_steps": args.total_steps} if args.total_steps else {}),
    )
    rows = []
    for backend in args.backends:
        per_seed = {}
        for seed in args.seeds:
            r = train_dqn(
                config, [seed], EnvOptions.build(**options), progress=False, backend=backend
            )
            per_seed[str(seed)] = {
                **solve_fields(r, seed),
                "wall_s": round(r.wall_time_s, 2),
                "env_steps": r.env_steps,
                "seconds_by_phase": r.extra["seconds_by_phase"],
            }
        secs = [v["seconds_to_solve"] for v in per_seed.values()]
        median = median_seconds_to_solve(secs)
        solved = sum(s is not None for s in secs)
        rows.append(
            {
                "backend": r.backend,
                "per_seed": per_seed,
                "solved": solved,
                "median_seconds_to_solve": median,
            }
        )
        base = rows[0]["median_seconds_to_solve"]
        speed = f"{base / median:5.2f}x" if base and median else "n/a"
        print(
            f"{r.backend:10s} solved {solved}/{len(per_seed)}  median seconds to solve {median}  "
            f"speed-up {speed}  per seed "
            + ", ".join(f"{s}: {v['seconds_to_solve']}" for s, v in per_seed.items()),
            flush=True,
        )
    return rows


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    options = env_options(args)
    t0 = time.perf_counter()
    try:
        rows = (bench_sarsa if args.algorithm == "sarsa" else bench_dqn)(args, options)
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    if args.out:
        from jaxlander.io import atomic_write_json
        from jaxlander.provenance import provenance

        atomic_write_json(
            f"{args.out}/bench.json",
            {
                "algorithm": args.algorithm,
                "backends": list(args.backends),
                "seeds": list(args.seeds),
                "xla_pool": list(args.xla_pool),
                "env_options": options,
                "rows": rows,
                "provenance": provenance(wall_time_s=round(time.perf_counter() - t0, 2)),
            },
        )
        print(json.dumps({"wrote": f"{args.out}/bench.json"}))
    return 0
