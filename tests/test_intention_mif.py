"""MutableIntentionFilter: mutation statistics, convergence, switching, determinism."""

from __future__ import annotations

import numpy as np
import pytest

from hit_sim.errors import ConfigError
from hit_sim.intention import MutableIntentionFilter, transition_matrix
from hit_sim.intention.synthetic import (
    GOAL_CENTERS,
    GOAL_HALF_SIZES,
    PREP_CENTER,
    ar1_noise,
    hold,
    min_jerk_reach,
)

RATE = 30.0
PREP = 4
NOISE_M = 0.01  # tracked wrist noise ~1 cm (Kalman-filtered detections)


def _run(path: np.ndarray, seed: int, **params: object) -> np.ndarray:
    f = MutableIntentionFilter(GOAL_CENTERS, GOAL_HALF_SIZES, rng=np.random.default_rng(seed),
                               **params)
    return np.array([f.update(x) for x in path])


def _reach_path(start: np.ndarray, goal: np.ndarray, rng: np.random.Generator,
                duration_s: float = 0.8, hold_s: float = 1.5) -> tuple[np.ndarray, int]:
    """Rest 0.8 s at start, min-jerk reach with a 6 cm lift, rest at goal; + 1 cm AR noise.

    Returns the path and the index of the first moving sample.
    """
    rest = hold(start, 0.8)
    path = np.vstack([rest, min_jerk_reach(start, goal, duration_s, lift_m=0.06)[1:],
                      hold(goal, hold_s)])
    return path + ar1_noise(len(path), NOISE_M, rng), len(rest)


def test_mutation_matches_eq2_with_alpha_one_minus_p() -> None:
    k, p, per = 5, 0.3, 20000
    f = MutableIntentionFilter(GOAL_CENTERS, 0.05, rng=np.random.default_rng(0),
                               mutation_prob=p)
    before = np.repeat(np.arange(k), per)
    after = f.mutate(before)
    freq = np.zeros((k, k))
    np.add.at(freq, (before, after), 1.0)
    freq /= per
    want = transition_matrix(k, 1.0 - p)
    tol = 5 * np.sqrt(want * (1 - want) / per) + 1e-12  # 5 sigma per entry
    assert np.all(np.abs(freq - want) <= tol), (freq, want)
    # p = 0: nothing moves; k = 1: nothing to move to.
    f0 = MutableIntentionFilter(GOAL_CENTERS, 0.05, mutation_prob=0.0)
    np.testing.assert_array_equal(f0.mutate(before), before)


N_SEEDS = 20


@pytest.mark.parametrize("target", range(5))
def test_converges_to_reached_region(target: int) -> None:
    """0.8 s reaches toward each region, 20 seeded trials (the filter is stochastic).

    At least 90 % converge (P > 0.8 over the last 0.5 s of the dwell) and do not converge
    prematurely to a region that is neither start nor target; P > 0.8 is first reached
    after a median < 1.0 s and a 90th percentile < 1.3 s from the motion start.
    """
    start = PREP_CENTER if target != PREP else GOAL_CENTERS[1]
    start_idx = PREP if target != PREP else 1
    others = [j for j in range(5) if j not in (target, start_idx)]
    converged, clean, firsts = 0, 0, []
    for seed in range(N_SEEDS):
        rng = np.random.default_rng(100 * target + seed)
        path, t0 = _reach_path(start, GOAL_CENTERS[target], rng)
        probs = _run(path, seed)
        converged += bool(np.all(probs[-15:, target] > 0.8))
        clean += bool(probs[:, others].max() < 0.8)
        above = probs[t0:, target] > 0.8
        firsts.append(np.argmax(above) / RATE if above.any() else np.inf)
    assert converged >= 0.9 * N_SEEDS, converged
    assert clean >= 0.9 * N_SEEDS, clean
    assert np.median(firsts) < 1.0 and np.percentile(firsts, 90) < 1.3, firsts


