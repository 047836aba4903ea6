"""A person at the mouse in place of the scripted human (``python -m hit_sim.view --drive``).

:class:`PuppetHuman` offers the interface the environment reads from the
simulated human (:class:`hit_sim.human.agent.HumanAgent`), but its wrist follows
a target that the viewer sets from the mouse. There is no script, so there is
no ground truth: its intention labels are -1 (unknown) and a trial's tracking
accuracies are then ``None``. It never holds the gripper through the coupling
spring; its hand touches the robot only by contact.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.human.body import HumanBody
from hit_sim.human.robot_view import RobotView

UNKNOWN = -1  # intention label of a person whose intention nobody scripted
# The dragged wrist moves toward the mouse's point at most this fast (chosen: the fast end of
# human reaching speeds, so a mouse jump becomes a reach rather than a teleport).
MAX_WRIST_SPEED = 1.5  # [m/s]


@dataclass
class PuppetState:
    done: bool = False  # a person at the mouse never gives up; closing the viewer ends the run


class PuppetHuman:
    """The human's wrist (mocap body ``human_wrist``) driven toward :attr:`target` [m], world frame.

    Args:
        model: the work cell.
        shoulder: (3,) the person's right shoulder [m]; the forearm points away from it.
        max_speed: the wrist's speed limit toward the target [m/s].
    """

    def __init__(self, model: mujoco.MjModel, shoulder: tuple[float, float, float],
                 max_speed: float = MAX_WRIST_SPEED) -> None:
        self.body = HumanBody(model, shoulder)
        self.hand_body = self.body.hand_body
        self.mocap = self.body.mocap
        self.max_speed = max_speed
        self.state = PuppetState()
        self.adjustments = [0] * C.NUM_PARTS
        self.guiding = False
        self.gt_low = UNKNOWN
        self.gt_high = UNKNOWN
        self.target: np.ndarray | None = None
        self._pos: np.ndarray | None = None
        self._t = 0.0

    def set_target(self, position: np.ndarray) -> None:
        """Where the wrist should go (3,) [m] (the mouse's point)."""
        self.target = np.array(position, dtype=float)

    def tick(self, t: float, data: mujoco.MjData, view: RobotView) -> list:
        """Move the wrist toward the target, at most ``max_speed`` since the last tick; a person at
        the mouse does nothing else (no actions)."""
        if self._pos is None:
            self._pos = data.mocap_pos[self.mocap].copy()
        if self.target is not None:
            step = self.target - self._pos
            dist = float(np.linalg.norm(step))
            reach = self.max_speed * max(t - self._t, 0.0)
            self._pos = self.target.copy() if dist <= reach else self._pos + step * (reach / dist)
        self._t = t
        return []

    def wrist_position(self, t: float) -> np.ndarray:
        """The wrist (3,) [m]: where the last tick moved it (the forearm then points away from the
        shoulder)."""
        if self._pos is None:
            raise RuntimeError("wrist_position() needs a tick() first")
        return self._pos

    def wrist_between(self, t: float, t0: float, t1: float) -> np.ndarray:
        return self.wrist_position(t)


__all__ = ["MAX_WRIST_SPEED", "UNKNOWN", "PuppetHuman"]
