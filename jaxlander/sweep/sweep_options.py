"""What one sweep command asks of its run: SweepOptions, and where its cells run (ExecutorChoice).

The command line builds them (cli.sweep_cli.sweep_options), the driver reads the seeds and budgets,
and schedule.run_jobs the rest. Imports nothing of the package, so every sweep module may use it.
"""

from __future__ import annotations

from dataclasses import dataclass

EXECUTORS = ("local", "ray", "inline")  # executors.make_executor's kinds


@dataclass(frozen=True, kw_only=True)
class ExecutorChoice:
    """Where the cells run: make_executor's kind, its worker count and a Ray address."""

    executor: str = "local"  # local: process pool; ray: Ray tasks; inline: this process
    workers: int = 2  # cells run at once
    address: str | None = None  # Ray cluster address (None: RAY_ADDRESS or a local Ray)

    def __post_init__(self):
        if self.executor not in EXECUTORS:
            raise ValueError(f"executor must be one of {EXECUTORS}, got {self.executor!r}")
        if isinstance(self.workers, bool) or not isinstance(self.workers, int) or self.workers < 1:
            raise ValueError(f"workers must be an int >= 1, got {self.workers!r}")


@dataclass(frozen=True, kw_only=True)
class SweepOptions:
    """What one command asks of its sweeps: which cells, what may be reused, where they run and
    what the run shows."""

    seeds: tuple[int, ...] = (0, 1, 2)  # the population of every cell
    quick: bool = False  # small budgets from each file's [quick] table
    rerun: bool = False  # recompute finished cells
    outputs_only: bool = False  # compute nothing: write the outputs of the cells finished so far
    progress: bool = True  # a progress bar (else a status line every status_every_s)
    where: ExecutorChoice = ExecutorChoice()  # the executor, its workers, a Ray address
    refresh_s: float = 5.0  # how long to wait on running cells between looks
    status_every_s: float = 600.0  # seconds between status lines without a progress bar
