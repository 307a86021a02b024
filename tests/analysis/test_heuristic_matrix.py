"""gymnasium's hand-written controller as a reference row: one action per observation, the
robustness matrix's columns, and bad input refused on one line."""

from __future__ import annotations

import csv

from jaxlander.analysis.heuristic_matrix import main


def test_a_run_writes_one_matrix_entry_per_condition_on_each_seeds_episodes(tmp_path):
    out = tmp_path / "heuristic"
    args = ["--out", str(out), "--conditions", "clean,force_large", "--seeds", "0,1"]
    assert main([*args, "--episodes", "2"]) == 0
    with open(out / "robustness.csv", newline="") as f:
        rows = list(csv.DictReader(f))
    assert [r["condition"] for r in rows] == ["clean", "force_large"]
    assert all(r["eval_seeds"] == "0;1" and r["ci_over"] == "seeds" for r in rows)
    assert all(r["source"] == "controller" for r in rows)
    assert (out / "robustness.png").is_file() and (out / "provenance.json").is_file()


def test_an_unknown_condition_is_refused_on_one_line(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "--conditions", "clean,bogus"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "bogus" in err[0] and "force_large" in err[0]
    assert not (tmp_path / "robustness.csv").exists()


def test_an_unwritable_folder_is_refused_on_one_line_before_any_episode(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert main(["--out", str(blocker / "out"), "--conditions", "clean", "--episodes", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and str(blocker / "out") in err[0]
