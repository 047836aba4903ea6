"""MJCF names and physical constants shared across hit_sim, with their sources.

Every string that names an element of the MuJoCo model lives here, so that
code never scatters literals (docs/models.md, "Robot"). The names are public: users' scripts,
the tests and outside evaluation scripts use them, so they are extended, never renamed.
"""

from __future__ import annotations

import math
from pathlib import Path

# --- Paths -------------------------------------------------------------------
PACKAGE_ROOT = Path(__file__).resolve().parent


def _data_root() -> Path:
    """Where the robot's and connectors' assets and the shipped scenarios are read from.

    A built wheel carries them as package data in ``hit_sim/_data/`` (``setup.py`` copies them there
    from the repository's top-level ``assets/`` and ``scenarios/``, their editable home); a source
    checkout and an editable install read those top-level folders themselves.
    """
    packaged = PACKAGE_ROOT / "_data"
    return packaged if packaged.is_dir() else PACKAGE_ROOT.parent


DATA_ROOT = _data_root()
ASSETS_DIR = DATA_ROOT / "assets"
SCENARIOS_DIR = DATA_ROOT / "scenarios"  # the shipped scenario and sweep files, found by name
ROBOT_DIR = ASSETS_DIR / "ur5e_handE"
ROBOT_XML = ROBOT_DIR / "ur5e_handE.xml"
ROBOT_SCENE_XML = ROBOT_DIR / "scene.xml"
CONNECTOR_DIR = ASSETS_DIR / "connectors"

# --- Robot names (public, see the module docstring) --------------------------
ARM_JOINTS: tuple[str, ...] = (
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "elbow_joint",
    "wrist_1_joint",
    "wrist_2_joint",
    "wrist_3_joint",
)
FINGER_JOINTS: tuple[str, ...] = ("left_finger_joint", "right_finger_joint")
ARM_ACTUATORS: tuple[str, ...] = tuple(j.replace("_joint", "") for j in ARM_JOINTS)
GRIPPER_ACTUATOR = "gripper"
FLANGE_SITE = "flange"
TCP_SITE = "tcp"
WRIST_FORCE_SENSOR = "wrist_force"
WRIST_TORQUE_SENSOR = "wrist_torque"
HOME_KEY = "home"
ROBOT_BASE_BODY = "base"
GRIPPER_BODY = "hande"
GRASP_SITE = "grasp_handle"  # where the human takes hold of the gripper
ARM_LINK_BODIES: tuple[str, ...] = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link",
                                    "wrist_2_link", "wrist_3_link")
FINGER_BODIES: tuple[str, ...] = ("left_finger", "right_finger")
# The robot's bodies whose colliding geoms count for separation and contacts with the human.
ROBOT_COLLISION_BODIES: tuple[str, ...] = (*ARM_LINK_BODIES, GRIPPER_BODY, *FINGER_BODIES)

