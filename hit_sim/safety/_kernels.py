"""Compiled helpers of the trial loop (numba; ``cache=True``: compiled once per installation)."""

from __future__ import annotations

import math

import numba
import numpy as np


@numba.njit(cache=True, error_model="numpy")
def sphere_gaps_into(xpos: np.ndarray, a: np.ndarray, b: np.ndarray, radius_a: np.ndarray, radius_b: np.ndarray,
                     out: np.ndarray) -> float:
    """Every pair's bounding-sphere gap [m] (centre distance minus both radii: a lower bound on the
    pair's distance) into ``out`` (a x b, flat, row-major: pair (i, j) at ``i * len(b) + j``);
    returns the smallest (inf for no pairs).
    :func:`sphere_gaps_reference` is the same in numpy."""
    best = np.inf
    nb = b.shape[0]
    for i in range(a.shape[0]):
        ax, ay, az = xpos[a[i], 0], xpos[a[i], 1], xpos[a[i], 2]
        for j in range(nb):
            dx, dy, dz = ax - xpos[b[j], 0], ay - xpos[b[j], 1], az - xpos[b[j], 2]
            gap = math.sqrt(dx * dx + dy * dy + dz * dz) - radius_a[i] - radius_b[j]
            out[i * nb + j] = gap
            best = min(best, gap)
    return best


def sphere_gaps_reference(xpos: np.ndarray, a: np.ndarray, b: np.ndarray, radius_a: np.ndarray,
                          radius_b: np.ndarray) -> np.ndarray:
    """:func:`sphere_gaps_into`'s gaps (a x b,) written with numpy arrays (the readable form)."""
    lower = np.linalg.norm(xpos[a][:, None, :] - xpos[b][None, :, :], axis=2)
    lower -= radius_a[:, None]
    lower -= radius_b[None, :]
    return lower.ravel()


@numba.njit(cache=True, error_model="numpy")
def seen_approach(positions: np.ndarray, velocities: np.ndarray, std: np.ndarray, point: np.ndarray,
                  stale_std: float) -> tuple[float, float]:
    """Over the keypoints in view (``std`` (k,) [m] at most ``stale_std``): the largest speed [m/s]
    toward ``point`` (3,) [m] of ``velocities`` (k, 3) at ``positions`` (k, 3), and the largest std [m];
    (-inf, -inf) where none is in view. The unit direction is ``d / max(|d|, 1e-9)``,
    ``d = point - position``; the arithmetic is numpy's of :func:`hit_sim.safety.ssm.human_approach_speed`,
    operation for operation (``tests/test_ssm.py`` holds them equal to the bit)."""
    speed = -np.inf
    largest = -np.inf
    for i in range(positions.shape[0]):
        s = std[i]
        if not s <= stale_std:
            continue
        largest = max(largest, s)
        dx, dy, dz = point[0] - positions[i, 0], point[1] - positions[i, 1], point[2] - positions[i, 2]
        n = max(math.sqrt(dx * dx + dy * dy + dz * dz), 1e-9)
        speed = max(speed, velocities[i, 0] * (dx / n) + velocities[i, 1] * (dy / n) + velocities[i, 2] * (dz / n))
    return speed, largest
