"""Joint-velocity control of the UR5e through mink's differential IK.

The controller owns a robot-only copy of the model (``ur5e_handE.xml``) for the
IK, so the work cell's free parts never enter the QP. Each call maps the arm's
measured joint positions and a TCP target (a pose, or a linear velocity that
is integrated into one) to joint velocities: mink's IK QP (``mink.build_ik``,
solved by DAQP as ``mink.solve_ik`` would solve it) with a frame task on
``tcp``, a posture task, configuration limits and joint-speed limits scaled by
``speed_scale``, a share of the UR5e's maximum speeds. The
TCP's linear speed is capped at ``speed_scale`` × 1 m/s (UR5e datasheet) by
limiting the step towards the target. (The trial's coexistence share is the
paper's 30 % slider times URScript's 0.25 m/s tool speed: 0.075; see
``hit_sim.world.build_world``.) The resulting velocities are written to the
arm's velocity actuators; MuJoCo's actuators track them against contacts and
external forces.
"""

from __future__ import annotations

import math
from ctypes import c_int
from dataclasses import dataclass

import daqp
import mink
import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.errors import ConfigError
from hit_sim.vec import norm

# Tool pointing straight down (world -z), fingers along world x: the pushing
# orientation over the table (chosen).
TOOL_DOWN_QUAT = np.array([0.0, 1.0, 0.0, 0.0])  # wxyz, rotation of pi about x
# Within these of the target the arm holds still without solving the QP (chosen: below what
# the velocity servo resolves in one 33 ms tick).
AT_TARGET_POS = 2e-4  # [m]
AT_TARGET_ROT = 2e-3  # [rad]
# A move to a pose target arrives as URScript's movel does, decelerating at movel's default tool
# acceleration a (about sqrt(2 a d) at a distance d from the target; APPROACH_LAG below). The tick's
# ramp bounds the tool's acceleration by the same a (C.CARTESIAN_JOINT_ACCEL: the joints are not held
# to movej's 1.4 rad/s^2), so the set points can follow the deceleration.
APPROACH_DECEL = C.URSCRIPT_TOOL_ACCEL  # [m/s^2]
# movel plans its deceleration ahead; the tick's command only sees the distance now. A new command
# holds from the tick's end (the set points ramp to it over the tick), half a tick late on average
# in position, and the next command comes a tick later: the arm runs on at its speed v for 1.5
# ticks before it brakes, so the speed is at most the v with v (1.5 dt) + v^2 / (2 a) = d. (Without
# the 1.5 ticks a 25 cm move at full speed overran its target by 3 cm; with them it stops short by
# a fraction of a millimetre: tests/test_physics.py.)
APPROACH_LAG = 1.5  # [ticks]
# DAQP's "no lower bound" for one-sided rows G dq <= h (as the qpsolvers front end passes it).
_NO_LOWER = -1e30


LIMIT_CACHE = 64  # speeds whose limits an ArmController keeps (chosen: the fixed-speed systems use two or three)


@dataclass(frozen=True)
class ConfigRows:
    """mink's ``ConfigurationLimit`` rows of a model (hinges and slides): the part of
    :class:`ArmLimits` that no speed changes, built once (a ``mink.Configuration`` costs about
    0.6 ms; a policy that sets a new speed every tick paid it every tick)."""

    dt: float
    G: np.ndarray
    h: np.ndarray
    qadr: np.ndarray  # the limited joints' qpos addresses
    gain: float
    upper: np.ndarray
    lower: np.ndarray

    @classmethod
    def of(cls, model: mujoco.MjModel, dt: float) -> ConfigRows:
        limited = [j for j in range(model.njnt) if model.jnt_limited[j]]
        scalar = (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))
        if any(int(model.jnt_type[j]) not in scalar for j in limited):
            raise ConfigError("ArmLimits handles hinge and slide joints only")
        lim = mink.ConfigurationLimit(model)
        cfg = lim.compute_qp_inequalities(mink.Configuration(model), dt)
        idx = lim.indices  # dof addresses; one qpos each for hinges and slides
        qadr = np.array([model.jnt_qposadr[model.dof_jntid[i]] for i in idx])
        return cls(dt, cfg.G, cfg.h, qadr, lim.gain, lim.upper[qadr], lim.lower[qadr])


