"""The work cell of paper §IV-A, composed in code with MuJoCo's MjSpec.

A table with the UR5e + Hand-E mounted on it; four square task regions
(``region_1`` … ``region_4``), each holding a fixed female connector; a
rectangular preparation area (``prep_area``) holding the four male connectors
as free bodies; the ``top`` and ``side`` cameras of the paper; and the human's
right wrist as a mocap target (``human_wrist``) driving, by six force-bounded
servos (``human_arm_drive_*``), a dynamic hand and forearm (``human_arm``) that collide with
the table, the parts and the robot, carry a part (weld ``carry_i``) and pull the
gripper through a force-limited spring-damper (``hit_sim.cell.coupling.HandCoupling``);
and the rest of the person (docs/models.md, "The person"): the trunk with head and resting left arm
(``human_torso``) and the right upper arm (``human_upper_arm``), dynamic bodies
driven likewise toward mocap targets posed from the wrist (``hit_sim.human.posture``).

Collision groups (the bit masks of ``hit_sim.constants``; a pair collides when
``contype`` of one meets ``conaffinity`` of the other):

====  ===================  ==================================================
bit   what                 collides with
====  ===================  ==================================================
1     table, floor         robot, male parts, human
2     robot                table, male parts, human, female housings
4     male parts           table, robot, other males, seal/seat, human
8     the person           robot, table, floor, male parts
16    seal, seat, walls    male parts (the insertion model, see insertion.py)
32    female housings      robot
====  ===================  ==================================================
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.cell import connectors
from hit_sim.config import SceneConfig
from hit_sim.constants import (
    FEMALE_BITS,
    HOME_QPOS,
    HUMAN_BITS,
    MALE_BITS,
    ROBOT_BITS,
    SEAL_BITS,
    WORLD_BITS,
)
from hit_sim.errors import ModelError
from hit_sim.human import anthropometry as A
from hit_sim.human.posture import Skeleton, left_arm_in_trunk, mat_to_quat

# Contacts that carry the push through a few-gram part must be stiff (chosen): impedance close to 1.
STIFF_SOLIMP = [0.99, 0.9999, 0.0005, 0.5, 2]
# Geom priority of the parts' and sockets' stiff geoms (chosen). MuJoCo takes every contact parameter
# (condim, friction, solref, solimp) from the geom of higher priority, so a part's contact with the robot,
# the table or the person is as stiff as the part; between two of these geoms (a part in its socket, two
# parts) the priorities are equal and MuJoCo combines them as usual (friction the larger, solref and
# solimp the average of equal values). Priority replaces the per-geom solmix that MuJoCo 4.1 removed;
# with it the part's sliding friction (0.8) also holds against the fingers, the floor and the person
# (under solmix the larger coefficient, 1.0, held there). docs/models.md, "Work cell", its contact
# parameters.
PART_PRIORITY = 1

# A contact sensor's intprm: data = force (bit 1 of mjtConDataField), reduce = netforce (3), one
# value: the net contact force [N] of all matching contacts (MuJoCo's "contact" sensor; a subtree as
# the first object: ``objtype`` xbody).
CONTACT_NETFORCE = [1 << int(mujoco.mjtConDataField.mjCONDATA_FORCE), 3, 1]
# The seal plate: a few grams (chosen), damped on its slide so it yields without bouncing (chosen).
SEAL_MASS = 0.002  # [kg]
SEAL_DAMPING = 0.5  # [N s/m]
# The guide welds move a part to a pose at a bounded speed (chosen): a 20 ms time constant moves it
# at most d / (e * 20 ms), 0.1 m/s (0.2 mm a step) for a 5 mm move.
GUIDE_SOLREF = (0.02, 1.0)
TABLE_HALF = C.TABLE_HALF  # [m] table top half sizes (hit_sim.constants)
TABLE_CENTER_Y = C.TABLE_CENTER_Y  # [m]
# The person's dimensions and masses: hit_sim.human.anthropometry (sources there).
HAND_HALF = A.HAND_HALF
HAND_OFFSET = A.HAND_OFFSET
FOREARM = ((0.0, 0.0, 0.0), (-A.FOREARM_LENGTH, 0.0, 0.0), A.FOREARM_RADIUS)  # from, to [m], radius [m]
HAND_MASS = A.HAND_MASS
FOREARM_MASS = A.FOREARM_MASS
# Each of the person's dynamic bodies is driven toward its mocap target by six servos (chosen): a
# 15 ms time constant, critically damped, smooths the target's 30 Hz steps and follows a 1.5 m/s
# reach within about 2 * 15 ms * 1.5 m/s = 45 mm at its fastest, with no lag at the reach's end ...
ARM_DRIVE_TAU = 0.015  # [s]
# ... bounded per axis like a person's (chosen): 25 N is about three times what the subjects'
# fastest reach needs (the hand and forearm, 1.65 kg, at a minimum-jerk reach's peak acceleration,
# 5.77 D / T^2 = 4.5 m/s^2 for 0.5 m in 0.8 s) and keeps an arm pushing on an obstacle (the robot)
# far under ISO/TS 15066's 140 N for the hand (at most sqrt(3) * 25 = 43 N quasi-static; at 40 N a
# cooperation bump reached 139 N).
ARM_DRIVE_FORCE = 25.0  # [N]
ARM_DRIVE_TORQUE = 5.0  # [N m] (chosen, with the same margin over the reach's rotations)
# The trunk (with head and left arm, about 35 kg, gravity compensated) leans slowly: its drive
# pushes at most this on what it meets (chosen: under ISO/TS 15066's 110 N for the abdomen with the
# torque's share added at the chest's lever of about 0.4 m).
TORSO_DRIVE_FORCE = 40.0  # [N]
TORSO_DRIVE_TORQUE = 20.0  # [N m]
# The skin's contacts (chosen): a 10 ms time constant keeps a body from sinking more than a few
# millimetres into the robot or the table while its drive pushes it on.
SKIN_SOLREF = (0.01, 1.0)


def look_at_xyaxes(pos: np.ndarray, target: np.ndarray, up: tuple[float, float, float] = (0, 0, 1)) -> np.ndarray:
    """MuJoCo camera ``xyaxes`` (6,) for a camera at ``pos`` looking at ``target``."""
    z = np.asarray(pos, float) - np.asarray(target, float)
    z /= np.linalg.norm(z)
    x = np.cross(np.asarray(up, float), z)
    if np.linalg.norm(x) < 1e-9:
        x = np.array([1.0, 0.0, 0.0])
    x /= np.linalg.norm(x)
    y = np.cross(z, x)
    return np.concatenate([x, y])


@dataclass(frozen=True)
class Layout:
    """World positions [m] derived from a :class:`SceneConfig`."""

    table_z: float
    region_centers: np.ndarray  # (4, 3), on the table surface
    region_half_size: float
    prep_center: np.ndarray  # (3,)
    prep_half_size: np.ndarray  # (2,)
    male_start: np.ndarray  # (4, 3) male body origins in the prep area
    base_pos: np.ndarray  # (3,)

    @classmethod
    def from_config(cls, cfg: SceneConfig) -> Layout:
        if len(cfg.region_centers) != C.NUM_PARTS:
            raise ModelError(f"scene.region_centers must list {C.NUM_PARTS} regions, got {len(cfg.region_centers)}")
        z = cfg.table_height
        regions = np.array([[x, y, z] for x, y in cfg.region_centers], dtype=float)
        prep = np.array([cfg.prep_center[0], cfg.prep_center[1], z])
        hx = cfg.prep_half_size[0]
        xs = prep[0] + np.linspace(-0.75 * hx, 0.75 * hx, C.NUM_PARTS)
        males = np.array([[x, prep[1], z + 0.0005] for x in xs])
        return cls(z, regions, cfg.region_half_size, prep, np.asarray(cfg.prep_half_size, float), males,
                   np.array([0.0, 0.0, z]))


def _add_box_geoms(body: mujoco.MjsBody, boxes: list[connectors.Box], prefix: str, *, contype: int,
                   conaffinity: int, rgba: tuple[float, ...]) -> None:
    for box in boxes:
        g = body.add_geom()
        g.name = f"{prefix}_{box.name}"
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size = box.half_size
        g.pos = box.pos
        g.contype = contype
        g.conaffinity = conaffinity
        g.group = 3
        g.rgba = rgba


def person_skeleton(cfg: SceneConfig) -> Skeleton:
    """The person's fixed frame in the cell of ``cfg`` (the trunk's pivot beneath the shoulder)."""
    return Skeleton(np.asarray(cfg.human_shoulder, float))


def _add_segment(spec: mujoco.MjSpec, body: str, target: str, drive: str, pos: np.ndarray,
                 rot: np.ndarray) -> mujoco.MjsBody:
    """A mocap target and a dynamic body at the pose (``pos`` (3,), ``rot`` (3, 3)), each with a site
    at its origin for the drive (:func:`_add_drive`, once the body's geoms are in); the body's
    geoms are the caller's."""
    del drive  # named by the caller's _add_drive
    quat = mat_to_quat(rot)
    world = spec.worldbody
    goal = world.add_body(name=target, pos=pos, quat=quat, mocap=True)
    goal.add_site(name=C.HUMAN_TARGET_SITE if body == C.HUMAN_ARM_BODY else f"{target}_site",
                  size=[0.004, 0, 0], rgba=[1, 0.6, 0.2, 0.5], group=5)
    seg = world.add_body(name=body, pos=pos, quat=quat)
    seg.add_freejoint(name=f"{body}_free")
    # The legs and shoulders carry the person's weight: gravity compensated, so the drive only moves it.
    seg.gravcomp = 1.0
    # It is posed by the script every tick: it never sleeps (a sleeping body would ignore its drive).
    seg.sleep = mujoco.mjtSleepPolicy.mjSLEEP_NEVER
    if body != C.HUMAN_ARM_BODY:  # (the arm's origin site is HUMAN_WRIST_SITE, added with its sites)
        seg.add_site(name=f"{body}_origin", size=[0.004, 0, 0], group=5)
    return seg


def _add_drive(spec: mujoco.MjSpec, segment: tuple[str, str, str], mass: float, inertia: float, force: float,
               torque: float) -> None:
    """The six servos that drive ``segment`` (body, target, prefix) toward its target: MuJoCo's site
    transmission with a reference site (the body's offset and rotation in the target's frame), each a
    critically damped spring-damper of time constant ``ARM_DRIVE_TAU`` for a body of ``mass`` [kg]
    and ``inertia`` [kg m^2] about its origin, bounded to ``force`` [N] / ``torque`` [N m] per axis:
    the body follows the script while nothing is in its way and pushes on what stops it no harder."""
    body, target, prefix = segment
    site = C.HUMAN_WRIST_SITE if body == C.HUMAN_ARM_BODY else f"{body}_origin"
    ref = C.HUMAN_TARGET_SITE if body == C.HUMAN_ARM_BODY else f"{target}_site"
    for k, axis in enumerate(C.DRIVE_AXES):
        gear = [0.0] * 6
        gear[k] = 1.0
        m, cap = (mass, force) if k < 3 else (inertia, torque)
        kp, kv = m / ARM_DRIVE_TAU**2, 2.0 * m / ARM_DRIVE_TAU
        spec.add_actuator(name=f"{prefix}{axis}", trntype=mujoco.mjtTrn.mjTRN_SITE, target=site, refsite=ref,
                          gear=gear, gaintype=mujoco.mjtGain.mjGAIN_FIXED, gainprm=[kp] + [0.0] * 9,
                          biastype=mujoco.mjtBias.mjBIAS_AFFINE, biasprm=[0.0, -kp, -kv] + [0.0] * 7,
                          forcelimited=True, forcerange=[-cap, cap])


def _add_person(spec: mujoco.MjSpec, lay: Layout, cfg: SceneConfig) -> None:
    """The person (docs/models.md, "The person"): trunk with head, both arms; every geom collides
    with the robot, the table, the floor and the male parts (bit HUMAN_BITS), none with another of
    the person's.

    The script moves the mocap target ``human_wrist``; the right hand and forearm are the dynamic
    body ``human_arm`` driven toward it by force-bounded servos. The trunk (with the left arm) and the
    right upper arm are dynamic bodies driven likewise toward targets that :class:`hit_sim.human.body.HumanBody`
    poses from the wrist (:mod:`hit_sim.human.posture`), so everything moves smoothly between the
    script's 30 Hz poses and is stopped by what it touches.
    """
    start = lay.prep_center + np.array([0.0, 0.12, 0.25])
    pose = person_skeleton(cfg).pose(start)
    skin, shirt = [0.86, 0.68, 0.56, 1], [0.3, 0.4, 0.6, 1]
    affinity = ROBOT_BITS | WORLD_BITS | MALE_BITS  # robot, table and floor, male parts
    names = iter(C.HUMAN_SEGMENTS)
    G = {g.removeprefix("human_"): g for g in C.HUMAN_GEOMS}
    KP = dict(zip(C.HUMAN_KEYPOINTS, C.HUMAN_KEYPOINT_SITES, strict=True))

    def geom(body: mujoco.MjsBody, name: str, kind: mujoco.mjtGeom, mass: float, rgba: list[float],
             **kw: object) -> None:
        body.add_geom(name=name, type=kind, mass=mass, rgba=rgba, contype=HUMAN_BITS, conaffinity=affinity,
                      solref=list(SKIN_SOLREF), **kw)

    box, capsule, sphere = mujoco.mjtGeom.mjGEOM_BOX, mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_SPHERE
    l1, w, lt = A.UPPER_ARM_LENGTH, A.SHOULDER_WIDTH, A.TRUNK_LENGTH
    (r_wrist, r_fore), (r_shoulder, r_upper), (hip, trunk) = pose.segments

    arm = _add_segment(spec, *next(names), r_wrist, r_fore)  # human_arm
    arm.add_site(name=C.HUMAN_WRIST_SITE, size=[0.008, 0, 0], rgba=[1, 0.2, 0.2, 1], group=4)
    # Where the hand holds things (a part, the gripper): the middle of the fingers' front.
    arm.add_site(name=C.HUMAN_GRIP_SITE, pos=[HAND_OFFSET[0] + HAND_HALF[0], 0.0, HAND_OFFSET[2]],
                 size=[0.006, 0, 0], group=4)
    geom(arm, G["hand"], box, HAND_MASS, skin, size=HAND_HALF, pos=HAND_OFFSET)
    geom(arm, G["forearm"], capsule, FOREARM_MASS, shirt, fromto=list(FOREARM[0]) + list(FOREARM[1]),
         size=[FOREARM[2], 0, 0])

    upper = _add_segment(spec, *next(names), r_shoulder, r_upper)  # human_upper_arm
    geom(upper, G["upper_arm"], capsule, A.UPPER_ARM_MASS, shirt, fromto=[0, 0, 0, l1, 0, 0],
         size=[A.UPPER_ARM_RADIUS, 0, 0])
    upper.add_site(name=KP["right_elbow"], pos=[l1, 0, 0], size=[0.008, 0, 0], group=4)

    torso = _add_segment(spec, *next(names), hip, trunk)  # human_torso, origin at the right hip
    mid = w / 2
    head_z = lt + A.NECK_LENGTH + A.HEAD_LENGTH / 2
    face_y = -(A.SKULL_RADIUS - A.FACE_HALF[1] + 0.01)  # the plate stands 1 cm out of the skull
    head_neck = A.HEAD_NECK_MASS
    geom(torso, G["skull"], sphere, 0.75 * head_neck, skin, size=[A.SKULL_RADIUS, 0, 0], pos=[mid, 0, head_z])
    geom(torso, G["face"], box, 0.1 * head_neck, skin, size=A.FACE_HALF, pos=[mid, face_y, head_z - 0.01])
    geom(torso, G["neck"], capsule, 0.15 * head_neck, skin, size=[A.NECK_RADIUS, 0, 0],
         fromto=[mid, 0, lt, mid, 0, lt + A.NECK_LENGTH])
    geom(torso, G["shoulders"], capsule, 0.15 * A.THORAX_MASS, shirt, size=[A.SHOULDERS_RADIUS, 0, 0],
         fromto=[0, 0, lt, w, 0, lt])
    geom(torso, G["chest"], box, 0.85 * A.THORAX_MASS, shirt,
         size=[A.CHEST_WIDTH_HALF, A.TRUNK_DEPTH_HALF, (A.CHEST_TOP - A.ABDOMEN_TOP) / 2],
         pos=[mid, 0, (A.CHEST_TOP + A.ABDOMEN_TOP) / 2])
    geom(torso, G["abdomen"], box, A.ABDOMEN_MASS, shirt,
         size=[A.ABDOMEN_WIDTH_HALF, A.TRUNK_DEPTH_HALF, A.ABDOMEN_TOP / 2], pos=[mid, 0, A.ABDOMEN_TOP / 2])
    torso.add_site(name=KP["nose"], pos=[mid + A.NOSE_IN_SKULL[0], A.NOSE_IN_SKULL[1], head_z + A.NOSE_IN_SKULL[2]],
                   size=[0.008, 0, 0], group=4)
    torso.add_site(name=KP["neck"], pos=[mid, 0, lt], size=[0.008, 0, 0], group=4)
    torso.add_site(name=KP["right_shoulder"], pos=[0, 0, lt], size=[0.008, 0, 0], group=4)
    torso.add_site(name=KP["left_shoulder"], pos=[w, 0, lt], size=[0.008, 0, 0], group=4)

    # The left arm, at rest on the trunk (anthropometry.LEFT_ARM_*): upper arm, forearm, hand.
    l_shoulder, l_elbow, l_wrist = left_arm_in_trunk()
    geom(torso, G["left_upper_arm"], capsule, A.UPPER_ARM_MASS, shirt, fromto=[*l_shoulder, *l_elbow],
         size=[A.UPPER_ARM_RADIUS, 0, 0])
    geom(torso, G["left_forearm"], capsule, FOREARM_MASS, shirt, fromto=[*l_elbow, *l_wrist],
         size=[A.FOREARM_RADIUS, 0, 0])
    x = (l_wrist - l_elbow) / A.FOREARM_LENGTH  # the hand continues the forearm, its back outward (+x)
    z = np.array([1.0, 0.0, 0.0]) - x[0] * x
    z /= np.linalg.norm(z)
    R_hand = np.column_stack([x, np.cross(z, x), z])
    geom(torso, G["left_hand"], box, HAND_MASS, skin, size=HAND_HALF, pos=l_wrist + R_hand @ np.asarray(HAND_OFFSET),
         quat=mat_to_quat(R_hand))
    torso.add_site(name=KP["left_elbow"], pos=l_elbow, size=[0.008, 0, 0], group=4)
    torso.add_site(name=KP["left_wrist"], pos=l_wrist, size=[0.008, 0, 0], group=4)

    # The drives, with each body's mass and (roughly: the gains' time constant, not the dynamics,
    # depends on it) its inertia about its origin.
    arm_mass = HAND_MASS + FOREARM_MASS
    arm_inertia = FOREARM_MASS * A.FOREARM_LENGTH**2 / 3.0 + HAND_MASS * (A.FOREARM_LENGTH * 0.2) ** 2
    _add_drive(spec, C.HUMAN_SEGMENTS[0], arm_mass, arm_inertia, ARM_DRIVE_FORCE, ARM_DRIVE_TORQUE)
    _add_drive(spec, C.HUMAN_SEGMENTS[1], A.UPPER_ARM_MASS, A.UPPER_ARM_MASS * l1**2 / 3.0, ARM_DRIVE_FORCE,
               ARM_DRIVE_TORQUE)
    torso_mass = A.HEAD_NECK_MASS + A.THORAX_MASS + A.ABDOMEN_MASS + A.UPPER_ARM_MASS + arm_mass
    _add_drive(spec, C.HUMAN_SEGMENTS[2], torso_mass, torso_mass * (0.6 * lt) ** 2, TORSO_DRIVE_FORCE,
               TORSO_DRIVE_TORQUE)


# The tracked body's capsules (the monitor's view of the person, hit_sim.safety.ssm.TrackedBody): radius and
# length [m] per TRACKED_SEGMENTS entry, from the person's dimensions (anthropometry).
TRACKED_SHAPES: dict[str, tuple[float, float]] = {
    "tracked_head": (A.SKULL_RADIUS, A.NECK_LENGTH + A.HEAD_LENGTH / 2),
    "tracked_shoulders": (A.TRUNK_DEPTH_HALF, A.SHOULDER_WIDTH),
    "tracked_trunk": (A.CHEST_WIDTH_HALF, A.TRUNK_LENGTH),
    "tracked_right_upper_arm": (A.UPPER_ARM_RADIUS, A.UPPER_ARM_LENGTH),
    "tracked_right_forearm": (A.FOREARM_RADIUS, A.FOREARM_LENGTH),
    "tracked_right_hand": (A.HAND_HALF[1], A.HAND_OFFSET[0] + 2 * A.HAND_HALF[0]),
    "tracked_left_upper_arm": (A.UPPER_ARM_RADIUS, A.UPPER_ARM_LENGTH),
    "tracked_left_forearm": (A.FOREARM_RADIUS, A.FOREARM_LENGTH),
    "tracked_left_hand": (A.HAND_HALF[1], A.HAND_OFFSET[0] + 2 * A.HAND_HALF[0]),
}


def _add_tracked_body(spec: mujoco.MjSpec) -> None:
    """The person as perception knows it: one capsule per TRACKED_SEGMENTS entry, each on its own mocap
    body, colliding with nothing and weighing nothing (the separation monitor poses them from the
    tracked keypoints and measures the robot against them; the physics never sees them)."""
    for name, _, _ in C.TRACKED_SEGMENTS:
        radius, length = TRACKED_SHAPES[name]
        body = spec.worldbody.add_body(name=name, pos=[0.0, 0.0, -10.0], mocap=True)
        body.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[radius, length / 2, 0.0],
                      contype=0, conaffinity=0, group=5, rgba=[0.9, 0.3, 0.9, 0.25])


