"""Guiding the robot by hand (guidance ``recovery`` and ``always``): reaching for the gripper as it
moves, taking hold of it, the aimed guided move through the admittance the person has learned
(Fitts' time, :mod:`hit_sim.human.guiding`), the corrections by what the person sees of the TCP,
and letting go."""

from __future__ import annotations

import dataclasses
from collections.abc import Generator

import numpy as np

from hit_sim.cell.coupling import hold_point
from hit_sim.constants import COEXISTENCE_MODE as COEXISTENCE
from hit_sim.constants import COOPERATION_MODE as COOPERATION
from hit_sim.constants import FAILURE_RECOVERY_LABEL as FAILURE_RECOVERY
from hit_sim.constants import PREP_LABEL as PREP
from hit_sim.human.actions import HoldGripper, LetGo
from hit_sim.human.guiding import GuidedMove, effort_duration, fitts_time
from hit_sim.human.robot_view import AT_REST_SPEED
from hit_sim.vec import norm

GRIP_DISTANCE = 0.02  # [m] the hand closes on the gripper within this of its hold point (chosen: the handle's size)
GRIP_PATIENCE = 3.0  # the hand chases the gripper for this many times the subject's patience (chosen)
GRIP_RETARGET_LEAD = 0.05  # [s] re-aim the reach for the gripper this long before it ends ... (chosen)
GRIP_RETARGET_DISTANCE = 0.02  # [m] ... or when the gripper moved this far from its goal (chosen)
GRIP_MIN_REACH_TIME = 0.3  # [s] shortest reach for the gripper (chosen)
# The tolerances: the TCP over a part's axis within the insertion's capture (the 1.5 mm chamfer
# capture each side, insertion.capture_tolerance) ...
GUIDE_TOLERANCE = 0.003  # [m] (W, a full width)
# ... and the transport's end, where the descent onto the part begins or the robot takes over,
# within a centimetre in height (chosen: the height the descent then covers is not critical).
GUIDE_HEIGHT_TOLERANCE = 0.01  # [m]
# A person corrects an ongoing move by what they see after a visual feedback delay: online
# corrections of a reach begin 100-150 ms after the error appears (Prablanc & Martin 1992, target
# jumps; the upper end taken). So the person looks every GUIDE_LOOK_INTERVAL, and re-aims by the
# TCP's error seen then once the TCP has come to rest and the last corrective move has ended.
GUIDE_LOOK_INTERVAL = 0.15  # [s]
GUIDE_CORRECTION = 1.0  # share of the seen TCP error the hand re-aims by (chosen: the whole error)
GUIDE_STUCK_MOTION = 0.0003  # [m] a correction that moved the TCP less than this did not move it (chosen)
# The hand leans in when the robot does not give (the admittance's dead band swallows a small pull):
# its re-aim grows by this per look that did not move the TCP ... (chosen)
GUIDE_GAIN_GROWTH = 1.5
GUIDE_MAX_GAIN = 4.0  # ... up to this (chosen)
GUIDE_TIME_LIMIT = 6.0  # [s] the human stops fine-positioning after this long (chosen)
READY_HEIGHT = 0.06  # [m] HIT: the ready-to-push TCP height above the part's top, where the robot takes over (chosen)
PRESS_APPROACH_HEIGHT = 0.02  # [m] cooperation: the transport ends this far above the part; the descent follows (chosen)
LET_GO_BACK = 0.10  # [m] after letting go of the gripper the hand moves this far toward the human ... (chosen)
LET_GO_UP = 0.06  # [m] ... and this much up ... (chosen)
LET_GO_TIME = 0.4  # [s] ... in this long (chosen)