class ArmLimits(mink.Limit):
    """mink's ``ConfigurationLimit`` and ``VelocityLimit``, stacked as ``[config; velocity]``,
    for a model whose limited joints are hinges and slides (the UR5e and the Hand-E's fingers).

    The rows ``G`` and the velocity bounds do not depend on the configuration, so they are
    built once from mink's own limits; per call only the configuration bounds are refreshed,
    ``gain (q_max - q)`` and ``gain (q - q_min)`` (what ``mj_differentiatePos`` gives for a
    hinge or a slide). The constraint is the one mink's two limits give, to the bit (tested).
    """

    def __init__(self, model: mujoco.MjModel, velocities: dict[str, float], dt: float,
                 config_rows: ConfigRows | None = None) -> None:
        rows = config_rows if config_rows is not None else ConfigRows.of(model, dt)
        if rows.dt != dt:
            raise ValueError(f"the configuration rows were built for dt = {rows.dt} s, got {dt}")
        self._dt = dt
        vel = mink.VelocityLimit(model, velocities).compute_qp_inequalities(None, dt)
        self._G = np.vstack([rows.G, vel.G])
        self._h = np.hstack([rows.h, vel.h])
        self._qadr, self._gain, self._upper, self._lower = rows.qadr, rows.gain, rows.upper, rows.lower
        self._n = len(rows.qadr)

    def compute_qp_inequalities(self, configuration: mink.Configuration, dt: float) -> mink.Constraint:
        if dt != self._dt:
            raise ValueError(f"ArmLimits was built for dt = {self._dt} s, got {dt}")
        q = configuration.data.qpos[self._qadr]
        h = self._h.copy()
        n = self._n
        h[:n] = self._gain * (self._upper - q)
        h[n:2 * n] = self._gain * (q - self._lower)
        return mink.Constraint(G=self._G, h=h)


@dataclass(frozen=True)
class ArmIndices:
    """Addresses of the arm in a (scene) model."""

    qpos: np.ndarray  # (6,) int
    qvel: np.ndarray  # (6,) int
    actuators: np.ndarray  # (6,) int
    act: np.ndarray  # (6,) int: the activations (velocity set points [rad/s]) of the arm's actuators
    gripper_actuator: int

    @classmethod
    def from_model(cls, model: mujoco.MjModel) -> ArmIndices:
        try:
            joints = [model.joint(j) for j in C.ARM_JOINTS]
            acts = [model.actuator(a).id for a in C.ARM_ACTUATORS]
            grip = model.actuator(C.GRIPPER_ACTUATOR).id
        except KeyError as exc:
            raise ConfigError(f"model lacks a UR5e element: {exc}") from None
        return cls(
            qpos=np.array([j.qposadr[0] for j in joints]),
            qvel=np.array([j.dofadr[0] for j in joints]),
            actuators=np.array(acts),
            act=np.array([model.actuator_actadr[a] for a in acts]),
            gripper_actuator=grip,
        )


