"""What produced a result: command, git revision, seeds, versions, machine, wall time."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import subprocess
import sys
from importlib import metadata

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
        rev = subprocess.run(["git", "rev-parse", "HEAD"], cwd=here, capture_output=True,
                             text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--", here], cwd=here,
                               capture_output=True, text=True, check=True).stdout.strip()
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


def machine() -> dict[str, object]:
    return {
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "python": sys.version.split()[0],
    }


def provenance(**extra) -> dict[str, object]:
    """A record to write beside a result; `extra` holds seeds, settings, wall time, ..."""
    return {
        "command": " ".join([os.path.basename(sys.executable), *sys.argv]),
        "git_revision": pin_revision(),
        "date": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds"),
        "packages": package_versions(),
        "machine": machine(),
        **extra,
    }
