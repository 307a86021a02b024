"""What `bench soak` kills and resumes: its three kinds of run (a quick sweep, `train sarsa`,
`train dqn`), each as a Target: how it starts or resumes, where its commits' temporaries appear,
and what a kill during a commit leaves behind.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from pathlib import Path

BUILTIN_SWEEP = """description = "soak: six small cells"
[base]
sarsa.episodes = 6
random.episodes = 4
random.num_envs = 2
eval.episodes = 4
eval.num_envs = 2
[grid]
agent = [{ label = "sarsa", algorithm = "sarsa", sarsa.scheme = "1x1y" }, \
{ label = "random", algorithm = "random" }]
"env.failure" = [0.0, 0.1, 0.2]
"""
SARSA = (
    "--scheme",
    "3x3y",
    "--episodes",
    "40",
    "--seeds",
    "0,1",
    "--envs-per-seed",
    "2",
    "--eval-episodes",
    "2",
)
DQN = (
    "--hidden",
    "16",
    "--total-steps",
    "6000",
    "--envs-per-seed",
    "2",
    "--seeds",
    "0",
    "--eval-episodes",
    "2",
)
KINDS = ("sweep", "sarsa", "dqn")


@dataclass(frozen=True)
class Target:
    """How to start, resume and watch one kind of run writing into OUT."""

    name: str
    argv: object  # out -> argv of the next start (a resume, once there is something to resume)
    commit_dir: object  # out -> the folder a commit's temporaries appear in
    begins_commit: object  # file name -> whether it is the temporary a commit starts with
    leftover: object  # file name -> whether a killed commit leaves it behind
    damaged_marks: tuple[
        str, ...
    ]  # what the runs print when they find a damaged cell or checkpoint


def sweep_target(sweep_file: Path, workers: int, executor: str = "local") -> Target:
    def argv(out):
        return [
            sys.executable,
            "-m",
            "jaxlander.sweep",
            str(sweep_file),
            "--out",
            str(out),
            "--seeds",
            "0,1",
            "--workers",
            str(workers),
            "--executor",
            executor,
            "--no-progress",
        ]

    def is_tmp(name):
        return name.startswith(".tmp-")  # sweep/store.py: cells/.tmp-<hash>-XXXX/

    return Target("sweep", argv, lambda out: Path(out) / "cells", is_tmp, is_tmp, ("damaged cell",))


def train_target(algorithm: str, settings: tuple[str, ...], every: str) -> Target:
    def argv(out):
        resume = any((Path(out) / n).is_file() for n in ("checkpoint.npz", "checkpoint.prev.npz"))
        where = ["--resume", str(out)] if resume else [*settings, "--out", str(out)]
        return [
            sys.executable,
            "-m",
            "jaxlander",
            "train",
            algorithm,
            *where,
            "--checkpoint-every",
            every,
            "--no-progress",
        ]

    def leftover(name):  # io.atomic_write_bytes' temporaries of the two checkpoints
        return name.startswith((".checkpoint.npz.", ".checkpoint.prev.npz.")) and name.endswith(
            ".tmp"
        )

    return Target(
        algorithm,
        argv,
        Path,
        lambda n: n.startswith(".checkpoint.npz.") and n.endswith(".tmp"),
        leftover,
        ("checkpoint not usable",),
    )
