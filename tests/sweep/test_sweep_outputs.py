"""What a sweep writes beside its cells: summary.csv, the figures and provenance.json (its run
history, kept across reruns), --outputs-only over an incomplete store, and what git ignores."""

from __future__ import annotations

import csv
import json
import subprocess

import pytest
from tiny_sweeps import REPO, TINY, read_csv, run_cli, strict_json, write

from jaxlander.cli import sweep_cli as sweep
from jaxlander.sweep.config import load_sweep

# --- summary, figures and provenance ------------------------------------------------------


@pytest.mark.slow
def test_cli_writes_summary_figures_and_provenance(tmp_path):
    out = tmp_path / "out"
    assert (
        sweep.main(
            [
                str(write(tmp_path, TINY)),
                "--out",
                str(out),
                "--executor",
                "inline",
                "--seeds",
                "0,1",
                "--no-progress",
            ]
        )
        == 0
    )
    rows = read_csv(out / "summary.csv")
    assert len(rows) == 4
    for col in (
        "label",
        "hash",
        "kind",
        "algorithm",
        "agent",
        "env.failure",
        "seeds",
        "mean",
        "ci_low",
        "ci_high",
        "score_seed0",
        "score_seed1",
    ):
        assert col in rows[0], col
    for row in rows:
        per_seed = [float(row["score_seed0"]), float(row["score_seed1"])]
        assert float(row["mean"]) == pytest.approx(sum(per_seed) / 2, abs=1e-3)
        assert float(row["ci_low"]) <= float(row["mean"]) <= float(row["ci_high"])
    assert (out / "curves.png").stat().st_size > 0 and (out / "scores.png").stat().st_size > 0
    prov = json.loads((out / "provenance.json").read_text())
    for key in ("command", "git_revision", "seeds", "packages", "machine", "wall_time_s"):
        assert key in prov
    assert prov["seeds"] == [0, 1] and prov["cells_computed"] == 4


# --- the run history in provenance.json ---------------------------------------------------


@pytest.mark.slow
def test_a_run_that_computes_nothing_leaves_the_provenance_as_it_was(tmp_path):
    """Reading the results must not dirty a checkout: the history belongs to runs that produce."""
    out = tmp_path / "out"
    assert run_cli(tmp_path, out) == 0
    before = {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()}
    assert run_cli(tmp_path, out) == 0  # computes nothing
    assert {p.name: p.read_bytes() for p in out.iterdir() if p.is_file()} == before


@pytest.mark.slow
def test_a_rerun_keeps_the_earlier_runs_provenance(tmp_path):
    out = tmp_path / "out"
    assert run_cli(tmp_path, out) == 0
    first = strict_json(out / "provenance.json")
    assert first["cells_computed"] == 2 and len(first["runs"]) == 1
    for h, origin in first["cell_origins"].items():
        assert (origin["origin"], origin["run"]) == ("computed", 0)
        assert (
            origin["provenance"]["git_revision"] == first["git_revision"]
            and origin["wall_time_s"] > 0
        )
    assert run_cli(tmp_path, out, "--rerun") == 0  # computes both cells again
    prov = strict_json(out / "provenance.json")
    assert prov["runs"][0] == first["runs"][0]  # the first run, with its command and timings
    assert (prov["runs"][1]["cells_computed"], prov["runs"][1]["cells_reused"]) == (2, 0)
    assert prov["cells_computed"] == 2  # the top level is the latest run
    assert {(o["origin"], o["run"]) for o in prov["cell_origins"].values()} == {("computed", 1)}
    for cell in (out / "cells").iterdir():
        strict_json(cell / "cell.json")  # one seed: an undefined CI is null


@pytest.mark.slow
def test_a_provenance_file_from_before_run_histories_is_kept_as_the_first_run(tmp_path):
    from jaxlander.sweep.sweep_outputs import earlier_runs

    # results/discretization/provenance.json was such a file until its paper-budget run; its
    # history now starts with that legacy run (57 cells computed at f6ee5e9).
    committed = json.loads((REPO / "results" / "discretization" / "provenance.json").read_text())
    assert earlier_runs(committed)[0]["cells_computed"] == 57
    out = tmp_path / "out"
    assert run_cli(tmp_path, out) == 0
    grid = list(strict_json(out / "provenance.json")["cell_origins"])
    legacy = {
        "command": "python jaxlander/sweep.py paper --rerun",
        "git_revision": "f6ee5e9",
        "cells": 2,
        "cells_computed": 57,
        "cells_reused": 0,
        "wall_time_s": 1764.9,
        "seeds": [0],
        "cell_wall_time_s": {h: 91.0 for h in grid},
    }
    (out / "provenance.json").write_text(json.dumps(legacy))
    assert run_cli(tmp_path, out) == 0
    prov = strict_json(out / "provenance.json")
    assert prov["runs"][0] == legacy and len(prov["runs"]) == 2
    assert {(o["origin"], o["run"]) for o in prov["cell_origins"].values()} == {("computed", 0)}


def test_the_report_names_the_runs_that_computed_the_cells_not_a_rerun():
    from jaxlander.sweep.sweep_outputs import provenance_digest

    prov = {
        "command": "rerun",
        "git_revision": "b",
        "wall_time_s": 2.0,
        "runs": [
            {"command": "first", "git_revision": "a", "wall_time_s": 100.0, "cells_computed": 3},
            {"command": "rerun", "git_revision": "b", "wall_time_s": 2.0, "cells_computed": 0},
        ],
        "cell_origins": {"h": {"provenance": {"git_revision": "a"}}},
    }
    digest = provenance_digest(prov)
    assert (digest["command"], digest["git_revision"], digest["wall_time_s"]) == (
        "first",
        "a",
        100.0,
    )


# --- outputs of a partial store; what git ignores -----------------------------------------


@pytest.mark.slow
def test_outputs_only_writes_what_is_finished_and_says_what_is_missing(tmp_path):
    """--outputs-only computes nothing: with one of the four cells removed after a full run, it
    writes the three finished rows, records one missing cell, leaves the cell store alone and
    exits 2 (one cell could not be used)."""
    path = write(tmp_path, TINY)
    out = tmp_path / "out"
    args = [str(path), "--out", str(out), "--seeds", "0", "--executor", "inline", "--no-progress"]
    assert sweep.main(args) == 0
    cells = load_sweep(path).cells((0,))
    gone = next(c for c in cells if c.algorithm == "random")
    import shutil

    shutil.rmtree(out / "cells" / gone.hash)
    assert sweep.main(args + ["--outputs-only"]) == 2
    assert not (out / "cells" / gone.hash).exists()  # nothing computed
    rows = list(csv.DictReader(open(out / "summary.csv")))
    assert len(rows) == len(cells) - 1 and gone.hash not in {r["hash"] for r in rows}
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["cells"] == len(cells) - 1 and prov["cells_missing"] == 1


@pytest.mark.slow
def test_quick_outputs_and_the_readme_gif_are_git_ignored():
    if not (REPO / ".git").exists():
        pytest.skip("not a git checkout")
    r = subprocess.run(
        ["git", "check-ignore", "-v", "results/quick/forces/summary.csv", "landing.gif"],
        cwd=REPO,
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0 and len(r.stdout.splitlines()) == 2, r.stdout + r.stderr
    tracked = subprocess.run(["git", "check-ignore", "-q", "results/forces/summary.csv"], cwd=REPO)
    assert tracked.returncode == 1  # real results stay committed
