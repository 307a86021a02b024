"""The evaluation process of train/training_evals.ProcessEvals:
`python -m jaxlander.train.eval_worker FD` (train/worker_process.py serves it).

("evaluate", settings, params, eval seed) is answered with the evaluation's record.
"""

from __future__ import annotations

from jaxlander.train.worker_process import main


def eval_handler():
    """The request handler of one evaluation process (JAX set up for back-to-back calls)."""
    from jaxlander.train.xla_threads import configure_for_env_loop

    configure_for_env_loop()  # synchronous dispatch, one pool thread: one act call per step
    from jaxlander.train.training_evals import evaluate_job

    def handle(kind, args):
        if kind == "evaluate":
            return evaluate_job(*args)
        raise ValueError(f"unknown evaluation request {kind!r}")

    return handle


if __name__ == "__main__":
    main(eval_handler)
