"""One sweep at a time per output folder: OUT/.sweep.lock, holding the running sweep's pid and
command.

The lock is an exclusive flock(2) on that file, so the kernel releases it the moment its
process dies, however it dies: a lock file left behind by a killed run is stale, and the next
run takes it over (and says so). A second run while the first is alive fails with SweepBusy,
naming the first one's pid and command.
"""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from jaxlander.io import WriteError

try:
    import fcntl
except ImportError:  # not POSIX: no locking (the sweep still runs)
    fcntl = None

LOCK_FILE = ".sweep.lock"


class SweepBusy(RuntimeError):
    """Another live sweep holds the lock; the message names it."""


def _describe(holder: dict) -> str:
    return f"pid {holder.get('pid', '?')}: {holder.get('command', '?')}"


class SweepLock:
    """with SweepLock(out): ... holds OUT/.sweep.lock for the block (SweepBusy if taken)."""

    def __init__(self, folder, command: str | None = None, log=None):
        self.folder = Path(folder)
        self.path = self.folder / LOCK_FILE
        self.command = command or " ".join([os.path.basename(sys.executable), *sys.argv])
        self.log = log or (lambda msg: print(msg, file=sys.stderr, flush=True))
        self.fd: int | None = None

    def read_holder(self) -> dict:
        try:
            return json.loads(self.path.read_text(encoding="utf-8") or "{}")
        except (OSError, json.JSONDecodeError):
            return {}

    def acquire(self) -> "SweepLock":
        if fcntl is None:
            return self
        try:
            self.folder.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise WriteError(self.folder, exc) from exc
        while True:
            try:
                fd = os.open(self.path, os.O_RDWR | os.O_CREAT, 0o644)
            except OSError as exc:  # a read-only folder
                raise WriteError(self.path, exc) from exc
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                os.close(fd)
                holder = self.read_holder()
                raise SweepBusy(
                    f"another sweep is writing {self.folder} ({_describe(holder)}); wait for it to "
                    "finish or stop it, or give this one another --out"
                ) from None
            try:
                same = os.fstat(fd).st_ino == os.stat(self.path).st_ino
            except FileNotFoundError:
                same = False
            if same:
                break
            os.close(fd)  # the holder removed the file as we opened it: lock the new one
        stale = self.read_holder()
        if stale:  # we hold the flock, so its writer is gone (killed before it could remove it)
            self.log(
                f"taking over the stale lock {self.path} left by a sweep that is no longer running "
                f"({_describe(stale)})"
            )
        record = json.dumps({"pid": os.getpid(), "command": self.command}) + "\n"
        try:
            os.ftruncate(fd, 0)
            os.pwrite(fd, record.encode("utf-8"), 0)
            os.fsync(fd)
        except OSError as exc:  # a full disk
            os.close(fd)
            raise WriteError(self.path, exc) from exc
        self.fd = fd
        return self

    def release(self) -> None:
        if self.fd is None:
            return
        try:
            os.unlink(self.path)  # while still holding it: a waiting run then locks a new file
        except FileNotFoundError:
            pass
        fcntl.flock(self.fd, fcntl.LOCK_UN)
        os.close(self.fd)
        self.fd = None

    def __enter__(self) -> "SweepLock":
        return self.acquire()

    def __exit__(self, *exc) -> None:
        self.release()


class SweepLocks:
    """The locks of several output folders (`paper`), taken in a fixed order, all or none."""

    def __init__(self, folders, command: str | None = None, log=None):
        unique = sorted({Path(f).resolve(): Path(f) for f in folders}.items())
        self.locks = [SweepLock(f, command, log) for _, f in unique]

    def __enter__(self) -> "SweepLocks":
        taken = []
        try:
            for lock in self.locks:
                taken.append(lock.acquire())
        except BaseException:
            for lock in reversed(taken):
                lock.release()
            raise
        return self

    def __exit__(self, *exc) -> None:
        for lock in reversed(self.locks):
            lock.release()