class ArmController:
    """Differential IK from TCP targets to joint velocities.

    Args:
        base_pos_world: position of the robot base in the world [m] (the base is
            not rotated in the work cell).
        speed_scale: share of the UR5e's maximum joint (180 deg/s) and TCP
            (1 m/s) speed allowed.
        dt: control period [s] (30 Hz by default).
        orientation_cost: weight of the tool orientation error against position.
        posture_cost: weight pulling the arm toward the home posture (keeps the
            redundant wrist and elbow away from singular configurations).
    """

    def __init__(
        self,
        base_pos_world: np.ndarray | tuple[float, float, float] = (0.0, 0.0, 0.0),
        *,
        speed_scale: float = 0.3,
        dt: float = 1.0 / C.TRACKING_HZ,
        orientation_cost: float = 0.5,
        posture_cost: float = 1e-2,
    ) -> None:
        if not 0.0 < speed_scale <= 1.0:
            raise ConfigError(f"speed_scale must be in (0, 1], got {speed_scale}")
        if dt <= 0.0:
            raise ConfigError(f"dt must be positive, got {dt}")
        self.ik_model = mujoco.MjModel.from_xml_path(str(C.ROBOT_XML))
        self.base_pos_world = np.asarray(base_pos_world, dtype=float)
        self.dt = dt
        self.configuration = mink.Configuration(self.ik_model)
        self.configuration.update_from_keyframe(C.HOME_KEY)
        self._arm_q = np.array([self.ik_model.joint(j).qposadr[0] for j in C.ARM_JOINTS])
        self._arm_v = np.array([self.ik_model.joint(j).dofadr[0] for j in C.ARM_JOINTS])
        self.tcp_task = mink.FrameTask(
            C.TCP_SITE, "site", position_cost=1.0, orientation_cost=orientation_cost, lm_damping=1e-3
        )
        self.posture_task = mink.PostureTask(self.ik_model, cost=posture_cost)
        self.posture_task.set_target_from_configuration(self.configuration)
        self.home_q = self.configuration.q[self._arm_q].copy()
        self._q = self.configuration.q.copy()
        self.speed_scale = speed_scale
        self.ik_failures = 0
        self._rest_checks = 0
        self._sense = np.zeros(0, dtype=c_int)  # DAQP's row kinds and lower bounds, sized to h
        self._blower = np.empty(0)
        self._limits_by_scale: dict[float, list[ArmLimits]] = {}
        self._config_rows = ConfigRows.of(self.ik_model, dt)
        self.set_speed_scale(speed_scale)

    def set_speed_scale(self, speed_scale: float) -> None:
        """Change the share of maximum speed (e.g. faster while guided)."""
        if not 0.0 < speed_scale <= 1.0:
            raise ConfigError(f"speed_scale must be in (0, 1], got {speed_scale}")
        self.speed_scale = speed_scale
        vmax = C.UR5E_MAX_JOINT_SPEED * speed_scale
        if speed_scale not in self._limits_by_scale:  # built once per speed (modes switch often)
            if len(self._limits_by_scale) >= LIMIT_CACHE:  # (the speed law sets a new speed every tick)
                del self._limits_by_scale[next(iter(self._limits_by_scale))]
            self._limits_by_scale[speed_scale] = [
                ArmLimits(self.ik_model, dict.fromkeys(C.ARM_JOINTS, vmax), self.dt, self._config_rows)]
        self.limits = self._limits_by_scale[speed_scale]
        self.max_tcp_speed = C.UR5E_MAX_TCP_SPEED * speed_scale

    def tcp_pose(self, q_arm: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World TCP position (3,) [m] and rotation (3, 3) for arm joints ``q_arm`` (6,) [rad]."""
        self._load(q_arm)
        T = self.configuration.get_transform_frame_to_world(C.TCP_SITE, "site")
        return T.translation() + self.base_pos_world, T.rotation().as_matrix()

    def _load(self, q_arm: np.ndarray) -> None:
        if np.array_equal(self.configuration.data.qpos[self._arm_q], q_arm):
            return  # the configuration's kinematics are those of these joints already
        self._q[self._arm_q] = q_arm
        self.configuration.update(self._q)

    def velocities_to_pose(
        self,
        q_arm: np.ndarray,
        target_pos_world: np.ndarray,
        target_quat: np.ndarray = TOOL_DOWN_QUAT,
        max_tcp_speed: float | None = None,
        arrive: bool = True,
    ) -> np.ndarray:
        """Joint velocities (6,) [rad/s] that move the TCP toward a world pose at bounded speed.

        ``arrive``: the pose is where the move ends, so it decelerates into it (``APPROACH_DECEL``);
        False for a target that leads the TCP at a commanded velocity (a push's descent, a TCP
        velocity command), which must not slow as it nears.
        """
        self._load(q_arm)
        vmax = self.max_tcp_speed if max_tcp_speed is None else min(max_tcp_speed, self.max_tcp_speed)
        T = self.configuration.get_transform_frame_to_world(C.TCP_SITE, "site")
        pos = T.translation()
        goal = np.asarray(target_pos_world, dtype=float) - self.base_pos_world
        step = goal - pos
        dist = norm(step)
        if dist < AT_TARGET_POS and self._at_rest(q_arm, T, target_quat):
            return np.zeros(len(self._arm_v))  # holding still: no QP needed
        if arrive:  # the speed from which the arm stops within dist (APPROACH_LAG)
            a_dt = APPROACH_DECEL * self.dt * APPROACH_LAG
            vmax = min(vmax, math.sqrt(a_dt * a_dt + 2.0 * APPROACH_DECEL * dist) - a_dt)
        max_step = vmax * self.dt
        if dist > max_step:
            goal = pos + step * (max_step / dist)
        target = mink.SE3.from_rotation_and_translation(mink.SO3(np.asarray(target_quat, float)), goal)
        self.tcp_task.set_target(target)
        dq = self._solve()
        if dq is None:
            # Infeasible under the limits (e.g. a joint pressed against its range): stop the arm
            # for this tick rather than command something unsafe; counted in ``ik_failures``.
            self.ik_failures += 1
            return np.zeros(len(self._arm_v))
        return dq[self._arm_v] / self.dt

    def _solve(self) -> np.ndarray | None:
        """mink's IK QP (``mink.build_ik``: tasks, damping 1e-3, limits) solved by DAQP; the
        displacement ``dq`` over one tick, or None when DAQP finds no solution.

        This is what ``mink.solve_ik(..., solver="daqp")`` does, less its per-call layers: the
        problem goes to DAQP as the qpsolvers front end would pass it (one-sided rows), so the
        solution is the same to the bit; mink's limit check, which only logs, is skipped.
        """
        problem = mink.build_ik(self.configuration, [self.tcp_task, self.posture_task], self.dt,
                                damping=1e-3, limits=self.limits)
        G, h = problem.G, problem.h
        if len(self._sense) != len(h):
            self._sense = np.zeros(len(h), dtype=c_int)
            self._blower = np.full(len(h), _NO_LOWER)
        x, _, exitflag, _ = daqp.solve(problem.P, problem.q, G, h, self._blower, self._sense)
        return x if exitflag > 0 else None

    def _at_rest(self, q_arm: np.ndarray, T: mink.SE3, target_quat: np.ndarray) -> bool:
        """The tool is at the target orientation and the posture needs no correction."""
        err = (mink.SO3(np.asarray(target_quat, float)).inverse() @ T.rotation()).log()
        if norm(err) > AT_TARGET_ROT:
            return False
        self._rest_checks += 1
        return True

    def velocities_for_tcp_velocity(
        self,
        q_arm: np.ndarray,
        tcp_vel_world: np.ndarray,
        target_quat: np.ndarray = TOOL_DOWN_QUAT,
    ) -> np.ndarray:
        """Joint velocities (6,) that realise a TCP linear velocity (3,) [m/s], clipped to the speed limit."""
        pos, _ = self.tcp_pose(q_arm)
        v = np.asarray(tcp_vel_world, dtype=float)
        speed = norm(v)
        if speed > self.max_tcp_speed:
            v = v * (self.max_tcp_speed / speed)
        return self.velocities_to_pose(q_arm, pos + v * self.dt, target_quat, arrive=False)


def apply_joint_velocities(data: mujoco.MjData, idx: ArmIndices, qdot: np.ndarray) -> None:
    """Set the arm's velocity set points (6,) [rad/s] at once (no ramp: a stop, or a test's command)."""
    data.act[idx.act] = qdot
    data.ctrl[idx.actuators] = 0.0


def ramp_rates(qdot_target: np.ndarray, qdot_set: np.ndarray, jac_tcp: np.ndarray, duration: float,
               joint_accel: float = C.URSCRIPT_JOINT_ACCEL, tool_accel: float = C.URSCRIPT_TOOL_ACCEL) -> np.ndarray:
    """Set-point rates (6,) [rad/s^2] that take the set points ``qdot_set`` (6,) [rad/s] toward
    ``qdot_target`` over ``duration`` [s], at most ``joint_accel`` on any joint and ``tool_accel``
    at the TCP (``jac_tcp`` (3, 6) its translational Jacobian), as URScript's ``speedj`` ramps.

    The whole change is scaled by one factor, so the joints keep their ratio (the TCP its path).
    """
    rate = (np.asarray(qdot_target, float) - qdot_set) / duration
    peak = float(np.max(np.abs(rate)))
    tool = norm(jac_tcp @ rate)
    scale = min(1.0, joint_accel / peak if peak > 0.0 else 1.0, tool_accel / tool if tool > 0.0 else 1.0)
    return rate * scale
