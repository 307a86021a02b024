"""Saved agents: a compressed .npz of numeric arrays plus a JSON header. No pickle, ever.

`np.load(..., allow_pickle=False)` cannot execute code from the file; a file that is not a
jaxlander agent, or is corrupt, raises `AgentFileError` naming the file, what is wrong and what
an agent file is (a file that is not a zip archive at all is refused before np.load, which
would take it for a pickle and suggest unpickling it).
Each agent kind is rebuilt by its loader, called as loader(arrays: dict[str, np.ndarray],
meta: dict) -> agent. AGENT_KINDS maps the kind to a function that imports that loader (so
reading a header imports no JAX), as plain imports a reader and the layout test can follow.
"""

from __future__ import annotations

import json
import zipfile
import zlib
from collections.abc import Callable
from pathlib import Path

import numpy as np

from jaxlander.io import atomic_savez

FORMAT = "jaxlander-agent"
VERSION = 1
_META_KEY = "__meta__"
WHAT_AN_AGENT_FILE_IS = (
    "an agent file is a .npz archive of arrays plus a JSON header, as "
    "`python -m jaxlander train` writes into OUT/agents/"
)


def _random_loader():
    from jaxlander.agents.baselines import random_from_saved

    return random_from_saved


def _sarsa_loader():
    from jaxlander.agents.sarsa_agent import from_saved

    return from_saved


def _dqn_loader():
    from jaxlander.agents.dqn_agent import from_saved

    return from_saved


def _sarsa_pomdp_loader():
    from jaxlander.agents.belief_agents import sarsa_pomdp_from_saved

    return sarsa_pomdp_from_saved


def _sarsa_filter_loader():
    from jaxlander.agents.belief_agents import sarsa_filter_from_saved

    return sarsa_filter_from_saved


def _dqn_filter_loader():
    from jaxlander.agents.belief_agents import dqn_filter_from_saved

    return dqn_filter_from_saved


# The agent kind a file's header names -> the function that imports its loader.
AGENT_KINDS: dict[str, Callable[[], Callable]] = {
    "random": _random_loader,
    "sarsa": _sarsa_loader,
    "dqn": _dqn_loader,
    "sarsa-pomdp": _sarsa_pomdp_loader,
    "sarsa-filter": _sarsa_filter_loader,
    "dqn-filter": _dqn_filter_loader,
}


class AgentFileError(ValueError):
    """A file that cannot be loaded as a jaxlander agent."""


def save_agent(path, kind: str, arrays: dict[str, np.ndarray], meta: dict) -> Path:
    """Write an agent atomically. `meta` must be JSON-serialisable."""
    if kind not in AGENT_KINDS:
        raise ValueError(f"unknown agent kind {kind!r}; known: {sorted(AGENT_KINDS)}")
    if _META_KEY in arrays:
        raise ValueError(f"array name {_META_KEY!r} is reserved")
    header = {"format": FORMAT, "version": VERSION, "kind": kind, "meta": meta}
    blob = np.frombuffer(json.dumps(header, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    path = Path(path)
    if path.suffix != ".npz":
        path = path.with_name(path.name + ".npz")
    return atomic_savez(path, **{_META_KEY: blob}, **{k: np.asarray(v) for k, v in arrays.items()})


def read_agent_file(path) -> tuple[str, dict[str, np.ndarray], dict]:
    """(kind, arrays, meta) from a saved agent, validated."""
    path = Path(path)
    if not path.exists():
        raise AgentFileError(f"{path}: no such agent file; {WHAT_AN_AGENT_FILE_IS}")
    if not path.is_file():
        raise AgentFileError(f"{path}: a folder, not an agent file; {WHAT_AN_AGENT_FILE_IS}")
    # A .npz is a zip archive. Checked first: np.load takes any other file for a pickle and
    # says so, and this loader never unpickles.
    if not zipfile.is_zipfile(path):
        raise AgentFileError(
            f"{path}: not a jaxlander agent file: not a .npz (zip) archive, or a truncated one; "
            f"{WHAT_AN_AGENT_FILE_IS}"
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {k: data[k] for k in data.files}
    except (zipfile.BadZipFile, zlib.error, OSError, EOFError) as exc:
        raise AgentFileError(
            f"{path}: not a jaxlander agent file: a damaged .npz archive ({exc}); "
            f"{WHAT_AN_AGENT_FILE_IS}"
        ) from exc
    except ValueError as exc:  # numpy's refusal of an object array, or a malformed .npy member
        raise AgentFileError(
            f"{path}: not a jaxlander agent file: it holds an array that is not plain "
            f"numbers (object arrays need pickle, which this loader never uses); "
            f"{WHAT_AN_AGENT_FILE_IS}"
        ) from exc
    if _META_KEY not in arrays:
        raise AgentFileError(
            f"{path}: .npz archive without a jaxlander header ({_META_KEY!r}), so not "
            f"an agent file; {WHAT_AN_AGENT_FILE_IS}"
        )
    try:
        header = json.loads(arrays.pop(_META_KEY).tobytes().decode("utf-8"))
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise AgentFileError(f"{path}: corrupt jaxlander header: {exc}") from exc
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise AgentFileError(f"{path}: header format is not {FORMAT!r}")
    if header.get("version") != VERSION:
        raise AgentFileError(
            f"{path}: agent format version {header.get('version')!r}; "
            f"this jaxlander reads {VERSION}"
        )
    kind = header.get("kind")
    if kind not in AGENT_KINDS:
        raise AgentFileError(f"{path}: unknown agent kind {kind!r}; known: {sorted(AGENT_KINDS)}")
    return kind, arrays, header.get("meta", {})


def load_agent(path):
    """The saved agent at `path`, with `act(obs (B, 8)) -> (B,)` and, if stateful, `reset(mask)`."""
    kind, arrays, meta = read_agent_file(path)
    loader = AGENT_KINDS[kind]()
    try:
        return loader(arrays, meta)
    except (KeyError, ValueError, TypeError) as exc:
        raise AgentFileError(
            f"{path}: {kind} agent file is incomplete or inconsistent: {exc}"
        ) from exc


def save_agent_object(path, agent) -> Path:
    """Save any agent exposing `kind`, `arrays()` and `meta()`."""
    return save_agent(path, agent.kind, agent.arrays(), agent.meta())
