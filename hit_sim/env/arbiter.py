"""The one writer of the arm's command: who drives the six joint actuators, in what precedence.

The arm's actuators are velocity servos whose set points integrate their rates
(:mod:`hit_sim.robot.ur5e_model`): the command is the set points ``act`` and
their rates ``ctrl``. Several parts of the loop want the arm (the tick's IK, the
guided admittance every physics step, the push's force test,
the protective stops); each *proposes* a command to the :class:`ArmArbiter`, and
the arbiter alone writes ``act`` and ``ctrl``, once before each physics step
(:meth:`ArmArbiter.commit`), the proposal of highest precedence (:class:`Claim`)
winning. The precedence, highest first:

1. ``PROTECTIVE_STOP``: a contact with the person above its share of the body
   region's ISO/TS 15066 limit. It *holds* the arm for its hold time: every
   command proposed meanwhile is replaced by the stop.
2. ``SSM_STOP``: the separation monitor's protective stop, decided at the tick or, between
   ticks, at the controller's 500 Hz (``SeparationStopHook``).
3. ``PUSH``: the force-controlled push. Its motion is the tick's IK rates
   toward the push target; when its force test ends it, the arm stops at once.
   While it runs it holds the arm: the guided admittance waits (the push's own
   force test watches the same F/T signal).
4. ``GUIDED``: the guided admittance's set-point rates, every physics step.
5. ``IK``: the tick's IK rates (mink's joint velocities, ramped at URScript's
   accelerations).

A stop at once outranks a ramp to zero, and any stop outranks a motion. A
lower claim that a higher one holds leaves the arm alone (:meth:`ArmArbiter.waits`).
Of two proposals of one claim before a step, the later stands.

A command is one of three kinds: ``STOP`` (the set points and their rates
zeroed, as a protective stop), ``RATES`` (the rates written, the set points left
to integrate them) and ``BRAKE`` (rates that ramp the set points to zero within
the given accelerations, computed when written from the set points and the TCP
Jacobian then). A stop is decided when its test runs (after a physics step, or
at the tick) and written with the next step's command: until then
:meth:`ArmArbiter.set_points` gives the set points as the stop leaves them
(zero), for whoever computes a command from them. A new tick's command replaces
the rates its last step left proposed (:meth:`ArmArbiter.new_tick`); a stop
then still zeroes the set points the tick's command ramps from.
"""

from __future__ import annotations

import enum
import math

import mujoco
import numpy as np

from hit_sim.robot.controller import ArmIndices, apply_joint_velocities, ramp_rates

__all__ = ["ArmArbiter", "Claim", "Kind"]


class Claim(enum.IntEnum):
    """Who proposes the arm's command; a lower value takes precedence."""

    PROTECTIVE_STOP = 0
    SSM_STOP = 1
    PUSH = 2
    GUIDED = 3
    IK = 4


class Kind(enum.Enum):
    """What a command does to the set points (module docstring)."""

    STOP = "stop"
    RATES = "rates"
    BRAKE = "brake"


