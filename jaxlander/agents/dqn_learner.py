"""DQN as pure functions: train state, TD losses, target network, Double DQN, scan-batched
updates.

`make_learner(spec)` closes over the static settings (LearnerSpec, declared in dqn_spec.py) and
returns the pure functions of one seed; `make_population(spec)` vmaps them over S seeds and jits
each at one boundary (the update donates its state). One `update` call appends a chunk of
transitions to the replay buffer and takes K gradient steps inside `lax.scan`.
"""

from __future__ import annotations

import functools
from typing import Callable, NamedTuple

import chex
import jax
import jax.numpy as jnp
import numpy as np
import optax

from jaxlander.agents import replay
from jaxlander.agents.dqn_spec import LearnerSpec
from jaxlander.agents.qnetwork import QNetwork, init_params
from jaxlander.lander import N_ACTIONS, OBS_DIM


class DQNState(NamedTuple):
    params: dict  # online network
    target_params: dict  # target network (unused when target_update == 0)
    opt_state: optax.OptState
    replay: replay.ReplayState
    key: jax.Array  # typed PRNG key for minibatch sampling
    grad_steps: jax.Array  # () int32, gradient steps taken


class Metrics(NamedTuple):
    td_loss: jax.Array  # () mean over the K steps
    q_mean: jax.Array  # () mean Q(s, a) of the sampled batches


class Learner(NamedTuple):
    init: Callable  # key -> DQNState
    act: Callable  # (params, obs (E, 8), key, epsilon ()) -> actions (E,) int32
    update: Callable  # (state, Batch (n, ...), valid (n,)) -> (state, Metrics)
    store: Callable  # (state, Batch, valid) -> state (append only, before learning starts)
    td_target: Callable  # (params, target_params, Batch) -> (B,)
    grad_step: Callable  # (state, key) -> (state, Metrics): one minibatch step


def make_optimizer(spec: LearnerSpec) -> optax.GradientTransformation:
    adam = optax.adam(spec.lr)
    return (
        optax.chain(optax.clip_by_global_norm(spec.max_grad_norm), adam)
        if spec.max_grad_norm > 0
        else adam
    )


def exploration(key, shape, epsilon):
    """(explore, random action), each `shape`: where to act at random (probability epsilon),
    and with which action."""
    k_explore, k_action = jax.random.split(key)
    explore = jax.random.uniform(k_explore, shape) < epsilon
    return explore, jax.random.randint(k_action, shape, 0, N_ACTIONS)


def epsilon_greedy(q, key, epsilon):
    """(E,) int32 actions from Q-values q (E, actions): random with probability epsilon."""
    explore, random_action = exploration(key, q.shape[:-1], epsilon)
    return jnp.where(explore, random_action, jnp.argmax(q, axis=-1)).astype(jnp.int32)


def _target_after(spec: LearnerSpec, steps, target_params, params):
    """The target network after gradient step `steps`: a hard copy every `target_update`."""
    if spec.target_update == 0:
        return target_params
    copy = steps % spec.target_update == 0
    return jax.tree.map(lambda t, p: jnp.where(copy, p, t), target_params, params)


def _check_chunk(batch: replay.Batch, valid) -> None:
    """Shapes and dtypes of an update's chunk; checked while tracing (one seed's shapes under
    vmap), so free per call."""
    n = valid.shape[0]
    chex.assert_shape([batch.obs, batch.next_obs], (n, OBS_DIM))
    chex.assert_shape([batch.action, batch.reward, batch.terminated], (n,))
    chex.assert_type([batch.obs, batch.reward], jnp.float32)


def _td_target(net: QNetwork, spec: LearnerSpec, params, target_params, batch: replay.Batch):
    """(B,) the TD targets of a minibatch (no gradient through them)."""
    bootstrap_params = target_params if spec.target_update > 0 else params
    next_q = net.apply(bootstrap_params, batch.next_obs)  # (B, actions)
    if spec.double:
        best = jnp.argmax(net.apply(params, batch.next_obs), axis=-1)
        next_v = jnp.take_along_axis(next_q, best[:, None], axis=-1)[:, 0]
    else:
        next_v = next_q.max(axis=-1)
    not_done = 1.0 - batch.terminated.astype(jnp.float32)
    return jax.lax.stop_gradient(batch.reward + spec.gamma * not_done * next_v)


def _td_loss(net: QNetwork, spec: LearnerSpec, params, target_params, batch: replay.Batch):
    """(mean loss, mean Q(s, a)) of a minibatch; differentiable in `params`."""
    q = net.apply(params, batch.obs)
    q_sa = jnp.take_along_axis(q, batch.action[:, None], axis=-1)[:, 0]
    err = q_sa - _td_target(net, spec, params, target_params, batch)
    loss = optax.huber_loss(err, delta=1.0) if spec.loss == "huber" else jnp.square(err)
    return loss.mean(), q_sa.mean()