def build_spec(cfg: SceneConfig | None = None) -> mujoco.MjSpec:
    """The work cell as an editable :class:`mujoco.MjSpec`, composed element by element (the order
    fixes the model's indices)."""
    cfg = cfg or SceneConfig()
    lay = Layout.from_config(cfg)
    spec = _robot_spec(lay)
    _add_wrist_compliance(spec, cfg)
    _add_floor_and_lights(spec)
    _add_table(spec, lay)
    _add_regions(spec, lay)
    geo = connectors.DEFAULT_GEOMETRY
    _add_connector_meshes(spec)
    _add_females(spec, lay, geo)
    _add_males(spec, lay, geo)
    _add_person(spec, lay, cfg)
    _add_tracked_body(spec)
    _add_part_welds(spec)
    _add_contact_sensors(spec)
    _add_cameras(spec, lay)
    return spec


def _robot_spec(lay: Layout) -> mujoco.MjSpec:
    """The UR5e with the Hand-E (``assets/ur5e_handE``) as the cell's spec: its options (2 ms implicit
    steps, sleeping parts), the offscreen buffer and light, the base at the table's near edge."""
    spec = mujoco.MjSpec.from_file(str(C.ROBOT_XML))
    spec.modelname = "hit_sim_workcell"
    for key in list(spec.keys):
        spec.delete(key)
    spec.meshdir = str(C.ROBOT_DIR / "assets")
    spec.option.timestep = C.PHYSICS_DT
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    # Parts at rest sleep (MuJoCo's island sleeping): a resting connector costs nothing until the
    # hand, the robot or a change of its state wakes it. Trials stay deterministic.
    spec.option.enableflags |= mujoco.mjtEnableBit.mjENBL_SLEEP
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1080
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    spec.stat.center = [0.0, 0.4, lay.table_z]
    spec.stat.extent = 1.2
    spec.body(C.ROBOT_BASE_BODY).pos = lay.base_pos
    return spec


