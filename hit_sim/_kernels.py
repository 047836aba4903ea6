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
