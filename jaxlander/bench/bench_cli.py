"""Benchmarks: `python -m jaxlander.bench {env,dqn,e2e,replay,soak} ...`.

env  env steps/s of every backend beside the plain gymnasium reference (jaxlander/bench/env.py)
dqn  DQN learner timings (jaxlander/bench/dqn_solve.py; its own arguments follow `dqn`)
e2e  one Sarsa or DQN training run per env backend, side by side (jaxlander/bench/e2e.py)
replay  us per DQN update and store call, per replay capacity (jaxlander/bench/replay_timing.py)
soak  SIGKILL a sweep / training run at random moments, resume, compare (jaxlander/bench/soak.py)
"""

from __future__ import annotations

import argparse
import sys


def build_parser() -> argparse.ArgumentParser:
    from jaxlander.bench import env as bench_env

    parser = argparse.ArgumentParser(
        prog="python -m jaxlander.bench", description=__doc__.split("\n\n")[0]
    )
    sub = parser.add_subparsers(dest="what", required=True, metavar="{env,dqn,e2e,replay,soak}")
    env = sub.add_parser("env", help="env steps/s per backend and uncertainty, with ratios")
    bench_env.add_arguments(env)
    sub.add_parser(
        "dqn",
        help="DQN learner timings (arguments: python -m jaxlander.bench dqn --help)",
        add_help=False,
    )
    sub.add_parser(
        "e2e",
        help="a training run per env backend, side by side (arguments: "
        "python -m jaxlander.bench e2e --help)",
        add_help=False,
    )
    sub.add_parser(
        "replay",
        help="us per update and store call per replay capacity (arguments: "
        "python -m jaxlander.bench replay --help)",
        add_help=False,
    )
    sub.add_parser(
        "soak",
        help="kill a sweep or training run at random moments, resume it, compare it "
        "with an uninterrupted one (arguments: python -m jaxlander.bench soak "
        "--help)",
        add_help=False,
    )
    return parser


def main(argv: list[str] | None = None) -> int:
    from jaxlander.provenance import pin_revision

    pin_revision()
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv[:1] == ["dqn"]:
        try:
            from jaxlander.bench import dqn_solve as bench_dqn
        except ImportError as err:
            print(
                "python -m jaxlander.bench dqn: jaxlander.bench.dqn_solve is not available "
                f"({err})",
                file=sys.stderr,
            )
            return 2
        return bench_dqn.main(argv[1:]) or 0
    if argv[:1] == ["e2e"]:
        from jaxlander.bench import e2e as bench_e2e

        return bench_e2e.main(argv[1:]) or 0
    if argv[:1] == ["soak"]:
        from jaxlander.bench import soak as bench_soak

        return bench_soak.main(argv[1:])
    if argv[:1] == ["replay"]:
        from jaxlander.bench import replay_timing as bench_replay

        return bench_replay.main(argv[1:]) or 0
    args = build_parser().parse_args(argv)
    from jaxlander.bench import env as bench_env

    return bench_env.run(args)


if __name__ == "__main__":
    sys.exit(main())