def _add_wrist_compliance(spec: mujoco.MjSpec, cfg: SceneConfig) -> None:
    """The arm's elasticity lumped at the tool (``scene.wrist_stiffness`` > 0): three slide joints with
    that stiffness and ``scene.wrist_damping`` between the flange and the Hand-E, so that what the
    gripper meets is met through a spring in series with the arm (docs/models.md, "Series
    compliance"). None with 0 (the rigid tool of the generated model)."""
    if cfg.wrist_stiffness <= 0.0:
        return
    gripper = spec.body(C.GRIPPER_BODY)
    for name, axis in zip(C.WRIST_COMPLIANCE_JOINTS, ((1, 0, 0), (0, 1, 0), (0, 0, 1)), strict=True):
        gripper.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis),
                          stiffness=cfg.wrist_stiffness, damping=cfg.wrist_damping)


def _add_floor_and_lights(spec: mujoco.MjSpec) -> None:
    """A checkered floor and two lights."""
    world = spec.worldbody
    tex = spec.add_texture(name="floor_tex", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                           rgb1=[0.25, 0.3, 0.35], rgb2=[0.18, 0.22, 0.27])
    floor_mat = spec.add_material(name="floor_mat", texrepeat=[6, 6], reflectance=0.1)
    floor_mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    floor = world.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[3, 3, 0.05],
                           material="floor_mat", contype=WORLD_BITS, conaffinity=ROBOT_BITS | MALE_BITS)
    del floor
    world.add_light(name="key_light", pos=[0.5, 0.2, 2.5], dir=[-0.2, 0.1, -1.0], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL,
                    diffuse=[0.6, 0.6, 0.6], castshadow=False)
    world.add_light(name="fill_light", pos=[-1.0, 1.5, 2.0], dir=[0.4, -0.5, -0.7], diffuse=[0.3, 0.3, 0.3],
                    castshadow=False)


