"""Insertion physics: when a push on a male part seats it, and when it knocks it out.

The model (docs/models.md, "Connectors and insertion"). A placed male rests with its
plug tip ``lead_in`` deep in the socket mouth on the female's *seal* geom (the
waterproof seal that resists insertion). Every physics step while the robot
touches the part, the contacts between the gripper and the male are read from
MuJoCo: their total normal force along the part's axis. When that force exceeds
``insertion_force``, with the robot's push axis (through the TCP, between the
fingertips) at some lateral offset from the part's axis:

* if the part is still seated on its female (lateral offset of its axis from
  the socket axis within ``capture_tolerance``, the chamfer's reach, and yaw
  within ``yaw_tolerance``) and the push axis lies within ``jam_offset`` of the
  part's axis, the seal gives way: its lock (a joint equality holding the seal
  plate on its slide) switches off, a soft guide weld centres the plug in the
  chamfer and then draws it down between the socket walls (compiled colliding)
  onto the *seat* geom, pushing the seal plate away; once fully seated, the
  latch (a weld between male and female) engages and the pair stays assembled;
* otherwise the plug jams: the off-axis moment pops it out of the mouth and
  the guide weld moves the part, lifted clear of the mouth, sideways (by
  ``knock_distance``, away from the push axis, or along its own misalignment)
  and lets it drop there for the human to re-align.

Every move of a part is physics: contacts, or a guide weld (``guide_i``, solref
20 ms, switched with ``eq_active``) that moves it at a bounded speed; placing
lets go of the part over its female with the subject's error the same way.
Nothing switches a geom's contact bits at run time.

So a push fails because of where and how hard the robot pushes relative to
the part's seat, and whether the part was still seated, never by a coin flip;
the uniform noise on the robot's push goal (paper §IV-E) and the human's
alignment error set how often. Tolerances are chosen values, the scenario keys
under ``insertion`` (:class:`hit_sim.config.InsertionConfig`).
"""

from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.cell import connectors
from hit_sim.config import InsertionConfig

RELEASE_FORCE = 1.0  # [N] below this the gripper has let go of a part (chosen)
PLACE_HEIGHT = 0.0005  # [m] a part is put down this far above its aligned pose, to settle (chosen)
LATCH_MARGIN = 0.0005  # [m] the latch engages this close above the seated pose (chosen)
GUIDE_REACHED = 0.0002  # [m] a guide weld has moved its part when within this of its pose (chosen) ...
GUIDE_REACHED_YAW = np.deg2rad(0.5)  # [rad] ... and within this yaw
GUIDE_TIMEOUT = 0.5  # [s] a guide lets go after this long, reached or not (chosen: held by the robot)
SEAT_TIMEOUT = 1.0  # [s] a plug not home this long after the seal opened is wedged: the push failed (chosen)
KNOCK_LIFT = 0.0005  # [m] a jammed plug is lifted this far clear of the mouth's chamfer (chosen)


class GuidePhase(IntEnum):
    NONE = 0
    PLACE = 1  # to where the human lets go, then released
    CENTRE = 2  # the chamfer centres the plug on the socket axis at the mouth
    SEAT = 3  # down between the walls onto the seat, then latched
    KNOCK = 4  # a jam: lifted and moved aside, then released


class PartState(IntEnum):
    PREP = 0  # in the preparation area
    CARRIED = 1  # in the human's hand
    PLACED = 2  # resting on its female, seal closed
    INSERTING = 3  # seal open, on its way to the seat
    ASSEMBLED = 4  # latched


@dataclass
class PushEvent:
    """What a push on a part did."""

    t: float
    part: int  # 0-based
    success: bool
    force: float  # [N] normal force when decided
    axis_offset: float  # [m] push axis (TCP) from the part's axis
    misalignment: float  # [m] lateral offset of the part from its socket


def quat_yaw(q: np.ndarray) -> float:
    """Yaw [rad] of a wxyz quaternion."""
    w, x, y, z = q
    return float(np.arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z)))


