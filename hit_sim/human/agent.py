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
tick has an exact label. Guiding uses :class:`HandCoupling`: a force-limited
spring-damper between the palm and a hold point on the gripper, applied to the
robot every physics step (the wrist F/T sensor sees it).
"""

from __future__ import annotations

import math
from collections.abc import Generator
from dataclasses import dataclass, field
from typing import Literal

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.human.motion import Hold, Reach, Trajectory
from hit_sim.human.subjects import SubjectProfile
from hit_sim.insertion import InsertionModel, PartState
from hit_sim.vec import norm

Guidance = Literal["none", "recovery", "always"]

PREP = 4  # low-level label indices (LOW_LABELS order)
FAILURE_RECOVERY = 5
COEXISTENCE, COOPERATION = 0, 1

PALM_ABOVE_PART = 0.012  # [m] palm centre above the top of a held part (chosen)
GRIP_DISTANCE = 0.02  # [m] the hand closes on the gripper within this of its hold point (chosen)
READY_TOLERANCE = 0.002  # [m] the human is content with the guided TCP within this of the part axis (chosen)
READY_SPEED = 0.01  # [m/s] ... and at rest (chosen)
READY_HEIGHT = 0.06  # [m] ready-to-push TCP height above the part's top (chosen)
GUIDE_SLOWDOWN = 1.3  # guiding reaches take this much longer than free reaches (chosen)
GUIDE_CORRECTION = 0.8  # share of the remaining TCP error the hand corrects per move (chosen)
GUIDE_STUCK_MOTION = 0.0003  # [m] a correction that moved the TCP less than this did not move it (chosen)
GUIDE_GAIN_GROWTH = 1.5  # the correction gain grows by this per correction that did not move it ... (chosen)
GUIDE_MAX_GAIN = 4.0  # ... up to this (chosen)
GUIDE_SETTLE_TIME = 0.3  # [s] the human waits this long for the robot before each correction (chosen)
GUIDE_TIME_LIMIT = 6.0  # [s] the human stops fine-positioning after this long (chosen)
PUSH_EFFORT = 1.5  # the hand goes this many limit-stretches past the part: the force saturates (chosen)
PUSH_CENTRE_TIME = 0.2  # [s] the hand relaxes its sideways stretch before pressing (chosen)
PUSH_DESCENT_TIME = 1.0  # [s] (chosen)
PUSH_TIME_LIMIT = 3.0  # [s] longest press before the human gives up on a push (chosen)
LIFT_HEIGHT = 0.04  # [m] the human guides the TCP up this much after a push before letting go (chosen)
UNNOTICED_WAIT = 0.5  # share of patience the human waits for the robot to come to an aligned part (chosen)
HOLD_OFFSET = 0.045  # [m] hold point on the gripper's side, from the handle site toward the human (chosen)


class HandCoupling:
    """The hand holding the gripper: a force-limited 3-D spring-damper (DESIGN.md, "Human force").

    While engaged, the force ``F = k (palm - hold) - d v_hold``, clipped to the
    subject's force limit, acts at the hold point on the gripper's side (via
    ``xfrc_applied`` on the Hand-E body, with its moment), so the wrist F/T
    sensor measures it; it is recomputed every 2 ms physics step. The hand's own
    collision geoms are switched off while it holds on: the coupling is the
    hand-gripper contact.
    """

    def __init__(self, model: mujoco.MjModel, subject: SubjectProfile) -> None:
        self.model = model
        self.body = model.body(C.GRIPPER_BODY).id
        self.palm_site = model.site(C.HUMAN_GRIP_SITE).id
        self.grasp_site = model.site(C.GRASP_SITE).id
        self.stiffness = subject.guide_stiffness
        self.damping = subject.guide_damping
        self.force_limit = subject.guide_force_limit
        # The handle site sits on the gripper's axis; the hold point is on the side that faces the
        # human when the tool points down (body -y is world +y then).
        self.hold_local = np.array([0.0, -HOLD_OFFSET, 0.0])
        self.human_geoms = np.array([model.geom(g).id for g in C.HUMAN_GEOMS])
        self._contype = model.geom_contype[self.human_geoms].copy()
        self._conaffinity = model.geom_conaffinity[self.human_geoms].copy()
        self.engaged = False
        self.force = np.zeros(3)
        self._vel = np.zeros(6)

    def hold_point(self, data: mujoco.MjData) -> np.ndarray:
        return np.array(self.hold_xyz(data))

    def hold_xyz(self, data: mujoco.MjData) -> tuple[float, float, float]:
        """World hold point (x, y, z) [m] in scalars: it is needed every physics step while
        guiding. The hold point lies on the handle frame's y axis (``hold_local``)."""
        R = data.site_xmat[self.grasp_site].tolist()
        g = data.site_xpos[self.grasp_site].tolist()
        hy = float(self.hold_local[1])
        return (g[0] + R[1] * hy, g[1] + R[4] * hy, g[2] + R[7] * hy)

    def hold_velocity(self, data: mujoco.MjData) -> np.ndarray:
        mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_SITE, self.grasp_site, self._vel, 0)
        return self._vel[3:].copy()

    def engage(self, data: mujoco.MjData) -> None:
        self.engaged = True
        self.model.geom_contype[self.human_geoms] = 0
        self.model.geom_conaffinity[self.human_geoms] = 0

    def disengage(self, data: mujoco.MjData) -> None:
        """Let go. The hand's collisions stay off until :meth:`restore_collisions` (once clear)."""
        self.engaged = False
        self.force = np.zeros(3)
        data.xfrc_applied[self.body] = 0.0

    def restore_collisions(self) -> None:
        self.model.geom_contype[self.human_geoms] = self._contype
        self.model.geom_conaffinity[self.human_geoms] = self._conaffinity

    def apply(self, data: mujoco.MjData) -> np.ndarray:
        """Compute the force for the current state and write it into ``xfrc_applied``; returns it (3,) [N].

        Runs every physics step while engaged, so it is written with scalar arithmetic.
        """
        if not self.engaged:
            return self.force
        hold = self.hold_xyz(data)
        mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_SITE, self.grasp_site, self._vel, 0)
        palm = data.site_xpos[self.palm_site].tolist()
        k, c, v = self.stiffness, self.damping, self._vel.tolist()
        fx = k * (palm[0] - hold[0]) - c * v[3]
        fy = k * (palm[1] - hold[1]) - c * v[4]
        fz = k * (palm[2] - hold[2]) - c * v[5]
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        if norm > self.force_limit:
            scale = self.force_limit / norm
            fx, fy, fz = fx * scale, fy * scale, fz * scale
        c0 = data.xipos[self.body].tolist()
        rx, ry, rz = hold[0] - c0[0], hold[1] - c0[1], hold[2] - c0[2]
        out = data.xfrc_applied[self.body]
        out[0], out[1], out[2] = fx, fy, fz
        out[3], out[4], out[5] = ry * fz - rz * fy, rz * fx - rx * fz, rx * fy - ry * fx
        self.force = np.array([fx, fy, fz])
        return self.force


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
    error: np.ndarray | None = None  # place/realign: the drawn alignment error (2,) [m]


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
        self._shoulder_xy = (float(self.shoulder[0]), float(self.shoulder[1]))
        self.hand_body = model.body(C.HUMAN_WRIST_BODY).id
        self.mocap = int(model.body_mocapid[self.hand_body])
        self.palm_site = model.site(C.HUMAN_GRIP_SITE).id
        self.palm_offset = model.site_pos[self.palm_site].copy()
        self.coupling = HandCoupling(model, subject)
        self.tremor = subject.make_tremor(rng)
        self.state = HumanState()
        self.events: list[HumanEvent] = []
        self.adjustments = [0] * C.NUM_PARTS
        self.pushes_seen = [0] * C.NUM_PARTS
        self.placed_at = [np.inf] * C.NUM_PARTS  # when each part was last aligned [s]
        self.traj: Trajectory | None = None
        self._script: Generator[None, None, None] | None = None
        self._t = 0.0
        self._view: RobotView | None = None
        self._tcp_speed = 0.0  # [m/s] the TCP's speed as the human sees it
        self._interp_span: tuple[float, float] | None = None
        self._interp: tuple[np.ndarray, np.ndarray] | None = None
        self._data: mujoco.MjData | None = None

    # -- public ------------------------------------------------------------------
    def reset(self, data: mujoco.MjData) -> None:
        start = data.mocap_pos[self.mocap].copy()
        self.traj = Trajectory(start, 0.0, tremor=self.tremor)
        self.rest = start.copy()
        self._data = data
        self._script = self._main()
        self.coupling.disengage(data)
        self.coupling.restore_collisions()

    def tick(self, t: float, data: mujoco.MjData, view: RobotView) -> None:
        """Advance the script to time ``t`` [s] (30 Hz)."""
        if self._view is not None and t > self._t:
            self._tcp_speed = norm(view.tcp - self._view.tcp) / (t - self._t)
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
        """Set the mocap wrist pose for time ``t``."""
        self._set_mocap(data, self.wrist_position(t))

    def apply_between(self, data: mujoco.MjData, t: float, t0: float, t1: float) -> None:
        """Mocap pose at ``t`` in [t0, t1], interpolated linearly between the plan's poses at the
        two ticks (for every physics step while guiding: the plan is smooth at 30 Hz)."""
        if self._interp_span != (t0, t1):
            self._interp_span = (t0, t1)
            p0 = self.wrist_position(t0)
            self._interp = (p0, self.wrist_position(t1) - p0)
        a = (t - t0) / (t1 - t0)
        p0, dp = self._interp
        self._set_mocap(data, p0 + a * dp)

    def _set_mocap(self, data: mujoco.MjData, pos: np.ndarray) -> None:
        if self.coupling.engaged:
            pos = self._held_back(data, pos)
        data.mocap_pos[self.mocap] = pos
        x, y, _ = pos.tolist()
        sx, sy = self._shoulder_xy
        yaw = math.atan2(y - sy, x - sx)
        data.mocap_quat[self.mocap] = (math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2))

    def _held_back(self, data: mujoco.MjData, wrist: np.ndarray) -> np.ndarray:
        """The wrist for a planned ``wrist`` while the hand holds the gripper.

        A hand cannot run ahead of what it holds: its palm stays within the stretch at which
        the coupling pulls with the subject's force limit, measured from the hold point. A plan
        that goes faster than the robot gives is followed that much behind (the force stays at
        the limit).
        """
        # The palm's offset from the wrist as of the last kinematics (the yaw changes slowly).
        # Every physics step while guiding: in floats, in the order of the vector expression
        # palm = wrist + (palm_site - mocap), stretch = palm - hold.
        w0, w1, w2 = wrist.tolist()
        s0, s1, s2 = data.site_xpos[self.palm_site].tolist()
        m0, m1, m2 = data.mocap_pos[self.mocap].tolist()
        h0, h1, h2 = self.coupling.hold_xyz(data)
        stretch = np.array([(w0 + (s0 - m0)) - h0, (w1 + (s1 - m1)) - h1, (w2 + (s2 - m2)) - h2])
        dist = norm(stretch)
        limit = self.coupling.force_limit / self.coupling.stiffness
        if dist <= limit:
            return wrist
        return wrist - stretch * (1.0 - limit / dist)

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
        """React to the robot: wait while its TCP is near where the hand must go and the robot is
        at work or still moving away (up to patience)."""
        if not self.react_to_robot:
            return
        t_start = self._t
        while (self._view is not None and (self._view.busy or self._tcp_speed > READY_SPEED)
               and norm(self._view.tcp[:2] - goal[:2]) < self.subject.slowdown_distance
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

    def _align(self, i: int, *, carried: bool) -> Generator[None, None, bool]:
        """Reach region ``i``, align the part there (dwell), let go. Returns False when a
        re-alignment found the part already going home (the robot pushed it meanwhile)."""
        assert self._data is not None and self.traj is not None
        hover = self._region_hover(i)
        yield from self._wait_for_robot_clear(hover)
        yield from self._reach(hover + np.append(self.subject.draw_approach_error(self.rng)[:2], 0.0), i,
                               allow_change_of_mind=carried)
        if not carried:  # re-alignment: take hold of the part where it lies
            if self.insertion.state[i] in (PartState.INSERTING, PartState.ASSEMBLED):
                return False  # pushed home meanwhile: a person does not pull the pair apart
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
        self.placed_at[i] = self._t
        self.events.append(HumanEvent(self._t, "place" if carried else "realign", i, error.copy()))
        self.traj.append(Reach(self.traj.end_time, 0.3, self.traj.end_position,
                               self.traj.end_position + [0, 0, 0.06]))
        yield from self._wait_until(self.traj.end_time)
        return True

    def _back_to_rest(self) -> Generator[None, None, None]:
        self._sync()
        yield from self._reach(self.rest, PREP)

    def _guide(self, i: int, *, push: bool) -> Generator[None, None, None]:
        """Take hold of the gripper and guide the TCP above part ``i`` (and push it, if ``push``).

        The hand reaches for the hold point on the gripper's side (it moves with
        the robot, so the reach is re-aimed), closes on it (the coupling spring
        switches on at zero stretch) and moves the hold point along a
        minimum-jerk path to where it would be with the TCP at the ready-to-push
        pose ``READY_HEIGHT`` above the part; the robot's admittance follows the
        spring. Short corrective moves then shift the hand by the remaining TCP
        error until the TCP is within ``READY_TOLERANCE`` of the part's axis.
        With ``push`` the human then presses the part home through the robot.
        """
        assert self._data is not None and self.traj is not None and self._view is not None
        data = self._data
        self.state.low, self.state.high = FAILURE_RECOVERY, COOPERATION
        self._sync()
        t_limit = self._t + 3.0 * self.subject.patience
        while self._t < t_limit:
            hold = self.coupling.hold_point(data)
            palm = data.site_xpos[self.palm_site]
            if norm(palm - hold) < GRIP_DISTANCE:
                break
            target = self._wrist_for_palm(hold)
            if self._t >= self.traj.end_time - 0.05 or norm(target - self.traj.end_position) > 0.02:
                self._sync()
                dist = norm(target - self.traj.position(self._t))
                self.traj.retarget(self._t, target, max(self.subject.reach_time(dist), 0.3))
            yield
        else:
            self.state.low, self.state.high = PREP, COEXISTENCE
            return  # the robot never came within reach: the human gives up on guiding
        self._sync()
        self._grip(data, i)
        ready_tcp = self.insertion.part_top(data, i) + [0, 0, READY_HEIGHT]
        hold_minus_tcp = self.coupling.hold_point(data) - self._view.tcp
        palm_goal = ready_tcp + hold_minus_tcp
        dist = norm(palm_goal - self.traj.end_position)
        self.traj.append(Reach(self.traj.end_time, max(0.4, GUIDE_SLOWDOWN * self.subject.reach_time(dist)),
                               self.traj.end_position, self._wrist_for_palm(palm_goal)))
        yield from self._wait_until(self.traj.end_time)
        t_limit = self._t + GUIDE_TIME_LIMIT
        gain, last_err = GUIDE_CORRECTION, None
        while self._t < t_limit:
            yield from self._hold(GUIDE_SETTLE_TIME)  # let the robot catch up before judging
            err = ready_tcp - self._view.tcp
            if (norm(err[:2]) < READY_TOLERANCE and abs(err[2]) < 0.01
                    and self._tcp_speed < READY_SPEED):
                break
            if self._tcp_speed >= READY_SPEED:
                continue  # still moving: wait for it to come to rest before correcting
            # Correct by (part of) the remaining error: the hand leads the TCP by the spring's
            # stretch. When the last correction did not move the robot at all (the admittance
            # ignores small forces), the human leans in: the gain grows until the TCP gives.
            stuck = last_err is not None and norm(err - last_err) < GUIDE_STUCK_MOTION
            gain = min(gain * GUIDE_GAIN_GROWTH, GUIDE_MAX_GAIN) if stuck else GUIDE_CORRECTION
            last_err = err
            palm_goal = palm_goal + gain * err
            self.traj.append(Reach(self.traj.end_time, 0.3, self.traj.end_position,
                                   self._wrist_for_palm(palm_goal)))
            yield from self._wait_until(self.traj.end_time)
        if push:
            yield from self._push_through_robot(i, palm_goal)
        self._release(data, i)
        u = self._toward_human(self._view.grasp)
        self.traj.append(Reach(self.traj.end_time, 0.4, self.traj.end_position,
                               self.traj.end_position + 0.10 * np.append(u, 0.0) + [0, 0, 0.06]))
        yield from self._wait_until(self.traj.end_time)
        self.coupling.restore_collisions()  # the hand is clear of the gripper now
        self.state.low, self.state.high = PREP, COEXISTENCE

    def _grip(self, data: mujoco.MjData, i: int) -> None:
        self.coupling.engage(data)
        self.state.guiding = True
        self.events.append(HumanEvent(self._t, "grip", i))

    def _release(self, data: mujoco.MjData, i: int) -> None:
        self._sync()
        self.coupling.disengage(data)
        self.state.guiding = False
        self.events.append(HumanEvent(self._t, "release", i))

    def _toward_human(self, grasp: np.ndarray) -> np.ndarray:
        """Horizontal unit vector (2,) from the gripper's handle toward the human's shoulder."""
        u = self.shoulder[:2] - grasp[:2]
        return u / max(norm(u), 1e-9)

    def _push_through_robot(self, i: int, palm_ready: np.ndarray) -> Generator[None, None, None]:
        """Cooperation baseline: press the gripper down onto part ``i`` until it is home.

        From the ready pose the hand moves straight down past the point where
        the fingertips meet the part, by ``PUSH_EFFORT`` times the stretch at
        which the coupling reaches the subject's force limit: the human pushes
        as hard as it can, the force saturating at the limit. It holds until the
        part is in (or knocked out, or ``PUSH_TIME_LIMIT``), then raises the TCP
        by ``LIFT_HEIGHT``.
        """
        assert self._data is not None and self.traj is not None
        data = self._data
        stretch = PUSH_EFFORT * self.subject.guide_force_limit / self.subject.guide_stiffness
        # Press straight down over where the hand holds the gripper now, so the sideways stretch
        # left over from positioning does not steer the TCP off the part's axis on the way down.
        hold = self.coupling.hold_point(data)
        over = np.array([hold[0], hold[1], palm_ready[2]])
        down = np.array([hold[0], hold[1], palm_ready[2] - READY_HEIGHT - stretch])
        self._sync()
        self.traj.append(Reach(self.traj.end_time, PUSH_CENTRE_TIME, self.traj.end_position,
                               self._wrist_for_palm(over)))
        self.traj.append(Reach(self.traj.end_time, PUSH_DESCENT_TIME, self.traj.end_position,
                               self._wrist_for_palm(down)))
        t_limit = self._t + PUSH_CENTRE_TIME + PUSH_DESCENT_TIME + PUSH_TIME_LIMIT
        while self._t < t_limit:
            state = self.insertion.state[i]
            if state == PartState.ASSEMBLED:
                break
            if state == PartState.PLACED and not self.insertion.is_seated(data, i):
                break  # knocked out of alignment: the push failed
            yield
        self._sync()
        self.traj.retarget(self._t, self._wrist_for_palm(palm_ready - [0, 0, READY_HEIGHT - LIFT_HEIGHT]), 0.6)
        yield from self._wait_until(self.traj.end_time)
        yield from self._hold(0.2)

    def _push_counts(self) -> list[int]:
        """Pushes that reached each part so far (the human sees them land)."""
        pushes = [0] * C.NUM_PARTS
        for ev in self.insertion.events:
            pushes[ev.part] += 1
        return pushes

    def _give_up(self, i: int) -> None:
        self.state.gave_up.add(i)
        self.events.append(HumanEvent(self._t, "give_up", i))

    def _needs_attention(self) -> int | None:
        """A part the human should fix: pushed but not assembled, or knocked off its seat."""
        assert self._data is not None
        ins = self.insertion
        pushes = self._push_counts()
        for part in self.sequence:
            i = part - 1
            if i in self.state.gave_up or ins.state[i] != PartState.PLACED:
                continue
            if pushes[i] > self.pushes_seen[i] or not ins.is_seated(self._data, i):
                return i
            # The robot has not come for an aligned part: the human aligns it again, so that the
            # robot notices (the paper's "adjustments").
            robot_idle = self._view is not None and not self._view.busy
            if robot_idle and self._t - self.placed_at[i] > UNNOTICED_WAIT * self.subject.patience:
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
                        self._give_up(j)
                    return
                self._sync()
                yield from self._hold(0.2)
                continue
            self.pushes_seen[i] = self._push_counts()[i]
            if self.adjustments[i] >= self.max_adjustments:
                self._give_up(i)
                continue
            self.adjustments[i] += 1
            if not (yield from self._align(i, carried=False)):
                self.adjustments[i] -= 1  # nothing to fix after all
                yield from self._back_to_rest()
                continue
            if self.guidance in ("recovery", "always"):
                yield from self._guide(i, push=self.guidance == "always")
            yield from self._back_to_rest()
            idle_since = self._t