def _add_table(spec: mujoco.MjSpec, lay: Layout) -> None:
    """The table: its top (colliding with the robot and the male parts) and four legs."""
    world = spec.worldbody
    table = world.add_body(name=C.TABLE_BODY, pos=[0.0, TABLE_CENTER_Y, lay.table_z - TABLE_HALF[2]])
    table.add_geom(name=C.TABLE_TOP_GEOM, type=mujoco.mjtGeom.mjGEOM_BOX, size=TABLE_HALF, rgba=[0.55, 0.45, 0.35, 1],
                   contype=WORLD_BITS, conaffinity=ROBOT_BITS | MALE_BITS, friction=[0.6, 0.005, 0.0001])
    for sx in (-1, 1):
        for sy in (-1, 1):
            leg_h = (lay.table_z - 2 * TABLE_HALF[2]) / 2
            table.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.025, 0.025, leg_h],
                           pos=[sx * (TABLE_HALF[0] - 0.05), sy * (TABLE_HALF[1] - 0.05), -TABLE_HALF[2] - leg_h],
                           rgba=[0.3, 0.3, 0.3, 1], contype=0, conaffinity=0)


def _add_regions(spec: mujoco.MjSpec, lay: Layout) -> None:
    """The four task regions and the preparation area, as sites on the table top."""
    world = spec.worldbody
    for i, center in enumerate(lay.region_centers):
        world.add_site(name=C.REGION_SITES[i], type=mujoco.mjtGeom.mjGEOM_BOX, pos=center + [0, 0, 0.0005],
                       size=[lay.region_half_size, lay.region_half_size, 0.0005], rgba=[0.2, 0.6, 0.9, 0.35])
    world.add_site(name=C.PREP_SITE, type=mujoco.mjtGeom.mjGEOM_BOX, pos=lay.prep_center + [0, 0, 0.0005],
                   size=[lay.prep_half_size[0], lay.prep_half_size[1], 0.0005], rgba=[0.9, 0.7, 0.2, 0.35])


