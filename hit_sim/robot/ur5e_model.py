"""Generate ``assets/ur5e_handE/``: the UR5e built from Universal Robots' DH table plus a Hand-E.

Run ``python -m hit_sim.robot.ur5e_model`` to regenerate ``ur5e_handE.xml``,
``scene.xml`` and the link meshes under ``assets/``. The generated files are
committed; a test checks they equal what this module writes.

Kinematics. Each body's frame is DH frame ``i-1`` rotated by the joint angle
``theta_i`` about its z axis; the next body sits at ``(a_i, 0, d_i)`` rotated by
``Rx(alpha_i)``. Forward kinematics of the compiled model is therefore exactly
UR's standard DH chain (``T_i = Rz(theta_i) Tz(d_i) Tx(a_i) Rx(alpha_i)``), with
UR's zero position and positive joint directions, and the ``flange`` site is DH
frame 6.

Dynamics. Link masses and centres of mass are UR's; link inertias are those of
solid cylinders around the link geometry (chosen: UR publishes no inertia
tensors in that table). Joints are driven by velocity servos (``kv`` gains
chosen) whose force is limited to the rated joint torque. Each servo's velocity
set point is its activation (``act``, limited to 180 deg/s), which integrates
the control: ``ctrl`` is the set point's rate [rad/s^2], limited to the Cartesian commands' joint acceleration
(``hit_sim.constants.CARTESIAN_JOINT_ACCEL``, 8 rad/s^2), so commands ramp inside ``mj_step`` as a
UR5e's ``speedj`` ramps them. Gravity is
compensated through the actuators (``gravcomp`` + ``actuatorgravcomp``), so
contacts and external forces still act on the arm and show on the wrist F/T
sensor.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh

from hit_sim import constants as C
from hit_sim.constants import HOME_QPOS, TCP_TO_FINGERTIP

# Velocity-actuator gains [N m s/rad] (chosen: stiff enough to track commanded
# joint speeds within a few percent under the push force, soft enough for a
# 2 ms implicit step).
KV = (1500.0, 1500.0, 1000.0, 150.0, 150.0, 100.0)
ARMATURE = (1.0, 1.0, 0.5, 0.15, 0.15, 0.15)  # [kg m^2] reflected rotor inertia (chosen)
JOINT_DAMPING = (1.0, 1.0, 1.0, 0.2, 0.2, 0.2)  # [N m s/rad] (chosen)

# Link geometry [m]: housing radius and tube radius (chosen to look like a UR5e).
HOUSING_R = (0.060, 0.060, 0.046, 0.046, 0.046, 0.046)
TUBE_R = (0.0, 0.045, 0.038, 0.0, 0.0, 0.0)
UPPER_ARM_Z = 0.120  # upper-arm tube offset along the shoulder axis (chosen: near UR's COM z, 0.113, for the looks)
FOREARM_Z = 0.020  # forearm tube offset along the elbow axis (chosen, for the looks)

# Hand-E (Robotiq Hand-E manual dimensions, rounded).
HANDE_COUPLING = (0.0375, 0.012)  # radius, height [m]
HANDE_BODY = (0.0415, 0.031, 0.045)  # half sizes of the housing box [m]
HANDE_BODY_Z = 0.012 + 0.045  # centre of the housing along the tool axis [m]
FINGER_HALF = (0.0075, 0.011, 0.024)  # half sizes of one finger [m]
FINGER_BASE_Z = 0.012 + 0.090  # where fingers leave the housing [m]
FINGER_OPEN_X = 0.0085  # finger centre offset from the axis when closed [m]
TCP_Z = FINGER_BASE_Z + 2 * FINGER_HALF[2] - TCP_TO_FINGERTIP  # between the fingertips [m]
HANDE_BODY_MASS = 0.86  # [kg] housing + coupling: the Hand-E's ~1 kg (Hand-E manual) less the fingers (split chosen)
FINGER_MASS = 0.07  # [kg] each (chosen: the rest of the Hand-E's ~1 kg)
GRIPPER_KP = 1500.0  # [N/m] finger position servo (chosen)
GRIPPER_FORCE = 130.0  # [N] force limit per finger (chosen, within the Hand-E manual's 20-185 N grip range)


def rx(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]], dtype=float)


def quat_rx(angle: float) -> tuple[float, float, float, float]:
    return (math.cos(angle / 2), math.sin(angle / 2), 0.0, 0.0)


def dh_forward(q: np.ndarray) -> np.ndarray:
    """Flange pose in the base frame from UR's DH table. ``q`` (6,) [rad] -> (4, 4)."""
    T = np.eye(4)
    for i in range(6):
        ct, st = math.cos(q[i]), math.sin(q[i])
        ca, sa = math.cos(C.UR5E_DH_ALPHA[i]), math.sin(C.UR5E_DH_ALPHA[i])
        a, d = C.UR5E_DH_A[i], C.UR5E_DH_D[i]
        A = np.array(
            [
                [ct, -st * ca, st * sa, a * ct],
                [st, ct * ca, -ct * sa, a * st],
                [0.0, sa, ca, d],
                [0.0, 0.0, 0.0, 1.0],
            ]
        )
        T = T @ A
    return T


