"""The cell store under faults: a cell is finished only when it verifies against the
file list in its cell.json; a damaged one is named, moved aside and computed again; a full disk
while a cell is committed leaves the store as it was; committed results all verify."""

from __future__ import annotations

import errno
import json
import shutil
from pathlib import Path

import pytest
from tiny_sweeps import INLINE, TINY_GRID, write

from jaxlander.cli import sweep_cli as sweep
from jaxlander.io import WriteError
from jaxlander.sweep import store as store_module
from jaxlander.sweep.config import load_sweep
from jaxlander.sweep.store import DAMAGED_DIR, MANIFEST_KEY, CellStore, manifest

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    """A finished tiny sweep (4 train cells, seed 0): (sweep file, its output folder)."""
    tmp = tmp_path_factory.mktemp("clean")
    path = write(tmp, 'description = "tiny"\n' + TINY_GRID)
    out = tmp / "out"
    assert sweep.main(_args(path, out)) == 0
    return path, out


def _args(path, out, *more):
    return [
        str(path),
        "--out",
        str(out),
        "--seeds",
        "0",
        "--executor",
        "inline",
        "--no-progress",
        *more,
    ]


def _copy(clean, tmp_path) -> tuple[Path, Path, CellStore, list]:
    path, out = clean
    mine = tmp_path / "out"
    shutil.copytree(out, mine)
    return path, mine, CellStore(mine / "cells"), load_sweep(path).cells((0,))


