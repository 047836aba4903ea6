"""The person's posture for a wrist position: trunk lean and two-link arm IK (docs/models.md, "The person").

Pure functions of positions [m], world frame; :class:`hit_sim.human.body.HumanBody` writes the
result into the mocap targets that drive the person's dynamic bodies.

- **Trunk.** The trunk pitches forward about the hip joint's axis (world x; the person faces -y):
  the smallest lean in ``[REST_LEAN, MAX_LEAN]`` that brings the wrist within ``REACH_SHARE`` of
  the arm's length from the shoulder (:func:`trunk_lean`, in closed form).
- **Elbow.** Given shoulder ``s``, wrist ``w`` and the segment lengths ``l1``, ``l2``, the elbows
  that join them lie on a circle about the line s-w; the swivel picks the one nearest a preferred
  direction ``p`` from the shoulder (down and out to the arm's side): ``e = s + l1 (cos a u + sin a
  n)``, with ``u`` the unit vector s->w, ``n`` the unit part of ``p`` normal to ``u``, and ``a`` the
  shoulder's angle from the law of cosines, ``cos a = (l1^2 + d^2 - l2^2) / (2 l1 d)``. A wrist
  beyond reach (``d > l1 + l2``) straightens the arm toward it (:func:`elbow_ik`).
- **Frames.** An upper arm's +x runs shoulder->elbow, its +y is the normal of the arm's plane; a
  forearm's +x runs elbow->wrist with the back of the hand (+z) as near world up as it can be.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from hit_sim.human import anthropometry as A

FloatArray = NDArray[np.float64]

_UP = np.array([0.0, 0.0, 1.0])
_FORWARD = np.array([0.0, -1.0, 0.0])  # the way the person faces (toward the robot)


def _unit(v: FloatArray) -> FloatArray:
    return v / max(float(np.linalg.norm(v)), 1e-12)


def swivel_direction(side: float) -> FloatArray:
    """The preferred elbow direction (3,) from the shoulder: down and out (``side`` -1 right, +1 left).

    The person faces world -y, so their right is world -x.
    """
    out, down = A.ELBOW_DOWN_OUT
    return _unit(np.array([side * out, 0.0, -down]))


def elbow_ik(shoulder: FloatArray, wrist: FloatArray, l1: float, l2: float,
             swivel: FloatArray) -> tuple[FloatArray, FloatArray]:
    """The elbow (3,) [m] joining ``shoulder`` and ``wrist`` with segments ``l1``, ``l2`` [m], and the
    arm plane's unit normal (3,) (``u x n``).

    The elbow nearest the direction ``swivel`` (3,) from the shoulder; the arm straight toward a
    wrist out of reach, folded toward ``swivel`` for one too close.
    """
    d_vec = wrist - shoulder
    d = float(np.linalg.norm(d_vec))
    u = d_vec / d if d > 1e-9 else -swivel
    n = swivel - float(swivel @ u) * u
    if float(np.linalg.norm(n)) < 1e-6:  # the wrist straight along the preferred direction
        n = _FORWARD - float(_FORWARD @ u) * u
    n = _unit(n)
    d_c = min(max(d, abs(l1 - l2) + 1e-9), l1 + l2)
    cos_a = min(max((l1 * l1 + d_c * d_c - l2 * l2) / (2.0 * l1 * d_c), -1.0), 1.0)
    sin_a = math.sqrt(1.0 - cos_a * cos_a)
    elbow = shoulder + l1 * (cos_a * u + sin_a * n)
    return elbow, _unit(np.cross(u, n))


def upper_arm_frame(shoulder: FloatArray, elbow: FloatArray, plane_normal: FloatArray) -> FloatArray:
    """Rotation (3, 3) (columns: axes in the world) of an upper arm: +x shoulder->elbow, +y the arm
    plane's normal."""
    x = _unit(elbow - shoulder)
    y = _unit(plane_normal - float(plane_normal @ x) * x)
    return np.column_stack([x, y, np.cross(x, y)])


def forearm_frame(elbow: FloatArray, wrist: FloatArray, plane_normal: FloatArray) -> FloatArray:
    """Rotation (3, 3) of a forearm with its hand: +x elbow->wrist, +z (the back of the hand) as near
    world up as it can be (the arm plane's normal decides for a vertical forearm)."""
    x = _unit(wrist - elbow)
    z = _UP - float(x[2]) * x
    if float(np.linalg.norm(z)) < 0.05:  # within 3 degrees of vertical
        z = np.cross(x, plane_normal)
    z = _unit(z)
    return np.column_stack([x, np.cross(z, x), z])