def _add_connector_meshes(spec: mujoco.MjSpec) -> None:
    """The connectors' generated meshes (``assets/connectors``)."""
    mesh_files = connectors.mesh_paths()
    for name, path in mesh_files.items():
        spec.add_mesh(name=f"connector_{name}", file=str(path))


def _add_females(spec: mujoco.MjSpec, lay: Layout, geo: connectors.ConnectorGeometry) -> None:
    """A female part on each region: its housing, the sealed mouth (a locked slide) and the seat,
    and the socket walls that guide a plug home."""
    world = spec.worldbody
    fx, fy, fz = geo.female_size
    aligned_z = float(connectors.aligned_offset(geo)[2])
    seated_z = float(connectors.seated_offset(geo)[2])
    for i, center in enumerate(lay.region_centers):
        fem = world.add_body(name=C.FEMALE_BODIES[i], pos=center)
        fem.add_geom(name=f"female_{i + 1}_visual", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="connector_female",
                     rgba=[0.85, 0.85, 0.8, 1], contype=0, conaffinity=0, group=1)
        fem.add_geom(name=f"female_{i + 1}_housing", type=mujoco.mjtGeom.mjGEOM_BOX,
                     size=[fx / 2, fy / 2, fz / 2], pos=[0, 0, fz / 2], contype=FEMALE_BITS,
                     conaffinity=ROBOT_BITS, group=3, rgba=[0.5, 0.5, 0.5, 0.2])
        # Seal: holds an aligned male with its plug tip lead_in deep in the mouth until a push
        # opens it. It is a plate on a vertical slide, locked by a joint equality (seal_lock_i);
        # the insertion model opens it by switching the lock off (eq_active), and the plug then
        # pushes it down out of the way. Seat: where the male's plug bottom rests when inserted.
        margin = 0.004
        travel = aligned_z - seated_z
        seal = fem.add_body(name=C.SEAL_BODIES[i], pos=[0, 0, (aligned_z + seated_z) / 2])
        seal.add_joint(name=C.SEAL_JOINTS[i], type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1],
                       range=[-travel - 0.001, 0.0], limited=True, damping=SEAL_DAMPING)
        seal.add_geom(name=C.SEAL_GEOMS[i], type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=[fx / 2 + margin, fy / 2 + margin, travel / 2], contype=SEAL_BITS, conaffinity=0,
                      group=3, rgba=[0.2, 0.8, 0.2, 0.2], solref=[0.004, 1.0], solimp=STIFF_SOLIMP,
                      priority=PART_PRIORITY, mass=SEAL_MASS)
        lock = spec.add_equality(name=C.SEAL_LOCKS[i], type=mujoco.mjtEq.mjEQ_JOINT, name1=C.SEAL_JOINTS[i],
                                 active=True, solref=[0.004, 1.0], solimp=STIFF_SOLIMP)
        lock.data[:5] = [0, 0, 0, 0, 0]  # the slide's position held at 0: the seal closed
        fem.add_geom(name=C.SEAT_GEOMS[i], type=mujoco.mjtGeom.mjGEOM_BOX,
                     size=[fx / 2, fy / 2, seated_z / 2], pos=[0, 0, seated_z / 2],
                     contype=SEAL_BITS, conaffinity=0, group=3, rgba=[0.8, 0.2, 0.2, 0.2],
                     solref=[0.004, 1.0], solimp=STIFF_SOLIMP, priority=PART_PRIORITY)
        # Socket walls, compiled colliding with the males: they guide the plug home. Their top
        # lead_in stops short of the rim: the mouth's chamfer, where an aligned plug tip rests
        # (a placed part within the chamfer's capture touches no wall).
        lead_in = geo.lead_in
        for box in connectors.female_collision_boxes(geo):
            if box.name == "floor":
                continue
            half = np.array(box.half_size, float)
            pos = np.array(box.pos, float)
            half[2] -= lead_in / 2
            pos[2] -= lead_in / 2
            fem.add_geom(name=C.CAVITY_GEOM_PREFIXES[i] + box.name, type=mujoco.mjtGeom.mjGEOM_BOX,
                         size=half, pos=pos, contype=SEAL_BITS, conaffinity=0, group=3,
                         rgba=[0.5, 0.5, 0.9, 0.2], solref=[0.004, 1.0], solimp=STIFF_SOLIMP,
                         priority=PART_PRIORITY)
        fem.add_site(name=f"female_{i + 1}_axis", pos=[0, 0, fz], size=[0.002, 0, 0], group=4)


