"""Running sweep cells report their progress to the driver's ETA: the trainers' on_progress hook,
the worker's progress file (run.ProgressFile) and the driver reading it (schedule)."""

from __future__ import annotations

import json
import os
import time

import pytest

from jaxlander.env.options import EnvOptions
from jaxlander.sweep.eta import Eta, EtaCell
from jaxlander.sweep.run import ProgressFile, read_progress
from jaxlander.train.dqn_config import DQNConfig
from jaxlander.train.dqn_trainer import train_dqn
from jaxlander.train.sarsa_trainer import SarsaConfig, train_sarsa


@pytest.mark.slow
def test_sarsa_reports_the_share_of_its_episodes_as_it_trains():
    shares = []
    train_sarsa(
        SarsaConfig(scheme="1x1y", episodes=12),
        [0],
        EnvOptions(),
        progress=False,
        envs_per_seed=1,
        backend="lean",
        on_progress=shares.append,
    )
    assert len(shares) >= 2  # every 256 vector steps: 12 episodes of a learning table last longer
    assert shares == sorted(shares) and 0.0 <= shares[0] and shares[-1] < 1.0


@pytest.mark.slow
def test_dqn_reports_the_share_of_its_env_step_budget():
    shares = []
    config = DQNConfig(
        hidden=(16, 16),
        batch_size=16,
        grad_steps=1,
        envs_per_seed=2,
        train_every=1,
        learning_starts=64,
        buffer_size=512,
        total_steps=400,
        eval_episodes=0,
        epsilon_steps=200,
        target_update=5,
    )
    train_dqn(config, [0], EnvOptions(), progress=False, on_progress=shares.append)
    # a check point every 64 chunks of 2 env steps per seed (about 128 of 400), the last at the
    # budget
    assert len(shares) == 4 and shares == sorted(shares)
    assert shares[0] == pytest.approx(128 / 400, abs=0.01) and shares[-1] == 1.0


def test_a_progress_file_is_written_at_most_every_few_seconds_and_read_back(tmp_path):
    path = tmp_path / "cell.json"
    assert read_progress(path) is None  # not written yet
    report = ProgressFile(path, start=time.perf_counter() - 30.0, every_s=3600.0)
    report(0.25)
    report(0.5)  # within every_s of the first: not written
    fraction, elapsed, age = read_progress(path)
    assert fraction == 0.25 and 30.0 <= elapsed < 40.0 and 0.0 <= age < 5.0
    assert json.loads(path.read_text()).keys() == {"fraction", "elapsed_s"}
    path.write_text("{not json")  # a torn read cannot happen (atomic writes), a bad file is ignored
    assert read_progress(path) is None


def test_the_driver_passes_reports_to_the_eta_and_says_what_is_running(tmp_path):
    from types import SimpleNamespace

    from jaxlander.sweep.schedule import _read_reports, _status_line

    cells = {
        "a": EtaCell(100.0, "train sarsa", curve="linear"),
        "b": EtaCell(100.0, "train sarsa", curve="linear"),
    }
    eta = Eta(cells, ["a", "b"], 1)
    eta.submitted("a", time.perf_counter() - 10.0)
    eta.submitted("b", time.perf_counter())
    (tmp_path / "a.json").write_text(json.dumps({"fraction": 0.25, "elapsed_s": 10.0}))
    os.utime(tmp_path / "a.json")
    shares = _read_reports(eta, tmp_path, ["a", "b"])  # b has written nothing yet
    assert shares == {"a": 0.25}
    assert eta.remaining(time.perf_counter()) == pytest.approx(
        30.0 + 40.0, abs=1.0
    )  # a: 30 s left, b: 40 s
    jobs = {h: SimpleNamespace(cell=SimpleNamespace(label=f"cell {h}")) for h in cells}
    line = _status_line(jobs, shares, eta)
    assert line.startswith("running: cell a (25% of its training); ETA 1m1")
