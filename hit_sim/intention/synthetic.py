"""Synthetic wrist trajectories for tests and benchmarks (no physics, numpy only)."""

from __future__ import annotations

import numpy as np

from hit_sim.intention._checks import check_range

#: The default scene's regions in x and y (hit_sim.config.SceneConfig), 3 cm above its 0.75 m table top, with a
#: 2 cm half height for the preparation area (chosen for the synthetic tracks; the cell's own goals sit
#: 5 cm above the table, 5 cm half high: hit_sim.world.tracker_goals).
PART_CENTERS = np.array([[x, 0.45, 0.78] for x in (-0.24, -0.08, 0.08, 0.24)])
PREP_CENTER = np.array([0.0, 0.72, 0.78])
GOAL_CENTERS = np.vstack([PART_CENTERS, PREP_CENTER])
GOAL_HALF_SIZES = np.array([[0.05, 0.05, 0.05]] * 4 + [[0.16, 0.05, 0.02]])


def min_jerk_reach(start: np.ndarray, end: np.ndarray, duration_s: float, *,
                   rate_hz: float = 30.0, lift_m: float = 0.0) -> np.ndarray:
    """Minimum-jerk straight reach (Flash & Hogan 1985) sampled at ``rate_hz``.

    ``lift_m`` adds a half-sine arc in z [m]. Returns (n + 1, 3) positions [m] including
    both ends, n = round(duration_s * rate_hz).
    """
    check_range(duration_s, "duration_s", 1e-3, 60.0)
    a, b = np.asarray(start, dtype=float), np.asarray(end, dtype=float)
    n = max(1, int(round(duration_s * rate_hz)))
    s = np.arange(n + 1) / n
    h = 10 * s**3 - 15 * s**4 + 6 * s**5
    p = a + (b - a) * h[:, None]
    p[:, 2] += lift_m * np.sin(np.pi * s)
    return p


def hold(position: np.ndarray, duration_s: float, rate_hz: float = 30.0) -> np.ndarray:
    """(round(duration_s * rate_hz), 3) copies of ``position`` [m]."""
    return np.repeat(np.asarray(position, dtype=float)[None], int(round(duration_s * rate_hz)), 0)


def ar1_noise(n: int, std_m: float, rng: np.random.Generator, corr: float = 0.7) -> np.ndarray:
    """(n, 3) stationary AR(1) noise [m] with marginal std ``std_m`` and lag-1 correlation
    ``corr`` (a stand-in for Kalman-filtered skeleton tracking error)."""
    w = rng.normal(0.0, std_m * np.sqrt(1.0 - corr**2), (n, 3))
    e = np.empty((n, 3))
    e[0] = rng.normal(0.0, std_m, 3)
    for i in range(1, n):
        e[i] = corr * e[i - 1] + w[i]
    return e
