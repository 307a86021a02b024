"""jaxlander.io: atomic writes, and JSON that strict parsers accept (null, never NaN)."""

from __future__ import annotations

import errno
import json
import math
import os

import numpy as np
import pytest

from jaxlander.io import WriteError, atomic_write_bytes, atomic_write_json, json_text


def strict_loads(text: str):
    """json.loads that rejects NaN, Infinity and -Infinity, as JSON.parse does."""

    def refuse(name):
        raise ValueError(f"not JSON: {name}")

    return json.loads(text, parse_constant=refuse)


def test_the_strict_parser_rejects_what_python_writes_by_default():
    with pytest.raises(ValueError, match="NaN"):
        strict_loads(json.dumps({"ci_low": math.nan}))


def test_undefined_numbers_are_written_as_null(tmp_path):
    record = {
        "ci_low": math.nan,
        "ci_high": float("inf"),
        "low": -math.inf,
        "mean": 1.5,
        "seed_means": [np.float32("nan"), np.float64(2.0), np.float32(0.5)],
        "nested": {"values": (math.nan, 3), "array": np.array([1.0, np.nan])},
        "n": np.int64(3),
        "flag": np.bool_(True),
        "label": "sarsa",
    }
    path = atomic_write_json(tmp_path / "evaluation.json", record)
    back = strict_loads(path.read_text())
    assert back == {
        "ci_low": None,
        "ci_high": None,
        "low": None,
        "mean": 1.5,
        "seed_means": [None, 2.0, 0.5],
        "nested": {"values": [None, 3], "array": [1.0, None]},
        "n": 3,
        "flag": True,
        "label": "sarsa",
    }
    assert strict_loads(json_text(record)) == back
    assert not list(tmp_path.glob("*.tmp"))


def test_evaluate_json_output_is_strict(tmp_path, capsys):
    """`evaluate --json` of one episode: its CI is undefined, printed as null."""
    from jaxlander.agents.baselines import RandomAgent
    from jaxlander.agents.saved import save_agent_object
    from jaxlander.cli.main import main

    path = save_agent_object(tmp_path / "random.npz", RandomAgent(0))
    assert main(["evaluate", str(path), "--episodes", "1", "--json"]) == 0
    result = strict_loads(capsys.readouterr().out)
    assert result["ci_low"] is None and result["episodes"] == 1


def _fsync_fails(monkeypatch, code=errno.ENOSPC, text="No space left on device"):
    def fsync(fd):
        raise OSError(code, text)

    monkeypatch.setattr(os, "fsync", fsync)


def test_a_failed_write_leaves_the_old_file_and_says_which_file_and_why(tmp_path, monkeypatch):
    path = atomic_write_bytes(tmp_path / "cell.json", b"old")
    _fsync_fails(monkeypatch)
    with pytest.raises(WriteError) as info:
        atomic_write_bytes(path, b"new", previous=tmp_path / "cell.prev.json")
    assert str(info.value) == f"cannot write {path}: No space left on device [Errno 28 ENOSPC]"
    assert isinstance(info.value, OSError) and info.value.errno == errno.ENOSPC
    assert path.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == [
        "cell.json"
    ]


def test_previous_keeps_the_file_a_write_replaces(tmp_path):
    path, prev = tmp_path / "c.npz", tmp_path / "c.prev.npz"
    atomic_write_bytes(path, b"1", previous=prev)
    assert path.read_bytes() == b"1" and not prev.exists()
    atomic_write_bytes(path, b"2", previous=prev)
    atomic_write_bytes(path, b"3", previous=prev)
    assert (path.read_bytes(), prev.read_bytes()) == (b"3", b"2")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.npz", "c.prev.npz"]


def test_folder_error_and_written_give_a_command_its_one_line_and_exit_status(tmp_path, capsys):
    from jaxlander.io import folder_error, written

    assert folder_error(tmp_path / "a" / "b") is None and (tmp_path / "a" / "b").is_dir()
    (tmp_path / "file").write_text("x")
    why = folder_error(tmp_path / "file" / "out")
    assert why.startswith(f"cannot write {tmp_path / 'file' / 'out'}: ")

    def full():
        raise WriteError(tmp_path / "x.csv", OSError(errno.ENOSPC, os.strerror(errno.ENOSPC)))

    assert written(lambda: None, "done -> here") == 0
    assert capsys.readouterr().out == "done -> here\n"
    assert written(full, "never printed") == 2
    out, err = capsys.readouterr()
    assert out == "" and err.startswith(f"error: cannot write {tmp_path / 'x.csv'}")
    assert err.count("\n") == 1
