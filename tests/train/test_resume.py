"""Resumable training: interrupted (SIGKILL, SIGINT, in-process) and resumed runs equal
uninterrupted ones bit for bit; flag conflicts; the non-finite guard; metrics.csv."""

import csv
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import chex
import numpy as np
import pytest

from jaxlander.cli.main import main
from jaxlander.env.options import EnvOptions
from jaxlander.env.rollout import VecRollout
from jaxlander.train.dqn_trainer import DQNConfig, train_dqn
from jaxlander.train.resume import CheckpointEvery, NonFiniteError, RunDir, TrainingInterrupted

ROOT = Path(__file__).resolve().parents[2]
SARSA = [
    "train",
    "sarsa",
    "--scheme",
    "3x3y",
    "--episodes",
    "150",
    "--seeds",
    "0,1",
    "--envs-per-seed",
    "2",
    "--eval-episodes",
    "1",
    "--bench-steps",
    "0",
    "--no-progress",
]


def test_checkpoint_every_parse():
    assert CheckpointEvery.parse("5m") == CheckpointEvery(minutes=5.0, episodes=None)
    assert CheckpointEvery.parse("30s").minutes == 0.5
    assert CheckpointEvery.parse("5m,100ep") == CheckpointEvery(minutes=5.0, episodes=100)
    assert CheckpointEvery.parse("off") == CheckpointEvery(minutes=None, episodes=None)
    for bad in ("5", "x", "0ep", "1.5ep"):
        with pytest.raises(ValueError, match="checkpoint"):
            CheckpointEvery.parse(bad)


def _arrays(out: Path) -> dict:
    got = {}
    for f in sorted((out / "agents").glob("*.npz")):
        with np.load(f) as z:
            got.update({f"{f.name}:{k}": z[k] for k in z.files if k != "__meta__"})
    return got


def _same_run(a: Path, b: Path, min_rows: int = 100):
    x, y = _arrays(a), _arrays(b)
    assert x.keys() == y.keys() and x
    assert all(np.array_equal(x[k], y[k]) for k in x)
    assert (a / "returns.csv").read_text() == (b / "returns.csv").read_text()
    ma = [r[:7] for r in csv.reader(open(a / "metrics.csv"))]  # up to epsilon (no timings)
    mb = [r[:7] for r in csv.reader(open(b / "metrics.csv"))]
    assert ma == mb and len(ma) > min_rows


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "run"
    assert main(SARSA + ["--out", str(out)]) == 0
    assert not (out / "checkpoint.npz").exists()  # removed once the outputs are written
    return out


def _start_and_signal(out: Path, sig):
    proc = subprocess.Popen(
        [sys.executable, "-m", "jaxlander"]
        + SARSA
        + ["--out", str(out), "--checkpoint-every", "20ep"],
        cwd=ROOT,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    deadline = time.time() + 60
    while not (out / "checkpoint.npz").exists():
        assert proc.poll() is None and time.time() < deadline, proc.communicate()
        time.sleep(0.02)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    return proc.returncode, err


# SIGKILL at random moments, resumed each time: tests/bench/test_soak.py.
@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT])
def test_interrupted_sarsa_cli_resumes_to_the_same_run(tmp_path, reference, sig):
    out = tmp_path / "run"
    rc, err = _start_and_signal(out, sig)
    if sig == signal.SIGINT:
        assert rc == 130 and f"resume with: python -m jaxlander train sarsa --resume {out}" in err
    else:
        assert rc == -signal.SIGKILL
    assert not (out / "returns.csv").exists()
    assert main(["train", "sarsa", "--resume", str(out), "--no-progress"]) == 0
    _same_run(reference, out)


@pytest.mark.slow
def test_resume_refuses_conflicting_flags_and_fresh_run_over_checkpoint(tmp_path, capsys):
    out = tmp_path / "run"
    rc, _ = _start_and_signal(out, signal.SIGKILL)
    assert main(["train", "sarsa", "--resume", str(out), "--episodes", "99"]) == 2
    err = capsys.readouterr().err
    assert "--episodes 99" in err and "150" in err
    assert main(SARSA + ["--out", str(out)]) == 2
    assert "--resume" in capsys.readouterr().err
    assert main(["train", "dqn", "--resume", str(out)]) == 2
    assert "sarsa" in capsys.readouterr().err


