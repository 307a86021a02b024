"""A user's mistake, reported the same way by every command: one line on stderr,

    python -m jaxlander COMMAND: error: WHAT WAS WRONG (WHAT IS ALLOWED)

and exit code 2; nothing is written. A traceback means a bug in jaxlander, not in the command.

Mistakes are caught where they are cheapest. A bad option value is refused while argparse parses
it (the `type=` functions of jaxlander.arguments, and `Parser.error` below keeps that to
one line). A bad file or a combination of options that cannot run is found by the command
before it writes anything: it raises UsageError, or a loader raises AgentFileError or
CheckpointError, and `jaxlander.cli.main.main` prints the line. A file that cannot be written
(a full disk, a read-only folder: jaxlander.io.WriteError) is reported the same way, naming the
file and the OS error. No other exception is caught.
"""

from __future__ import annotations

import argparse


class UsageError(Exception):
    """What the user asked for cannot be done; the message names the value and what is allowed."""


class Parser(argparse.ArgumentParser):
    """argparse that reports a bad argument in one line with a pointer to --help, not a usage
    block."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def user_errors() -> tuple[type[Exception], ...]:
    """The exceptions that report a user's mistake (imported on use: they live below the CLI)."""
    from jaxlander.agents.saved import AgentFileError
    from jaxlander.io import WriteError
    from jaxlander.train.checkpoint import CheckpointError

    return (UsageError, AgentFileError, CheckpointError, WriteError)


def refused(fn, *args, **kwargs):
    """fn(*args, **kwargs), a ValueError from it (a setting it refuses) reported as the user's
    mistake."""
    try:
        return fn(*args, **kwargs)
    except ValueError as exc:
        raise UsageError(str(exc)) from None


def checked_env(args, *num_envs: int):
    """The env condition the env flags name, built once (an EnvOptions, which every env,
    trainer and evaluation takes) and checked: every option together, and, where the command
    has --backend, that backend for each count of sub-envs it will run. Raises UsageError
    before any env is built."""
    from jaxlander.env.backends import choose_backend
    from jaxlander.env.flags import env_options
    from jaxlander.env.options import EnvOptions

    options = env_options(args)
    built = refused(EnvOptions.build, **options)
    backend = getattr(args, "backend", None)
    for n in num_envs if backend is not None else ():
        refused(choose_backend, backend, n, built)
    return built


def writable_file(path) -> None:
    """Refuse an output file path that is a folder."""
    from pathlib import Path

    if Path(path).is_dir():
        raise UsageError(
            f"--out {path} is a folder; give a file name, e.g. {Path(path) / 'landing.gif'}"
        )


def writable_folder(path) -> None:
    """Refuse an output folder path that is a file (checked before anything is written)."""
    from pathlib import Path

    if Path(path).exists() and not Path(path).is_dir():
        raise UsageError(f"--out {path} is a file; give a folder (it is created if missing)")
