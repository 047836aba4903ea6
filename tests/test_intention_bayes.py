"""Eq. 2 transition matrix and the flat Bayes filter (Eqs. 1, 3)."""

from __future__ import annotations

import numpy as np
import pytest

from hit_sim.errors import ConfigError
from hit_sim.intention import BayesFilter, PeriodicBayesTracker, transition_matrix


def test_transition_matrix_values_and_rows() -> None:
    t = transition_matrix(4, 0.7)
    assert t.shape == (4, 4)
    np.testing.assert_allclose(t.sum(axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(np.diag(t), 0.7)
    assert t[0, 1] == pytest.approx(0.1)
    np.testing.assert_array_equal(transition_matrix(1, 0.3), [[1.0]])


@pytest.mark.parametrize(("m", "alpha", "msg"), [
    (0, 0.5, r"m \(number of intentions\) must be >= 1, got 0"),
    (3, 1.5, r"alpha must be in \[0.0, 1.0\], got 1.5"),
    (3, float("nan"), "alpha must be in"),
    (2.5, 0.5, "must be an integer, got 2.5"),
])
def test_transition_matrix_rejects_bad_arguments(m: int, alpha: float, msg: str) -> None:
    with pytest.raises(ConfigError, match=msg):
        transition_matrix(m, alpha)


def forward(transition: np.ndarray, prior: np.ndarray, liks: list[np.ndarray]) -> list[np.ndarray]:
    """Hand-written HMM forward algorithm with explicit loops."""
    m = len(prior)
    belief = list(prior)
    out = []
    for lik in liks:
        pred = [sum(transition[i][j] * belief[i] for i in range(m)) for j in range(m)]
        unnorm = [pred[j] * lik[j] for j in range(m)]
        z = sum(unnorm)
        belief = [u / z for u in unnorm]
        out.append(np.array(belief))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bayes_filter_matches_forward_algorithm(seed: int) -> None:
    rng = np.random.default_rng(seed)
    m = 3 + seed
    t = rng.random((m, m)) + 0.1
    t /= t.sum(axis=1, keepdims=True)
    prior = rng.random(m) + 0.05
    prior /= prior.sum()
    liks = [rng.random(m) for _ in range(12)]
    bf = BayesFilter(t, prior)
    expected = forward(t, prior, liks)
    for lik, want in zip(liks, expected, strict=True):
        got = bf.step(lik)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)
    np.testing.assert_allclose(bf.posterior, expected[-1], atol=1e-12)


def test_log_likelihood_update_equals_linear_and_is_overflow_safe() -> None:
    t = transition_matrix(3, 0.8)
    a, b = BayesFilter(t), BayesFilter(t)
    lik = np.array([0.2, 0.5, 0.3])
    np.testing.assert_allclose(a.step(lik), b.step(log_likelihood=np.log(lik)), atol=1e-15)
    # Log-likelihoods far below exp's range still give a proper posterior.
    c = BayesFilter(transition_matrix(3, 1.0))
    post = c.step(log_likelihood=np.array([-2000.0, -2001.0, -np.inf]))
    np.testing.assert_allclose(post[:2], [1 / (1 + np.exp(-1)), np.exp(-1) / (1 + np.exp(-1))],
                               atol=1e-15)
    assert post[2] == 0.0


def test_alpha_one_over_m_forgets_everything() -> None:
    m = 4
    bf = BayesFilter(transition_matrix(m, 1.0 / m), prior=[0.7, 0.1, 0.1, 0.1])
    bf.update(np.array([0.9, 0.01, 0.05, 0.04]))
    np.testing.assert_allclose(bf.predict(), np.full(m, 1 / m), atol=1e-15)
    # So each posterior is the normalised likelihood alone.
    lik = np.array([0.1, 0.2, 0.3, 0.4])
    np.testing.assert_allclose(bf.update(lik), lik / lik.sum(), atol=1e-15)


def test_alpha_one_is_recursive_single_intention_estimation() -> None:
    rng = np.random.default_rng(5)
    prior = np.array([0.5, 0.3, 0.2])
    liks = rng.random((8, 3))
    bf = BayesFilter(transition_matrix(3, 1.0), prior)
    for lik in liks:
        post = bf.step(lik)
    want = prior * np.prod(liks, axis=0)
    np.testing.assert_allclose(post, want / want.sum(), atol=1e-12)


def test_zero_likelihood_raises_and_keeps_posterior() -> None:
    bf = BayesFilter(transition_matrix(2, 0.9), prior=[1.0, 0.0])
    before = bf.posterior
    with pytest.raises(ValueError, match="zero for every intention"):
        bf.update(np.array([0.0, 0.0]))
    with pytest.raises(ValueError, match="zero for every intention"):
        bf.update(np.array([0.0, 1.0]))  # zero where the prior has all its mass
    np.testing.assert_array_equal(bf.posterior, before)
    with pytest.raises(ValueError, match=r"likelihood must have shape \(2,\), got \(3,\)"):
        bf.update(np.ones(3))
    with pytest.raises(ValueError, match="finite and non-negative"):
        bf.update(np.array([-1.0, 1.0]))
    with pytest.raises(ValueError, match=r"^give exactly one of likelihood or log_likelihood, got both$"):
        bf.step(np.ones(2), log_likelihood=np.zeros(2))


def test_bayes_filter_rejects_bad_construction() -> None:
    with pytest.raises(ConfigError, match="rows must sum to 1"):
        BayesFilter(np.array([[0.5, 0.4], [0.5, 0.5]]))
    with pytest.raises(ConfigError, match=r"prior must have shape \(2,\), got \(3,\)"):
        BayesFilter(transition_matrix(2, 0.9), prior=[1, 1, 1])
    with pytest.raises(ConfigError, match="square"):
        BayesFilter(np.ones((2, 3)) / 3)


class _ConstModel:
    """Prediction model returning fixed log-likelihoods and recording its calls."""

    def __init__(self, ll: np.ndarray) -> None:
        self.ll = ll
        self.calls: list[tuple[np.ndarray, object]] = []

    def log_likelihood(self, history_human: np.ndarray, robot_state: object = None) -> np.ndarray:
        self.calls.append((history_human, robot_state))
        return self.ll


def test_periodic_tracker_steps_every_period() -> None:
    model = _ConstModel(np.log(np.array([0.6, 0.4])))
    tracker = PeriodicBayesTracker(model, BayesFilter(transition_matrix(2, 0.9)), period_ticks=3,
                                   history_len=4)
    for i in range(10):
        tracker.tick(np.array([i, 0.0, 0.0]), robot_state=i)
    # Steps after ticks 4, 7 and 10 (history full at tick 4).
    assert [c[1] for c in model.calls] == [3, 6, 9]
    np.testing.assert_array_equal(model.calls[-1][0][:, 0], [6, 7, 8, 9])
    ref = BayesFilter(transition_matrix(2, 0.9))
    for _ in range(3):
        ref.step(np.array([0.6, 0.4]))
    np.testing.assert_allclose(tracker.filter.posterior, ref.posterior, atol=1e-15)
