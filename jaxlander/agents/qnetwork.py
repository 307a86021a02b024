"""The Q-network: a Flax MLP from an observation (8,) to one value per action (4,).

The paper's network is 8-128-128-4 with ReLU hidden layers and a linear output; the hidden
sizes are a static field (changing them recompiles). Parameters flatten to named float32
arrays ("Dense_0/kernel", ...) so saved agents need no pickle.
"""

from __future__ import annotations

from typing import Sequence

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np

from jaxlander.lander import N_ACTIONS, OBS_DIM

PAPER_HIDDEN = (128, 128)
HIDDEN_CHOICES = (64, 128, 256)  # the paper's hidden-size study


class QNetwork(nn.Module):
    """MLP with ReLU hidden layers and a linear head."""

    hidden: Sequence[int] = PAPER_HIDDEN
    n_actions: int = N_ACTIONS

    @nn.compact
    def __call__(self, obs: jax.Array) -> jax.Array:  # (..., 8) -> (..., n_actions)
        x = obs
        for width in self.hidden:
            x = nn.relu(nn.Dense(width)(x))
        return nn.Dense(self.n_actions)(x)


def init_params(network: QNetwork, key: jax.Array):
    return network.init(key, jnp.zeros((1, OBS_DIM), jnp.float32))


def flatten_params(params) -> dict[str, np.ndarray]:
    """{"Dense_0/kernel": array, ...} as float32 numpy arrays."""
    flat = {}
    for path, leaf in jax.tree_util.tree_flatten_with_path(params)[0]:
        name = "/".join(str(getattr(p, "key", p)) for p in path)
        flat[name] = np.asarray(leaf, dtype=np.float32)
    return flat


def unflatten_params(flat: dict[str, np.ndarray], hidden) -> dict:
    """The inverse of flatten_params for a network with these hidden sizes; checks names and
    shapes."""
    net = QNetwork(hidden=tuple(hidden))
    template = jax.eval_shape(lambda key: init_params(net, key), jax.random.key(0))
    expected = flatten_params_shapes(template)
    if set(flat) != set(expected):
        raise ValueError(
            f"parameter names {sorted(flat)} do not match the network's {sorted(expected)}"
        )
    for name, shape in expected.items():
        if tuple(flat[name].shape) != shape:
            raise ValueError(f"parameter {name} has shape {flat[name].shape}, expected {shape}")
    leaves_with_path = jax.tree_util.tree_flatten_with_path(template)
    names = ["/".join(str(getattr(p, "key", p)) for p in path) for path, _ in leaves_with_path[0]]
    return jax.tree_util.tree_unflatten(
        leaves_with_path[1], [jnp.asarray(flat[n], jnp.float32) for n in names]
    )


def flatten_params_shapes(params) -> dict[str, tuple[int, ...]]:
    return {
        "/".join(str(getattr(p, "key", p)) for p in path): tuple(leaf.shape)
        for path, leaf in jax.tree_util.tree_flatten_with_path(params)[0]
    }
