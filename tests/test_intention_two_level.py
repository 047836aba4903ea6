"""GaussianILM (Eq. 12) and the two-level tracker (Eqs. 7, 8, 11)."""

from __future__ import annotations

import numpy as np
import pytest

from hit_sim.config import HighTrackerConfig, LowTrackerConfig
from hit_sim.errors import ConfigError
from hit_sim.intention import HIGH_LABELS, LOW_LABELS, GaussianILM, TwoLevelTracker
from hit_sim.intention.synthetic import (
    GOAL_CENTERS,
    GOAL_HALF_SIZES,
    PREP_CENTER,
    ar1_noise,
    hold,
    min_jerk_reach,
)

SIGMA = 0.02


def test_gilm_exact_value_on_straight_motion() -> None:
    # Wrist moving +x at 1 cm/sample; goal box at x = 1 m, FR ball far behind in -x.
    hist = np.array([[0.01 * i, 0.0, 0.0] for i in range(7)])
    model = GaussianILM(np.array([[1.0, 0.0, 0.0]]), 0.0, sigma=SIGMA, fr_radius=0.1)
    ll = model.log_likelihood(hist, np.array([-1.0, 0.0, 0.0]))
    const = -3 * 6 * np.log(SIGMA * np.sqrt(2 * np.pi))
    assert ll[0] == pytest.approx(const, abs=1e-9)  # prediction exact
    # FR predicts 1 cm/sample in -x: residual 2 cm each of 6 steps.
    assert ll[1] == pytest.approx(const - 0.5 * 6 * 0.02**2 / SIGMA**2, abs=1e-9)


def test_gilm_inside_box_predicts_rest_and_fr_ball_moves_with_tcp() -> None:
    hist = np.zeros((5, 3)) + np.array([0.0, 0.0, 0.0])
    hist[1::2, 0] = 0.004  # jitter inside the box
    model = GaussianILM(np.array([[0.0, 0.0, 0.0]]), 0.05, sigma=SIGMA, fr_radius=0.05)
    # TCP per sample (goal taken at each step's start): far, then covering the wrist.
    tcp = np.array([[0.5, 0, 0]] * 3 + [[0.0, 0.0, 0.0]] * 2)
    ll_moving = model.log_likelihood(hist, tcp)
    ll_far = model.log_likelihood(hist, np.array([0.5, 0.0, 0.0]))
    assert ll_moving[1] > ll_far[1]
    # Inside a box the mean is the last position: the residuals are the jitter itself.
    const = -3 * 4 * np.log(SIGMA * np.sqrt(2 * np.pi))
    assert ll_far[0] == pytest.approx(const - 0.5 * 4 * 0.004**2 / SIGMA**2, abs=1e-9)
    with pytest.raises(ValueError, match=r"^robot_state \(TCP position \[m\]\) is required when fr_radius is set "
                                         r"\(fr_radius=.*\), got None$"):
        model.log_likelihood(hist)
    with pytest.raises(ValueError, match=r"fewer than n_predict = 9"):
        GaussianILM(np.zeros((1, 3)), n_predict=9).log_likelihood(hist)


def test_gilm_is_finite_for_extreme_residuals() -> None:
    model = GaussianILM(GOAL_CENTERS, GOAL_HALF_SIZES, sigma=1e-4, fr_radius=0.08)
    hist = np.array([[0, 0, 0], [5.0, 5.0, 5.0], [-5.0, 0, 0]])
    ll = model.log_likelihood(hist, np.zeros(3))
    assert ll.shape == (6,) and np.all(np.isfinite(ll))


def _tracker(seed: int) -> TwoLevelTracker:
    return TwoLevelTracker.from_config(LowTrackerConfig(), HighTrackerConfig(), GOAL_CENTERS,
                                       GOAL_HALF_SIZES, np.random.default_rng(seed))


def _longest_run_s(mask: np.ndarray) -> float:
    best = cur = 0
    for m in mask:
        cur = cur + 1 if m else 0
        best = max(best, cur)
    return best / 30.0


# Robot TCP waiting beside the parts, 20 cm above the table (chosen for the test).
TCP = np.array([0.40, 0.30, 0.98])


@pytest.mark.parametrize("part", [0, 1, 2])
def test_reach_to_part_is_coexistence_and_reach_to_tcp_is_cooperation(part: int) -> None:
    for seed in range(4):
        rng = np.random.default_rng(10 * part + seed)
        to_part = np.vstack([hold(PREP_CENTER, 0.8),
                             min_jerk_reach(PREP_CENTER, GOAL_CENTERS[part], 0.8, lift_m=0.06),
                             hold(GOAL_CENTERS[part], 2.0)])
        to_tcp = np.vstack([hold(PREP_CENTER, 0.8),
                            min_jerk_reach(PREP_CENTER, TCP + [0.0, 0.04, 0.0], 0.8),
                            hold(TCP + [0.0, 0.04, 0.0], 2.0)])
        for path, want in ((to_part, 0), (to_tcp, 1)):
            path = path + ar1_noise(len(path), 0.01, rng)
            tr = _tracker(seed)
            high, low = [], []
            for x in path:
                low.append(tr.step(x, TCP))
                high.append(tr.high_posterior)
            high, low = np.array(high), np.array(low)
            assert high[-1, want] > 0.9, (seed, want, high[-1])
            coop_held = _longest_run_s(high[:, 1] > 0.9)  # the switch rule: > 0.9 for 0.5 s
            if want == 0:
                assert coop_held < 0.5, (seed, coop_held)
                assert np.argmax(low[-1]) == part and low[-1, part] > 0.8
            else:
                assert coop_held >= 0.5, (seed, coop_held)
                assert LOW_LABELS[int(np.argmax(low[-1]))] == "failure_recovery"
            np.testing.assert_allclose(low.sum(axis=1), 1.0, atol=1e-12)


