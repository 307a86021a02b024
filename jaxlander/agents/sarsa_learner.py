"""Tabular Sarsa for a population of seeds: Q-tables in JAX, one jitted call per env step.

Each call does, for every seed (vmapped) and every one of its E sub-envs:
  1. count the episodes that ended with this step's transition;
  2. choose the action for the current observation epsilon-greedily from the current table
     (epsilon from the seed's finished-episode count; ties and unseen states -> action 0);
  3. apply the Sarsa update for the previous transition (prev_s, prev_a, r, s, a):
     target r + gamma * Q(s, a), no bootstrap when terminated, bootstrap when truncated;
     gymnasium's autoreset step is not a transition and is masked.
The action is chosen before the update (on-policy, as the authors' code), so both read the
table as it was before this step.

Simultaneous updates: when several transitions of one seed's batch hit the same (s, a), each
adds alpha * td / count, where count is how many of the batch's transitions hit that cell, so
the cell moves by alpha times the MEAN of their TD errors (all computed from the pre-update
table). With one env per seed this is exactly sequential Sarsa; with E envs it behaves like
one update of the averaged target instead of E compounded ones (which a plain sum would give,
overshooting at alpha * E > 1).

A seed stops learning after `episodes` finished episodes (`active`): its table, key and
previous state-action stay frozen, so a population's slice equals that seed trained alone.
"""

from __future__ import annotations

from typing import NamedTuple

import chex
import jax
import jax.numpy as jnp
import numpy as np

from jaxlander.agents.discretize import Scheme
from jaxlander.agents.sarsa_config import EPSILON_SCHEDULES, SarsaConfig
from jaxlander.lander import N_ACTIONS, OBS_DIM

# Columns of the packed per-step input (one host->device transfer per step).
_REWARD, _TERMINATED, _TRUNCATED, _RESET = OBS_DIM, OBS_DIM + 1, OBS_DIM + 2, OBS_DIM + 3
PACKED_WIDTH = OBS_DIM + 4


RANDOM_CHUNK = 256  # env steps of random bits drawn at once (threefry is slow per call on CPU)


class SarsaState(NamedTuple):
    q: jax.Array  # (S, n_states, n_actions) float32
    key: (
        jax.Array
    )  # (S, 2) uint32, raw threefry key data (a typed key costs ~20 us per call to pass)
    bits: jax.Array  # (S, RANDOM_CHUNK, E) uint32, the exploration draws of the current chunk
    tick: jax.Array  # () int32, steps into the chunk (0: draw a new chunk first)
    prev_s: jax.Array  # (S, E) int32, state of each env's last action
    prev_a: jax.Array  # (S, E) int32, that action (the intended one, not the executed one)
    episodes: jax.Array  # (S,) int32, finished episodes per seed
    updates: jax.Array  # (S,) int32, transitions learned per seed


def init_state(scheme: Scheme, seeds, envs_per_seed: int) -> SarsaState:
    s, e = len(seeds), envs_per_seed
    return SarsaState(
        q=jnp.zeros((s, scheme.n_states, N_ACTIONS), jnp.float32),
        key=jnp.stack([jax.random.key_data(jax.random.key(int(seed))) for seed in seeds]),
        bits=jnp.zeros((s, RANDOM_CHUNK, e), jnp.uint32),
        tick=jnp.zeros((), jnp.int32),
        prev_s=jnp.zeros((s, e), jnp.int32),
        prev_a=jnp.zeros((s, e), jnp.int32),
        episodes=jnp.zeros((s,), jnp.int32),
        updates=jnp.zeros((s,), jnp.int32),
    )


