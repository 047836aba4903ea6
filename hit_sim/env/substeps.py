"""The 500 Hz work between two ticks, as substep hooks of :class:`hit_sim.env.cell.CellEnv`.

Between ticks the cell steps the physics in one ``mj_step`` call unless a hook
asks for single 2 ms steps (:meth:`SubstepHook.wants_fine_steps`); then each
step runs every hook's ``before_substep``, ``mj_step`` and every hook's
``after_substep``, in the cell's order (guidance, admittance, insertion, push, press, contact).
"""

from __future__ import annotations

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.config import ControlConfig
from hit_sim.control._kernels import guided_params, guided_rates
from hit_sim.control.admittance import (
    GUIDED_JOINT_ACCEL,
    GUIDED_TOOL_ACCEL,
    PRESS_LATERAL_GAIN,
    REF_LEASH,
    Admittance,
)
from hit_sim.control.modules import PUSH_TIMEOUT, PushOutcome, TcpCommand, over_part
from hit_sim.errors import ModelError
from hit_sim.insertion import PartState
from hit_sim.metrics import MetricsAccumulator
from hit_sim.monitors import human_contact_forces, part_contact_force, robot_contact_possible
from hit_sim.robot.controller import TOOL_DOWN_QUAT, apply_joint_velocities, ramp_rates
from hit_sim.vec import norm
from hit_sim.world import World

# Single steps near a part: the TCP within this horizontal distance of a placed part's top ...
NEAR_PART_XY = 0.04  # [m] (chosen)
# ... and at most this far above it.
NEAR_PART_Z = 0.03  # [m] (chosen)
# Single steps whenever a robot geom is within this of a human or part geom at a tick: the robot
# (TCP at most 1 m/s, UR5e datasheet) and the hand (below 2 m/s: the subjects' fastest
# minimum-jerk reaches peak near 1.5 m/s) cannot close a wider gap within one 33 ms tick.
CONTACT_HORIZON = (C.UR5E_MAX_TCP_SPEED + 2.0) / C.TRACKING_HZ  # [m]
# The protective stop: the robot stops when a contact with the human exceeds this share of the
# body region's ISO/TS 15066 quasi-static limit (chosen: room for the stopping distance) ...
PROTECTIVE_STOP_SHARE = 0.5
# ... and holds still this long before the modules move it again (chosen), and longer while the
# person still presses on it with more than this share of the limit (chosen): it resumes once the
# contact has eased, not into a hand that is still there.
PROTECTIVE_STOP_HOLD = 0.5  # [s]
PROTECTIVE_RELEASE_SHARE = 0.25
# The contact has eased once it stayed below that share this long (chosen: contact forces chatter
# from step to step; a hand still pressing rises above it within a few steps).
PROTECTIVE_RELEASE_CLEAR = 0.2  # [s]
# The guided press stops the arm for the rest of a tick once the part pushes back with this much
# more than the hand pushes down (chosen: the 8 N insertion force and a subject's 25 N push fit
# beneath it with room, and 150 N, the part's bound, lies far above).
PRESS_REACTION = 20.0  # [N]
# The guided admittance's joint mapping (all chosen): the TCP follows a reference pose integrated
# from the admittance's velocity with this gain (a third of a tick's time constant would be
# deadbeat-like; 10 /s corrects the servo's drift in 0.1 s without a loop of its own) ...
GUIDED_POSE_GAIN = 10.0  # [1/s]
# ... holds the tool pointing down with this gain ...
GUIDED_ROT_GAIN = 10.0  # [1/s]
# ... and maps the TCP twist to joint velocities by damped least squares with this damping.
GUIDED_DLS_DAMPING = 0.01  # [m] (or [rad])
# A safety joint limit while guided (as a UR's safety configuration restricts a joint's range):
# the elbow stays bent by at least this (chosen: 29 deg short of the stretched arm's singularity,
# on the elbow-up branch every trial starts on, home 1.9 rad; the modules work at 1.89-2.25 rad).
# Damped least squares carries a hand that pulls the TCP out of reach through the singularity to
# the elbow-down branch, where the upper arm sweeps the table and presses parts into their sockets
# with hundreds of newtons ...
GUIDED_ELBOW_MIN = 0.5  # [rad]
ELBOW = C.ARM_JOINTS.index("elbow_joint")  # the elbow's place among the arm's joints
GUIDED_LIMIT_RETURN = 0.1  # [s] time constant of the return from past the limit (chosen: three ticks)