def test_eq8_and_eq11_combination() -> None:
    tr = _tracker(0)
    rng = np.random.default_rng(1)
    path = PREP_CENTER + ar1_noise(40, 0.01, rng)
    hist = np.empty((0, 3))
    for x in path:
        tr.update_low(x)
        hist = np.vstack([hist, x])[-21:]
    high = tr.update_high(hist, TCP)
    mif = tr.mif_probabilities
    low = tr.low_posterior
    np.testing.assert_allclose(low[:5], mif / mif.sum() * high[0], atol=1e-15)
    assert low[5] == pytest.approx(high[1], abs=1e-15)
    c = tr.conditional()
    np.testing.assert_array_equal(c[5], [0.0, 1.0])
    np.testing.assert_array_equal(c[:5, 1], 0.0)
    assert LOW_LABELS == ("part_1", "part_2", "part_3", "part_4", "prep_area", "failure_recovery")
    assert HIGH_LABELS == ("coexistence", "cooperation")


def test_two_level_determinism_and_reset() -> None:
    rng = np.random.default_rng(4)
    path = np.vstack([hold(PREP_CENTER, 0.5), min_jerk_reach(PREP_CENTER, GOAL_CENTERS[3], 0.8)])
    path = path + ar1_noise(len(path), 0.01, rng)

    def run(tr: TwoLevelTracker) -> np.ndarray:
        return np.array([tr.step(x, TCP) for x in path])

    a, b, c = run(_tracker(5)), run(_tracker(5)), run(_tracker(6))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)
    tr = _tracker(5)
    run(tr)
    tr.reset()
    np.testing.assert_array_equal(tr.high_posterior, [0.5, 0.5])
    np.testing.assert_allclose(tr.low_posterior, [0.1] * 5 + [0.5])


def test_two_level_validation() -> None:
    with pytest.raises(ConfigError, match=r"goal_centers must have shape \(5, 3\)"):
        TwoLevelTracker(GOAL_CENTERS[:4])
    with pytest.raises(ConfigError, match=r"alpha_high must be in \[0.0, 1.0\], got 2.0"):
        TwoLevelTracker(GOAL_CENTERS, high=HighTrackerConfig(alpha_high=2.0))
    with pytest.raises(ConfigError, match="needs tracking.low.kind = 'mif' or its class, got 'lstm'"):
        TwoLevelTracker.from_config(LowTrackerConfig(kind="lstm"), HighTrackerConfig(),
                                    GOAL_CENTERS, None, None)
    tr = TwoLevelTracker.from_config(LowTrackerConfig(window=10), HighTrackerConfig(rate_hz=10.0),
                                     GOAL_CENTERS, None, None)
    assert tr.period_ticks == 3 and tr.mif.window == 10


@pytest.mark.parametrize("nearest", [True, False])
def test_gilm_kernel_agrees_with_its_numpy_twin(nearest: bool) -> None:
    from hit_sim.intention._kernels import gilm_sq_errors
    from hit_sim.intention.gilm import gilm_sq_errors_reference

    rng = np.random.default_rng(3)
    lo = GOAL_CENTERS - GOAL_HALF_SIZES
    hi = GOAL_CENTERS + GOAL_HALF_SIZES
    for trial in range(200):
        t = int(rng.integers(2, 25))
        n = int(rng.integers(1, t))
        hist = GOAL_CENTERS[rng.integers(len(GOAL_CENTERS))] + np.cumsum(rng.normal(0, 0.02, (t, 3)), axis=0)
        if trial % 5 == 0:
            hist[:] = hist[0]  # at rest: zero steps and, inside a box, zero distances
        near = hist + rng.normal(0.0, 0.05, (t, 3))
        tcp = (np.zeros((0, 3)), near, hist.copy())[trial % 3]  # no FR goal, FR nearby, FR on the hand
        fr = float(rng.uniform(0.02, 0.2))
        min_step = float(rng.choice([0.0, 0.01]))
        out = np.empty(len(GOAL_CENTERS) + (len(tcp) > 0))
        gilm_sq_errors(hist, lo, hi, GOAL_CENTERS, nearest, tcp, fr, n, min_step, out)
        ref = gilm_sq_errors_reference(hist, lo, hi, GOAL_CENTERS, nearest, tcp, fr, n, min_step)
        np.testing.assert_allclose(out, ref, rtol=1e-12, atol=1e-18)
