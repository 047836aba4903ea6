"""Compiled inner loops of perception (numba): the views' detection geometry, view fusion and
the Kalman filters.

A frame is a handful of 3-vectors and 3x3 blocks, run 30 times a simulated second;
numpy's per-call cost, not the arithmetic, would dominate. The kernels work in place
on the caller's arrays (``cache=True``: compiled once per installation). Division follows
numpy's rules (``error_model="numpy"``): a singular matrix gives inf/NaN, as numpy would, rather
than an exception. Each expression keeps the operand order of the readable forms
(``SkeletonDetector.detect_reference``, ``detect_keypoints_reference``, ``ConstantVelocityKF``),
so the kernels agree with them to the bit.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# Columns of the per-view parameter rows of view_geometry_into.
VIEW_LATERAL_VAR, VIEW_EXCESS_VAR, VIEW_NOISE_STD, VIEW_DEPTH_STD, VIEW_TAN_FOVX, VIEW_TAN_FOVY = range(6)
N_VIEW_PARAMS = 6


@numba.njit(cache=True, error_model="numpy")
def view_geometry_into(points: np.ndarray, present: np.ndarray, cols: np.ndarray, cam_xpos: np.ndarray,
                       cam_xmat: np.ndarray, cam_ids: np.ndarray, view: np.ndarray, noise: np.ndarray,
                       check_fov: bool, positions: np.ndarray, covariances: np.ndarray, in_fov: np.ndarray,
                       axis: np.ndarray, dist: np.ndarray) -> None:
    """Each view's detection model of each point, before occlusion and dropout.

    For view ``v`` (camera ``cam_ids[v]``, rows of ``cam_xpos`` / ``cam_xmat``) and point ``i``
    (``points`` (p, 3) [m], written to column ``cols[i]`` of the outputs): the unit viewing
    direction ``a`` and distance from the camera (``axis`` (n, k, 3), ``dist`` (n, k) [m]), the
    covariance ``c_lat^2 I + (c_dep^2 - c_lat^2) a a^T`` (``covariances`` (n, k, 3, 3)), the
    noisy position ``point + s_lat (n - (n . a) a) + s_dep m a`` with the standard normals
    ``noise[v, i]`` = (n (3), m) (``positions`` (n, k, 3)) and whether the point lies in the
    field of view (``in_fov`` (n, k); all true without ``check_fov``). ``view`` (n, 6) holds per
    view the columns ``VIEW_*``. A point not ``present`` gets NaN positions, covariance
    ``c_lat^2 I`` and no field of view. Columns not in ``cols`` are left as they are.
    """
    for v in range(cam_ids.shape[0]):
        cid = cam_ids[v]
        cx, cy, cz = cam_xpos[cid, 0], cam_xpos[cid, 1], cam_xpos[cid, 2]
        m = cam_xmat[cid]
        lat, exc = view[v, VIEW_LATERAL_VAR], view[v, VIEW_EXCESS_VAR]
        s_lat, s_dep_std = view[v, VIEW_NOISE_STD], view[v, VIEW_DEPTH_STD]
        tan_x, tan_y = view[v, VIEW_TAN_FOVX], view[v, VIEW_TAN_FOVY]
        for i in range(points.shape[0]):
            j = cols[i]
            cov = covariances[v, j]
            if not present[i]:
                positions[v, j, :] = np.nan
                cov[:, :] = 0.0
                cov[0, 0], cov[1, 1], cov[2, 2] = lat, lat, lat
                in_fov[v, j] = False
                axis[v, j, :] = 0.0
                dist[v, j] = 0.0
                continue
            px, py, pz = points[i, 0], points[i, 1], points[i, 2]
            rx, ry, rz = px - cx, py - cy, pz - cz  # camera -> point
            d = math.sqrt(rx * rx + ry * ry + rz * rz)
            norm = 1e-9 if 1e-9 > d else d  # max(d, 1e-9), NaN kept
            ax, ay, az = rx / norm, ry / norm, rz / norm  # viewing (depth) direction
            axis[v, j, 0], axis[v, j, 1], axis[v, j, 2] = ax, ay, az
            dist[v, j] = d
            cov[0, 0], cov[0, 1], cov[0, 2] = lat + exc * ax * ax, exc * ax * ay, exc * ax * az
            cov[1, 0], cov[1, 1], cov[1, 2] = exc * ay * ax, lat + exc * ay * ay, exc * ay * az
            cov[2, 0], cov[2, 1], cov[2, 2] = exc * az * ax, exc * az * ay, lat + exc * az * az
            if check_fov:
                rel0 = m[0] * rx + m[3] * ry + m[6] * rz  # the ray in the camera frame
                rel1 = m[1] * rx + m[4] * ry + m[7] * rz
                depth = -(m[2] * rx + m[5] * ry + m[8] * rz)  # MuJoCo cameras look along their -z axis
                in_fov[v, j] = depth > 0.0 and abs(rel0) <= tan_x * depth and abs(rel1) <= tan_y * depth
            else:
                in_fov[v, j] = True
            n0, n1, n2, n3 = noise[v, i, 0], noise[v, i, 1], noise[v, i, 2], noise[v, i, 3]
            along = (n0 * ax + n2 * az) + n1 * ay  # the noise's component along the ray
            s_dep = s_dep_std * n3
            positions[v, j, 0] = px + s_lat * (n0 - along * ax) + s_dep * ax
            positions[v, j, 1] = py + s_lat * (n1 - along * ay) + s_dep * ay
            positions[v, j, 2] = pz + s_lat * (n2 - along * az) + s_dep * az


@numba.njit(cache=True, error_model="numpy")
def drop_undetected(visible: np.ndarray, u_drop: np.ndarray, cols: np.ndarray, dropout: np.ndarray,
                    positions: np.ndarray, detected: np.ndarray) -> None:
    """``detected[v, cols[i]]`` = ``visible[v, cols[i]]`` and not dropped (``u_drop[v, i]`` (n, p)
    uniform draws >= ``dropout[v]``); NaN ``positions`` (n, k, 3) where not detected."""
    for v in range(visible.shape[0]):
        for i in range(cols.shape[0]):
            j = cols[i]
            hit = visible[v, j] and u_drop[v, i] >= dropout[v]
            detected[v, j] = hit
            if not hit:
                positions[v, j, :] = np.nan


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
    kf_update_work(p, v, Ppp, Ppv, Pvv, z, R, np.empty((KF_WORK, 3, 3)))


KF_WORK = 7  # 3x3 scratch blocks kf_update_work needs


@numba.njit(cache=True, error_model="numpy")
def kf_update_work(p: np.ndarray, v: np.ndarray, Ppp: np.ndarray, Ppv: np.ndarray, Pvv: np.ndarray,
                   z: np.ndarray, R: np.ndarray, work: np.ndarray) -> None:
    """:func:`kf_update` with its intermediates in ``work`` (``KF_WORK``, 3, 3), which a caller
    updating many filters allocates once."""
    S, S_inv, Kp, Kv, new_pvv, new_ppv, new_ppp = (work[0], work[1], work[2], work[3], work[4], work[5],
                                                  work[6])
    for i in range(3):
        for j in range(3):
            S[i, j] = Ppp[i, j] + R[i, j]
    inv3_into(S, S_inv)
    _mat3_into(Ppp, S_inv, False, Kp)
    _mat3_into(Ppv, S_inv, True, Kv)
    i0, i1, i2 = z[0] - p[0], z[1] - p[1], z[2] - p[2]
    for r in range(3):
        p[r] += Kp[r, 0] * i0 + Kp[r, 1] * i1 + Kp[r, 2] * i2
        v[r] += Kv[r, 0] * i0 + Kv[r, 1] * i1 + Kv[r, 2] * i2
    _mat3_into(Kv, Ppv, False, new_pvv)
    _mat3_into(Kp, Ppv, False, new_ppv)
    _mat3_into(Kp, Ppp, False, new_ppp)
    for i in range(3):  # P - K P, every product formed from the old blocks before any is written
        for j in range(3):
            new_pvv[i, j] = Pvv[i, j] - new_pvv[i, j]
            new_ppv[i, j] = Ppv[i, j] - new_ppv[i, j]
            new_ppp[i, j] = Ppp[i, j] - new_ppp[i, j]
    for i in range(3):
        for j in range(3):
            Ppp[i, j] = 0.5 * (new_ppp[i, j] + new_ppp[j, i])
            Pvv[i, j] = 0.5 * (new_pvv[i, j] + new_pvv[j, i])
            Ppv[i, j] = new_ppv[i, j]


@numba.njit(cache=True, error_model="numpy")
def _mat3_into(a: np.ndarray, b: np.ndarray, transpose_a: bool, out: np.ndarray) -> None:
    """``a @ b`` (or ``a.T @ b``) of 3x3 matrices into ``out``, without a BLAS call."""
    for i in range(3):
        for j in range(3):
            acc = 0.0
            for m in range(3):
                acc += (a[m, i] if transpose_a else a[i, m]) * b[m, j]
            out[i, j] = acc


@numba.njit(cache=True, error_model="numpy")
def kf_predict_all(p: np.ndarray, v: np.ndarray, Ppp: np.ndarray, Ppv: np.ndarray, Pvv: np.ndarray,
                   initialized: np.ndarray, dt: float, q2: float) -> None:
    """:func:`kf_predict` of each initialised filter of a stack (row ``j`` of every array)."""
    for j in range(p.shape[0]):
        if initialized[j]:
            kf_predict(p[j], v[j], Ppp[j], Ppv[j], Pvv[j], dt, q2)


@numba.njit(cache=True, error_model="numpy")
def fuse_update_all(positions: np.ndarray, covariances: np.ndarray, detected: np.ndarray, skip: int,
                    z: np.ndarray, R: np.ndarray, p: np.ndarray, v: np.ndarray, Ppp: np.ndarray, Ppv: np.ndarray,
                    Pvv: np.ndarray, initialized: np.ndarray, init_pvv: np.ndarray) -> None:
    """Per column ``j`` of the views' detections (``positions`` (n, k, 3), ``covariances``
    (n, k, 3, 3), ``detected`` (n, k)): :func:`fuse_into` into ``z[j]`` / ``R[j]`` (left as they
    are where no view detected it), and the fused measurement updates filter ``j`` of the stack,
    except filter ``skip``. A filter not yet initialised takes the measurement as its position,
    zero velocity and velocity covariance ``init_pvv``, as ``ConstantVelocityKF.update`` does."""
    work = np.empty((KF_WORK, 3, 3))
    for j in range(positions.shape[1]):
        if fuse_into(positions[:, j], covariances[:, j], detected[:, j], z[j], R[j]) and j != skip:
            if initialized[j]:
                kf_update_work(p[j], v[j], Ppp[j], Ppv[j], Pvv[j], z[j], R[j], work)
            else:
                p[j] = z[j]
                v[j] = 0.0
                Ppp[j] = R[j]
                Ppv[j] = 0.0
                Pvv[j] = init_pvv
                initialized[j] = True
