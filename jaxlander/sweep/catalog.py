"""The sweeps this project ships: their names, one-line descriptions and where their files are.

The top-level `sweeps/` folder of the source tree is the one source of the sweep files. A wheel
ships it as the data folder `jaxlander/sweeps/` (pyproject.toml maps it there), so an installed
package finds its sweeps from any working directory; a source checkout or an editable install
reads `sweeps/` itself.
"""

from __future__ import annotations

from importlib import resources
from pathlib import Path

# `paper` also runs the two ablations (the report explains the Sarsa scheme ranking and the
# paper DQN's divergence with them) and robust, the generalist beyond the paper.
PAPER_SWEEPS = (
    "discretization",
    "hidden",
    "forces",
    "noise",
    "failure",
    "combined",
    "sarsa-ablation",
    "dqn-ablation",
    "robust",
)
SWEEP_HELP = {
    "discretization": "Sarsa schemes 5x4y, 7x5y, 3x3y, 1x1y, naive, and the random agent",
    "hidden": "DQN with 64, 128 and 256 hidden units",
    "forces": "six random-force regimes x Sarsa and DQN, vanilla and retrained",
    "noise": "noisy x (sd 0.05, 0.1) x Sarsa and DQN, vanilla and retrained",
    "failure": "engine failure p = 0.2 x Sarsa and DQN, vanilla and retrained",
    "combined": "noise 0.05 + failure 0.2 + regular_11, vanilla and retrained",
    "paper": "the six above, sarsa-ablation, dqn-ablation and robust, then results/REPORT.md",
    "sarsa-full": "Sarsa at 10,000 episodes, gamma 0.95 and 0.99: clean, noise, failure (not in "
    "paper)",
    "sarsa-ablation": "Sarsa 5x4y vs 7x5y, one setting changed: gamma, envs per seed, epsilon "
    "(part of paper)",
    "dqn-ablation": "the paper's DQN at 128 units with and without a target network (part of "
    "paper)",
    "robust": "beyond the paper: a generalist DQN over a mixture of conditions vs the specialists "
    "(part of paper)",
}
SWEEP_NAMES = tuple(SWEEP_HELP)
FILE_SWEEPS = tuple(n for n in SWEEP_NAMES if n != "paper")  # the names with a file of their own


def sweeps_dir() -> Path:
    """The folder that holds the shipped sweep files."""
    source_root = Path(__file__).resolve().parents[2]
    if (source_root / "pyproject.toml").is_file() and (source_root / "sweeps").is_dir():
        return source_root / "sweeps"  # a source checkout (or an editable install of one)
    return Path(str(resources.files("jaxlander") / "sweeps"))  # the wheel's copy


SWEEPS_DIR = sweeps_dir()


class UnknownSweep(ValueError):
    """NAME is neither a shipped sweep nor a sweep file; the message says which and what is."""


def is_path(name: str) -> bool:
    """NAME names a file (a .toml, a path with a folder, or a file that exists), not a sweep
    name."""
    return name.endswith(".toml") or "/" in name or Path(name).is_file()


def sweep_path(name: str) -> Path:
    """The file of sweep NAME (a shipped name or a path to a .toml file); UnknownSweep if none."""
    if name in FILE_SWEEPS:
        path = SWEEPS_DIR / f"{name}.toml"
        if not path.is_file():
            raise UnknownSweep(
                f"sweep {name!r} is one of jaxlander's but its file {path} is missing; the "
                "installation is incomplete (reinstall jaxlander)"
            )
        return path
    if is_path(name):
        path = Path(name)
        if not path.is_file():
            raise UnknownSweep(
                f"sweep file {name} does not exist"
                if not path.exists()
                else f"sweep file {name} is not a file"
            )
        return path
    raise UnknownSweep(
        f"unknown sweep {name!r}; valid names: {', '.join(SWEEP_NAMES)}, or the path of a .toml "
        "sweep file"
    )


def paper_paths() -> list[Path]:
    return [sweep_path(n) for n in PAPER_SWEEPS]


def default_root(quick: bool) -> Path:
    return Path("results") / "quick" if quick else Path("results")
