"""Motion primitives of the simulated human's right wrist.

Everything here is a pure function of time: a segment is a frozen value that
answers "where is the wrist at time t" (world frame [m], time [s]), and a
:class:`Trajectory` strings segments end to end so the agent can plan ahead,
cut a plan short and change its mind.

Models (docs/models.md, "Simulated human"):

- point-to-point reaches follow the minimum-jerk profile of Flash & Hogan
  (1985), ``s(u) = 10u^3 - 15u^4 + 6u^5`` with ``u = (t - t0) / T``: straight
  path, bell-shaped speed with its peak ``1.875 d / T`` at mid-time;
- real reaches bow: a lateral bump ``b(u) = 64 u^3 (1 - u)^3`` (1 at mid-time,
  zero value, velocity and acceleration at both ends) is added along a vector
  perpendicular to the reach, so the path curves while the boundary
  conditions stay those of the minimum-jerk reach;
- a reach may start moving (a change of mind mid-reach): then it is the
  quintic polynomial that matches position, velocity and acceleration at the
  switch and comes to rest at the new goal, so the wrist path is C2;
- physiological tremor is a seeded sum of sinusoids in 8-12 Hz with a
  sub-millimetre bound on its amplitude.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from hit_sim.errors import ConfigError

FloatArray = NDArray[np.float64]

# Peak speed of a minimum-jerk reach is this times distance / duration.
MIN_JERK_PEAK_FACTOR = 1.875
# Chosen bounds of the reach-duration model: 0.5-1.5 s for 0.2-0.6 m reaches
# (motor-control literature), peak speed never above 1.5 m/s.
MAX_REACH_PEAK_SPEED = 1.5  # [m/s]
MIN_REACH_DURATION = 0.25  # [s]
REACH_BASE_DURATION = 0.5  # [s] duration of a vanishing reach before the speed factor
REACH_DURATION_PER_M = 1.1  # [s/m]
TREMOR_BAND_HZ = (8.0, 12.0)  # physiological tremor band [Hz] (the 8-12 Hz component, Elble & Koller 1990, "Tremor")

_TIME_TOL = 1e-9  # [s] segments must join within this (chosen: a numerical tolerance)
_POS_TOL = 1e-9  # [m] (chosen: likewise)


def _vec3(value: ArrayLike, name: str) -> FloatArray:
    arr = np.array(value, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have 3 elements, got shape {np.shape(value)}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr.tolist()}")
    arr.flags.writeable = False
    return arr


def _check_duration(duration: float) -> None:
    if not (math.isfinite(duration) and duration > 0.0):
        raise ConfigError(f"duration must be a positive finite number of seconds, got {duration}")


# --- Normalised profiles -----------------------------------------------------


def min_jerk(u: float) -> tuple[float, float, float]:
    """Normalised minimum-jerk profile at phase ``u`` in [0, 1] (clamped).

    Returns ``(s, ds/du, d2s/du2)`` of ``s(u) = 10u^3 - 15u^4 + 6u^5``.
    """
    u = min(max(u, 0.0), 1.0)
    u2 = u * u
    return (
        u2 * u * (10.0 - 15.0 * u + 6.0 * u2),
        30.0 * u2 * (1.0 - u) ** 2,
        60.0 * u * (1.0 - u) * (1.0 - 2.0 * u),
    )


def bump(u: float) -> tuple[float, float, float]:
    """Normalised lateral bump ``b(u) = 64 u^3 (1 - u)^3`` and its first two derivatives.

    ``b(0.5) = 1``; value, slope and curvature vanish at ``u = 0`` and ``u = 1``.
    """
    u = min(max(u, 0.0), 1.0)
    w = 1.0 - u
    return (
        64.0 * (u * w) ** 3,
        192.0 * (u * w) ** 2 * (1.0 - 2.0 * u),
        384.0 * u * w * ((1.0 - 2.0 * u) ** 2 - u * w),
    )


def reach_duration(distance_m: float, speed_factor: float = 1.0, *,
                   max_peak_speed: float = MAX_REACH_PEAK_SPEED) -> float:
    """Duration [s] of a reach over ``distance_m`` [m] (chosen linear model).

    ``T = (0.5 s + 1.1 s/m * d) / speed_factor``, at least 0.25 s and long
    enough that the minimum-jerk peak speed ``1.875 d / T`` stays at or below
    ``max_peak_speed`` [m/s]. With speed factors 0.8-1.4 a 0.2-0.6 m reach
    takes 0.5-1.5 s and peaks at 0.3-1.5 m/s.
    """
    if not (math.isfinite(distance_m) and distance_m >= 0.0):
        raise ValueError(f"distance_m must be a non-negative finite number, got {distance_m}")
    if not (math.isfinite(speed_factor) and speed_factor > 0.0):
        raise ConfigError(f"speed_factor must be positive, got {speed_factor}")
    if not max_peak_speed > 0.0:
        raise ConfigError(f"max_peak_speed must be positive, got {max_peak_speed}")
    duration = (REACH_BASE_DURATION + REACH_DURATION_PER_M * distance_m) / speed_factor
    return max(duration, MIN_REACH_DURATION, MIN_JERK_PEAK_FACTOR * distance_m / max_peak_speed)


def bow_vector(start: ArrayLike, goal: ArrayLike, curvature: float, *,
               up_share: float = 0.7, side_sign: float = 1.0) -> FloatArray:
    """Mid-path offset [m] (3,) that makes a reach from ``start`` to ``goal`` bow.

    The offset is perpendicular to the reach and has norm ``curvature *
    distance``. It mixes "up" (world +z made perpendicular to the reach) with
    weight ``up_share`` and a horizontal sideways direction with sign
    ``side_sign``; hands lift a little and swing sideways when they reach.
    """
    if not 0.0 <= up_share <= 1.0:
        raise ConfigError(f"up_share must be in [0, 1], got {up_share}")
    p0, p1 = _vec3(start, "start"), _vec3(goal, "goal")
    delta = p1 - p0
    dist = float(np.linalg.norm(delta))
    if dist < 1e-9 or curvature == 0.0:
        return np.zeros(3)
    direction = delta / dist
    up = np.array([0.0, 0.0, 1.0]) - direction[2] * direction
    side = np.cross(direction, [0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 1e-6:  # a vertical reach: any horizontal side will do
        side = np.array([1.0, 0.0, 0.0])
    if np.linalg.norm(up) < 1e-6:
        up = np.zeros(3)
    else:
        up = up / np.linalg.norm(up)
    side = side / np.linalg.norm(side)
    mix = up_share * up + math.copysign(math.sqrt(1.0 - up_share**2), side_sign) * side
    return curvature * dist * mix / np.linalg.norm(mix)


# --- Segments ----------------------------------------------------------------


@runtime_checkable
class Segment(Protocol):
    """A time-parameterised piece of wrist motion, world frame [m], time [s].

    Outside ``[t0, t_end]`` a segment is at rest at its start or end.
    """

    t0: float
    duration: float

    @property
    def t_end(self) -> float: ...

    @property
    def start_position(self) -> FloatArray: ...

    @property
    def end_position(self) -> FloatArray: ...

    def position(self, t: float) -> FloatArray: ...

    def velocity(self, t: float) -> FloatArray: ...

    def acceleration(self, t: float) -> FloatArray: ...

    def done(self, t: float) -> bool: ...


@dataclass(frozen=True, eq=False)
class Reach:
    """A reach that ends at rest at ``goal``: a quintic in time plus a lateral bow.

    With zero start velocity and acceleration (the default) it is the
    minimum-jerk reach of Flash & Hogan; with the wrist's current velocity and
    acceleration it is the smooth retargeting of a change of mind.

    Attributes:
        t0: start time [s].
        duration: T [s] > 0.
        start, goal: positions (3,) [m].
        bow: mid-path offset (3,) [m] added as ``bow * b(u)``.
        start_velocity: (3,) [m/s]; start_acceleration: (3,) [m/s^2].
    """

    t0: float
    duration: float
    start: FloatArray
    goal: FloatArray
    bow: FloatArray = field(default_factory=lambda: np.zeros(3))
    start_velocity: FloatArray = field(default_factory=lambda: np.zeros(3))
    start_acceleration: FloatArray = field(default_factory=lambda: np.zeros(3))
    _coeffs: FloatArray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _check_duration(self.duration)
        if not math.isfinite(self.t0):
            raise ValueError(f"t0 must be finite, got {self.t0}")
        for name in ("start", "goal", "bow", "start_velocity", "start_acceleration"):
            object.__setattr__(self, name, _vec3(getattr(self, name), name))
        T = self.duration
        p0, p1 = self.start, self.goal
        v0 = self.start_velocity * T  # in phase units
        a0 = self.start_acceleration * T * T
        d = p1 - p0
        # Quintic c0 + c1 u + ... + c5 u^5 with (p, v, a) = (p0, v0, a0) at u = 0 and (p1, 0, 0) at u = 1.
        coeffs = np.stack([
            p0,
            v0,
            0.5 * a0,
            10.0 * d - 6.0 * v0 - 1.5 * a0,
            -15.0 * d + 8.0 * v0 + 1.5 * a0,
            6.0 * d - 3.0 * v0 - 0.5 * a0,
        ])
        coeffs.flags.writeable = False
        object.__setattr__(self, "_coeffs", coeffs)

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    @property
    def start_position(self) -> FloatArray:
        return self.start

    @property
    def end_position(self) -> FloatArray:
        return self.goal

    @property
    def distance(self) -> float:
        """Straight-line distance from start to goal [m]."""
        return float(np.linalg.norm(self.goal - self.start))

    def _phase(self, t: float) -> float:
        return min(max((t - self.t0) / self.duration, 0.0), 1.0)

    def position(self, t: float) -> FloatArray:
        u = self._phase(t)
        c = self._coeffs
        poly = c[0] + u * (c[1] + u * (c[2] + u * (c[3] + u * (c[4] + u * c[5]))))
        return poly + self.bow * bump(u)[0]

    def velocity(self, t: float) -> FloatArray:
        u = self._phase(t)
        c = self._coeffs
        dpoly = c[1] + u * (2.0 * c[2] + u * (3.0 * c[3] + u * (4.0 * c[4] + u * 5.0 * c[5])))
        return (dpoly + self.bow * bump(u)[1]) / self.duration

    def acceleration(self, t: float) -> FloatArray:
        u = self._phase(t)
        if u >= 1.0:
            return np.zeros(3)
        c = self._coeffs
        ddpoly = 2.0 * c[2] + u * (6.0 * c[3] + u * (12.0 * c[4] + u * 20.0 * c[5]))
        return (ddpoly + self.bow * bump(u)[2]) / self.duration**2

    def done(self, t: float) -> bool:
        return t >= self.t_end

    def peak_speed(self, n: int = 101) -> float:
        """Largest speed [m/s] over ``n`` evenly spaced samples of the reach."""
        ts = np.linspace(self.t0, self.t_end, n)
        return max(float(np.linalg.norm(self.velocity(float(t)))) for t in ts)


@dataclass(frozen=True, eq=False)
class Hold:
    """The wrist at rest at ``at`` [m] (3,) for ``duration`` [s]: a pause or hesitation."""

    t0: float
    duration: float
    at: FloatArray

    def __post_init__(self) -> None:
        _check_duration(self.duration)
        object.__setattr__(self, "at", _vec3(self.at, "at"))

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    @property
    def start_position(self) -> FloatArray:
        return self.at

    @property
    def end_position(self) -> FloatArray:
        return self.at

    def position(self, t: float) -> FloatArray:
        return self.at.copy()

    def velocity(self, t: float) -> FloatArray:
        return np.zeros(3)

    def acceleration(self, t: float) -> FloatArray:
        return np.zeros(3)

    def done(self, t: float) -> bool:
        return t >= self.t_end


@dataclass(frozen=True, eq=False)
class Dwell:
    """Fine alignment: small corrective reaches and holds that end at ``end_position``.

    ``pieces`` are contiguous :class:`Reach` / :class:`Hold` segments; build
    one with :func:`make_dwell`.
    """

    pieces: tuple[Reach | Hold, ...]
    _starts: tuple[float, ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not self.pieces:
            raise ValueError(f"a Dwell needs at least one piece, got pieces={self.pieces!r}")
        for prev, nxt in zip(self.pieces, self.pieces[1:], strict=False):
            if abs(prev.t_end - nxt.t0) > _TIME_TOL or np.any(
                np.abs(prev.end_position - nxt.start_position) > _POS_TOL
            ):
                raise ValueError(f"Dwell pieces must join: one ends at t={prev.t_end} at {prev.end_position.tolist()}, "
                                 f"the next starts at t={nxt.t0} at {nxt.start_position.tolist()}")
        object.__setattr__(self, "_starts", tuple(p.t0 for p in self.pieces))

    @property
    def t0(self) -> float:
        return self.pieces[0].t0

    @property
    def duration(self) -> float:
        return self.pieces[-1].t_end - self.pieces[0].t0

    @property
    def t_end(self) -> float:
        return self.pieces[-1].t_end

    @property
    def start_position(self) -> FloatArray:
        return self.pieces[0].start_position

    @property
    def end_position(self) -> FloatArray:
        return self.pieces[-1].end_position

    @property
    def n_corrections(self) -> int:
        """Number of corrective reaches."""
        return sum(isinstance(p, Reach) for p in self.pieces)

    def _piece(self, t: float) -> Reach | Hold:
        i = max(bisect.bisect_right(self._starts, t) - 1, 0)
        return self.pieces[i]

    def position(self, t: float) -> FloatArray:
        return self._piece(t).position(t)

    def velocity(self, t: float) -> FloatArray:
        return self._piece(t).velocity(t)

    def acceleration(self, t: float) -> FloatArray:
        return self._piece(t).acceleration(t)

    def done(self, t: float) -> bool:
        return t >= self.t_end


def make_dwell(t0: float, duration: float, start: ArrayLike, final: ArrayLike,
               rng: np.random.Generator, *, n_corrections: int = 3, jitter_m: float = 0.001,
               move_time: float = 0.2) -> Dwell:
    """Alignment dwell from ``start`` to ``final`` [m] over ``duration`` [s].

    The wrist makes ``n_corrections`` small minimum-jerk moves, each followed
    by a hold, evenly spread over the dwell. The waypoints close the initial
    error ``start - final`` quadratically, with a random miss of std
    ``jitter_m`` [m] per axis that shrinks with each correction; the last one
    lands exactly on ``final``. ``move_time`` [s] is the duration of a
    correction (capped at half a slot).
    """
    _check_duration(duration)
    if n_corrections < 0:
        raise ConfigError(f"n_corrections must be >= 0, got {n_corrections}")
    if jitter_m < 0.0:
        raise ConfigError(f"jitter_m must be >= 0, got {jitter_m}")
    if move_time <= 0.0:
        raise ConfigError(f"move_time must be positive, got {move_time}")
    p_start, p_final = _vec3(start, "start"), _vec3(final, "final")
    if n_corrections == 0:
        if np.any(np.abs(p_start - p_final) > _POS_TOL):
            raise ValueError(f"a dwell without corrections must start at its final position {p_final.tolist()}, "
                             f"got start {p_start.tolist()}")
        return Dwell((Hold(t0, duration, p_start),))
    slot = duration / n_corrections
    move = min(move_time, 0.5 * slot)
    error0 = p_start - p_final
    pieces: list[Reach | Hold] = []
    here, t = p_start, t0
    for k in range(1, n_corrections + 1):
        left = 1.0 - k / n_corrections
        target = p_final + error0 * left**2 + jitter_m * left * rng.standard_normal(3)
        if k == n_corrections:
            target = p_final
        pieces.append(Reach(t, move, here, target))
        pieces.append(Hold(t + move, slot - move, target))
        here, t = target, t + slot
    return Dwell(tuple(pieces))


# --- Tremor --------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Tremor:
    """Physiological tremor: a fixed sum of sinusoids per axis.

    ``offset(t) = sum_k a[i, k] sin(2 pi f[i, k] t + phi[i, k])`` for axis i;
    arrays have shape (3, K), amplitudes [m], frequencies [Hz], phases [rad].
    The offset norm never exceeds ``bound_m``.
    """

    frequencies_hz: FloatArray
    amplitudes_m: FloatArray
    phases_rad: FloatArray

    def __post_init__(self) -> None:
        shapes = {np.shape(self.frequencies_hz), np.shape(self.amplitudes_m), np.shape(self.phases_rad)}
        if len(shapes) != 1 or len(next(iter(shapes))) != 2 or next(iter(shapes))[0] != 3:
            raise ConfigError(f"tremor arrays must share one shape (3, K), got {sorted(shapes)}")
        for name in ("frequencies_hz", "amplitudes_m", "phases_rad"):
            arr = np.array(getattr(self, name), dtype=float)
            arr.flags.writeable = False
            object.__setattr__(self, name, arr)
        if np.any(self.amplitudes_m < 0.0):
            raise ConfigError(f"tremor amplitudes must be >= 0 [m], got {self.amplitudes_m.tolist()}")

    @classmethod
    def sample(cls, rng: np.random.Generator, amplitude_m: float, *,
               band_hz: tuple[float, float] = TREMOR_BAND_HZ, n_components: int = 3) -> Tremor:
        """Draw a tremor whose offset norm is at most ``amplitude_m`` [m].

        Frequencies are uniform in ``band_hz``, phases uniform, and each axis's
        amplitudes are random shares of ``amplitude_m / sqrt(3)``.
        """
        if not (math.isfinite(amplitude_m) and amplitude_m >= 0.0):
            raise ConfigError(f"amplitude_m must be a non-negative number of metres, got {amplitude_m}")
        lo, hi = band_hz
        if not 0.0 < lo <= hi:
            raise ConfigError(f"band_hz must satisfy 0 < lo <= hi, got {band_hz}")
        if n_components < 1:
            raise ConfigError(f"n_components must be >= 1, got {n_components}")
        freqs = rng.uniform(lo, hi, size=(3, n_components))
        phases = rng.uniform(0.0, 2.0 * math.pi, size=(3, n_components))
        shares = rng.uniform(0.5, 1.0, size=(3, n_components))
        amps = shares / shares.sum(axis=1, keepdims=True) * (amplitude_m / math.sqrt(3.0))
        return cls(freqs, amps, phases)

    @classmethod
    def none(cls) -> Tremor:
        """A tremor that is identically zero."""
        return cls(np.full((3, 1), 10.0), np.zeros((3, 1)), np.zeros((3, 1)))

    @property
    def bound_m(self) -> float:
        """Upper bound on the offset norm [m]."""
        return float(np.linalg.norm(self.amplitudes_m.sum(axis=1)))

    def offset(self, t: float) -> FloatArray:
        """Tremor displacement (3,) [m] at time ``t`` [s]."""
        arg = 2.0 * math.pi * self.frequencies_hz * t + self.phases_rad
        return (self.amplitudes_m * np.sin(arg)).sum(axis=1)

    def velocity(self, t: float) -> FloatArray:
        """Tremor velocity (3,) [m/s] at time ``t`` [s]."""
        omega = 2.0 * math.pi * self.frequencies_hz
        return (self.amplitudes_m * omega * np.cos(omega * t + self.phases_rad)).sum(axis=1)


# --- Trajectory ----------------------------------------------------------------


@dataclass(frozen=True)
class WristState:
    """Nominal wrist state at one instant: position (3,) [m], velocity (3,) [m/s], acceleration (3,) [m/s^2]."""

    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray


class Trajectory:
    """A plan of contiguous segments for the wrist, plus tremor.

    The plan starts at rest at ``start_position`` at time ``t0``; before the
    first segment and after the last one the wrist rests. The agent appends
    reaches, holds and dwells at the end of the plan, asks for the position
    at any time, and changes its mind with :meth:`retarget`, which cuts the
    plan at a time and continues smoothly (C2) towards a new goal.

    Args:
        start_position: (3,) [m].
        t0: plan start [s].
        tremor: added to :meth:`position` / :meth:`velocity`; ``None`` for none.
        max_speed: retargeting lengthens its reach until the peak speed is at most this [m/s].
    """

    def __init__(self, start_position: ArrayLike, t0: float = 0.0, *, tremor: Tremor | None = None,
                 max_speed: float = MAX_REACH_PEAK_SPEED) -> None:
        if not math.isfinite(t0):
            raise ValueError(f"t0 must be finite, got {t0}")
        if not max_speed > 0.0:
            raise ConfigError(f"max_speed must be positive, got {max_speed}")
        self._origin = _vec3(start_position, "start_position")
        self._t_origin = float(t0)
        self.tremor = tremor
        self.max_speed = float(max_speed)
        self._segments: list[Segment] = []
        self._starts: list[float] = []
        self._ends: list[float] = []  # effective end times (a cut segment ends early)

    # -- planning --
    @property
    def segments(self) -> tuple[Segment, ...]:
        """The planned segments in time order."""
        return tuple(self._segments)

    @property
    def end_time(self) -> float:
        """Time [s] at which the plan ends."""
        return self._ends[-1] if self._ends else self._t_origin

    @property
    def end_position(self) -> FloatArray:
        """Nominal position (3,) [m] at the end of the plan."""
        if not self._segments:
            return self._origin
        return self._segments[-1].position(self._ends[-1])

    def append(self, segment: Segment) -> Segment:
        """Append ``segment``; it must start where and when the plan ends (at rest)."""
        if abs(segment.t0 - self.end_time) > _TIME_TOL:
            raise ValueError(f"segment starts at t={segment.t0} but the plan ends at t={self.end_time}")
        if np.any(np.abs(segment.start_position - self.end_position) > 1e-7):
            raise ValueError(
                f"segment starts at {segment.start_position.tolist()} but the plan ends at "
                f"{self.end_position.tolist()}"
            )
        return self._push(segment)

    def cut(self, t: float) -> None:
        """Drop the plan after time ``t`` [s] (a move that takes over at ``t`` is appended next)."""
        self._cut(max(float(t), self._t_origin))

    def _push(self, segment: Segment) -> Segment:
        """Add ``segment`` at the end of the plan, unchecked (the callers make it join)."""
        self._segments.append(segment)
        self._starts.append(segment.t0)
        self._ends.append(segment.t_end)
        return segment

    def reach(self, goal: ArrayLike, duration: float, bow: ArrayLike | None = None) -> Reach:
        """Append a minimum-jerk reach from the end of the plan to ``goal`` [m]."""
        seg = Reach(self.end_time, duration, self.end_position, goal,
                    np.zeros(3) if bow is None else bow)
        self.append(seg)
        return seg

    def hold(self, duration: float) -> Hold:
        """Append a pause of ``duration`` [s] at the end of the plan."""
        seg = Hold(self.end_time, duration, self.end_position)
        self.append(seg)
        return seg

    def dwell(self, duration: float, final: ArrayLike, rng: np.random.Generator, *,
              n_corrections: int = 3, jitter_m: float = 0.001, move_time: float = 0.2) -> Dwell:
        """Append an alignment dwell to ``final`` [m] (see :func:`make_dwell`)."""
        seg = make_dwell(self.end_time, duration, self.end_position, final, rng,
                         n_corrections=n_corrections, jitter_m=jitter_m, move_time=move_time)
        self.append(seg)
        return seg

    def _cut(self, t: float) -> None:
        """Drop everything planned after time ``t`` [s] and end the active segment at ``t``."""
        while self._segments and self._starts[-1] >= t:
            self._segments.pop()
            self._starts.pop()
            self._ends.pop()
        if self._segments and self._ends[-1] > t:
            self._ends[-1] = t

    def retarget(self, t: float, goal: ArrayLike, duration: float | None = None, *,
                 speed_factor: float = 1.0, bow: ArrayLike | None = None) -> Reach:
        """Change of mind at time ``t`` [s]: drop the plan after ``t`` and reach ``goal`` [m] from there.

        The new reach starts from the nominal position, velocity and
        acceleration at ``t``, so the path is C2 at the switch. Without
        ``duration`` it is :func:`reach_duration` of the remaining distance,
        lengthened until the peak speed is at most ``max_speed``.
        """
        t_switch = max(float(t), self._t_origin)
        state = self.state(t_switch)
        self._cut(t_switch)
        goal_v = _vec3(goal, "goal")
        bow_v = np.zeros(3) if bow is None else _vec3(bow, "bow")
        auto = duration is None
        if duration is None:
            duration = reach_duration(float(np.linalg.norm(goal_v - state.position)), speed_factor,
                                      max_peak_speed=self.max_speed)
        seg = Reach(t_switch, duration, state.position, goal_v, bow_v, state.velocity, state.acceleration)
        for _ in range(20):
            if not auto or seg.peak_speed(51) <= self.max_speed:
                break
            duration *= 1.2
            seg = Reach(t_switch, duration, state.position, goal_v, bow_v, state.velocity, state.acceleration)
        return self._push(seg)  # joins with the cut plan by construction (same state at t_switch)

    def rebase(self, t: float, position: ArrayLike, pause: float, duration: float) -> None:
        """A blocked hand gives way at time ``t`` [s]: the plan after ``t`` is dropped, the wrist
        holds at ``position`` [m] (where the body is) for ``pause`` [s], then reaches in
        ``duration`` [s] for where the plan was going."""
        goal = self.end_position.copy()
        t0 = max(float(t), self._t_origin)
        self._cut(t0)
        self._push(Hold(t0, pause, _vec3(position, "position")))  # where the body is, not the plan
        self.reach(goal, duration)

    def prune(self, before: float) -> None:
        """Forget segments that ended before time ``before`` [s] (long trials)."""
        keep = 0
        while keep < len(self._segments) - 1 and self._ends[keep] < before:
            keep += 1
        if keep:
            last = self._segments[keep - 1]
            self._origin = _vec3(last.position(self._ends[keep - 1]), "origin")
            self._t_origin = self._ends[keep - 1]
            del self._segments[:keep], self._starts[:keep], self._ends[:keep]

    # -- sampling --
    def segment_at(self, t: float) -> Segment | None:
        """The segment active at time ``t`` [s], ``None`` before or after the plan."""
        if not self._segments or t < self._starts[0] or t > self._ends[-1]:
            return None
        i = max(bisect.bisect_right(self._starts, t) - 1, 0)
        return self._segments[i]

    def _locate(self, t: float) -> tuple[int, float]:
        """Index of the segment for ``t`` (-1 for none) and ``t`` clamped into its span."""
        if not self._segments:
            return -1, t
        i = max(bisect.bisect_right(self._starts, t) - 1, 0)
        return i, min(max(t, self._starts[i]), self._ends[i])

    def state(self, t: float) -> WristState:
        """Nominal (tremor-free) state at ``t`` [s]; at rest outside the plan."""
        i, tc = self._locate(t)
        if i < 0:
            return WristState(self._origin.copy(), np.zeros(3), np.zeros(3))
        seg = self._segments[i]
        if tc != t:
            return WristState(seg.position(tc), np.zeros(3), np.zeros(3))
        return WristState(seg.position(t), seg.velocity(t), seg.acceleration(t))

    def nominal_position(self, t: float) -> FloatArray:
        """Position (3,) [m] at ``t`` [s] without tremor."""
        i, tc = self._locate(t)
        return self._origin.copy() if i < 0 else self._segments[i].position(tc)

    def position(self, t: float) -> FloatArray:
        """Wrist position (3,) [m] at ``t`` [s], tremor included."""
        p = self.nominal_position(t)
        return p if self.tremor is None else p + self.tremor.offset(t)

    def velocity(self, t: float) -> FloatArray:
        """Wrist velocity (3,) [m/s] at ``t`` [s], tremor included."""
        i, tc = self._locate(t)
        v = np.zeros(3) if i < 0 or tc != t else self._segments[i].velocity(t)
        return v if self.tremor is None else v + self.tremor.velocity(t)

    def done(self, t: float) -> bool:
        """Whether the plan has ended by time ``t`` [s]."""
        return t >= self.end_time

    def sample(self, times: Sequence[float] | FloatArray) -> FloatArray:
        """Positions (n, 3) [m] at ``times`` (n,) [s], tremor included."""
        return np.array([self.position(float(t)) for t in times]).reshape(-1, 3)
