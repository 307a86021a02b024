"""python -m jaxlander.bench dqn --engines: the DQN engines side by side, in one run.

The engines (train/learner_engines.py) differ in where the learner runs: on the acting XLA
device, on a second device of the same process, or in a process of its own (the process engine
also runs the evaluations during training beside it, in a process of their own). The device count is
fixed per process, so each (engine, seed) trains in a child process of its own, the engines
taking turns seed by seed. Printed beside them, measured in the same run: lean's one-core
random-action env steps/s (the floor an env loop is judged against), and each engine's training
throughput as a share of it, for the fast preset and for sweep robust's generalist settings
(its mixture, three seeds in one process, over a stated share of its budget).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ENGINES = ("one-device", "two-devices", "process")  # JAXLANDER_DQN_ENGINE; the first: the baseline
LEAN_ENVS = 8  # the fast preset's envs per seed: lean's floor at the same batch
LEAN_SECONDS = 5.0


def lean_floor(seconds: float = LEAN_SECONDS) -> float:
    """lean's env steps per second on one core, random actions, LEAN_ENVS envs."""
    from jaxlander.bench.env import time_steps
    from jaxlander.env.make import make_vec_env

    env = make_vec_env(LEAN_ENVS, backend="lean")
    try:
        env.reset(seed=0)
        actions = np.random.default_rng(0).integers(0, 4, size=(4096, LEAN_ENVS))
        return time_steps(env, LEAN_ENVS, seconds, actions)[0]
    finally:
        env.close()


LEAN_AT = """
import time
from jaxlander.bench.dqn_engines import lean_floor
lean_floor(0.2)  # imports, compiles and warms up first
time.sleep(max(0.0, {start} - time.time()))
print(lean_floor({seconds}))
"""


def two_process_scaling(seconds: float = LEAN_SECONDS) -> float:
    """lean_floor in one process, then in two at once (their timed loops started together):
    the two's summed env steps/s over the one's. What overlapping two processes can gain on
    this machine at most: 2.0 on two whole cores, less where the two CPUs share one (or are
    slowed by each other)."""

    def rates(processes: int) -> list[float]:
        code = LEAN_AT.format(start=time.time() + 4.0, seconds=seconds)
        runs = [
            subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
            for _ in range(processes)
        ]
        return [float(run.communicate()[0].strip().splitlines()[-1]) for run in runs]

    one = rates(1)[0]
    return sum(rates(2)) / one


def timed_beside_lean(fn, seconds: float = 3.0, lead: float = 6.0) -> float:
    """us per fn() call while lean steps random actions in a process of its own (its loop
    started `lead` seconds from now, after its imports): what one core's work costs while the
    other core works too."""
    code = LEAN_AT.format(start=time.time() + lead, seconds=seconds + 1.5)
    child = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, text=True)
    time.sleep(lead + 0.5)
    calls, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        fn()
        calls += 1
    elapsed = time.perf_counter() - start
    child.communicate()
    return elapsed / calls * 1e6


