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
(``hit_sim.perception._kernels``). A :class:`FilterBank` stacks many filters' states, and
predicts or updates them all in one kernel call.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hit_sim.errors import ConfigError
from hit_sim.perception._kernels import fuse_update_all, kf_predict, kf_predict_all, kf_update

FloatArray = NDArray[np.float64]

_I3 = np.eye(3)


class ConstantVelocityKF:
    """Kalman filter of a 3D point moving at nearly constant velocity.

    Its state lives in row ``index`` of ``bank``'s stacked arrays (a :class:`FilterBank`), so
    the bank can predict and update all its filters in one kernel call; without ``bank`` the
    filter holds a bank of its own.

    Args:
        accel_std: white-acceleration std q [m/s^2] (``PerceptionConfig.kf_accel_std``).
        init_vel_std: velocity std [m/s] assumed at the first measurement.
        bank, index: the stacked state and this filter's row in it.
    """

    def __init__(self, accel_std: float, *, init_vel_std: float = 1.0, bank: FilterBank | None = None,
                 index: int = 0) -> None:
        if not (math.isfinite(accel_std) and accel_std > 0.0):
            raise ConfigError(f"accel_std must be a positive number of m/s^2, got {accel_std}")
        if not (math.isfinite(init_vel_std) and init_vel_std > 0.0):
            raise ConfigError(f"init_vel_std must be a positive number of m/s, got {init_vel_std}")
        self.accel_std = float(accel_std)
        self.init_vel_std = float(init_vel_std)
        if bank is None:
            bank = FilterBank(1, accel_std, init_vel_std=init_vel_std, filters=False)
        self._bank, self._index = bank, index
        # Views into the bank's rows: every write below is in place.
        self._p, self._v = bank.p[index], bank.v[index]
        self._Ppp, self._Ppv, self._Pvv = bank.Ppp[index], bank.Ppv[index], bank.Pvv[index]
        self.reset()

    def reset(self) -> None:
        """Forget the track: the next :meth:`update` initialises the filter."""
        self._p[:] = np.nan
        self._v[:] = 0.0
        self._Ppp[:] = np.nan
        self._Ppv[:] = 0.0
        self._Pvv[:] = 0.0
        self.initialized = False

    @property
    def initialized(self) -> bool:
        """Whether a measurement has initialised the filter."""
        return bool(self._bank.initialized[self._index])

    @initialized.setter
    def initialized(self, value: bool) -> None:
        self._bank.initialized[self._index] = value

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
            self._p[:] = z_v
            self._v[:] = 0.0
            self._Ppp[:] = R_m
            self._Ppv[:] = 0.0
            self._Pvv[:] = self.init_vel_std**2 * _I3
            self.initialized = True
            return
        kf_update(self._p, self._v, self._Ppp, self._Ppv, self._Pvv, z_v, R_m)


class FilterBank:
    """``k`` :class:`ConstantVelocityKF` filters with their states stacked, predicted and updated
    together by one kernel call each (``kf_predict_all``, ``fuse_update_all``).

    Each filter's :meth:`ConstantVelocityKF.predict` and :meth:`ConstantVelocityKF.update` are
    the readable one-filter forms of :meth:`predict` and :meth:`fuse_update`, and agree with them
    to the bit (``tests/test_perception.py``).

    Args:
        k: number of filters.
        accel_std, init_vel_std: as :class:`ConstantVelocityKF`, the same for every filter.
        filters: make the ``k`` filter objects (:attr:`filters`); a lone filter's own bank has none.

    Attributes:
        p, v: (k, 3) positions [m] and velocities [m/s].
        Ppp, Ppv, Pvv: (k, 3, 3) covariance blocks.
        initialized: (k,) whether each filter has taken a measurement.
        filters: the filters, ``filters[j]`` viewing row ``j``.
    """

    def __init__(self, k: int, accel_std: float, *, init_vel_std: float = 1.0, filters: bool = True) -> None:
        self.p = np.full((k, 3), np.nan)
        self.v = np.zeros((k, 3))
        self.Ppp = np.full((k, 3, 3), np.nan)
        self.Ppv = np.zeros((k, 3, 3))
        self.Pvv = np.zeros((k, 3, 3))
        self.initialized = np.zeros(k, dtype=bool)
        self.filters = [ConstantVelocityKF(accel_std, init_vel_std=init_vel_std, bank=self, index=j)
                        for j in range(k)] if filters else []
        self._q2 = float(accel_std) ** 2
        self._init_pvv = float(init_vel_std) ** 2 * _I3

    def reset(self) -> None:
        """Forget every track."""
        for f in self.filters:
            f.reset()

    def predict(self, dt: float) -> None:
        """:meth:`ConstantVelocityKF.predict` of every filter by ``dt`` [s] >= 0."""
        if not (math.isfinite(dt) and dt >= 0.0):
            raise ValueError(f"dt must be a non-negative number of seconds, got {dt}")
        if dt == 0.0:
            return
        kf_predict_all(self.p, self.v, self.Ppp, self.Ppv, self.Pvv, self.initialized, dt, self._q2)

    def fuse_update(self, positions: FloatArray, covariances: FloatArray, detected: NDArray[np.bool_],
                    skip: int = -1) -> tuple[FloatArray, FloatArray]:
        """Fuse each filter's views and update it with the result (filter ``skip`` not updated).

        ``positions`` (n, k, 3) [m], ``covariances`` (n, k, 3, 3) [m^2] and ``detected`` (n, k):
        ``n`` views' detections of each filter's point, as ``fuse_into`` takes them per filter.
        Returns the fused measurements (k, 3) and their covariances (k, 3, 3), NaN where no view
        detected the point.
        """
        k = len(self.p)
        z, R = np.full((k, 3), np.nan), np.full((k, 3, 3), np.nan)
        fuse_update_all(positions, covariances, detected, skip, z, R, self.p, self.v, self.Ppp, self.Ppv, self.Pvv,
                        self.initialized, self._init_pvv)
        return z, R

    def snapshot(self) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
        """Copies of the positions (k, 3), velocities (k, 3), position covariances (k, 3, 3) and
        the initialised flags (k,)."""
        return self.p.copy(), self.v.copy(), self.Ppp.copy(), self.initialized.copy()
