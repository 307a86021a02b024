"""python -m jaxlander as a user meets it: --help and argument errors start no JAX, the help
texts speak to the person running the command, and a real run records the command typed. Its
mistakes and bugs: test_cli_errors.py; the settings flags of `train ALGO`: test_config_flags.py."""

import argparse
import json
import subprocess
import sys
from pathlib import Path

import pytest

from jaxlander.cli.main import build_parser

ROOT = Path(__file__).resolve().parents[2]


def commands(parser, path=()):
    """Every command path of the parser: (), ("train",), ("train", "sarsa"), ..."""
    yield path, parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                yield from commands(sub, path + (name,))


COMMANDS = [path for path, _ in commands(build_parser())]

STARTUP_CHECK = """
import contextlib, io, json, sys
from jaxlander.cli.main import build_parser, main
for argv in json.loads(sys.argv[1]):
    for extra, want in ((["--help"], 0), (["--no-such-flag"], 2)):
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            try:
                main(argv + extra)
            except SystemExit as exc:
                assert exc.code == want, (argv, extra, exc.code)
parser = build_parser()
parser.parse_args(
    ["train", "sarsa", "--episodes", "3", "--seeds", "0-2", "--noise", "0.05", "--out", "x"]
)
parser.parse_args(
    ["train", "dqn", "--hidden", "64", "--failure", "0.2", "--force", "large", "--out", "x"]
)
parser.parse_args(
    ["robustness", "--agents", "a.npz", "--out", "x", "--conditions", "clean,wind_15"]
)
heavy = {
    "jax", "jaxlib", "flax", "optax", "chex", "matplotlib", "ray", "gymnasium", "Box2D", "pygame"
}
print(json.dumps(sorted(m for m in sys.modules if m.split(".")[0] in heavy)))
"""


@pytest.mark.slow
def test_help_and_argument_errors_import_no_jax():
    """`--help` of every command, an unknown flag for each, and parsing real command lines, in a
    fresh process: no JAX (nor Flax, matplotlib, Ray, gymnasium) gets imported."""
    assert len(COMMANDS) >= 8  # the top level, train, train sarsa, train dqn, evaluate, render, ...
    proc = subprocess.run(
        [sys.executable, "-c", STARTUP_CHECK, json.dumps([list(c) for c in COMMANDS])],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stderr
    assert json.loads(proc.stdout) == []


@pytest.mark.slow
def test_python_m_jaxlander_help_runs():
    proc = subprocess.run(
        [sys.executable, "-m", "jaxlander", "--help"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0
    for command in ("train", "evaluate", "render", "robustness", "report"):
        assert command in proc.stdout


DEVELOPER_WORDS = (
    "sub-subcommand",
    "add_parser",
    "set_defaults",
    "registers",
    "module exposes",
    "jaxlander.cli",
    "(set before jax starts)",
)


@pytest.mark.parametrize("path", COMMANDS, ids=lambda p: " ".join(p) or "top")
def test_help_is_written_for_the_person_running_the_command(path):
    parser = dict(commands(build_parser()))[path]
    text = parser.format_help()
    for word in DEVELOPER_WORDS:
        assert word not in text, word
    assert parser.description and len(parser.description) > 80  # says what the command does
    for action in parser._actions:
        if isinstance(action, (argparse._HelpAction, argparse._SubParsersAction)):
            continue
        assert action.help, f"{path} {action.option_strings or action.dest} has no help"
        takes_value = action.nargs != 0
        if action.option_strings and takes_value and not action.required:
            assert "default" in action.help or "required" in action.help, (
                f"{path} {action.option_strings} does not say its default"
            )


@pytest.mark.parametrize("path", [("train", "sarsa"), ("train", "dqn")], ids=" ".join)
def test_train_help_says_what_it_writes(path):
    text = dict(commands(build_parser()))[path].format_help()
    for name in (
        "agents/",
        "evaluation.json",
        "returns.csv",
        "curve.png",
        "provenance.json",
        "metrics.csv",
        "checkpoint.npz",
        "--resume",
    ):
        assert name in text, name


@pytest.mark.slow
def test_a_real_run_records_the_command_typed_and_benchmarks_nothing_by_default(tmp_path):
    """provenance.json says `python -m jaxlander train sarsa ...` (not .../jaxlander/__main__.py)
    and names no machine folder, and Sarsa's speed benchmark (--bench-steps, a developer's
    measurement) is off unless asked."""
    import os

    assert (
        build_parser()
        .parse_args(["train", "sarsa", "--out", "x"])
        ._settings_defaults["bench_steps"]
        == 0
    )
    out = tmp_path / "run"
    argv = [
        "-m",
        "jaxlander",
        "train",
        "sarsa",
        "--scheme",
        "1x1y",
        "--episodes",
        "2",
        "--seeds",
        "0",
        "--envs-per-seed",
        "1",
        "--eval-episodes",
        "1",
        "--no-progress",
        "--out",
        str(out),
    ]
    proc = subprocess.run(
        [sys.executable, *argv], cwd=ROOT, capture_output=True, text=True, timeout=300
    )
    assert proc.returncode == 0, proc.stderr
    prov = json.loads((out / "provenance.json").read_text())
    # --out lies outside the repository: recorded by its name only, no machine folder
    assert prov["command"] == " ".join(
        [os.path.basename(sys.executable), *argv[:-1], "'<outside>/run'"]
    )
    assert "bench_steps" not in prov and "bare_env_steps_per_s" not in prov
