"""Run one cell, in whatever process or Ray worker the executor chose.

`run_cell(payload)` takes plain data (the cell's settings, seeds and, for an evaluate cell,
its source agents' file bytes) and returns plain data: the files of the finished cell as
{relative path: bytes}. It writes nothing itself; the driver commits the files atomically,
so a worker on another machine needs no shared disk, and a killed worker leaves nothing.
"""

from __future__ import annotations

import json
import tempfile
import time
from pathlib import Path

from jaxlander.env.options import EnvOptions
from jaxlander.io import atomic_write_text, json_text
from jaxlander.sweep.schema import ALGORITHM_TRAINERS, FIXED_AGENTS, POLICIES, EnvSettings

CELL_FILE = "cell.json"


def cell_payload(cell, source_agents: dict[str, bytes] | None = None) -> dict:
    from jaxlander.provenance import pin_revision

    return {
        "hash": cell.hash,
        "kind": cell.kind,
        "algorithm": cell.algorithm,
        "label": cell.label,
        "point": cell.point,
        "settings": cell.settings,
        "seeds": list(cell.seeds),
        "source_agents": source_agents or {},
        "git_revision": pin_revision(),
    }


def cell_provenance(payload: dict) -> dict:
    """Where and with what this cell was computed: it travels with the cell when it is reused."""
    import datetime as dt

    from jaxlander.provenance import machine, package_versions

    return {
        "git_revision": payload.get("git_revision", "unknown"),
        "date": dt.datetime.now(dt.timezone.utc).isoformat(timespec="seconds"),
        "machine": machine(),
        "packages": package_versions(),
    }


class ProgressFile:
    """A running cell's progress for the driver's ETA (eta.Eta.progressed): {"fraction": share of
    the training budget behind it, "elapsed_s": since the cell started}, written atomically at
    most every `every_s`. Only where the driver can read the worker's disk (the local executor)."""

    def __init__(self, path, start: float, every_s: float = 5.0):
        self.path, self.start, self.every_s, self.last = Path(path), start, every_s, float("-inf")

    def __call__(self, fraction: float) -> None:
        now = time.perf_counter()
        if now - self.last < self.every_s:
            return
        self.last = now
        atomic_write_text(
            self.path, json_text({"fraction": float(fraction), "elapsed_s": now - self.start})
        )


def read_progress(path) -> tuple[float, float, float] | None:
    """(fraction, elapsed_s, seconds since it was written) from a ProgressFile, or None."""
    try:
        path = Path(path)
        report = json.loads(path.read_text())
        return (
            float(report["fraction"]),
            float(report["elapsed_s"]),
            max(time.time() - path.stat().st_mtime, 0.0),
        )
    except (OSError, ValueError, KeyError, TypeError):
        return None  # not written yet, or gone with its finished cell


def _fixed_agents(algorithm: str, seeds, env: EnvOptions):
    """A train cell of an agent that learns nothing: one controller per seed, no episodes (its
    greedy evaluation on each seed's held-out env seeds is the whole cell)."""
    import numpy as np

    from jaxlander.env.heuristic import HeuristicAgent
    from jaxlander.env.rollout import Episodes
    from jaxlander.train.result import SeedRun, TrainResult

    none = Episodes(*(np.zeros(0, dt) for dt in ("i4", "i4", "f8", "i4", "?", "i8")))
    runs = tuple(SeedRun(seed=s, agent=HeuristicAgent(), episodes=none) for s in seeds)
    return TrainResult(algorithm, {}, env.describe(), runs, wall_time_s=0.0, env_steps=0)


def train(algorithm: str, config, seeds, env: EnvOptions, options: dict, on_progress=None):
    spec = ALGORITHM_TRAINERS[algorithm]
    if algorithm in FIXED_AGENTS:
        return _fixed_agents(algorithm, seeds, env)
    if spec is None:
        from jaxlander.train.random_baseline import train_random

        return train_random(
            seeds,
            episodes=config.episodes,
            num_envs=config.num_envs,
            env=env,
            on_progress=on_progress,
        )
    return spec()(config, tuple(seeds), env, progress=False, on_progress=on_progress, **options)


def _agent_bytes(agent) -> bytes:
    from jaxlander.agents.saved import save_agent_object

    with tempfile.TemporaryDirectory() as tmp:
        return save_agent_object(Path(tmp) / "agent.npz", agent).read_bytes()


