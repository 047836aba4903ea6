"""Perception: camera skeleton detection, Kalman wrist tracking, wrist F/T sensing (paper §IV-B).

- ``cameras``: :class:`SkeletonDetector`, the noisy, occludable two-view wrist detections;
- ``kalman``: :class:`ConstantVelocityKF`, the wrist track;
- ``ft``: :class:`FTSensor` and :class:`FTNoiseModel`, the UR5e wrist F/T sensor;
- ``perception``: :class:`Perception`, what a trial uses (all of the above).
"""

from __future__ import annotations

from hit_sim.perception.cameras import (
    KeypointDetections,
    SkeletonDetector,
    ViewDetections,
    fuse_detections,
)
from hit_sim.perception.ft import (
    FORCE_NOISE_STD,
    TORQUE_NOISE_STD,
    FTNoiseModel,
    FTReading,
    FTSensor,
)
from hit_sim.perception.kalman import ConstantVelocityKF
from hit_sim.perception.perception import KeypointEstimate, Perception, WristEstimate

__all__ = [
    "FORCE_NOISE_STD",
    "TORQUE_NOISE_STD",
    "ConstantVelocityKF",
    "FTNoiseModel",
    "FTReading",
    "FTSensor",
    "KeypointDetections",
    "KeypointEstimate",
    "Perception",
    "SkeletonDetector",
    "ViewDetections",
    "WristEstimate",
    "fuse_detections",
]
