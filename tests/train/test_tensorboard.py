"""--tensorboard DIR: metrics.csv's values read back from the event files, per seed; without
tensorboardX the flag is refused (one line, exit 2, nothing written) and a run without the flag
is unchanged."""

import csv
import struct
import sys
from pathlib import Path
from types import SimpleNamespace

import pytest

from jaxlander.cli.main import main
from jaxlander.env.options import EnvOptions
from jaxlander.train.tensorboard import TAGS

SARSA = [
    "train",
    "sarsa",
    "--scheme",
    "1x1y",
    "--episodes",
    "6",
    "--seeds",
    "0,1",
    "--eval-episodes",
    "2",
    "--bench-steps",
    "0",
    "--no-progress",
]


def read_scalars(folder: Path) -> dict[str, list[tuple[int, float]]]:
    """{tag: [(step, value), ...]} from a folder's TFRecord event files (length, crc, data, crc),
    in the order written; a writer's purge (SessionLog START at step P, as a resumed run writes)
    drops the values at steps >= P written before it, as TensorBoard does."""
    from tensorboardX.proto.event_pb2 import Event, SessionLog

    scalars: dict[str, list] = {}
    for path in sorted(folder.glob("events.out.tfevents.*"), key=lambda p: p.stat().st_mtime_ns):
        data, i = path.read_bytes(), 0
        while i < len(data):
            (n,) = struct.unpack("<Q", data[i : i + 8])
            event = Event.FromString(data[i + 12 : i + 12 + n])
            i += 12 + n + 4
            if event.HasField("session_log") and event.session_log.status == SessionLog.START:
                scalars = {
                    t: [(s, v) for s, v in vs if s < event.step] for t, vs in scalars.items()
                }
            for value in event.summary.value:
                scalars.setdefault(value.tag, []).append((event.step, value.simple_value))
    return scalars


def metrics_rows(out: Path, seed: int) -> list[dict]:
    with (out / "metrics.csv").open(newline="") as f:
        return [r for r in csv.DictReader(f) if r["seed"] == str(seed)]


def hide_tensorboardx(monkeypatch):
    monkeypatch.setitem(
        sys.modules, "tensorboardX", None
    )  # `import tensorboardX` raises ImportError


@pytest.mark.slow
def test_sarsa_scalars_read_back_equal_metrics_csv(tmp_path):
    pytest.importorskip("tensorboardX")
    out, tb = tmp_path / "run", tmp_path / "tb"
    assert main(SARSA + ["--out", str(out), "--tensorboard", str(tb)]) == 0
    assert sorted(p.name for p in tb.iterdir()) == ["seed0", "seed1"]
    for seed in (0, 1):
        scalars, rows = read_scalars(tb / f"seed{seed}"), metrics_rows(out, seed)
        assert len(rows) >= 6  # every finished episode, as metrics.csv has it
        for column in ("return", "length", "epsilon", "steps_per_s"):
            got = scalars[TAGS[column]]
            assert [s for s, _ in got] == [int(r["env_steps"]) for r in rows]
            assert [v for _, v in got] == pytest.approx([float(r[column]) for r in rows], rel=1e-6)
        assert "losses/td_loss" not in scalars  # Sarsa logs none (an empty column)
        assert {
            "charts/episodic_return",
            "charts/episodic_length",
            "charts/SPS",
            "charts/epsilon",
        } <= set(scalars)


@pytest.mark.slow
def test_dqn_run_logs_td_loss_and_q_values(tmp_path):
    pytest.importorskip("tensorboardX")
    from jaxlander.train.dqn_trainer import DQNConfig, train_dqn
    from jaxlander.train.resume import CheckpointEvery, RunDir

    config = DQNConfig(
        hidden=(16, 16),
        batch_size=16,
        grad_steps=2,
        envs_per_seed=2,
        train_every=4,
        learning_starts=64,
        buffer_size=512,
        total_steps=1500,
        eval_episodes=0,
        epsilon_steps=200,
        target_update=5,
    )
    out, tb = tmp_path / "run", tmp_path / "tb"
    run_dir = RunDir(out, CheckpointEvery(minutes=None), algorithm="dqn", tensorboard=tb)
    try:
        train_dqn(config, (3,), EnvOptions(), progress=False, run_dir=run_dir)
    finally:
        run_dir.close()
    scalars, rows = read_scalars(tb / "seed3"), metrics_rows(out, 3)
    logged = [r for r in rows if r["td_loss"]]
    assert rows and logged
    assert [v for _, v in scalars["losses/td_loss"]] == pytest.approx(
        [float(r["td_loss"]) for r in logged], rel=1e-5
    )
    assert len(scalars["losses/q_values"]) == len(logged)
    assert len(scalars["charts/episodic_return"]) == len(rows)


