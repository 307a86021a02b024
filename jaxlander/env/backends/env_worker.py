"""Worker process of the two-process backends:
`python -m jaxlander.env.backends.env_worker PATH N KIND OPTIONS_JSON`.

Steps N sub-envs of KIND (lean or gymnasium) on command. Reads one command byte from stdin (h:
hello, r: reset with the seeds in the shared file, s: step with the actions there, q: quit),
writes the results into the shared file and answers b"k" on stdout. On an error it prints the
traceback to stderr and exits.
"""

from __future__ import annotations

import os
import sys

from jaxlander.env.backends.parallel import (
    applied_forces,
    half_env,
    options_from_json,
    read_byte,
    shared_arrays,
    write_conditions,
)


def _write_step(sh: dict, result, force_names) -> None:
    obs, reward, terminated, truncated, info = result
    sh["obs"][:] = obs
    sh["reward"][:] = reward
    sh["terminated"][:] = terminated
    sh["truncated"][:] = truncated
    stepped = info.get("_executed_action", info.get("_applied_force"))
    sh["stepped"][:] = False if stepped is None else stepped
    sh["executed"][:] = info.get("executed_action", 0)
    sh["failed"][:] = info.get("engine_failed", False)
    sh["applied"][:] = applied_forces(info, len(reward))
    if force_names is not None:
        write_conditions(sh, info, force_names)


def serve(path: str, n: int, kind: str, options_json: str) -> None:
    sh = shared_arrays(path, n, create=False)
    options = options_from_json(options_json)
    env = half_env(kind, n, options)
    force_names = None if options.mixture is None else options.mixture.force_names
    stdin, stdout = sys.stdin.fileno(), sys.stdout.fileno()
    os.set_blocking(stdin, False)
    while True:
        cmd = read_byte(stdin)
        if cmd in (b"q", b""):
            return
        if cmd == b"r":
            seeds = [int(s) if ok else None for s, ok in zip(sh["seeds"], sh["seeded"])]
            obs, info = env.reset(seed=seeds)
            sh["obs"][:] = obs
            if force_names is not None:
                write_conditions(sh, info, force_names)
        elif cmd == b"s":
            _write_step(sh, env.step(sh["actions"].copy()), force_names)
        elif cmd != b"h":
            raise ValueError(f"unknown command {cmd!r}")
        os.write(stdout, b"k")


if __name__ == "__main__":
    serve(sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4])