def test_uniform_until_window_is_full_then_updates_every_two_samples() -> None:
    f = MutableIntentionFilter(GOAL_CENTERS, GOAL_HALF_SIZES, rng=np.random.default_rng(1))
    x = PREP_CENTER + np.zeros(3)
    for _ in range(20):  # window T_f = 20 needs 21 samples (start point + 20 compared)
        np.testing.assert_array_equal(f.update(x), np.full(5, 0.2))
    assert f.n_updates == 0
    for _ in range(5):
        f.update(x)
    assert f.n_updates == 3  # samples 21, 23, 25
    f.reset()
    assert f.n_updates == 0
    np.testing.assert_array_equal(f.probabilities, np.full(5, 0.2))


@pytest.mark.parametrize(("a", "b", "median_s", "p90_s"), [
    (0, PREP, 1.0, 1.4), (2, PREP, 1.0, 1.4), (PREP, 1, 1.0, 1.4), (PREP, 3, 1.0, 1.4),
    (0, 2, 1.5, 2.0), (3, 1, 1.5, 2.0), (1, 2, 1.5, 2.0),  # part to part, 16-32 cm apart
])
def test_switches_after_intention_change(a: int, b: int, median_s: float, p90_s: float) -> None:
    """After a 1.5 s dwell at A, a 0.7 s reach to B: delay until P(B) > 0.8, from its start.

    Bounds (20 seeded trials): part <-> prep median < 1.0 s, 90 % < 1.4 s; part -> part
    median < 1.5 s, 90 % < 2.0 s (the window T_f = 0.67 s must fill with the new motion and
    B's particles come from mutation). At least 90 % end with P(B) > 0.8.
    """
    delays, settled = [], 0
    for seed in range(N_SEEDS):
        rng = np.random.default_rng(1000 * a + 10 * b + seed)
        first_start = PREP_CENTER if a != PREP else GOAL_CENTERS[0]
        p1, _ = _reach_path(first_start, GOAL_CENTERS[a], rng, hold_s=1.5)
        p2 = np.vstack([min_jerk_reach(GOAL_CENTERS[a], GOAL_CENTERS[b], 0.7, lift_m=0.06)[1:],
                        hold(GOAL_CENTERS[b], 2.0)])
        p2 = p2 + ar1_noise(len(p2), NOISE_M, rng)
        probs = _run(np.vstack([p1, p2]), seed)
        t0 = len(p1)
        above = probs[t0:, b] > 0.8
        delays.append(np.argmax(above) / RATE if above.any() else np.inf)
        settled += bool(np.all(probs[-15:, b] > 0.8))
    assert np.median(delays) < median_s and np.percentile(delays, 90) < p90_s, delays
    assert settled >= 0.9 * N_SEEDS, settled


def test_same_seed_same_numbers_different_seed_differs() -> None:
    rng = np.random.default_rng(7)
    path, _ = _reach_path(PREP_CENTER, GOAL_CENTERS[2], rng)
    a, b, c = _run(path, 3), _run(path, 3), _run(path, 4)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_share_estimate_is_particle_share() -> None:
    f = MutableIntentionFilter(GOAL_CENTERS, GOAL_HALF_SIZES, rng=np.random.default_rng(2),
                               estimate="share")
    rng = np.random.default_rng(3)
    path, _ = _reach_path(PREP_CENTER, GOAL_CENTERS[0], rng)
    for x in path:
        p = f.update(x)
    counts = np.bincount(f.particle_intentions, minlength=5) / f.n_particles
    np.testing.assert_array_equal(p, counts)
    assert p[0] > 0.8


@pytest.mark.parametrize(("kwargs", "msg"), [
    ({"mutation_prob": 1.5}, r"mutation_prob must be in \[0.0, 1.0\], got 1.5"),
    ({"particles_per_intention": 0}, "particles_per_intention must be >= 1, got 0"),
    ({"window": 1.5}, "window must be an integer, got 1.5"),
    ({"update_every": 0}, "update_every must be >= 1, got 0"),
    ({"tau": -1.0}, "tau must be in"),
    ({"estimate": "mean"}, r"estimate must be one of \('weights', 'share'\), got 'mean'"),
    ({"rng": 3}, "rng must be a numpy.random.Generator, got int"),
])
def test_rejects_bad_parameters(kwargs: dict, msg: str) -> None:
    with pytest.raises(ConfigError, match=msg):
        MutableIntentionFilter(GOAL_CENTERS, 0.05, **kwargs)