def make_learner(spec: LearnerSpec) -> Learner:
    net = QNetwork(hidden=spec.hidden)
    opt = make_optimizer(spec)

    def init(key: jax.Array) -> DQNState:
        key, sub = jax.random.split(key)
        params = init_params(net, sub)
        return DQNState(
            params=params,
            target_params=params,
            opt_state=opt.init(params),
            replay=replay.init(spec.buffer_size),
            key=key,
            grad_steps=jnp.zeros((), jnp.int32),
        )

    def act(params, obs, key, epsilon):
        return epsilon_greedy(net.apply(params, obs), key, epsilon)

    td_target = functools.partial(_td_target, net, spec)
    loss_fn = functools.partial(_td_loss, net, spec)

    def sgd_step(state: DQNState, idx, buffer: replay.ReplayState) -> tuple[DQNState, Metrics]:
        batch = replay.rows(buffer, idx)  # (B,) rows drawn by replay.sample_indices
        (loss, q_mean), grads = jax.value_and_grad(loss_fn, has_aux=True)(
            state.params, state.target_params, batch
        )
        updates, opt_state = opt.update(grads, state.opt_state, state.params)
        params = optax.apply_updates(state.params, updates)
        steps = state.grad_steps + 1
        target = _target_after(spec, steps, state.target_params, params)
        return state._replace(
            params=params, target_params=target, opt_state=opt_state, grad_steps=steps
        ), Metrics(loss, q_mean)

    def grad_step(state: DQNState, key) -> tuple[DQNState, Metrics]:
        idx = replay.sample_indices(state.replay, key, spec.batch_size)
        return sgd_step(state, idx, state.replay)

    def store(state: DQNState, batch: replay.Batch, valid) -> DQNState:
        return state._replace(replay=replay.add(state.replay, batch, valid))

    def update(state: DQNState, batch: replay.Batch, valid) -> tuple[DQNState, Metrics]:
        _check_chunk(batch, valid)
        state = store(state, batch, valid)
        key, sub = jax.random.split(state.key)
        state = state._replace(key=key)
        buffer = state.replay  # read-only inside the scan: kept out of the loop carry
        keys = jax.random.split(sub, spec.grad_steps)
        # every step's minibatch rows drawn before the loop (replay.rows says why)
        idx = jax.vmap(lambda k: replay.sample_indices(buffer, k, spec.batch_size))(keys)
        carry, metrics = jax.lax.scan(
            lambda c, i: sgd_step(c, i, buffer), state._replace(replay=None), idx
        )
        return carry._replace(replay=buffer), Metrics(*(m.mean() for m in metrics))

    return Learner(
        init=init, act=act, update=update, store=store, td_target=td_target, grad_step=grad_step
    )


class Population(NamedTuple):
    """A learner vmapped over S seeds (leading axis) and jitted."""

    init: Callable  # keys (S,) -> DQNState
    act: Callable  # (params, obs (S, E, 8), keys (S,), eps (S,)) -> (actions (S, E) numpy, keys)
    update: Callable  # (state, Batch (S, n, ...), valid (S, n)) -> (state, Metrics); donates state
    store: Callable  # (state, Batch, valid) -> state; donates state


@functools.lru_cache(maxsize=16)
def make_population(spec: LearnerSpec) -> Population:
    """Cached per spec, so repeated runs with one spec compile once per shape."""
    learner = make_learner(spec)
    net = QNetwork(hidden=spec.hidden)

    def draws(key, eps, envs: int):  # the keys learner.act would be given, and their draws
        key, sub = jax.random.split(key)
        return (*exploration(sub, (envs,), eps), key)

    def greedy(params, obs):
        return jnp.argmax(net.apply(params, obs), axis=-1).astype(jnp.int32)

    draws_jit = jax.jit(jax.vmap(draws, in_axes=(0, 0, None)), static_argnums=2)
    greedy_jit = jax.jit(jax.vmap(greedy))

    def act(params, obs, keys, eps):
        """learner.act's epsilon-greedy actions, bit for bit, as two jitted calls joined in
        numpy: XLA:CPU ran the one program they make in about twice their time."""
        explore, random_action, keys = draws_jit(keys, eps, obs.shape[1])
        greedy_action = np.asarray(greedy_jit(params, obs))
        return np.where(np.asarray(explore), np.asarray(random_action), greedy_action), keys

    return Population(
        init=jax.jit(jax.vmap(learner.init)),
        act=act,
        update=jax.jit(jax.vmap(learner.update), donate_argnums=0),
        store=jax.jit(jax.vmap(learner.store), donate_argnums=0),
    )
