"""Simulated skeleton detection of the right wrist from the ``top`` and ``side`` cameras.

The real system runs OpenPose on two RealSense RGB-D views (paper §IV-B). Here
each view, at each frame:

1. sees the wrist if it lies inside the camera's field of view and the ray
   from the camera to the wrist hits nothing closer than the wrist
   (``mujoco.mj_ray``; the human's own geoms and the wrist body are ignored,
   and a hit within ``occlusion_margin_m`` of the wrist, e.g. a part held in
   the hand, does not count);
2. misses the frame anyway with the view's dropout probability;
3. otherwise reports the true wrist plus Gaussian noise that is larger along
   the viewing ray (depth) than across it: lateral std ``noise_std``, depth
   std ``depth_ratio * noise_std``. The depth ratio of 2 is chosen: RGB-D
   depth error dominates the lateral keypoint error at arm's length.

The same random numbers are drawn every frame whatever is visible, so one
seed gives the same noise sequence whether or not the robot happens to block
a view. Views are fused by inverse-covariance weighting.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from hit_sim.config import PerceptionConfig
from hit_sim.constants import CAMERAS, HUMAN_ARM_BODY, HUMAN_GEOMS
from hit_sim.errors import ConfigError, ModelError
from hit_sim.perception._kernels import fuse_into

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

DEFAULT_DEPTH_RATIO = 2.0  # depth std / lateral std (chosen)
DEFAULT_OCCLUSION_MARGIN = 0.03  # [m] hits this close to the wrist do not occlude it (chosen)
DEFAULT_ASPECT = 4.0 / 3.0  # image width / height for the field-of-view test (chosen, RealSense 640x480)
_MAX_RAY_HOPS = 8  # rays pass through at most this many ignored geoms
_DEFAULTS = PerceptionConfig()  # the scenario's defaults are the detector's


@dataclass(frozen=True)
class ViewDetections:
    """One frame of detections, one row per camera view.

    Attributes:
        cameras: view names, in row order.
        positions: (n_views, 3) detected wrist [m], NaN where not detected.
        covariances: (n_views, 3, 3) measurement covariance [m^2] of each view's detection model.
        visible: (n_views,) line of sight clear and wrist in the field of view.
        detected: (n_views,) visible and not dropped: the rows to use.
    """

    cameras: tuple[str, ...]
    positions: FloatArray
    covariances: FloatArray
    visible: BoolArray
    detected: BoolArray

    @property
    def n_visible(self) -> int:
        return int(self.visible.sum())

    @property
    def n_detected(self) -> int:
        return int(self.detected.sum())


def fuse_detections(positions: FloatArray, covariances: FloatArray) -> tuple[FloatArray, FloatArray]:
    """Inverse-covariance weighted fusion of (n, 3) positions with (n, 3, 3) covariances.

    Returns ``(z, R)``: ``R = (sum R_i^-1)^-1`` and ``z = R sum R_i^-1 z_i``.
    ``n`` must be at least 1.
    """
    pos = np.ascontiguousarray(positions, dtype=float)
    cov = np.ascontiguousarray(covariances, dtype=float)
    if pos.ndim != 2 or pos.shape[1] != 3 or cov.shape != (len(pos), 3, 3):
        raise ValueError(f"fuse_detections needs positions (n, 3) and covariances (n, 3, 3), "
                         f"got {pos.shape} and {cov.shape}")
    if len(pos) == 0:
        raise ValueError(f"fuse_detections needs at least one detection, got positions of shape {pos.shape}")
    z, R = np.empty(3), np.empty((3, 3))
    fuse_into(pos, cov, np.ones(len(pos), dtype=bool), z, R)
    return z, R


class SkeletonDetector:
    """Noisy, occludable wrist detections from named MuJoCo cameras.

    Args:
        model: compiled model with the cameras and the wrist body.
        rng: generator for noise and dropouts.
        cameras: camera names, e.g. ``("top", "side")``.
        noise_std: lateral detection std per camera [m]; default ``PerceptionConfig``'s top, side.
        dropout: per-camera probability of missing a frame; default likewise.
        depth_ratio: depth std / lateral std (>= 1 is typical).
        occlusion: if False, line of sight is not checked.
        check_fov: if True, a wrist outside the camera's field of view is not visible.
        wrist_body: the body whose origin is the wrist.
        ignore_geoms: geoms that never occlude (the human's own); names missing from the model are skipped.
        occlusion_margin_m: hits this close to the wrist [m] do not occlude it.
        aspect: image width / height for the field-of-view test.
    """

    def __init__(self, model: mujoco.MjModel, rng: np.random.Generator, *,
                 cameras: Sequence[str] = CAMERAS,
                 noise_std: Sequence[float] = (_DEFAULTS.noise_top, _DEFAULTS.noise_side),
                 dropout: Sequence[float] = (_DEFAULTS.dropout_top, _DEFAULTS.dropout_side),
                 depth_ratio: float = DEFAULT_DEPTH_RATIO,
                 occlusion: bool = True,
                 check_fov: bool = True,
                 wrist_body: str = HUMAN_ARM_BODY,
                 ignore_geoms: Sequence[str] = HUMAN_GEOMS,
                 occlusion_margin_m: float = DEFAULT_OCCLUSION_MARGIN,
                 aspect: float = DEFAULT_ASPECT) -> None:
        self.cameras = tuple(cameras)
        n = len(self.cameras)
        if n == 0:
            raise ConfigError("SkeletonDetector needs at least one camera")
        if len(noise_std) != n or len(dropout) != n:
            raise ConfigError(
                f"noise_std and dropout need one value per camera ({n}), got {len(noise_std)} and {len(dropout)}"
            )
        for name, value in zip(self.cameras, noise_std, strict=True):
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"noise_std of camera {name!r} must be >= 0 m, got {value}")
        for name, value in zip(self.cameras, dropout, strict=True):
            if not 0.0 <= value <= 1.0:
                raise ConfigError(f"dropout of camera {name!r} must be in [0, 1], got {value}")
        if not (math.isfinite(depth_ratio) and depth_ratio > 0.0):
            raise ConfigError(f"depth_ratio must be positive, got {depth_ratio}")
        if not occlusion_margin_m >= 0.0:
            raise ConfigError(f"occlusion_margin_m must be >= 0 m, got {occlusion_margin_m}")
        if not aspect > 0.0:
            raise ConfigError(f"aspect must be positive, got {aspect}")
        self.model = model
        self.rng = rng
        self.cam_ids = np.array([self._id(mujoco.mjtObj.mjOBJ_CAMERA, c, "camera") for c in self.cameras])
        self.wrist_id = self._id(mujoco.mjtObj.mjOBJ_BODY, wrist_body, "body")
        self.ignore_geom_ids = frozenset(
            gid for g in ignore_geoms
            if (gid := mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, g)) >= 0
        )
        self.noise_std = np.array(noise_std, dtype=float)
        self.depth_std = depth_ratio * self.noise_std
        self.dropout = np.array(dropout, dtype=float)
        # Per view: R = c_lat^2 I + (c_dep^2 - c_lat^2) a a^T along the viewing axis a; the floor
        # keeps R invertible for noiseless views.
        c_lat2 = np.maximum(self.noise_std, 1e-6) ** 2
        c_dep2 = np.maximum(self.depth_std, 1e-6) ** 2
        self._lateral_var = c_lat2.tolist()
        self._depth_excess_var = (c_dep2 - c_lat2).tolist()
        self._noise_std = self.noise_std.tolist()
        self._depth_std = self.depth_std.tolist()
        self._dropout = self.dropout.tolist()
        self.occlusion = bool(occlusion)
        self.check_fov = bool(check_fov)
        self.margin = float(occlusion_margin_m)
        tan_half_fovy = np.tan(np.radians(model.cam_fovy[self.cam_ids]) / 2.0)
        self._tan_half_fovy = tan_half_fovy.tolist()
        self._tan_half_fovx = (aspect * tan_half_fovy).tolist()
        self._origin = np.zeros(3)
        self._unit = np.zeros(3)
        self._geomid = np.zeros(1, dtype=np.int32)
        # Rays test only collision geometry (group 0: table, floor, human; group 3: robot and
        # parts), not the visual meshes, which have the same outline and cost far more.
        self._geomgroup = np.array([1, 0, 0, 1, 0, 0], dtype=np.uint8)

    def _id(self, kind: mujoco.mjtObj, name: str, label: str) -> int:
        i = mujoco.mj_name2id(self.model, kind, name)
        if i < 0:
            count = {"camera": self.model.ncam, "body": self.model.nbody}[label]
            available = [mujoco.mj_id2name(self.model, kind, j) for j in range(count)]
            raise ModelError(f"{label} {name!r} does not exist in the model; available {label}s: {available}")
        return i

    # -- geometry --
    def in_view(self, data: mujoco.MjData, k: int, point: FloatArray) -> bool:
        """Whether ``point`` (3,) [m] lies inside camera ``k``'s field of view."""
        cid = self.cam_ids[k]
        cx, cy, cz = data.cam_xpos[cid].tolist()
        px, py, pz = (float(c) for c in point)
        return self._sees(k, data.cam_xmat[cid].tolist(), px - cx, py - cy, pz - cz)

    def _sees(self, k: int, m: list[float], rx: float, ry: float, rz: float) -> bool:
        """Field-of-view test of the camera-to-point ray (rx, ry, rz) [m] (world frame) for
        camera ``k`` with row-major rotation ``m`` (its columns are the camera axes)."""
        rel0 = m[0] * rx + m[3] * ry + m[6] * rz  # the ray in the camera frame
        rel1 = m[1] * rx + m[4] * ry + m[7] * rz
        depth = -(m[2] * rx + m[5] * ry + m[8] * rz)  # MuJoCo cameras look along their -z axis
        return (depth > 0.0 and abs(rel0) <= self._tan_half_fovx[k] * depth
                and abs(rel1) <= self._tan_half_fovy[k] * depth)

    def line_of_sight(self, data: mujoco.MjData, k: int, point: FloatArray) -> bool:
        """Whether nothing but ignored geoms lies between camera ``k`` and ``point`` (3,) [m]."""
        px, py, pz = (float(c) for c in point)
        return self._clear(data, self.cam_ids[k], px, py, pz)

    def _clear(self, data: mujoco.MjData, cid: int, px: float, py: float, pz: float) -> bool:
        ox, oy, oz = data.cam_xpos[cid].tolist()
        vx, vy, vz = px - ox, py - oy, pz - oz
        dist = math.sqrt(vx * vx + vy * vy + vz * vz)
        if dist < 1e-9:
            return True
        unit, origin = self._unit, self._origin
        unit[:] = (vx / dist, vy / dist, vz / dist)
        origin[:] = (ox, oy, oz)
        travelled = 0.0
        reach = dist - self.margin
        for _ in range(_MAX_RAY_HOPS):
            hit = mujoco.mj_ray(self.model, data, origin, unit, self._geomgroup, 1, self.wrist_id,
                               self._geomid)
            if hit < 0.0 or travelled + hit >= reach:
                return True
            if int(self._geomid[0]) not in self.ignore_geom_ids:
                return False
            step = hit + 1e-4  # continue just past the ignored geom's surface
            origin += step * unit
            travelled += step
        return True

    # -- detection --
    def detect(self, data: mujoco.MjData) -> ViewDetections:
        """Detections for the current kinematics of ``data`` (after mj_forward / mj_step).

        Written per view in Python floats: a frame is a handful of 3-vectors, for which
        numpy's per-call cost exceeds the arithmetic. :meth:`detect_reference` is the same
        model in numpy; ``tests/test_perception.py`` checks that the two agree.
        """
        n = len(self.cameras)
        wx, wy, wz = data.xpos[self.wrist_id].tolist()
        # Fixed number of draws per frame: dropouts (n,), lateral (n, 3), depth (n,).
        u_drop = self.rng.random(n).tolist()
        noise = self.rng.standard_normal((n, 4)).tolist()
        cam_pos = data.cam_xpos[self.cam_ids].tolist()
        cam_mat = data.cam_xmat[self.cam_ids].tolist()
        nan = math.nan
        positions, covariances, visible, detected = [], [], [], []
        for k in range(n):
            cx, cy, cz = cam_pos[k]
            rx, ry, rz = wx - cx, wy - cy, wz - cz  # camera -> wrist
            norm = max(math.sqrt(rx * rx + ry * ry + rz * rz), 1e-9)
            ax, ay, az = rx / norm, ry / norm, rz / norm  # viewing (depth) direction
            lat, exc = self._lateral_var[k], self._depth_excess_var[k]
            covariances.append([[lat + exc * ax * ax, exc * ax * ay, exc * ax * az],
                                [exc * ay * ax, lat + exc * ay * ay, exc * ay * az],
                                [exc * az * ax, exc * az * ay, lat + exc * az * az]])
            seen = self._sees(k, cam_mat[k], rx, ry, rz) if self.check_fov else True
            if seen and self.occlusion:
                seen = self._clear(data, self.cam_ids[k], wx, wy, wz)
            hit = seen and u_drop[k] >= self._dropout[k]
            visible.append(seen)
            detected.append(hit)
            if hit:
                n0, n1, n2, n3 = noise[k]
                along = (n0 * ax + n2 * az) + n1 * ay  # the noise's component along the ray
                s_lat, s_dep = self._noise_std[k], self._depth_std[k] * n3
                positions.append([wx + s_lat * (n0 - along * ax) + s_dep * ax,
                                  wy + s_lat * (n1 - along * ay) + s_dep * ay,
                                  wz + s_lat * (n2 - along * az) + s_dep * az])
            else:
                positions.append([nan, nan, nan])
        return ViewDetections(self.cameras, np.array(positions), np.array(covariances),
                              np.array(visible), np.array(detected))

    def detect_reference(self, data: mujoco.MjData) -> ViewDetections:
        """:meth:`detect` written with numpy arrays (the readable form; draws the same numbers).

        Per view with unit viewing direction ``a`` (camera to wrist) and standard normals
        ``n`` (3,) and ``m``: position = wrist + s_lat (n - (n . a) a) + s_dep m a, covariance
        = c_lat^2 I + (c_dep^2 - c_lat^2) a a^T.
        """
        n = len(self.cameras)
        wrist = data.xpos[self.wrist_id].copy()
        u_drop = self.rng.random(n)
        noise = self.rng.standard_normal((n, 4))
        ray = wrist - data.cam_xpos[self.cam_ids]  # (n, 3) camera -> wrist
        axis = ray / np.maximum(np.linalg.norm(ray, axis=1), 1e-9)[:, None]
        lateral_var = np.array(self._lateral_var)
        excess_var = np.array(self._depth_excess_var)
        covariances = (lateral_var[:, None, None] * np.eye(3)
                       + excess_var[:, None, None] * axis[:, :, None] * axis[:, None, :])
        visible = np.ones(n, dtype=bool)
        for k in range(n):
            if self.check_fov:
                visible[k] = self.in_view(data, k, wrist)
            if visible[k] and self.occlusion:
                visible[k] = self.line_of_sight(data, k, wrist)
        detected = visible & (u_drop >= self.dropout)
        along = np.sum(noise[:, :3] * axis, axis=1)
        lateral = noise[:, :3] - along[:, None] * axis
        positions = (wrist + self.noise_std[:, None] * lateral
                     + (self.depth_std * noise[:, 3])[:, None] * axis)
        positions[~detected] = np.nan
        return ViewDetections(self.cameras, positions, covariances, visible, detected)