@dataclass(frozen=True)
class Segment:
    """A cylinder between two points of a body frame [m]."""

    p0: tuple[float, float, float]
    p1: tuple[float, float, float]
    radius: float


def link_segments(i: int) -> list[Segment]:
    """Cylinders that make up link ``i`` (0 = base) in its body frame."""
    d, a = C.UR5E_DH_D, C.UR5E_DH_A
    if i == 0:
        return [Segment((0, 0, 0), (0, 0, 0.09), 0.075)]
    if i == 1:  # shoulder: housing up the pan axis, then across the lift axis
        r = HOUSING_R[0]
        return [
            Segment((0, 0, 0.09), (0, 0, d[0] + 0.02), r),
            Segment((0, 0.06, d[0]), (0, -0.07, d[0]), r),
        ]
    if i == 2:  # upper arm: shoulder-lift axis is local z; tube along -x
        r, t = HOUSING_R[1], TUBE_R[1]
        return [
            Segment((0, 0, 0.0), (0, 0, UPPER_ARM_Z + 0.05), r),
            Segment((0, 0, UPPER_ARM_Z), (a[1], 0, UPPER_ARM_Z), t),
            Segment((a[1], 0, FOREARM_Z - 0.04), (a[1], 0, UPPER_ARM_Z + 0.05), r),
        ]
    if i == 3:  # forearm
        t = TUBE_R[2]
        return [
            Segment((0, 0, FOREARM_Z), (a[2] + 0.03, 0, FOREARM_Z), t),
            Segment((a[2], 0, -0.05), (a[2], 0, FOREARM_Z + 0.03), HOUSING_R[2]),
        ]
    if i == 4:  # wrist 1: housing along its axis up to the wrist-2 axis
        r = HOUSING_R[3]
        return [Segment((0, 0, 0.05), (0, 0, d[3] + 0.0), r), Segment((0, 0.05, d[3]), (0, -0.04, d[3]), r)]
    if i == 5:  # wrist 2
        r = HOUSING_R[4]
        return [Segment((0, 0, 0.03), (0, 0, d[4]), r), Segment((0, 0.04, d[4]), (0, -0.04, d[4]), r)]
    r = HOUSING_R[5]  # wrist 3: short disk up to the flange
    return [Segment((0, 0, 0.04), (0, 0, d[5]), r)]


def _cylinder_mesh(seg: Segment) -> trimesh.Trimesh:
    p0, p1 = np.asarray(seg.p0, float), np.asarray(seg.p1, float)
    return trimesh.creation.cylinder(radius=seg.radius, segment=np.stack([p0, p1]), sections=32)


def link_mesh(i: int) -> trimesh.Trimesh:
    """Visual mesh of link ``i`` in its body frame [m]."""
    return trimesh.util.concatenate([_cylinder_mesh(s) for s in link_segments(i)])


def hande_mesh() -> trimesh.Trimesh:
    """Visual mesh of the Hand-E housing and coupling in the flange frame [m]."""
    coupling = trimesh.creation.cylinder(
        radius=HANDE_COUPLING[0], segment=[[0, 0, 0], [0, 0, HANDE_COUPLING[1]]], sections=32
    )
    body = trimesh.creation.box(extents=2 * np.asarray(HANDE_BODY))
    body.apply_translation([0, 0, HANDE_BODY_Z])
    rail = trimesh.creation.box(extents=[0.07, 0.022, 0.004])
    rail.apply_translation([0, 0, FINGER_BASE_Z + 0.002])
    return trimesh.util.concatenate([coupling, body, rail])


