"""Atomic file writes: write to a temporary file in the same folder, then rename.

An interrupted run therefore leaves either the old file or the new one, never half of one.
A write that fails (a full disk, a read-only folder) removes its temporary file, leaves the old
file as it was and raises WriteError: one line naming the file and the OS error.
JSON is written strictly (RFC 8259): a non-finite float (an undefined CI, say) becomes null,
never the bare NaN or Infinity that Python's json module would otherwise emit.
"""

from __future__ import annotations

import errno
import io
import json
import math
import os
import re
import shutil
import sys
import tempfile
from pathlib import Path

import numpy as np


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


class WriteError(OSError):
    """A file or folder could not be written (ENOSPC, EROFS, EACCES, ...). str() is one line:
    'cannot write PATH: No space left on device [Errno 28 ENOSPC]', then `hint` if given."""

    def __init__(self, path, cause: OSError, hint: str = ""):
        super().__init__(cause.errno, cause.strerror or str(cause), str(path))
        self.path, self.cause, self.hint = Path(path), cause, hint

    def __str__(self) -> str:
        code = f" [Errno {self.errno} {errno.errorcode.get(self.errno, '?')}]" if self.errno else ""
        return f"cannot write {self.path}: {self.strerror}{code}" + (
            f"; {self.hint}" if self.hint else ""
        )

    def with_hint(self, hint: str) -> WriteError:
        return WriteError(self.path, self.cause, hint)


_TEMPORARY = re.compile(r"\..+\.[a-z0-9_]{8}\.tmp")  # mkstemp(prefix=".NAME.", suffix=".tmp")


def temporary_files(folder, name: str | None = None, *, recursive: bool = False) -> list[Path]:
    """The temporary files killed atomic writes left in FOLDER (of FOLDER/NAME only, if given)."""
    found = Path(folder).rglob(".*.tmp") if recursive else Path(folder).glob(".*.tmp")
    return sorted(
        p
        for p in found
        if _TEMPORARY.fullmatch(p.name)
        and p.is_file()
        and (name is None or p.name.startswith(f".{name}."))
    )


def fsync_dir(path) -> None:
    """Make a rename inside folder PATH durable (best effort: not every OS can)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_bytes(
    path: str | os.PathLike, data: bytes, *, previous: str | os.PathLike | None = None
) -> Path:
    """Write DATA to PATH atomically. With PREVIOUS, the file PATH held (if any) becomes PREVIOUS
    once DATA is safely written: at every moment PATH is whole, and PREVIOUS is whole or absent."""
    path = Path(path)
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as f:
            f.write(data)
            f.flush()
            os.fsync(f.fileno())
        os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; give the usual permissions
        if previous is not None and path.exists():
            atomic_copy(path, previous)
        os.replace(tmp, path)
        fsync_dir(path.parent)
    except BaseException as exc:
        if tmp is not None and os.path.exists(tmp):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, WriteError):
            raise WriteError(path, exc) from exc
        raise
    return path


def atomic_copy(src: str | os.PathLike, dst: str | os.PathLike) -> Path:
    """DST := the file at SRC, atomically, SRC untouched: a hard link, or a copy where the
    filesystem has none. OSError (not wrapped) if it cannot."""
    src, dst = Path(src), Path(dst)
    fd, tmp = tempfile.mkstemp(dir=dst.parent, prefix=f".{dst.name}.", suffix=".tmp")
    os.close(fd)
    try:
        os.unlink(tmp)
        try:
            os.link(src, tmp)
        except OSError:
            with open(src, "rb") as s, open(tmp, "wb") as d:
                shutil.copyfileobj(s, d)
                d.flush()
                os.fsync(d.fileno())
        os.replace(tmp, dst)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)
    return dst


def atomic_write_text(path: str | os.PathLike, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def json_safe(obj):
    """`obj` with every non-finite float (Python or NumPy) replaced by None, NumPy scalars and
    arrays as plain numbers and lists, and tuples as lists: what strict JSON can hold."""
    if isinstance(obj, dict):
        return {k: json_safe(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    if isinstance(obj, np.bool_):
        return bool(obj)
    return obj


def json_text(obj, *, indent: int | None = 2) -> str:
    """Strict JSON text of `obj` (null for undefined numbers); other objects as str()."""
    return (
        json.dumps(json_safe(obj), indent=indent, sort_keys=True, default=str, allow_nan=False)
        + "\n"
    )


def atomic_write_json(path: str | os.PathLike, obj) -> Path:
    return atomic_write_text(path, json_text(obj))


def savez_bytes(**arrays: np.ndarray) -> bytes:
    """The bytes of np.savez_compressed(arrays). Object arrays are refused (they would need
    pickle)."""
    for name, value in arrays.items():
        if np.asarray(value).dtype == object:
            raise TypeError(f"array {name!r} has dtype object; only numeric arrays can be saved")
    buffer = io.BytesIO()
    np.savez_compressed(buffer, **arrays)
    return buffer.getvalue()


def atomic_savez(path: str | os.PathLike, **arrays: np.ndarray) -> Path:
    """np.savez_compressed to `path` atomically."""
    return atomic_write_bytes(path, savez_bytes(**arrays))


def atomic_write_figure(path: str | os.PathLike, fig) -> Path:
    buffer = io.BytesIO()
    fig.savefig(buffer, format=Path(path).suffix.lstrip(".") or "png", dpi=120, bbox_inches="tight")
    return atomic_write_bytes(path, buffer.getvalue())


def folder_error(path) -> str | None:
    """None once `path` is a folder (made with its parents), else the one-line reason it cannot
    be: a command asks before its minutes of work, so a bad --out costs nothing."""
    try:
        Path(path).mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        return f"cannot write {path}: {exc.strerror or exc}"
    return None


def written(write, done: str) -> int:
    """A command's exit status for its last step, `write()`: 0 after printing `done`, or 2 after
    one line naming what could not be written (a WriteError)."""
    try:
        write()
    except WriteError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(done)
    return 0
