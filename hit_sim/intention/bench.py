"""Timing of one low-level (MIF) and one high-level (Eq. 7 + Bayes) update."""

from __future__ import annotations

import time

import numpy as np

from hit_sim.config import HighTrackerConfig, LowTrackerConfig
from hit_sim.intention._checks import check_int
from hit_sim.intention.synthetic import (
    GOAL_CENTERS,
    GOAL_HALF_SIZES,
    PREP_CENTER,
    ar1_noise,
    min_jerk_reach,
)
from hit_sim.intention.two_level import TwoLevelTracker


def _warm_up() -> None:
    """Run each compiled kernel once, so the process's one-time numba load (a few tenths of a
    second, once per process) is not timed as an update."""
    tracker = TwoLevelTracker.from_config(LowTrackerConfig(), HighTrackerConfig(), GOAL_CENTERS,
                                          GOAL_HALF_SIZES, np.random.default_rng(0))
    for i in range(tracker.history_len + 2):
        tracker.step(PREP_CENTER + [0.01 * i, 0.0, 0.0], PREP_CENTER)


def benchmark_updates(repeats: int = 300, seed: int = 0) -> dict[str, float]:
    """Median wall time [ms] of tracker updates with the scenario's default settings, 5 goals.

    Keys: ``low_update_ms`` (one MIF call that runs a filter update), ``low_call_ms``
    (one ``update_low`` call averaged over calls, half of which only buffer at the
    default ``update_every = 2``), ``high_update_ms`` (one ``update_high``: Gaussian ILM
    over 6 goals + Eqs. 7, 11, 1, 3, 8), and ``repeats``.
    """
    repeats = check_int(repeats, "repeats", 1)
    rng = np.random.default_rng(seed)
    _warm_up()
    # The scenario's defaults (what a trial runs), not the classes' own (the authors' MIF values).
    tracker = TwoLevelTracker.from_config(LowTrackerConfig(), HighTrackerConfig(), GOAL_CENTERS,
                                          GOAL_HALF_SIZES, np.random.default_rng(seed))
    reach = min_jerk_reach(PREP_CENTER, GOAL_CENTERS[1], 0.8)
    n = 2 * repeats + tracker.history_len
    path = np.resize(reach, (n, 3)) + ar1_noise(n, 0.01, rng)
    tcp = np.array([0.4, 0.3, 0.98])
    low_update, low_call, high = [], [], []
    for i, x in enumerate(path):
        before = tracker.mif.n_updates
        t0 = time.perf_counter()
        tracker.update_low(x)
        dt = time.perf_counter() - t0
        low_call.append(dt)
        if tracker.mif.n_updates > before:
            low_update.append(dt)
        if i >= tracker.history_len:
            hist = path[i - tracker.history_len + 1:i + 1]
            t0 = time.perf_counter()
            tracker.update_high(hist, tcp)
            high.append(time.perf_counter() - t0)
    return {
        "low_update_ms": 1e3 * float(np.median(low_update)),
        "low_call_ms": 1e3 * float(np.mean(low_call)),
        "high_update_ms": 1e3 * float(np.median(high)),
        "repeats": float(repeats),
    }


if __name__ == "__main__":
    for key, value in benchmark_updates().items():
        print(f"{key}: {value:.4f}")
