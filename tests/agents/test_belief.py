"""belief.py: integrated-bin Gaussian belief, the authors' 10-point variant, QMDP."""

import math

import numpy as np
import pytest

from jaxlander.agents.belief import (
    AUTHORS_OFFSETS,
    authors_weights,
    belief_weights,
    hypothesis_states,
    integrated_weights,
    make_qmdp,
    qmdp_values,
    x_edges,
    x_radix,
)
from jaxlander.agents.discretize import SCHEMES

SCHEME = SCHEMES["5x4y"]


def _phi(z):
    return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))


def _reference(mean, sd, edges):
    """Bin probabilities by math.erf in float64."""
    cdf = [0.0] + [_phi((e - mean) / sd) for e in edges] + [1.0]
    return np.diff(cdf)


def _numeric(mean, sd, lo, hi, n=200001):
    """Trapezoid integral of the pdf over [lo, hi] (a check independent of erf)."""
    x = np.linspace(lo, hi, n)
    pdf = np.exp(-0.5 * ((x - mean) / sd) ** 2) / (sd * math.sqrt(2 * math.pi))
    return float(np.sum((pdf[1:] + pdf[:-1]) / 2 * np.diff(x)))


def test_x_edges_follow_the_truncation_rule():
    edges = x_edges(SCHEME)
    np.testing.assert_allclose(edges, [-0.1, -0.05, 0.05, 0.1], atol=1e-7)
    # bin 0 is twice as wide as the inner others; the state radix of x is 4*5^4*2*2
    assert np.diff(edges)[1] == pytest.approx(2 * np.diff(edges)[0], rel=1e-5)
    assert x_radix(SCHEME) == 4 * 5**4 * 2 * 2


@pytest.mark.parametrize(
    "mean,sd", [(0.0, 0.05), (0.07, 0.05), (-0.12, 0.1), (0.3, 0.02), (0.049, 0.01)]
)
def test_integrated_weights_sum_to_one_and_match_references(mean, sd):
    edges = x_edges(SCHEME)
    b = np.asarray(integrated_weights(np.array([mean]), sd, edges))[0]
    assert b.shape == (5,) and (b >= 0).all()
    assert b.sum() == pytest.approx(1.0, abs=1e-6)
    np.testing.assert_allclose(b, _reference(mean, sd, edges.astype(np.float64)), atol=2e-6)
    inner = [_numeric(mean, sd, lo, hi) for lo, hi in zip(edges[:-1], edges[1:])]
    np.testing.assert_allclose(b[1:-1], inner, atol=1e-5)
    # open-ended outer bins hold the tails
    assert b[0] == pytest.approx(_phi((edges[0] - mean) / sd), abs=2e-6)


def test_zero_sd_puts_all_weight_on_the_schemes_own_bin():
    edges = x_edges(SCHEME)
    xs = np.array([-0.3, -0.1, -0.0999, -0.05, 0.0, 0.0499, 0.05, 0.1, 0.5], np.float32)
    obs = np.zeros((xs.size, 8), np.float32)
    obs[:, 0] = xs
    own = [SCHEME.bins[0].py_bin(x) - SCHEME.bins[0].low for x in xs]
    for method in ("integrated", "authors"):
        b = np.asarray(belief_weights(method, xs, 0.0, edges))
        np.testing.assert_array_equal(b.argmax(axis=1), own)
        np.testing.assert_array_equal(b.max(axis=1), 1.0)


def test_authors_weights_place_ten_pdf_weighted_hypotheses():
    edges = x_edges(SCHEME)
    mean, sd = 0.02, 0.1
    b = np.asarray(authors_weights(np.array([mean]), sd, edges))[0]
    hyp = mean + AUTHORS_OFFSETS
    w = np.exp(-0.5 * (AUTHORS_OFFSETS / sd) ** 2)
    expected = np.zeros(5)
    for h, wi in zip(hyp, w):
        expected[SCHEME.bins[0].py_bin(h) - SCHEME.bins[0].low] += wi
    np.testing.assert_allclose(b, expected / expected.sum(), atol=1e-6)


def test_authors_weights_stay_finite_at_tiny_sd():
    b = np.asarray(authors_weights(np.array([0.0]), 1e-5, x_edges(SCHEME)))[0]
    assert np.isfinite(b).all() and b.sum() == pytest.approx(1.0)
    # the two hypotheses nearest the observation (offsets +-1/30) share the weight
    np.testing.assert_allclose(b, [0, 0, 1, 0, 0], atol=1e-6)


def test_hypothesis_states_replace_only_the_x_bin():
    rng = np.random.default_rng(0)
    obs = (rng.normal(size=(16, 8)) * 0.15).astype(np.float32)
    obs[:, 6:] = rng.integers(0, 2, size=(16, 2))
    s = np.asarray(hypothesis_states(SCHEME, obs))
    for row, o in zip(s, obs):
        for i, x in enumerate([-0.2, -0.07, 0.0, 0.07, 0.2]):
            o2 = o.copy()
            o2[0] = x
            assert row[i] == SCHEME.py_index(o2)
        assert SCHEME.py_index(o) in row


def test_qmdp_at_zero_sd_is_the_greedy_table():
    rng = np.random.default_rng(1)
    q = rng.normal(size=(SCHEME.n_states, 4)).astype(np.float32)
    q[rng.random(SCHEME.n_states) < 0.3] = 0.0  # unseen states: ties -> action 0
    obs = (rng.normal(size=(256, 8)) * 0.15).astype(np.float32)
    obs[:, 6:] = rng.integers(0, 2, size=(256, 2))
    greedy = q[np.asarray(SCHEME(obs))].argmax(axis=1)
    for method in ("integrated", "authors"):
        act = make_qmdp(SCHEME, method)
        np.testing.assert_array_equal(np.asarray(act(q, obs, obs[:, 0], 0.0)), greedy)
    # and as the limit sd -> 0 away from the edges (the authors' grid has no point at 0 offset)
    far = np.abs(np.abs(obs[:, 0, None]) - np.array([0.05, 0.1])).min(axis=1) > 0.01
    tiny = np.asarray(make_qmdp(SCHEME, "integrated")(q, obs, obs[:, 0], 1e-4))
    np.testing.assert_array_equal(tiny[far], greedy[far])


def test_qmdp_values_are_the_belief_weighted_sum():
    rng = np.random.default_rng(2)
    q = rng.normal(size=(SCHEME.n_states, 4)).astype(np.float32)
    obs = (rng.normal(size=(8, 8)) * 0.1).astype(np.float32)
    sd = 0.05
    v = np.asarray(qmdp_values(q, SCHEME, obs, obs[:, 0], sd))
    states = np.asarray(hypothesis_states(SCHEME, obs))
    for k in range(8):
        b = _reference(float(obs[k, 0]), sd, x_edges(SCHEME).astype(np.float64))
        np.testing.assert_allclose(v[k], b @ q[states[k]], rtol=1e-4, atol=1e-5)


def test_a_scheme_that_ignores_x_has_a_single_certain_bin():
    scheme = SCHEMES["1x1y"]
    b = np.asarray(integrated_weights(np.array([0.3, -0.2]), 0.1, x_edges(scheme)))
    np.testing.assert_array_equal(b, np.ones((2, 1)))


def test_unknown_method_names_the_choices():
    with pytest.raises(ValueError, match="integrated.*authors"):
        make_qmdp(SCHEME, "sampled")
