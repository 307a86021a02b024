"""`python -m jaxlander.bench env`: env steps/s of each backend and uncertainty, random actions.

Every configuration is built once, then all are timed in interleaved rounds (the CPU is shared,
so the median over rounds of each, and ratios within one run, are what to compare). Ratios:
`x ref` against the plain gymnasium SyncVectorEnv (no jaxlander wrappers) with the same number
of envs; `x gym` against make_vec_env(backend="gymnasium") with the same options and envs;
`per core` divides by the cores the backend keeps busy (lean_mp: 2).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

UNCERTAINTIES = {
    "clean": {},
    "noise": {"noise": 0.05},
    "failure": {"failure": 0.2},
    "force": {"force": "medium"},
    "combined": {"noise": 0.05, "failure": 0.2, "force": "medium"},
}
BACKEND_CHOICES = ("gymnasium", "lean", "lean_mp", "envpool")
CORES = {"reference": 1, "gymnasium": 1, "lean": 1, "lean_mp": 2, "envpool": 1}


def _positive_ints(text: str) -> tuple[int, ...]:
    try:
        values = tuple(int(v) for v in text.split(","))
    except ValueError:
        values = ()
    if not values or any(v < 1 for v in values):
        raise argparse.ArgumentTypeError(f"expected comma-separated integers >= 1, got {text!r}")
    return values


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not value > 0:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text!r}")
    return value


def _names(choices):
    def parse(text: str) -> tuple[str, ...]:
        names = tuple(text.split(","))
        bad = [n for n in names if n not in choices]
        if bad:
            raise argparse.ArgumentTypeError(f"unknown {bad}; allowed: {','.join(choices)}")
        return names
    return parse


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--envs", type=_positive_ints, default=(1, 8, 32), help="numbers of sub-envs (default 1,8,32)")
    parser.add_argument("--duration", type=_positive_float, default=0.4, help="seconds per timing (default 0.4)")
    parser.add_argument("--rounds", type=int, default=3, choices=range(1, 21), metavar="1..20",
                        help="interleaved rounds; the median is reported (default 3)")
    parser.add_argument("--backends", type=_names(BACKEND_CHOICES), default=BACKEND_CHOICES,
                        help="backends to time beside the reference (default all; envpool only if installed)")
    parser.add_argument("--uncertainties", type=_names(tuple(UNCERTAINTIES)), default=tuple(UNCERTAINTIES),
                        help="option sets (default clean,noise,failure,force,combined)")


def _reference(n: int):
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode, SyncVectorEnv

    return SyncVectorEnv([lambda: gym.make("LunarLander-v3") for _ in range(n)], autoreset_mode=AutoresetMode.NEXT_STEP)


def configurations(args) -> list[dict]:
    """(label, env) for every measured setup; unsupported combinations are skipped with a note."""
    from jaxlander.backends import choose_backend
    from jaxlander.envs import EnvOptions, make_vec_env

    configs = []
    for n in args.envs:
        configs.append(dict(n=n, backend="reference", unc="clean", env=_reference(n)))
        for backend in args.backends:
            for unc in args.uncertainties:
                opts = UNCERTAINTIES[unc]
                try:
                    choose_backend(backend, n, EnvOptions.build(**opts))
                except ValueError as err:
                    if unc == "clean" or backend != "envpool":
                        print(f"skip {backend} n={n} {unc}: {err}")
                    continue
                configs.append(dict(n=n, backend=backend, unc=unc, env=make_vec_env(n, backend=backend, **opts)))
    return configs


def steps_per_second(env, n: int, duration: float, actions: np.ndarray) -> float:
    chunk = max(1, 256 // n)
    steps, k = 0, 0
    start = time.perf_counter()
    while True:
        for _ in range(chunk):
            env.step(actions[k % len(actions), :n])
            k += 1
        steps += chunk * n
        elapsed = time.perf_counter() - start
        if elapsed >= duration:
            return steps / elapsed


def measure(configs: list[dict], duration: float, rounds: int) -> None:
    actions = np.random.default_rng(0).integers(0, 4, size=(4096, max(c["n"] for c in configs)))
    for c in configs:
        c["env"].reset(seed=0)
        c["sps"] = []
    for _ in range(rounds):
        for c in configs:
            c["sps"].append(steps_per_second(c["env"], c["n"], duration, actions))
    for c in configs:
        c["median"] = statistics.median(c["sps"])
        c["env"].close()


def table(configs: list[dict]) -> str:
    ref = {c["n"]: c["median"] for c in configs if c["backend"] == "reference"}
    gym_same = {(c["n"], c["unc"]): c["median"] for c in configs if c["backend"] == "gymnasium"}
    lines = [f"{'envs':>4}  {'backend':<10} {'options':<9} {'cores':>5} {'steps/s':>9} {'per core':>9} {'x ref':>6} {'x gym':>6}"]
    for c in configs:
        cores = CORES[c["backend"]]
        g = gym_same.get((c["n"], c["unc"]))
        lines.append(
            f"{c['n']:>4}  {c['backend']:<10} {c['unc']:<9} {cores:>5} {c['median']:>9.0f} {c['median'] / cores:>9.0f} "
            f"{c['median'] / ref[c['n']]:>6.2f} {'' if g is None else format(c['median'] / g, '6.2f'):>6}"
        )
    return "\n".join(lines)


def run(args) -> int:
    from jaxlander.provenance import git_revision

    configs = configurations(args)
    print(f"timing {len(configs)} setups x {args.rounds} rounds x {args.duration:g} s (random actions, seed 0)")
    measure(configs, args.duration, args.rounds)
    print(table(configs))
    print(f"git {git_revision()}; median of {args.rounds} interleaved rounds; "
          "ref = gymnasium SyncVectorEnv, no wrappers")
    return 0
