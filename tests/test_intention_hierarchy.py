"""HierarchicalTracker (Eqs. 7-11)."""

from __future__ import annotations

import numpy as np
import pytest

from hit_sim.errors import ConfigError
from hit_sim.intention import BayesFilter, HierarchicalTracker, Level, transition_matrix


def test_one_level_reduces_exactly_to_flat_filter() -> None:
    rng = np.random.default_rng(0)
    labels = ("a", "b", "c", "d")
    prior = np.array([0.1, 0.2, 0.3, 0.4])
    h = HierarchicalTracker([Level(labels, 0.85, prior=prior)])
    flat = BayesFilter(transition_matrix(4, 0.85), prior)
    for _ in range(20):
        lik = rng.random(4)
        (got,) = h.step(lik)
        np.testing.assert_array_equal(got, flat.step(lik))


def _three_levels(update_conditional: bool = True) -> list[Level]:
    # 6 bottom intentions grouped into 3 middle ones, grouped into 2 top ones.
    r0 = np.zeros((6, 3))
    r0[[0, 1], 0] = 1
    r0[[2, 3], 1] = 1
    r0[[4, 5], 2] = 1
    r1 = np.array([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    return [
        Level(tuple("abcdef"), 0.8, conditional=r0, update_conditional=update_conditional),
        Level(("x", "y", "z"), 0.9, conditional=r1, update_conditional=update_conditional),
        Level(("top0", "top1"), 0.97),
    ]


def test_three_levels_match_brute_force_joint_and_are_normalised() -> None:
    rng = np.random.default_rng(1)
    levels = _three_levels()
    h = HierarchicalTracker(levels)
    t = [transition_matrix(6, 0.8), transition_matrix(3, 0.9), transition_matrix(2, 0.97)]
    marg = [np.full(6, 1 / 6), np.full(3, 1 / 3), np.full(2, 0.5)]
    for _ in range(15):
        lik = rng.random(6) + 1e-3
        posts = h.step(lik)
        for p in posts:
            assert p.sum() == pytest.approx(1.0, abs=1e-12)
            assert np.all(p >= 0)
        # Brute force: predicted marginals, Eq. 11-style masked conditionals, joint posterior.
        pred = [m @ tt for m, tt in zip(marg, t, strict=True)]
        c0 = levels[0].conditional * pred[0][:, None]
        c0 /= c0.sum(axis=0)
        c1 = levels[1].conditional * pred[1][:, None]
        c1 /= c1.sum(axis=0)
        joint = np.einsum("a,ab,bc,c->abc", lik, c0, c1, pred[2])
        joint /= joint.sum()
        marg = [joint.sum(axis=(1, 2)), joint.sum(axis=(0, 2)), joint.sum(axis=(0, 1))]
        for got, want in zip(posts, marg, strict=True):
            np.testing.assert_allclose(got, want, atol=1e-12)


def test_eq8_as_written_uses_prior_conditional() -> None:
    levels = _three_levels(update_conditional=False)
    h = HierarchicalTracker(levels)
    lik = np.array([1.0, 0.01, 0.5, 0.5, 0.2, 0.2])
    bottom, mid, top = h.step(lik)
    # Uniform predicted marginals: prior conditionals split each group evenly.
    np.testing.assert_allclose(bottom[0], bottom[1], atol=1e-15)
    np.testing.assert_allclose(bottom[0] + bottom[1], mid[0], atol=1e-15)
    np.testing.assert_allclose(mid[0] + mid[1], top[0], atol=1e-15)


def test_conditional_override_and_validation() -> None:
    levels = [Level(("a", "b", "fr"), 0.9), Level(("ce", "co"), 0.9)]
    with pytest.raises(ValueError, match=r"level 0 has no conditional: pass conditionals=\{0: C\}"):
        HierarchicalTracker(levels).step(np.ones(3))
    h = HierarchicalTracker(levels)
    c = np.array([[0.25, 0.0], [0.75, 0.0], [0.0, 1.0]])
    bottom, top = h.step(np.array([0.1, 0.1, 0.4]), conditionals={0: c})
    # P(x|ce) = 0.1, P(x|co) = 0.4 -> top = [0.2, 0.8]; bottom by Eq. 8 (updated conditional).
    np.testing.assert_allclose(top, [0.2, 0.8], atol=1e-15)
    np.testing.assert_allclose(bottom, [0.05, 0.15, 0.8], atol=1e-15)
    with pytest.raises(ValueError, match="columns must sum to 1"):
        h.step(np.ones(3), conditionals={0: c * 2})
    # Run-time arguments of step stay plain ValueErrors, naming the value.
    with pytest.raises(ValueError, match=r"^give exactly one of likelihood or log_likelihood, got neither$") as info:
        h.step()
    assert type(info.value) is ValueError
    with pytest.raises(ValueError, match=r"^likelihood must be a finite non-negative \(3,\) array, got shape \(2,\): "
                                         r"\[1.0, 1.0\]$"):
        h.step(np.ones(2), conditionals={0: c})
    with pytest.raises(ConfigError, match="top level must have conditional=None"):
        HierarchicalTracker([Level(("a",), 0.5, conditional=np.ones((1, 1)))])
    with pytest.raises(ConfigError, match=r"levels\[0\].conditional must have shape \(3, 2\)"):
        HierarchicalTracker([Level(("a", "b", "c"), 0.9, conditional=np.ones((2, 2))),
                             Level(("x", "y"), 0.9)])
