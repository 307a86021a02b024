"""python -m jaxlander.sweep.publish CELL --seed K --out FILE.npz: one seed's agent of a finished
train cell as a saved agent file of its own.

The file is the cell's `agents/seedK.npz` with the same arrays; its header gains where it came
from: the cell (its folder and hash), the training budget and the exact env it trained in (a
mixture's every component), so `load_agent` users can read what the agent was trained for.
A sidecar FILE.json holds the provenance of the publishing command.
"""

from __future__ import annotations

import json
from pathlib import Path

from jaxlander.arguments import documented_parser, seed_int


class PublishError(ValueError):
    """The cell cannot be published; the message names the path and what is wrong."""


def cell_origin(cell_dir: Path, seed: int) -> dict:
    """The header fields that say where seed `seed`'s agent of the train cell in `cell_dir` came
    from."""
    from jaxlander.provenance import recorded_path

    try:
        record = json.loads((cell_dir / "cell.json").read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        raise PublishError(f"{cell_dir}: not a finished sweep cell (cell.json: {exc})") from None
    if record.get("kind") != "train":
        raise PublishError(
            f"{cell_dir}: a {record.get('kind')!r} cell holds no agents of its own; publish its "
            "source train cell"
        )
    if seed not in record.get("seeds", []):
        raise PublishError(
            f"{cell_dir}: no seed {seed}; the cell trained seeds {record.get('seeds')}"
        )
    settings = record["settings"]
    return {
        "source_cell": recorded_path(cell_dir),
        "cell_hash": record["hash"],
        "cell_label": record["label"],
        "algorithm": record["algorithm"],
        "trained_in": settings["env"],
        "train_config": settings["config"],
        "train_env_steps_per_seed": settings["config"].get("total_steps"),
        "published_seed": seed,
        "seed_choice": "the seed asked for (no selection on evaluation scores)",
    }


def publish(cell_dir: Path, seed: int, out: Path) -> Path:
    """Write seed `seed`'s agent of `cell_dir` to `out` with its origin in the header; returns
    the path."""
    from jaxlander.agents.saved import read_agent_file, save_agent

    origin = cell_origin(cell_dir, seed)
    source = cell_dir / "agents" / f"seed{seed}.npz"
    if not source.is_file():
        raise PublishError(f"{source}: missing; the cell's agent files are incomplete")
    kind, arrays, meta = read_agent_file(source)
    return save_agent(out, kind, arrays, {**meta, "origin": origin})


def main(argv=None) -> int:
    from jaxlander.agents.saved import AgentFileError
    from jaxlander.io import atomic_write_json
    from jaxlander.provenance import provenance

    p = documented_parser("python -m jaxlander.sweep.publish", __doc__)
    p.add_argument(
        "cell", type=Path, help="a finished train cell's folder, e.g. results/robust/cells/HASH"
    )
    p.add_argument("--seed", type=seed_int, default=0, help="whose agent to publish (default 0)")
    p.add_argument(
        "--out", type=Path, required=True, help="the agent file to write, e.g. results/agents/X.npz"
    )
    args = p.parse_args(argv)
    try:
        path = publish(args.cell, args.seed, args.out)
    except (PublishError, AgentFileError) as exc:
        p.exit(2, f"{p.prog}: error: {exc}\n")
    atomic_write_json(
        path.with_suffix(".json"),
        provenance(agent=str(path), source_cell=str(args.cell), seed=args.seed),
    )
    print(f"{path} <- {args.cell} seed {args.seed}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
