"""Checkpoints of any pytree (train state, replay buffer, keys) as .npz + JSON, no pickle.

Leaves are stored under their pytree key paths; typed PRNG keys are stored as their raw key
data and re-wrapped on load. Loading needs a template pytree of the same structure (the
trainer builds a fresh state from its config), and checks every path, shape and dtype, so a
checkpoint from a different config fails loudly instead of loading garbage. Every array is read
whole, so a truncated or corrupted file (the zip's CRC-32 of each array) is CheckpointError too.
`previous=` keeps the file a save replaces (resume.RunDir keeps the last two).

JAX is imported inside the functions that touch pytrees: reading a checkpoint's metadata
(`read_meta`, what `train --resume` checks before anything starts) needs only NumPy.
"""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from jaxlander.io import atomic_write_bytes, savez_bytes

FORMAT = "jaxlander-checkpoint"
_META_KEY = "__meta__"


class CheckpointError(ValueError):
    """A checkpoint that does not match, or is not a jaxlander checkpoint."""


def _is_key(leaf) -> bool:
    import jax

    return isinstance(leaf, jax.Array) and jax.dtypes.issubdtype(leaf.dtype, jax.dtypes.prng_key)


def _flatten(tree) -> tuple[dict[str, np.ndarray], list[str]]:
    import jax

    arrays, keys = {}, []
    for path, leaf in jax.tree_util.tree_flatten_with_path(tree)[0]:
        name = jax.tree_util.keystr(path)
        if _is_key(leaf):
            keys.append(name)
            leaf = jax.random.key_data(leaf)
        arrays[name] = np.asarray(leaf)
    return arrays, keys


def save_checkpoint(path, tree, meta: dict, *, previous=None) -> Path:
    """Write `tree` and JSON-serialisable `meta` atomically to `path` (.npz); with `previous`,
    the file `path` held becomes `previous` once the new one is written (io.atomic_write_bytes).
    A write that fails raises io.WriteError and leaves both files as they were."""
    arrays, keys = _flatten(tree)
    header = {"format": FORMAT, "prng_keys": keys, "meta": meta}
    blob = np.frombuffer(json.dumps(header, sort_keys=True).encode("utf-8"), dtype=np.uint8)
    return atomic_write_bytes(path, savez_bytes(**{_META_KEY: blob}, **arrays), previous=previous)


def read_meta(path) -> dict:
    """The checkpoint's metadata; reads the JSON header only, not the arrays."""
    return _read(path, header_only=True)[1]["meta"]


def _read(path, header_only: bool = False) -> tuple[dict[str, np.ndarray], dict]:
    path = Path(path)
    if path.is_file() and not zipfile.is_zipfile(path):  # np.load would take it for a pickle
        raise CheckpointError(
            f"{path}: not a readable jaxlander checkpoint: not a .npz (zip) archive, "
            f"or a truncated one"
        )
    try:
        with np.load(path, allow_pickle=False) as data:
            names = [_META_KEY] if header_only else data.files
            arrays = {k: data[k] for k in names}
        header = json.loads(arrays.pop(_META_KEY).tobytes().decode("utf-8"))
    except Exception as exc:  # damaged bytes fail anywhere in the zip, zlib or .npy parsers
        raise CheckpointError(
            f"{path}: not a readable jaxlander checkpoint: {exc or type(exc).__name__}"
        ) from exc
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise CheckpointError(f"{path}: format is not {FORMAT!r}")
    return arrays, header


def read_checkpoint(path) -> tuple[dict[str, np.ndarray], dict]:
    """(arrays by key path, header) of a whole, readable checkpoint; CheckpointError otherwise."""
    return _read(path)


def load_checkpoint(path, template):
    """(tree shaped like `template`, meta) from `path`."""
    return tree_from(read_checkpoint(path), template, path)


def tree_from(checkpoint: tuple[dict[str, np.ndarray], dict], template, path):
    """(tree shaped like `template`, meta) from what read_checkpoint returned."""
    import jax

    arrays, header = checkpoint
    key_paths = set(header["prng_keys"])
    leaves_with_paths, treedef = jax.tree_util.tree_flatten_with_path(template)
    expected = {jax.tree_util.keystr(p) for p, _ in leaves_with_paths}
    if expected != set(arrays):
        missing, extra = sorted(expected - set(arrays)), sorted(set(arrays) - expected)
        raise CheckpointError(
            f"{path}: state structure differs from this config "
            f"(missing {missing[:5]}, unexpected {extra[:5]})"
        )
    leaves = []
    for p, like in leaves_with_paths:
        name = jax.tree_util.keystr(p)
        value = arrays[name]
        if name in key_paths:
            leaves.append(jax.random.wrap_key_data(value))
            continue
        like = np.asarray(like)
        if value.shape != like.shape or value.dtype != like.dtype:
            raise CheckpointError(
                f"{path}: {name} is {value.dtype}{list(value.shape)}, this config "
                f"needs {like.dtype}{list(like.shape)}"
            )
        leaves.append(jax.numpy.asarray(value))
    return jax.tree_util.tree_unflatten(treedef, leaves), header["meta"]