def _add_males(spec: mujoco.MjSpec, lay: Layout, geo: connectors.ConnectorGeometry) -> None:
    """The four male parts in the preparation area, free bodies of collision boxes at the part's mass."""
    world = spec.worldbody
    colors = ([0.85, 0.2, 0.2, 1], [0.2, 0.65, 0.25, 1], [0.2, 0.35, 0.85, 1], [0.9, 0.6, 0.1, 1])
    male_boxes = connectors.male_collision_boxes(geo)
    for i, start in enumerate(lay.male_start):
        male = world.add_body(name=C.MALE_BODIES[i], pos=start)
        male.add_freejoint(name=f"male_{i + 1}_free")
        male.add_geom(name=f"male_{i + 1}_visual", type=mujoco.mjtGeom.mjGEOM_MESH, meshname="connector_male",
                      rgba=colors[i], contype=0, conaffinity=0, group=1, mass=0)
        _add_box_geoms(male, male_boxes, f"male_{i + 1}", contype=MALE_BITS,
                       conaffinity=WORLD_BITS | ROBOT_BITS | MALE_BITS | SEAL_BITS, rgba=[0.5, 0.5, 0.5, 0.3])
        for g in male.geoms:
            if g.name.endswith(("_housing", "_plug", "_key_rib")):
                g.friction = [0.8, 0.005, 0.0001]
                g.solimp = STIFF_SOLIMP
                g.solref = [0.004, 1.0]
                g.priority = PART_PRIORITY  # the part's stiff contact parameters win over the robot's
        male.add_site(name=f"male_{i + 1}_top", pos=[0, 0, geo.male_height], size=[0.002, 0, 0], group=4)
        # Inertia from the collision boxes at the part's total mass.
        total_volume = sum(float(np.prod(2 * b.half_size)) for b in male_boxes)
        for g in male.geoms:
            if g.name.endswith(("_housing", "_plug", "_key_rib")):
                g.density = geo.male_mass / total_volume


