"""The DQN learner process of train/learner_engines.ProcessLearner:
`python -m jaxlander.train.learner_worker FD` (train/worker_process.py serves it).

One population at a time: ("init", spec, key data) starts one, ("store", batch, valid) appends a
chunk, ("update", batch, valid) appends one and takes the gradient steps, ("state",) and
("restore", state) take the state out and put it back. All but "store" are answered.
"""

from __future__ import annotations

from jaxlander.train.worker_process import NO_REPLY, main


def learner_handler():
    """The request handler of one learner process (JAX set up for back-to-back calls first)."""
    from jaxlander.train.xla_threads import configure_for_env_loop

    configure_for_env_loop()  # synchronous dispatch, one pool thread: calls back to back
    import jax

    from jaxlander.agents.dqn_learner import DQNState, make_population
    from jaxlander.train.learner_engines import from_host, to_host, zero_metrics

    held = {}  # "pop", "state": the population being served

    def handle(kind, args):
        if kind == "init":
            spec, keys = args
            held["pop"] = make_population(spec)
            held["state"] = held["pop"].init(jax.random.wrap_key_data(keys))
            return to_host(held["state"].params), zero_metrics(len(keys))
        if kind == "store":
            held["state"] = held["pop"].store(held["state"], *args)
            return NO_REPLY
        if kind == "update":
            held["state"], metrics = held["pop"].update(held["state"], *args)
            return to_host(held["state"].params), to_host(metrics)
        if kind == "state":
            return tuple(to_host(held["state"]))
        if kind == "restore":
            held["state"] = from_host(DQNState(*args[0]))
            return to_host(held["state"].params)
        raise ValueError(f"unknown learner request {kind!r}")

    return handle


if __name__ == "__main__":
    main(learner_handler)
