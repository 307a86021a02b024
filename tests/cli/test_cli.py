"""python -m jaxlander as a user meets it: mistakes give one line and exit 2 (nothing written),
bugs keep their traceback, --help and argument errors start no JAX, and the help texts speak to
the person running the command."""

import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from jaxlander.agents.saved import save_agent_object
from jaxlander.cli.main import build_parser, main

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    """A good agent, the same agent cut to 500 bytes (`head -c 500`), and a text file."""
    from jaxlander.agents.discretize import SCHEMES
    from jaxlander.agents.sarsa_agent import SarsaAgent

    d = tmp_path_factory.mktemp("files")
    scheme = SCHEMES["3x3y"]
    q = np.random.default_rng(0).normal(size=(scheme.n_states, 4)).astype(np.float32)
    good = save_agent_object(d / "agent.npz", SarsaAgent(q, scheme))
    assert good.stat().st_size > 5000
    (d / "bad.npz").write_bytes(good.read_bytes()[:500])
    (d / "passwd").write_text(
        "root:x:0:0:root:/root:/bin/bash\ndaemon:x:1:1::/usr/sbin:/usr/sbin/nologin\n"
    )
    return {
        "agent": str(good),
        "bad": str(d / "bad.npz"),
        "passwd": str(d / "passwd"),
        "missing": str(d / "nope.npz"),
        "dir": str(d),
    }


def run_cli(argv, capsys) -> tuple[int, str]:
    """(exit code, stderr) of main(argv), whether argparse exits or main returns."""
    try:
        code = main(argv)
    except SystemExit as exc:
        code = exc.code
    return code, capsys.readouterr().err


def assert_one_line_error(code, err, *needles):
    assert code == 2, err
    assert "Traceback" not in err
    assert err.endswith("\n") and err.count("\n") == 1, err  # exactly one line
    assert ": error: " in err
    for needle in needles:
        assert needle in err, (needle, err)


# (argv with {agent}/{bad}/... placeholders, the words the line must hold: the bad value and what
# is allowed)
MISTAKES = {
    "evaluate a missing file": (
        ["evaluate", "{missing}"],
        ["nope.npz", "no such agent file", "an agent file is a .npz"],
    ),
    "evaluate a text file": (
        ["evaluate", "{passwd}"],
        ["passwd", "not a .npz (zip) archive", "an agent file is a .npz"],
    ),
    "evaluate a truncated .npz": (
        ["evaluate", "{bad}"],
        ["bad.npz", "truncated", "an agent file is a .npz"],
    ),
    "evaluate a folder": (["evaluate", "{dir}"], ["a folder, not an agent file"]),
    "evaluate --episodes 0": (
        ["evaluate", "{agent}", "--episodes", "0"],
        ["--episodes", "'0'", "an int >= 1"],
    ),
    "evaluate --noise -1": (["evaluate", "{agent}", "--noise", "-1"], ["--noise", "'-1'", ">= 0"]),
    "evaluate --failure 1.5": (
        ["evaluate", "{agent}", "--failure", "1.5"],
        ["--failure", "'1.5'", "in [0, 1]"],
    ),
    "evaluate --force nonsense": (
        ["evaluate", "{agent}", "--force", "nonsense"],
        ["'nonsense'", "regular_00", "large"],
    ),
    "evaluate --seed -1": (
        ["evaluate", "{agent}", "--seed", "-1"],
        ["--seed", "'-1'", "from 0 to 999999"],
    ),
    "evaluate --wind nan": (
        ["evaluate", "{agent}", "--wind", "nan"],
        ["--wind", "'nan'", "finite"],
    ),
    "evaluate a backend that cannot run the options": (
        ["evaluate", "{agent}", "--backend", "lean", "--wind", "5"],
        ["backend='lean'", "wind", "backend='gymnasium'"],
    ),
    "render --fps 0": (
        ["render", "{agent}", "--out", "{out}/x.gif", "--fps", "0"],
        ["--fps", "'0'", "from 1 to 100"],
    ),
    "render --frame-skip 0": (
        ["render", "{agent}", "--out", "{out}/x.gif", "--frame-skip", "0"],
        ["--frame-skip", "'0'"],
    ),
    "render --episodes 0": (
        ["render", "{agent}", "--out", "{out}/x.gif", "--episodes", "0"],
        ["--episodes", "'0'"],
    ),
    "render a text file": (
        ["render", "{passwd}", "--out", "{out}/x.gif"],
        ["passwd", "not a .npz"],
    ),
    "render --noise -1": (
        ["render", "{agent}", "--out", "{out}/x.gif", "--noise", "-1"],
        ["--noise", "'-1'"],
    ),
    "render into a folder": (
        ["render", "{agent}", "--out", "{dir}"],
        ["is a folder", "give a file name"],
    ),
    "robustness with one bad agent": (
        ["robustness", "--agents", "{agent}", "{bad}", "--out", "{out}"],
        ["bad.npz", "truncated"],
    ),
    "robustness with a missing agent": (
        ["robustness", "--agents", "{missing}", "--out", "{out}"],
        ["no such agent file"],
    ),
    "robustness --episodes 0": (
        ["robustness", "--agents", "{agent}", "--out", "{out}", "--episodes", "0"],
        ["'0'", "an int >= 1"],
    ),
    "robustness --conditions hail": (
        ["robustness", "--agents", "{agent}", "--out", "{out}", "--conditions", "clean,hail"],
        ["hail", "known: clean"],
    ),
    "robustness with repeated names": (
        ["robustness", "--agents", "{agent}", "{agent}", "--out", "{out}"],
        ["distinct names"],
    ),
    "robustness --out a file": (
        ["robustness", "--agents", "{agent}", "--out", "{passwd}"],
        ["is a file", "give a folder"],
    ),
    "train sarsa --episodes -5": (
        ["train", "sarsa", "--episodes", "-5", "--out", "{out}"],
        ["--episodes", "'-5'", "an int >= 1"],
    ),
    "train sarsa --noise -1": (
        ["train", "sarsa", "--noise", "-1", "--out", "{out}"],
        ["--noise", "'-1'"],
    ),
    "train sarsa --force nonsense": (
        ["train", "sarsa", "--force", "nonsense", "--out", "{out}"],
        ["'nonsense'", "medium"],
    ),
    "train sarsa --alpha 0": (
        ["train", "sarsa", "--alpha", "0", "--out", "{out}"],
        ["--alpha", "'0'", "in (0, 1]"],
    ),
    "train sarsa --scheme 9x9y": (
        ["train", "sarsa", "--scheme", "9x9y", "--out", "{out}"],
        ["'9x9y'", "5x4y"],
    ),
    "train sarsa --bench-steps -1": (
        ["train", "sarsa", "--bench-steps", "-1", "--out", "{out}"],
        ["'-1'", "an int >= 0"],
    ),
    "train sarsa, a backend that cannot run the sub-envs": (
        ["train", "sarsa", "--backend", "lean_mp", "--envs-per-seed", "1", "--out", "{out}"],
        ["lean_mp", "num_envs=1"],
    ),
    "train sarsa without --out": (["train", "sarsa"], ["--out DIR is required"]),
    "train sarsa --out a file": (["train", "sarsa", "--out", "{passwd}"], ["is a file"]),
    "train sarsa --resume a folder without a checkpoint": (
        ["train", "sarsa", "--resume", "{dir}"],
        ["no checkpoint.npz"],
    ),
    "train dqn --total-steps 0": (
        ["train", "dqn", "--total-steps", "0", "--out", "{out}"],
        ["--total-steps", "'0'"],
    ),
    "train dqn --envs-per-seed 5000": (
        ["train", "dqn", "--envs-per-seed", "5000", "--out", "{out}"],
        ["'5000'", "from 1 to 1000"],
    ),
    "train dqn --preset slow": (
        ["train", "dqn", "--preset", "slow", "--out", "{out}"],
        ["'slow'", "paper-code"],
    ),
    "report --root missing": (["report", "--root", "{out}"], ["no such folder"]),
}


