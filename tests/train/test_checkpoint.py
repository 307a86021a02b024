from pathlib import Path
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlander.train.checkpoint import CheckpointError, load_checkpoint, read_meta, save_checkpoint
from jaxlander.train.metrics_log import MetricsLog


class State(NamedTuple):
    q: jax.Array
    key: jax.Array
    step: jax.Array


def _state(seed=0, n=6):
    return State(
        q=jnp.arange(n * 4, dtype=jnp.float32).reshape(n, 4) * seed,
        key=jax.random.key(seed),
        step=jnp.int32(17),
    )


def test_round_trip_restores_values_and_prng_keys(tmp_path):
    state = _state(3)
    path = save_checkpoint(tmp_path / "c.npz", state, {"episode": 12})
    restored, meta = load_checkpoint(path, _state(0))
    assert meta == {"episode": 12} and read_meta(path) == meta
    np.testing.assert_array_equal(restored.q, state.q)
    assert restored.step == 17
    # the restored key continues the same random stream
    np.testing.assert_array_equal(
        jax.random.uniform(restored.key, (3,)), jax.random.uniform(state.key, (3,))
    )


def test_mismatched_structure_or_shape_is_refused(tmp_path):
    path = save_checkpoint(tmp_path / "c.npz", _state(1, n=6), {})
    with pytest.raises(CheckpointError, match=r"needs float32\[5, 4\]"):
        load_checkpoint(path, _state(1, n=5))
    with pytest.raises(CheckpointError, match="structure differs"):
        load_checkpoint(path, {"q": jnp.zeros((6, 4))})
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"junk")
    with pytest.raises(CheckpointError, match="not a readable"):
        load_checkpoint(bad, _state())
    with pytest.raises(CheckpointError, match=r"not a \.npz \(zip\) archive") as exc:
        read_meta(bad)
    assert "pickle" not in str(exc.value)  # np.load would have advised unpickling a text file


@pytest.mark.slow
def test_read_meta_reads_the_header_without_jax(tmp_path):
    """`train --resume` reads the checkpoint's settings before JAX starts."""
    import subprocess
    import sys

    path = save_checkpoint(tmp_path / "c.npz", _state(1, n=6), {"cli": {"episodes": 7}})
    code = (
        "import sys; from jaxlander.train.checkpoint import read_meta; "
        f"print(read_meta({str(path)!r})['cli']['episodes'], 'jax' in sys.modules)"
    )
    proc = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        timeout=120,
        cwd=Path(__file__).resolve().parents[2],
    )
    assert proc.stdout.split() == ["7", "False"], proc.stderr


def test_metrics_log_appends_and_rejects_unknown_columns(tmp_path):
    path = tmp_path / "m.csv"
    with MetricsLog(path, ("episode", "return")) as log:
        log.write(episode=0, **{"return": -10.5})
    with MetricsLog(path, ("episode", "return"), append=True) as log:
        log.write(episode=1, **{"return": 3})
        with pytest.raises(ValueError, match="unknown metric columns"):
            log.write(loss=1.0)
    assert path.read_text().splitlines() == ["episode,return", "0,-10.5", "1,3"]


def test_a_truncated_or_corrupted_checkpoint_is_refused_whole(tmp_path):
    """Every array is read whole: a flipped byte in its compressed data fails the zip's CRC-32
    (or zlib), a cut file is no zip; both are CheckpointError, never a traceback or garbage."""
    from jaxlander.train.checkpoint import read_checkpoint

    q = np.random.default_rng(0).normal(size=(64, 64)).astype(np.float32)
    path = save_checkpoint(tmp_path / "c.npz", {"q": q}, {"episode": 3})
    data = path.read_bytes()
    flipped = bytearray(data)
    flipped[len(data) // 2] ^= 0xFF
    for name, blob in {"cut": data[: len(data) // 2], "flipped": bytes(flipped)}.items():
        bad = tmp_path / f"{name}.npz"
        bad.write_bytes(blob)
        with pytest.raises(CheckpointError, match="not a readable"):
            read_checkpoint(bad)
    arrays, header = read_checkpoint(path)
    assert header["meta"] == {"episode": 3} and np.array_equal(arrays["['q']"], q)


def test_save_keeps_the_checkpoint_it_replaces(tmp_path):
    path, prev = tmp_path / "c.npz", tmp_path / "c.prev.npz"
    for episode in (1, 2, 3):
        save_checkpoint(path, _state(episode), {"episode": episode}, previous=prev)
    assert read_meta(path) == {"episode": 3} and read_meta(prev) == {"episode": 2}
