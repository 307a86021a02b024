"""A uniform replay buffer kept on the JAX side: a ring of transitions as a NamedTuple pytree.

`add` takes a batch with a `valid` mask and writes only the valid rows, packed contiguously
(positions from a cumulative sum; invalid rows are scattered out of bounds and dropped), so
the ring never holds gymnasium's autoreset steps. `terminated` is stored as the
no-bootstrap flag: a truncated (time-limit) transition is stored with terminated=False and
bootstraps from its next observation. Everything is jittable and vmappable over seeds.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from jaxlander.lander import OBS_DIM


class Batch(NamedTuple):
    """Transitions (s, a, r, s', terminated): leading dims are the batch."""

    obs: jax.Array  # (n, 8) float32
    action: jax.Array  # (n,) int32
    reward: jax.Array  # (n,) float32
    next_obs: jax.Array  # (n, 8) float32
    terminated: jax.Array  # (n,) bool: no bootstrap


class ReplayState(NamedTuple):
    data: Batch  # each field (capacity, ...)
    ptr: jax.Array  # () int32, next write position
    size: jax.Array  # () int32, filled rows (<= capacity)


def init(capacity: int, obs_dim: int = OBS_DIM) -> ReplayState:
    if not isinstance(capacity, int) or capacity < 1:
        raise ValueError(f"replay capacity must be an int >= 1, got {capacity!r}")
    data = Batch(
        obs=jnp.zeros((capacity, obs_dim), jnp.float32),
        action=jnp.zeros((capacity,), jnp.int32),
        reward=jnp.zeros((capacity,), jnp.float32),
        next_obs=jnp.zeros((capacity, obs_dim), jnp.float32),
        terminated=jnp.zeros((capacity,), bool),
    )
    return ReplayState(data=data, ptr=jnp.zeros((), jnp.int32), size=jnp.zeros((), jnp.int32))


def capacity(state: ReplayState) -> int:
    return state.data.action.shape[0]


def add(state: ReplayState, batch: Batch, valid: jax.Array) -> ReplayState:
    """Append the rows of `batch` where `valid` (n,) is True, in order, wrapping around.

    If more than `capacity` valid rows arrive at once, only the last `capacity` are kept.
    """
    cap = capacity(state)
    valid = valid.astype(jnp.int32)
    n_valid = valid.sum()
    rank = jnp.cumsum(valid) - 1  # order among valid rows
    keep = (valid > 0) & (rank >= n_valid - cap)
    pos = jnp.where(keep, (state.ptr + rank) % cap, cap)  # cap is out of bounds: dropped
    data = jax.tree.map(lambda buf, x: _scatter_rows(buf, pos, x), state.data, batch)
    return ReplayState(
        data=data, ptr=(state.ptr + n_valid) % cap, size=jnp.minimum(state.size + n_valid, cap)
    )


def _scatter_rows(buf: jax.Array, pos: jax.Array, x: jax.Array) -> jax.Array:
    """buf[pos] = x in place, rows at out-of-bounds positions dropped.

    One extra, always dropped row keeps this a scatter for a one-row chunk: XLA turns a
    one-index scatter into a dynamic-update-slice, fuses that into the minibatch gathers
    that read the ring next, and then copies the whole ring on every call to keep the old
    ring for them (the paper preset's update call was 3-5x slower at 1M rows than at 100k).
    """
    pos = jnp.append(pos, buf.shape[0])
    x = jnp.concatenate([x.astype(buf.dtype), jnp.zeros((1,) + x.shape[1:], buf.dtype)])
    return buf.at[pos].set(x, mode="drop")


def sample(state: ReplayState, key: jax.Array, batch_size: int) -> Batch:
    """`batch_size` rows drawn uniformly with replacement from the filled part."""
    return rows(state, sample_indices(state, key, batch_size))


def sample_indices(state: ReplayState, key: jax.Array, batch_size: int) -> jax.Array:
    """(batch_size,) int32: the rows `sample` draws with `key`."""
    return jax.random.randint(key, (batch_size,), 0, jnp.maximum(state.size, 1))


def rows(state: ReplayState, idx: jax.Array) -> Batch:
    """The transitions at rows `idx`.

    A learner drawing K minibatches in one call draws all K index sets first and gathers
    inside its loop: XLA:CPU otherwise fuses randint's arithmetic into the gather, and that
    fused gather took ~80 us against ~10 us for the two apart (the same rows either way)."""
    return jax.tree.map(lambda buf: buf[idx], state.data)
