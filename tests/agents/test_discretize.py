"""Discretisation schemes vs a plain-Python reference of the paper's int-truncation formulas."""

import numpy as np
import pytest

from jaxlander.agents.discretize import SCHEMES, VARIABLES, Bins, get_scheme, scheme_from_dict


def clip(v, lo, hi):
    return min(hi, max(lo, v))


def ref_5x4y(o):
    """NOTES.md, written out by hand: x clip(int(x/0.05),-2,2); y clip(int(y/0.1),-1,2); the four
    velocities/angles clip(int(v/0.1),-2,2); legs 0/1. x most significant."""
    digits = [
        (clip(int(float(o[0]) / 0.05), -2, 2) + 2, 5),
        (clip(int(float(o[1]) / 0.1), -1, 2) + 1, 4),
    ]
    digits += [(clip(int(float(v) / 0.1), -2, 2) + 2, 5) for v in o[2:6]]
    digits += [(int(o[6]), 2), (int(o[7]), 2)]
    idx = 0
    for d, size in digits:
        idx = idx * size + d
    return idx


def ref_naive(o):
    digits = [clip(int((float(v) + 0.15) / 0.3), -4, 5) + 4 for v in o[:2]]
    digits += [clip(int((float(v) + 0.1) / 0.2), -4, 5) + 4 for v in o[2:6]]
    idx = 0
    for d in digits:
        idx = idx * 10 + d
    return (idx * 2 + int(o[6])) * 2 + int(o[7])


def observations(n=4000, seed=0):
    rng = np.random.default_rng(seed)
    obs = rng.normal(0, 0.3, size=(n, 8)).astype(np.float32)
    obs[: n // 4] *= 10  # far out of range
    obs[:, 6:] = rng.integers(0, 2, size=(n, 2))
    # exact multiples of every step used, their float32 neighbours, negatives and zero
    steps = np.array([0.05, 0.1, 0.2, 0.3], np.float32)
    k = np.arange(-12, 13, dtype=np.float32)
    mult = (k[:, None] * steps[None, :]).ravel()
    mult = np.concatenate([mult, mult - 0.15, mult - 0.1, [0.0, -0.0]]).astype(np.float32)
    mult = np.concatenate(
        [mult, np.nextafter(mult, np.float32(np.inf)), np.nextafter(mult, np.float32(-np.inf))]
    )
    edge = np.tile(obs[:1], (mult.size, 1))
    rows = []
    for col in range(6):
        e = edge.copy()
        e[:, col] = mult
        rows.append(e)
    return np.concatenate([obs, *rows]).astype(np.float32)


@pytest.mark.parametrize("name,ref", [("5x4y", ref_5x4y), ("naive", ref_naive)])
def test_scheme_matches_hand_written_reference(name, ref):
    obs = observations()
    got = np.asarray(SCHEMES[name](obs))
    want = np.array([ref(o) for o in obs])
    bad = np.flatnonzero(got != want)
    assert bad.size == 0, (
        f"{name}: {bad.size} mismatches, e.g. obs {obs[bad[0]]} "
        f"got {got[bad[0]]} want {want[bad[0]]}"
    )


@pytest.mark.parametrize("name", sorted(SCHEMES))
def test_every_scheme_matches_its_python_formula(name):
    scheme = SCHEMES[name]
    obs = observations(1500, seed=1)
    got = np.asarray(scheme(obs))
    assert got.dtype == np.int32 and got.shape == (len(obs),)
    assert ((0 <= got) & (got < scheme.n_states)).all()
    np.testing.assert_array_equal(got, [scheme.py_index(o) for o in obs])


def test_sizes_and_bin_zero_twice_as_wide():
    assert {n: s.n_states for n, s in SCHEMES.items()} == {
        "5x4y": 50_000,
        "7x5y": 87_500,
        "3x3y": 22_500,
        "1x1y": 2_500,
        "naive": 4_000_000,
    }
    x = SCHEMES["5x4y"].bins[0]
    assert [x.py_bin(v) for v in (-0.0499, 0.0, 0.0499, 0.05, -0.05, 1.0, -1.0)] == [
        0,
        0,
        0,
        1,
        -1,
        2,
        -2,
    ]
    one = SCHEMES["1x1y"]
    obs = observations(200)
    moved = obs.copy()
    moved[:, :2] += 0.7
    np.testing.assert_array_equal(np.asarray(one(obs)), np.asarray(one(moved)))  # x, y ignored


def test_scheme_from_dict():
    s = scheme_from_dict({"name": "fine-y", "base": "5x4y", "y": {"step": 0.05, "high": 4}})
    assert s.name == "fine-y" and s.bins[1] == Bins(step=0.05, low=-1, high=4)
    assert s.bins[0] == SCHEMES["5x4y"].bins[0] and s.n_states == 50_000 // 4 * 6
    r = scheme_from_dict({"name": "coarse", "rest": {"step": 0.2}})
    assert all(b.step == 0.2 for b in r.bins[2:6])
    obs = observations(500)
    np.testing.assert_array_equal(np.asarray(s(obs)), [s.py_index(o) for o in obs])
    assert get_scheme({"name": "x", "base": "3x3y"}).shape == SCHEMES["3x3y"].shape


@pytest.mark.parametrize(
    "spec,match",
    [
        ({"name": "a", "z": {"step": 1.0}}, "unknown variable 'z'"),
        ({"name": "a", "x": {"width": 1.0}}, "variable 'x' must be a table"),
        ({"name": "a", "base": "9x9y"}, "unknown base scheme '9x9y'"),
        ({"x": {"step": 1.0}}, "needs a 'name'"),
        ({"name": "a", "x": {"step": 0.0}}, "Bins.step must be a finite number > 0"),
        ({"name": "a", "x": {"low": 3, "high": 1}}, "Bins.low must be <= Bins.high"),
    ],
)
def test_bad_scheme_specs(spec, match):
    with pytest.raises(ValueError, match=match):
        scheme_from_dict(spec)


def test_unknown_scheme_name():
    with pytest.raises(ValueError, match="unknown discretisation scheme 'bogus'; known: 5x4y"):
        get_scheme("bogus")
    assert len(VARIABLES) == 8
