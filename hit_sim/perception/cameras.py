"""Simulated skeleton detection from the ``top`` and ``side`` cameras: the right wrist, and every
upper-body keypoint (docs/models.md, "The person").

The real system runs OpenPose on two RealSense RGB-D views (paper §IV-B). Here
each view, at each frame:

1. sees the wrist if it lies inside the camera's field of view and the ray
   from the camera to the wrist hits nothing closer than the wrist
   (``mujoco.mj_ray``; the wrist's own segment, the hand and forearm, is
   ignored, every other geom of the person occludes, and a hit within
   ``occlusion_margin_m`` of the wrist, e.g. a part held in the hand, does not
   count);
2. misses the frame anyway with the view's dropout probability;
3. otherwise reports the true wrist plus Gaussian noise that is larger along
   the viewing ray (depth) than across it: lateral std ``noise_std``, depth
   std ``depth_ratio * noise_std``. The depth ratio of 2 is chosen: RGB-D
   depth error dominates the lateral keypoint error at arm's length.

The same random numbers are drawn every frame whatever is visible, so one
seed gives the same noise sequence whether or not the robot happens to block
a view. Views are fused by inverse-covariance weighting.

:meth:`SkeletonDetector.detect_keypoints` applies the same model to each
keypoint of an upper-body skeleton (``hit_sim.constants.HUMAN_KEYPOINTS``: nose,
neck, shoulders, elbows, wrists; sites on the person's bodies), each occluded by
everything but its own segments (``HUMAN_KEYPOINT_OWN_GEOMS``). The right wrist's
row is the wrist detection itself; the other keypoints draw their numbers after
the wrist's, so the wrist sees the same noise as without them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from hit_sim.config import PerceptionConfig
from hit_sim.constants import (
    CAMERAS,
    HUMAN_ARM_BODY,
    HUMAN_KEYPOINT_OWN_GEOMS,
    HUMAN_KEYPOINT_SITES,
    HUMAN_KEYPOINTS,
    RIGHT_WRIST_KEYPOINT,
)
from hit_sim.errors import ConfigError, ModelError
from hit_sim.perception._kernels import (
    N_VIEW_PARAMS,
    VIEW_DEPTH_STD,
    VIEW_EXCESS_VAR,
    VIEW_LATERAL_VAR,
    VIEW_NOISE_STD,
    VIEW_TAN_FOVX,
    VIEW_TAN_FOVY,
    drop_undetected,
    fuse_into,
    view_geometry_into,
)

FloatArray = NDArray[np.float64]
BoolArray = NDArray[np.bool_]

DEFAULT_DEPTH_RATIO = 2.0  # depth std / lateral std (chosen)
DEFAULT_OCCLUSION_MARGIN = 0.03  # [m] hits this close to the wrist do not occlude it (chosen)
DEFAULT_ASPECT = 4.0 / 3.0  # image width / height for the field-of-view test (chosen, RealSense 640x480)
_MAX_RAY_HOPS = 8  # rays pass through at most this many ignored geoms (chosen: more than a line of sight
# through the cell crosses)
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


@dataclass(frozen=True)
class KeypointDetections:
    """One frame of keypoint detections: views x keypoints.

    Attributes:
        cameras: view names, in row order; keypoints: keypoint names, in column order.
        positions: (n_views, k, 3) detected keypoints [m], NaN where not detected.
        covariances: (n_views, k, 3, 3) measurement covariances [m^2].
        visible: (n_views, k) in the field of view with a clear line of sight.
        detected: (n_views, k) visible and not dropped.
    """

    cameras: tuple[str, ...]
    keypoints: tuple[str, ...]
    positions: FloatArray
    covariances: FloatArray
    visible: BoolArray
    detected: BoolArray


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
        ignore_geoms: geoms that never occlude the wrist (its own segment); names missing from the
            model are skipped.
        keypoint_sites: the skeleton's keypoints, one site each (``HUMAN_KEYPOINT_SITES``; the
            right wrist's, index ``RIGHT_WRIST_KEYPOINT``, is the wrist); sites missing from the
            model are never visible.
        keypoint_own_geoms: per keypoint, the geoms that never occlude it.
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
                 ignore_geoms: Sequence[str] = HUMAN_KEYPOINT_OWN_GEOMS[RIGHT_WRIST_KEYPOINT],
                 keypoint_sites: Sequence[str] = HUMAN_KEYPOINT_SITES,
                 keypoint_own_geoms: Sequence[Sequence[str]] = HUMAN_KEYPOINT_OWN_GEOMS,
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
        self.ignore_geom_ids = self._geom_ids(ignore_geoms)
        if len(keypoint_own_geoms) != len(keypoint_sites):
            raise ConfigError(f"keypoint_own_geoms needs one entry per keypoint ({len(keypoint_sites)}), "
                              f"got {len(keypoint_own_geoms)}")
        self.keypoint_names = tuple(HUMAN_KEYPOINTS) if tuple(keypoint_sites) == HUMAN_KEYPOINT_SITES \
            else tuple(keypoint_sites)
        self.keypoint_site_ids = [mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, s) for s in keypoint_sites]
        self.keypoint_ignore = [self._geom_ids(g) for g in keypoint_own_geoms]
        self.wrist_keypoint = RIGHT_WRIST_KEYPOINT if len(keypoint_sites) > RIGHT_WRIST_KEYPOINT else -1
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
        self._geomid = np.zeros(1, dtype=np.int32)
        # view_geometry_into's per-view parameters (columns VIEW_*) and point layouts.
        view = np.empty((n, N_VIEW_PARAMS))
        view[:, VIEW_LATERAL_VAR], view[:, VIEW_EXCESS_VAR] = c_lat2, c_dep2 - c_lat2
        view[:, VIEW_NOISE_STD], view[:, VIEW_DEPTH_STD] = self.noise_std, self.depth_std
        view[:, VIEW_TAN_FOVX], view[:, VIEW_TAN_FOVY] = aspect * tan_half_fovy, tan_half_fovy
        self._view = view
        self._cam_ids = self.cam_ids.astype(np.intp)
        self._one = np.ones(1, dtype=bool)
        self._col0 = np.zeros(1, dtype=np.intp)
        # The keypoints other than the right wrist, in column order: the columns their draws fill.
        others = [j for j in range(len(self.keypoint_site_ids)) if j != self.wrist_keypoint]
        self._kp_cols = np.array(others, dtype=np.intp)
        self._kp_sites = np.array([max(self.keypoint_site_ids[j], 0) for j in others], dtype=np.intp)
        self._kp_present = np.array([self.keypoint_site_ids[j] >= 0 for j in others], dtype=bool)
        self._kp_any = bool(self._kp_present.any())  # a model without the sites may have none to index
        # Rays test only collision geometry (group 0: table, floor, human; group 3: robot and
        # parts), not the visual meshes, which have the same outline and cost far more.
        self._geomgroup = np.array([1, 0, 0, 1, 0, 0], dtype=np.uint8)

    def _geom_ids(self, names: Sequence[str]) -> frozenset[int]:
        return frozenset(gid for g in names if (gid := mujoco.mj_name2id(self.model, mujoco.mjtObj.mjOBJ_GEOM, g)) >= 0)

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

    def _clear(self, data: mujoco.MjData, cid: int, px: float, py: float, pz: float,
               ignore: frozenset[int] | None = None, exclude_body: int | None = None) -> bool:
        """Line of sight from camera ``cid`` to (px, py, pz) [m] through at most ``_MAX_RAY_HOPS``
        geoms of ``ignore`` (default: the wrist's), the body ``exclude_body`` (default: the wrist's,
        -1 none) not tested at all."""
        if ignore is None:
            ignore = self.ignore_geom_ids
        if exclude_body is None:
            exclude_body = self.wrist_id
        origin = data.cam_xpos[cid]
        ox, oy, oz = origin.tolist()
        vx, vy, vz = px - ox, py - oy, pz - oz
        dist = math.sqrt(vx * vx + vy * vy + vz * vz)
        if dist < 1e-9:
            return True
        return self._march(data, origin, np.array((vx / dist, vy / dist, vz / dist)), dist, ignore, exclude_body)

    def _march(self, data: mujoco.MjData, origin: FloatArray, unit: FloatArray, dist: float,
               ignore: frozenset[int], exclude_body: int) -> bool:
        """Whether the ray from ``origin`` (3,) along ``unit`` (3,) reaches ``dist`` [m] (less the
        occlusion margin) through at most ``_MAX_RAY_HOPS`` geoms of ``ignore``, the body
        ``exclude_body`` (-1 none) not tested; :meth:`_clear` for a given direction."""
        if dist < 1e-9:
            return True
        travelled = 0.0
        reach = dist - self.margin
        for _ in range(_MAX_RAY_HOPS):
            hit = mujoco.mj_ray(self.model, data, origin, unit, self._geomgroup, 1, exclude_body, self._geomid)
            if hit < 0.0 or travelled + hit >= reach:
                return True
            if int(self._geomid[0]) not in ignore:
                return False
            step = hit + 1e-4  # continue just past the ignored geom's surface
            origin = origin + step * unit  # a new array: the first origin is the caller's
            travelled += step
        return True

    # -- detection --
    def detect(self, data: mujoco.MjData) -> ViewDetections:
        """Detections for the current kinematics of ``data`` (after mj_forward / mj_step).

        The geometry, noise and dropouts run in the kernels ``view_geometry_into`` and
        ``drop_undetected``, the occlusion rays in between. :meth:`detect_reference` is the
        same model in numpy; ``tests/test_perception.py`` checks that the two agree to the bit.
        """
        n = len(self.cameras)
        # Fixed number of draws per frame: dropouts (n,), lateral (n, 3) and depth (n,) normals.
        u_drop = self.rng.random(n)
        noise = self.rng.standard_normal((n, 4))
        positions, covariances = np.empty((n, 3)), np.empty((n, 3, 3))
        visible, detected = np.empty(n, dtype=bool), np.empty(n, dtype=bool)
        axis, dist = np.empty((n, 1, 3)), np.empty((n, 1))
        wid = self.wrist_id
        view_geometry_into(data.xpos[wid:wid + 1], self._one, self._col0, data.cam_xpos, data.cam_xmat,
                           self._cam_ids, self._view, noise.reshape(n, 1, 4), self.check_fov,
                           positions.reshape(n, 1, 3), covariances.reshape(n, 1, 3, 3), visible.reshape(n, 1),
                           axis, dist)
        if self.occlusion:
            cam_xpos = data.cam_xpos
            for k, seen in enumerate(visible.tolist()):
                if seen:
                    visible[k] = self._march(data, cam_xpos[self._cam_ids[k]], axis[k, 0], float(dist[k, 0]),
                                             self.ignore_geom_ids, wid)
        drop_undetected(visible.reshape(n, 1), u_drop.reshape(n, 1), self._col0, self.dropout,
                        positions.reshape(n, 1, 3), detected.reshape(n, 1))
        return ViewDetections(self.cameras, positions, covariances, visible, detected)

    def detect_keypoints(self, data: mujoco.MjData, wrist: ViewDetections) -> KeypointDetections:
        """Every keypoint's detections for the current kinematics of ``data``, the right wrist's
        column being ``wrist`` (this frame's :meth:`detect`, called just before).

        Each keypoint as :meth:`detect` treats the wrist, its line of sight blocked by any geom
        but its own segments'. Draws, every frame whatever is visible: dropouts (n, k - 1), then
        normals (n, k - 1, 4), the wrist's column skipped. The kernels of :meth:`detect`;
        :meth:`detect_keypoints_reference` is the same model in numpy.
        """
        n, k = len(self.cameras), len(self.keypoint_site_ids)
        cols = self._kp_cols
        m = len(cols)
        u_drop = self.rng.random((n, m))
        noise = self.rng.standard_normal((n, m, 4))
        positions, covariances = np.empty((n, k, 3)), np.empty((n, k, 3, 3))
        visible, detected = np.zeros((n, k), dtype=bool), np.zeros((n, k), dtype=bool)
        axis, dist = np.empty((n, k, 3)), np.empty((n, k))
        points = data.site_xpos[self._kp_sites] if self._kp_any else np.zeros((m, 3))
        view_geometry_into(points, self._kp_present, cols, data.cam_xpos, data.cam_xmat,
                           self._cam_ids, self._view, noise, self.check_fov, positions, covariances, visible,
                           axis, dist)
        if self.occlusion:
            cam_xpos = data.cam_xpos
            dists = dist.tolist()
            for v, row in enumerate(visible.tolist()):
                origin = cam_xpos[self._cam_ids[v]]
                for j in cols.tolist():
                    if row[j]:
                        visible[v, j] = self._march(data, origin, axis[v, j], dists[v][j], self.keypoint_ignore[j], -1)
        drop_undetected(visible, u_drop, cols, self.dropout, positions, detected)
        kw = self.wrist_keypoint
        if kw >= 0:
            positions[:, kw], covariances[:, kw] = wrist.positions, wrist.covariances
            visible[:, kw], detected[:, kw] = wrist.visible, wrist.detected
        return KeypointDetections(self.cameras, self.keypoint_names, positions, covariances, visible, detected)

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
        # n . a summed in the kernel's order (x, z, then y), so the two agree to the bit.
        along = (noise[:, 0] * axis[:, 0] + noise[:, 2] * axis[:, 2]) + noise[:, 1] * axis[:, 1]
        lateral = noise[:, :3] - along[:, None] * axis
        positions = (wrist + self.noise_std[:, None] * lateral
                     + (self.depth_std * noise[:, 3])[:, None] * axis)
        positions[~detected] = np.nan
        return ViewDetections(self.cameras, positions, covariances, visible, detected)

    def detect_keypoints_reference(self, data: mujoco.MjData, wrist: ViewDetections) -> KeypointDetections:
        """:meth:`detect_keypoints` written with numpy arrays (the readable form; draws the same
        numbers): each keypoint but the right wrist as :meth:`detect_reference` treats the wrist,
        occluded by any geom but its own segments'; a keypoint without its site is never seen."""
        n, k = len(self.cameras), len(self.keypoint_site_ids)
        kw = self.wrist_keypoint
        others = [j for j in range(k) if j != kw]
        u_drop = self.rng.random((n, len(others)))
        noise = self.rng.standard_normal((n, len(others), 4))
        lateral_var = np.array(self._lateral_var)
        excess_var = np.array(self._depth_excess_var)
        positions = np.full((n, k, 3), np.nan)
        covariances = np.zeros((n, k, 3, 3))
        visible = np.zeros((n, k), dtype=bool)
        detected = np.zeros((n, k), dtype=bool)
        diag = np.arange(3)
        for col, j in enumerate(others):
            sid = self.keypoint_site_ids[j]
            covariances[:, j, diag, diag] = lateral_var[:, None]
            if sid < 0:
                continue
            point = data.site_xpos[sid].copy()
            ray = point - data.cam_xpos[self.cam_ids]  # (n, 3) camera -> keypoint
            axis = ray / np.maximum(np.linalg.norm(ray, axis=1), 1e-9)[:, None]
            # c_lat^2 on the diagonal added to (c_dep^2 - c_lat^2) a a^T, entry by entry.
            covariances[:, j] = excess_var[:, None, None] * axis[:, :, None] * axis[:, None, :]
            covariances[:, j, diag, diag] = lateral_var[:, None] + covariances[:, j, diag, diag]
            for v in range(n):
                visible[v, j] = self.in_view(data, v, point) if self.check_fov else True
                if visible[v, j] and self.occlusion:
                    px, py, pz = point.tolist()
                    visible[v, j] = self._clear(data, self.cam_ids[v], px, py, pz, self.keypoint_ignore[j], -1)
            detected[:, j] = visible[:, j] & (u_drop[:, col] >= self.dropout)
            nz = noise[:, col]
            along = (nz[:, 0] * axis[:, 0] + nz[:, 2] * axis[:, 2]) + nz[:, 1] * axis[:, 1]
            lateral = nz[:, :3] - along[:, None] * axis
            noisy = point + self.noise_std[:, None] * lateral + (self.depth_std * nz[:, 3])[:, None] * axis
            positions[detected[:, j], j] = noisy[detected[:, j]]
        if kw >= 0:
            positions[:, kw], covariances[:, kw] = wrist.positions, wrist.covariances
            visible[:, kw], detected[:, kw] = wrist.visible, wrist.detected
        return KeypointDetections(self.cameras, self.keypoint_names, positions, covariances, visible, detected)