def link_com_body(i: int) -> np.ndarray:
    """UR's centre of mass of link ``i`` (1..6) expressed in our body frame [m]."""
    k = i - 1
    offset = np.array([C.UR5E_DH_A[k], 0.0, C.UR5E_DH_D[k]])
    return offset + rx(C.UR5E_DH_ALPHA[k]) @ np.asarray(C.UR5E_LINK_COM[k])


def cylinder_inertia(mass: float, segs: list[Segment], com: np.ndarray) -> np.ndarray:
    """Diagonal inertia [kg m^2] of ``mass`` spread over the segments' cylinders (about ``com``, body axes)."""
    vols = np.array([math.pi * s.radius**2 * np.linalg.norm(np.subtract(s.p1, s.p0)) for s in segs])
    inertia = np.zeros((3, 3))
    for s, v in zip(segs, vols, strict=True):
        m = mass * v / vols.sum()
        p0, p1 = np.asarray(s.p0, float), np.asarray(s.p1, float)
        L = float(np.linalg.norm(p1 - p0))
        u = (p1 - p0) / L
        i_ax = 0.5 * m * s.radius**2
        i_tr = m * (3 * s.radius**2 + L**2) / 12.0
        Ic = i_tr * np.eye(3) + (i_ax - i_tr) * np.outer(u, u)
        r = 0.5 * (p0 + p1) - com
        inertia += Ic + m * (r @ r * np.eye(3) - np.outer(r, r))
    return np.diag(inertia).copy()


def _fmt(v: np.ndarray | tuple[float, ...] | list[float]) -> str:
    return " ".join(f"{x:.6g}" for x in np.asarray(v, float).ravel())


def _capsules(segs: list[Segment], shrink: float = 0.9) -> list[str]:
    return [
        f'<geom class="collision" type="capsule" fromto="{_fmt(s.p0)} {_fmt(s.p1)}" size="{s.radius * shrink:.4g}"/>'
        for s in segs
    ]


LINK_NAMES = (C.ROBOT_BASE_BODY, *C.ARM_LINK_BODIES)


