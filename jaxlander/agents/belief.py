"""POMDP belief over the x bin of a Sarsa scheme, and QMDP action selection.

Only x is observed with noise (NOTES.md); every other variable is exact. A belief is a
weight b_i per x bin i of the scheme, and the QMDP action is

    argmax_a  sum_i b_i Q(s_i, a)

where s_i is the observation's state index with its x bin replaced by bin i. Ties go to the
lowest action (argmax takes the first maximum), as the plain greedy table does.

Two ways to get the weights, given a Gaussian N(mean, sd^2) over the true x:
  "integrated" (default)  b_i = P(edge_{i-1} <= x < edge_i), the Gaussian integrated over the
                          scheme's x bins. Edges are those of the int-truncation rule
                          (discretize.Bins.edges: bin 0 twice as wide, the outer bins open-ended).
  "authors"               the authors' code: 10 hypotheses evenly spaced within +-0.3 of the
                          mean (np.linspace(-0.3, 0.3, 10)), each weighted by the Gaussian pdf
                          and placed in its bin; weights normalised to sum to 1.
With sd == 0 both give all weight to the bin of `mean` itself, so QMDP is the greedy table.

For the paper's POMDP agent the Gaussian is centred on the noisy observation with the noise
sd (a flat prior, no dynamics); the filtered agents (filter.py) centre it on the Kalman mean
with the Kalman sd. Everything here is pure jnp; `make_qmdp` jits one function per scheme.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.special import ndtr

from jaxlander.agents.discretize import Scheme

BELIEF_METHODS = ("integrated", "authors")
AUTHORS_OFFSETS = np.linspace(-0.3, 0.3, 10)  # the authors' 10 hypotheses around the observation


def check_method(method: str) -> str:
    if method not in BELIEF_METHODS:
        raise ValueError(f"belief method must be one of {list(BELIEF_METHODS)}, got {method!r}")
    return method


def x_edges(scheme: Scheme) -> np.ndarray:
    """float32 edges e_1..e_{n-1} between the scheme's n x bins (bin k: e_k <= x < e_{k+1})."""
    return scheme.bins[0].edges()


def x_radix(scheme: Scheme) -> int:
    """How far the state index moves per x bin (x is the most significant variable)."""
    return int(np.prod(scheme.shape[1:]))


def integrated_weights(mean, sd, edges) -> jax.Array:
    """(B,) mean, (B,) or () sd, (n-1,) edges -> (B, n) bin probabilities summing to 1."""
    mean = jnp.asarray(mean, jnp.float32)[..., None]
    sd = jnp.broadcast_to(jnp.asarray(sd, jnp.float32), mean.shape[:-1])[..., None]
    edges = jnp.asarray(edges, jnp.float32)
    safe = jnp.where(sd > 0, sd, 1.0)
    cdf = jnp.where(
        sd > 0, ndtr((edges - mean) / safe), (mean < edges).astype(jnp.float32)
    )  # sd 0: a step, x >= e_k is in bin k
    ones = jnp.ones(cdf.shape[:-1] + (1,), jnp.float32)
    cdf = jnp.concatenate([0.0 * ones, cdf, ones], axis=-1)  # (B, n+1), outer bins open-ended
    return jnp.clip(jnp.diff(cdf, axis=-1), 0.0, 1.0)


def authors_weights(mean, sd, edges, offsets=AUTHORS_OFFSETS) -> jax.Array:
    """The authors' 10-hypothesis belief: (B,) mean -> (B, n) bin weights summing to 1."""
    mean = jnp.asarray(mean, jnp.float32)[..., None]
    sd = jnp.broadcast_to(jnp.asarray(sd, jnp.float32), mean.shape[:-1])[..., None]
    edges = jnp.asarray(edges, jnp.float32)
    offsets = jnp.asarray(offsets, jnp.float32)
    hyp = mean + offsets  # (B, H)
    safe = jnp.where(sd > 0, sd, 1.0)
    logpdf = -0.5 * (offsets / safe) ** 2  # (B, H); the 1/(sd sqrt(2 pi)) cancels
    pdf = jnp.exp(logpdf - jnp.max(logpdf, axis=-1, keepdims=True))  # no underflow at tiny sd
    level = jnp.sum(hyp[..., None] >= edges, axis=-1)  # (B, H) bin of each hypothesis
    n = edges.shape[0] + 1
    w = jnp.sum(pdf[..., None] * jax.nn.one_hot(level, n, dtype=jnp.float32), axis=-2)  # (B, n)
    w = w / jnp.sum(w, axis=-1, keepdims=True)
    own = jax.nn.one_hot(jnp.sum(mean >= edges, axis=-1), n, dtype=jnp.float32)  # sd 0
    return jnp.where(sd > 0, w, own)


def belief_weights(method: str, mean, sd, edges) -> jax.Array:
    if check_method(method) == "integrated":
        return integrated_weights(mean, sd, edges)
    return authors_weights(mean, sd, edges)


def hypothesis_states(scheme: Scheme, obs) -> jax.Array:
    """(B, 8) obs -> (B, n) state indices s_i: the observation's state with x bin i."""
    edges, radix = x_edges(scheme), x_radix(scheme)
    obs = jnp.asarray(obs, jnp.float32)
    s = scheme(obs)  # (B,)
    level = jnp.sum(obs[:, :1] >= jnp.asarray(edges), axis=-1, dtype=jnp.int32)  # (B,)
    base = s - level * radix
    return base[:, None] + jnp.arange(scheme.bins[0].size, dtype=jnp.int32) * radix


def qmdp_values(q, scheme: Scheme, obs, mean, sd, method: str = "integrated") -> jax.Array:
    """sum_i b_i Q(s_i, a): (B, n_actions) expected action values under the belief."""
    b = belief_weights(method, mean, sd, x_edges(scheme))  # (B, n)
    qs = jnp.asarray(q)[hypothesis_states(scheme, obs)]  # (B, n, A)
    return jnp.einsum("bn,bna->ba", b, qs)


def make_qmdp(scheme: Scheme, method: str = "integrated"):
    """jitted (q (S, A), obs (B, 8), mean (B,), sd (B,) or ()) -> (B,) int32 QMDP actions."""
    check_method(method)

    @jax.jit
    def act(q, obs, mean, sd):
        return jnp.argmax(qmdp_values(q, scheme, obs, mean, sd, method), axis=-1).astype(jnp.int32)

    return act
