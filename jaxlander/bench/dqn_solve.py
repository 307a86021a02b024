"""python -m jaxlander.bench dqn: wall-clock and env steps to solve, per seed.

Each seed trains alone (a population of one, so its wall-clock is its own) until its first
greedy 100-episode evaluation scores >= 200, with evaluation time counted. One line per
seed; `--micro` adds the cost of one act call, one update call and one gradient step.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from dataclasses import replace

import numpy as np

from jaxlander.arguments import int_range, parse_seeds
from jaxlander.env.flags import add_env_args, env_options


def build_parser() -> argparse.ArgumentParser:
    from jaxlander.arguments import names_from, parse_hidden
    from jaxlander.bench.dqn_engines import ENGINES
    from jaxlander.train.dqn_trainer import PRESETS

    p = argparse.ArgumentParser(prog="python -m jaxlander.bench dqn", description=__doc__)
    p.add_argument("--preset", choices=sorted(PRESETS), default="fast")
    p.add_argument("--hidden", type=parse_hidden, default=None)
    p.add_argument("--seeds", type=parse_seeds, default=(0, 1, 2, 3, 4))
    p.add_argument(
        "--total-steps", type=int, default=None, help="give up after this many env steps"
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a DQNConfig field (repeatable), e.g. --set lr=0.002",
    )
    p.add_argument("--sync-dispatch", action="store_true", help="jax CPU async dispatch off")
    p.add_argument("--micro", action="store_true", help="also time act, update and gradient steps")
    p.add_argument("--out", default=None, help="write bench.json (+ provenance) here")
    p.add_argument(
        "--engines",
        action="store_true",
        help="the three DQN engines (JAXLANDER_DQN_ENGINE: one-device, the baseline; "
        "two-devices; process) side by side, seed by seed in child processes, with lean's "
        "one-core env steps/s measured in the same run (bench/dqn_engines.py); writes "
        "engines.json with --out",
    )
    p.add_argument(
        "--generalist-steps",
        type=int_range(0),
        default=0,
        metavar="N",
        help="with --engines, also each engine's env steps/s under sweep robust's generalist "
        "settings, 3 seeds in one process, over the first N env steps per seed (0: not run)",
    )
    p.add_argument(
        "--generalist-engines",
        type=names_from(ENGINES, "--generalist-engines"),
        default=None,
        metavar="LIST",
        help="the engines that --generalist-steps runs, comma-separated (default: all three; "
        "the full budget, 2000000, takes minutes per engine)",
    )
    add_env_args(p)
    return p


def parse_overrides(items, base) -> dict:
    out = {}
    for item in items:
        field, _, text = item.partition("=")
        if not hasattr(base, field) or not text:
            raise ValueError(f"--set needs FIELD=VALUE with a DQNConfig field, got {item!r}")
        kind = type(getattr(base, field))
        if kind is bool:
            value = text.lower() in ("1", "true", "yes")
        elif kind is tuple:
            value = tuple(int(x) for x in text.split(","))
        else:
            value = kind(float(text)) if kind is int else kind(text)
        out[field] = value
    return out


def micro(config, repeats: int = 200) -> dict:
    """us per act call (the seed's envs), per update call with 1 and K gradient steps (the K
    steps' call also while lean steps envs on the other core)."""
    import jax

    from jaxlander.agents import replay
    from jaxlander.agents.dqn_learner import make_population
    from jaxlander.bench.dqn_engines import timed_beside_lean

    def timed(fn, n):
        fn()
        t = time.perf_counter()
        for _ in range(n):
            out = fn()
        jax.block_until_ready(out)
        return (time.perf_counter() - t) / n * 1e6

    figures = {}
    for k in sorted({1, config.grad_steps}):
        pop = make_population(replace(config, grad_steps=k).learner_spec)
        state = [pop.init(jax.random.split(jax.random.key(0), 1))]
        n = config.envs_per_seed * config.train_every
        batch = replay.Batch(
            np.zeros((1, n, 8), np.float32),
            np.zeros((1, n), np.int32),
            np.zeros((1, n), np.float32),
            np.zeros((1, n, 8), np.float32),
            np.zeros((1, n), bool),
        )
        valid = np.ones((1, n), bool)

        def update():
            state[0], m = pop.update(state[0], batch, valid)
            return state[0].grad_steps

        figures[f"update_call_K{k}_us"] = round(timed(update, repeats), 1)
    # `update` is the last k's, K's: the call the learner makes, while the other core works
    figures[f"update_call_K{k}_beside_lean_us"] = round(
        timed_beside_lean(lambda: jax.block_until_ready(update())), 1
    )
    figures["grad_step_us"] = round(
        figures[f"update_call_K{config.grad_steps}_us"] / config.grad_steps, 1
    )
    figures["grad_step_gflop_s"] = round(grad_step_flops(config) / figures["grad_step_us"] / 1e3, 1)
    figures["matmul_gflop_s"] = round(matmul_gflop_s(), 1)
    params = jax.tree.map(np.array, state[0].params)
    keys = jax.random.split(jax.random.key(1), 1)
    envs = config.envs_per_seed
    obs = np.zeros((1, envs, 8), np.float32)
    eps = np.full(1, 0.1, np.float32)
    figures[f"act_call_{envs}envs_us"] = round(
        timed(lambda: np.asarray(pop.act(params, obs, keys, eps)[0]), repeats * 5), 1
    )
    return figures


def gradient_gflop_to_solve(config, env_steps: int) -> int:
    """The gradient GFLOP of the updates up to the parameters that solved at `env_steps` (one
    update of grad_steps steps per train_every vector steps, once learning has started): the
    algorithm's work per solve, whichever engine ran it (an engine that learns of the solve
    later trains on past it, but those steps are not the solve's)."""
    per_update = config.train_every * config.envs_per_seed
    updates = max(0, env_steps - config.learning_starts) // per_update
    return round(updates * config.grad_steps * grad_step_flops(config) / 1e9)


def grad_step_flops(config) -> float:
    """FLOPs of one gradient step, counted as five forward passes of the minibatch: the online
    network on s (and its backward pass, about twice that), on s' (Double DQN's argmax) and
    the target network on s'."""
    from jaxlander.lander import N_ACTIONS, OBS_DIM

    widths = (OBS_DIM, *config.hidden, N_ACTIONS)
    macs = sum(a * b for a, b in zip(widths, widths[1:]))
    return 5 * 2 * macs * config.batch_size


def matmul_gflop_s(n: int = 1024, repeats: int = 20) -> float:
    """What one jitted float32 matmul of n x n reaches here: the core's practical peak."""
    import jax
    import jax.numpy as jnp

    a = jnp.ones((n, n), jnp.float32)
    f = jax.jit(lambda x: x @ x)
    f(a).block_until_ready()
    t = time.perf_counter()
    for _ in range(repeats):
        out = f(a)
    out.block_until_ready()
    return 2 * n**3 * repeats / (time.perf_counter() - t) / 1e9


def solve_fields(result, seed: int) -> dict:
    """When a single-seed stop_on_solve run solved (or None): the run's seconds when it took the
    parameters that solved, when it had their evaluation's result, and their env steps."""
    solve = result.extra["solve"][str(seed)]
    return {
        "seconds_to_solve": solve["wall_s"] if solve else None,
        "seconds_to_result": solve.get("result_wall_s") if solve else None,
        "env_steps_to_solve": solve["env_steps"] if solve else None,
    }


def median_seconds_to_solve(seconds: list) -> float | None:
    """Median over seeds of the seconds to solve; None unless more than half of them solved."""
    solved = [s for s in seconds if s is not None]
    return float(np.median(solved)) if len(solved) > len(seconds) / 2 else None


def _config(args, base):
    """The preset `base` with --set, --hidden and --total-steps applied, stopping on its first
    solve."""
    fields = parse_overrides(args.set, base)
    if args.hidden is not None:
        fields["hidden"] = args.hidden
    if args.total_steps is not None:
        fields["total_steps"] = args.total_steps
    return replace(base, stop_on_solve=True, **fields)


def _train_seed(config, seed: int, options: dict, backend: str, quiet: bool = False) -> dict:
    """Train one seed alone until it solves (or runs out of steps); its row, with its line
    (printed unless `quiet`)."""
    from jaxlander.env.options import EnvOptions
    from jaxlander.train.dqn_trainer import train_dqn

    r = train_dqn(config, [seed], EnvOptions.build(**options), progress=False, backend=backend)
    solve = r.extra["solve"][str(seed)]
    evals = r.runs[0].evaluations
    row = {
        "seed": seed,
        "solved": solve is not None,
        **solve_fields(r, seed),
        "solving_eval": solve,
        "wall_s": round(r.wall_time_s, 2),
        "env_steps": r.env_steps,
        "steps_per_s": r.extra["steps_per_s"],
        "loop_steps_per_s": r.extra["loop_steps_per_s"],
        "gradient_gflop": gradient_gflop_to_solve(config, solve["env_steps"]) if solve else None,
        "evaluations": len(evals),
        "best_eval": max((e["mean"] for e in evals), default=None),
        "seconds_by_phase": r.extra["seconds_by_phase"],
    }
    when = (
        f"solved {solve['wall_s']:7.1f} s {solve['env_steps']:7d} steps (eval {solve['mean']:.1f}, "
        f"its result at {solve['result_wall_s']:.1f} s)"
        if solve
        else f"not solved in {r.env_steps} steps, best eval {row['best_eval']}"
    )
    row["line"] = (
        f"seed {seed}: {when}; {r.extra['steps_per_s']:.0f} steps/s "
        f"({r.extra['loop_steps_per_s']:.0f} in the loop), {len(evals)} evals, "
        f"phases {json.dumps(r.extra['seconds_by_phase'])}"
    )
    if not quiet:
        print(row["line"], flush=True)
    return row


def solve_summary(rows: list[dict]) -> dict:
    """How many seeds solved, and the medians to solve."""
    solved = [r for r in rows if r["solved"]]
    return {
        "seeds": len(rows),
        "solved": len(solved),
        "median_seconds_to_solve": median_seconds_to_solve([r["seconds_to_solve"] for r in rows]),
        "median_seconds_to_result": median_seconds_to_solve(
            [r.get("seconds_to_result") for r in rows]
        ),
        "median_env_steps_to_solve": float(np.median([r["env_steps_to_solve"] for r in solved]))
        if solved
        else None,
        # the learner's work to its stop: what a faster solve must cut once the cores overlap
        "median_gradient_gflop": float(np.median([r["gradient_gflop"] for r in solved]))
        if solved
        else None,
    }


def _summary(rows: list[dict]) -> dict:
    """solve_summary, printed in one line."""
    summary = solve_summary(rows)
    solved = summary["solved"]
    print(
        f"solved {solved}/{len(rows)}; median seconds to solve "
        f"{summary['median_seconds_to_solve']} (None: half or more unsolved; the solving "
        f"evaluation's result in hand at {summary['median_seconds_to_result']}), "
        f"median env steps {summary['median_env_steps_to_solve']}"
    )
    return summary


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    from jaxlander.train.dqn_trainer import preset
    from jaxlander.train.xla_threads import set_async_dispatch

    if args.sync_dispatch:
        set_async_dispatch(False)
    try:
        config = _config(args, preset(args.preset))
    except ValueError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    options = env_options(args)
    if args.engines:
        from pathlib import Path

        from jaxlander.bench.dqn_engines import compare

        out = Path(args.out) if args.out else None
        return compare(
            config,
            args.seeds,
            options,
            args.generalist_steps,
            out,
            solve_summary,
            micro,
            generalist_engines=args.generalist_engines,
        )
    if args.micro:
        m = micro(config)
        print("micro: " + ", ".join(f"{k} {v}" for k, v in m.items()), flush=True)
    rows = [_train_seed(config, seed, options, args.backend) for seed in args.seeds]
    summary = _summary(rows)
    if args.out:
        from jaxlander.io import atomic_write_json
        from jaxlander.provenance import provenance

        atomic_write_json(
            f"{args.out}/bench.json",
            {
                "config": config.to_dict(),
                "env_options": options,
                "rows": rows,
                "summary": summary,
                **({"micro": m} if args.micro else {}),
                "provenance": provenance(),
            },
        )
    return 0
