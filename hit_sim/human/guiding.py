"""The guiding hand's motor model: how long an aimed guided move takes, and how the hand pulls.

A person who guides the admittance-controlled robot makes aimed moves of the TCP (Fitts' law sets
their time) and pulls through the hand coupling with the force each move's path needs
(:class:`GuidedMove`), within the force the subject can give (:func:`effort_duration`). The agent
(:class:`hit_sim.human.agent.HumanAgent`) plans its guiding routine with these;
``docs/models.md``, "Guidance", describes the routine and its sources.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from hit_sim.human.body import HumanBody
from hit_sim.human.motion import min_jerk

__all__ = ["FD_STEP", "FITTS_IP", "GuidedMove", "effort_duration", "fitts_time"]

# The guided moves' durations follow Fitts' law, MT = log2(2 D / W) / IP, for the distance D and
# the tolerance W the move must meet, with Fitts' index of performance (Fitts 1954, reciprocal
# tapping: about 10 bits/s, and hardly lower with a 1 lb stylus than with a 1 oz one), over the
# subject's speed factor (GuidedMove: the hand pulls the TCP along that move's path). Moves of less
# than one bit take one bit's time.
FITTS_IP = 10.0  # [bit/s]


def fitts_time(distance: float, width: float, speed_factor: float = 1.0) -> float:
    """Fitts' time [s] of an aimed move over ``distance`` [m] to a target ``width`` [m] wide:
    ``log2(2 D / W)`` bits (one at the least) at ``FITTS_IP`` times ``speed_factor``."""
    bits = max(1.0, math.log2(2.0 * distance / width)) if distance > 0.0 else 1.0
    return bits / (FITTS_IP * speed_factor)


@dataclass(frozen=True, eq=False)
class GuidedMove:
    """The wrist of a hand that moves the guided TCP along a minimum-jerk path (a
    :class:`~hit_sim.human.motion.Segment`).

    A person who guides an admittance-controlled robot learns its dynamics, as people learn a
    tool's or a force field's (Shadmehr & Mussa-Ivaldi 1994): the hand pulls with the force the
    planned TCP motion needs, ``F = M a + D v`` (the admittance's mass and damping) plus its dead
    band along ``F``, through the coupling spring ``k`` and its damping ``c`` on the hold point's
    velocity. So the palm leads the hold point by ``(F + c v) / k`` along the TCP's minimum-jerk
    path from ``tcp_start`` to ``tcp_goal``. The stretch the hand had when the move began, and
    ``start_fix`` (what puts the first wrist exactly where the plan was: the posture's fixed point
    is found to within a millimetre), fade out over the move. Velocity and acceleration are central
    differences of the position (the wrist follows from the palm through the posture).
    """

    t0: float
    duration: float
    tcp_start: np.ndarray
    tcp_goal: np.ndarray
    hold_offset: np.ndarray  # (3,) [m] the hold point's offset from the TCP
    stretch0: np.ndarray  # (3,) [m] the palm's offset from the hold point when the move begins
    mass: float  # [kg] the admittance's
    damping: float  # [N s/m]
    deadband: float  # [N]
    stiffness: float  # [N/m] the hand coupling's ...
    coupling_damping: float  # [N s/m] ... and its damping
    body: HumanBody
    start_fix: np.ndarray = field(default_factory=lambda: np.zeros(3))  # (3,) [m]

    @property
    def t_end(self) -> float:
        return self.t0 + self.duration

    def palm(self, t: float) -> np.ndarray:
        """The palm (3,) [m] at time ``t`` [s]."""
        s, ds, dds = min_jerk((t - self.t0) / self.duration)
        d = self.tcp_goal - self.tcp_start
        velocity = d * (ds / self.duration)
        force = d * (self.mass * dds / self.duration**2) + self.damping * velocity
        f = float(np.linalg.norm(force))
        if f > 0.0:
            force = force * (1.0 + self.deadband / f)
        pull = force + self.coupling_damping * velocity  # what the spring must give: the hand's damping drags
        return self.tcp_start + s * d + self.hold_offset + pull / self.stiffness + (1.0 - s) * self.stretch0

    @property
    def start_position(self) -> np.ndarray:
        return self.position(self.t0)

    @property
    def end_position(self) -> np.ndarray:
        return self.position(self.t_end)

    def position(self, t: float) -> np.ndarray:
        t = min(max(t, self.t0), self.t_end)
        s = min_jerk((t - self.t0) / self.duration)[0]
        return self.body.wrist_for_palm(self.palm(t)) + (1.0 - s) * self.start_fix

    def velocity(self, t: float) -> np.ndarray:
        h = FD_STEP
        return (self.position(t + h) - self.position(t - h)) / (2.0 * h)

    def acceleration(self, t: float) -> np.ndarray:
        h = FD_STEP
        return (self.position(t + h) - 2.0 * self.position(t) + self.position(t - h)) / (h * h)

    def done(self, t: float) -> bool:
        return t >= self.t_end


FD_STEP = 0.005  # [s] central differences of a GuidedMove's wrist (chosen: about a seventh of a 30 Hz tick)


def effort_duration(distance: float, mass: float, damping: float, force: float) -> float:
    """The shortest duration [s] of a minimum-jerk move over ``distance`` [m] whose force
    ``M a + D v`` (``mass`` [kg], ``damping`` [N s/m]) stays within ``force`` [N]."""
    if distance <= 0.0 or force <= 0.0:
        return 0.0
    profile = np.array([min_jerk(u)[1:] for u in np.linspace(0.0, 1.0, 41)])  # (ds/du, d2s/du2)
    ds, dds = profile[:, 0], profile[:, 1]
    lo, hi = 1e-3, 60.0
    for _ in range(40):  # bisection: the peak force falls with the duration
        t = 0.5 * (lo + hi)
        peak = float(np.max(np.abs(distance * (mass * dds / t**2 + damping * ds / t))))
        lo, hi = (t, hi) if peak > force else (lo, t)
    return hi
