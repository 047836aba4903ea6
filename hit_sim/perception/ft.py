"""Wrist force/torque sensor model (UR5e datasheet).

The UR5e datasheet gives the built-in F/T sensor a range of 50 N / 10 N m
and a precision of 3.5 N / 0.2 N m. We read "precision" as a two-sigma
band (about 95 % of readings within it), so the per-axis white noise std is
half of it: 1.75 N and 0.1 N m (chosen). Readings saturate per axis at the
range. The sensor runs at the physics rate, 500 Hz (paper §IV-B); control
code that thresholds forces should use the low-passed reading.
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


def low_pass_alpha(cutoff_hz: float, dt: float) -> float:
    """Gain ``a = dt / (dt + 1 / (2 pi f_c))`` of the first-order low-pass ``y += a (x - y)``."""
    if not (math.isfinite(cutoff_hz) and cutoff_hz > 0.0):
        raise ConfigError(f"cutoff_hz must be positive, got {cutoff_hz}")
    if not (math.isfinite(dt) and dt > 0.0):
        raise ConfigError(f"dt must be positive, got {dt}")
    return dt / (dt + 1.0 / (2.0 * math.pi * cutoff_hz))


_NOISE_BLOCK = 512  # normals drawn at once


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
        self.noise_model = FTNoiseModel(rng, noise=noise)
        # The first-order low-pass y += a (x - y) of the wrench [force, torque], as six floats.
        self._alpha = low_pass_alpha(cutoff_hz, dt)
        self._y: list[float] | None = None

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
        """Sample the sensor once (call every physics step so the low-pass sees 500 Hz).

        Six numbers at 500 Hz: the noise, the saturation and the low-pass ``y += a (x - y)``
        run on Python floats.
        """
        sd = data.sensordata
        fa, ta = self._force_adr, self._torque_adr
        w = self.noise_model.apply(sd[fa:fa + 3].tolist() + sd[ta:ta + 3].tolist())
        y = self._y
        if y is None:
            y = list(w)
        else:
            a = self._alpha
            y0, y1, y2, y3, y4, y5 = y
            w0, w1, w2, w3, w4, w5 = w
            y = [y0 + a * (w0 - y0), y1 + a * (w1 - y1), y2 + a * (w2 - y2),
                 y3 + a * (w3 - y3), y4 + a * (w4 - y4), y5 + a * (w5 - y5)]
        self._y = y
        raw, filtered = np.array(w), np.array(y)
        return FTReading(raw[:3], raw[3:], filtered[:3], filtered[3:])

    def reset(self) -> None:
        self._y = None