def robot_xml() -> str:
    """MJCF text of the UR5e + Hand-E (loads on its own)."""
    lines: list[str] = []
    add = lines.append
    add('<mujoco model="ur5e_handE">')
    add("  <!-- Generated by `python -m hit_sim.robot.ur5e_model`; edit the generator, not this file. -->")
    add('  <compiler angle="radian" meshdir="assets" autolimits="true"/>')
    add(f'  <option timestep="{C.PHYSICS_DT}" integrator="implicitfast"/>')
    add("  <default>")
    add('    <default class="ur5e">')
    add('      <joint axis="0 0 1" actuatorgravcomp="true"/>')
    add('      <default class="visual"><geom type="mesh" contype="0" conaffinity="0" group="2" rgba="0.7 0.72 0.75 1"/></default>')
    robot_meets = C.WORLD_BITS | C.MALE_BITS | C.HUMAN_BITS | C.FEMALE_BITS
    add(f'      <default class="collision"><geom group="3" contype="{C.ROBOT_BITS}" conaffinity="{robot_meets}" '
        'rgba="0.6 0.3 0.3 0.3" friction="0.8 0.01 0.001"/></default>')
    add("    </default>")
    add("  </default>")
    add("  <asset>")
    for name in LINK_NAMES:
        add(f'    <mesh name="{name}" file="{name}.obj"/>')
    add('    <mesh name="hande" file="hande.obj"/>')
    add("  </asset>")
    add("  <worldbody>")
    # Base body: fixed; its frame is UR's DH base frame.
    indent = "    "
    add(f'{indent}<body name="{C.ROBOT_BASE_BODY}" childclass="ur5e">')
    add(f'{indent}  <inertial pos="0 0 0.04" mass="{C.UR5E_BASE_MASS}" diaginertia="0.0061 0.0061 0.01"/>')
    add(f'{indent}  <geom class="visual" mesh="base" rgba="0.25 0.27 0.3 1"/>')
    for g in _capsules(link_segments(0)):
        add(f"{indent}  {g}")
    pos = np.zeros(3)
    quat = (1.0, 0.0, 0.0, 0.0)
    depth = 1
    for i in range(1, 7):
        ind = indent + "  " * depth
        segs = link_segments(i)
        com = link_com_body(i)
        inertia = cylinder_inertia(C.UR5E_LINK_MASS[i - 1], segs, com)
        lo, hi = C.UR5E_JOINT_RANGE[i - 1]
        add(f'{ind}<body name="{LINK_NAMES[i]}" pos="{_fmt(pos)}" quat="{_fmt(quat)}" gravcomp="1">')
        add(f'{ind}  <inertial pos="{_fmt(com)}" mass="{C.UR5E_LINK_MASS[i - 1]}" diaginertia="{_fmt(inertia)}"/>')
        add(
            f'{ind}  <joint name="{C.ARM_JOINTS[i - 1]}" range="{lo:.6f} {hi:.6f}" armature="{ARMATURE[i - 1]}" '
            f'damping="{JOINT_DAMPING[i - 1]}"/>'
        )
        rgba = ' rgba="0.2 0.4 0.7 1"' if i in (1, 4, 6) else ""
        add(f'{ind}  <geom class="visual" mesh="{LINK_NAMES[i]}"{rgba}/>')
        for g in _capsules(segs):
            add(f"{ind}  {g}")
        pos = np.array([C.UR5E_DH_A[i - 1], 0.0, C.UR5E_DH_D[i - 1]])
        quat = quat_rx(C.UR5E_DH_ALPHA[i - 1])
        depth += 1
    # Hand-E on the flange (DH frame 6).
    ind = indent + "  " * depth
    add(f'{ind}<body name="{C.GRIPPER_BODY}" pos="{_fmt(pos)}" quat="{_fmt(quat)}" gravcomp="1">')
    add(f'{ind}  <site name="{C.FLANGE_SITE}" size="0.005" rgba="1 0 0 1" group="4"/>')
    add(f'{ind}  <inertial pos="0 0 {HANDE_BODY_Z:.4f}" mass="{HANDE_BODY_MASS}" diaginertia="0.0009 0.0011 0.0008"/>')
    add(f'{ind}  <geom class="visual" mesh="hande" rgba="0.15 0.15 0.17 1"/>')
    add(f'{ind}  <geom class="collision" type="box" size="{_fmt(HANDE_BODY)}" pos="0 0 {HANDE_BODY_Z:.4f}"/>')
    add(f'{ind}  <site name="{C.GRASP_SITE}" pos="0 0 {HANDE_BODY_Z:.4f}" size="0.006" rgba="0 1 0 1" group="4"/>')
    add(f'{ind}  <site name="{C.TCP_SITE}" pos="0 0 {TCP_Z:.4f}" size="0.004" rgba="0 0 1 1" group="4"/>')
    fz = FINGER_BASE_Z + FINGER_HALF[2]
    for finger, sign, jname in ((C.FINGER_BODIES[0], -1.0, C.FINGER_JOINTS[0]),
                                (C.FINGER_BODIES[1], 1.0, C.FINGER_JOINTS[1])):
        add(f'{ind}  <body name="{finger}" pos="{sign * FINGER_OPEN_X:.4f} 0 {fz:.4f}" gravcomp="1">')
        add(
            f'{ind}    <joint name="{jname}" type="slide" axis="{sign:.0f} 0 0" range="0 {C.HANDE_FINGER_TRAVEL}" '
            f'armature="0.01" damping="5" actuatorgravcomp="true"/>'
        )
        add(f'{ind}    <inertial pos="0 0 0" mass="{FINGER_MASS}" diaginertia="1.5e-5 1.5e-5 5e-6"/>')
        add(f'{ind}    <geom class="visual" type="box" size="{_fmt(FINGER_HALF)}" rgba="0.35 0.35 0.38 1"/>')
        add(f'{ind}    <geom class="collision" type="box" size="{_fmt(FINGER_HALF)}" friction="1.0 0.01 0.001"/>')
        add(f"{ind}  </body>")
    add(f"{ind}</body>")
    for depth_i in range(depth, 0, -1):
        add(indent + "  " * (depth_i - 1) + "</body>")
    add("  </worldbody>")
    add("  <equality>")
    add(
        f'    <joint name="finger_coupling" joint1="{C.FINGER_JOINTS[1]}" joint2="{C.FINGER_JOINTS[0]}" '
        'polycoef="0 1 0 0 0" solref="0.005 1"/>'
    )
    add("  </equality>")
    add("  <actuator>")
    for j, a, kv, tau in zip(C.ARM_JOINTS, C.ARM_ACTUATORS, KV, C.UR5E_JOINT_TORQUE, strict=True):
        vmax, amax = C.UR5E_MAX_JOINT_SPEED, C.CARTESIAN_JOINT_ACCEL
        add(
            f'    <general name="{a}" joint="{j}" dyntype="integrator" gainprm="{kv}" biastype="affine" '
            f'biasprm="0 0 {-kv}" ctrlrange="{-amax:.6f} {amax:.6f}" actlimited="true" '
            f'actrange="{-vmax:.6f} {vmax:.6f}" forcerange="{-tau} {tau}"/>'
        )
    add(
        f'    <position name="{C.GRIPPER_ACTUATOR}" joint="{C.FINGER_JOINTS[0]}" kp="{GRIPPER_KP}" '
        f'ctrlrange="0 {C.HANDE_FINGER_TRAVEL}" forcerange="{-GRIPPER_FORCE} {GRIPPER_FORCE}"/>'
    )
    add("  </actuator>")
    add("  <sensor>")
    add(f'    <force name="{C.WRIST_FORCE_SENSOR}" site="{C.FLANGE_SITE}"/>')
    add(f'    <torque name="{C.WRIST_TORQUE_SENSOR}" site="{C.FLANGE_SITE}"/>')
    add("  </sensor>")
    q = ", ".join(f"{x:.4f}" for x in HOME_QPOS)
    add("  <keyframe>")
    add(f'    <!-- home: tool pointing down over the table, q = [{q}] -->')
    add(f'    <key name="{C.HOME_KEY}" qpos="{_fmt(HOME_QPOS)} 0 0" ctrl="0 0 0 0 0 0 0"/>')
    add("  </keyframe>")
    add("</mujoco>")
    return "\n".join(lines) + "\n"


