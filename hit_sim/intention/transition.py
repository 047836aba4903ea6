"""Intention transition model, paper Eq. 2."""

from __future__ import annotations

import numpy as np

from hit_sim.intention._checks import check_int, check_range


def transition_matrix(m: int, alpha: float) -> np.ndarray:
    """Time-invariant intention transition matrix of paper Eq. 2.

    ``T[i, j] = P(g_{t+T_p} = j | g_t = i)``: ``alpha`` on the diagonal and
    ``(1 - alpha) / (m - 1)`` elsewhere, so every row sums to one. With a single
    intention (m = 1) the matrix is ``[[1.0]]`` whatever ``alpha`` is.

    Args:
        m: number of intentions, >= 1.
        alpha: probability of keeping the current intention over one filter period, in [0, 1].

    Returns:
        (m, m) row-stochastic float array.
    """
    m = check_int(m, "m (number of intentions)", 1)
    alpha = check_range(alpha, "alpha", 0.0, 1.0)
    if m == 1:
        return np.ones((1, 1))
    t = np.full((m, m), (1.0 - alpha) / (m - 1))
    np.fill_diagonal(t, alpha)
    return t
