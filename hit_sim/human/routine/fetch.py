"""Fetching a part and aligning it: the hand goes to the preparation area, picks the part, carries it
to its region (maybe turning from another region first), waits while the robot works where it must
go, aligns the part in a dwell of small corrections and lets go; a re-alignment takes hold of the
part where it lies. All the script's geometry and timing here are chosen: clearances of a few
millimetres to centimetres over parts 2-3 cm tall, and phases of a brisk pick and place, a few
tenths of a second each."""

from __future__ import annotations

from collections.abc import Generator

import numpy as np

from hit_sim.cell.insertion import PartState
from hit_sim.constants import PREP_LABEL as PREP
from hit_sim.human.actions import GripPart, PlacePart

PALM_ABOVE_PART = 0.012  # [m] palm centre above the top of a held part
HOVER_HEIGHT = 0.05  # [m] the hand arrives at a region this much above its grip pose
PLACE_CLEARANCE = 0.001  # [m] the palm's grip pose over an aligned part sits this much higher
FETCH_ABOVE = 0.04  # [m] the hand comes down onto a part in the preparation area from this high
GRASP_REACH_TIME = 0.35  # [s] the last few centimetres onto a part
GRASP_TIME = 0.25  # [s] the fingers close on a part
PICK_LIFT = 0.05  # [m] a picked part is lifted this much ...
PICK_LIFT_TIME = 0.35  # [s] ... in this long
REGRIP_REACH_TIME = 0.4  # [s] onto a misaligned part, to re-align it
PLACE_YAW_STD = np.deg2rad(1.0)  # [rad] yaw error of a placed part
RELEASE_LIFT = 0.06  # [m] the hand rises this much after letting go of a part ...
RELEASE_LIFT_TIME = 0.3  # [s] ... in this long
WATCH_INTERVAL = 0.2  # [s] the human looks again after this long while waiting


class FetchAndAlign:
    """The person's fetch-and-align routine (a mixin of :class:`hit_sim.human.agent.HumanAgent`, whose
    motion primitives and state it uses)."""

    def _fetch(self, i: int) -> Generator[None, None, None]:
        above = self._part_grip_pose(i) + [0, 0, FETCH_ABOVE]
        yield from self._reach(above, PREP)
        yield from self._move(self._part_grip_pose(i), GRASP_REACH_TIME)
        yield from self._hold(GRASP_TIME)
        self._grip_part(i)
        self.events.record(self._t, "pick", i)
        yield from self._move(self.traj.end_position + [0, 0, PICK_LIFT], PICK_LIFT_TIME)

    def _align(self, i: int, *, carried: bool) -> Generator[None, None, bool]:
        """Reach region ``i``, align the part there (dwell), let go. Returns False when a
        re-alignment found the part already going home (the robot pushed it meanwhile)."""
        hover = self._region_hover(i)
        yield from self._wait_for_robot_clear(hover)
        yield from self._reach(hover + np.append(self.subject.draw_approach_error(self.rng)[:2], 0.0), i,
                               allow_change_of_mind=carried)
        if not carried:  # re-alignment: take hold of the part where it lies
            if self.insertion.state[i] in (PartState.INSERTING, PartState.ASSEMBLED):
                return False  # pushed home meanwhile: a person does not pull the pair apart
            self._sync()
            yield from self._move(self._part_grip_pose(i), REGRIP_REACH_TIME)
            self._grip_part(i)
        final = self._aligned_grip_pose(i)
        self._sync()
        self.state.low = i
        dwell = self.subject.plan_alignment(self.traj.end_time, self.traj.end_position, final, self.rng)
        self.traj.append(dwell)
        yield from self._wait_until(self.traj.end_time)
        error = self.subject.draw_alignment_error(self.rng)[:2]
        yaw = float(self.rng.normal(0.0, PLACE_YAW_STD))
        self._actions.append(PlacePart(i, error, yaw))
        self.carrying = None
        self.placed_at[i] = self._t
        self.events.record(self._t, "place" if carried else "realign", i, error.copy())
        yield from self._move(self.traj.end_position + [0, 0, RELEASE_LIFT], RELEASE_LIFT_TIME)
        return True

    def _back_to_rest(self) -> Generator[None, None, None]:
        self._sync()
        yield from self._reach(self.rest, PREP)

    def _region_hover(self, i: int) -> np.ndarray:
        top = self.insertion.aligned_pose(self._data, i) + [0, 0, self.insertion.geometry.male_height]
        return self.body.wrist_for_palm(top + [0, 0, PALM_ABOVE_PART + HOVER_HEIGHT])

    def _part_grip_pose(self, i: int) -> np.ndarray:
        top = self.insertion.part_top(self._data, i)
        return self.body.wrist_for_palm(top + [0, 0, PALM_ABOVE_PART])

    def _aligned_grip_pose(self, i: int) -> np.ndarray:
        top = self.insertion.aligned_pose(self._data, i) + [0, 0, self.insertion.geometry.male_height]
        return self.body.wrist_for_palm(top + [0, 0, PALM_ABOVE_PART + PLACE_CLEARANCE])

    def _wait_for_robot_clear(self, goal: np.ndarray) -> Generator[None, None, None]:
        """React to the robot: wait while its TCP is near where the hand must go and the robot is
        at work or still moving away (up to patience)."""
        if not self.react_to_robot:
            return
        t_start = self._t
        while (self.robot.in_the_way(goal, self.subject.slowdown_distance)
               and self._t - t_start < self.subject.patience):
            self._sync()
            yield from self._hold(WATCH_INTERVAL)

    def _grip_part(self, i: int) -> None:
        self._actions.append(GripPart(i))
        self.carrying = i


__all__ = ["FetchAndAlign"]