class InsertionModel:
    """Tracks the four connector pairs and applies the insertion rules."""

    def __init__(self, model: mujoco.MjModel, params: InsertionConfig | None = None,
                 geometry: connectors.ConnectorGeometry = connectors.DEFAULT_GEOMETRY) -> None:
        self.model = model
        self.params = params or InsertionConfig()
        self._yaw_tolerance = float(np.deg2rad(self.params.yaw_tolerance_deg))  # [rad]
        self.geometry = geometry
        n = C.NUM_PARTS
        self.male_body = np.array([model.body(b).id for b in C.MALE_BODIES])
        self.female_body = np.array([model.body(b).id for b in C.FEMALE_BODIES])
        self.male_qpos = np.array([model.jnt_qposadr[model.body_jntadr[b]] for b in self.male_body])
        self.male_qvel = np.array([model.jnt_dofadr[model.body_jntadr[b]] for b in self.male_body])
        self.seal_geom = np.array([model.geom(name).id for name in C.SEAL_GEOMS])
        self.cavity_geoms = [np.array([g for g in range(model.ngeom)
                                       if (mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, g) or "")
                                       .startswith(prefix)]) for prefix in C.CAVITY_GEOM_PREFIXES]
        self.latch_eq = np.array([model.equality(name).id for name in C.LATCH_WELDS])
        self.guide_eq = np.array([model.equality(name).id for name in C.GUIDE_WELDS])
        self.seal_lock = np.array([model.equality(name).id for name in C.SEAL_LOCKS])
        self.seal_body = np.array([model.body(name).id for name in C.SEAL_BODIES])
        self.seal_qpos = np.array([model.jnt_qposadr[model.joint(name).id] for name in C.SEAL_JOINTS])
        self.carry_eq = np.array([model.equality(name).id for name in C.CARRY_WELDS])
        gripper_bodies = {model.body(b).id for b in (C.GRIPPER_BODY, *C.FINGER_BODIES)}
        self.gripper_geom = np.array([g for g in range(model.ngeom) if model.geom_bodyid[g] in gripper_bodies
                                      and model.geom_contype[g]])
        self._geom_part = np.full(model.ngeom, -1)
        for i, b in enumerate(self.male_body):
            self._geom_part[model.geom_bodyid == b] = i
        self.tcp_site = model.site(C.TCP_SITE).id
        self._is_gripper = np.zeros(model.ngeom, bool)
        self._is_gripper[self.gripper_geom] = True
        self.aligned_offset = connectors.aligned_offset(geometry)
        self.seated_offset = connectors.seated_offset(geometry)
        self.state = [PartState.PREP] * n
        self.guide = [GuidePhase.NONE] * n
        self._guide_since = [0.0] * n
        self.events: list[PushEvent] = []
        # A push is decided once per contact episode: after a decision the part is "pressed"
        # until the gripper's force on it falls below RELEASE_FORCE.
        self._pressed = [False] * n
        self._force = np.zeros(6)

    def reset(self, data: mujoco.MjData | None = None) -> None:
        """Forget the pushes; with ``data``, close the seals and release every guide and latch."""
        if data is not None:
            data.eq_active[self.seal_lock] = 1
            data.eq_active[self.guide_eq] = 0
            data.eq_active[self.latch_eq] = 0
            data.qpos[self.seal_qpos] = 0.0
        self.state = [PartState.PREP] * C.NUM_PARTS
        self.guide = [GuidePhase.NONE] * C.NUM_PARTS
        self.events = []
        self._pressed = [False] * C.NUM_PARTS

    # -- geometry ----------------------------------------------------------------
    def female_pos(self, data: mujoco.MjData, i: int) -> np.ndarray:
        return data.xpos[self.female_body[i]]

    def male_pos(self, data: mujoco.MjData, i: int) -> np.ndarray:
        return data.xpos[self.male_body[i]]

    def aligned_pose(self, data: mujoco.MjData, i: int) -> np.ndarray:
        """World position (3,) of male ``i``'s frame when aligned on its female."""
        return self.female_pos(data, i) + self.aligned_offset

    def part_top(self, data: mujoco.MjData, i: int) -> np.ndarray:
        """World position (3,) of the top centre of male ``i``."""
        return self.male_pos(data, i) + np.array([0.0, 0.0, self.geometry.male_height])

    def seated_top_z(self, data: mujoco.MjData, i: int) -> float:
        """Height [m] of male ``i``'s top when fully seated."""
        return float(self.female_pos(data, i)[2] + self.seated_offset[2] + self.geometry.male_height)

    def misalignment(self, data: mujoco.MjData, i: int) -> tuple[float, float, float]:
        """(lateral [m], |yaw| [rad], height error [m]) of male ``i`` against its aligned pose."""
        d = self.male_pos(data, i) - self.aligned_pose(data, i)
        yaw = abs(quat_yaw(data.xquat[self.male_body[i]]))
        return float(np.hypot(d[0], d[1])), yaw, float(d[2])

    def is_seated(self, data: mujoco.MjData, i: int) -> bool:
        """Male ``i`` rests aligned on its female within the capture tolerance."""
        lateral, yaw, dz = self.misalignment(data, i)
        p = self.params
        return (lateral <= p.capture_tolerance and yaw <= self._yaw_tolerance
                and abs(dz) < p.seat_height_tolerance)

    # -- human actions ----------------------------------------------------------
    def place(self, data: mujoco.MjData, i: int, error_xy: np.ndarray, yaw: float = 0.0) -> None:
        """Let go of male ``i`` over its female with lateral error ``error_xy`` (2,) [m] and ``yaw``
        [rad]: the carry weld gives way to the guide weld, which moves the part from the hand to
        ``PLACE_HEIGHT`` above that pose at a bounded speed and releases it to drop onto the seal."""
        data.eq_active[self.carry_eq[i]] = 0
        pose = self.aligned_offset + np.array([error_xy[0], error_xy[1], PLACE_HEIGHT])
        self._guide_to(data, i, pose, yaw, GuidePhase.PLACE)
        if self.state[i] != PartState.ASSEMBLED:
            self.state[i] = PartState.PLACED

    def _guide_to(self, data: mujoco.MjData, i: int, pose_in_female: np.ndarray, yaw: float,
                  phase: GuidePhase) -> None:
        """Switch on male ``i``'s guide weld toward ``pose_in_female`` (3,) [m] and ``yaw`` [rad]."""
        eq = self.guide_eq[i]
        self.model.eq_data[eq, 0:3] = 0.0
        self.model.eq_data[eq, 3:6] = pose_in_female
        self.model.eq_data[eq, 6:10] = (np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2))
        self.model.eq_data[eq, 10] = 1.0
        data.eq_active[eq] = 1
        self._wake(data, self.male_body[i])
        self.guide[i] = phase
        self._guide_since[i] = float(data.time)

    def _wake(self, data: mujoco.MjData, body: int) -> None:
        """Wake ``body``'s kinematic tree (MuJoCo's island sleeping): a part that came to rest under one
        guide sleeps, and a weld switched on or re-aimed does not wake it by itself."""
        data.tree_awake[self.model.body_treeid[body]] = 1

    def _release_guide(self, data: mujoco.MjData, i: int) -> None:
        data.eq_active[self.guide_eq[i]] = 0
        self.guide[i] = GuidePhase.NONE

    def _guide_reached(self, data: mujoco.MjData, i: int) -> bool:
        eq = self.guide_eq[i]
        d = self.male_pos(data, i) - self.female_pos(data, i) - self.model.eq_data[eq, 3:6]
        q = self.model.eq_data[eq, 6:10]
        dyaw = quat_yaw(data.xquat[self.male_body[i]]) - 2.0 * np.arctan2(q[3], q[0])
        return bool(np.linalg.norm(d) < GUIDE_REACHED and abs(dyaw) < GUIDE_REACHED_YAW)

    def pick(self, data: mujoco.MjData, i: int, hand_body: int) -> None:
        """Weld male ``i`` to the human's hand at their current relative pose."""
        if self.state[i] in (PartState.INSERTING, PartState.ASSEMBLED):
            raise ValueError(f"male {i + 1} is {self.state[i].name.lower()}: an assembled pair is not taken apart")
        eq = self.carry_eq[i]
        b = self.male_body[i]
        # relpose of body2 (male) in body1 (hand): eq_data[3:6] pos, [6:10] quat.
        R1 = data.xmat[hand_body].reshape(3, 3)
        rel_pos = R1.T @ (data.xpos[b] - data.xpos[hand_body])
        q1_inv = np.empty(4)
        mujoco.mju_negQuat(q1_inv, data.xquat[hand_body])
        rel_quat = np.empty(4)
        mujoco.mju_mulQuat(rel_quat, q1_inv, data.xquat[b])
        self.model.eq_data[eq, 0:3] = 0.0
        self.model.eq_data[eq, 3:6] = rel_pos
        self.model.eq_data[eq, 6:10] = rel_quat
        self.model.eq_data[eq, 10] = 1.0
        data.eq_active[eq] = 1
        self._release_guide(data, i)
        self.state[i] = PartState.CARRIED

    def hold_square(self, data: mujoco.MjData, i: int, hand_body: int, part_pos: np.ndarray) -> None:
        """Move the carry weld's hold of male ``i`` to ``part_pos`` (3,) [m] (where the hand means to
        hold it, e.g. beneath the palm), square to its female (upright, its yaw the female's), whatever
        the hand's orientation: a person turns the wrist to carry a part square to where it goes. The
        weld then moves the part smoothly (its own time constant)."""
        eq = self.carry_eq[i]
        R1 = data.xmat[hand_body].reshape(3, 3)
        self.model.eq_data[eq, 3:6] = R1.T @ (np.asarray(part_pos, float) - data.xpos[hand_body])
        q1_inv = np.empty(4)
        mujoco.mju_negQuat(q1_inv, data.xquat[hand_body])
        rel_quat = np.empty(4)
        mujoco.mju_mulQuat(rel_quat, q1_inv, data.xquat[self.female_body[i]])
        self.model.eq_data[eq, 6:10] = rel_quat

    # -- the push ----------------------------------------------------------------
    def push_force(self, data: mujoco.MjData, i: int) -> float:
        """Total normal force [N] the gripper's contacts exert on male ``i`` along the vertical."""
        n = data.ncon
        if n == 0:
            return 0.0
        g = data.contact.geom[:n]
        part = self._geom_part[g]
        grip = self._is_gripper[g]
        sel = np.flatnonzero(((part[:, 0] == i) & grip[:, 1]) | ((part[:, 1] == i) & grip[:, 0]))
        total = 0.0
        for k in sel:
            mujoco.mj_contactForce(self.model, data, int(k), self._force)
            frame = data.contact.frame[k].reshape(3, 3)
            total += abs(float((frame.T @ self._force[:3])[2]))
        return total

    def step(self, data: mujoco.MjData) -> list[PushEvent]:
        """Apply the rules once (call every physics step while the robot may touch a part)."""
        new: list[PushEvent] = []
        p = self.params
        for i, state in enumerate(self.state):
            if self.guide[i] != GuidePhase.NONE:
                self._advance_guide(data, i)
            if state == PartState.PLACED:
                force = self.push_force(data, i)
                if self._pressed[i]:
                    self._pressed[i] = force >= RELEASE_FORCE
                    continue
                if force < p.insertion_force:
                    continue
                self._pressed[i] = True
                # Where the push acts: the robot's push axis through the TCP (between the
                # fingertips); one finger may touch first, so the contacts' centre of pressure
                # would misjudge a centred two-finger push.
                axis = self.male_pos(data, i)
                offset_vec = data.site_xpos[self.tcp_site][:2] - axis[:2]
                axis_offset = float(np.hypot(*offset_vec))
                lateral = self.misalignment(data, i)[0]
                ok = self.is_seated(data, i) and axis_offset <= p.jam_offset
                ev = PushEvent(float(data.time), i, ok, force, axis_offset, lateral)
                new.append(ev)
                if ok:
                    self._open_seal(data, i)
                else:
                    self._knock(data, i, offset_vec)
            elif state == PartState.INSERTING:
                z = self.male_pos(data, i)[2]
                seated_z = self.female_pos(data, i)[2] + self.seated_offset[2]
                if z <= seated_z + LATCH_MARGIN:
                    self._latch(data, i)
        self.events.extend(new)
        return new

    def _advance_guide(self, data: mujoco.MjData, i: int) -> None:
        """A guide that reached its pose (or ran out of time) lets go, or hands over to the next phase."""
        phase = self.guide[i]
        reached = self._guide_reached(data, i)
        if phase == GuidePhase.CENTRE:
            if reached or data.time - self._guide_since[i] > GUIDE_TIMEOUT:
                self._guide_to(data, i, self.seated_offset, 0.0, GuidePhase.SEAT)
        elif phase == GuidePhase.SEAT:
            if data.time - self._guide_since[i] > SEAT_TIMEOUT:
                self._wedged(data, i)
        elif phase in (GuidePhase.PLACE, GuidePhase.KNOCK):
            if reached or data.time - self._guide_since[i] > GUIDE_TIMEOUT:
                self._release_guide(data, i)

    def _open_seal(self, data: mujoco.MjData, i: int) -> None:
        """The seal gives way (its lock off); the chamfer centres the plug on the socket axis (the guide
        weld, at the mouth), then the walls guide it down."""
        data.eq_active[self.seal_lock[i]] = 0
        self._wake(data, self.seal_body[i])
        self._guide_to(data, i, self.aligned_offset, 0.0, GuidePhase.CENTRE)
        self.state[i] = PartState.INSERTING

    def _wedged(self, data: mujoco.MjData, i: int) -> None:
        """The plug stuck on the walls on its way home (knocked askew while pressed): the seal springs
        back (its lock on again), the part is popped aside as in a jam, and the push counts as failed."""
        data.eq_active[self.seal_lock[i]] = 1
        self.state[i] = PartState.PLACED
        self._pressed[i] = True  # decided: the next push is a new contact episode
        for ev in reversed(self.events):
            if ev.part == i:
                ev.success = False
                break
        self._knock(data, i, np.zeros(2))

    def _knock(self, data: mujoco.MjData, i: int, offset_vec: np.ndarray) -> None:
        """The jam: the guide weld lifts the plug clear of the mouth and moves it ``knock_distance``
        aside (along its misalignment, or away from the push axis), then lets it drop."""
        d = self.male_pos(data, i)[:2] - self.aligned_pose(data, i)[:2]
        direction = d if np.hypot(*d) > np.hypot(*offset_vec) else -offset_vec
        norm = float(np.hypot(*direction))
        direction = np.array([1.0, 0.0]) if norm < 1e-9 else direction / norm
        rel = self.male_pos(data, i) - self.female_pos(data, i)
        target = np.array([rel[0] + self.params.knock_distance * direction[0],
                           rel[1] + self.params.knock_distance * direction[1],
                           self.aligned_offset[2] + self.geometry.lead_in + KNOCK_LIFT])
        self._guide_to(data, i, target, quat_yaw(data.xquat[self.male_body[i]]), GuidePhase.KNOCK)

    def _latch(self, data: mujoco.MjData, i: int) -> None:
        self._release_guide(data, i)
        eq = self.latch_eq[i]
        self.model.eq_data[eq, 0:3] = 0.0
        self.model.eq_data[eq, 3:6] = self.seated_offset
        self.model.eq_data[eq, 6:10] = (1.0, 0.0, 0.0, 0.0)
        self.model.eq_data[eq, 10] = 1.0
        data.eq_active[eq] = 1
        self.state[i] = PartState.ASSEMBLED

    @property
    def guiding(self) -> bool:
        """Whether a guide weld moves a part now."""
        return any(phase != GuidePhase.NONE for phase in self.guide)

    @property
    def assembled(self) -> list[bool]:
        return [s == PartState.ASSEMBLED for s in self.state]