TINY = DQNConfig(
    hidden=(16, 16),
    batch_size=16,
    grad_steps=2,
    envs_per_seed=2,
    train_every=2,
    learning_starts=64,
    buffer_size=512,
    total_steps=1200,
    eval_episodes=1,
    eval_threshold=-1e9,
    eval_gap=300,
    stop_on_solve=False,
    epsilon_steps=400,
    target_update=5,
)


def _dqn_outcome(r):
    params = {f"{run.seed}/{k}": v for run in r.runs for k, v in run.agent.arrays().items()}
    rets = [run.episodes.ret for run in r.runs]
    evals = [[(e["mean"], e["env_steps"]) for e in run.evaluations] for run in r.runs]
    return params, rets, evals


@pytest.mark.slow
def test_dqn_interrupted_and_resumed_equals_uninterrupted(tmp_path, monkeypatch):
    fresh = train_dqn(TINY, [0, 1], EnvOptions(), progress=False)
    want = _dqn_outcome(fresh)
    checks = {"n": 0}
    real_due = RunDir.due

    def due(self, total):  # Ctrl-C arriving before the third check point
        checks["n"] += 1
        if checks["n"] == 3:
            self.interrupt.requested = True
        return real_due(self, total)

    monkeypatch.setattr(RunDir, "due", due)
    rd = RunDir(tmp_path, CheckpointEvery.parse("off"), algorithm="dqn")
    with pytest.raises(TrainingInterrupted):
        train_dqn(TINY, [0, 1], EnvOptions(), progress=False, run_dir=rd)
    rd.close()
    monkeypatch.setattr(RunDir, "due", real_due)
    rd = RunDir(tmp_path, CheckpointEvery.parse("off"), algorithm="dqn", resume=True)
    resumed = train_dqn(TINY, [0, 1], EnvOptions(), progress=False, run_dir=rd)
    got = _dqn_outcome(resumed)
    rd.close()
    chex.assert_trees_all_equal(got[0], want[0])  # every parameter, bit for bit
    chex.assert_trees_all_equal(got[1], want[1])
    assert got[2] == want[2] and len(want[2][0]) >= 2
    rows = list(csv.DictReader(open(tmp_path / "metrics.csv")))
    assert len(rows) == sum(len(r) for r in want[1]) and any(r["td_loss"] for r in rows)
    # the loop's pace: its own env steps over its own seconds (no setup, no final evaluation)
    pace = {
        name: (r.extra["loop_steps_per_s"] * r.extra["loop_s"], r)
        for name, r in (("fresh", fresh), ("resumed", resumed))
    }
    steps, r = pace["fresh"]
    assert 0 < r.extra["loop_s"] < r.wall_time_s and steps == pytest.approx(r.env_steps, rel=1e-3)
    assert r.extra["loop_steps_per_s"] > r.extra["steps_per_s"]
    steps, r = pace["resumed"]  # only the steps after the checkpoint it resumed from
    assert 0 < steps < 0.99 * r.env_steps and r.env_steps == fresh.env_steps


def test_a_checkpoint_of_the_older_loop_format_is_refused_in_one_line(tmp_path, monkeypatch):
    from jaxlander.train.checkpoint import read_meta
    from jaxlander.train.dqn_loop import LOOP_FORMAT
    from jaxlander.train.run_checkpoints import CheckpointError

    monkeypatch.setattr(RunDir, "due", lambda self, total: True)
    rd = RunDir(tmp_path, CheckpointEvery.parse("off"), algorithm="dqn")
    rd.interrupt.requested = True  # the first check point saves and stops
    with pytest.raises(TrainingInterrupted):
        train_dqn(TINY, [0], EnvOptions(), progress=False, run_dir=rd)
    rd.close()
    assert read_meta(tmp_path / "checkpoint.npz")["loop_format"] == LOOP_FORMAT
    for path in tmp_path.glob("checkpoint*.npz"):  # as a jaxlander before the one tree wrote it
        _rewrite(path, meta=lambda m: m.pop("loop_format"))
    rd = RunDir(tmp_path, CheckpointEvery.parse("off"), algorithm="dqn", resume=True)
    with pytest.raises(CheckpointError) as info:
        train_dqn(TINY, [0], EnvOptions(), progress=False, run_dir=rd)
    rd.close()
    message = str(info.value)
    assert "\n" not in message and "format 1, an older jaxlander's" in message
    assert f"this one reads format {LOOP_FORMAT}" in message


