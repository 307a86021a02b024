"""python -m jaxlander.bench replay: us per DQN update call and per store call, per replay capacity.

One population per capacity, otherwise the same learner (a preset's, the paper's by default:
batch 64, one gradient step per call, one env step per call); all are timed in interleaved
rounds and the median round is reported, so the capacities compare within one run. One update
call's cost should not depend on the capacity: `ring copies` counts whole-ring copies in the
compiled update (the cause when it does). --out writes bench.json with provenance.
"""

from __future__ import annotations

import argparse
import re
import statistics
import time
from dataclasses import replace

import numpy as np

from jaxlander.arguments import documented_parser, positive_int, positive_ints


def build_parser() -> argparse.ArgumentParser:
    p = documented_parser("python -m jaxlander.bench replay", __doc__)
    _add_learner_args(p)
    _add_timing_args(p)
    return p


def _add_learner_args(p: argparse.ArgumentParser) -> None:
    """The learner and replay being timed: preset, capacities and what overrides the preset."""
    from jaxlander.arguments import parse_hidden
    from jaxlander.train.dqn_config import PRESETS

    p.add_argument(
        "--preset",
        choices=sorted(PRESETS),
        default="paper",
        help="learner settings (default paper)",
    )
    p.add_argument(
        "--capacities",
        type=positive_ints,
        default=(100_000, 1_000_000),
        help="replay capacities per seed, comma-separated (default 100000,1000000)",
    )
    p.add_argument(
        "--hidden",
        type=parse_hidden,
        default=None,
        help="hidden widths, e.g. 128 (default: the preset's)",
    )
    p.add_argument(
        "--batch-size", type=positive_int, default=None, help="minibatch (default: the preset's)"
    )
    p.add_argument(
        "--grad-steps",
        type=positive_int,
        default=None,
        help="gradient steps per update call (default: the preset's)",
    )
    p.add_argument(
        "--chunk",
        type=positive_int,
        default=None,
        help="transitions stored per call (default: the preset's envs_per_seed x train_every)",
    )
    p.add_argument(
        "--seeds",
        type=positive_int,
        default=1,
        help="population size: seeds vmapped together (default 1)",
    )


def _add_timing_args(p: argparse.ArgumentParser) -> None:
    """How long and how often to time, and where to write the result."""
    from jaxlander.bench.env import add_rounds_arg

    p.add_argument(
        "--repeats", type=positive_int, default=200, help="calls per timing (default 200)"
    )
    add_rounds_arg(p)
    p.add_argument("--out", default=None, help="write bench.json (+ provenance) here")


def settings(args) -> dict:
    from jaxlander.train.dqn_config import preset

    config = preset(args.preset)
    return {
        "preset": args.preset,
        "hidden": list(args.hidden or config.hidden),
        "batch_size": args.batch_size or config.batch_size,
        "grad_steps": args.grad_steps or config.grad_steps,
        "chunk": args.chunk or config.envs_per_seed * config.train_every,
        "seeds": args.seeds,
        "repeats": args.repeats,
        "rounds": args.rounds,
    }


def ring_copies(hlo_text: str, seeds: int, capacity: int) -> int:
    """Copy instructions of a whole ring field (shape [seeds, capacity, ...]) in compiled HLO
    text."""
    return len(re.findall(rf"= \w+\[{seeds},{capacity}[,\]][^ ]* copy\(", hlo_text))


def spec_for(s: dict, capacity: int):
    from jaxlander.train.dqn_config import preset

    return replace(
        preset(s["preset"]),
        buffer_size=capacity,
        hidden=tuple(s["hidden"]),
        batch_size=s["batch_size"],
        grad_steps=s["grad_steps"],
    ).learner_spec


