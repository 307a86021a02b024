"""XLA's CPU threads for an env loop: many tiny jitted calls, one per env step.

XLA:CPU runs a compiled program's independent kernels concurrently on an intra-op thread pool,
one thread per core this process may run on when JAX creates its CPU client. A Sarsa step is
a few microseconds of work in ~18 kernels; between steps the pool threads fall asleep, and
waking them costs more than the work. One pool thread made 10,000 Sarsa episodes on
gymnasium_mp 4-26% faster over five A/B runs, with the same table (python -m jaxlander.bench
e2e sarsa --xla-pool all,one; results/bench/README.md). JAX has no setting for the pool size,
and its maintainers point to the CPU affinity mask (jax-ml/jax#1539), so `one_pool_thread`
narrows the mask to one core while the client is created, then restores it: the process still
runs on every core, and only the pool is smaller.

Both settings here act once per process, before its first JAX computation; later calls leave an
existing client alone (and say so).
"""

from __future__ import annotations

import os

import jax

POOL_THREAD_NAME = "tf_XLAEigen"  # what XLA:CPU names its intra-op pool threads (Linux)
POOL_ENV = "JAXLANDER_XLA_POOL"  # "one" (default) or "all": leave the pool at one thread per core
POOL_SETTINGS = ("one", "all")


def client_exists() -> bool:
    """Whether JAX has created its backends in this process (after which these settings are
    fixed)."""
    from jax._src import xla_bridge  # no public API says this

    check = getattr(xla_bridge, "backends_are_initialized", None)
    return bool(check()) if check is not None else bool(getattr(xla_bridge, "_backends", None))


def one_pool_thread() -> bool:
    """Create JAX's CPU client with one intra-op pool thread. Returns False (and changes
    nothing) if the client already exists, the OS cannot set affinities, or JAX runs without
    a CPU backend (JAX_PLATFORMS without cpu)."""
    if client_exists() or not hasattr(os, "sched_setaffinity"):
        return False
    cores = os.sched_getaffinity(0)
    before = set(_thread_ids())
    os.sched_setaffinity(0, {min(cores)})
    try:
        jax.devices("cpu")  # creates the client, sizing its pool by the mask
    except RuntimeError:  # no CPU backend in this process
        return False
    finally:
        os.sched_setaffinity(0, cores)
        for tid in (
            set(_thread_ids()) - before
        ):  # threads started meanwhile inherited the narrow mask
            try:
                os.sched_setaffinity(tid, cores)
            except OSError:  # the thread ended meanwhile
                pass
    return True


def _thread_ids() -> list[int]:
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:
        return []


def pool_threads() -> int | None:
    """XLA:CPU pool threads in this process now, read from /proc (None where there is none)."""
    tasks = _thread_ids()
    if not tasks:
        return None
    names = []
    for task in tasks:
        try:
            with open(f"/proc/self/task/{task}/comm") as f:
                names.append(f.read().strip())
        except OSError:  # the thread ended meanwhile
            pass
    return sum(name == POOL_THREAD_NAME for name in names)


def pool_setting() -> str:
    value = os.environ.get(POOL_ENV, "one")
    if value not in POOL_SETTINGS:
        raise ValueError(f"{POOL_ENV} must be one of {POOL_SETTINGS}, got {value!r}")
    return value


def set_async_dispatch(enabled: bool) -> None:
    """jax's CPU async dispatch; set before the first jax computation of the process."""
    jax.config.update("jax_cpu_enable_async_dispatch", bool(enabled))


def configure_for_env_loop() -> dict:
    """Synchronous dispatch (the call runs on this thread instead of waking a dispatch thread,
    measured ~2x cheaper in the env loop) and, unless JAXLANDER_XLA_POOL=all, one pool thread.
    Returns the setting and whether this call applied it (pool_threads() tells what the
    process has once a computation has run: XLA starts the pool threads lazily)."""
    setting = pool_setting()
    set_async_dispatch(False)
    applied = one_pool_thread() if setting == "one" else False
    return {"xla_pool": setting, "xla_pool_set_here": applied}


def acting_and_learning_devices() -> tuple[jax.Device, jax.Device]:
    """(the device acting runs on, the device updates run on). XLA:CPU runs one device's
    computations in order, so an update in flight holds up the next act call on the same
    device; on a second CPU device it runs beside acting, on the other core. Two devices where
    the process can still ask for them (before its first JAX computation); otherwise the one
    device does both. The numbers are the same either way, bit for bit
    (tests/train/test_learner_engines.py): only the waiting differs."""
    if not client_exists():
        jax.config.update("jax_num_cpu_devices", 2)
    devices = jax.devices("cpu")
    return devices[0], devices[-1]