def pack(obs, reward, terminated, truncated, reset_step, num_seeds: int) -> np.ndarray:
    """Host arrays over N = S * E sub-envs -> the (S, E, PACKED_WIDTH) float32 step input."""
    n = obs.shape[0]
    packed = np.empty((n, PACKED_WIDTH), np.float32)
    packed[:, :OBS_DIM] = obs
    packed[:, _REWARD] = reward
    packed[:, _TERMINATED] = terminated
    packed[:, _TRUNCATED] = truncated
    packed[:, _RESET] = reset_step
    return packed.reshape(num_seeds, n // num_seeds, PACKED_WIDTH)


def first_input(obs, num_seeds: int) -> np.ndarray:
    """The input for the first call after env.reset: no transition yet (all masked)."""
    n = obs.shape[0]
    zeros = np.zeros(n, np.float32)
    return pack(obs, zeros, zeros, zeros, np.ones(n, np.float32), num_seeds)


def epsilon(schedule: str, episodes_done):
    bounds, values = EPSILON_SCHEDULES[schedule]
    i = jnp.sum(episodes_done[..., None] >= jnp.asarray(bounds), axis=-1)
    return jnp.asarray(values, jnp.float32)[i]


def draw_chunk(key_data, num_envs: int):
    """(new raw key, (RANDOM_CHUNK, E) uint32 bits) for one seed's raw key data."""
    key, sub = jax.random.split(jax.random.wrap_key_data(key_data))
    return jax.random.key_data(key), jax.random.bits(sub, (RANDOM_CHUNK, num_envs), jnp.uint32)


def next_bits(state: SarsaState):
    """This step's (S, E) random bits, drawing a new chunk per seed every RANDOM_CHUNK steps.
    All seeds advance together, so a seed's draws depend only on its key and the step."""
    num_envs = state.bits.shape[2]
    key, chunk = jax.lax.cond(
        state.tick == 0,
        lambda: jax.vmap(lambda k: draw_chunk(k, num_envs))(state.key),
        lambda: (state.key, state.bits),
    )
    bits = jax.lax.dynamic_index_in_dim(chunk, state.tick, axis=1, keepdims=False)
    return key, chunk, bits, (state.tick + 1) % RANDOM_CHUNK


def choose(q, bits, s, eps):
    """Epsilon-greedy actions (S, E) for states s (S, E) from tables q (S, n_states, A);
    bits (S, E) uint32 random, eps (S,). Greedy ties and unseen states -> the lowest action (0)."""
    explore = (bits >> 8).astype(jnp.float32) * (1.0 / (1 << 24)) < eps[:, None]  # 24 uniform bits
    random_a = (bits & (N_ACTIONS - 1)).astype(jnp.int32)  # 2 more bits (N_ACTIONS is 4)
    g = jnp.arange(s.shape[0])[:, None]
    greedy = jnp.argmax(q[g, s], axis=-1).astype(jnp.int32)  # first max
    return jnp.where(explore, random_a, greedy)


def sarsa_update(q, prev_s, prev_a, reward, terminated, valid, s, a, alpha, gamma):
    """One batched Sarsa update of q (S, n_states, A) from (S, E) transitions; transitions of one
    seed hitting the same cell average their TD errors. Gathers and the scatter index the seed
    axis explicitly (a vmapped scatter would copy the tables)."""
    g = jnp.broadcast_to(jnp.arange(q.shape[0])[:, None], s.shape)
    bootstrap = jnp.where(terminated, 0.0, q[g, s, a])
    td = reward + gamma * bootstrap - q[g, prev_s, prev_a]  # (S, E)
    cell = prev_s * N_ACTIONS + prev_a
    same = (cell[:, :, None] == cell[:, None, :]) & valid[:, None, :]  # (S, E, E)
    count = jnp.maximum(jnp.sum(same, axis=2), 1).astype(jnp.float32)
    g = jnp.where(valid, g, q.shape[0])  # masked: an out-of-range seed index, dropped
    # The select between the multiply and the table's add keeps LLVM from contracting them to
    # an FMA (which it did for some batch shapes only), so a population's slice stays
    # bit-identical to the same seed trained alone.
    delta = jnp.where(valid, alpha * td / count, 0.0)
    return q.at[g, prev_s, prev_a].add(delta, mode="drop")


def make_population_step(config: SarsaConfig):
    """The jitted step: (SarsaState, packed (S, E, W) float32) -> (SarsaState, actions (S, E)),
    closing over the config's settings (static: changing them recompiles).

    The state is donated: the tables are updated in place."""
    scheme = config.scheme_obj

    def step(state: SarsaState, inp):
        num_seeds, num_envs = inp.shape[:2]
        # Checked while tracing (shapes are static), so they cost nothing per call.
        chex.assert_shape(inp, (num_seeds, num_envs, PACKED_WIDTH))
        chex.assert_type(inp, jnp.float32)
        chex.assert_shape([state.prev_s, state.prev_a], (num_seeds, num_envs))
        chex.assert_shape(state.q, (num_seeds, None, N_ACTIONS))
        terminated = inp[..., _TERMINATED] > 0
        ended = terminated | (inp[..., _TRUNCATED] > 0)
        active = state.episodes < config.episodes  # (S,)
        valid = (inp[..., _RESET] == 0) & active[:, None]
        episodes = state.episodes + jnp.sum(valid & ended, axis=1, dtype=jnp.int32)
        s = scheme(inp[..., :OBS_DIM].reshape(-1, OBS_DIM)).reshape(num_seeds, num_envs)
        key, chunk, bits, tick = next_bits(state)
        a = choose(state.q, bits, s, epsilon(config.epsilon_schedule, episodes))
        q = sarsa_update(
            state.q,
            state.prev_s,
            state.prev_a,
            inp[..., _REWARD],
            terminated,
            valid,
            s,
            a,
            config.alpha,
            config.gamma,
        )

        def keep(new, old):
            return jnp.where(active.reshape(active.shape + (1,) * (new.ndim - 1)), new, old)

        return SarsaState(
            q=q,
            key=key,
            bits=chunk,
            tick=tick,
            prev_s=keep(s, state.prev_s),
            prev_a=keep(a, state.prev_a),
            episodes=episodes,
            updates=state.updates + jnp.sum(valid, axis=1, dtype=jnp.int32),
        ), a

    return jax.jit(step, donate_argnums=0)