class SubstepHook:
    """Base: a hook that does nothing. Subclasses override what they need."""

    def wants_fine_steps(self, tcp: np.ndarray) -> bool:
        """Whether the coming advance needs single physics steps (``tcp`` (3,) [m] as sensed)."""
        return False

    def begin_advance(self, t0: float, t1: float) -> None:
        """A fine advance from tick time ``t0`` to ``t1`` [s] begins."""

    def before_substep(self) -> None:
        """Before each ``mj_step`` of a fine advance."""

    def after_substep(self) -> None:
        """After each ``mj_step`` of a fine advance."""

    def after_coarse_advance(self) -> None:
        """After the one multi-step ``mj_step`` of a coarse advance."""


class GuidanceHook(SubstepHook):
    """The human's hand on the gripper: the coupling spring every physics step, its force and work measured."""

    def __init__(self, world: World, metrics: MetricsAccumulator) -> None:
        self.world = world
        self.metrics = metrics
        self._span = (0.0, 0.0)
        self._active = False
        self._force = np.zeros(3)

    def wants_fine_steps(self, tcp: np.ndarray) -> bool:
        return self.world.human.guiding

    def begin_advance(self, t0: float, t1: float) -> None:
        self._span = (t0, t1)

    def before_substep(self) -> None:
        human, d = self.world.human, self.world.data
        self._active = human.guiding
        if self._active:
            human.apply_between(d, d.time, *self._span)
            self._force = human.coupling.apply(d)

    def after_substep(self) -> None:
        if self._active:
            coupling = self.world.human.coupling
            self.metrics.add_guidance(self._force, coupling.hold_velocity(self.world.data))


class InsertionHook(SubstepHook):
    """The insertion rules (:class:`hit_sim.insertion.InsertionModel`) after every step near a part."""

    def __init__(self, world: World) -> None:
        self.world = world

    def wants_fine_steps(self, tcp: np.ndarray) -> bool:
        """The TCP is close above a placed (or inserting) part: every contact must be seen; or a guide
        weld moves a part (it lets go on the step it got there)."""
        ins, d = self.world.insertion, self.world.data
        if ins.guiding:
            return True
        for i, s in enumerate(ins.state):
            if s in (PartState.PLACED, PartState.INSERTING):
                top = ins.part_top(d, i)
                if norm(tcp[:2] - top[:2]) < NEAR_PART_XY and tcp[2] - top[2] < NEAR_PART_Z:
                    return True
        return False

    def after_substep(self) -> None:
        self.world.insertion.step(self.world.data)

    def after_coarse_advance(self) -> None:
        self.world.insertion.step(self.world.data)


