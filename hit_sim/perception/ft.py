"""Wrist force/torque sensor model (UR5e datasheet).

The UR5e datasheet gives the built-in F/T sensor a range of 50 N / 10 N m
and a precision of 3.5 N / 0.2 N m. We read "precision" as a two-sigma
band (about 95 % of readings within it), so the per-axis white noise std is
half of it: 1.75 N and 0.1 N m (chosen). Readings saturate per axis at the
range. The sensor runs at the physics rate, 500 Hz (paper §IV-B); control
code that thresholds forces should use the low-passed reading.

The low-pass is a first-order filter with cut-off ``f_c`` (time constant
``tau = 1 / (2 pi f_c)``) whatever the interval between two reads: each read
advances it by the time ``h`` since the last one with the exact gain
``1 - exp(-h / tau)`` (the true wrench held over the interval), and the
filtered noise is the 500 Hz-filtered white noise as the first-order
(Ornstein-Uhlenbeck) process it is, advanced exactly over ``h``. A reader at
30 Hz and one at 500 Hz see the same time constant and the same filtered
noise.

The reading includes the gripper's own weight and inertia; :class:`PayloadCompensation`
takes them out, as the UR controller's payload model does, and gives the external force on
the gripper that the control code acts on.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import mujoco
import numpy as np
from numpy.typing import NDArray

from hit_sim.constants import (
    FT_FORCE_PRECISION,
    FT_FORCE_RANGE,
    FT_TORQUE_PRECISION,
    FT_TORQUE_RANGE,
    PHYSICS_DT,
    WRIST_FORCE_SENSOR,
    WRIST_TORQUE_SENSOR,
)
from hit_sim.errors import ConfigError, ModelError

FloatArray = NDArray[np.float64]

PRECISION_SIGMAS = 2.0  # datasheet precision = this many std (chosen)
FORCE_NOISE_STD = FT_FORCE_PRECISION / PRECISION_SIGMAS  # [N] 1.75
TORQUE_NOISE_STD = FT_TORQUE_PRECISION / PRECISION_SIGMAS  # [N m] 0.1
DEFAULT_CUTOFF_HZ = 10.0  # low-pass cut-off for control use (chosen)


def low_pass_time_constant(cutoff_hz: float) -> float:
    """Time constant ``1 / (2 pi f_c)`` [s] of a first-order low-pass with cut-off ``cutoff_hz``."""
    if not (math.isfinite(cutoff_hz) and cutoff_hz > 0.0):
        raise ConfigError(f"cutoff_hz must be a positive finite frequency [Hz], got {cutoff_hz}")
    return 1.0 / (2.0 * math.pi * cutoff_hz)


_NOISE_BLOCK = 512  # normals drawn at once (chosen: a speed setting)


class FTNoiseModel:
    """Additive Gaussian noise and per-axis saturation of force/torque readings.

    Args:
        rng: noise generator.
        force_std, torque_std: per-axis noise std [N], [N m]; defaults from the datasheet.
        force_range, torque_range: saturation [N], [N m].
        noise: if False, only saturation is applied.
    """

    def __init__(self, rng: np.random.Generator, *, force_std: float = FORCE_NOISE_STD,
                 torque_std: float = TORQUE_NOISE_STD, force_range: float = FT_FORCE_RANGE,
                 torque_range: float = FT_TORQUE_RANGE, noise: bool = True) -> None:
        for label, value in (("force_std", force_std), ("torque_std", torque_std)):
            if not (math.isfinite(value) and value >= 0.0):
                raise ConfigError(f"{label} must be >= 0, got {value}")
        for label, value in (("force_range", force_range), ("torque_range", torque_range)):
            if not value > 0.0:
                raise ConfigError(f"{label} must be positive, got {value}")
        self.rng = rng
        self.force_std = float(force_std)
        self.torque_std = float(torque_std)
        self.force_range = float(force_range)
        self.torque_range = float(torque_range)
        self.noise = bool(noise)
        self._block: list[list[float]] = []
        self._next = 0

    def draw(self) -> list[float]:
        """Six standard normals from the noise stream."""
        return self._draw()

    def _draw(self) -> list[float]:
        # Normals are drawn in blocks (the same stream as one draw per call, far cheaper at 500 Hz).
        if self._next >= len(self._block):
            self._block = self.rng.standard_normal((_NOISE_BLOCK, 6)).tolist()
            self._next = 0
        row = self._block[self._next]
        self._next += 1
        return row

    def apply(self, wrench: Sequence[float]) -> list[float]:
        """Measured ``[force (3) [N], torque (3) [N m]]`` for the true six numbers (500 Hz:
        Python floats)."""
        f0, f1, f2, t0, t1, t2 = wrench
        if self.noise:
            n0, n1, n2, n3, n4, n5 = self._draw()
            sf, st = self.force_std, self.torque_std
            f0, f1, f2 = f0 + sf * n0, f1 + sf * n1, f2 + sf * n2
            t0, t1, t2 = t0 + st * n3, t1 + st * n4, t2 + st * n5
        rf, rt = self.force_range, self.torque_range
        return [min(max(f0, -rf), rf), min(max(f1, -rf), rf), min(max(f2, -rf), rf),
                min(max(t0, -rt), rt), min(max(t1, -rt), rt), min(max(t2, -rt), rt)]


class FTReading(NamedTuple):
    """One F/T sample in the sensor site frame: raw noisy and low-passed, [N] and [N m], each (3,).

    (A named tuple: one is made every physics step of a push.)
    """

    force: FloatArray
    torque: FloatArray
    force_filtered: FloatArray
    torque_filtered: FloatArray


class FTSensor:
    """Reads the model's wrist force/torque sensors, adds the noise model, low-passes.

    Args:
        model: model with force and torque sensors named ``force_sensor`` / ``torque_sensor``.
        rng: noise generator.
        noise: add the datasheet noise (``PerceptionConfig.ft_noise``).
        cutoff_hz: low-pass cut-off for :attr:`FTReading.force_filtered` [Hz].
        dt: sampling period [s] (the physics step).
    """

    def __init__(self, model: mujoco.MjModel, rng: np.random.Generator, *, noise: bool = True,
                 cutoff_hz: float = DEFAULT_CUTOFF_HZ, dt: float = PHYSICS_DT,
                 force_sensor: str = WRIST_FORCE_SENSOR, torque_sensor: str = WRIST_TORQUE_SENSOR) -> None:
        self._force_adr = self._sensor_adr(model, force_sensor)
        self._torque_adr = self._sensor_adr(model, torque_sensor)
        self.noise_model = nm = FTNoiseModel(rng, noise=noise)
        # The low-pass (time constant tau) of the true wrench [force, torque], as six floats, and
        # of the noise: white noise of std sigma filtered at the sensor's own rate ``dt`` has the
        # stationary std sigma sqrt(a / (2 - a)), a = 1 - exp(-dt / tau) (an AR(1) process).
        self.tau = low_pass_time_constant(cutoff_hz)
        if not (math.isfinite(dt) and dt > 0.0):
            raise ConfigError(f"dt must be positive, got {dt}")
        a = 1.0 - math.exp(-dt / self.tau)
        share = math.sqrt(a / (2.0 - a)) if noise else 0.0
        self._filtered_std = [nm.force_std * share] * 3 + [nm.torque_std * share] * 3
        self._y: list[float] | None = None
        self._n: list[float] = [0.0] * 6
        self._t: float | None = None

    @staticmethod
    def _sensor_adr(model: mujoco.MjModel, name: str) -> int:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SENSOR, name)
        if i < 0:
            names = [mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_SENSOR, j) for j in range(model.nsensor)]
            raise ModelError(f"sensor {name!r} does not exist in the model; available sensors: {names}")
        if model.sensor_dim[i] != 3:
            raise ModelError(f"sensor {name!r} has dimension {model.sensor_dim[i]}, expected 3")
        return int(model.sensor_adr[i])

    def true_values(self, data: mujoco.MjData) -> tuple[FloatArray, FloatArray]:
        """Noise-free ``(force, torque)`` from ``data.sensordata``."""
        sd = data.sensordata
        return (sd[self._force_adr:self._force_adr + 3].copy(),
                sd[self._torque_adr:self._torque_adr + 3].copy())

    def read(self, data: mujoco.MjData) -> FTReading:
        """Sample the sensor at ``data.time``; the low-pass advances by the time since the last read.

        Any read rate gives the filter's time constant (module docstring); a second read at the
        same time leaves the filtered value as it was. Six numbers per read, on Python floats.
        """
        sd = data.sensordata
        fa, ta = self._force_adr, self._torque_adr
        true = sd[fa:fa + 3].tolist() + sd[ta:ta + 3].tolist()
        nm = self.noise_model
        raw = nm.apply(true)
        t = float(data.time)
        y, n = self._y, self._n
        if y is None or self._t is None or t < self._t:
            y = true
            if nm.noise:  # the filtered noise starts from its stationary spread
                s0, s1, s2, s3, s4, s5 = self._filtered_std
                w0, w1, w2, w3, w4, w5 = nm.draw()
                n = [s0 * w0, s1 * w1, s2 * w2, s3 * w3, s4 * w4, s5 * w5]
        elif t > self._t:
            e = math.exp(-(t - self._t) / self.tau)
            x0, x1, x2, x3, x4, x5 = true
            y0, y1, y2, y3, y4, y5 = y
            y = [x0 + e * (y0 - x0), x1 + e * (y1 - x1), x2 + e * (y2 - x2),
                 x3 + e * (y3 - x3), x4 + e * (y4 - x4), x5 + e * (y5 - x5)]
            if nm.noise:
                g = math.sqrt(1.0 - e * e)
                s0, s1, s2, s3, s4, s5 = self._filtered_std
                w0, w1, w2, w3, w4, w5 = nm.draw()
                n0, n1, n2, n3, n4, n5 = n
                n = [e * n0 + g * s0 * w0, e * n1 + g * s1 * w1, e * n2 + g * s2 * w2,
                     e * n3 + g * s3 * w3, e * n4 + g * s4 * w4, e * n5 + g * s5 * w5]
        self._y, self._n, self._t = y, n, t
        rf, rt = nm.force_range, nm.torque_range
        y0, y1, y2, y3, y4, y5 = y
        n0, n1, n2, n3, n4, n5 = n
        return FTReading(np.array(raw[:3]), np.array(raw[3:]),
                         np.array([min(max(y0 + n0, -rf), rf), min(max(y1 + n1, -rf), rf), min(max(y2 + n2, -rf), rf)]),
                         np.array([min(max(y3 + n3, -rt), rt), min(max(y4 + n4, -rt), rt), min(max(y5 + n5, -rt), rt)]))

    def reset(self) -> None:
        self._y = None
        self._n = [0.0] * 6
        self._t = None


class PayloadCompensation:
    """The external force on the gripper from an F/T reading: its weight and inertia compensated.

    The sensor reads the force the flange exerts on the gripper, ``m (a - g) - F_ext``, in the
    flange frame (``R`` the flange's rotation): the gripper's weight and inertia are compensated
    as the UR controller's payload model does, ``F_ext = m (a - g) - R f``, with ``a`` the
    gripper's acceleration from the robot's own state (MuJoCo's ``mj_objectAcceleration``
    reports ``a - g`` directly: its accelerations include gravity).

    Args:
        flange_site: the flange site's id (the sensor's frame).
        body: the gripper's body id.
        mass: the gripper subtree's mass [kg], as the payload model knows it.
    """

    def __init__(self, flange_site: int, body: int, mass: float) -> None:
        self.flange_site = flange_site
        self.body = body
        self.mass = mass
        self._acc = np.zeros(6)

    def external_force(self, model: mujoco.MjModel, data: mujoco.MjData, force_flange: FloatArray) -> FloatArray:
        """External force (3,) [N] on the gripper, world frame, for the F/T's force (3,) [N]."""
        R = data.site_xmat[self.flange_site].reshape(3, 3)
        mujoco.mj_objectAcceleration(model, data, mujoco.mjtObj.mjOBJ_BODY, self.body, self._acc, 0)
        return self.mass * self._acc[3:] - R @ force_flange

    def external_force_z(self, model: mujoco.MjModel, data: mujoco.MjData, force_flange: FloatArray) -> float:
        """The vertical component of :meth:`external_force` [N], in Python floats (it runs every
        physics step of a push and of the guided press)."""
        R = data.site_xmat[self.flange_site]
        mujoco.mj_objectAcceleration(model, data, mujoco.mjtObj.mjOBJ_BODY, self.body, self._acc, 0)
        f0, f1, f2 = force_flange.tolist()
        return self.mass * float(self._acc[5]) - (float(R[6]) * f0 + float(R[7]) * f1 + float(R[8]) * f2)