def _load_agent_bytes(blob: bytes):
    from jaxlander.agents.saved import load_agent

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "agent.npz"
        path.write_bytes(blob)
        return load_agent(path)


def _evaluate_all(agents: dict[int, object], settings: dict, env: EnvSettings) -> dict:
    from jaxlander.train.eval_protocol import evaluate_population

    ev = settings["eval"]
    return evaluate_population(
        agents, episodes=ev["episodes"], num_envs=ev["num_envs"], options=env.options()
    )


def _evals_csv(evals: dict) -> str:
    from jaxlander.analysis.train_outputs import csv_text

    rows = (
        (seed, i, f"{r:.4f}", int(n))
        for seed, e in evals.items()
        for i, (r, n) in enumerate(zip(e.returns, e.lengths))
    )
    return csv_text(["seed", "episode", "return", "length"], rows)


def _train_cell(
    payload: dict, env: EnvSettings, start: float
) -> tuple[dict, dict[str, bytes], dict]:
    """A train cell's agents {seed: agent}, its files (returns.csv, agents/) and record fields."""
    from jaxlander.analysis.train_outputs import returns_csv
    from jaxlander.sweep.cells import build_config

    settings, seeds = payload["settings"], payload["seeds"]
    config, _ = build_config(payload["algorithm"], settings["config"])
    report = ProgressFile(payload["progress_file"], start) if payload.get("progress_file") else None
    result = train(
        payload["algorithm"],
        config,
        seeds,
        env.options(),
        settings["train_options"],
        on_progress=report,
    )
    agents = {run.seed: run.agent for run in result.runs}
    # returns.csv gets the condition columns under a mixture
    files = {"returns.csv": returns_csv(result).encode()}
    for seed, agent in agents.items():
        if payload["algorithm"] not in FIXED_AGENTS:  # a controller has nothing to save
            files[f"agents/seed{seed}.npz"] = _agent_bytes(agent)
    fields = dict(
        train_wall_time_s=result.wall_time_s,
        env_steps=result.env_steps,
        train_episodes=int(sum(r.episodes.ret.size for r in result.runs)),
        train_episodes_per_seed=[int(r.episodes.ret.size) for r in result.runs],
        train_config=result.config,
        backend=result.backend,
        train_extra=result.extra,
    )
    return agents, files, fields


def _source_cell_agents(payload: dict, env: EnvSettings) -> dict:
    """An evaluate cell's agents: its source cell's, wrapped in the cell's policy if it has one."""
    settings = payload["settings"]
    agents = {int(s): _load_agent_bytes(b) for s, b in payload["source_agents"].items()}
    policy = POLICIES[settings["agent"]["policy"]]
    if policy is not None:
        wrap = policy()
        agents = {s: wrap(a, env) for s, a in agents.items()}
    return agents


def run_cell(payload: dict) -> dict[str, bytes]:
    """Train and/or evaluate one cell; its files as {relative path: bytes}."""
    from jaxlander.analysis.train_outputs import evaluation_summary

    start, cpu_start = time.perf_counter(), time.process_time()
    record = {
        k: payload[k] for k in ("hash", "kind", "algorithm", "label", "point", "settings", "seeds")
    }
    env = EnvSettings(**payload["settings"]["env"])  # the cell's condition, built once
    if payload["kind"] == "train":
        agents, files, fields = _train_cell(payload, env, start)
        record.update(fields)
    else:
        agents, files = _source_cell_agents(payload, env), {}
        record.update(train_episodes=0, env_steps=0)
    evals = _evaluate_all(agents, payload["settings"], env)
    files["evals.csv"] = _evals_csv(evals).encode()
    summary = evaluation_summary(evals)
    record.update(
        summary,
        mean=summary["mean_over_seeds"],
        ci_low=summary["ci_low_over_seeds"],
        ci_high=summary["ci_high_over_seeds"],
        eval_episodes=int(sum(e.returns.size for e in evals.values())),
        wall_time_s=time.perf_counter() - start,
        cpu_time_s=time.process_time() - cpu_start,
        provenance=cell_provenance(payload),
    )
    files["cell.json"] = json_text(record).encode()
    return files