class PushHook(SubstepHook):
    """The force-controlled push: reads the wrist F/T every physics step and stops the arm.

    A push runs while the command says ``pushing``; it starts at the first such tick. It ends
    when the vertical external force exceeds ``push_force`` [N], when the TCP sinks below the
    command's ``push_floor_z`` [m], or ``PUSH_TIMEOUT`` s after it started; then the arm's
    velocity set points are zeroed for the rest of the tick and the outcome is reported.
    """

    def __init__(self, world: World, push_force: float) -> None:
        self.world = world
        self.push_force = push_force
        self.active = False
        self._was_pushing = False
        self._t_start = 0.0
        self._floor_z: float | None = None
        self._outcome: PushOutcome | None = None
        self._acc = np.zeros(6)

    def begin_tick(self, cmd: TcpCommand, t: float) -> None:
        """The tick's command at tick time ``t`` [s]."""
        if cmd.pushing and not self._was_pushing:
            self._t_start = t
        self.active = self._was_pushing = cmd.pushing
        self._floor_z = cmd.push_floor_z

    def wants_fine_steps(self, tcp: np.ndarray) -> bool:
        return self.active

    def after_substep(self) -> None:
        if not self.active:
            return
        w = self.world
        d = w.data
        ft = w.perception.read_ft(d)
        tcp_z = float(d.site_xpos[w.index.tcp_site][2])
        reached = self.external_force_z(ft.force_filtered) > self.push_force
        floor = self._floor_z
        overrun = (floor is not None and tcp_z < floor) or d.time - self._t_start > PUSH_TIMEOUT
        if reached or overrun:
            apply_joint_velocities(d, w.arm, np.zeros(6))
            self._outcome = PushOutcome(t=d.time, tcp_z=tcp_z, force_reached=reached)
            self.active = self._was_pushing = False

    def take_outcome(self) -> PushOutcome | None:
        """The push that ended during this advance, if any (reported once)."""
        out, self._outcome = self._outcome, None
        return out

    def external_force_z(self, force_flange: np.ndarray) -> float:
        """The vertical component of :meth:`CellEnv.external_force` [N] (every physics step of a
        push), in floats."""
        w = self.world
        m, d, idx = w.model, w.data, w.index
        R = d.site_xmat[idx.flange_site]
        mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_BODY, idx.gripper_body, self._acc, 0)
        f0, f1, f2 = force_flange.tolist()
        return idx.gripper_mass * float(self._acc[5]) - (float(R[6]) * f0 + float(R[7]) * f1 + float(R[8]) * f2)


class AdmittanceHook(SubstepHook):
    """The guided admittance (:class:`hit_sim.control.admittance.Admittance`) every physics step.

    While the tick's command is ``guided``, before each step the hook reads the wrist F/T, steps
    the admittance's velocity ``v``, integrates a reference position from it (held within
    ``REF_LEASH`` of the TCP, and over a part no more than a tick at ``guided_max_descent`` below
    it), and commands the TCP twist ``v + GUIDED_POSE_GAIN (x_ref - x)`` with the tool held
    pointing down; damped least squares on the arm's Jacobian gives the joint velocities, and
    the set points ramp toward them at ``GUIDED_TOOL_ACCEL`` / ``GUIDED_JOINT_ACCEL``
    (:func:`hit_sim.robot.controller.ramp_rates` over one step), the elbow held by its safety limit
    (``GUIDED_ELBOW_MIN``). The arithmetic is one compiled call,
    :func:`hit_sim.control._kernels.guided_rates`. While the press's bound or the protective stop
    holds the arm, the admittance waits (``v`` zero, the reference at the TCP).
    """

    def __init__(self, world: World, cfg: ControlConfig, push: PushHook, press: PressHook,
                 contact: ContactForceHook) -> None:
        self.world = world
        self.admittance = Admittance(cfg)
        self.push, self.press, self.contact = push, press, contact
        self.active = False
        self.v = np.zeros(3)  # [m/s] the admittance's TCP velocity
        self.x_ref = np.zeros(3)  # [m] the reference it moves
        self._min_vz = -np.inf
        self._speed_scale = 1.0
        nv = world.model.nv
        self._jacp = np.zeros((3, nv))
        self._jacr = np.zeros((3, nv))
        self._jac = np.zeros((6, 6))
        self._acc = np.zeros(6)
        self._rates = np.zeros(6)
        R_down = np.zeros(9)
        mujoco.mju_quat2Mat(R_down, TOOL_DOWN_QUAT)
        if not np.allclose(R_down, [1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0]):
            raise ModelError("guided_rates holds the tool pointing down as diag(1, -1, -1)")
        self._elbow_qpos = int(world.arm.qpos[ELBOW])
        self._params = self._make_params()

    def _make_params(self) -> np.ndarray:
        adm, min_vz = self.admittance, self._min_vz
        return guided_params(
            mass=adm.mass, damping=adm.damping, deadband=adm.deadband, press_force=adm.press_force,
            lateral_gain=PRESS_LATERAL_GAIN, max_accel=adm.max_accel, max_speed=adm.max_speed,
            dt=self.world.model.opt.timestep, min_vz=min_vz, descent_lead=min_vz / C.TRACKING_HZ, leash=REF_LEASH,
            pose_gain=GUIDED_POSE_GAIN, rot_gain=GUIDED_ROT_GAIN, dls_damping=GUIDED_DLS_DAMPING,
            vmax=C.UR5E_MAX_JOINT_SPEED * self._speed_scale, joint_accel=GUIDED_JOINT_ACCEL,
            tool_accel=GUIDED_TOOL_ACCEL, elbow_min=GUIDED_ELBOW_MIN, limit_return=GUIDED_LIMIT_RETURN)

    def begin_tick(self, cmd: TcpCommand) -> None:
        """The tick's command: start (from rest, the reference at the TCP), go on or end."""
        w = self.world
        if cmd.guided and not self.active:
            self.v = np.zeros(3)
            self.x_ref = w.data.site_xpos[w.index.tcp_site].copy()
        self.active = cmd.guided
        if cmd.guided:
            self._min_vz = -cmd.guided_max_descent if cmd.guided_max_descent is not None else -np.inf
            self._speed_scale = cmd.speed_scale or 1.0
            self._params = self._make_params()

    def wants_fine_steps(self, tcp: np.ndarray) -> bool:
        return self.active

    def before_substep(self) -> None:
        if not self.active:
            return
        w = self.world
        m, d, idx = w.model, w.data, w.index
        tcp = d.site_xpos[idx.tcp_site]
        if self.press.stopped or self.contact.stopped(d.time) or self.push.active:
            self.v = np.zeros(3)
            self.x_ref = tcp.copy()
            return
        force = self.external_force(w.perception.read_ft(d).force_filtered)
        mujoco.mj_jacSite(m, d, self._jacp, self._jacr, idx.tcp_site)
        qv, jac = w.arm.qvel, self._jac
        jac[:3] = self._jacp[:, qv]
        jac[3:] = self._jacr[:, qv]
        guided_rates(force, self.v, self.x_ref, tcp, d.site_xmat[idx.tcp_site], jac, d.act[w.arm.act],
                     float(d.qpos[self._elbow_qpos]), ELBOW, self._params, self._rates)
        d.ctrl[w.arm.actuators] = self._rates

    def external_force(self, force_flange: np.ndarray) -> np.ndarray:
        """:meth:`CellEnv.external_force` (3,) [N], world frame, for the F/T's force (3,) [N]."""
        w = self.world
        m, d, idx = w.model, w.data, w.index
        R = d.site_xmat[idx.flange_site].reshape(3, 3)
        mujoco.mj_objectAcceleration(m, d, mujoco.mjtObj.mjOBJ_BODY, idx.gripper_body, self._acc, 0)
        return idx.gripper_mass * self._acc[3:] - R @ force_flange