# --- Scene names --------------------------------------------------------------
TABLE_BODY = "table"
TABLE_TOP_GEOM = "table_top"
TABLE_HALF = (0.6, 0.6, 0.02)  # [m] table top half sizes (chosen)
TABLE_CENTER_Y = 0.35  # [m] the table spans y in [-0.25, 0.95]; the robot's base at its near edge's middle (chosen)
TOP_CAMERA = "top"
SIDE_CAMERA = "side"
CAMERAS: tuple[str, ...] = (TOP_CAMERA, SIDE_CAMERA)
HUMAN_WRIST_BODY = "human_wrist"  # the mocap target the script moves
HUMAN_ARM_BODY = "human_arm"  # the dynamic hand and forearm, driven toward the target by the HUMAN_DRIVE_PREFIX servos
HUMAN_ARM_JOINT = "human_arm_free"
HUMAN_DRIVE_PREFIX = "human_arm_drive_"  # + x, y, z, rx, ry, rz: the force-bounded servos mocap target -> dynamic arm
HUMAN_TARGET_SITE = "human_wrist_target"  # the mocap target's site, the drive's reference
HUMAN_WRIST_SITE = "human_wrist_site"
HUMAN_GRIP_SITE = "human_grip"  # the front of the fingers, where the hand holds a part or the gripper
# The rest of the person (hit_sim.human.anthropometry; docs/models.md, "The person"): a standing upper
# body whose parts are dynamic bodies, each driven by force-bounded servos toward a mocap target the
# script poses.
HUMAN_TORSO_BODY = "human_torso"  # trunk, head and the resting left arm; origin at the right hip
HUMAN_TORSO_TARGET = "human_torso_target"  # its mocap target (the trunk's lean)
HUMAN_UPPER_ARM_BODY = "human_upper_arm"  # right upper arm; origin at the right shoulder, +x to the elbow
HUMAN_UPPER_ARM_TARGET = "human_upper_arm_target"
# (dynamic body, mocap target, drive prefix) of every part of the person; the right forearm and hand
# first. A segment's drive is six servos named prefix + x, y, z, rx, ry, rz (MuJoCo site
# transmissions from the target's site, target + "_site" (HUMAN_TARGET_SITE for the wrist), to the
# body's origin site, body + "_origin" (HUMAN_WRIST_SITE for the wrist)).
HUMAN_SEGMENTS: tuple[tuple[str, str, str], ...] = (
    (HUMAN_ARM_BODY, HUMAN_WRIST_BODY, HUMAN_DRIVE_PREFIX),
    (HUMAN_UPPER_ARM_BODY, HUMAN_UPPER_ARM_TARGET, "human_upper_arm_drive_"),
    (HUMAN_TORSO_BODY, HUMAN_TORSO_TARGET, "human_torso_drive_"),
)
DRIVE_AXES: tuple[str, ...] = ("x", "y", "z", "rx", "ry", "rz")
HUMAN_BODIES: tuple[str, ...] = tuple(s[0] for s in HUMAN_SEGMENTS)
# Every geom of the person, one body region of ISO/TS 15066 each (HUMAN_CONTACT_LIMITS below); the
# first two are the right hand and forearm (the order of old).
HUMAN_GEOMS: tuple[str, ...] = (
    "human_hand", "human_forearm", "human_upper_arm",
    "human_skull", "human_face", "human_neck", "human_shoulders", "human_chest", "human_abdomen",
    "human_left_upper_arm", "human_left_forearm", "human_left_hand",
)
# Contact sensors (MuJoCo ``contact`` sensors, net force of every contact between the robot's
# subtree and the named geom, evaluated inside mj_step), in HUMAN_GEOMS order.
PART_CONTACT_SENSORS: tuple[str, ...] = tuple(f"robot_male_{i}_contact" for i in range(1, 5))
HUMAN_CONTACT_SENSORS: tuple[str, ...] = (
    "robot_hand_contact", "robot_forearm_contact",
    *(f"robot_{g.removeprefix('human_')}_contact" for g in HUMAN_GEOMS[2:]),
)
# Keypoints of an upper-body skeleton detector (OpenPose's BODY_25 / COCO-18 order: nose, neck, right
# shoulder, elbow, wrist, left shoulder, elbow, wrist), sites on the person's bodies. The right
# wrist is the body ``human_arm``'s origin (the site HUMAN_WRIST_SITE), as the trackers know it.
HUMAN_KEYPOINTS: tuple[str, ...] = ("nose", "neck", "right_shoulder", "right_elbow", "right_wrist",
                                    "left_shoulder", "left_elbow", "left_wrist")
HUMAN_KEYPOINT_SITES: tuple[str, ...] = tuple(
    HUMAN_WRIST_SITE if k == "right_wrist" else f"human_kp_{k}" for k in HUMAN_KEYPOINTS)
