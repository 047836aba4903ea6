"""Constant-velocity Kalman filter for the 3D wrist track (paper §IV-B).

State ``x = [p (3), v (3)]`` in the world frame [m, m/s]. The motion model is
the discrete white-noise acceleration model: over a step ``dt`` the
acceleration is constant with std ``accel_std`` [m/s^2], so

    F = [[I, dt I], [0, I]],   Q = q^2 [[dt^4/4 I, dt^3/2 I], [dt^3/2 I, dt^2 I]].

Measurements are positions with a full 3x3 covariance (a fused camera
detection), ``H = [I, 0]``. The filter starts uninitialised and takes its
first measurement as the position, with zero velocity of std ``init_vel_std``.
Because F, Q and H are block structured, the covariance is kept as its three
3x3 blocks; predict and update run as numba kernels on them, in place
(``hit_sim.perception._kernels``).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hit_sim.errors import ConfigError
from hit_sim.perception._kernels import kf_predict, kf_update

FloatArray = NDArray[np.float64]

_I3 = np.eye(3)


class ConstantVelocityKF:
    """Kalman filter of a 3D point moving at nearly constant velocity.

    Args:
        accel_std: white-acceleration std q [m/s^2] (``PerceptionConfig.kf_accel_std``).
        init_vel_std: velocity std [m/s] assumed at the first measurement.
    """

    def __init__(self, accel_std: float, *, init_vel_std: float = 1.0) -> None:
        if not (math.isfinite(accel_std) and accel_std > 0.0):
            raise ConfigError(f"accel_std must be a positive number of m/s^2, got {accel_std}")
        if not (math.isfinite(init_vel_std) and init_vel_std > 0.0):
            raise ConfigError(f"init_vel_std must be a positive number of m/s, got {init_vel_std}")
        self.accel_std = float(accel_std)
        self.init_vel_std = float(init_vel_std)
        self.reset()

    def reset(self) -> None:
        """Forget the track: the next :meth:`update` initialises the filter."""
        self._p = np.full(3, np.nan)
        self._v = np.zeros(3)
        self._Ppp = np.full((3, 3), np.nan)
        self._Ppv = np.zeros((3, 3))
        self._Pvv = np.zeros((3, 3))
        self.initialized = False

    # -- state --
    @property
    def position(self) -> FloatArray:
        """Estimated position (3,) [m]; NaN before the first measurement."""
        return self._p.copy()

    @property
    def velocity(self) -> FloatArray:
        """Estimated velocity (3,) [m/s]."""
        return self._v.copy()

    @property
    def state(self) -> FloatArray:
        """State ``[p, v]`` (6,)."""
        return np.concatenate([self._p, self._v])

    @property
    def covariance(self) -> FloatArray:
        """State covariance (6, 6)."""
        return np.block([[self._Ppp, self._Ppv], [self._Ppv.T, self._Pvv]])

    @property
    def position_covariance(self) -> FloatArray:
        """Position block of the covariance (3, 3) [m^2]."""
        return self._Ppp.copy()

    @staticmethod
    def stack(filters: Sequence[ConstantVelocityKF]) -> tuple[FloatArray, FloatArray, FloatArray, np.ndarray]:
        """Positions (k, 3), velocities (k, 3), position covariances (k, 3, 3) and whether each is
        initialised (k,) of ``filters``, as new arrays (one per quantity, not k copies)."""
        return (np.array([f._p for f in filters]), np.array([f._v for f in filters]),
                np.array([f._Ppp for f in filters]), np.array([f.initialized for f in filters]))

    # -- filter --
    def predict(self, dt: float) -> None:
        """Propagate the state by ``dt`` [s] >= 0 (no-op before initialisation)."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"dt must be a non-negative number of seconds, got {dt}")
        if not self.initialized or dt == 0.0:
            return
        kf_predict(self._p, self._v, self._Ppp, self._Ppv, self._Pvv, dt, self.accel_std**2)

    def update(self, z: ArrayLike, R: ArrayLike) -> None:
        """Fuse a position measurement ``z`` (3,) [m] with covariance ``R`` (3, 3) [m^2]."""
        z_v = np.ascontiguousarray(z, dtype=float).reshape(3)
        R_m = np.ascontiguousarray(R, dtype=float).reshape(3, 3)
        if not self.initialized:
            self._p = z_v.copy()
            self._v = np.zeros(3)
            self._Ppp = R_m.copy()
            self._Ppv = np.zeros((3, 3))
            self._Pvv = self.init_vel_std**2 * _I3
            self.initialized = True
            return
        kf_update(self._p, self._v, self._Ppp, self._Ppv, self._Pvv, z_v, R_m)
