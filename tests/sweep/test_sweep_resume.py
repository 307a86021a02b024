"""Resume and reuse: a sweep computes only the cells it lacks, reuses finished cells from the
project's sweep folders only (and says from where), and its counts say what it computed, what it
reused and how many episodes each cell trained and evaluated."""

from __future__ import annotations

import shutil
from dataclasses import replace

import pytest
from tiny_sweeps import INLINE, REPO, TINY_EVAL, run_cli, run_spec, scores, strict_json

from jaxlander.provenance import recorded_path
from jaxlander.sweep.catalog import FILE_SWEEPS
from jaxlander.sweep.config import load_sweep
from jaxlander.sweep.schedule import collect_jobs, run_jobs
from jaxlander.sweep.store import CellStore

# --- resume -------------------------------------------------------------------------------


@pytest.mark.slow
def test_resume_skips_finished_cells_and_rerun_recomputes(tmp_path):
    cells, store, stats = run_spec(TINY_EVAL, tmp_path, INLINE)
    assert stats.computed == 3  # the retrained cell, the clean source and the vanilla evaluation
    first = scores(store, cells)
    for _, per_seed in first.values():  # each seed's agent on its own eval seed, as `train` does
        assert {s: e["eval_seed"] for s, e in per_seed.items()} == {"0": 0, "1": 1}
    for c in cells:
        files = {p.name for p in store.path(c.hash).rglob("*") if p.is_file()}
        assert {"cell.json", "evals.csv"} <= files
        if c.kind == "train":
            assert {"returns.csv", "seed0.npz", "seed1.npz"} <= files
    _, _, again = run_spec(TINY_EVAL, tmp_path, INLINE)
    assert (again.computed, again.reused) == (0, 3)
    _, _, redo = run_spec(TINY_EVAL, tmp_path, replace(INLINE, rerun=True))
    assert redo.computed == 3
    assert scores(store, cells) == first  # deterministic


# --- reuse of finished cells --------------------------------------------------------------


def test_cells_finished_before_the_package_moved_are_reused_after_it(tmp_path):
    """results/sarsa-full was computed at b347fc7, when the modules were flat (jaxlander/sweep.py,
    sarsa_train.py, ...): the same settings still hash to the same cells, and the scheduler copies
    them instead of training again."""
    cells = load_sweep(REPO / "sweeps" / "sarsa-full.toml").cells((0, 1, 2))
    committed = CellStore(REPO / "results" / "sarsa-full" / "cells")
    assert all(committed.done(c.hash) and committed.record(c.hash)["hash"] == c.hash for c in cells)
    jobs = collect_jobs([(CellStore(tmp_path / "cells"), cells[:2])])
    stats = run_jobs(jobs, INLINE, cache=[committed])
    assert stats.computed == 0 and stats.reused == len(jobs) >= 2
    assert all(CellStore(tmp_path / "cells").done(h) for h in jobs)


@pytest.mark.slow
def test_cells_are_reused_only_from_the_projects_sweep_folders_and_the_log_says_from_where(
    tmp_path, capsys
):
    assert run_cli(tmp_path, tmp_path / "b") == 0  # a folder of one's own beside --out
    capsys.readouterr()
    assert run_cli(tmp_path, tmp_path / "a") == 0
    err = capsys.readouterr().err
    assert "= 3 cells: 3 to compute, 0 reused" in err and str(tmp_path / "b") not in err
    shutil.copytree(tmp_path / "b", tmp_path / "failure")  # a shipped sweep's folder beside --out
    assert run_cli(tmp_path, tmp_path / "c") == 0
    err = capsys.readouterr().err
    source = tmp_path / "failure" / "cells"
    assert (
        "= 3 cells: 0 to compute, 3 reused" in err
        and f"reusing finished cells from {source}" in err
    )
    assert err.count(f") from {source}") == 3
    origins = strict_json(tmp_path / "c" / "provenance.json")["cell_origins"].values()
    # provenance.json names the store as a result does (relative to the repository, else
    # <outside>/NAME)
    assert {(o["origin"], o.get("from")) for o in origins} == {("reused", recorded_path(source))}


def test_project_stores_are_the_shipped_sweeps_folders_only(tmp_path):
    from jaxlander.sweep.store import project_stores

    for name in ("forces", "hidden", "b", "mine"):
        (tmp_path / name / "cells").mkdir(parents=True)
    found = project_stores(tmp_path, FILE_SWEEPS, exclude=[tmp_path / "hidden" / "cells"])
    assert [s.root for s in found] == [tmp_path / "forces" / "cells"]


# --- counts -------------------------------------------------------------------------------


@pytest.mark.slow
def test_one_count_grid_plus_sources_equals_computed_plus_reused_with_episodes_apart(
    tmp_path, capsys
):
    out = tmp_path / "out"
    assert run_cli(tmp_path, out, seeds="0,1") == 0
    err = capsys.readouterr().err
    assert (
        "2 cells in the grid + 1 source cell whose trained agents the grid evaluates = 3 cells: "
        "3 to compute, 0 reused"
    ) in err
    assert "tiny: 2 grid cells ->" in err and "3 cells: 3 computed, 0 reused" in err
    done = [line for line in err.splitlines() if line.startswith("done ")]
    assert len(done) == 3
    assert sum("trained 3 episodes per seed, evaluated 3 per seed" in line for line in done) == 2
    assert (
        sum(
            "no training (evaluates trained agents), evaluated 3 episodes per seed" in line
            for line in done
        )
        == 1
    )
    assert [line.rsplit("[", 1)[1].split(" cells")[0] for line in done] == ["1/3", "2/3", "3/3"]
    assert run_cli(tmp_path, out, seeds="0,1") == 0
    err = capsys.readouterr().err
    assert "= 3 cells: 0 to compute, 3 reused" in err and f"3 already in {out / 'cells'}" in err
    assert "3 cells: 0 computed, 3 reused" in err


def test_episode_counts_say_training_and_evaluation_apart():
    from jaxlander.sweep.schedule import episodes_text

    dqn = {
        "kind": "train",
        "seeds": [0, 1, 2],
        "train_episodes": 3100,
        "train_episodes_per_seed": [1000, 1000, 1100],
        "eval_episodes": 300,
    }
    assert episodes_text(dqn) == "trained 1000-1100 episodes per seed, evaluated 100 per seed"
    old = {
        "kind": "train",
        "seeds": [0, 1, 2],
        "train_episodes": 60,
        "eval_episodes": 30,
    }  # before per-seed counts
    assert episodes_text(old) == "trained 20 episodes per seed, evaluated 10 per seed"