@pytest.mark.parametrize("case", MISTAKES)
def test_a_mistake_is_one_line_exit_2_and_writes_nothing(case, files, tmp_path, capsys):
    argv, needles = MISTAKES[case]
    out = tmp_path / "out"
    argv = [a.format(out=out, **files) for a in argv]
    before = sorted(Path(files["dir"]).iterdir())
    code, err = run_cli(argv, capsys)
    assert_one_line_error(code, err, *needles)
    assert not out.exists()  # no --out folder, no header-only metrics.csv
    assert sorted(Path(files["dir"]).iterdir()) == before


def test_a_text_file_is_not_advised_to_be_unpickled(files, capsys):
    code, err = run_cli(["evaluate", files["passwd"]], capsys)
    assert_one_line_error(code, err, "not a jaxlander agent file")
    assert "pickle" not in err


def test_argparse_mistakes_name_the_command_and_point_to_its_help(capsys):
    code, err = run_cli(["render", "x.npz", "--out", "x.gif", "--fps", "0"], capsys)
    assert_one_line_error(
        code, err, "python -m jaxlander render: error:", "(see python -m jaxlander render --help)"
    )
    code, err = run_cli(["evaluate"], capsys)  # a required argument left out
    assert_one_line_error(code, err, "required", "AGENT.npz")


def test_a_bug_keeps_its_traceback(files, monkeypatch):
    """Only the user's mistakes are turned into one line: anything else raises as it is."""
    import jaxlander.train.evaluate

    def broken(*args, **kwargs):
        raise ValueError("a bug in the evaluation")

    monkeypatch.setattr(jaxlander.train.evaluate, "evaluate", broken)
    with pytest.raises(ValueError, match="a bug in the evaluation"):
        main(["evaluate", files["agent"], "--episodes", "1"])


def test_a_good_evaluation_still_runs(files, capsys):
    assert main(["evaluate", files["agent"], "--episodes", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 2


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


def test_the_parsers_lists_match_what_they_name():
    """The parsers quote these without importing their (JAX) sources; they must agree."""
    from jaxlander.agents.discretize import SCHEMES
    from jaxlander.agents.sarsa import EPSILON_SCHEDULES
    from jaxlander.cli import train_dqn, train_sarsa
    from jaxlander.train.dqn_config import PRESETS
    from jaxlander.train.sarsa import DEFAULT_ENVS_PER_SEED, SarsaConfig

    assert set(train_sarsa.SCHEMES) == set(SCHEMES)
    assert set(train_sarsa.EPSILON_SCHEDULES) == set(EPSILON_SCHEDULES)
    assert train_sarsa.ENVS_PER_SEED == DEFAULT_ENVS_PER_SEED
    assert set(train_dqn.PRESETS) == set(PRESETS)
    for name, quoted in train_dqn.PRESETS.items():
        assert {k: getattr(PRESETS[name], k) for k in quoted} == quoted, name
    args = build_parser().parse_args(["train", "sarsa", "--out", "x"])
    d = args._settings_defaults
    config = SarsaConfig()
    assert (d["scheme"], d["episodes"], d["alpha"], d["gamma"], d["epsilon_schedule"]) == (
        config.scheme,
        config.episodes,
        config.alpha,
        config.gamma,
        config.epsilon_schedule,
    )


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