RIGHT_WRIST_KEYPOINT = HUMAN_KEYPOINTS.index("right_wrist")  # 4
# Each keypoint's own segments: the geoms that never occlude it (it lies on or in them); every
# other geom of the person does (self-occlusion), as the robot, the table and the parts do.
HUMAN_KEYPOINT_OWN_GEOMS: tuple[tuple[str, ...], ...] = (
    ("human_skull", "human_face"),  # nose
    ("human_neck", "human_shoulders", "human_chest"),  # neck
    ("human_shoulders", "human_chest", "human_upper_arm"),  # right shoulder
    ("human_upper_arm", "human_forearm"),  # right elbow
    ("human_forearm", "human_hand"),  # right wrist
    ("human_shoulders", "human_chest", "human_left_upper_arm"),  # left shoulder
    ("human_left_upper_arm", "human_left_forearm"),  # left elbow
    ("human_left_forearm", "human_left_hand"),  # left wrist
)
# The person as the robot's perception knows it (speed and separation monitoring, hit_sim.safety.ssm):
# capsules between tracked keypoints (HUMAN_KEYPOINTS names), each a non-colliding geom on its own
# mocap body that the monitor poses every tick. (name, from keypoint, to keypoint).
TRACKED_SEGMENTS: tuple[tuple[str, str, str], ...] = (
    ("tracked_head", "neck", "nose"),
    ("tracked_shoulders", "right_shoulder", "left_shoulder"),
    ("tracked_trunk", "neck", "neck"),  # from the neck straight down (no hip keypoint)
    ("tracked_right_upper_arm", "right_shoulder", "right_elbow"),
    ("tracked_right_forearm", "right_elbow", "right_wrist"),
    ("tracked_right_hand", "right_wrist", "right_wrist"),  # the forearm's line continued
    ("tracked_left_upper_arm", "left_shoulder", "left_elbow"),
    ("tracked_left_forearm", "left_elbow", "left_wrist"),
    ("tracked_left_hand", "left_wrist", "left_wrist"),
)
WRIST_COMPLIANCE_JOINTS = ("wrist_compliance_x", "wrist_compliance_y", "wrist_compliance_z")  # scene.wrist_stiffness
NUM_PARTS = 4  # the four male/female connector pairs of the task (paper §IV-A)
REGION_SITES: tuple[str, ...] = tuple(f"region_{i}" for i in range(1, NUM_PARTS + 1))
PREP_SITE = "prep_area"
MALE_BODIES: tuple[str, ...] = tuple(f"male_{i}" for i in range(1, NUM_PARTS + 1))
FEMALE_BODIES: tuple[str, ...] = tuple(f"female_{i}" for i in range(1, NUM_PARTS + 1))
SEAL_GEOMS: tuple[str, ...] = tuple(f"{f}_seal" for f in FEMALE_BODIES)  # resists insertion
SEAL_BODIES: tuple[str, ...] = tuple(f"{f}_seal_plate" for f in FEMALE_BODIES)  # the seal on its slide
SEAL_JOINTS: tuple[str, ...] = tuple(f"{f}_seal_slide" for f in FEMALE_BODIES)
SEAL_LOCKS: tuple[str, ...] = tuple(f"{f}_seal_lock" for f in FEMALE_BODIES)  # joint equality: seal closed
SEAT_GEOMS: tuple[str, ...] = tuple(f"{f}_seat" for f in FEMALE_BODIES)  # where a seated male rests
CAVITY_GEOM_PREFIXES: tuple[str, ...] = tuple(f"{f}_cavity_" for f in FEMALE_BODIES)  # socket walls
CARRY_WELDS: tuple[str, ...] = tuple(f"carry_{i}" for i in range(1, NUM_PARTS + 1))  # hand holds male i
LATCH_WELDS: tuple[str, ...] = tuple(f"latch_{i}" for i in range(1, NUM_PARTS + 1))  # male i latched home
# Soft welds female i -> male i that move the part at a bounded speed (placing, the chamfer, a jam).
GUIDE_WELDS: tuple[str, ...] = tuple(f"guide_{i}" for i in range(1, NUM_PARTS + 1))

# --- Intention labels and modes ---------------------------------------------------
# Low level (paper §IV-C, §IV-D): the order of the trace's ``p_low`` and ``gt_low``; high level:
# the order of ``p_high`` and ``gt_high``, and the values of the trace column ``mode``.
LOW_LABELS: tuple[str, ...] = ("part_1", "part_2", "part_3", "part_4", "prep_area", "failure_recovery")
HIGH_LABELS: tuple[str, ...] = ("coexistence", "cooperation")
MIF_LABELS: tuple[str, ...] = LOW_LABELS[:5]  # the coexistence intentions the MIF tracks
PREP_LABEL = LOW_LABELS.index("prep_area")  # 4
FAILURE_RECOVERY_LABEL = LOW_LABELS.index("failure_recovery")  # 5
COEXISTENCE_MODE = HIGH_LABELS.index("coexistence")  # 0: the coexistence module drives the robot
COOPERATION_MODE = HIGH_LABELS.index("cooperation")  # 1: the cooperation module (the human guides) drives it

