"""Replay buffer: packing of valid rows, wraparound, sampling, and NEXT_STEP autoreset masking."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from jaxlander.agents import replay
from jaxlander.env.make import make_vec_env
from jaxlander.env.rollout import VecRollout


def rows(values, n_obs=8):
    v = np.asarray(values, np.float32)
    return replay.Batch(
        obs=np.repeat(v[:, None], n_obs, 1),
        action=v.astype(np.int32) % 4,
        reward=v,
        next_obs=np.repeat(v[:, None] + 0.5, n_obs, 1),
        terminated=(v.astype(int) % 2 == 1),
    )


def test_add_packs_only_valid_rows_in_order():
    state = replay.init(10)
    state = replay.add(state, rows([0, 1, 2, 3, 4, 5]), jnp.array([1, 0, 1, 0, 1, 1], bool))
    assert int(state.size) == 4 and int(state.ptr) == 4
    np.testing.assert_array_equal(np.asarray(state.data.reward[:4]), [0, 2, 4, 5])
    np.testing.assert_array_equal(
        np.asarray(state.data.terminated[:4]), [False, False, False, True]
    )
    np.testing.assert_array_equal(np.asarray(state.data.next_obs[:4, 3]), [0.5, 2.5, 4.5, 5.5])
    assert not np.asarray(state.data.reward[4:]).any()


def test_wraparound_overwrites_oldest():
    state = replay.init(5)
    state = replay.add(state, rows([1, 2, 3]), jnp.ones(3, bool))
    state = replay.add(state, rows([4, 5, 6, 7]), jnp.ones(4, bool))
    assert int(state.size) == 5 and int(state.ptr) == 2
    np.testing.assert_array_equal(np.asarray(state.data.reward), [6, 7, 3, 4, 5])


def test_more_rows_than_capacity_keeps_the_last():
    state = replay.init(3)
    state = replay.add(state, rows([1, 2, 3, 4, 5, 6]), jnp.array([1, 1, 1, 1, 0, 1], bool))
    assert int(state.size) == 3
    assert sorted(np.asarray(state.data.reward).tolist()) == [3, 4, 6]


def test_sample_draws_only_filled_rows_and_covers_them():
    state = replay.init(100)
    state = replay.add(state, rows([10, 11, 12]), jnp.ones(3, bool))
    batch = replay.sample(state, jax.random.key(0), 600)
    assert set(np.asarray(batch.reward).tolist()) == {10.0, 11.0, 12.0}
    np.testing.assert_array_equal(np.asarray(batch.obs[:, 0]), np.asarray(batch.reward))
    other = replay.sample(state, jax.random.key(1), 600)
    assert not np.array_equal(np.asarray(batch.reward), np.asarray(other.reward))


def test_vmapped_add_keeps_seeds_apart():
    state = jax.vmap(lambda _: replay.init(4))(jnp.arange(2))
    batch = jax.tree.map(lambda x: np.stack([x, x + 100]), rows([1, 2, 3]))
    valid = jnp.array([[1, 1, 0], [0, 1, 1]], bool)
    state = jax.vmap(replay.add)(state, batch, valid)
    np.testing.assert_array_equal(np.asarray(state.size), [2, 2])
    np.testing.assert_array_equal(np.asarray(state.data.reward[:, :2]), [[1, 2], [102, 103]])


def test_init_rejects_bad_capacity():
    with pytest.raises(ValueError, match="capacity"):
        replay.init(0)


def test_autoreset_steps_never_stored_truncation_bootstraps():
    """Real env with a short time limit: one buffer per sub-env, fed with the rollout's mask."""
    env = make_vec_env(2, max_episode_steps=15)
    rollout = VecRollout(env, [5, 6], num_groups=2)
    state = jax.vmap(lambda _: replay.init(500))(jnp.arange(2))
    rng = np.random.default_rng(0)
    expected = [[], []]
    obs = rollout.obs
    for _ in range(120):
        actions = rng.integers(0, 4, 2)
        step = rollout.step(actions)
        batch = replay.Batch(
            obs=obs[:, None],
            action=actions[:, None].astype(np.int32),
            reward=step.reward[:, None],
            next_obs=step.obs[:, None],
            terminated=step.terminated[:, None],
        )
        state = jax.vmap(replay.add)(state, batch, ~step.reset_step[:, None])
        for i in np.flatnonzero(~step.reset_step):
            expected[i].append((obs[i], step.obs[i], step.terminated[i], step.truncated[i]))
        obs = step.obs
    env.close()
    assert np.asarray(state.size).tolist() == rollout.group_steps.tolist()
    for i in range(2):
        got = jax.tree.map(lambda x: np.asarray(x[i]), state.data)
        n = len(expected[i])
        np.testing.assert_array_equal(got.obs[:n], np.stack([e[0] for e in expected[i]]))
        np.testing.assert_array_equal(got.terminated[:n], [e[2] for e in expected[i]])
        ended = np.array([e[2] or e[3] for e in expected[i]])
        assert np.array([e[3] for e in expected[i]]).any()  # time limit reached: stored, bootstraps
        # consecutive stored rows chain s' -> s, except across an episode end
        chained = np.all(got.next_obs[: n - 1] == got.obs[1:n], axis=1)
        assert np.all(chained | ended[: n - 1])
        assert not np.any(chained[ended[: n - 1]])