def _add_part_welds(spec: mujoco.MjSpec) -> None:
    """Per part, the welds the insertion rules and the hand switch: carried, latched, guided."""
    for i in range(C.NUM_PARTS):
        spec.add_equality(name=C.CARRY_WELDS[i], type=mujoco.mjtEq.mjEQ_WELD, name1=C.HUMAN_ARM_BODY,
                          name2=C.MALE_BODIES[i], objtype=mujoco.mjtObj.mjOBJ_BODY, active=False,
                          solref=[0.01, 1.0])
        spec.add_equality(name=C.LATCH_WELDS[i], type=mujoco.mjtEq.mjEQ_WELD, name1=C.FEMALE_BODIES[i],
                          name2=C.MALE_BODIES[i], objtype=mujoco.mjtObj.mjOBJ_BODY, active=False,
                          solref=[0.01, 1.0])
        spec.add_equality(name=C.GUIDE_WELDS[i], type=mujoco.mjtEq.mjEQ_WELD, name1=C.FEMALE_BODIES[i],
                          name2=C.MALE_BODIES[i], objtype=mujoco.mjtObj.mjOBJ_BODY, active=False,
                          solref=list(GUIDE_SOLREF))


def _add_contact_sensors(spec: mujoco.MjSpec) -> None:
    """The contact forces a part or the person would feel, measured inside mj_step on every physics
    step: the net force of the robot's contacts with each male part and with each of the person's
    geoms."""
    for i, name in enumerate(C.PART_CONTACT_SENSORS):
        spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=mujoco.mjtObj.mjOBJ_XBODY,
                        objname=C.ROBOT_BASE_BODY, reftype=mujoco.mjtObj.mjOBJ_BODY, refname=C.MALE_BODIES[i],
                        intprm=CONTACT_NETFORCE)
    for name, geom in zip(C.HUMAN_CONTACT_SENSORS, C.HUMAN_GEOMS, strict=True):
        spec.add_sensor(name=name, type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=mujoco.mjtObj.mjOBJ_XBODY,
                        objname=C.ROBOT_BASE_BODY, reftype=mujoco.mjtObj.mjOBJ_GEOM, refname=geom,
                        intprm=CONTACT_NETFORCE)


