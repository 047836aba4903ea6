"""The 500 Hz work between two ticks, as substep hooks of :class:`hit_sim.env.cell.CellEnv`.

Between ticks the cell steps the physics in one ``mj_step`` call unless a hook
asks for single 2 ms steps (:meth:`SubstepHook.wants_fine_steps`); then each
step runs every hook's ``before_substep``, the arbiter's commit (the step's
command, written once), ``mj_step`` and every hook's ``after_substep``, in the cell's
order (person, admittance, insertion, push, contact, separation).

Each hook receives ``(model, data)`` and is built with what it needs (ids, the
F/T sensor's read, the payload compensation, the arbiter); none holds another.
A hook that wants the arm proposes its command to the
:class:`~hit_sim.env.arbiter.ArmArbiter`, which alone writes the actuators,
and asks it whether a claim of higher precedence holds the arm
(:meth:`~hit_sim.env.arbiter.ArmArbiter.waits`). ``docs/environment.md``,
"Between two ticks", describes every hook.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from typing import Any

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.cell.coupling import HandCoupling
from hit_sim.cell.insertion import InsertionModel, PartState
from hit_sim.config import ControlConfig
from hit_sim.control._kernels import guided_params, guided_rates
from hit_sim.control.admittance import (
    GUIDED_JOINT_ACCEL,
    GUIDED_TOOL_ACCEL,
    PRESS_LATERAL_GAIN,
    REF_LEASH,
    Admittance,
)
from hit_sim.control.modules import PUSH_TIMEOUT, PushOutcome, RobotAction
from hit_sim.env.arbiter import ArmArbiter, Claim
from hit_sim.errors import ModelError
from hit_sim.human.agent import CarryPart, GripPart, HoldGripper, LetGo, PlacePart
from hit_sim.human.body import HumanBody
from hit_sim.perception.ft import FTReading, PayloadCompensation
from hit_sim.robot.controller import TOOL_DOWN_QUAT, ArmIndices
from hit_sim.safety.monitors import human_contact_forces, part_contact_force, robot_contact_possible
from hit_sim.safety.ssm import (
    Keypoints,
    MonitorState,
    SpeedSeparationMonitor,
    TrackedBody,
    closest_points,
)
from hit_sim.study.metrics import MetricsAccumulator
from hit_sim.vec import norm
from hit_sim.world import CellIndex

ReadFT = Callable[[mujoco.MjData], FTReading]  # samples the wrist F/T at data.time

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

    def begin_tick(self, model: mujoco.MjModel, data: mujoco.MjData, action: RobotAction, t: float,
                   tcp: np.ndarray) -> None:
        """The tick's action at tick time ``t`` [s], before its command is written (``tcp`` (3,) [m] as
        sensed)."""

    def wants_fine_steps(self, model: mujoco.MjModel, data: mujoco.MjData, tcp: np.ndarray) -> bool:
        """Whether the coming advance needs single physics steps (``tcp`` (3,) [m] as sensed)."""
        return False

    def begin_advance(self, t0: float, t1: float) -> None:
        """A fine advance from tick time ``t0`` to ``t1`` [s] begins."""

    def before_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Before each ``mj_step`` of a fine advance."""

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """After each ``mj_step`` of a fine advance."""

    def after_coarse_advance(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """After the one multi-step ``mj_step`` of a coarse advance."""


class HumanHook(SubstepHook):
    """The person's physics: what the person does applied to the cell, the wrist, the hand on the gripper.

    Each tick, :meth:`apply` applies the person's actions (:data:`hit_sim.human.agent.HumanAction`):
    a part taken hold of is welded to the hand (``InsertionModel.pick``), carried square beneath
    the palm (``hold_square``) and let go of over its female (``place``); the gripper taken hold
    of engages the hand coupling (:class:`hit_sim.cell.coupling.HandCoupling`), let go of disengages
    it. Then it sets the wrist's mocap target to the person's planned wrist
    (``wrist_position``), held back while the hand holds the gripper (a hand cannot run ahead
    of what it holds: :meth:`hit_sim.human.body.HumanBody.held_back`). While the hand holds the
    gripper the advance runs single steps: before each, the wrist follows the plan
    (``wrist_between``) and the coupling spring pushes the gripper; after it, the force and its
    work are integrated for ``human_force`` and ``human_energy``.

    Args:
        model: the work cell.
        human: the person (a :class:`~hit_sim.human.agent.HumanAgent`, or an object with its
            ``guiding``, ``wrist_position`` and ``wrist_between``).
        insertion: the parts' rules (the welds the person's hand works).
        metrics: the trial's accumulator.
        shoulder: (3,) the person's right shoulder [m] (the posture the wrist's targets take).
        stiffness, damping, force_limit: the hand coupling's (the subject's ``guide_*``).
    """

    def __init__(self, model: mujoco.MjModel, human: Any, insertion: InsertionModel, metrics: MetricsAccumulator,
                 *, shoulder: tuple[float, float, float], stiffness: float, damping: float,
                 force_limit: float) -> None:
        self.human = human
        self.insertion = insertion
        self.metrics = metrics
        self.body = HumanBody(model, shoulder)
        self.coupling = HandCoupling(model, stiffness=stiffness, damping=damping, force_limit=force_limit)
        self._span = (0.0, 0.0)
        self._active = False
        self._force = np.zeros(3)

    def apply(self, model: mujoco.MjModel, data: mujoco.MjData, t: float, actions: Sequence[Any]) -> None:
        """The tick's actions at tick time ``t`` [s], in order, then the wrist's target."""
        hand = self.body.hand_body
        for a in actions:
            if isinstance(a, CarryPart):
                self.insertion.hold_square(data, a.part, hand, a.position)
            elif isinstance(a, GripPart):
                self.insertion.pick(data, a.part, hand)
            elif isinstance(a, PlacePart):
                self.insertion.place(data, a.part, a.error, a.yaw)
            elif isinstance(a, HoldGripper):
                self.coupling.engage(data)
            elif isinstance(a, LetGo):
                self.coupling.disengage(data)
            else:
                raise TypeError(f"the person did {a!r}; expected a GripPart, CarryPart, PlacePart, HoldGripper "
                                f"or LetGo (hit_sim.human.agent)")
        self._set_wrist(data, self.human.wrist_position(t))

    def _set_wrist(self, data: mujoco.MjData, pos: np.ndarray) -> None:
        if self.coupling.engaged:
            pos = self.body.held_back(data, pos, self.coupling)
        self.body.set_wrist(data, pos)

    def wants_fine_steps(self, model: mujoco.MjModel, data: mujoco.MjData, tcp: np.ndarray) -> bool:
        return self.human.guiding

    def begin_advance(self, t0: float, t1: float) -> None:
        self._span = (t0, t1)

    def before_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self._active = self.human.guiding
        if self._active:
            self._set_wrist(data, self.human.wrist_between(data.time, *self._span))
            self._force = self.coupling.apply(data)

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if self._active:
            self.metrics.add_guidance(self._force, self.coupling.hold_velocity(data))


class InsertionHook(SubstepHook):
    """The insertion rules (:class:`hit_sim.cell.insertion.InsertionModel`) after every step near a part."""

    def __init__(self, insertion: InsertionModel) -> None:
        self.insertion = insertion

    def wants_fine_steps(self, model: mujoco.MjModel, data: mujoco.MjData, tcp: np.ndarray) -> bool:
        """The TCP is close above a placed (or inserting) part: every contact must be seen; or a guide
        weld moves a part (it lets go on the step it got there)."""
        ins = self.insertion
        if ins.guiding:
            return True
        for i, s in enumerate(ins.state):
            if s in (PartState.PLACED, PartState.INSERTING):
                top = ins.part_top(data, i)
                if norm(tcp[:2] - top[:2]) < NEAR_PART_XY and tcp[2] - top[2] < NEAR_PART_Z:
                    return True
        return False

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.insertion.step(data)

    def after_coarse_advance(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.insertion.step(data)


class PushHook(SubstepHook):
    """The force-controlled push: reads the wrist F/T every physics step and stops the arm.

    A push runs while the command says ``pushing``; it starts at the first such tick, and holds
    the arm (:attr:`Claim.PUSH`) while it runs. It ends when the vertical external force exceeds
    ``push_force`` [N], when the TCP sinks below the command's ``push_floor_z`` [m], or
    ``PUSH_TIMEOUT`` s after it started; then it proposes a stop at once (the arm holds still
    for the rest of the tick) and reports the outcome.
    """

    def __init__(self, arbiter: ArmArbiter, read_ft: ReadFT, payload: PayloadCompensation, tcp_site: int,
                 push_force: float) -> None:
        self.arbiter = arbiter
        self.read_ft = read_ft
        self.payload = payload
        self.tcp_site = tcp_site
        self.push_force = push_force
        self.active = False
        self._was_pushing = False
        self._t_start = 0.0
        self._floor_z: float | None = None
        self._outcome: PushOutcome | None = None

    def begin_tick(self, model: mujoco.MjModel, data: mujoco.MjData, action: RobotAction, t: float,
                   tcp: np.ndarray) -> None:
        cmd = action.command
        if cmd.pushing and not self._was_pushing:
            self._t_start = t
        self.active = self._was_pushing = cmd.pushing
        self._floor_z = cmd.push_floor_z
        if self.active:
            self.arbiter.hold(Claim.PUSH)
        else:
            self.arbiter.release(Claim.PUSH)

    def wants_fine_steps(self, model: mujoco.MjModel, data: mujoco.MjData, tcp: np.ndarray) -> bool:
        return self.active

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if not self.active:
            return
        ft = self.read_ft(data)
        tcp_z = float(data.site_xpos[self.tcp_site][2])
        reached = self.payload.external_force_z(model, data, ft.force_filtered) > self.push_force
        floor = self._floor_z
        overrun = (floor is not None and tcp_z < floor) or data.time - self._t_start > PUSH_TIMEOUT
        if reached or overrun:
            self.arbiter.stop(Claim.PUSH)
            self.arbiter.release(Claim.PUSH)
            self._outcome = PushOutcome(t=data.time, tcp_z=tcp_z, force_reached=reached)
            self.active = self._was_pushing = False

    def take_outcome(self) -> PushOutcome | None:
        """The push that ended during this advance, if any (reported once)."""
        out, self._outcome = self._outcome, None
        return out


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
    :func:`hit_sim.control._kernels.guided_rates`; the rates are proposed as :attr:`Claim.GUIDED`.
    While a higher claim holds the arm (a push, the protective stop), the admittance waits (``v`` zero, the reference at the TCP, no F/T read).
    """

    def __init__(self, model: mujoco.MjModel, cfg: ControlConfig, arbiter: ArmArbiter, arm: ArmIndices,
                 tcp_site: int, read_ft: ReadFT, payload: PayloadCompensation) -> None:
        self.admittance = Admittance(cfg)
        self.arbiter = arbiter
        self.arm = arm
        self.tcp_site = tcp_site
        self.read_ft = read_ft
        self.payload = payload
        self.dt = model.opt.timestep
        self.active = False
        self.v = np.zeros(3)  # [m/s] the admittance's TCP velocity
        self.x_ref = np.zeros(3)  # [m] the reference it moves
        self._min_vz = -np.inf
        self._speed_scale = 1.0
        nv = model.nv
        self._jacp = np.zeros((3, nv))
        self._jacr = np.zeros((3, nv))
        self._jac = np.zeros((6, 6))
        self._rates = np.zeros(6)
        R_down = np.zeros(9)
        mujoco.mju_quat2Mat(R_down, TOOL_DOWN_QUAT)
        if not np.allclose(R_down, [1.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, -1.0]):
            raise ModelError("guided_rates holds the tool pointing down as diag(1, -1, -1)")
        self._elbow_qpos = int(arm.qpos[ELBOW])
        self._params = self._make_params()

    def _make_params(self) -> np.ndarray:
        adm, min_vz = self.admittance, self._min_vz
        return guided_params(
            mass=adm.mass, damping=adm.damping, deadband=adm.deadband, press_force=adm.press_force,
            lateral_gain=PRESS_LATERAL_GAIN, max_accel=adm.max_accel, max_speed=adm.max_speed,
            dt=self.dt, min_vz=min_vz, descent_lead=min_vz / C.TRACKING_HZ, leash=REF_LEASH,
            pose_gain=GUIDED_POSE_GAIN, rot_gain=GUIDED_ROT_GAIN, dls_damping=GUIDED_DLS_DAMPING,
            vmax=C.UR5E_MAX_JOINT_SPEED * self._speed_scale, joint_accel=GUIDED_JOINT_ACCEL,
            tool_accel=GUIDED_TOOL_ACCEL, elbow_min=GUIDED_ELBOW_MIN, limit_return=GUIDED_LIMIT_RETURN)

    def begin_tick(self, model: mujoco.MjModel, data: mujoco.MjData, action: RobotAction, t: float,
                   tcp: np.ndarray) -> None:
        """The tick's command: start (from rest, the reference at the TCP), go on or end."""
        cmd = action.command
        if cmd.guided and not self.active:
            self.v = np.zeros(3)
            self.x_ref = data.site_xpos[self.tcp_site].copy()
        self.active = cmd.guided
        if cmd.guided:
            self._min_vz = -cmd.guided_max_descent if cmd.guided_max_descent is not None else -np.inf
            self._speed_scale = cmd.speed_scale or 1.0
            self._params = self._make_params()

    def wants_fine_steps(self, model: mujoco.MjModel, data: mujoco.MjData, tcp: np.ndarray) -> bool:
        return self.active

    def wrist_force(self, model: mujoco.MjModel, data: mujoco.MjData) -> np.ndarray:
        """The external force on the gripper (3,) [N], world frame, from the F/T read now."""
        return self.payload.external_force(model, data, self.read_ft(data).force_filtered)

    def before_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        if not self.active:
            return
        tcp = data.site_xpos[self.tcp_site]
        if self.arbiter.waits(Claim.GUIDED, data.time):
            self.v = np.zeros(3)
            self.x_ref = tcp.copy()
            return
        force = self.wrist_force(model, data)
        mujoco.mj_jacSite(model, data, self._jacp, self._jacr, self.tcp_site)
        arm, jac = self.arm, self._jac
        jac[:3] = self._jacp[:, arm.qvel]
        jac[3:] = self._jacr[:, arm.qvel]
        guided_rates(force, self.v, self.x_ref, tcp, data.site_xmat[self.tcp_site], jac, self.arbiter.set_points(data),
                     float(data.qpos[self._elbow_qpos]), ELBOW, self._params, self._rates)
        self.arbiter.rates(Claim.GUIDED, self._rates)


class ContactForceHook(SubstepHook):
    """The robot-part and robot-human contact forces on every physics step where they can occur.

    A coarse advance steps many physics steps in one ``mj_step`` call and shows only the last,
    so the advance runs single steps whenever a robot geom is within ``CONTACT_HORIZON`` of a
    part or the human; the forces come from MuJoCo's contact sensors (evaluated inside
    ``mj_step``), one per region of the person. A robot-human force above ``PROTECTIVE_STOP_SHARE``
    of its body region's ISO/TS 15066 limit stops the arm (:attr:`Claim.PROTECTIVE_STOP`: the
    set points zeroed) and holds it for ``PROTECTIVE_STOP_HOLD``, and for as long after as the
    person still presses with more than ``PROTECTIVE_RELEASE_SHARE`` of a region's limit.

    The robot's own force limit (its safety configuration's tool force, ``safety.tool_force_limit``)
    is a protective stop too: a robot-part or robot-person force that stays above it for
    ``safety.force_limit_time`` (the limit is for clamping: an impact's few milliseconds pass it)
    stops and holds the arm as above; ``force_limit_stops`` counts these stops.

    Args:
        arbiter: the arm's one writer.
        index: the cell's ids (the contact sensors).
        tool_force_limit: [N] the robot's tool force limit.
        force_limit_time: [s] how long a force above it lasts before the stop.
    """

    def __init__(self, arbiter: ArmArbiter, index: CellIndex, *, tool_force_limit: float = math.inf,
                 force_limit_time: float = 0.0) -> None:
        self.arbiter = arbiter
        self.index = index
        self.tool_force_limit = tool_force_limit
        self.force_limit_time = force_limit_time
        self.force_limit_stops = 0
        self._over_since: float | None = None  # [s] since when the force has stayed above the limit
        self.part_force = 0.0  # [N] the tick's largest robot-part force
        self.human_force = 0.0  # [N] the tick's largest robot-human force
        self.human_share = 0.0  # the tick's largest robot-human force as a share of its region's limit
        self.protective_stops = 0
        self._held = False
        # The contact sensors' span of ``sensordata`` (the scene compiles them next to each other).
        adr = np.concatenate([index.part_force_adr.ravel(), index.human_force_adr.ravel()])
        lo, hi = int(adr.min()), int(adr.max()) + 1
        if hi - lo != len(np.unique(adr)):
            raise ModelError("the robot-part and robot-person contact sensors must be contiguous in sensordata")
        self._sensor_span = (lo, hi)

    def begin_tick(self, model: mujoco.MjModel, data: mujoco.MjData, action: RobotAction, t: float,
                   tcp: np.ndarray) -> None:
        self.part_force = self.human_force = self.human_share = 0.0  # the tick's maxima start again

    def wants_fine_steps(self, model: mujoco.MjModel, data: mujoco.MjData, tcp: np.ndarray) -> bool:
        return robot_contact_possible(model, data, self.index, CONTACT_HORIZON)

    def stopped(self, t: float) -> bool:
        """Whether the protective stop holds the arm at physics time ``t`` [s] (the arbiter keeps the hold)."""
        return self.arbiter.holds(Claim.PROTECTIVE_STOP, t)

    def before_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self._held = self.stopped(data.time)  # the stop holds over the coming step

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        lo, hi = self._sensor_span
        if not data.sensordata[lo:hi].any():
            self._over_since = None
            return  # no robot contact with a part or the person this step: nothing to record or stop
        idx = self.index
        part = part_contact_force(data, idx)
        self.part_force = max(self.part_force, part)
        human = human_contact_forces(data, idx)
        human_max = float(human.max())
        self.human_force = max(self.human_force, human_max)
        self._force_limit(data, max(part, human_max))
        # The largest force as a share of its body region's limit decides the stop and its release.
        share = float((human / idx.human_force_limits).max())
        self.human_share = max(self.human_share, share)
        if share > PROTECTIVE_STOP_SHARE:
            self._protective_stop(float(data.time))
        elif self._held and share > PROTECTIVE_RELEASE_SHARE:
            until = max(self.arbiter.held_until(Claim.PROTECTIVE_STOP), data.time + PROTECTIVE_RELEASE_CLEAR)
            self.arbiter.hold(Claim.PROTECTIVE_STOP, until)  # still pressed

    def _force_limit(self, data: mujoco.MjData, force: float) -> None:
        """The tool force limit: ``force`` [N], the step's largest robot contact force."""
        if force <= self.tool_force_limit:
            self._over_since = None
            return
        t = float(data.time)
        if self._over_since is None:
            self._over_since = t
        if t - self._over_since >= self.force_limit_time - 1e-9 and self._protective_stop(t):
            self.force_limit_stops += 1

    def _protective_stop(self, t: float) -> bool:
        """Stop the arm at physics time ``t`` [s] and hold it ``PROTECTIVE_STOP_HOLD``; whether this is a
        new stop (counted) rather than one that already held."""
        new = not self.stopped(t)
        if new:
            self.protective_stops += 1
        self.arbiter.hold(Claim.PROTECTIVE_STOP, t + PROTECTIVE_STOP_HOLD)
        self.arbiter.stop(Claim.PROTECTIVE_STOP)
        return new

    def after_coarse_advance(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self._held = self.stopped(data.time - C.PHYSICS_DT)
        self.after_substep(model, data)


class SeparationStopHook(SubstepHook):
    """The separation monitor's protective stop at the robot controller's rate.

    The UR5e's controller runs its real-time loop at 500 Hz (UR's RTDE documentation: the e-Series
    exchanges data with it at up to 500 Hz), the physics step's rate: a monitor that decided only at the 30 Hz tick would stop the arm up
    to 33 ms late. While the speed law is in charge and no stop holds, after each physics step
    this hook measures the robot's geoms, as they moved, against the person as the last tick
    tracked them (the tracked body's capsules stay where that tick posed them: the cameras see the
    person at 30 Hz) and asks the monitor (:meth:`SpeedSeparationMonitor.check`); a stop that
    begins is written with the next step's command (:attr:`Claim.SSM_STOP`, the set points zeroed)
    and holds until the next tick's monitor releases it. The advance runs single steps only while
    the robot could come below S_p within the tick at the UR5e's top speed
    (:meth:`SpeedSeparationMonitor.may_stop_within`); farther from the person no speed it can
    reach violates S_p before the next tick.

    The step's kinematics are those ``mj_step`` computed at the step's start (positions 2 ms old;
    the velocities are the step's new ones), as a controller acts on the state its cycle sampled.

    Args:
        model: the work cell.
        arbiter: the arm's one writer.
        monitor: the cell's separation monitor (its stop and its count are the tick's too).
        tracked_body: the person as perception tracks them (posed by the tick's monitor).
        index: the cell's ids (the robot's geoms, the TCP site).
    """

    def __init__(self, model: mujoco.MjModel, arbiter: ArmArbiter, monitor: SpeedSeparationMonitor,
                 tracked_body: TrackedBody, index: CellIndex) -> None:
        self.arbiter = arbiter
        self.monitor = monitor
        self.tracked_body = tracked_body
        self.index = index
        self.stops = 0  # stops this hook began between ticks (part of the monitor's ``stops``)
        self._keypoints: Keypoints | None = None  # the tick's tracks while a stop may begin
        self._near = False
        self._jac_point = np.zeros((3, model.nv))
        self._jac_tcp = np.zeros((3, model.nv))

    def watch(self, keypoints: Keypoints | None, state: MonitorState | None, dt_tick: float) -> None:
        """The tick's monitor has run: ``keypoints`` and its ``state`` where the speed law is in
        charge this tick (None where it is not); ``dt_tick`` [s] to the next tick."""
        if keypoints is None or state is None or state.stopped:
            self._keypoints, self._near = None, False
            return
        self._keypoints = keypoints
        self._near = self.monitor.may_stop_within(self.monitor.cfg.max_tcp_speed * dt_tick)

    def wants_fine_steps(self, model: mujoco.MjModel, data: mujoco.MjData, tcp: np.ndarray) -> bool:
        return self._near

    def after_substep(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        keypoints = self._keypoints
        if keypoints is None:
            return
        tb, idx = self.tracked_body, self.index
        seen = closest_points(model, data, tb.geoms, idx.robot_geoms, tb.rbound, idx.robot_rbound)
        if seen.robot_geom < 0:
            return  # nothing of the robot within the query's horizon
        mujoco.mj_jac(model, data, self._jac_point, None, seen.robot_point, int(model.geom_bodyid[seen.robot_geom]))
        mujoco.mj_jacSite(model, data, self._jac_tcp, None, idx.tcp_site)
        if self.monitor.check(seen, keypoints, self._jac_point @ data.qvel, norm(self._jac_tcp @ data.qvel)):
            self.stops += 1
            self.arbiter.stop(Claim.SSM_STOP)
            self._keypoints = None  # the stop holds for the rest of the tick


__all__ = ["AdmittanceHook", "ContactForceHook", "HumanHook", "InsertionHook", "PushHook", "SeparationStopHook",
           "SubstepHook"]
