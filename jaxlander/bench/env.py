"""`python -m jaxlander.bench env`: env steps/s of each backend and uncertainty, random actions.

Every configuration is built once, then all are timed in interleaved rounds (the CPU is shared,
so the median over rounds of each, and ratios within one run, are what to compare). Ratios:
`steps/s` is wall clock (what a run gets, 2 processes for lean_mp and gymnasium_mp);
`steps/cpu-s` counts CPU seconds of every process involved, which is the per-core speed and much
steadier than wall time
when other jobs share the CPU. `x ref` (CPU basis) compares with the plain gymnasium
SyncVectorEnv (no jaxlander wrappers) with the same number of envs, `x gym` (CPU basis) with
make_vec_env(backend="gymnasium") with the same options and envs, `x ref wall` as `x ref` on
wall-clock steps/s.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np

from jaxlander.arguments import names_from, positive_float, positive_ints

UNCERTAINTIES = {
    "clean": {},
    "noise": {"noise": 0.05},
    "failure": {"failure": 0.2},
    "force": {"force": "medium"},
    "combined": {"noise": 0.05, "failure": 0.2, "force": "medium"},
}
BACKEND_CHOICES = ("gymnasium", "lean", "lean_mp", "gymnasium_mp", "envpool")
CORES = {"reference": 1, "gymnasium": 1, "lean": 1, "lean_mp": 2, "gymnasium_mp": 2, "envpool": 1}


def add_rounds_arg(parser: argparse.ArgumentParser) -> None:
    """--rounds: the interleaved rounds every bench times in, the median reported."""
    parser.add_argument(
        "--rounds",
        type=int,
        default=3,
        choices=range(1, 21),
        metavar="1..20",
        help="interleaved rounds; the median is reported (default 3)",
    )


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument(
        "--envs",
        type=positive_ints,
        default=(1, 8, 32),
        help="numbers of sub-envs (default 1,8,32)",
    )
    parser.add_argument(
        "--duration", type=positive_float, default=0.4, help="seconds per timing (default 0.4)"
    )
    add_rounds_arg(parser)
    parser.add_argument(
        "--backends",
        type=names_from(BACKEND_CHOICES, "backends"),
        default=BACKEND_CHOICES,
        help="backends to time beside the reference (default all; envpool only if installed)",
    )
    parser.add_argument(
        "--uncertainties",
        type=names_from(tuple(UNCERTAINTIES), "uncertainties"),
        default=tuple(UNCERTAINTIES),
        help="option sets (default clean,noise,failure,force,combined)",
    )


def _reference(n: int):
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode, SyncVectorEnv

    return SyncVectorEnv(
        [lambda: gym.make("LunarLander-v3") for _ in range(n)],
        autoreset_mode=AutoresetMode.NEXT_STEP,
    )


def configurations(args) -> list[dict]:
    """(label, env) for every measured setup; unsupported combinations are skipped with a note."""
    from jaxlander.env.backends import choose_backend
    from jaxlander.env.make import make_vec_env
    from jaxlander.env.options import EnvOptions

    configs = []
    for n in args.envs:
        configs.append(dict(n=n, backend="reference", unc="clean", env=_reference(n)))
        for backend in args.backends:
            for unc in args.uncertainties:
                options = EnvOptions.build(**UNCERTAINTIES[unc])
                try:
                    choose_backend(backend, n, options)
                except ValueError as err:
                    if unc == "clean":
                        print(f"skip {backend} with {n} env(s): {err}")
                    continue
                env = make_vec_env(n, options=options, backend=backend)
                configs.append(dict(n=n, backend=backend, unc=unc, env=env))
    return configs


def _worker_cpu(env) -> float:
    """CPU seconds used so far by a two-process env's worker process (0 for other backends)."""
    proc = getattr(env, "_proc", None)
    if proc is None:
        return 0.0
    try:
        with open(f"/proc/{proc.pid}/stat") as f:
            fields = f.read().rsplit(")", 1)[1].split()
    except OSError:
        return 0.0
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def time_steps(env, n: int, duration: float, actions: np.ndarray) -> tuple[float, float]:
    """(steps per wall second, steps per CPU second of all processes involved), random actions."""
    chunk = max(1, 256 // n)
    steps, k = 0, 0
    wall0, cpu0, worker0 = time.perf_counter(), time.process_time(), _worker_cpu(env)
    while True:
        for _ in range(chunk):
            env.step(actions[k % len(actions), :n])
            k += 1
        steps += chunk * n
        wall = time.perf_counter() - wall0
        if wall >= duration:
            cpu = time.process_time() - cpu0 + _worker_cpu(env) - worker0
            return steps / wall, steps / max(cpu, 1e-9)


def measure(configs: list[dict], duration: float, rounds: int) -> None:
    actions = np.random.default_rng(0).integers(0, 4, size=(4096, max(c["n"] for c in configs)))
    for c in configs:
        c["env"].reset(seed=0)
        c["wall"], c["cpu"] = [], []
    for _ in range(rounds):
        for c in configs:
            wall, cpu = time_steps(c["env"], c["n"], duration, actions)
            c["wall"].append(wall)
            c["cpu"].append(cpu)
    for c in configs:
        c["wall_sps"] = statistics.median(c["wall"])
        c["cpu_sps"] = statistics.median(c["cpu"])
        c["env"].close()


def table(configs: list[dict]) -> str:
    ref = {c["n"]: c for c in configs if c["backend"] == "reference"}
    gym_same = {(c["n"], c["unc"]): c for c in configs if c["backend"] == "gymnasium"}
    lines = [
        f"{'envs':>4}  {'backend':<10} {'options':<9} {'procs':>5} {'steps/s':>9} "
        f"{'steps/cpu-s':>11} {'x ref':>6} {'x gym':>6} {'x ref wall':>10}"
    ]
    for c in configs:
        r, g = ref[c["n"]], gym_same.get((c["n"], c["unc"]))
        x_gym = "" if g is None else format(c["cpu_sps"] / g["cpu_sps"], "6.2f")
        lines.append(
            f"{c['n']:>4}  {c['backend']:<10} {c['unc']:<9} {CORES[c['backend']]:>5} "
            f"{c['wall_sps']:>9.0f} {c['cpu_sps']:>11.0f} {c['cpu_sps'] / r['cpu_sps']:>6.2f} "
            f"{x_gym:>6} {c['wall_sps'] / r['wall_sps']:>10.2f}"
        )
    return "\n".join(lines)


def run(args) -> int:
    from jaxlander.provenance import git_revision

    configs = configurations(args)
    print(
        f"timing {len(configs)} setups x {args.rounds} rounds x {args.duration:g} s "
        "(random actions, seed 0)"
    )
    measure(configs, args.duration, args.rounds)
    print(table(configs))
    print(
        f"git {git_revision()}; median of {args.rounds} interleaved rounds; "
        "ref = gymnasium SyncVectorEnv, no wrappers"
    )
    return 0
