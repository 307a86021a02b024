"""The kill soak, small: a sweep and training runs SIGKILLed at seeded random moments
(and at commits), resumed each time, end bit-identical to an uninterrupted run; the comparison
itself tells a changed result from a changed timing. (These replace the single-kill tests of a
sweep and of `train sarsa`; `python -m jaxlander.bench soak` runs the same with N >= 30.)"""

from __future__ import annotations

import json

import numpy as np
import pytest
from tiny_sweeps import TINY_GRID, write

from jaxlander.bench.compare import compare
from jaxlander.bench.soak import soak, sweep_target, train_target


def _clean(report):
    assert report.differences == [] and report.found_damaged == 0
    assert report.runs_compared >= 1 and report.files_compared > 0


@pytest.mark.slow
def test_a_sweep_killed_at_random_moments_and_commits_ends_as_an_uninterrupted_one(tmp_path):
    path = write(
        tmp_path,
        'description = "tiny"\n' + TINY_GRID.replace("sarsa.episodes = 4", "sarsa.episodes = 6"),
    )
    r = soak(
        sweep_target(path, workers=1, executor="inline"),
        tmp_path / "soak",
        kills=2,
        seed=1,
        at_commit=0.5,
        log=lambda m: None,
    )
    _clean(r)
    assert (
        r.kills == 2 and r.files_compared >= 2 + 4 * 5
    )  # summary.csv, curves.png, 4 cells x 5 files


@pytest.mark.slow
def test_train_sarsa_killed_at_random_moments_and_checkpoints_ends_bit_identical(tmp_path):
    settings = (
        "--scheme",
        "3x3y",
        "--episodes",
        "30",
        "--seeds",
        "0,1",
        "--envs-per-seed",
        "2",
        "--eval-episodes",
        "1",
    )
    r = soak(
        train_target("sarsa", settings, "1ep"),
        tmp_path / "soak",
        kills=2,
        seed=0,
        at_commit=0.5,
        log=lambda m: None,
    )
    _clean(r)
    assert (
        r.kills == 2 and r.files_compared >= 6
    )  # agents, returns.csv, metrics.csv, evaluation.json, ...


def test_the_comparison_ignores_timings_and_nothing_else(tmp_path):
    a, b = tmp_path / "a", tmp_path / "b"
    for root, wall, ret in ((a, 1.5, -10.0), (b, 2.5, -10.0)):
        (root / "agents").mkdir(parents=True)
        (root / "cell.json").write_text(
            json.dumps(
                {
                    "mean": ret,
                    "wall_time_s": wall,
                    "provenance": {"date": wall},
                    "train_extra": {"steps_per_s": wall, "vector_env_steps": 7},
                }
            )
        )
        (root / "metrics.csv").write_text(f"episode,return,wall_s\n0,{ret},{wall}\n")
        meta = np.frombuffer(json.dumps({"meta": {"wall_s": wall}}).encode(), np.uint8)
        np.savez(root / "agents" / "seed0.npz", q=np.arange(3.0), __meta__=meta)
    assert compare(a, b) == ([], 3)
    (b / "metrics.csv").write_text("episode,return,wall_s\n0,-10.5,2.5\n")
    np.savez(
        b / "agents" / "seed0.npz",
        q=np.arange(3.0) + 1e-9,
        __meta__=np.frombuffer(json.dumps({"meta": {"wall_s": 1.0}}).encode(), np.uint8),
    )
    (b / ".tmp-0123-abc").mkdir()
    (b / ".tmp-0123-abc" / "evals.csv").write_text("x")
    diffs, _ = compare(a, b)
    assert diffs == [
        "only in the killed run: .tmp-0123-abc/evals.csv",
        "differs: agents/seed0.npz",
        "differs: metrics.csv",
    ]


def test_the_bench_command_takes_its_kinds_and_refuses_others(capsys):
    import pytest

    from jaxlander.bench.bench_cli import main
    from jaxlander.bench.soak import build_parser

    assert build_parser().parse_args([]).kinds == [] and build_parser().parse_args(
        ["dqn"]
    ).kinds == ["dqn"]
    with pytest.raises(SystemExit) as info:
        main(["soak", "bogus"])
    assert (
        info.value.code == 2
        and "'bogus' is not one of sweep, sarsa, dqn" in capsys.readouterr().err
    )
