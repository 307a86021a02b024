"""A child Python process that answers requests over a socket pair: the DQN learner
(train/learner_worker.py) and the evaluations beside training (train/eval_worker.py).

The parent's side is `WorkerProcess(module)`: `python -m MODULE FD`, a plain subprocess, so that
a user's script needs no `if __name__ == "__main__"` guard. `worker(module)` keeps one live
process per module for the runs that follow (each compiles once). The child's side is
`serve(conn, handle)`: requests in order, `handle(kind, args)` answers those that want an
answer; a failure is answered ("error", traceback) and ends the child, and the parent raises it
as the WorkerProcessError its caller names.
"""

from __future__ import annotations

import atexit
import signal
import socket
import subprocess
import sys
import traceback
from multiprocessing.connection import Connection
from typing import Callable

NO_REPLY = object()  # what a handler returns for a request that is not answered


class WorkerProcessError(RuntimeError):
    """A worker process failed or exited; the message names it and carries its traceback."""


class WorkerProcess:
    """One child process serving `module`'s requests, answered in the order they were sent."""

    def __init__(self, module: str, what: str, error: type[WorkerProcessError]):
        self.module, self.what, self.error = module, what, error
        ours, theirs = socket.socketpair()
        self.process = subprocess.Popen(
            [sys.executable, "-m", module, str(theirs.fileno())],
            pass_fds=(theirs.fileno(),),
            stdin=subprocess.DEVNULL,
        )
        theirs.close()
        self.conn = Connection(ours.detach())

    def alive(self) -> bool:
        return self.process.poll() is None

    def send(self, *request) -> None:
        try:
            self.conn.send(request)
        except OSError:
            raise self._died() from None

    def ready(self) -> bool:
        """Whether an answer is waiting (receive() would not block)."""
        try:
            return self.conn.poll()
        except (EOFError, OSError):
            return True  # receive() raises what happened

    def receive(self):
        try:
            kind, value = self.conn.recv()
        except (EOFError, OSError):
            raise self._died() from None
        if kind == "error":
            self.close()
            raise self.error(f"{self.what} failed:\n{value}")
        return value

    def call(self, *request):
        self.send(*request)
        return self.receive()

    def _died(self) -> WorkerProcessError:
        try:
            code = self.process.wait(timeout=5)
        except subprocess.TimeoutExpired:
            code = None
        return self.error(f"{self.what} exited (exit code {code})")

    def kill(self) -> None:
        """End it now, whatever it is doing (answers still to come are lost)."""
        self.process.kill()
        self.close()

    def close(self) -> None:
        if self.alive():
            try:
                self.conn.send(("close",))
                self.process.wait(timeout=5)
            except (OSError, subprocess.TimeoutExpired):
                self.process.kill()
        self.conn.close()


_LIVE: dict[str, WorkerProcess] = {}  # module -> its live process, kept for the next run


def worker(module: str, what: str, error: type[WorkerProcessError]) -> WorkerProcess:
    """`module`'s live process, started if there is none (or the last one ended)."""
    live = _LIVE.get(module)
    if live is None or not live.alive():
        if live is not None:
            live.close()
        _LIVE[module] = live = WorkerProcess(module, what, error)
    return live


@atexit.register
def close_workers() -> None:
    while _LIVE:
        _LIVE.popitem()[1].close()


def serve(conn: Connection, handle: Callable) -> None:
    """The child's loop: each request's `handle(kind, args)` sent back as ("ok", value) unless
    it returns NO_REPLY; ("close",) or the parent's end of the pipe ends it, quietly also where
    the parent died or was killed mid-run (its end reset, or closed under a reply)."""
    try:
        _serve(conn, handle)
    except ConnectionError:  # nobody is left to tell
        return


def _serve(conn: Connection, handle: Callable) -> None:
    while True:
        try:
            request = conn.recv()
        except EOFError:
            return
        kind, args = request[0], request[1:]
        if kind == "close":
            return
        try:
            value = handle(kind, args)
        except Exception:  # noqa: BLE001 - the parent raises it, with this traceback
            conn.send(("error", traceback.format_exc()))
            return
        if value is not NO_REPLY:
            conn.send(("ok", value))


def main(handle_factory: Callable[[], Callable]) -> None:
    """`python -m MODULE FD`: serve the socket FD with the handler `handle_factory()` makes."""
    # Ctrl-C reaches the whole process group: the parent saves its checkpoint, which may still
    # ask this process for its part, so this process must outlive it (it ends with the pipe).
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    conn = Connection(int(sys.argv[1]))
    serve(conn, handle_factory())