def _poison_rewards(monkeypatch, after: int):
    real_step = VecRollout.step
    count = {"n": 0}

    def step(self, actions):
        t = real_step(self, actions)
        count["n"] += 1
        if count["n"] > after:
            t.reward[:] = np.nan
        return t

    monkeypatch.setattr(VecRollout, "step", step)


@pytest.mark.slow
def test_sarsa_nonfinite_guard_names_step_seed_and_checkpoint(tmp_path, monkeypatch, capsys):
    _poison_rewards(monkeypatch, 600)
    rc = main(SARSA + ["--out", str(tmp_path / "run"), "--checkpoint-every", "1ep"])
    err = capsys.readouterr().err
    assert rc == 3 and "non-finite Q-value" in err and "seed(s) [0, 1]" in err
    assert "vector step 768" in err and str(tmp_path / "run" / "checkpoint.npz") in err


@pytest.mark.slow
def test_dqn_nonfinite_guard(tmp_path, monkeypatch):
    _poison_rewards(monkeypatch, 100)
    rd = RunDir(tmp_path, CheckpointEvery.parse("off"), algorithm="dqn")
    with pytest.raises(
        NonFiniteError, match=r"non-finite .* seed\(s\) \[0\] at env step .*none yet"
    ):
        train_dqn(replace(TINY, eval_episodes=0), [0], EnvOptions(), progress=False, run_dir=rd)
    rd.close()


# --- damaged checkpoints, a full disk -------------------------------------------------------

SMALL = [
    "train",
    "sarsa",
    "--scheme",
    "3x3y",
    "--episodes",
    "40",
    "--seeds",
    "0,1",
    "--envs-per-seed",
    "2",
    "--eval-episodes",
    "1",
    "--no-progress",
]


class _Crash(Exception):
    """A run that dies at a check point, as a kill would (no Ctrl-C checkpoint)."""


@pytest.fixture(scope="module")
def small_reference(tmp_path_factory):
    out = tmp_path_factory.mktemp("small") / "run"
    assert main(SMALL + ["--out", str(out)]) == 0
    assert not [p.name for p in out.iterdir() if "checkpoint" in p.name or p.name == "run.json"]
    return out


@pytest.fixture(scope="module")
def crashed(tmp_path_factory):
    """A SMALL run that checkpointed at its first three check points and died at the fourth."""
    out = tmp_path_factory.mktemp("crashed") / "run"
    calls = {"n": 0}

    def due(self, total):
        calls["n"] += 1
        if calls["n"] == 4:
            raise _Crash
        return True

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(RunDir, "due", due)
        with pytest.raises(_Crash):
            main(SMALL + ["--out", str(out)])
    return out


def _copy_run(crashed, tmp_path) -> Path:
    import shutil

    return Path(shutil.copytree(crashed, tmp_path / "run"))


def _rewrite(path: Path, meta=None, drop: str | None = None):
    """Rewrite checkpoint PATH with its metadata changed by META(meta) and/or one array dropped."""
    import json

    with np.load(path) as z:
        arrays = {k: z[k] for k in z.files}
    header = json.loads(arrays["__meta__"].tobytes())
    if meta is not None:
        meta(header["meta"])
    arrays["__meta__"] = np.frombuffer(json.dumps(header).encode(), np.uint8)
    if drop is not None:
        del arrays[next(k for k in arrays if drop in k)]
    with open(path, "wb") as f:
        np.savez_compressed(f, **arrays)


