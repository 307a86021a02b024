"""The DQN learner process of train/learner_engines.ProcessLearner:
`python -m jaxlander.train.learner_worker FD`.

Answers requests on the socket FD (a multiprocessing Connection) in order, one population at a
time: ("init", spec, key data) starts one, ("store", batch, valid) appends a chunk,
("update", batch, valid) appends one and takes the gradient steps, ("state",) and
("restore", state) take the state out and put it back, ("close",) ends the process. "init",
"update", "state" and "restore" are answered ("ok", value); a failure is answered ("error",
traceback) and ends the process.
"""

from __future__ import annotations

import signal
import sys
import traceback
from multiprocessing.connection import Connection


def serve(conn: Connection) -> None:
    # Ctrl-C reaches the whole process group: the parent saves its checkpoint, which asks this
    # process for the learner state, so this process must outlive it (it ends with the pipe).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    from jaxlander.train.xla_threads import configure_for_env_loop

    configure_for_env_loop()  # synchronous dispatch, one pool thread: calls back to back
    import jax

    from jaxlander.agents.dqn_learner import DQNState, make_population
    from jaxlander.train.learner_engines import from_host, to_host, zero_metrics

    pop = state = None
    while True:
        try:
            request = conn.recv()
        except EOFError:
            return
        kind, args = request[0], request[1:]
        try:
            if kind == "close":
                return
            if kind == "init":
                spec, keys = args
                pop = make_population(spec)
                state = pop.init(jax.random.wrap_key_data(keys))
                conn.send(("ok", (to_host(state.params), zero_metrics(len(keys)))))
            elif kind == "store":
                state = pop.store(state, *args)
            elif kind == "update":
                state, metrics = pop.update(state, *args)
                conn.send(("ok", (to_host(state.params), to_host(metrics))))
            elif kind == "state":
                conn.send(("ok", tuple(to_host(state))))
            elif kind == "restore":
                state = from_host(DQNState(*args[0]))
                conn.send(("ok", to_host(state.params)))
            else:
                raise ValueError(f"unknown learner request {kind!r}")
        except Exception:  # noqa: BLE001 - the parent raises it, with this traceback
            conn.send(("error", traceback.format_exc()))
            return


if __name__ == "__main__":
    serve(Connection(int(sys.argv[1])))
