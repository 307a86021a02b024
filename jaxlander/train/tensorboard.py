"""--tensorboard DIR: every metrics.csv row also as TensorBoard scalars (tensorboardX, an extra).

One run folder per seed (DIR/seed0, DIR/seed1, ...), so TensorBoard overlays the seeds on one
chart per tag. Tags are CleanRL's flat names (TAGS); each value's step is the seed's env steps
when its episode ended (metrics.csv's env_steps); empty cells (no TD loss before learning
starts, none for Sarsa) are not written. On --resume each seed's writer purges the steps after
the checkpoint, which are logged again, as metrics.csv is truncated back to it.

Each writer opens an event file of its own: tensorboardX names the file by the second and the
host (events.out.tfevents.SECONDS.HOST) and opens it for writing from scratch, so a resumed
run that starts in the crashed run's second would empty the crashed run's file and lose every
step before the checkpoint. The k-th writer of a seed's folder adds the suffix .runK (three
digits, so the files of one second sort in the order they were written, as TensorBoard reads
them).

tensorboardX is optional: `pip install "jaxlander[tensorboard]"`. It is imported only when the
flag is given, so a run without it is unchanged; asking for it without the package is a
ValueError naming the install command (the CLI prints it on one line and exits 2, before
anything is written).
"""

from __future__ import annotations

from pathlib import Path

TAGS = {  # metrics.csv column -> TensorBoard tag
    "return": "charts/episodic_return",
    "length": "charts/episodic_length",
    "truncated": "charts/truncated",
    "episode": "charts/episode",
    "epsilon": "charts/epsilon",
    "td_loss": "losses/td_loss",
    "q_mean": "losses/q_values",
    "steps_per_s": "charts/SPS",
    "wall_s": "charts/wall_s",
}
INSTALL = 'pip install "jaxlander[tensorboard]"'


def require_tensorboardx():
    """tensorboardX's SummaryWriter, or a ValueError saying how to install it."""
    try:
        from tensorboardX import SummaryWriter
    except ImportError:
        raise ValueError(
            f"--tensorboard needs the optional package tensorboardX, which is not "
            f"installed: {INSTALL} (or: pip install tensorboardX)"
        ) from None
    return SummaryWriter


def fresh_suffix(folder: Path) -> str:
    """`.runK`, K the number of event files already in `folder`, or the next K no file there
    ends with."""
    names = [p.name for p in folder.glob("events.out.tfevents.*")] if folder.is_dir() else []
    k = len(names)
    while any(name.endswith(f".run{k:03d}") for name in names):
        k += 1
    return f".run{k:03d}"


class TensorBoardLog:
    """Per-seed SummaryWriters under `logdir`; `purge_steps`: {seed: first step to drop}."""

    def __init__(self, logdir, *, purge_steps: dict[int, int] | None = None):
        self._writer_class = require_tensorboardx()
        self.logdir = Path(logdir)
        self.purge_steps = dict(purge_steps or {})
        self._writers: dict[int, object] = {}

    def _writer(self, seed: int):
        if seed not in self._writers:
            folder = self.logdir / f"seed{seed}"
            self._writers[seed] = self._writer_class(
                str(folder),
                purge_step=self.purge_steps.get(seed),
                filename_suffix=fresh_suffix(folder),
            )
        return self._writers[seed]

    def write(self, row: dict) -> None:
        """One metrics.csv row (its values as written there: numbers or text, '' when empty)."""
        writer, step = self._writer(int(row["seed"])), int(row["env_steps"])
        for column, tag in TAGS.items():
            value = row.get(column)
            if value is not None and value != "":
                writer.add_scalar(tag, float(value), step)

    def flush(self) -> None:
        for writer in self._writers.values():
            writer.flush()

    def close(self) -> None:
        for writer in self._writers.values():
            writer.close()
        self._writers.clear()