def _damage(store: CellStore, cells) -> dict[str, str]:
    """Truncate one cell.json, delete one agent file, flip bytes of another: {hash: how}."""
    a, b, c = (cell.hash for cell in cells[:3])
    text = (store.path(a) / "cell.json").read_text()
    (store.path(a) / "cell.json").write_text(text[: len(text) // 2])
    (store.path(b) / "agents" / "seed0.npz").unlink()
    agent = store.path(c) / "agents" / "seed0.npz"
    data = bytearray(agent.read_bytes())
    data[100:102] = b"XX" if data[100:102] != b"XX" else b"YY"
    agent.write_bytes(bytes(data))
    return {
        a: "cell.json does not parse",
        b: "agents/seed0.npz is missing",
        c: "agents/seed0.npz does not match its sha256",
    }


def test_a_committed_cell_lists_its_files_with_sizes_and_sha256(clean):
    path, out = clean
    store = CellStore(out / "cells")
    for cell in load_sweep(path).cells((0,)):
        record = store.record(cell.hash)
        files = {
            str(p.relative_to(store.path(cell.hash)).as_posix()): p.read_bytes()
            for p in store.path(cell.hash).rglob("*")
            if p.is_file() and p.name != "cell.json"
        }
        assert record[MANIFEST_KEY] == manifest(files)
        assert set(files) == {"evals.csv", "returns.csv", "agents/seed0.npz"}
        assert store.check(cell.hash).state == "finished"


@pytest.mark.slow
def test_damaged_cells_are_named_on_one_line_moved_aside_and_computed_again(
    clean, tmp_path, capsys
):
    path, out, store, cells = _copy(clean, tmp_path)
    how = _damage(store, cells)
    assert {h: store.check(h).state for h in how} == dict.fromkeys(how, "damaged")
    assert sweep.main(_args(path, out)) == 0
    err = capsys.readouterr().err
    assert "Traceback" not in err
    for h, reason in how.items():
        [line] = [ln for ln in err.splitlines() if ln.startswith("damaged cell") and h in ln]
        assert reason in line and "moved to" in line and "computing it again" in line
        assert CellStore(store.root).check(h).state == "finished"
    aside = sorted(p.name.split("-")[0] for p in (out / "cells" / DAMAGED_DIR).iterdir())
    assert aside == sorted(how)  # kept, never deleted
    assert f"{len(cells)} cells: 3 computed, 1 reused" in err
    assert (out / "summary.csv").read_text() == (clean[1] / "summary.csv").read_text()


def test_outputs_only_names_the_cells_it_cannot_use_and_exits_2(clean, tmp_path, capsys):
    path, out, store, cells = _copy(clean, tmp_path)
    how = _damage(store, cells)
    gone = cells[3]
    shutil.rmtree(store.path(gone.hash))
    assert sweep.main(_args(path, out, "--outputs-only")) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and "error: 4 cells missing" in err.splitlines()[-1]
    [line] = [ln for ln in err.splitlines() if "cannot use" in ln]
    assert all(h in line for h in [*how, gone.hash]) and "4 of 4 cells" in line
    prov = json.loads((out / "provenance.json").read_text())
    assert prov["cells"] == 0 and prov["cells_missing"] == 4
    assert not any(store.path(c.hash).exists() for c in cells)  # computed nothing


def test_a_legacy_cell_without_a_file_list_is_checked_by_kind_and_gains_one(clean, tmp_path):
    _, _, store, cells = _copy(clean, tmp_path)
    old, broken = cells[0].hash, cells[1].hash
    for h in (old, broken):
        record = store.record(h)
        del record[MANIFEST_KEY]
        (store.path(h) / "cell.json").write_text(
            json.dumps(record, indent=2, sort_keys=True) + "\n"
        )
    (store.path(broken) / "returns.csv").unlink()
    assert store.check(old).state == "legacy" and store.done(old)
    assert store.check(broken).reason == "returns.csv is missing"
    lines = []
    store.prepare(old, "old", lines.append)
    store.prepare(broken, "broken", lines.append)
    assert store.check(old).state == "finished" and MANIFEST_KEY in store.record(old)
    assert len(lines) == 1 and "damaged cell broken" in lines[0] and not store.path(broken).exists()


def _full_disk(monkeypatch, after: int = 0):
    """The store's (after+1)-th file write and every one after it fail with ENOSPC."""
    real = store_module.atomic_write_bytes
    calls = {"n": 0}

    def write_bytes(path, data, **kw):
        calls["n"] += 1
        if calls["n"] > after:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real(path, data, **kw)

    monkeypatch.setattr(store_module, "atomic_write_bytes", write_bytes)


def _snapshot(root: Path) -> dict:
    return {str(p.relative_to(root)): p.read_bytes() for p in root.rglob("*") if p.is_file()}


@pytest.mark.parametrize("after", [0, 2])
def test_a_full_disk_during_a_commit_leaves_the_store_as_it_was(
    clean, tmp_path, monkeypatch, after
):
    _, _, store, cells = _copy(clean, tmp_path)
    before = _snapshot(store.root)
    files = store.files(cells[0].hash)
    _full_disk(monkeypatch, after)
    for h in (cells[0].hash, "0123456789abcdef"):  # over a finished cell (--rerun), and a new one
        with pytest.raises(WriteError) as info:
            store.commit(h, files)
        assert str(store.path(h)) in str(
            info.value
        ) and "No space left on device [Errno 28 ENOSPC]" in str(info.value)
    assert _snapshot(store.root) == before and not list(store.root.glob(".tmp-*"))


@pytest.mark.slow
def test_a_full_disk_is_one_line_exit_2_and_the_next_run_resumes(
    clean, tmp_path, monkeypatch, capsys
):
    path, out, store, cells = _copy(clean, tmp_path)
    for c in cells[1:]:
        shutil.rmtree(store.path(c.hash))
    _full_disk(monkeypatch, after=2)
    assert sweep.main(_args(path, out)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "Traceback" not in "\n".join(err)
    assert err[-1].startswith("error: cannot write ") and "No space left on device" in err[-1]
    assert sum(CellStore(store.root).done(c.hash) for c in cells) == 1 and not list(
        store.root.glob(".tmp-*")
    )
    monkeypatch.undo()  # space freed
    assert sweep.main(_args(path, out)) == 0
    assert (out / "summary.csv").read_text() == (clean[1] / "summary.csv").read_text()


def test_a_read_only_output_folder_is_one_line_exit_2(tmp_path, monkeypatch, capsys):
    import os

    real_open = os.open

    def refuse(path, flags, *a, **kw):
        if str(path).endswith(".sweep.lock"):
            raise OSError(errno.EROFS, "Read-only file system", str(path))
        return real_open(path, flags, *a, **kw)

    monkeypatch.setattr(os, "open", refuse)
    out = tmp_path / "out"
    assert sweep.main(_args(write(tmp_path, 'description = "t"\n' + TINY_GRID), out)) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [
        f"error: cannot write {out / '.sweep.lock'}: Read-only file system [Errno 30 EROFS]"
    ]


def test_a_rerun_killed_between_its_two_renames_gets_its_old_cell_back(clean, tmp_path):
    _, _, store, cells = _copy(clean, tmp_path)
    h = cells[0].hash
    held = store.root / f".tmp-old-{h}-abc123"
    held.mkdir()
    store.path(h).rename(held / "cell")  # where commit's swap keeps it for a moment
    (store.root / f".tmp-{h}-xyz789").mkdir()  # the new cell, half written
    store.clean_temporaries()
    assert store.check(h).state == "finished" and not list(store.root.glob(".tmp-*"))


def test_every_committed_cell_verifies_against_its_file_list():
    """results/ holds no legacy or damaged cell: each lists its files and they match."""
    roots = sorted({p.parent.parent for p in (REPO / "results").rglob("cells/*/cell.json")})
    checked = {}
    for root in roots:
        store = CellStore(root)
        for cell in root.iterdir():
            if not cell.name.startswith("."):
                checked[str(cell.relative_to(REPO))] = store.check(cell.name).state
    assert len(checked) >= 80 and set(checked.values()) == {"finished"}, {
        k: v for k, v in checked.items() if v != "finished"
    }


@pytest.mark.slow
def test_a_damaged_cell_in_another_sweeps_store_is_passed_over_not_moved(clean, tmp_path):
    from jaxlander.sweep.schedule import collect_jobs, run_jobs

    _, _, cache, cells = _copy(clean, tmp_path)
    _damage(cache, cells[:3])
    lines = []
    mine = CellStore(tmp_path / "mine" / "cells")
    stats = run_jobs(collect_jobs([(mine, cells)]), INLINE, cache=[cache], log=lines.append)
    assert (stats.computed, stats.reused) == (3, 1)
    passed = [ln for ln in lines if ln.startswith("not reusing cell")]
    assert len(passed) == 3 and all("damaged: " in ln and str(cache.root) in ln for ln in passed)
    assert (
        all(cache.path(c.hash).is_dir() for c in cells) and not (cache.root / DAMAGED_DIR).exists()
    )
    assert all(mine.check(c.hash).state == "finished" for c in cells)
