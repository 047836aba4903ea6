"""The trial's perception: cameras + Kalman filter at 30 Hz, wrist F/T at 500 Hz (paper §IV-B).

At 30 Hz, :meth:`Perception.observe` detects the wrist in the ``top`` and
``side`` views (noise, dropouts, occlusion), fuses the views and runs the
constant-velocity Kalman filter; at 500 Hz, :meth:`Perception.read_ft` samples
the wrist F/T sensor with datasheet noise. The trackers only ever see
:attr:`WristEstimate.position`.

Every frame also detects, fuses and tracks each upper-body keypoint (nose, neck,
shoulders, elbows, wrists; ``hit_sim.constants.HUMAN_KEYPOINTS``), each with a
Kalman filter like the wrist's: :attr:`WristEstimate.keypoints` and
:attr:`Perception.keypoints` (a :class:`KeypointEstimate`), what a speed-and-
separation monitor reads. The right wrist's column is the wrist's own track.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np
from numpy.typing import NDArray

from hit_sim.config import PerceptionConfig
from hit_sim.constants import (
    HUMAN_ARM_BODY,
    HUMAN_KEYPOINT_OWN_GEOMS,
    RIGHT_WRIST_KEYPOINT,
    SIDE_CAMERA,
    TOP_CAMERA,
    WRIST_FORCE_SENSOR,
    WRIST_TORQUE_SENSOR,
)
from hit_sim.errors import ConfigError, ModelError
from hit_sim.perception._kernels import fuse_into
from hit_sim.perception.cameras import (
    DEFAULT_DEPTH_RATIO,
    KeypointDetections,
    SkeletonDetector,
    ViewDetections,
)
from hit_sim.perception.ft import FTReading, FTSensor
from hit_sim.perception.kalman import ConstantVelocityKF, FilterBank

__all__ = ["KeypointEstimate", "Perception", "WristEstimate"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class KeypointEstimate:
    """Every tracked keypoint at one perception frame, world frame (k keypoints, ``names`` order).

    Attributes:
        t: frame time [s].
        names: keypoint names (``hit_sim.constants.HUMAN_KEYPOINTS``).
        positions: (k, 3) filtered positions [m]; NaN for a keypoint not yet detected.
        velocities: (k, 3) filtered velocities [m/s].
        position_covs: (k, 3, 3) [m^2] position covariances of the filters (NaN likewise).
        valid: (k,) the keypoint's filter has been initialised by a detection.
        measurements: (k, 3) fused raw detections of this frame [m], NaN where none.
        measurement_covs: (k, 3, 3) [m^2] their covariances, NaN where none.
        n_views_detected: (k,) views that detected the keypoint this frame.
        detections: the per-view detections.
    """

    t: float
    names: tuple[str, ...]
    positions: FloatArray
    velocities: FloatArray
    position_covs: FloatArray
    valid: NDArray[np.bool_]
    measurements: FloatArray
    measurement_covs: FloatArray
    n_views_detected: NDArray[np.int_]
    detections: KeypointDetections


@dataclass(frozen=True)
class WristEstimate:
    """The tracked right wrist at one perception frame, world frame.

    Attributes:
        t: frame time [s].
        position: filtered position (3,) [m]; NaN until the first detection.
        velocity: filtered velocity (3,) [m/s].
        position_cov: (3, 3) [m^2] position covariance of the filter.
        valid: the filter has been initialised by a detection.
        n_views_visible: views with a clear line of sight this frame.
        n_views_detected: views that produced a detection this frame.
        measurement: fused raw detection (3,) [m] of this frame, NaN if none.
        detections: the per-view detections.
        keypoints: every keypoint's track this frame (None where the detector has none).
    """

    t: float
    position: FloatArray
    velocity: FloatArray
    position_cov: FloatArray
    valid: bool
    n_views_visible: int
    n_views_detected: int
    measurement: FloatArray
    detections: ViewDetections
    keypoints: KeypointEstimate | None = None


class Perception:
    """Cameras + Kalman filter + F/T sensor for one trial.

    Args:
        model: the compiled scene (cameras ``top`` and ``side``, the dynamic arm ``human_arm``).
        cfg: perception section of the scenario.
        rng: the trial's perception generator; split into independent camera
            and F/T streams, so sampling the F/T at 500 Hz does not change the
            camera noise.
        wrist_body, ignore_geoms, depth_ratio, check_fov: passed to :class:`SkeletonDetector`.
    """

    def __init__(self, model: mujoco.MjModel, cfg: PerceptionConfig, rng: np.random.Generator, *,
                 wrist_body: str = HUMAN_ARM_BODY,
                 ignore_geoms: tuple[str, ...] = HUMAN_KEYPOINT_OWN_GEOMS[RIGHT_WRIST_KEYPOINT],
                 depth_ratio: float = DEFAULT_DEPTH_RATIO, check_fov: bool = True) -> None:
        if not (math.isfinite(cfg.rate_hz) and cfg.rate_hz > 0.0):
            raise ConfigError(f"perception rate_hz must be positive, got {cfg.rate_hz}")
        self.cfg = cfg
        cam_seed, ft_seed = (int(s) for s in rng.integers(0, 2**63 - 1, size=2))
        self.detector = SkeletonDetector(
            model, np.random.default_rng(cam_seed),
            cameras=(TOP_CAMERA, SIDE_CAMERA),
            noise_std=(cfg.noise_top, cfg.noise_side),
            dropout=(cfg.dropout_top, cfg.dropout_side),
            depth_ratio=depth_ratio, occlusion=cfg.occlusion, check_fov=check_fov,
            wrist_body=wrist_body, ignore_geoms=ignore_geoms,
        )
        # One filter per keypoint, the right wrist's being self.kf (the trackers' track).
        n_kp = len(self.detector.keypoint_site_ids)
        self.keypoint_bank = FilterBank(n_kp, cfg.kf_accel_std)
        self.keypoint_filters = self.keypoint_bank.filters
        wk = self.detector.wrist_keypoint
        self.kf = self.keypoint_filters[wk] if wk >= 0 else ConstantVelocityKF(cfg.kf_accel_std)
        self._tracks_keypoints = any(sid >= 0 for j, sid in enumerate(self.detector.keypoint_site_ids)
                                     if j != self.detector.wrist_keypoint)
        self.keypoints: KeypointEstimate | None = None  # the last frame's
        has_ft = all(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, s) >= 0
                     for s in (WRIST_FORCE_SENSOR, WRIST_TORQUE_SENSOR))
        self.ft: FTSensor | None = (
            FTSensor(model, np.random.default_rng(ft_seed), noise=cfg.ft_noise) if has_ft else None
        )
        self._t_last: float | None = None

    @property
    def period(self) -> float:
        """Frame period [s] (1 / ``rate_hz``)."""
        return 1.0 / self.cfg.rate_hz

    def reset(self) -> None:
        """Forget the track and the F/T filter state (random streams continue)."""
        self.keypoint_bank.reset()
        self.keypoints = None
        if self.ft is not None:
            self.ft.reset()
        self._t_last = None

    def observe(self, data: mujoco.MjData, t: float) -> WristEstimate:
        """Detect, fuse and filter one frame at time ``t`` [s] (non-decreasing across calls)."""
        if self._t_last is not None:
            if t < self._t_last:
                raise ValueError(f"observe times must not decrease: got t={t} after t={self._t_last}")
            self.keypoint_bank.predict(t - self._t_last)
        self._t_last = t
        det = self.detector.detect(data)
        z, R = np.empty(3), np.empty((3, 3))
        if fuse_into(det.positions, det.covariances, det.detected, z, R):  # fuse_detections
            self.kf.update(z, R)
        else:
            z[:] = np.nan
        if self._tracks_keypoints:
            self.keypoints = self._track_keypoints(t, self.detector.detect_keypoints(data, det))
        return WristEstimate(
            t=t, position=self.kf.position, velocity=self.kf.velocity,
            position_cov=self.kf.position_covariance, valid=self.kf.initialized,
            n_views_visible=det.n_visible, n_views_detected=det.n_detected,
            measurement=z, detections=det, keypoints=self.keypoints,
        )

    def _track_keypoints(self, t: float, det: KeypointDetections) -> KeypointEstimate:
        """Fuse each keypoint's views and update its filter (the wrist's was updated already)."""
        bank = self.keypoint_bank
        z_all, R_all = bank.fuse_update(det.positions, det.covariances, det.detected, skip=self.detector.wrist_keypoint)
        pos, vel, cov, valid = bank.snapshot()
        return KeypointEstimate(t=t, names=self.detector.keypoint_names, positions=pos, velocities=vel,
                                position_covs=cov, valid=valid, measurements=z_all, measurement_covs=R_all,
                                n_views_detected=det.detected.sum(axis=0), detections=det)

    def read_ft(self, data: mujoco.MjData) -> FTReading:
        """One wrist F/T sample (call every physics step)."""
        if self.ft is None:
            raise ModelError(
                f"the model has no sensors {WRIST_FORCE_SENSOR!r} and {WRIST_TORQUE_SENSOR!r} to read"
            )
        return self.ft.read(data)
