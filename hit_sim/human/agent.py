"""The simulated human: a scripted, stochastic state machine driving the ``human_wrist`` mocap.

The script (one Python generator, advanced once per 30 Hz tick) follows the
hidden task sequence: fetch a male part from the preparation area, carry it
to its region, align it on the female part (a dwell with small corrective
motions), let go, go back for the next one. Afterwards the human watches the
parts: a part that a push left unassembled, or that was knocked out of
alignment, is re-aligned; then, depending on the system,

* ``guidance="none"`` (coexistence baseline): the human only re-aligns, so
  the robot can retry; after ``max_adjustments`` re-alignments of a part, or
  when the subject's patience runs out, the human gives up on it;
* ``guidance="recovery"`` (HIT): after re-aligning, the human reaches for the
  gripper, takes hold of it and guides the robot to the ready-to-push
  position above the part, then lets go;
* ``guidance="always"`` (cooperation baseline): the human guides the robot
  to every part and pushes it home through the robot.

The ground truth (low level: parts 1–4, preparation area, failure recovery;
high level: coexistence, cooperation) is the state of this script, so every
tick has an exact label. Guiding uses the ``human_guide`` tendon actuator: a
spring–damper from the palm to the gripper's handle, force-limited to the
subject's limit, that MuJoCo applies to the robot (the wrist F/T sensor sees it).
"""

from __future__ import annotations

from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.human.motion import Hold, Reach, Trajectory
from hit_sim.human.subjects import SubjectProfile
from hit_sim.insertion import InsertionModel, PartState

Guidance = Literal["none", "recovery", "always"]

PREP = 4  # low-level label indices (LOW_LABELS order)
FAILURE_RECOVERY = 5
COEXISTENCE, COOPERATION = 0, 1

PALM_ABOVE_PART = 0.012  # [m] palm centre above the top of a held part (chosen)
GRIP_DISTANCE = 0.02  # [m] the hand closes on the gripper within this of its hold point (chosen)
# [m] palm centre from the gripper's handle site when holding it, toward the human; also the guide
# spring's rest length. 14 cm keeps the hand (4.5 cm to the fingertips) clear of the Hand-E housing
# (4.4 cm from the handle axis) beside it, and clear of the fingers when held from below (chosen).
HOLD_OFFSET = 0.14
READY_TOLERANCE = 0.004  # [m] the human is content with the guided TCP within this of the part axis (chosen)
READY_HEIGHT = 0.06  # [m] ready-to-push TCP height above the part's top (chosen)
GUIDE_FORCE_SHARE = 0.8  # share of the force limit the human pulls with while guiding far from the goal (chosen)
GUIDE_MIN_FORCE = 4.0  # [N] the human pulls at least this hard while the TCP is off the goal: above the
# cooperation module's contact force, so the robot stays in admittance (chosen)
GUIDE_GAIN = 150.0  # [N/m] guiding force per metre of TCP error (chosen)
GUIDE_RETARGET_TIME = 0.15  # [s] the hand re-aims every tick with reaches this long (chosen)
GUIDE_TIME_LIMIT = 8.0  # [s] the human gives up fine-positioning after this long (chosen)
PUSH_EFFORT = 1.3  # the human stretches the spring to this times its force limit when pushing (saturates) (chosen)
PUSH_TIME_LIMIT = 3.0  # [s] longest press before the human gives up on a push (chosen)
LIFT_HEIGHT = 0.04  # [m] the human guides the TCP up this much after a push before letting go (chosen)


@dataclass(frozen=True)
class RobotView:
    """What the human sees of the robot each tick (world frame)."""

    tcp: np.ndarray  # (3,) [m]
    grasp: np.ndarray  # (3,) gripper handle [m]
    busy: bool  # the robot is moving or pushing on its own


@dataclass
class HumanEvent:
    t: float
    kind: str  # pick, place, realign, grip, release, give_up
    part: int | None = None


@dataclass
class HumanState:
    low: int = PREP
    high: int = COEXISTENCE
    guiding: bool = False
    done: bool = False
    gave_up: set[int] = field(default_factory=set)