class PressHook(SubstepHook):
    """The guided press's force bound: while the cooperation module drives the arm with the TCP close
    above a part (:func:`hit_sim.control.modules.over_part`, at the tick), the wrist F/T is read
    every physics step, and once the part pushes back (the vertical external force, net of the
    hand's own push, above ``PRESS_REACTION``) the arm's velocity set points ramp to zero for the
    rest of the tick (:meth:`_brake`), and the admittance (:class:`AdmittanceHook`) waits until the
    next tick. Between, the admittance itself balances the part's force against the hand's every
    step; the bound catches what its 2 kg and the ramp let through.
    """

    def __init__(self, world: World, push: PushHook) -> None:
        self.world = world
        self.push = push
        self.active = False
        self.stopped = False
        self.stops = 0  # ticks in which the bound stopped the arm
        self.reads = 0  # F/T reads it made (for the benchmark)
        self._jac = np.zeros((3, world.model.nv))

    def begin_tick(self, mode: int, tcp: np.ndarray) -> None:
        """The tick's module (``mode``) and the TCP (3,) [m] as sensed."""
        self.active = mode == C.COOPERATION_MODE and over_part(self.world.part_tops, tcp)
        self.stopped = False

    def wants_fine_steps(self, tcp: np.ndarray) -> bool:
        return self.active

    def after_substep(self) -> None:
        if not self.active or self.push.active:
            return
        w = self.world
        if self.stopped:
            self._brake()
            return
        ft = w.perception.read_ft(w.data)
        self.reads += 1
        if self.push.external_force_z(ft.force_filtered) > PRESS_REACTION:
            self._brake()
            self.stopped = True
            self.stops += 1

    def _brake(self) -> None:
        """Ramp the set points to zero at the guided ramp's accelerations (``GUIDED_JOINT_ACCEL``,
        ``GUIDED_TOOL_ACCEL``), as URScript's ``stopl(a)``."""
        w = self.world
        m, d = w.model, w.data
        mujoco.mj_jacSite(m, d, self._jac, None, w.index.tcp_site)
        d.ctrl[w.arm.actuators] = ramp_rates(np.zeros(6), d.act[w.arm.act], self._jac[:, w.arm.qvel],
                                             m.opt.timestep, GUIDED_JOINT_ACCEL, GUIDED_TOOL_ACCEL)