def _child(engine: str, code: str) -> dict:
    env = {**os.environ, "JAXLANDER_DQN_ENGINE": engine}
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=False
    )
    if out.returncode != 0:
        raise RuntimeError(f"the {engine} run failed: {out.stderr.strip().splitlines()[-1:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


SOLVE = """
import json
from jaxlander.bench.dqn_solve import _train_seed
from jaxlander.train.dqn_config import DQNConfig
config = DQNConfig(**{config!r})
print(json.dumps(_train_seed(config, {seed}, {options!r}, "auto", quiet=True)))
"""

# sweep robust's generalist train cell, as the sweep resolves it (bench never imports the sweep
# engine: the child process asks it, as `python -m jaxlander.sweep` would)
GENERALIST = """
from jaxlander.sweep.catalog import sweep_path
from jaxlander.sweep.cells import build_config
from jaxlander.sweep.config import load_sweep
from jaxlander.sweep.schema import EnvSettings
cells = load_sweep(sweep_path("robust")).cells((0, 1, 2))
cell = next(c for c in cells if c.point.get("variant_id") == "generalist").source
config, _ = build_config("dqn", cell.settings["config"])
env = EnvSettings(**cell.settings["env"]).options()
"""

THROUGHPUT = (
    GENERALIST
    + """
import json
from dataclasses import replace
from jaxlander.train.dqn_trainer import train_dqn
r = train_dqn(replace(config, total_steps={steps}), (0, 1, 2), env, progress=False)
print(json.dumps({{"steps_per_s": r.extra["steps_per_s"], "env_steps": r.env_steps,
                   "loop_steps_per_s": r.extra["loop_steps_per_s"], "budget": config.total_steps}}))
"""
)


def _plain(config) -> dict:
    from dataclasses import asdict

    return {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(config).items()}


def solve_rows(config, seeds, options: dict) -> dict[str, list[dict]]:
    """{engine: its row per seed}, the engines taking turns seed by seed."""
    rows = {engine: [] for engine in ENGINES}
    for seed in seeds:
        for engine in ENGINES:
            code = SOLVE.format(config=_plain(config), seed=seed, options=options)
            row = _child(engine, code)
            rows[engine].append(row)
            print(f"{engine:>11}: {row['line']}", flush=True)
    return rows


def throughput(steps: int, engines) -> dict[str, dict]:
    """{engine: its env steps/s} under the generalist's settings, 3 seeds in one process, over
    the first `steps` env steps per seed; one child process per engine of `engines`."""
    return {engine: _child(engine, THROUGHPUT.format(steps=steps)) for engine in engines}


def compare(
    config,
    seeds,
    options: dict,
    generalist_steps: int,
    out: Path | None,
    solve_summary,
    micro,
    generalist_engines=None,
) -> int:
    """The engines' seconds and env steps to solve (each engine's rows summarised by
    `solve_summary`, bench dqn's own), and their throughput against lean's floor; first the
    learner's costs (`micro`, bench dqn's: its gradient step's FLOP rate beside a big matmul's)."""
    floor = lean_floor()
    print(f"lean, one core, {LEAN_ENVS} envs, random actions: {floor:,.0f} env steps/s", flush=True)
    scaling = two_process_scaling()
    print(
        f"two such processes at once: {scaling:.2f}x one (the most that overlapping two "
        "processes can gain here)",
        flush=True,
    )
    costs = micro(config)
    print("the learner's costs: " + ", ".join(f"{k} {v}" for k, v in costs.items()), flush=True)
    rows = solve_rows(config, seeds, options)
    summary = {
        engine: {
            **solve_summary(engine_rows),
            "steps_per_s": float(np.median([r["steps_per_s"] for r in engine_rows])),
            "loop_steps_per_s": float(np.median([r["loop_steps_per_s"] for r in engine_rows])),
        }
        for engine, engine_rows in rows.items()
    }
    old = summary[ENGINES[0]]
    for engine, s in summary.items():
        seconds, steps = s["median_seconds_to_solve"], s["median_env_steps_to_solve"]
        print(
            f"{engine:>11}: solved {s['solved']}/{len(seeds)}, median {seconds} s and {steps} "
            f"env steps to solve (the result in hand at {s['median_seconds_to_result']} s; "
            f"{s['median_gradient_gflop']} gradient GFLOP); "
            f"{s['steps_per_s']:,.0f} env steps/s over the run = "
            f"{s['steps_per_s'] / floor:.0%} of lean's one-core rate, "
            f"{s['loop_steps_per_s']:,.0f} in the training loop = "
            f"{s['loop_steps_per_s'] / floor:.0%}"
        )
    for engine in ENGINES[1:]:
        new = summary[engine]
        for key, what in (("solve", "to solve"), ("result", "to the solving result")):
            a, b = old[f"median_seconds_to_{key}"], new[f"median_seconds_to_{key}"]
            if a and b:
                print(f"{engine} / {ENGINES[0]}: {b / a:.2f}x the median seconds {what}")
    report = {
        "lean_floor_steps_per_s": floor,
        "two_process_scaling": scaling,
        "micro": costs,
        "rows": rows,
        "summary": summary,
    }
    if generalist_steps:
        rates = throughput(generalist_steps, generalist_engines or ENGINES)
        for engine, r in rates.items():
            print(
                f"{engine:>11}: the generalist's settings, 3 seeds in one process, the first "
                f"{generalist_steps:,} env steps per seed ({generalist_steps / r['budget']:.1%} "
                f"of its budget): {r['steps_per_s']:,.0f} env steps/s over the run = "
                f"{r['steps_per_s'] / floor:.0%} of lean's, {r['loop_steps_per_s']:,.0f} in the "
                f"training loop = {r['loop_steps_per_s'] / floor:.0%}"
            )
        report["generalist"] = {"env_steps_per_seed": generalist_steps, "rates": rates}
    if out is not None:
        from jaxlander.io import atomic_write_json
        from jaxlander.provenance import provenance

        atomic_write_json(out / "engines.json", {**report, "provenance": provenance()})
    return 0