def trunk_lean(hip: FloatArray, wrist: FloatArray, trunk_length: float, reach: float,
               lean_min: float, lean_max: float) -> float:
    """The forward lean [rad] about the world x axis through ``hip`` (3,) [m] that brings ``wrist``
    within ``reach`` [m] of the shoulder ``hip + trunk_length (0, -sin, cos)``: the smallest in
    ``[lean_min, lean_max]`` that does, else the one that brings it nearest."""
    q = wrist - hip
    qy, qz = float(q[1]), float(q[2])
    rho = math.hypot(qy, qz)
    c = (float(q @ q) + trunk_length * trunk_length - reach * reach) / (2.0 * trunk_length)
    psi = math.atan2(qy, qz)  # q . v(lean) = rho cos(lean + psi)
    if rho * math.cos(lean_min + psi) >= c:
        return lean_min
    if rho < 1e-9 or c >= rho:
        return min(max(-psi, lean_min), lean_max)
    return min(max(-psi - math.acos(c / rho), lean_min), lean_max)


def lean_rotation(lean: float) -> FloatArray:
    """Rotation (3, 3) of the trunk leaning forward (toward world -y) by ``lean`` [rad]."""
    c, s = math.cos(lean), math.sin(lean)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def mat_to_quat(R: FloatArray) -> FloatArray:
    """Unit quaternion (4,) (w, x, y, z) of rotation ``R`` (3, 3)."""
    q = np.empty(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


def quat_of_axes(x: tuple[float, float, float], y: tuple[float, float, float],
                 z: tuple[float, float, float]) -> tuple[float, float, float, float]:
    """Unit quaternion (w, x, y, z) of the rotation whose columns are the unit axes ``x``, ``y``,
    ``z`` (Shepperd's method, in floats: what :func:`mat_to_quat` computes)."""
    m00, m10, m20 = x
    m01, m11, m21 = y
    m02, m12, m22 = z
    tr = m00 + m11 + m22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = (0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s)
    elif m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        q = ((m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s)
    elif m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        q = ((m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s)
    else:
        s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
        q = ((m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s)
    if q[0] < 0.0:
        q = (-q[0], -q[1], -q[2], -q[3])
    return q


@dataclass(frozen=True)
class PersonPose:
    """The person's posture for one wrist position, world frame (positions (3,) [m], rotations (3, 3)).

    ``segments`` holds the target pose (position, rotation) of each dynamic body in
    ``hit_sim.constants.HUMAN_SEGMENTS`` order: right forearm (at the wrist), right upper arm (at
    the shoulder), trunk (at the right hip).
    """

    lean: float  # [rad]
    right_shoulder: FloatArray
    right_elbow: FloatArray
    right_wrist: FloatArray
    segments: tuple[tuple[FloatArray, FloatArray], ...]


def left_arm_in_trunk() -> tuple[FloatArray, FloatArray, FloatArray]:
    """The resting left arm in the trunk's frame: shoulder, elbow, wrist (3,) [m] each."""
    shoulder = np.array([A.SHOULDER_WIDTH, 0.0, A.TRUNK_LENGTH])
    ab, fl = A.LEFT_ARM_ABDUCTION, A.LEFT_ELBOW_FLEXION
    upper = np.array([math.sin(ab), 0.0, -math.cos(ab)])  # down, out to the left (+x)
    elbow = shoulder + A.UPPER_ARM_LENGTH * upper
    fore = np.array([math.sin(ab) * math.cos(fl), -math.sin(fl), -math.cos(ab) * math.cos(fl)])  # and forward
    return shoulder, elbow, elbow + A.FOREARM_LENGTH * fore


@dataclass(frozen=True)
class Skeleton:
    """The person's fixed frame: the trunk's pivot beneath the rest shoulder.

    Args:
        rest_shoulder: the right shoulder (3,) [m] at the rest lean (the scene's ``human_shoulder``).
    """

    rest_shoulder: FloatArray

    @property
    def hip(self) -> FloatArray:
        """The trunk's pivot (3,) [m]: the hip joint's axis beneath the right shoulder."""
        return np.asarray(self.rest_shoulder, float) - lean_rotation(A.REST_LEAN) @ np.array([0.0, 0.0, A.TRUNK_LENGTH])

    def pose(self, wrist: FloatArray) -> PersonPose:
        """The posture with the right wrist at ``wrist`` (3,) [m] (numpy; the readable form of
        :meth:`targets`)."""
        wrist = np.asarray(wrist, float)
        l1, l2, lt = A.UPPER_ARM_LENGTH, A.FOREARM_LENGTH, A.TRUNK_LENGTH
        hip = self.hip
        lean = trunk_lean(hip, wrist, lt, A.REACH_SHARE * (l1 + l2), A.REST_LEAN, A.MAX_LEAN)
        R_t = lean_rotation(lean)
        s_r = hip + R_t @ np.array([0.0, 0.0, lt])
        e_r, n_r = elbow_ik(s_r, wrist, l1, l2, swivel_direction(-1.0))
        segments = (
            (wrist.copy(), forearm_frame(e_r, wrist, n_r)),
            (s_r, upper_arm_frame(s_r, e_r, n_r)),
            (hip, R_t),
        )
        return PersonPose(lean, s_r, e_r, wrist.copy(), segments)

    def targets(self, wrist: FloatArray) -> tuple[tuple[tuple[float, ...], tuple[float, ...]], ...]:
        """(position (3,), quaternion (4,)) of each target in ``HUMAN_SEGMENTS`` order, for the wrist at
        ``wrist`` (3,) [m]: :meth:`pose` in Python floats (it runs with every wrist pose)."""
        l1, l2, lt = A.UPPER_ARM_LENGTH, A.FOREARM_LENGTH, A.TRUNK_LENGTH
        hx, hy, hz = self._hip
        wx, wy, wz = (float(c) for c in wrist)
        # Trunk lean (trunk_lean in floats).
        qx, qy, qz = wx - hx, wy - hy, wz - hz
        rho = math.hypot(qy, qz)
        reach = self._reach
        c = (qx * qx + qy * qy + qz * qz + lt * lt - reach * reach) / (2.0 * lt)
        psi = math.atan2(qy, qz)
        lo, hi = A.REST_LEAN, A.MAX_LEAN
        if rho * math.cos(lo + psi) >= c:
            lean = lo
        elif rho < 1e-9 or c >= rho:
            lean = min(max(-psi, lo), hi)
        else:
            lean = min(max(-psi - math.acos(c / rho), lo), hi)
        cl, sl = math.cos(lean), math.sin(lean)
        sx, sy, sz = hx, hy - lt * sl, hz + lt * cl
        # Elbow (elbow_ik in floats).
        dx, dy, dz = wx - sx, wy - sy, wz - sz
        d = math.sqrt(dx * dx + dy * dy + dz * dz)
        px, py, pz = self._swivel
        if d > 1e-9:
            ux, uy, uz = dx / d, dy / d, dz / d
        else:
            ux, uy, uz = -px, -py, -pz
        pu = px * ux + py * uy + pz * uz
        nx, ny, nz = px - pu * ux, py - pu * uy, pz - pu * uz
        nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        if nn < 1e-6:
            fu = -uy
            nx, ny, nz = -fu * ux, -1.0 - fu * uy, -fu * uz
            nn = math.sqrt(nx * nx + ny * ny + nz * nz)
        nx, ny, nz = nx / nn, ny / nn, nz / nn
        d_c = min(max(d, abs(l1 - l2) + 1e-9), l1 + l2)
        cos_a = min(max((l1 * l1 + d_c * d_c - l2 * l2) / (2.0 * l1 * d_c), -1.0), 1.0)
        sin_a = math.sqrt(1.0 - cos_a * cos_a)
        a1x, a1y, a1z = cos_a * ux + sin_a * nx, cos_a * uy + sin_a * ny, cos_a * uz + sin_a * nz
        ex, ey, ez = sx + l1 * a1x, sy + l1 * a1y, sz + l1 * a1z
        bx, by, bz = uy * nz - uz * ny, uz * nx - ux * nz, ux * ny - uy * nx  # plane normal u x n
        # Upper arm frame: x = a1, y = b (normal to a1: a1 lies in the plane), z = x cross y.
        upper = quat_of_axes((a1x, a1y, a1z), (bx, by, bz),
                             (a1y * bz - a1z * by, a1z * bx - a1x * bz, a1x * by - a1y * bx))
        # Forearm frame: x = elbow -> wrist, z = up made normal to x.
        fx, fy, fz = wx - ex, wy - ey, wz - ez
        fn = math.sqrt(fx * fx + fy * fy + fz * fz)
        fx, fy, fz = fx / fn, fy / fn, fz / fn
        zx, zy, zz = -fz * fx, -fz * fy, 1.0 - fz * fz
        zn = math.sqrt(zx * zx + zy * zy + zz * zz)
        if zn < 0.05:
            zx, zy, zz = fy * bz - fz * by, fz * bx - fx * bz, fx * by - fy * bx
            zn = math.sqrt(zx * zx + zy * zy + zz * zz)
        zx, zy, zz = zx / zn, zy / zn, zz / zn
        fore = quat_of_axes((fx, fy, fz), (zy * fz - zz * fy, zz * fx - zx * fz, zx * fy - zy * fx), (zx, zy, zz))
        trunk = (math.cos(lean / 2), math.sin(lean / 2), 0.0, 0.0)
        return (((wx, wy, wz), fore), ((sx, sy, sz), upper), ((hx, hy, hz), trunk))

    def __post_init__(self) -> None:
        object.__setattr__(self, "_hip", tuple(float(c) for c in self.hip))
        object.__setattr__(self, "_reach", A.REACH_SHARE * (A.UPPER_ARM_LENGTH + A.FOREARM_LENGTH))
        object.__setattr__(self, "_swivel", tuple(float(c) for c in swivel_direction(-1.0)))


__all__ = ["PersonPose", "Skeleton", "elbow_ik", "forearm_frame", "lean_rotation", "left_arm_in_trunk",
           "mat_to_quat", "quat_of_axes", "swivel_direction", "trunk_lean", "upper_arm_frame"]