def test_rejects_bad_goals_and_positions() -> None:
    with pytest.raises(ConfigError, match=r"goal_centers must have shape \(k, 3\)"):
        MutableIntentionFilter(np.zeros((3, 2)))
    with pytest.raises(ConfigError, match=r"goal_half_sizes must be a scalar, \(3,\) or \(5, 3\)"):
        MutableIntentionFilter(GOAL_CENTERS, np.ones((2, 3)))
    with pytest.raises(ValueError, match="position must be finite"):
        MutableIntentionFilter(GOAL_CENTERS).update(np.array([0.0, np.nan, 0.0]))


def test_one_update_matches_the_ilm_written_out() -> None:
    """The compiled update against the algorithm written out in numpy, on hand-picked draws:
    particles' goals, step counts, AOE weights, probabilities and the resampled intentions."""
    from hit_sim.intention._kernels import mif_step

    boxes = np.array([[0.5, 0.0, 0.0, 0.1, 0.1, 0.0],  # low corner (3), extent (3)
                      [-0.5, 0.2, 0.0, 0.0, 0.1, 0.1]])
    buf = np.array([[0.0, 0.0, 0.0], [0.02, 0.0, 0.0], [0.04, 0.01, 0.0], [0.06, 0.01, 0.0]])
    intent = np.array([0, 0, 1, 1])
    u = np.array([[0.9, 0.5, 0.5, 0.5, 0.1, 0.05],
                  [0.01, 0.2, 0.7, 0.1, 0.9, 0.95],  # 0.01 < p: switches to intention 1
                  [0.9, 0.0, 1.0, 0.3, 0.5, 0.5],
                  [0.9, 0.8, 0.2, 0.6, 0.3, 0.3]])
    p, tau = 0.05, 40.0
    new_intent, prob = np.empty(4, dtype=np.int64), np.empty(2)
    mif_step(buf, intent, u, boxes, p, tau, 2, 8, 1e-9, True, new_intent, prob)

    mutated = np.array([0, 1, 1, 1])
    window = 3
    v_mean = np.mean(np.linalg.norm(np.diff(buf, axis=0), axis=1))
    aoe = []
    for n, g in enumerate(mutated):
        goal = boxes[g, :3] + boxes[g, 3:] * u[n, 1:4]
        steps = np.floor(np.linalg.norm(goal - buf[0]) / v_mean) + 2 + np.floor(u[n, 4] * 8)
        pred = [buf[0] + min(k / steps, 1.0) * (goal - buf[0]) for k in range(1, window + 1)]
        aoe.append(np.mean(np.linalg.norm(np.array(pred) - buf[1:], axis=1)))
    w = np.exp(-tau * np.array(aoe))
    w /= w.sum()
    np.testing.assert_allclose(prob, [w[0], w[1:].sum()], rtol=1e-12)
    expected = mutated[np.searchsorted(np.cumsum(w), u[:, 5] * (1 - 1e-12))]
    np.testing.assert_array_equal(new_intent, expected)


def test_mutate_checks_its_inputs() -> None:
    f = MutableIntentionFilter(GOAL_CENTERS, GOAL_HALF_SIZES, rng=np.random.default_rng(0),
                               mutation_prob=0.5)
    with pytest.raises(ValueError, match=r"u must have the shape of intentions \(10,\), got \(2,\)"):
        f.mutate(np.zeros(10, dtype=int), np.array([0.1, 0.2]))
    with pytest.raises(ValueError, match="intentions must be a 1-D integer array"):
        f.mutate(np.zeros((2, 5), dtype=int))
    with pytest.raises(ValueError, match="intentions must be a 1-D integer array"):
        f.mutate(np.zeros(4))
