"""The human's hand holding the gripper: a force-limited spring-damper on the robot.

See docs/models.md, "Simulated human" (its guidance). While engaged, the force
``F = k (palm - hold) - d v_hold``, clipped to the subject's force limit, acts at the hold point on the gripper's side (via
``xfrc_applied`` on the Hand-E body, with its moment), so the wrist F/T sensor measures
it, and its reaction acts on the palm of the dynamic arm (``human_arm``); it is recomputed
every 2 ms physics step. The hand keeps colliding with the gripper while it holds on (the
hold point lies outside the gripper's collision box): the hand rests against the gripper
and pulls it through the spring, it never overlaps it.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hit_sim import constants as C

HOLD_OFFSET = 0.06  # [m] hold point on the gripper's side, from the handle site toward the human (chosen:
# the Hand-E is 31 mm half wide there; 29 mm more leave the dynamic hand's box clear of it at the yaws
# the shoulder gives, so holding is the spring, and the hand meets the gripper only when pushed into it)

__all__ = ["HOLD_OFFSET", "HandCoupling", "hold_point"]


def hold_point(data: mujoco.MjData, grasp_site: int) -> tuple[float, float, float]:
    """World hold point (x, y, z) [m] on the gripper: ``HOLD_OFFSET`` from the handle site
    ``grasp_site`` along its -y axis, the side that faces the human when the tool points down.

    Python floats: it is needed every physics step while guiding.
    """
    R = data.site_xmat[grasp_site].tolist()
    g = data.site_xpos[grasp_site].tolist()
    hy = -HOLD_OFFSET
    return (g[0] + R[1] * hy, g[1] + R[4] * hy, g[2] + R[7] * hy)


class HandCoupling:
    """The spring-damper between the palm (site ``human_grip``) and the hold point on the gripper.

    Args:
        model: the work cell (body ``hande``, sites ``human_grip`` and ``grasp_handle``).
        stiffness: spring constant k [N/m].
        damping: damping d on the hold point's velocity [N s/m].
        force_limit: the largest force the hand applies [N].
    """

    def __init__(self, model: mujoco.MjModel, *, stiffness: float, damping: float,
                 force_limit: float) -> None:
        self.model = model
        self.body = model.body(C.GRIPPER_BODY).id
        self.palm_site = model.site(C.HUMAN_GRIP_SITE).id
        self.grasp_site = model.site(C.GRASP_SITE).id
        self.stiffness = stiffness
        self.damping = damping
        self.force_limit = force_limit
        # The handle site sits on the gripper's axis; the hold point is on the side that faces the
        # human when the tool points down (body -y is world +y then).
        self.hold_local = np.array([0.0, -HOLD_OFFSET, 0.0])
        self.arm_body = model.body(C.HUMAN_ARM_BODY).id
        self.engaged = False
        self.force = np.zeros(3)
        self._vel = np.zeros(6)

    def hold_point(self, data: mujoco.MjData) -> tuple[float, float, float]:
        """World hold point (x, y, z) [m] (:func:`hold_point`)."""
        return hold_point(data, self.grasp_site)

    def hold_velocity(self, data: mujoco.MjData) -> np.ndarray:
        """Linear velocity (3,) [m/s] of the handle site, world frame."""
        mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_SITE, self.grasp_site, self._vel, 0)
        return self._vel[3:].copy()

    def engage(self, data: mujoco.MjData) -> None:
        """Take hold: the coupling acts from the next :meth:`apply`."""
        self.engaged = True

    def disengage(self, data: mujoco.MjData) -> None:
        """Let go: no force on the gripper or the hand from now on."""
        self.engaged = False
        self.force = np.zeros(3)
        data.xfrc_applied[self.body] = 0.0
        data.xfrc_applied[self.arm_body] = 0.0

    def apply(self, data: mujoco.MjData) -> np.ndarray:
        """Compute the force for the current state and write it into ``xfrc_applied``; returns it (3,) [N].

        Runs every physics step while engaged, so it is written with scalar arithmetic;
        :meth:`wrench_reference` is the same in numpy, and a test checks that they agree.
        """
        if not self.engaged:
            return self.force
        hold = self.hold_point(data)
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
        # The reaction on the hand, at the palm (the weld to the script's target carries it).
        a0 = data.xipos[self.arm_body].tolist()
        px, py, pz = palm[0] - a0[0], palm[1] - a0[1], palm[2] - a0[2]
        back = data.xfrc_applied[self.arm_body]
        back[0], back[1], back[2] = -fx, -fy, -fz
        back[3], back[4], back[5] = -(py * fz - pz * fy), -(pz * fx - px * fz), -(px * fy - py * fx)
        self.force = np.array([fx, fy, fz])
        return self.force

    def wrench_reference(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """What :meth:`apply` writes, in numpy: ``(force (3,) [N], torque (3,) [N m])`` about the
        gripper body's centre of mass, world frame; nothing is written."""
        R = data.site_xmat[self.grasp_site].reshape(3, 3)
        hold = data.site_xpos[self.grasp_site] + R @ self.hold_local
        vel = np.zeros(6)
        mujoco.mj_objectVelocity(self.model, data, mujoco.mjtObj.mjOBJ_SITE, self.grasp_site, vel, 0)
        force = self.stiffness * (data.site_xpos[self.palm_site] - hold) - self.damping * vel[3:]
        magnitude = np.linalg.norm(force)
        if magnitude > self.force_limit:
            force *= self.force_limit / magnitude
        return force, np.cross(hold - data.xipos[self.body], force)
