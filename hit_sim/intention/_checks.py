"""Small validation helpers shared by the intention trackers (numpy only)."""

from __future__ import annotations

import math

import numpy as np

from hit_sim.errors import ConfigError

#: Tolerance on "sums to one" checks of user-supplied distributions (chosen: a numerical tolerance).
SUM_TOL = 1e-9


def has_nan_or_posinf(a: np.ndarray) -> bool:
    """Whether ``a`` holds NaN or +inf (-inf, an impossible outcome in the log domain, is allowed).

    Array methods, not ``np.any``/``np.isposinf``: this runs on every tracker update.
    """
    return bool((np.isnan(a) | (a == np.inf)).any())


def as_distribution(values: np.ndarray | list[float] | tuple[float, ...], name: str,
                    m: int | None = None) -> np.ndarray:
    """Return ``values`` as a normalised float (m,) probability vector.

    Raises ConfigError when the shape is wrong, an entry is negative or non-finite,
    or all entries are zero.
    """
    p = np.asarray(values, dtype=float)
    if p.ndim != 1 or (m is not None and p.shape[0] != m):
        want = f"({m},)" if m is not None else "(m,)"
        raise ConfigError(f"{name} must have shape {want}, got {p.shape}")
    if not np.all(np.isfinite(p)) or np.any(p < 0.0):
        raise ConfigError(f"{name} must be finite and non-negative, got {p.tolist()}")
    total = p.sum()
    if total <= 0.0:
        raise ConfigError(f"{name} must have a positive sum, got {p.tolist()}")
    return p / total


def check_range(value: float, name: str, lo: float, hi: float) -> float:
    """Return ``value`` as float if lo <= value <= hi, else raise ConfigError."""
    v = float(value)
    if not (lo <= v <= hi):  # also rejects NaN
        raise ConfigError(f"{name} must be in [{lo}, {hi}], got {value!r}")
    return v


def check_int(value: int, name: str, lo: int, hi: int | None = None) -> int:
    """Return ``value`` as int if it is an integer in [lo, hi], else raise ConfigError."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)):
        raise ConfigError(f"{name} must be an integer, got {value!r}")
    v = int(value)
    if v < lo or (hi is not None and v > hi):
        bound = f"[{lo}, {hi}]" if hi is not None else f">= {lo}"
        raise ConfigError(f"{name} must be {bound}, got {value!r}")
    return v


def as_points(values: np.ndarray | list, name: str, n: int | None = None) -> np.ndarray:
    """Return ``values`` as a finite float (n, 3) array of points [m]."""
    a = np.asarray(values, dtype=float)
    if a.ndim != 2 or a.shape[1] != 3 or (n is not None and a.shape[0] != n) or a.shape[0] == 0:
        want = f"({n}, 3)" if n is not None else "(k, 3) with k >= 1"
        raise ConfigError(f"{name} must have shape {want}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ConfigError(f"{name} must be finite")
    return a


def as_half_sizes(values: float | np.ndarray | list, name: str, k: int) -> np.ndarray:
    """Broadcast a scalar, (3,) or (k, 3) half size [m] to a non-negative (k, 3) array."""
    a = np.asarray(values, dtype=float)
    if a.ndim == 0 or a.shape == (3,) or a.shape == (k, 3):
        a = np.broadcast_to(a, (k, 3)).copy()
    else:
        raise ConfigError(f"{name} must be a scalar, (3,) or ({k}, 3), got shape {a.shape}")
    if not np.all(np.isfinite(a)) or np.any(a < 0.0):
        raise ConfigError(f"{name} must be finite and non-negative, got {a.tolist()}")
    return a


def as_position(value: np.ndarray | list, name: str) -> np.ndarray:
    """Return one finite (3,) position [m]; raise ValueError otherwise (runtime input)."""
    x = np.asarray(value, dtype=float)
    if x.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {x.shape}")
    if not math.isfinite(x[0] + x[1] + x[2]):  # one scalar test: runs at 30 Hz per tracker
        raise ValueError(f"{name} must be finite, got {x.tolist()}")
    return x
