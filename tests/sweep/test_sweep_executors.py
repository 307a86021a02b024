"""Executors and their processes: the local pool and Ray give identical cells, each pool worker
gets a core of its own, a busy output folder is locked against a second sweep, and workers exit
when their sweep dies."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import textwrap
import time
from dataclasses import replace
from pathlib import Path

import pytest
from tiny_sweeps import INLINE, PY, REPO, TINY, TINY_EVAL, run_cli, run_spec, scores, write

from jaxlander.sweep.executors import LocalExecutor, worker_core
from jaxlander.sweep.store import CellStore
from jaxlander.sweep.sweep_options import ExecutorChoice

# --- executors ----------------------------------------------------------------------------


@pytest.mark.slow
def test_local_pool_and_ray_give_identical_results(tmp_path):
    """The Ray side runs as users run it, `--executor ray` in a process of its own. Starting a
    local Ray from this process instead (where earlier tests have started JAX) forks a
    multithreaded process (Ray's Popen with a preexec_fn), the cause of JAX's os.fork warning."""
    pytest.importorskip("ray")
    pool = replace(INLINE, where=ExecutorChoice(executor="local", workers=2))
    cells, local, _ = run_spec(TINY_EVAL, tmp_path / "b", pool)
    r = subprocess.run(
        [
            PY,
            "-m",
            "jaxlander.sweep",
            str(write(tmp_path, TINY_EVAL)),
            "--executor",
            "ray",
            "--workers",
            "2",
            "--seeds",
            "0,1",
            "--out",
            str(tmp_path / "c"),
            "--no-progress",
        ],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert r.returncode == 0, r.stderr
    assert "os.fork()" not in r.stderr
    remote = CellStore(tmp_path / "c" / "cells")
    assert scores(local, cells) == scores(remote, cells)
    for c in cells:
        assert local.files(c.hash)["evals.csv"] == remote.files(c.hash)["evals.csv"]


def _affinity_after(seconds: float) -> tuple[int, list[int]]:
    time.sleep(seconds)  # long enough that each worker takes one task
    return os.getpid(), sorted(os.sched_getaffinity(0))


@pytest.mark.parametrize(
    ("where", "named"),
    [
        ({"workers": 0}, "workers must be an int >= 1, got 0"),
        ({"workers": 1.5}, "workers must be an int >= 1, got 1.5"),
        ({"executor": "slurm"}, "executor must be one of ('local', 'ray', 'inline'), got 'slurm'"),
    ],
)
def test_a_bad_executor_choice_is_refused_naming_the_field_and_what_is_allowed(where, named):
    with pytest.raises(ValueError) as exc:
        ExecutorChoice(**where)
    assert str(exc.value) == named


def test_worker_core_policy():
    assert [worker_core(i, 2, [0, 1]) for i in range(2)] == [0, 1]
    assert (
        worker_core(0, 1, [3, 5]) is None
    )  # one worker: two one-worker sweeps must not share a core
    assert worker_core(0, 3, [0, 1]) is None  # more workers than cores: leave them to the OS


@pytest.mark.slow
@pytest.mark.skipif(
    not hasattr(os, "sched_getaffinity") or len(os.sched_getaffinity(0)) < 2,
    reason="needs Linux affinity and 2 cores",
)
def test_local_pool_pins_each_worker_to_a_core_of_its_own(monkeypatch):
    monkeypatch.delenv("JAXLANDER_PIN", raising=False)
    ex = LocalExecutor(2)
    try:
        got = dict(f.result() for f in [ex.pool.submit(_affinity_after, 1.0) for _ in range(2)])
    finally:
        ex.shutdown()
    assert all(len(cores) == 1 for cores in got.values()), got
    assert len(got) == 2 and len({cores[0] for cores in got.values()}) == 2, got


# --- a lock on the output folder ----------------------------------------------------------


def sweep_process(tmp_path, out, *extra) -> subprocess.Popen:
    """A real sweep (2 pool workers, slow enough to be caught running)."""
    path = write(tmp_path, TINY.replace("sarsa.episodes = 4", "sarsa.episodes = 8"), "slow.toml")
    return subprocess.Popen(
        [
            PY,
            "-m",
            "jaxlander.sweep",
            str(path),
            "--workers",
            "2",
            "--no-progress",
            "--seeds",
            "0,1",
            "--out",
            str(out),
            *extra,
        ],
        cwd=REPO,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )


def wait_for(condition, timeout=180.0, what="condition"):
    deadline = time.time() + timeout
    while time.time() < deadline:
        if condition():
            return
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


@pytest.mark.slow
def test_a_second_sweep_on_a_busy_folder_exits_2_naming_the_first_and_takes_over_its_lock_once_killed(  # noqa: E501 (the test's name)
    tmp_path, capsys
):
    out = tmp_path / "out"
    first = sweep_process(tmp_path, out)
    lock = out / ".sweep.lock"
    try:
        wait_for(lambda: lock.is_file() and lock.read_text().strip(), what="the first sweep's lock")
        assert run_cli(tmp_path, out) == 2
        err = capsys.readouterr().err
        assert f"another sweep is writing {out} (pid {first.pid}: " in err and "slow.toml" in err
        assert json.loads(lock.read_text())["pid"] == first.pid  # untouched
    finally:
        first.kill()  # SIGKILL: the lock file stays behind
        first.wait()
    assert lock.is_file()
    assert run_cli(tmp_path, out) == 0
    err = capsys.readouterr().err
    assert (
        f"taking over the stale lock {lock} left by a sweep that is no longer running "
        f"(pid {first.pid}" in err
    )
    assert not lock.exists()  # released


# --- workers die with their sweep ---------------------------------------------------------


def _proc_stat(pid: int) -> list[str] | None:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return None


def _alive(pid: int) -> bool:
    stat = _proc_stat(pid)
    return stat is not None and stat[0] not in ("Z", "X")


def _pool_workers(parent: int) -> list[int]:
    found = []
    for p in Path("/proc").iterdir():
        if p.name.isdigit() and (stat := _proc_stat(int(p.name))) and int(stat[1]) == parent:
            try:
                if b"spawn_main" in (p / "cmdline").read_bytes():
                    found.append(int(p.name))
            except OSError:
                pass
    return found


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc (Linux)")
def test_pool_workers_exit_within_seconds_when_their_sweep_is_killed(tmp_path):
    out = tmp_path / "out"
    proc = sweep_process(tmp_path, out)
    workers = []
    try:
        wait_for(lambda: any((out / "cells").glob("*/cell.json")), what="a first finished cell")
        workers = _pool_workers(proc.pid)
        assert len(workers) == 2
        os.kill(proc.pid, signal.SIGKILL)  # the driver only: nothing can stop its pool for it
        proc.wait()
        wait_for(
            lambda: not any(_alive(w) for w in workers), timeout=10.0, what="the workers to exit"
        )
    finally:
        proc.kill()
        proc.wait()
        for w in workers:
            if _alive(w):
                os.kill(w, signal.SIGKILL)


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc (Linux)")
def test_a_worker_without_pdeathsig_exits_by_its_watchdog_when_its_parent_dies(tmp_path):
    """The fallback where PR_SET_PDEATHSIG is not there (or not armed): a thread polling the
    parent's pid."""
    ready = tmp_path / "ready"
    script = write(
        tmp_path,
        textwrap.dedent(f"""
        import multiprocessing, os, sys, time
        from jaxlander.sweep.executors import die_with_parent

        def child(parent):
            die_with_parent(parent, pdeathsig=False, interval_s=0.2)
            open({str(ready)!r}, "w").close()
            time.sleep(120)

        if __name__ == "__main__":
            p = multiprocessing.get_context("spawn").Process(target=child, args=(os.getpid(),))
            p.start()
            print(p.pid, flush=True)
            time.sleep(120)
    """),
        "parent.py",
    )
    parent = subprocess.Popen(
        [PY, str(script)],
        stdout=subprocess.PIPE,
        text=True,
        env=dict(os.environ, PYTHONPATH=str(REPO)),
    )
    child = int(parent.stdout.readline())
    try:
        wait_for(ready.is_file, timeout=60.0, what="the child's watchdog")
        parent.kill()
        parent.wait()
        wait_for(lambda: not _alive(child), timeout=5.0, what="the child to exit")
    finally:
        parent.kill()
        parent.wait()
        if _alive(child):
            os.kill(child, signal.SIGKILL)