def test_the_last_two_checkpoints_are_kept_and_run_json_holds_the_settings(crashed):
    import json

    from jaxlander.train.checkpoint import read_meta

    new, old = read_meta(crashed / "checkpoint.npz"), read_meta(crashed / "checkpoint.prev.npz")
    assert old["vec_steps"] < new["vec_steps"] and old["cli"] == new["cli"]
    run = json.loads((crashed / "run.json").read_text())
    assert run == {"algorithm": "sarsa", "cli": new["cli"]} and run["cli"]["episodes"] == 40
    assert sorted(p.name for p in crashed.iterdir()) == [
        "checkpoint.npz",
        "checkpoint.prev.npz",
        "metrics.csv",
        "run.json",
    ]


@pytest.mark.slow
@pytest.mark.parametrize("damage", ["truncated", "mismatched", "another run's"])
def test_a_damaged_checkpoint_falls_back_to_the_previous_one(
    small_reference, crashed, tmp_path, capsys, damage
):
    out = _copy_run(crashed, tmp_path)
    newest = out / "checkpoint.npz"
    if damage == "truncated":
        newest.write_bytes(newest.read_bytes()[: newest.stat().st_size // 2])
    elif damage == "mismatched":
        _rewrite(newest, drop="inp")
    else:
        _rewrite(newest, meta=lambda m: m["cli"].update(episodes=99))
    bad = newest.read_bytes()
    assert main(["train", "sarsa", "--resume", str(out), "--no-progress"]) == 0
    err = capsys.readouterr().err
    [line] = [ln for ln in err.splitlines() if "checkpoint" in ln]
    why = {
        "truncated": "not a readable",
        "mismatched": "structure differs",
        "another run's": "--episodes 99",
    }
    assert line.startswith("checkpoint not usable: ") and why[damage] in line
    assert line.endswith("resumed from the one before it, checkpoint.prev.npz")
    [aside] = out.glob("checkpoint.damaged-*.npz")
    assert aside.read_bytes() == bad and aside.name in line  # kept, not deleted
    _same_run(small_reference, out, min_rows=60)


def test_no_good_checkpoint_is_one_line_exit_2_and_the_files_are_left_as_they_are(
    crashed, tmp_path, capsys
):
    out = _copy_run(crashed, tmp_path)
    (out / "checkpoint.npz").write_bytes(b"junk")
    _rewrite(out / "checkpoint.prev.npz", meta=lambda m: m.update(seeds=[5, 6]))
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    assert main(["train", "sarsa", "--resume", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(
        "python -m jaxlander train sarsa: error: no usable checkpoint (the files are left as "
        "they are): "
    )
    assert "checkpoint.npz: not a readable" in err
    assert "checkpoint.prev.npz: seeds is [5, 6], this run has [0, 1]" in err
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


@pytest.mark.slow
def test_a_full_disk_while_checkpointing_is_one_line_exit_2_and_the_run_resumes(
    small_reference, tmp_path, monkeypatch, capsys
):
    import errno

    from jaxlander.train import checkpoint
    from jaxlander.train.checkpoint import read_meta

    real, saves = checkpoint.atomic_write_bytes, {"n": 0}

    def write(path, data, **kw):
        saves["n"] += 1
        if saves["n"] == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(path, data, **kw)

    monkeypatch.setattr(checkpoint, "atomic_write_bytes", write)
    out = tmp_path / "run"
    assert main(SMALL + ["--out", str(out), "--checkpoint-every", "1ep"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert err.startswith(
        f"python -m jaxlander train sarsa: error: cannot write {out / 'checkpoint.npz'}: "
        f"No space left on device [Errno 28 ENOSPC]; the last good checkpoint, "
    )
    assert err.rstrip().endswith(
        f"is unchanged; once the folder can be written: resume with: "
        f"python -m jaxlander train sarsa --resume {out}"
    )
    second = read_meta(out / "checkpoint.npz")["vec_steps"]
    assert read_meta(out / "checkpoint.prev.npz")["vec_steps"] < second and not list(
        out.glob(".*.tmp")
    )
    monkeypatch.undo()  # space freed
    assert main(["train", "sarsa", "--resume", str(out), "--no-progress"]) == 0
    _same_run(small_reference, out, min_rows=60)