class ContactForceHook(SubstepHook):
    """The robot-part and robot-human contact forces on every physics step where they can occur.

    A coarse advance steps many physics steps in one ``mj_step`` call and shows only the last,
    so the advance runs single steps whenever a robot geom is within ``CONTACT_HORIZON`` of a
    part or the human; the forces come from MuJoCo's contact sensors (evaluated inside
    ``mj_step``), one per region of the person. A robot-human force above ``PROTECTIVE_STOP_SHARE``
    of its body region's ISO/TS 15066 limit stops the arm (its velocity set points zeroed) for
    ``PROTECTIVE_STOP_HOLD``, and for as long after as the person still presses with more than
    ``PROTECTIVE_RELEASE_SHARE`` of a region's limit.
    """

    def __init__(self, world: World) -> None:
        self.world = world
        self.part_force = 0.0  # [N] the tick's largest robot-part force
        self.human_force = 0.0  # [N] the tick's largest robot-human force
        self.human_share = 0.0  # the tick's largest robot-human force as a share of its region's limit
        self.stopped_until = -1.0  # [s] physics time the protective stop holds until
        self.protective_stops = 0
        self._held = False
        # The contact sensors' span of ``sensordata`` (the scene compiles them next to each other).
        adr = np.concatenate([world.index.part_force_adr.ravel(), world.index.human_force_adr.ravel()])
        lo, hi = int(adr.min()), int(adr.max()) + 1
        if hi - lo != len(np.unique(adr)):
            raise ModelError("the robot-part and robot-person contact sensors must be contiguous in sensordata")
        self._sensor_span = (lo, hi)

    def begin_tick(self) -> None:
        self.part_force = self.human_force = self.human_share = 0.0

    def wants_fine_steps(self, tcp: np.ndarray) -> bool:
        w = self.world
        return robot_contact_possible(w.model, w.data, w.index, CONTACT_HORIZON)

    def stopped(self, t: float) -> bool:
        """Whether the protective stop holds the arm at physics time ``t`` [s]."""
        return t < self.stopped_until

    def before_substep(self) -> None:
        self._held = self.stopped(self.world.data.time)  # the stop holds over the coming step

    def after_substep(self) -> None:
        w = self.world
        lo, hi = self._sensor_span
        if not w.data.sensordata[lo:hi].any():
            return  # no robot contact with a part or the person this step: nothing to record or stop
        self.part_force = max(self.part_force, part_contact_force(w.data, w.index))
        human = human_contact_forces(w.data, w.index)
        self.human_force = max(self.human_force, float(human.max()))
        # The largest force as a share of its body region's limit decides the stop and its release.
        share = float((human / w.index.human_force_limits).max())
        self.human_share = max(self.human_share, share)
        d = w.data
        if share > PROTECTIVE_STOP_SHARE:
            if not self.stopped(d.time):
                self.protective_stops += 1
            self.stopped_until = d.time + PROTECTIVE_STOP_HOLD
            apply_joint_velocities(d, w.arm, np.zeros(6))
        elif self._held and share > PROTECTIVE_RELEASE_SHARE:
            self.stopped_until = max(self.stopped_until, d.time + PROTECTIVE_RELEASE_CLEAR)  # still pressed

    def after_coarse_advance(self) -> None:
        self._held = self.stopped(self.world.data.time - C.PHYSICS_DT)
        self.after_substep()


__all__ = ["AdmittanceHook", "ContactForceHook", "GuidanceHook", "InsertionHook", "PressHook", "PushHook", "SubstepHook"]
