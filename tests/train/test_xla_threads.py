"""XLA's CPU pool settings (jaxlander/train/xla_threads.py). They act once per process, so each case
runs in a fresh interpreter."""

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = str(Path(__file__).resolve().parents[2])  # the repository
pytestmark = pytest.mark.slow  # every case runs in a fresh interpreter

PROBE = """
import json, os
import jax.numpy as jnp
from jaxlander.train.xla_threads import configure_for_env_loop, pool_threads
first = configure_for_env_loop()
(jnp.arange(4096.0) * 2).sum().block_until_ready()  # XLA starts its pool threads lazily
second = configure_for_env_loop()
masks = sorted({tuple(sorted(os.sched_getaffinity(int(t)))) for t in os.listdir("/proc/self/task")})
print(json.dumps({"first": first, "second": second, "threads": pool_threads(), "masks": masks}))
"""


def probe(pool: str | None):
    env = dict(os.environ, PYTHONPATH=ROOT)
    env.pop("JAXLANDER_XLA_POOL", None)
    if pool is not None:
        env["JAXLANDER_XLA_POOL"] = pool
    return subprocess.run(
        [sys.executable, "-c", PROBE], env=env, capture_output=True, text=True, timeout=120
    )


needs_linux = pytest.mark.skipif(
    not os.path.isdir("/proc/self/task") or not hasattr(os, "sched_setaffinity"),
    reason="reads threads from /proc and sets CPU affinity",
)


@needs_linux
def test_default_gives_one_pool_thread_and_keeps_every_core():
    out = probe(None)
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert got["first"] == {"xla_pool": "one", "xla_pool_set_here": True}
    assert got["second"] == {"xla_pool": "one", "xla_pool_set_here": False}  # the client exists now
    assert got["threads"] == 1
    # every thread, the pool's and those started while the mask was narrowed, runs on every core
    assert got["masks"] == [sorted(os.sched_getaffinity(0))]


@needs_linux
def test_all_leaves_one_pool_thread_per_core():
    out = probe("all")
    assert out.returncode == 0, out.stderr
    got = json.loads(out.stdout)
    assert got["first"] == {"xla_pool": "all", "xla_pool_set_here": False}
    assert got["threads"] == len(os.sched_getaffinity(0))


def test_bad_setting_names_the_allowed_ones():
    out = probe("two")
    assert out.returncode != 0
    assert "JAXLANDER_XLA_POOL must be one of ('one', 'all'), got 'two'" in out.stderr


@needs_linux
def test_without_a_cpu_backend_it_changes_nothing():
    env = dict(os.environ, PYTHONPATH=ROOT, JAX_PLATFORMS="tpu")
    code = (
        "from jaxlander.train.xla_threads import one_pool_thread; import os; "
        "before = os.sched_getaffinity(0); "
        "print(one_pool_thread(), os.sched_getaffinity(0) == before)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["False", "True"]