# --- Collision bits (contype / conaffinity masks; a pair collides when the contype of one
# meets the conaffinity of the other). hit_sim.cell.scene's docstring tabulates who meets whom.
WORLD_BITS = 1  # table, floor
ROBOT_BITS = 2
MALE_BITS = 4
HUMAN_BITS = 8  # every geom of the person (collides with table, floor, male parts and robot)
SEAL_BITS = 16  # seal, seat and socket walls (fixed at compile time; the seal opens by sliding away)
FEMALE_BITS = 32  # female housings

# --- Physics ------------------------------------------------------------------
PHYSICS_DT = 0.002  # [s] F/T sensor at 500 Hz (paper §IV-B)
TRACKING_HZ = 30.0  # [Hz] skeleton tracking and low-level tracker (paper §IV-B, §IV-C)
HIGH_LEVEL_HZ = 5.0  # [Hz] high-level tracker (paper §IV-D)
GRAVITY = 9.81  # [m/s^2] standard gravity, rounded (MuJoCo's default)

# --- Robot poses --------------------------------------------------------------
# Home pose: elbow up, tool pointing down, TCP about 0.4 m in front of the base
# and 0.3 m above the table (chosen; with the base yawed in the scene so that
# "in front" faces the task regions).
HOME_QPOS = (-math.pi / 2, -1.9, 1.9, -1.5708, -1.5708, 0.0)  # [rad]
TCP_TO_FINGERTIP = 0.004  # [m] the fingertips reach this far past the tcp site (chosen)

# --- UR5e (Universal Robots, "DH parameters for calculations of kinematics and dynamics") ---
UR5E_DH_A = (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0)  # [m]
UR5E_DH_D = (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996)  # [m]
UR5E_DH_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)  # [rad]
UR5E_LINK_MASS = (3.761, 8.058, 2.846, 1.37, 1.3, 0.365)  # [kg]
# Centre of mass of link i in DH frame i [m] (same UR table).
UR5E_LINK_COM = (
    (0.0, -0.02561, 0.00193),
    (0.2125, 0.0, 0.11336),
    (0.15, 0.0, 0.0265),
    (0.0, -0.0018, 0.01634),
    (0.0, 0.0018, 0.01634),
    (0.0, 0.0, -0.001159),
)
UR5E_BASE_MASS = 4.0  # [kg] base casing; not in the DH table (chosen, the base is fixed)
UR5E_JOINT_RANGE = (
    (-2 * math.pi, 2 * math.pi),
    (-2 * math.pi, 2 * math.pi),
    (-math.pi, math.pi),  # elbow: +-pi in practice (UR5e datasheet)
    (-2 * math.pi, 2 * math.pi),
    (-2 * math.pi, 2 * math.pi),
    (-2 * math.pi, 2 * math.pi),
)
UR5E_MAX_JOINT_SPEED = math.radians(180.0)  # [rad/s] UR5e datasheet, every joint
UR5E_MAX_TCP_SPEED = 1.0  # [m/s] UR5e datasheet
UR5E_REACH = 0.85  # [m] UR5e datasheet (reach 850 mm)
# Default accelerations of URScript's motion commands (Universal Robots, "The URScript Programming
# Language": movej a = 1.4 rad/s^2, movel a = 1.2 m/s^2; speedj and speedl take an a without a default,
# and these are used for them too, chosen).
URSCRIPT_JOINT_ACCEL = 1.4  # [rad/s^2]
URSCRIPT_TOOL_ACCEL = 1.2  # [m/s^2]
# The guided ramp (chosen): while guided the set points ramp at most at this TCP acceleration and
# this joint acceleration, the ``a`` argument a program gives URScript's speedl / speedj for a
# hand-guided motion (URScript's defaults, 1.2 m/s^2 and 1.4 rad/s^2, are for programmed moves).
# It is a safety net that the guided admittance stays inside: its 10 kg virtual mass under a hand's
# 25 N at most, plus its damping at the hand's speeds, asks for under 4 m/s^2. A ramp that binds
# inside the hand-admittance loop makes it a rate-limited loop, which settles into a limit cycle
# (docs/models.md, "Guidance": the 2.5 m/s^2 ramp did, at 1.2 Hz and +-4 cm, for stiff hands).
GUIDED_TOOL_ACCEL = 5.0  # [m/s^2]
# A TCP acceleration of 5 m/s^2 needs up to about 8 rad/s^2 on the base joints at the cell's
# reach (0.6 m lever); the joint bound keeps the ramp inside that (chosen).
GUIDED_JOINT_ACCEL = 8.0  # [rad/s^2]
# The tick's Cartesian commands (a move to a TCP pose, a TCP velocity) ramp as URScript's movel and
# speedl do: the tool's acceleration is bounded (URSCRIPT_TOOL_ACCEL), and the joints take what the
# tool's path needs, within the servo's own set-point rate (the arm actuators' ctrlrange, the larger
# of the two joint accelerations above). movej's joint bound, 1.4 rad/s^2, would slow the TCP to
# about 0.45 m/s^2 in the work cell.
CARTESIAN_JOINT_ACCEL = max(URSCRIPT_JOINT_ACCEL, GUIDED_JOINT_ACCEL)  # [rad/s^2]
# Rated joint torques [N m] (UR5e datasheet: size 3 joints 150, size 1 joints 28).
UR5E_JOINT_TORQUE = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)
# Wrist F/T sensor (UR5e datasheet): range and precision.
FT_FORCE_RANGE = 50.0  # [N]
FT_FORCE_PRECISION = 3.5  # [N]
FT_TORQUE_RANGE = 10.0  # [N m]
FT_TORQUE_PRECISION = 0.2  # [N m]