@pytest.mark.slow
def test_resumed_run_purges_the_steps_logged_after_its_checkpoint(tmp_path, monkeypatch):
    """Checkpoint at the 2nd check point, crash at the 4th: the rows of the 3rd and 4th are
    logged again on resume; metrics.csv is truncated back, TensorBoard purges them. Both runs
    start in the same second (a frozen clock): tensorboardX names an event file by the second
    and the host, and the resumed writer must not overwrite the crashed run's file."""
    pytest.importorskip("tensorboardX")
    import tensorboardX.event_file_writer as event_file_writer

    from jaxlander.train.dqn_trainer import DQNConfig, train_dqn
    from jaxlander.train.resume import CheckpointEvery, RunDir

    config = DQNConfig(
        hidden=(16, 16),
        batch_size=16,
        grad_steps=2,
        envs_per_seed=2,
        train_every=2,
        learning_starts=64,
        buffer_size=512,
        total_steps=1500,
        eval_episodes=0,
        epsilon_steps=400,
        target_update=5,
    )
    out, tb = tmp_path / "run", tmp_path / "tb"
    checks, real_due = {"n": 0}, RunDir.due

    def due(self, total):
        checks["n"] += 1
        if checks["n"] == 4:
            raise RuntimeError("crash")
        return checks["n"] == 2

    monkeypatch.setattr(event_file_writer, "time", SimpleNamespace(time=lambda: 1_700_000_000.0))
    monkeypatch.setattr(RunDir, "due", due)
    run_dir = RunDir(out, CheckpointEvery.parse("off"), algorithm="dqn", tensorboard=tb)
    with pytest.raises(RuntimeError, match="crash"):
        train_dqn(config, (0,), EnvOptions(), progress=False, run_dir=run_dir)
    run_dir.close()
    before = len(read_scalars(tb / "seed0")["charts/episodic_return"])
    monkeypatch.setattr(RunDir, "due", real_due)
    run_dir = RunDir(
        out, CheckpointEvery.parse("off"), algorithm="dqn", resume=True, tensorboard=tb
    )
    train_dqn(config, (0,), EnvOptions(), progress=False, run_dir=run_dir)
    run_dir.close()
    rows = metrics_rows(out, 0)
    got = read_scalars(tb / "seed0")["charts/episodic_return"]
    assert len(list((tb / "seed0").glob("events.out.tfevents.*"))) == 2
    suffixes = sorted(
        p.name.rsplit(".", 1)[1] for p in (tb / "seed0").glob("events.out.tfevents.*")
    )
    assert suffixes == [
        "run000",
        "run001",
    ]  # one file per writer, though both started in one second
    assert before > 0 and [s for s, _ in got] == [int(r["env_steps"]) for r in rows]
    assert [v for _, v in got] == pytest.approx([float(r["return"]) for r in rows], rel=1e-6)


def test_flag_without_tensorboardx_exits_2_in_one_line_before_writing(
    tmp_path, monkeypatch, capsys
):
    hide_tensorboardx(monkeypatch)
    out, tb = tmp_path / "run", tmp_path / "tb"
    for algo in (SARSA, ["train", "dqn", "--seeds", "0", "--no-progress"]):
        assert main(algo + ["--out", str(out), "--tensorboard", str(tb)]) == 2
        err = capsys.readouterr().err
        assert (
            err.count("\n") == 1
            and "tensorboardX" in err
            and 'pip install "jaxlander[tensorboard]"' in err
        )
        assert not out.exists() and not tb.exists()


@pytest.mark.slow
def test_run_without_the_flag_is_unchanged_when_tensorboardx_is_missing(tmp_path, monkeypatch):
    have = tmp_path / "with"
    if "tensorboardX" in sys.modules or _importable("tensorboardX"):
        assert main(SARSA + ["--out", str(have), "--tensorboard", str(tmp_path / "tb")]) == 0
    hide_tensorboardx(monkeypatch)
    plain = tmp_path / "plain"
    assert main(SARSA + ["--out", str(plain)]) == 0
    assert not (tmp_path / "plain" / "tb").exists()
    if have.exists():  # TensorBoard logging changes no number
        assert (have / "returns.csv").read_text() == (plain / "returns.csv").read_text()
        for seed in (0, 1):
            strip = [
                {k: v for k, v in r.items() if k not in ("steps_per_s", "wall_s")}
                for r in metrics_rows(have, seed)
            ]
            assert strip == [
                {k: v for k, v in r.items() if k not in ("steps_per_s", "wall_s")}
                for r in metrics_rows(plain, seed)
            ]


def _importable(name: str) -> bool:
    import importlib.util

    return importlib.util.find_spec(name) is not None


def test_help_names_the_flag_and_the_extra(capsys):
    with pytest.raises(SystemExit):
        main(["train", "sarsa", "--help"])
    out = " ".join(capsys.readouterr().out.split())
    assert "--tensorboard DIR" in out and 'pip install "jaxlander[tensorboard]"' in out