class ArmArbiter:
    """Resolves the proposals for the arm's command and writes the winner (module docstring).

    Args:
        model: the work cell.
        arm: the arm's actuator, qpos and qvel indices.
        tcp_site: the TCP site's id (a brake's ramp bounds the TCP's acceleration).
    """

    def __init__(self, model: mujoco.MjModel, arm: ArmIndices, tcp_site: int) -> None:
        self.arm = arm
        self.tcp_site = tcp_site
        self.writes = 0  # commands written (for the benchmark and the tests)
        self.last: Claim | None = None  # the claim whose command was written last
        self._holds: dict[Claim, float] = {}  # claim -> physics time it holds the arm until [s]
        self._claim: Claim | None = None  # the best proposal since the last commit ...
        self._kind = Kind.STOP
        self._value: np.ndarray | tuple[float, float] | None = None  # ... its rates or accelerations
        self._zero = False  # a stop decided since the last commit: the set points go to zero
        self._jac = np.zeros((3, model.nv))

    # -- holds ------------------------------------------------------------------------
    def hold(self, claim: Claim, until: float = math.inf) -> None:
        """``claim`` holds the arm until physics time ``until`` [s] (or until :meth:`release`)."""
        self._holds[claim] = until

    def release(self, claim: Claim) -> None:
        """``claim`` no longer holds the arm."""
        self._holds.pop(claim, None)

    def held_until(self, claim: Claim) -> float:
        """Physics time [s] until which ``claim`` holds the arm (-inf if it does not)."""
        return self._holds.get(claim, -math.inf)

    def holds(self, claim: Claim, t: float) -> bool:
        """Whether ``claim`` holds the arm at physics time ``t`` [s]."""
        until = self._holds.get(claim)
        return until is not None and t < until

    def waits(self, claim: Claim, t: float) -> bool:
        """Whether a claim of higher precedence than ``claim`` holds the arm at ``t`` [s]: a hook
        proposing for ``claim`` leaves the arm alone then."""
        return any(c < claim and t < until for c, until in self._holds.items())

    # -- proposals --------------------------------------------------------------------
    def stop(self, claim: Claim) -> None:
        """Propose the set points and their rates zeroed (the set points as :meth:`set_points` gives
        them from now on)."""
        self._zero = True
        self._propose(claim, Kind.STOP, None)

    def rates(self, claim: Claim, rates: np.ndarray) -> None:
        """Propose the set-point rates (6,) [rad/s^2]."""
        self._propose(claim, Kind.RATES, rates)

    def brake(self, claim: Claim, joint_accel: float, tool_accel: float) -> None:
        """Propose a ramp of the set points to zero at most at ``joint_accel`` [rad/s^2] on a joint
        and ``tool_accel`` [m/s^2] at the TCP, over one physics step (URScript's ``stopl(a)``)."""
        self._propose(claim, Kind.BRAKE, (joint_accel, tool_accel))

    def _propose(self, claim: Claim, kind: Kind, value: np.ndarray | tuple[float, float] | None) -> None:
        if self._claim is None or claim <= self._claim:
            self._claim, self._kind, self._value = claim, kind, value

    def new_tick(self) -> None:
        """A tick's command comes: the rates the last step left proposed give way to it (a stop still
        zeroes the set points)."""
        self._claim = None

    def set_points(self, data: mujoco.MjData) -> np.ndarray:
        """The arm's set points (6,) [rad/s] as the next commit leaves them before it writes rates:
        zero after a stop, else as they are (a copy)."""
        return np.zeros(6) if self._zero else data.act[self.arm.act]

    # -- the one write ----------------------------------------------------------------
    def commit(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Write the command for the coming physics step: the set points zeroed after a stop, and the
        rates of the winning proposal since the last commit, if any (a protective stop that holds at
        ``data.time`` replaces a lower one with the stop)."""
        claim, zero = self._claim, self._zero
        if claim is None and not zero:
            return
        self._claim, self._zero = None, False
        kind, value = (self._kind, self._value) if claim is not None else (Kind.STOP, None)
        if claim is not None and claim > Claim.PROTECTIVE_STOP and self.holds(Claim.PROTECTIVE_STOP,
                                                                           float(data.time)):
            claim, kind = Claim.PROTECTIVE_STOP, Kind.STOP
        arm = self.arm
        if zero or kind is Kind.STOP:
            apply_joint_velocities(data, arm, np.zeros(6))
        if kind is Kind.RATES:
            data.ctrl[arm.actuators] = value
        elif kind is Kind.BRAKE:
            joint_accel, tool_accel = value  # type: ignore[misc]
            mujoco.mj_jacSite(model, data, self._jac, None, self.tcp_site)
            data.ctrl[arm.actuators] = ramp_rates(np.zeros(6), data.act[arm.act], self._jac[:, arm.qvel],
                                                  model.opt.timestep, joint_accel, tool_accel)
        self.writes += 1
        self.last = claim