def _add_cameras(spec: mujoco.MjSpec, lay: Layout) -> None:
    """The two perception cameras (top, side) and an overview for videos."""
    world = spec.worldbody
    cam_target = np.array([0.0, 0.45, lay.table_z])
    top_pos = np.array([0.0, 0.45, lay.table_z + 1.25])
    world.add_camera(name=C.TOP_CAMERA, pos=top_pos, xyaxes=[1, 0, 0, 0, 1, 0], fovy=58)
    side_pos = np.array([1.05, 0.40, lay.table_z + 0.45])
    world.add_camera(name=C.SIDE_CAMERA, pos=side_pos, xyaxes=look_at_xyaxes(side_pos, cam_target), fovy=60)
    world.add_camera(name="overview", pos=[1.3, -0.6, lay.table_z + 0.9],
                     xyaxes=look_at_xyaxes(np.array([1.3, -0.6, lay.table_z + 0.9]), cam_target), fovy=50)


def _add_home_key(spec: mujoco.MjSpec, model: mujoco.MjModel) -> None:
    qpos = model.qpos0.copy()
    for name, q in zip(C.ARM_JOINTS, HOME_QPOS, strict=True):
        qpos[model.joint(name).qposadr[0]] = q
    spec.add_key(name=C.HOME_KEY, qpos=qpos, mpos=model.body_pos[model.body_mocapid >= 0].ravel(),
                 mquat=model.body_quat[model.body_mocapid >= 0].ravel(), ctrl=np.zeros(model.nu))


def build_model(cfg: SceneConfig | None = None) -> mujoco.MjModel:
    """Compile the default work cell (or the layout of ``cfg``) into a :class:`mujoco.MjModel`."""
    spec = build_spec(cfg)
    try:
        model = spec.compile()
        _add_home_key(spec, model)
        return spec.compile()
    except ValueError as exc:  # MuJoCo reports compile errors as ValueError
        raise ModelError(f"the work cell does not compile: {exc}") from None


def write_xml(folder: str | Path, cfg: SceneConfig | None = None) -> Path:
    """Write the work cell as ``workcell.xml`` plus its meshes into ``folder``; returns the XML path.

    Any MuJoCo client opens the result (``python -m mujoco.viewer --mjcf=FOLDER/workcell.xml``).
    """
    folder = Path(folder)
    mesh_dir = folder / "assets"
    mesh_dir.mkdir(parents=True, exist_ok=True)
    spec = build_spec(cfg)
    model = spec.compile()
    _add_home_key(spec, model)
    for mesh in spec.meshes:
        src = Path(mesh.file)
        if not src.is_absolute():
            src = C.ROBOT_DIR / "assets" / src
        shutil.copyfile(src, mesh_dir / src.name)
        mesh.file = src.name
    spec.meshdir = str(mesh_dir.resolve())
    xml = spec.to_xml().replace(f'meshdir="{mesh_dir.resolve()}', 'meshdir="assets')
    path = folder / "workcell.xml"
    path.write_text(xml)
    return path