SCENE_XML = f"""<mujoco model="ur5e_handE scene">
  <!-- Generated by `python -m hit_sim.robot.ur5e_model`. Open with: python -m mujoco.viewer --mjcf=scene.xml -->
  <include file="ur5e_handE.xml"/>
  <statistic center="0 0.3 0.3" extent="0.9"/>
  <visual>
    <headlight diffuse="0.6 0.6 0.6" ambient="0.3 0.3 0.3" specular="0 0 0"/>
    <global azimuth="120" elevation="-20"/>
  </visual>
  <asset>
    <texture type="2d" name="groundplane" builtin="checker" mark="edge" rgb1="0.2 0.3 0.4" rgb2="0.1 0.2 0.3"
      markrgb="0.8 0.8 0.8" width="300" height="300"/>
    <material name="groundplane" texture="groundplane" texuniform="true" texrepeat="5 5" reflectance="0.2"/>
  </asset>
  <worldbody>
    <light pos="0 0 1.5" dir="0 0 -1" directional="true"/>
    <geom name="floor" size="0 0 0.05" type="plane" material="groundplane" contype="{C.WORLD_BITS}" conaffinity="{C.ROBOT_BITS | C.MALE_BITS}"/>
  </worldbody>
</mujoco>
"""


def generate(out_dir: Path = C.ROBOT_DIR) -> list[Path]:
    """Write ``ur5e_handE.xml``, ``scene.xml`` and the meshes into ``out_dir``."""
    out_dir = Path(out_dir)
    mesh_dir = out_dir / "assets"
    mesh_dir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []
    for i, name in enumerate(LINK_NAMES):
        path = mesh_dir / f"{name}.obj"
        path.write_text(trimesh.exchange.obj.export_obj(link_mesh(i), include_normals=False))
        written.append(path)
    path = mesh_dir / "hande.obj"
    path.write_text(trimesh.exchange.obj.export_obj(hande_mesh(), include_normals=False))
    written.append(path)
    for name, text in (("ur5e_handE.xml", robot_xml()), ("scene.xml", SCENE_XML)):
        path = out_dir / name
        path.write_text(text)
        written.append(path)
    return written


if __name__ == "__main__":
    for p in generate():
        print(p)
