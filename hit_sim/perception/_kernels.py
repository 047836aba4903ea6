"""Compiled inner loops of the wrist track (numba): view fusion and the Kalman filter.

A frame is a handful of 3-vectors and 3x3 blocks, run 30 times a simulated second;
numpy's per-call cost, not the arithmetic, would dominate. The kernels work in place
on the caller's arrays (``cache=True``: compiled once per installation). Division follows
numpy's rules (``error_model="numpy"``): a singular matrix gives inf/NaN, as numpy would, rather
than an exception.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, error_model="numpy")
def inv3_into(a: np.ndarray, out: np.ndarray) -> None:
    """Inverse of a 3x3 matrix by the adjugate, into ``out``."""
    c00 = a[1, 1] * a[2, 2] - a[1, 2] * a[2, 1]
    c01 = a[1, 2] * a[2, 0] - a[1, 0] * a[2, 2]
    c02 = a[1, 0] * a[2, 1] - a[1, 1] * a[2, 0]
    inv_det = 1.0 / (a[0, 0] * c00 + a[0, 1] * c01 + a[0, 2] * c02)
    out[0, 0] = c00 * inv_det
    out[1, 0] = c01 * inv_det
    out[2, 0] = c02 * inv_det
    out[0, 1] = (a[0, 2] * a[2, 1] - a[0, 1] * a[2, 2]) * inv_det
    out[1, 1] = (a[0, 0] * a[2, 2] - a[0, 2] * a[2, 0]) * inv_det
    out[2, 1] = (a[0, 1] * a[2, 0] - a[0, 0] * a[2, 1]) * inv_det
    out[0, 2] = (a[0, 1] * a[1, 2] - a[0, 2] * a[1, 1]) * inv_det
    out[1, 2] = (a[0, 2] * a[1, 0] - a[0, 0] * a[1, 2]) * inv_det
    out[2, 2] = (a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]) * inv_det


@numba.njit(cache=True, error_model="numpy")
def fuse_into(positions: np.ndarray, covariances: np.ndarray, use: np.ndarray, z: np.ndarray,
              R: np.ndarray) -> int:
    """Inverse-covariance fusion of the rows of ``positions`` (n, 3) / ``covariances``
    (n, 3, 3) where ``use`` (n,) is true: ``R = (sum R_i^-1)^-1``, ``z = R sum R_i^-1 z_i``
    (symmetrised). Returns the number of rows fused; one row is copied as it is."""
    count = 0
    last = 0
    for i in range(positions.shape[0]):
        if use[i]:
            count += 1
            last = i
    if count == 1:
        z[:] = positions[last]
        R[:, :] = covariances[last]
        return 1
    if count == 0:
        return 0
    info = np.zeros((3, 3))
    weighted = np.zeros(3)
    inv = np.empty((3, 3))
    for i in range(positions.shape[0]):
        if use[i]:
            inv3_into(covariances[i], inv)
            for r in range(3):
                for c in range(3):
                    info[r, c] += inv[r, c]
                    weighted[r] += inv[r, c] * positions[i, c]
    inv3_into(info, inv)
    for r in range(3):
        z[r] = inv[r, 0] * weighted[0] + inv[r, 1] * weighted[1] + inv[r, 2] * weighted[2]
        for c in range(3):
            R[r, c] = 0.5 * (inv[r, c] + inv[c, r])
    return count


@numba.njit(cache=True, error_model="numpy")
def kf_predict(p: np.ndarray, v: np.ndarray, Ppp: np.ndarray, Ppv: np.ndarray, Pvv: np.ndarray,
               dt: float, q2: float) -> None:
    """Constant-velocity prediction over ``dt`` with white acceleration of variance ``q2``:
    ``x' = F x``, ``P' = F P F^T + Q`` on the three 3x3 covariance blocks (see ``kalman.py``)."""
    qpp, qpv, qvv = q2 * dt**4 / 4.0, q2 * dt**3 / 2.0, q2 * dt * dt
    for i in range(3):
        p[i] += dt * v[i]
    for i in range(3):  # Ppp first: it reads Ppv before Ppv's own update
        for j in range(3):
            Ppp[i, j] += dt * (Ppv[i, j] + Ppv[j, i]) + (dt * dt) * Pvv[i, j]
        Ppp[i, i] += qpp
    for i in range(3):
        for j in range(3):
            Ppv[i, j] += dt * Pvv[i, j]
        Ppv[i, i] += qpv
        Pvv[i, i] += qvv


@numba.njit(cache=True, error_model="numpy")
def kf_update(p: np.ndarray, v: np.ndarray, Ppp: np.ndarray, Ppv: np.ndarray, Pvv: np.ndarray,
              z: np.ndarray, R: np.ndarray) -> None:
    """Position update with measurement ``z`` (3,) of covariance ``R`` (3, 3), ``H = [I 0]``:
    gains ``Kp = Ppp S^-1``, ``Kv = Ppv^T S^-1``, ``S = Ppp + R``; ``P' = (I - K H) P`` blockwise,
    diagonal blocks symmetrised."""
    S = Ppp + R
    S_inv = np.empty((3, 3))
    inv3_into(S, S_inv)
    Kp = _mat3(Ppp, S_inv, False)
    Kv = _mat3(Ppv, S_inv, True)
    i0, i1, i2 = z[0] - p[0], z[1] - p[1], z[2] - p[2]
    for r in range(3):
        p[r] += Kp[r, 0] * i0 + Kp[r, 1] * i1 + Kp[r, 2] * i2
        v[r] += Kv[r, 0] * i0 + Kv[r, 1] * i1 + Kv[r, 2] * i2
    new_pvv = Pvv - _mat3(Kv, Ppv, False)
    new_ppv = Ppv - _mat3(Kp, Ppv, False)
    new_ppp = Ppp - _mat3(Kp, Ppp, False)
    for i in range(3):
        for j in range(3):
            Ppp[i, j] = 0.5 * (new_ppp[i, j] + new_ppp[j, i])
            Pvv[i, j] = 0.5 * (new_pvv[i, j] + new_pvv[j, i])
            Ppv[i, j] = new_ppv[i, j]


@numba.njit(cache=True, error_model="numpy")
def _mat3(a: np.ndarray, b: np.ndarray, transpose_a: bool) -> np.ndarray:
    """``a @ b`` (or ``a.T @ b``) of 3x3 matrices, without a BLAS call."""
    out = np.empty((3, 3))
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc += (a[m, i] if transpose_a else a[i, m]) * b[m, j]
            out[i, j] = acc
    return out