def plain_ring_add(ring, ptr, size, batch, valid):
    """The reference: append the valid rows one at a time into NumPy arrays, wrapping around."""
    cap = len(ring.action)
    for i in np.flatnonzero(valid):
        for buf, x in zip(ring, batch):
            buf[ptr] = x[i]
        ptr, size = (ptr + 1) % cap, min(size + 1, cap)
    return ptr, size


@pytest.mark.parametrize("seeds", [1, 3])
@pytest.mark.parametrize("chunk", [1, 4, 9])
def test_jitted_vmapped_donated_add_and_sample_match_a_plain_ring(seeds, chunk):
    """As the DQN population uses them (jit, vmap over seeds, donated ring); chunk 9 > capacity
    7."""
    cap, rng = 7, np.random.default_rng(chunk)
    add = jax.jit(jax.vmap(replay.add), donate_argnums=0)
    sample = jax.jit(jax.vmap(lambda s, k: replay.sample(s, k, 5)))
    state = jax.vmap(lambda _: replay.init(cap))(jnp.arange(seeds))
    ref = [jax.tree.map(np.array, replay.init(cap).data) for _ in range(seeds)]
    ptr, size = [0] * seeds, [0] * seeds
    for step in range(12):
        batch = jax.tree.map(
            lambda *x: np.stack(x), *(rows(rng.integers(0, 1000, chunk)) for _ in range(seeds))
        )
        valid = rng.random((seeds, chunk)) < (
            0.7 if step else 1.0
        )  # step 0, chunk 9: overflows the ring
        state = add(state, batch, valid)
        keys = jax.random.split(jax.random.key(step), seeds)
        got = sample(state, keys)
        for s in range(seeds):
            rows_s = replay.Batch(*(x[s] for x in batch))
            ptr[s], size[s] = plain_ring_add(ref[s], ptr[s], size[s], rows_s, valid[s])
            for buf, want in zip(state.data, ref[s]):
                np.testing.assert_array_equal(np.asarray(buf[s]), want)
            assert (int(state.ptr[s]), int(state.size[s])) == (ptr[s], size[s])
            idx = np.asarray(jax.random.randint(keys[s], (5,), 0, max(size[s], 1)))
            for drawn, want in zip(got, ref[s]):
                np.testing.assert_array_equal(np.asarray(drawn[s]), want[idx])


def test_bench_replay_arguments():
    from jaxlander.bench.bench_cli import main
    from jaxlander.bench.replay_timing import build_parser, settings

    args = build_parser().parse_args([])
    assert args.capacities == (100_000, 1_000_000) and args.seeds == 1
    assert settings(args) == {
        "preset": "paper",
        "hidden": [128, 128],
        "batch_size": 64,
        "grad_steps": 1,
        "chunk": 1,
        "seeds": 1,
        "repeats": 200,
        "rounds": 3,
    }
    fast = settings(
        build_parser().parse_args(["--preset", "fast", "--batch-size", "32", "--seeds", "3"])
    )
    assert (fast["batch_size"], fast["grad_steps"], fast["chunk"], fast["seeds"]) == (32, 4, 16, 3)
    for argv in (
        ["--capacities", "0"],
        ["--capacities", "10,a"],
        ["--seeds", "0"],
        ["--rounds", "0"],
        ["--hidden", "0"],
    ):
        with pytest.raises(SystemExit) as exit_info:
            main(["replay", *argv])
        assert exit_info.value.code == 2


def test_bench_replay_table_has_a_row_per_capacity():
    from jaxlander.bench.replay_timing import table

    lines = table(
        [
            {"capacity": 100_000, "update_us": 900.0, "store_us": 400.0, "ring_copies": 0},
            {"capacity": 1_000_000, "update_us": 990.0, "store_us": 410.0, "ring_copies": 0},
        ]
    ).splitlines()
    assert lines[0].split() == [
        "capacity",
        "us/update",
        "us/store",
        "x",
        "update",
        "ring",
        "copies",
    ]
    assert [line.split() for line in lines[1:]] == [
        ["100000", "900.0", "400.0", "1.00", "0"],
        ["1000000", "990.0", "410.0", "1.10", "0"],
    ]


@pytest.mark.slow
def test_bench_replay_tiny_run_writes_json(tmp_path, capsys):
    import json

    from jaxlander.bench.bench_cli import main

    assert (
        main(
            [
                "replay",
                "--capacities",
                "300",
                "--hidden",
                "8",
                "--seeds",
                "2",
                "--repeats",
                "2",
                "--rounds",
                "1",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    assert capsys.readouterr().out.splitlines()[2].split()[0] == "300"
    report = json.loads((tmp_path / "bench.json").read_text())
    (row,) = report["rows"]
    assert (
        row["capacity"] == 300
        and row["update_us"] > 0
        and row["store_us"] > 0
        and row["ring_copies"] == 0
    )
    assert report["settings"]["seeds"] == 2 and report["settings"]["hidden"] == [8, 8]
    assert "git_revision" in report["provenance"]
