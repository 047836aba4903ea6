"""What the person does, as :meth:`hit_sim.human.agent.HumanAgent.tick` returns it: the cell's person hook
(:class:`hit_sim.env.substeps.HumanHook`) applies each to the physics."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["CarryPart", "GripPart", "HoldGripper", "HumanAction", "LetGo", "PlacePart"]


# -- what the person does (HumanAgent.tick returns these; the cell's person hook applies them) --
@dataclass(frozen=True)
class GripPart:
    """Take hold of male ``part`` (0-based) where it lies: it is welded to the hand as it is."""

    part: int


@dataclass(frozen=True)
class CarryPart:
    """Carry male ``part`` with its frame at ``position`` (3,) [m], square to its female (every tick)."""

    part: int
    position: np.ndarray


@dataclass(frozen=True)
class PlacePart:
    """Let go of male ``part`` over its female, ``error`` (2,) [m] off its aligned pose and turned by
    ``yaw`` [rad]."""

    part: int
    error: np.ndarray
    yaw: float


@dataclass(frozen=True)
class HoldGripper:
    """Take hold of the gripper (to guide the robot to ``part``): the hand coupling engages."""

    part: int


@dataclass(frozen=True)
class LetGo:
    """Let go of the gripper (after guiding the robot to ``part``)."""

    part: int


HumanAction = GripPart | CarryPart | PlacePart | HoldGripper | LetGo
