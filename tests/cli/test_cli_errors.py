"""python -m jaxlander's mistakes: one line and exit 2 (nothing written), a text file is not
advised to be unpickled, argparse's errors name the command and its help, a bug keeps its
traceback, and a good run still runs."""

import json
from pathlib import Path

import numpy as np
import pytest

from jaxlander.agents.saved import save_agent_object
from jaxlander.cli.main import main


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
    "train dqn --lr -1 (refused by DQNConfig)": (
        ["train", "dqn", "--lr", "-1", "--out", "{out}"],
        ["--lr", "-1", "must be > 0"],
    ),
    "train dqn --loss l1": (
        ["train", "dqn", "--loss", "l1", "--out", "{out}"],
        ["--loss", "'l1'", "huber", "mse"],
    ),
    "train dqn --gamma nan": (
        ["train", "dqn", "--gamma", "nan", "--out", "{out}"],
        ["--gamma", "'nan'", "finite"],
    ),
    "train sarsa --extra not-json": (
        ["train", "sarsa", "--extra", "[1]", "--out", "{out}"],
        ["--extra", "'[1]'", "a JSON object"],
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
    import jaxlander.train.eval_protocol

    def broken(*args, **kwargs):
        raise ValueError("a bug in the evaluation")

    monkeypatch.setattr(jaxlander.train.eval_protocol, "evaluate", broken)
    with pytest.raises(ValueError, match="a bug in the evaluation"):
        main(["evaluate", files["agent"], "--episodes", "1"])


def test_a_good_evaluation_still_runs(files, capsys):
    assert main(["evaluate", files["agent"], "--episodes", "2", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["episodes"] == 2


def test_a_bad_engine_setting_is_one_line_exit_2_and_writes_nothing(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("JAXLANDER_DQN_ENGINE", "three-devices")
    out = tmp_path / "run"
    assert main(["train", "dqn", "--seeds", "0", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    allowed = "('process', 'two-devices', 'one-device')"
    assert err.count("\n") == 1
    assert f"JAXLANDER_DQN_ENGINE must be one of {allowed}, got 'three-devices'" in err
    assert not out.exists()
