"""What produced a result: command, git revision, seeds, versions, machine, wall time."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import shlex
import subprocess
import sys
from importlib import metadata
from pathlib import Path

_PACKAGES = ("jax", "jaxlib", "flax", "optax", "chex", "numpy", "gymnasium", "box2d")


_pinned_revision: str | None = None


def pin_revision() -> str:
    """Read the revision once, at start-up: a long run must record the code it started with,
    not whatever HEAD is when it finishes."""
    global _pinned_revision
    if _pinned_revision is None:
        _pinned_revision = git_revision()
    return _pinned_revision


def git_revision() -> str:
    """HEAD's hash, with '+dirty' when the package's code differs from it (untracked modules
    included: an uncommitted module changes results too); 'unknown' outside git."""
    here = os.path.dirname(os.path.abspath(__file__))
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "HEAD"], cwd=here, capture_output=True, text=True, check=True
        ).stdout.strip()
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--", here],
            cwd=here,
            capture_output=True,
            text=True,
            check=True,
        ).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return rev + ("+dirty" if dirty else "")


def package_versions() -> dict[str, str]:
    versions = {}
    for name in _PACKAGES:
        try:
            versions[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            versions[name] = "not installed"
    return versions


# The vector extensions XLA's CPU code generator may use: a matrix product can round differently
# with and without them, so a DQN's floats (and its score) are the same only on the same kind.
VECTOR_EXTENSIONS = (
    "sse4_2",
    "avx",
    "avx2",
    "fma",
    "avx512f",
    "avx512bw",
    "avx512vl",
    "avx512_vnni",
    "avx512_bf16",
    "amx_tile",
    "asimd",
    "sve",
    "sve2",
)


def cpu_description(cpuinfo: str | None = None) -> dict[str, object]:
    """{"cpu_model", "vector_extensions"} from /proc/cpuinfo (Linux); the platform's name
    elsewhere."""
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text(encoding="utf-8", errors="replace")
        except OSError:
            cpuinfo = ""
    fields: dict[str, str] = {}
    for line in cpuinfo.splitlines():
        key, sep, value = line.partition(":")
        if sep:
            fields.setdefault(key.strip().lower(), value.strip())
    model = (
        fields.get("model name")
        or fields.get("cpu model")
        or platform.processor()
        or platform.machine()
    )
    flags = set((fields.get("flags") or fields.get("features") or "").split())
    return {"cpu_model": model, "vector_extensions": [f for f in VECTOR_EXTENSIONS if f in flags]}


def machine() -> dict[str, object]:
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        **cpu_description(),
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
    }


OUTSIDE = "<outside>"


def repository_root() -> Path | None:
    """The checkout the package runs from (the folder with pyproject.toml above it), or None
    for an installed package."""
    root = Path(__file__).resolve().parent.parent
    return root if (root / "pyproject.toml").is_file() else None


def _relative(path: Path, base: Path | None) -> str | None:
    if base is None:
        return None
    for p, b in (
        (Path(os.path.abspath(path)), Path(os.path.abspath(base))),
        (path.resolve(), base.resolve()),
    ):
        try:
            return p.relative_to(b).as_posix() or "."
        except ValueError:
            continue
    return None


def recorded_path(path) -> str:
    """A path as a result records it. A relative path is kept as typed. An absolute one inside
    the repository is recorded relative to the repository root, else inside the working
    directory relative to it; anywhere else as `<outside>/NAME`: nothing of the machine's
    layout (home, /work, /tmp) belongs in a result, which must read the same on every machine."""
    text = os.fspath(path)
    if not os.path.isabs(text):
        return text
    full = Path(text)
    inside = _relative(full, repository_root()) or _relative(full, Path.cwd())
    return inside if inside is not None else f"{OUTSIDE}/{full.name}"


def relative_paths(value):
    """`value` (a JSON-like tree) with every absolute path string recorded by recorded_path."""
    if isinstance(value, dict):
        return {k: relative_paths(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [relative_paths(v) for v in value]
    if isinstance(value, os.PathLike) or (
        isinstance(value, str) and os.path.isabs(value) and "\n" not in value
    ):
        return recorded_path(value)
    return value


def _module_of(path: str) -> str | None:
    """'pkg.sub' for a path .../pkg/sub/__main__.py inside packages, and 'pkg.mod' for an
    absolute .../pkg/mod.py (what `python -m pkg.mod` puts in sys.argv[0]); else None."""
    here = Path(path)
    if here.suffix != ".py" or (here.name != "__main__.py" and not here.is_absolute()):
        return None
    parts, folder = ([] if here.name == "__main__.py" else [here.stem]), here.parent
    while (folder / "__init__.py").is_file() and folder.name:
        parts.insert(0, folder.name)
        folder = folder.parent
    if here.name != "__main__.py" and len(parts) == 1:
        return None  # a script in a folder that is no package
    return ".".join(parts) or None


def _recorded_argument(arg: str) -> str:
    """An argument with an absolute path in it (`/a/b` or `--out=/a/b`) recorded by
    recorded_path."""
    option, eq, value = arg.partition("=") if arg.startswith("-") else ("", "", arg)
    if not eq:
        option, value = "", arg
    return option + eq + recorded_path(value) if os.path.isabs(value) else arg


def command_line(argv: list[str] | None = None, main_module=None) -> str:
    """The command as the user typed it: `python -m jaxlander train dqn ...`, from the folder it
    ran in (the repository root for every committed result).

    For `python -m PKG`, sys.argv[0] is the path of PKG/__main__.py. The module name comes back
    from the __main__ module's __spec__ (`-m` sets it), else from that path (a process started
    by multiprocessing keeps the parent's sys.argv but not its __spec__). A console script
    (`jaxlander train ...`) is recorded by its name alone. Absolute paths among the arguments
    are recorded by recorded_path (relative to the repository, or `<outside>/NAME`), so no
    record names the machine's folders. Arguments are shell-quoted where they need it."""
    argv = list(sys.argv if argv is None else argv)
    main_module = sys.modules.get("__main__") if main_module is None else main_module
    spec = getattr(main_module, "__spec__", None)
    python = os.path.basename(sys.executable) or "python"
    first = argv[0] if argv else ""
    if spec is not None and spec.name:
        head = [python, "-m", spec.name.removesuffix(".__main__")]
    elif first and _module_of(first):
        head = [python, "-m", _module_of(first)]
    elif (
        first and not first.endswith(".py") and os.path.isfile(first) and os.access(first, os.X_OK)
    ):
        head = [os.path.basename(first)]  # a console script: its name is the command
    else:
        head = [python, *(shlex.quote(_recorded_argument(a)) for a in argv[:1])]
    return " ".join(head + [shlex.quote(_recorded_argument(a)) for a in argv[1:]])


def provenance(**extra) -> dict[str, object]:
    """A record to write beside a result; `extra` holds seeds, settings, wall time, ...
    Absolute paths in `extra` are recorded by recorded_path."""
    return {
        "command": command_line(),
        "git_revision": pin_revision(),
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "packages": package_versions(),
        "machine": machine(),
        **relative_paths(extra),
    }
