"""Small-vector helpers for the 30 Hz and 500 Hz paths."""

from __future__ import annotations

import math

import numpy as np


def norm(v: np.ndarray) -> float:
    """Euclidean norm of a 1-D vector: ``np.linalg.norm(v)`` to the bit (the square root of the
    dot product, as numpy computes it) without its per-call overhead."""
    return math.sqrt(float(v.dot(v)))


__all__ = ["norm"]