class Guide:
    """The person's guiding routine (a mixin of :class:`hit_sim.human.agent.HumanAgent`)."""

    def _guide(self, i: int, *, push: bool) -> Generator[None, None, None]:
        """Take hold of the gripper and guide the TCP to part ``i`` (and press it home, if ``push``).

        The hand reaches for the hold point on the gripper's side (it moves with the robot, so the
        reach is re-aimed), closes on it (the coupling spring engages at zero stretch) and moves
        the hold point where it would be with the TCP over the part: ``READY_HEIGHT`` above its
        top for the robot's own push (``push`` False), ``PRESS_APPROACH_HEIGHT`` above it for the
        hand's press; the robot's admittance follows the spring. The move
        (:meth:`_guided_move`) lasts Fitts' time for its distance and ``GUIDE_TOLERANCE``, or what
        the subject's force allows, the hand pulling with what the TCP's path needs; then the hand
        corrects what it sees of the TCP's error every ``GUIDE_LOOK_INTERVAL`` (:meth:`_correct`).
        With ``push`` the hand then comes down onto the part and presses it home (:meth:`_press`).
        """
        assert self.robot.view is not None
        body = self.body
        self.state.low, self.state.high = FAILURE_RECOVERY, COOPERATION
        self._sync()
        t_limit = self._t + GRIP_PATIENCE * self.subject.patience
        while self._t < t_limit:
            hold = hold_point(self._data, self.grasp_site)
            if norm(body.palm(self._data) - hold) < GRIP_DISTANCE:
                break
            target = body.wrist_for_palm(np.array(hold))
            if (self._t >= self.traj.end_time - GRIP_RETARGET_LEAD
                    or norm(target - self.traj.end_position) > GRIP_RETARGET_DISTANCE):
                self._sync()
                dist = norm(target - self.traj.position(self._t))
                self.traj.retarget(self._t, target, max(self.subject.reach_time(dist), GRIP_MIN_REACH_TIME))
            yield
        else:
            self.state.low, self.state.high = PREP, COEXISTENCE
            return  # the robot never came within reach: the human gives up on guiding
        self._sync()
        self._grip(i)
        top = self.insertion.part_top(self._data, i)
        goal = top + [0.0, 0.0, PRESS_APPROACH_HEIGHT if push else READY_HEIGHT]
        yield from self._guided_move(goal)
        yield from self._correct(goal, xy_tolerance=GUIDE_TOLERANCE / 2, z_tolerance=GUIDE_HEIGHT_TOLERANCE,
                                 at_rest=not push)  # the press's descent may begin while the TCP settles in height
        if push:
            yield from self._press(i, top)
        self._release(i)
        u = body.toward_human(self.robot.view.grasp)
        yield from self._move(self.traj.end_position + LET_GO_BACK * np.append(u, 0.0) + [0, 0, LET_GO_UP],
                              LET_GO_TIME)
        self.state.low, self.state.high = PREP, COEXISTENCE

    def _fitts_time(self, distance: float, width: float) -> float:
        """Fitts' time [s] of an aimed move over ``distance`` [m] to a target ``width`` [m] wide, for
        this subject (:func:`hit_sim.human.guiding.fitts_time` at its speed factor)."""
        return fitts_time(distance, width, self.subject.speed_factor)

    def _hand_goal(self, tcp_goal: np.ndarray) -> np.ndarray:
        """The wrist that puts the hold point where it is with the TCP at ``tcp_goal`` (3,) [m] (the
        grip's offset from the TCP as the hand feels it now)."""
        assert self.robot.view is not None
        offset = np.array(hold_point(self._data, self.grasp_site)) - self.robot.view.tcp
        return self.body.wrist_for_palm(tcp_goal + offset)

    def _guided_move(self, tcp_goal: np.ndarray, width: float = GUIDE_TOLERANCE) -> Generator[None, None, None]:
        """One aimed move of the hand that brings the TCP to ``tcp_goal`` (3,) [m], to its end: a
        :class:`GuidedMove` through the learned admittance (``device``), in Fitts' time for ``width``
        [m] or, where that would ask more than the subject's largest guiding force, the time that
        force allows; without ``device`` a minimum-jerk reach of the wrist in Fitts' time."""
        self._plan_guided(tcp_goal, width)
        yield from self._wait_until(self.traj.end_time)

    def _plan_guided(self, tcp_goal: np.ndarray, width: float) -> None:
        """Plan the guided move of :meth:`_guided_move` from now (the plan's end)."""
        assert self.robot.view is not None
        self._sync()
        tcp = self.robot.view.tcp.copy()
        dist = norm(tcp_goal - tcp)
        duration = self._fitts_time(dist, width)
        if self.device is None:
            self.traj.reach(self._hand_goal(tcp_goal), duration)
            return
        mass, damping, deadband = self.device
        sub = self.subject
        duration = max(duration, effort_duration(dist, mass, damping + sub.guide_damping,
                                                 sub.guide_force_limit - deadband))
        self.traj.cut(self._t)  # the move takes over from what the hand was doing
        hold = np.array(hold_point(self._data, self.grasp_site))
        stretch0 = self.body.palm_for_wrist(self.traj.end_position) - hold
        move = GuidedMove(self._t, duration, tcp, np.array(tcp_goal, float), hold - tcp, stretch0, mass, damping,
                          deadband, sub.guide_stiffness, sub.guide_damping, self.body)
        self.traj.append(dataclasses.replace(move, start_fix=self.traj.end_position - move.position(self._t)))

    def _correct(self, tcp_goal: np.ndarray, *, xy_tolerance: float, z_tolerance: float,
                 at_rest: bool) -> Generator[None, None, None]:
        """Correct the TCP onto ``tcp_goal`` (3,) [m] within ``xy_tolerance`` across and ``z_tolerance``
        in height [m], until it rests (with ``at_rest``) or at least no longer moves across, for at
        most ``GUIDE_TIME_LIMIT``.

        The human looks every ``GUIDE_LOOK_INTERVAL``: while the TCP still moves, or the hand's last
        corrective move has not ended, it watches; once the TCP has come to rest off the goal, the
        hand re-aims by the error in a corrective move of Fitts' time (leaning in while the TCP
        does not give)."""
        assert self.robot.view is not None
        t_limit = self._t + GUIDE_TIME_LIMIT
        gain, last_err = GUIDE_CORRECTION, None
        while self._t < t_limit:
            err = tcp_goal - self.robot.view.tcp
            settled = self.robot.at_rest if at_rest else norm(self.robot.tcp_velocity[:2]) < AT_REST_SPEED
            if norm(err[:2]) < xy_tolerance and abs(err[2]) < z_tolerance and settled:
                return
            if self.robot.at_rest and self._t >= self.traj.end_time - 1e-9:
                stuck = last_err is not None and norm(err - last_err) < GUIDE_STUCK_MOTION
                gain = min(gain * GUIDE_GAIN_GROWTH, GUIDE_MAX_GAIN) if stuck else GUIDE_CORRECTION
                last_err = err
                self._plan_guided(self.robot.view.tcp + gain * err, GUIDE_TOLERANCE)
            yield from self._wait_until(self._t + GUIDE_LOOK_INTERVAL)

    def _grip(self, i: int) -> None:
        self._actions.append(HoldGripper(i))
        self.state.guiding = True
        self.events.record(self._t, "grip", i)

    def _release(self, i: int) -> None:
        self._sync()
        self._actions.append(LetGo(i))
        self.state.guiding = False
        self.events.record(self._t, "release", i)


__all__ = ["Guide"]