class HumanAgent:
    """Scripted human for one trial.

    Args:
        model: the work cell.
        insertion: the parts' state (the human sees which parts are assembled).
        subject: this trial's subject profile (already varied per trial).
        task_sequence: permutation of (1, 2, 3, 4).
        rng: the human's generator.
        guidance: how the human uses the robot (see module docstring).
        react_to_robot: wait while the robot works where the human wants to go.
        max_adjustments: re-alignments of one part before the human gives up on it (chosen).
        rest: where the hand waits between tasks [m]; default above the preparation area.
    """

    def __init__(self, model: mujoco.MjModel, insertion: InsertionModel, subject: SubjectProfile,
                 task_sequence: tuple[int, ...], rng: np.random.Generator, *, guidance: Guidance = "recovery",
                 react_to_robot: bool = True, max_adjustments: int = 3,
                 shoulder: tuple[float, float, float] = (0.0, 1.0, 1.30)) -> None:
        if sorted(task_sequence) != list(range(1, C.NUM_PARTS + 1)):
            raise ValueError(f"task_sequence must be a permutation of 1..{C.NUM_PARTS}, got {task_sequence}")
        if guidance not in ("none", "recovery", "always"):
            raise ValueError(f"guidance must be 'none', 'recovery' or 'always', got {guidance!r}")
        self.model = model
        self.insertion = insertion
        self.subject = subject
        self.sequence = tuple(task_sequence)
        self.rng = rng
        self.guidance = guidance
        self.react_to_robot = react_to_robot
        self.max_adjustments = max_adjustments
        self.shoulder = np.asarray(shoulder, float)
        self.hand_body = model.body(C.HUMAN_WRIST_BODY).id
        self.mocap = int(model.body_mocapid[self.hand_body])
        self.guide_act = model.actuator(C.GUIDE_ACTUATOR).id
        self.palm_site = model.site("human_palm").id
        self.palm_offset = model.site_pos[self.palm_site].copy()
        # Spring-damper with rest length HOLD_OFFSET: force = k (L0 - L) - d dL/dt, within +-limit.
        k = subject.guide_stiffness
        model.actuator_gainprm[self.guide_act, :3] = (k * HOLD_OFFSET, -k, -subject.guide_damping)
        model.actuator_forcerange[self.guide_act] = (-subject.guide_force_limit, subject.guide_force_limit)
        self.tremor = subject.make_tremor(rng)
        self.state = HumanState()
        self.events: list[HumanEvent] = []
        self.adjustments = [0] * C.NUM_PARTS
        self.pushes_seen = [0] * C.NUM_PARTS
        self.traj: Trajectory | None = None
        self._script: Generator[None, None, None] | None = None
        self._t = 0.0
        self._view: RobotView | None = None
        self._data: mujoco.MjData | None = None

    # -- public ------------------------------------------------------------------
    def reset(self, data: mujoco.MjData) -> None:
        start = data.mocap_pos[self.mocap].copy()
        self.traj = Trajectory(start, 0.0, tremor=self.tremor)
        self.rest = start.copy()
        self._data = data
        self._script = self._main()
        data.ctrl[self.guide_act] = 0.0

    def tick(self, t: float, data: mujoco.MjData, view: RobotView) -> None:
        """Advance the script to time ``t`` [s] (30 Hz)."""
        self._t, self._data, self._view = t, data, view
        if self._script is not None and not self.state.done:
            try:
                next(self._script)
            except StopIteration:
                self.state.done = True
        if self.traj is not None:
            self.traj.prune(t - 1.0)

    def wrist_position(self, t: float) -> np.ndarray:
        """Commanded wrist position (3,) [m] at time ``t`` (plan + tremor)."""
        assert self.traj is not None
        return self.traj.position(t)

    def apply(self, data: mujoco.MjData, t: float) -> None:
        """Set the mocap wrist pose for time ``t`` (call every physics step while guiding)."""
        pos = self.wrist_position(t)
        data.mocap_pos[self.mocap] = pos
        d = pos - self.shoulder
        yaw = np.arctan2(d[1], d[0])
        data.mocap_quat[self.mocap] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))

    @property
    def gt_low(self) -> int:
        return self.state.low

    @property
    def gt_high(self) -> int:
        return self.state.high

    @property
    def guiding(self) -> bool:
        return self.state.guiding

    # -- script helpers -----------------------------------------------------------
    def _wait_until(self, t_end: float) -> Generator[None, None, None]:
        while self._t < t_end:
            yield

    def _reach(self, goal: np.ndarray, low: int, *, duration_scale: float = 1.0,
               allow_change_of_mind: bool = False) -> Generator[None, None, None]:
        """Reach ``goal`` [m] with label ``low``; maybe start toward another region first."""
        assert self.traj is not None
        self.state.low = low
        self._sync()
        t0 = self.traj.end_time
        start = self.traj.end_position
        if allow_change_of_mind and low < PREP and self.subject.draws_change_of_mind(self.rng):
            others = [j for j in range(C.NUM_PARTS) if j != low and not self.insertion.assembled[j]]
            if others:
                decoy = int(self.rng.choice(others))
                decoy_goal = self._region_hover(decoy)
                seg = self.subject.plan_reach(t0, start, decoy_goal, self.rng)
                self.traj.append(seg)
                self.state.low = decoy
                t_switch = t0 + seg.duration * self.rng.uniform(0.4, 0.7)
                yield from self._wait_until(t_switch)
                self.state.low = low
                self.traj.retarget(self._t, goal, speed_factor=self.subject.speed_factor)
                yield from self._wait_until(self.traj.end_time)
                return
        pause = self.subject.draw_hesitation(self.rng)
        seg = self.subject.plan_reach(t0, start, goal, self.rng)
        if duration_scale != 1.0:
            seg = Reach(seg.t0, seg.duration * duration_scale, seg.start, seg.goal, seg.bow)
        if pause > 0.0:  # stop part way, then go on
            mid = Reach(t0, seg.duration * 0.5, start, start + 0.5 * (goal - start), 0.5 * seg.bow)
            self.traj.append(mid)
            self.traj.append(Hold(mid.t_end, pause, mid.goal))
            self.traj.append(Reach(mid.t_end + pause, seg.duration * 0.6, mid.goal, goal))
        else:
            self.traj.append(seg)
        yield from self._wait_until(self.traj.end_time)

    def _hold(self, duration: float) -> Generator[None, None, None]:
        assert self.traj is not None
        self._sync()
        self.traj.append(Hold(self.traj.end_time, duration, self.traj.end_position))
        yield from self._wait_until(self.traj.end_time)

    def _sync(self) -> None:
        """Make the plan reach the present (pad with a hold)."""
        assert self.traj is not None
        if self._t > self.traj.end_time + 1e-9:
            self.traj.append(Hold(self.traj.end_time, self._t - self.traj.end_time, self.traj.end_position))

    def _palm_to_wrist(self, palm_world: np.ndarray, yaw: float) -> np.ndarray:
        c, s = np.cos(yaw), np.sin(yaw)
        off = np.array([c * self.palm_offset[0] - s * self.palm_offset[1],
                        s * self.palm_offset[0] + c * self.palm_offset[1], self.palm_offset[2]])
        return palm_world - off

    def _yaw_at(self, wrist: np.ndarray) -> float:
        d = wrist - self.shoulder
        return float(np.arctan2(d[1], d[0]))

    def _wrist_for_palm(self, palm_world: np.ndarray) -> np.ndarray:
        # The yaw depends on the wrist position; two fixed-point iterations suffice.
        wrist = palm_world.copy()
        for _ in range(3):
            wrist = self._palm_to_wrist(palm_world, self._yaw_at(wrist))
        return wrist

    def _region_hover(self, i: int) -> np.ndarray:
        assert self._data is not None
        top = self.insertion.aligned_pose(self._data, i) + [0, 0, self.insertion.geometry.male_height]
        return self._wrist_for_palm(top + [0, 0, PALM_ABOVE_PART + 0.05])

    def _part_grip_pose(self, i: int) -> np.ndarray:
        assert self._data is not None
        top = self.insertion.part_top(self._data, i)
        return self._wrist_for_palm(top + [0, 0, PALM_ABOVE_PART])

    def _aligned_grip_pose(self, i: int) -> np.ndarray:
        assert self._data is not None
        top = self.insertion.aligned_pose(self._data, i) + [0, 0, self.insertion.geometry.male_height]
        return self._wrist_for_palm(top + [0, 0, PALM_ABOVE_PART + 0.001])

    def _wait_for_robot_clear(self, goal: np.ndarray) -> Generator[None, None, None]:
        """React to the robot: wait while its TCP is near where the hand must go (up to patience)."""
        if not self.react_to_robot:
            return
        t_start = self._t
        while (self._view is not None and self._view.busy
               and np.linalg.norm(self._view.tcp[:2] - goal[:2]) < self.subject.slowdown_distance
               and self._t - t_start < self.subject.patience):
            self._sync()
            yield from self._hold(0.2)

    # -- the task ------------------------------------------------------------------
    def _main(self) -> Generator[None, None, None]:
        yield from self._hold(float(self.rng.uniform(0.3, 1.0)))
        for part in self.sequence:
            i = part - 1
            yield from self._fetch(i)
            yield from self._align(i, carried=True)
            if self.guidance == "always":
                yield from self._guide(i, push=True)
            yield from self._back_to_rest()
        yield from self._supervise()

    def _fetch(self, i: int) -> Generator[None, None, None]:
        assert self._data is not None
        above = self._part_grip_pose(i) + [0, 0, 0.04]
        yield from self._reach(above, PREP)
        self.traj.append(Reach(self.traj.end_time, 0.35, self.traj.end_position, self._part_grip_pose(i)))
        yield from self._wait_until(self.traj.end_time)
        yield from self._hold(0.25)
        self.insertion.pick(self._data, i, self.hand_body)
        self.events.append(HumanEvent(self._t, "pick", i))
        self.traj.append(Reach(self.traj.end_time, 0.35, self.traj.end_position,
                               self.traj.end_position + [0, 0, 0.05]))
        yield from self._wait_until(self.traj.end_time)

    def _align(self, i: int, *, carried: bool) -> Generator[None, None, None]:
        """Reach region ``i``, align the part there (dwell), let go."""
        assert self._data is not None and self.traj is not None
        hover = self._region_hover(i)
        yield from self._wait_for_robot_clear(hover)
        yield from self._reach(hover + np.append(self.subject.draw_approach_error(self.rng)[:2], 0.0), i,
                               allow_change_of_mind=carried)
        if not carried:  # re-alignment: take hold of the part where it lies
            self._sync()
            self.traj.append(Reach(self.traj.end_time, 0.4, self.traj.end_position, self._part_grip_pose(i)))
            yield from self._wait_until(self.traj.end_time)
            self.insertion.pick(self._data, i, self.hand_body)
        final = self._aligned_grip_pose(i)
        self._sync()
        self.state.low = i
        dwell = self.subject.plan_alignment(self.traj.end_time, self.traj.end_position, final, self.rng)
        self.traj.append(dwell)
        yield from self._wait_until(self.traj.end_time)
        error = self.subject.draw_alignment_error(self.rng)[:2]
        yaw = float(self.rng.normal(0.0, np.deg2rad(1.0)))
        self.insertion.place(self._data, i, error, yaw)
        self.events.append(HumanEvent(self._t, "place" if carried else "realign", i))
        self.traj.append(Reach(self.traj.end_time, 0.3, self.traj.end_position,
                               self.traj.end_position + [0, 0, 0.06]))
        yield from self._wait_until(self.traj.end_time)

    def _back_to_rest(self) -> Generator[None, None, None]:
        self._sync()
        yield from self._reach(self.rest, PREP)

    def _guide(self, i: int, *, push: bool) -> Generator[None, None, None]:
        """Take hold of the gripper and guide the TCP above part ``i`` (and push it, if ``push``).

        The hand holds the gripper from the side at the spring's rest length
        (no force). To guide, it moves along a minimum-jerk path that would
        carry the TCP to the ready-to-push pose ``READY_HEIGHT`` above the part
        if the robot followed rigidly; the robot lags (admittance), the spring
        stretches and pulls it along. Then short corrective moves shift the
        hand by the remaining TCP error until the TCP is within
        ``READY_TOLERANCE`` of the part's axis. With ``push`` the human then
        presses the part home through the robot (:meth:`_push_through_robot`).
        """
        assert self._data is not None and self.traj is not None and self._view is not None
        data = self._data
        self.state.low, self.state.high = FAILURE_RECOVERY, COOPERATION
        self._sync()
        # Reach for the handle; the robot may come toward the hand, so re-aim while closing in.
        t_limit = self._t + 3.0 * self.subject.patience
        while self._t < t_limit:
            hold = self._hold_point(self._view.grasp)
            palm = data.site_xpos[self.palm_site]
            if np.linalg.norm(palm - hold) < GRIP_DISTANCE:
                break
            target = self._wrist_for_palm(hold)
            dist = float(np.linalg.norm(target - self.traj.end_position))
            if self._t >= self.traj.end_time - 0.05 or dist > 0.02:
                self._sync()
                duration = self.subject.reach_time(float(np.linalg.norm(target - self.traj.position(self._t))))
                self.traj.retarget(self._t, target, max(duration, 0.3))
            yield
        # Close the hand exactly at the rest length: gripping does not jerk the robot.
        self._sync()
        self.traj.append(Reach(self.traj.end_time, 0.2, self.traj.end_position,
                               self._wrist_for_palm(self._hold_point(self._view.grasp))))
        yield from self._wait_until(self.traj.end_time)
        data.ctrl[self.guide_act] = 1.0
        self.state.guiding = True
        self.events.append(HumanEvent(self._t, "grip", i))
        ready_tcp = self.insertion.part_top(data, i) + [0, 0, READY_HEIGHT]
        # Guide. The spring acts along the palm-handle line only, so to pull the TCP along the error
        # direction d the palm goes to the handle + (L0 + F/k) d (pull, palm on d's side) or to the
        # handle - (L0 - F/k) d (push from behind); the human keeps the palm on its own side of the
        # gripper (hysteresis on the choice). F grows with the error, between GUIDE_MIN_FORCE and
        # GUIDE_FORCE_SHARE of the subject's force limit.
        k = self.subject.guide_stiffness
        f_max = GUIDE_FORCE_SHARE * self.subject.guide_force_limit
        pull = True
        t_limit = self._t + GUIDE_TIME_LIMIT
        while self._t < t_limit:
            err = ready_tcp - self._view.tcp
            dist = float(np.linalg.norm(err))
            if np.linalg.norm(err[:2]) < READY_TOLERANCE and abs(err[2]) < 0.01:
                break
            force = float(np.clip(GUIDE_GAIN * dist, GUIDE_MIN_FORCE, f_max))
            direction = err / max(dist, 1e-9)
            u = np.append(self._toward_human(self._view.grasp), 0.0)
            side = float(direction @ u)
            if pull and side < -0.3:
                pull = False
            elif not pull and side > 0.3:
                pull = True
            if pull:
                palm = self._view.grasp + (HOLD_OFFSET + force / k) * direction
            else:
                palm = self._view.grasp - (HOLD_OFFSET - force / k) * direction
            self._sync()
            self.traj.retarget(self._t, self._wrist_for_palm(palm), GUIDE_RETARGET_TIME)
            yield
        # Settle: back to the rest length where the TCP now is.
        self._sync()
        self.traj.retarget(self._t, self._wrist_for_palm(self._hold_point(self._view.grasp)), 0.2)
        yield from self._wait_until(self.traj.end_time)
        if push:
            yield from self._push_through_robot(i)
            self._sync()
            # Let go from below the gripper, then move the hand out sideways and up.
            data.ctrl[self.guide_act] = 0.0
            self.state.guiding = False
            self.events.append(HumanEvent(self._t, "release", i))
            u = self._toward_human(self._view.grasp)
            self.traj.append(Reach(self.traj.end_time, 0.3, self.traj.end_position,
                                   self.traj.end_position + [0, 0, -0.03]))
            self.traj.append(Reach(self.traj.end_time, 0.5, self.traj.end_position,
                                   self.traj.end_position + 0.15 * np.append(u, 0.0) + [0, 0, 0.05]))
            yield from self._wait_until(self.traj.end_time)
        else:
            data.ctrl[self.guide_act] = 0.0
            self.state.guiding = False
            self.events.append(HumanEvent(self._t, "release", i))
            self._sync()
            u = self._toward_human(self._view.grasp)
            self.traj.append(Reach(self.traj.end_time, 0.4, self.traj.end_position,
                                   self.traj.end_position + 0.08 * np.append(u, 0.0) + [0, 0, 0.06]))
            yield from self._wait_until(self.traj.end_time)
        self.state.low, self.state.high = PREP, COEXISTENCE

    def _toward_human(self, grasp: np.ndarray) -> np.ndarray:
        """Horizontal unit vector (2,) from the gripper's handle toward the human's shoulder."""
        u = self.shoulder[:2] - grasp[:2]
        return u / max(float(np.linalg.norm(u)), 1e-9)

    def _hold_point(self, grasp: np.ndarray) -> np.ndarray:
        """Where the palm holds the gripper: HOLD_OFFSET from its handle, horizontally toward the human."""
        u = self._toward_human(grasp)
        return grasp + HOLD_OFFSET * np.array([u[0], u[1], 0.0])

    def _push_through_robot(self, i: int) -> Generator[None, None, None]:
        """Cooperation baseline: press the gripper down onto part ``i`` until it is home.

        The palm swings at the spring's rest length (no force) from the side
        of the handle to below it, so the spring's line of action is vertical:
        then moving the hand down pulls the gripper straight down, without a
        sideways component that the admittance would follow. The hand goes on
        down to ``PUSH_EFFORT`` times the subject's force limit of stretch (the
        tendon force saturates at the limit: the human pushes as hard as it
        can) and holds until the part is in (or knocked out, or
        ``PUSH_TIME_LIMIT``); then it raises the TCP by ``LIFT_HEIGHT``.
        """
        assert self._data is not None and self.traj is not None and self._view is not None
        data = self._data
        self._sync()
        grasp = self._view.grasp.copy()
        u = np.append(self._toward_human(grasp), 0.0)
        ez = np.array([0.0, 0.0, 1.0])
        for angle in np.deg2rad([-30.0, -60.0, -90.0]):
            palm = grasp + HOLD_OFFSET * (np.cos(angle) * u + np.sin(angle) * ez)
            self.traj.append(Reach(self.traj.end_time, 0.25, self.traj.end_position, self._wrist_for_palm(palm)))
        yield from self._wait_until(self.traj.end_time)
        # Down: slowly bring the TCP onto the part's top, then ramp the spring up to the human's full force.
        top = self.insertion.part_top(data, i)
        grasp_above_tcp = self._view.grasp - self._view.tcp
        stretch = PUSH_EFFORT * self.subject.guide_force_limit / self.subject.guide_stiffness
        palm_contact = np.array([top[0], top[1], top[2]]) + grasp_above_tcp - HOLD_OFFSET * ez
        self._sync()
        self.traj.append(Reach(self.traj.end_time, 1.2, self.traj.end_position,
                               self._wrist_for_palm(palm_contact - 0.004 * ez)))
        self.traj.append(Reach(self.traj.end_time, 1.0, self.traj.end_position,
                               self._wrist_for_palm(palm_contact - stretch * ez)))
        t_limit = self._t + PUSH_TIME_LIMIT
        while self._t < t_limit:
            state = self.insertion.state[i]
            if state == PartState.ASSEMBLED:
                break
            if state == PartState.PLACED and not self.insertion.is_seated(data, i):
                break  # knocked out of alignment: the push failed
            yield
        # Up: the palm rises until the spring pushes the gripper up by LIFT_HEIGHT.
        self._sync()
        lift_palm = self._view.grasp + [0, 0, LIFT_HEIGHT] - HOLD_OFFSET * ez
        self.traj.append(Reach(self.traj.end_time, 0.8, self.traj.end_position, self._wrist_for_palm(lift_palm)))
        yield from self._wait_until(self.traj.end_time)
        yield from self._hold(0.3)

    def _needs_attention(self) -> int | None:
        """A part the human should fix: pushed but not assembled, or knocked off its seat."""
        assert self._data is not None
        ins = self.insertion
        pushes = [0] * C.NUM_PARTS
        for ev in ins.events:
            pushes[ev.part] += 1
        for part in self.sequence:
            i = part - 1
            if i in self.state.gave_up or ins.state[i] != PartState.PLACED:
                continue
            if pushes[i] > self.pushes_seen[i] or not ins.is_seated(self._data, i):
                return i
        return None

    def _supervise(self) -> Generator[None, None, None]:
        """After the last placement: fix failed parts until all are assembled or the human gives up."""
        assert self._data is not None
        idle_since = self._t
        while True:
            ins = self.insertion
            open_parts = [i for i in range(C.NUM_PARTS)
                          if ins.state[i] != PartState.ASSEMBLED and i not in self.state.gave_up]
            if not open_parts:
                return
            i = self._needs_attention()
            if i is None:
                if self._t - idle_since > 2.0 * self.subject.patience:
                    for j in open_parts:  # the robot never came: the human stops waiting
                        self.state.gave_up.add(j)
                        self.events.append(HumanEvent(self._t, "give_up", j))
                    return
                self._sync()
                yield from self._hold(0.2)
                continue
            pushes = sum(1 for ev in ins.events if ev.part == i)
            self.pushes_seen[i] = pushes
            if self.adjustments[i] >= self.max_adjustments:
                self.state.gave_up.add(i)
                self.events.append(HumanEvent(self._t, "give_up", i))
                continue
            self.adjustments[i] += 1
            yield from self._align(i, carried=False)
            if self.guidance in ("recovery", "always"):
                yield from self._guide(i, push=self.guidance == "always")
            yield from self._back_to_rest()
            idle_since = self._t
