"""Pressing a part home through the robot (the cooperation baseline): the light touch-down, the push
after a tactile reaction with a brisk force rise, and the release once the pair latches."""

from __future__ import annotations

from collections.abc import Generator

import numpy as np

from hit_sim import constants as C
from hit_sim.cell.insertion import PartState
from hit_sim.human.robot_view import AT_REST_SPEED
from hit_sim.human.routine.guide import GUIDE_TOLERANCE

# The descent aims this far into the part's top, so the gripper comes to rest on it under a light
# touch (chosen: a few newtons through the subjects' 250-600 N/m hand) ...
PRESS_AIM_DEPTH = 0.01  # [m]
# ... and the hand feels it resting there once the TCP has stopped within this of the contact (chosen).
PRESS_TOUCH_HEIGHT = 0.002  # [m]
# The press: the hand aims this many limit-stretches of the coupling past the contact, so its
# force rises to the subject's limit (chosen: pushing as hard as it can) ...
PUSH_EFFORT = 1.5
# ... in the time a brisk isometric force pulse takes to its peak (Gordon & Ghez 1987: 0.1-0.2 s;
# the middle taken) ...
PRESS_RISE_TIME = 0.15  # [s]
# ... and it stops pushing once it feels the pair latch, a simple reaction to a touch later
# (simple reaction times to a tactile stimulus are about 0.15 s: Welford 1980).
TACTILE_REACTION = 0.15  # [s]
PUSH_TIME_LIMIT = 3.0  # [s] longest press before the human gives up on a push (chosen)


class Press:
    """The person's press through the robot (a mixin of :class:`hit_sim.human.agent.HumanAgent`)."""

    def _press(self, i: int, top: np.ndarray) -> Generator[None, None, None]:
        """Cooperation baseline: bring the gripper down onto part ``i`` (top ``top`` (3,) [m]) and press
        it home.

        The hand comes down, in Fitts' time for the height and ``GUIDE_TOLERANCE``, to where the
        fingertips would be ``PRESS_AIM_DEPTH`` into the part's top: the gripper meets the part
        with a light touch. Once it feels the gripper rest on the part (a simple reaction,
        ``TACTILE_REACTION``, after the TCP stopped on it) it pushes: it aims ``PUSH_EFFORT``
        limit-stretches of the coupling further down over ``PRESS_RISE_TIME``, so its force rises
        to the subject's limit, and keeps pushing until the pair latches (or the part is knocked
        out of alignment, or ``PUSH_TIME_LIMIT``); ``TACTILE_REACTION`` after the latch it stops
        pushing.
        """
        assert self.robot.view is not None
        contact = top + [0.0, 0.0, C.TCP_TO_FINGERTIP]  # the TCP with the fingertips on the part's top
        self._plan_guided(contact - [0.0, 0.0, PRESS_AIM_DEPTH], GUIDE_TOLERANCE)
        wrist_aim = self.traj.end_position.copy()
        t_limit = self._t + PUSH_TIME_LIMIT
        while self._t < t_limit and not (self.robot.view.tcp[2] < contact[2] + PRESS_TOUCH_HEIGHT
                                         and self.robot.tcp_velocity[2] > -AT_REST_SPEED):
            yield  # coming down: the gripper has not come to rest on the part yet
        yield from self._wait_until(self._t + TACTILE_REACTION)
        stretch = PUSH_EFFORT * self.subject.guide_force_limit / self.subject.guide_stiffness
        self._sync()
        self.traj.retarget(self._t, wrist_aim - [0.0, 0.0, stretch], PRESS_RISE_TIME)
        t_limit = self._t + PRESS_RISE_TIME + PUSH_TIME_LIMIT
        while self._t < t_limit:
            state = self.insertion.state[i]
            if state == PartState.ASSEMBLED:
                break
            if state == PartState.PLACED and not self.insertion.is_seated(self._data, i):
                break  # knocked out of alignment: the push failed
            yield
        yield from self._wait_until(self._t + TACTILE_REACTION)
        self._sync()
        self.traj.retarget(self._t, self.body.wrist_for_palm(self.body.palm(self._data)), PRESS_RISE_TIME)
        yield from self._wait_until(self.traj.end_time)


__all__ = ["Press"]