def build(capacity: int, s: dict, start) -> dict:
    """One population's compiled update and store (donating), its state and a chunk of rows.

    `start` is a population state (any capacity): its networks, with an empty ring of
    `capacity` (init compiles for many seconds; once is enough)."""
    import jax

    from jaxlander.agents import replay
    from jaxlander.agents.dqn_learner import make_population

    pop = make_population(spec_for(s, capacity))
    ring = jax.vmap(lambda _: replay.init(capacity))(np.arange(s["seeds"]))
    state = jax.tree.map(
        lambda x: x.copy(), start._replace(replay=ring)
    )  # own buffers: they are donated
    rng = np.random.default_rng(0)
    shape = (s["seeds"], s["chunk"])
    batch = replay.Batch(
        rng.normal(size=shape + (8,)).astype(np.float32),
        rng.integers(0, 4, shape).astype(np.int32),
        rng.normal(size=shape).astype(np.float32),
        rng.normal(size=shape + (8,)).astype(np.float32),
        rng.random(shape) < 0.1,
    )
    valid = np.ones(shape, bool)
    update = pop.update.lower(state, batch, valid).compile()
    store = pop.store.lower(state, batch, valid).compile()
    return {
        "capacity": capacity,
        "state": state,
        "batch": batch,
        "valid": valid,
        "update": update,
        "store": store,
        "ring_copies": ring_copies(update.as_text(), s["seeds"], capacity),
        "update_us": [],
        "store_us": [],
    }


def time_calls(c: dict, name: str, repeats: int) -> float:
    """us per call of c[name] over `repeats` calls, the state threaded through (it is donated)."""
    import jax

    def call(state):
        out = c[name](state, c["batch"], c["valid"])
        return out[0] if name == "update" else out

    state = jax.block_until_ready(call(c["state"]))  # warm
    t = time.perf_counter()
    for _ in range(repeats):
        state = call(state)
    jax.block_until_ready(state)
    c["state"] = state
    return (time.perf_counter() - t) / repeats * 1e6


def measure(configs: list[dict], repeats: int, rounds: int) -> None:
    for _ in range(rounds):
        for c in configs:
            c["update_us"].append(time_calls(c, "update", repeats))
            c["store_us"].append(time_calls(c, "store", repeats))


def rows(configs: list[dict]) -> list[dict]:
    return [
        {
            "capacity": c["capacity"],
            "update_us": round(statistics.median(c["update_us"]), 1),
            "store_us": round(statistics.median(c["store_us"]), 1),
            "ring_copies": c["ring_copies"],
            "update_us_rounds": [round(x, 1) for x in c["update_us"]],
            "store_us_rounds": [round(x, 1) for x in c["store_us"]],
        }
        for c in configs
    ]


def table(rows: list[dict]) -> str:
    first = rows[0]["update_us"]
    lines = [
        f"{'capacity':>9} {'us/update':>10} {'us/store':>9} {'x update':>9} {'ring copies':>11}"
    ]
    lines += [
        f"{r['capacity']:>9} {r['update_us']:>10.1f} {r['store_us']:>9.1f} "
        f"{r['update_us'] / first:>9.2f} {r['ring_copies']:>11}"
        for r in rows
    ]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    import jax

    from jaxlander.agents.dqn_learner import make_population
    from jaxlander.provenance import git_revision

    s = settings(args)
    t0 = time.perf_counter()
    start = make_population(spec_for(s, 1)).init(jax.random.split(jax.random.key(0), s["seeds"]))
    configs = [build(cap, s, start) for cap in args.capacities]
    print(
        f"{s['preset']} learner, hidden {s['hidden']}: batch {s['batch_size']}, "
        f"{s['grad_steps']} gradient step(s) and {s['chunk']} row(s) stored per call, "
        f"{s['seeds']} seed(s); {args.rounds} rounds x {args.repeats} calls",
        flush=True,
    )
    measure(configs, args.repeats, args.rounds)
    result = rows(configs)
    print(table(result))
    print(
        f"git {git_revision()}; median of {args.rounds} interleaved rounds; x update: against the "
        "first capacity"
    )
    if args.out:
        from jaxlander.io import atomic_write_json
        from jaxlander.provenance import provenance

        atomic_write_json(
            f"{args.out}/bench.json",
            {
                "settings": s,
                "rows": result,
                "provenance": provenance(wall_time_s=round(time.perf_counter() - t0, 2)),
            },
        )
    return 0