# --- Robotiq Hand-E (Robotiq Hand-E manual) -----------------------------------
HANDE_STROKE = 0.050  # [m] total, 25 mm per finger
HANDE_FINGER_TRAVEL = 0.025  # [m]
HANDE_MASS = 1.0  # [kg] about 1 kg
HANDE_GRIP_FORCE = (20.0, 185.0)  # [N]

# --- Contact force limits ------------------------------------------------------
# ISO/TS 15066:2016, Annex A, Table A.2: permissible quasi-static contact force per body region [N].
ISO_TS_15066_SKULL_FORCE = 130.0  # skull and forehead
ISO_TS_15066_FACE_FORCE = 65.0  # face
ISO_TS_15066_NECK_FORCE = 150.0  # neck
ISO_TS_15066_BACK_FORCE = 210.0  # back and shoulders
ISO_TS_15066_CHEST_FORCE = 140.0  # chest
ISO_TS_15066_ABDOMEN_FORCE = 110.0  # abdomen
ISO_TS_15066_UPPER_ARM_FORCE = 150.0  # upper arm and elbow joint
ISO_TS_15066_HAND_FORCE = 140.0  # [N] hand and fingers (palm and back of the hand)
ISO_TS_15066_FOREARM_FORCE = 160.0  # [N] lower arm and wrist joint
HUMAN_CONTACT_LIMITS: tuple[float, ...] = (  # HUMAN_GEOMS order
    ISO_TS_15066_HAND_FORCE, ISO_TS_15066_FOREARM_FORCE, ISO_TS_15066_UPPER_ARM_FORCE,
    ISO_TS_15066_SKULL_FORCE, ISO_TS_15066_FACE_FORCE, ISO_TS_15066_NECK_FORCE, ISO_TS_15066_BACK_FORCE,
    ISO_TS_15066_CHEST_FORCE, ISO_TS_15066_ABDOMEN_FORCE,
    ISO_TS_15066_UPPER_ARM_FORCE, ISO_TS_15066_FOREARM_FORCE, ISO_TS_15066_HAND_FORCE,
)
# A push presses a part with what the insertion needs: at most this (docs/models.md,
# "Contact forces, measured on every physics step"; the Hand-E's 185 N grip, Robotiq Hand-E manual,
# is the part's order of magnitude; the value chosen).
MAX_PART_FORCE = 150.0  # [N]
