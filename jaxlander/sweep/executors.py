"""Executors: run cells on a local process pool, Ray, or inline (schedule.py decides which).

Each has submit(payload) -> handle, wait(handles, timeout) -> finished handles, result(handle)
and shutdown(interrupted). Pool workers exit within a second or so of their driver's death,
even by SIGKILL.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from multiprocessing import get_context

from jaxlander.sweep.run import run_cell
from jaxlander.sweep.sweep_options import EXECUTORS

# One XLA thread per cell: the pool already fills the cores, and results do not depend on
# how many threads the machine had.
WORKER_ENV = {
    "XLA_FLAGS": "--xla_cpu_multi_thread_eigen=false intra_op_parallelism_threads=1",
    "OMP_NUM_THREADS": "1",
    "MKL_NUM_THREADS": "1",
    "OPENBLAS_NUM_THREADS": "1",
}


def pin_worker_env() -> None:
    for k, v in WORKER_ENV.items():
        os.environ.setdefault(k, v)
    # Compiled XLA programs are shared by the workers (and the next run) through jax's
    # persistent cache; the same program compiles to the same code, so results do not change.
    os.environ.setdefault(
        "JAX_COMPILATION_CACHE_DIR",
        os.path.join(os.path.expanduser("~"), ".cache", "jaxlander", "xla"),
    )


def worker_core(index: int, workers: int, cores: list[int]) -> int | None:
    """The core worker `index` of `workers` is pinned to, or None: with more workers than cores,
    and with a single worker (another sweep beside it would be pinned to the same first core)."""
    return cores[index] if 1 < workers <= len(cores) else None


def _pin_to_core(counter, workers: int) -> None:
    # Each worker on a core of its own, so two cells never share one. Speed only: the A/B in
    # results/scaling found no measurable difference either way. JAXLANDER_PIN=0 turns it off.
    if not hasattr(os, "sched_setaffinity") or os.environ.get("JAXLANDER_PIN", "1") == "0":
        return
    with counter.get_lock():
        index = counter.value
        counter.value += 1
    core = worker_core(index, workers, sorted(os.sched_getaffinity(0)))
    if core is not None:
        os.sched_setaffinity(0, {core})


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def _watch_parent(parent_pid: int, interval_s: float) -> None:
    while True:
        time.sleep(interval_s)
        if os.getppid() != parent_pid:  # reparented: the driver is gone
            os._exit(1)


def die_with_parent(parent_pid: int, *, pdeathsig: bool = True, interval_s: float = 0.5) -> None:
    """Make this worker exit when the driver `parent_pid` dies, however it dies: a SIGKILLed
    driver cannot stop its pool, and an orphaned worker would run its cell to the end for
    nobody. Linux delivers SIGKILL at the parent's death (PR_SET_PDEATHSIG, when `pdeathsig`:
    it fires when the forking *thread* ends, so only for a pool started from the main thread);
    a watchdog thread polling the parent's pid covers the rest (other systems included)."""
    if pdeathsig and sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:  # it died before the above took effect
        os._exit(1)
    threading.Thread(
        target=_watch_parent,
        args=(parent_pid, interval_s),
        daemon=True,
        name="jaxlander-watch-parent",
    ).start()


def _worker_init(counter, workers: int, parent_pid: int, pdeathsig: bool) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the driver handles Ctrl-C and stops us
    die_with_parent(parent_pid, pdeathsig=pdeathsig)
    pin_worker_env()
    _pin_to_core(counter, workers)


class LocalExecutor:
    """A process pool with the spawn start method (no fork of a process that imported jax)."""

    def __init__(self, workers: int):
        context = get_context("spawn")
        main_thread = threading.current_thread() is threading.main_thread()
        self.pool = ProcessPoolExecutor(
            max_workers=workers,
            mp_context=context,
            initializer=_worker_init,
            initargs=(context.Value("i", 0), workers, os.getpid(), main_thread),
        )

    def submit(self, payload):
        return self.pool.submit(run_cell, payload)

    def wait(self, handles, timeout: float | None = None):
        done, _ = wait(handles, timeout=timeout, return_when=FIRST_COMPLETED)
        return list(done)

    @staticmethod
    def result(handle):
        return handle.result()

    def shutdown(self, interrupted: bool = False):
        if interrupted:
            for proc in list((self.pool._processes or {}).values()):  # stop running cells now
                proc.terminate()
        self.pool.shutdown(wait=not interrupted, cancel_futures=interrupted)


class InlineExecutor:
    """Runs each cell in this process when it is waited on (debugging, tiny tests)."""

    class Handle:
        def __init__(self, payload):
            self.payload = payload

    def submit(self, payload):
        return self.Handle(payload)

    def wait(self, handles, timeout: float | None = None):
        return [handles[0]]

    @staticmethod
    def result(handle):
        return run_cell(handle.payload)

    def shutdown(self, interrupted: bool = False):
        pass


class RayExecutor:
    """The same cells as Ray tasks, one CPU each, on the cluster at `address` (or RAY_ADDRESS)."""

    def __init__(self, workers: int, address: str | None):
        try:
            import ray
        except ModuleNotFoundError as exc:
            raise SystemExit(
                '--executor ray needs Ray: pip install "jaxlander[ray]" '
                '(or pip install "ray[default]")'
            ) from exc
        self.ray = ray
        here = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
        env_vars = dict(
            WORKER_ENV,
            PYTHONPATH=os.pathsep.join(filter(None, [here, os.environ.get("PYTHONPATH")])),
        )
        if not ray.is_initialized():
            address = address or os.environ.get("RAY_ADDRESS")
            kwargs = {"address": address} if address else {"num_cpus": workers}
            ray.init(**kwargs, runtime_env={"env_vars": env_vars}, log_to_driver=False)
        self.remote = ray.remote(num_cpus=1, max_retries=0)(run_cell).options(
            runtime_env={"env_vars": env_vars}
        )

    def submit(self, payload):
        return self.remote.remote(payload)

    def wait(self, handles, timeout: float | None = None):
        done, _ = self.ray.wait(list(handles), num_returns=1, timeout=timeout)
        return done

    def result(self, handle):
        return self.ray.get(handle)

    def shutdown(self, interrupted: bool = False):
        pass  # a Ray instance we did not start is not ours to stop; ray shuts down at exit


def make_executor(name: str, workers: int, address: str | None = None):
    if name not in EXECUTORS:
        raise ValueError(f"executor must be one of {EXECUTORS}, got {name!r}")
    if name == "ray":
        return RayExecutor(workers, address)
    if name == "inline":
        return InlineExecutor()
    return LocalExecutor(workers)
