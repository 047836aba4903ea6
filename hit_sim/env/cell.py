"""The trial as a stepped environment: one 30 Hz tick per :meth:`CellEnv.step`.

The lifecycle follows dm_control's ``Environment.step``. A tick reads

    sense -> track -> decide -> act -> advance -> record

where *sense* and *track* (the human's script, the cameras and Kalman filter,
the F/T sensor, both trackers) end one call and produce the observation, the
policy *decides* outside the environment (a built-in system, see
:class:`hit_sim.systems.SystemPolicy`, or a user's), and the next call *acts*
(mink's IK turns the TCP command into joint velocities), *advances* the physics
to the next tick and *records* the trace row and the metrics.

The physics between two ticks runs in one ``mj_step`` call, unless a substep
hook asks for single steps (:mod:`hit_sim.env.substeps`): the push's force
loop reads the wrist F/T at 500 Hz, the hand coupling applies the human's force
every 2 ms, and the insertion rules see every contact near a part. No hook
reaches into a module's internals: the force loop only ever sees the command
(`TcpCommand.pushing`, ``push_floor_z``) and reports a :class:`PushOutcome`
in the next observation. The arm's actuators are written by one object, the
:class:`~hit_sim.env.arbiter.ArmArbiter`, from what the tick and the hooks
propose, in the precedence written there (``docs/environment.md``).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import defaultdict
from collections.abc import Callable
from typing import Any, NamedTuple

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.config import Scenario
from hit_sim.control.modules import Observation, PushOutcome, RobotAction, TcpCommand
from hit_sim.env.arbiter import ArmArbiter, Claim
from hit_sim.env.substeps import (
    AdmittanceHook,
    ContactForceHook,
    HumanHook,
    InsertionHook,
    PushHook,
    SeparationStopHook,
    SubstepHook,
)
from hit_sim.errors import ConfigError, HitSimError
from hit_sim.human.agent import RobotView
from hit_sim.perception.ft import PayloadCompensation
from hit_sim.robot.controller import ramp_rates
from hit_sim.safety.monitors import human_robot_contact
from hit_sim.safety.ssm import (
    MonitorState,
    SeparationQuery,
    SpeedSeparationMonitor,
    TrackedBody,
    closest_points,
    keypoints_from_estimate,
    speed_share,
)
from hit_sim.study.metrics import MetricsAccumulator
from hit_sim.study.trace import TraceRecorder
from hit_sim.vec import norm
from hit_sim.world import World, build_world

# MuJoCo flags an unstable state with these warnings (and resets the data, or zeroes a non-finite
# control); the trial ends "diverged".
_INSTABILITY_WARNINGS = np.array([mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                  mujoco.mjtWarning.mjWARN_BADQACC, mujoco.mjtWarning.mjWARN_BADCTRL], dtype=int)


class Timer:
    """Wall-clock accounting per part of the loop (for the benchmark)."""

    def __init__(self) -> None:
        self.totals: dict[str, float] = defaultdict(float)
        self._t = time.perf_counter()

    def lap(self, name: str) -> float:
        """Charge the time since the last lap to ``name``; returns it [s]."""
        now = time.perf_counter()
        elapsed = now - self._t
        self.totals[name] += elapsed
        self._t = now
        return elapsed

    @property
    def last(self) -> float:
        """The ``perf_counter`` time of the last lap [s]."""
        return self._t

    def move(self, seconds: float, src: str, dst: str) -> None:
        self.totals[src] -= seconds
        self.totals[dst] += seconds


class CellEnv:
    """The work cell of a scenario as an environment with native actions (:class:`RobotAction`).

    ``reset()`` builds the world from the scenario (its seed) and returns the first
    observation (``human``, given, replaces the scripted human: ``human(world)`` returns an
    object with :class:`~hit_sim.human.agent.HumanAgent`'s interface); ``step(action)`` plays one tick and returns a :class:`Step`; after the last
    step, :attr:`termination` says why it ended and :meth:`metrics` / :meth:`trace` give the
    records. The Gymnasium and dm_env faces (:mod:`hit_sim.env`) wrap this class.
    """

    def __init__(self, scenario: Scenario, *, timer: Timer | None = None,
                 human: Callable[[World], Any] | None = None) -> None:
        self.scenario = scenario
        self.human_factory = human
        self.timer = timer if timer is not None else Timer()
        self.dt_tick = 1.0 / C.TRACKING_HZ
        self.n_ticks = int(np.floor(scenario.time_limit * C.TRACKING_HZ + 1e-9))
        self.world: World | None = None
        self.termination: str | None = None

    # -- lifecycle -----------------------------------------------------------------
    def reset(self, seed: int | None = None) -> Observation:
        """Build the world (``seed`` replaces the scenario's) and sense the first tick."""
        if seed is not None and seed != self.scenario.seed:
            if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or not 0 <= seed < 2**63:
                raise ConfigError(f"seed must be a whole number in [0, 2**63) (got {seed!r}; expected a trial seed)")
            self.scenario = dataclasses.replace(self.scenario, seed=int(seed))
        w = self.world = build_world(self.scenario)
        if self.human_factory is not None:  # e.g. a person at the mouse (hit_sim.human.puppet)
            w.human = self.human_factory(w)
        cls = w.system_cls
        self.metrics_acc = MetricsAccumulator(has_coexistence=cls.has_coexistence,
                                              has_cooperation=cls.has_cooperation, dt_physics=w.model.opt.timestep)
        self.recorder = TraceRecorder()
        m, idx = w.model, w.index
        # The one writer of the arm's actuators, and the F/T's payload compensation, shared by the
        # tick and the hooks (each hook gets what it needs; none holds another).
        self.arbiter = ArmArbiter(m, w.arm, idx.tcp_site)
        self.payload = PayloadCompensation(idx.flange_site, idx.gripper_body, idx.gripper_mass)
        read_ft = w.perception.read_ft
        self.push = PushHook(self.arbiter, read_ft, self.payload, idx.tcp_site, self.scenario.control.push_force)
        subject = w.subject
        self.person = HumanHook(m, w.human, w.insertion, self.metrics_acc, shoulder=self.scenario.scene.human_shoulder,
                                stiffness=subject.guide_stiffness, damping=subject.guide_damping,
                                force_limit=subject.guide_force_limit)
        self.insertion_rules = InsertionHook(w.insertion)
        safety = self.scenario.safety
        self.contact = ContactForceHook(self.arbiter, idx, tool_force_limit=safety.tool_force_limit,
                                        force_limit_time=safety.force_limit_time)
        # Speed and separation monitoring: evaluated every tick for every system (its metrics), in
        # charge of the automated motion's speed where the system or the scenario asks for it.
        self.ssm = SpeedSeparationMonitor(self.scenario.ssm)
        self.tracked_body = TrackedBody(w.model)
        self.ssm_active = bool(self.scenario.ssm.enabled or getattr(cls, "speed_monitoring", False))
        self._jac_point = np.zeros((3, w.model.nv))
        self._jac_tcp = np.zeros((3, w.model.nv))
        self.separation_stop = SeparationStopHook(m, self.arbiter, self.ssm, self.tracked_body, idx)
        self.admittance = AdmittanceHook(m, self.scenario.control, self.arbiter, w.arm, idx.tcp_site, read_ft,
                                         self.payload)
        # The order is the order of the hooks' work (the arm's command goes by the arbiter's
        # precedence, whatever the order). Before each substep: the hand's force, then the guided
        # admittance's rates. After it: the hand's work, then the insertion rules (which may
        # latch a part), then the push's force test, then the contact forces, then the separation
        # monitor's 500 Hz stop. The F/T reads follow this order (its noise stream).
        self.hooks: tuple[SubstepHook, ...] = (self.person, self.admittance, self.insertion_rules, self.push,
                                               self.contact, self.separation_stop)
        self._substep_calls: tuple[tuple[SubstepHook, ...], list, list] | None = None
        self.tick = 0
        self.termination = None
        self._busy = False
        self._task_prior = self.scenario.tracking.low.transition != "uniform"
        self.separation_violated = False
        self._last_mode: int | None = None
        self._switch_tick = -10**9
        self._qdot_hist: list[np.ndarray] = []
        self._prev_tcp = w.data.site_xpos[w.index.tcp_site].copy()
        self.timer.lap("setup")
        self.wall0 = self.timer.last  # the loop's laps start here: they add up to the wall time
        return self._sense(None)

    def step(self, action: RobotAction) -> Step:
        """Act, advance the physics to the next tick, record; then sense the next tick."""
        if self.world is None or self.termination is not None:
            raise HitSimError("step() needs reset() first (and a new reset() after the episode ended)")
        self._act(action)
        self._record_tick(action)
        outcome = self._advance(action.command)
        self._record_after(action)
        terminated = self._check_end(action)
        truncated = not terminated and self.tick + 1 >= self.n_ticks
        if truncated:
            self.termination = "time_limit"
        if terminated or truncated:
            self.wall = time.perf_counter() - self.wall0
            return Step(self._final_observation(outcome), terminated, truncated)
        self.tick += 1
        return Step(self._sense(outcome), False, False)

    @property
    def keypoint_estimate(self) -> Any:
        """The tracked keypoints as last sensed (a :class:`~hit_sim.perception.perception.KeypointEstimate`,
        None where perception tracks none)."""
        return self._est.keypoints

    @property
    def p_high(self) -> np.ndarray:
        """(2,) the high-level posterior as last sensed."""
        return self._p_high

    # -- sense and track -------------------------------------------------------------
    def _sense(self, outcome: PushOutcome | None) -> Observation:
        w, timer = self.world, self.timer
        m, d, idx = w.model, w.data, w.index
        t = self.tick * self.dt_tick
        tcp = d.site_xpos[idx.tcp_site].copy()
        view = RobotView(tcp=tcp, grasp=d.site_xpos[idx.grasp_site].copy(), busy=self._busy,
                         touch=self.contact.human_force)
        self.person.apply(m, d, t, w.human.tick(t, d, view))  # what the person does, and the wrist's target
        mujoco.mj_kinematics(m, d)
        timer.lap("human")
        # A camera frame on the ticks nearest each 1/rate_hz (every tick at 30 Hz); held between.
        rate = self.scenario.perception.rate_hz
        if self.tick == 0 or int(self.tick * rate / C.TRACKING_HZ) > int((self.tick - 1) * rate / C.TRACKING_HZ):
            self._est = w.perception.observe(d, t)
        est = self._est
        ft = w.perception.read_ft(d)
        f_ext = self.external_force(ft.force_filtered)
        timer.lap("perception")
        wrist = est.position if est.valid else np.full(3, np.nan)
        if est.valid:
            # The failure-recovery goal is a neighbourhood of the end effector (paper §IV-D): the
            # Hand-E body, which the hand takes hold of, is its centre.
            if self._task_prior:  # a learned transition reads the pairs assembled (the robot is told)
                w.tracker.set_task_state(tuple(w.insertion.assembled))
            w.tracker.step(wrist, d.site_xpos[idx.grasp_site])
        timer.lap("tracking")
        self._tcp, self._wrist, self._f_ext = tcp, wrist, f_ext
        self._p_high = w.tracker.high_posterior
        return self._observation(outcome)

    def _observation(self, outcome: PushOutcome | None) -> Observation:
        return Observation(self.tick * self.dt_tick, self._tcp, self._wrist, self.world.tracker.mif_probabilities,
                           float(self._p_high[1]), self._f_ext, push=outcome,
                           assembled=tuple(self.world.insertion.assembled),
                           arm_stopped=self.arbiter.holds(Claim.PROTECTIVE_STOP, self.world.data.time))

    def _final_observation(self, outcome: PushOutcome | None) -> Observation:
        """The observation after the last tick: the robot's own state now, the tracks as last sensed."""
        d, idx = self.world.data, self.world.index
        self._tcp = d.site_xpos[idx.tcp_site].copy()
        return dataclasses.replace(self._observation(outcome), t=float(d.time))

    def external_force(self, force_flange: np.ndarray) -> np.ndarray:
        """External force on the gripper, world frame [N], from an F/T reading in the flange frame
        (the gripper's weight and inertia compensated: :class:`hit_sim.perception.ft.PayloadCompensation`)."""
        return self.payload.external_force(self.world.model, self.world.data, force_flange)

    # -- act -------------------------------------------------------------------------
    def _act(self, action: RobotAction) -> None:
        """mink's IK turns the TCP command into joint velocities, the actuators' set points; the
        arbiter writes them (or a stop that outranks them)."""
        w = self.world
        m, d = w.model, w.data
        cmd = action.command
        # The tick's command replaces what the last step left proposed; the hooks take the tick's action
        # first (they hold or release their claims on the arm).
        arbiter = self.arbiter
        arbiter.new_tick()
        t = self.tick * self.dt_tick
        for h in self.hooks:
            h.begin_tick(m, d, action, t, self._tcp)
        q = d.qpos[w.arm.qpos]
        t_ssm = time.perf_counter()
        law = self.ssm_active and action.mode != C.COOPERATION_MODE and cmd.speed_scale is None
        st = self._ssm_state = self._monitor(law)
        # Between the ticks the controller's 500 Hz loop may begin the stop (SeparationStopHook).
        self.separation_stop.watch(self._keypoints if law else None, st, self.dt_tick)
        ssm_elapsed = time.perf_counter() - t_ssm
        scale = cmd.speed_scale or w.coexistence_share
        if law and not st.stopped:
            scale = speed_share(st.allowed)  # the speed law instead of the fixed 30 % slider
        if scale != w.controller.speed_scale:
            w.controller.set_speed_scale(scale)
        if cmd.guided:
            qdot = arbiter.set_points(d)  # the admittance drives the set points (AdmittanceHook)
        elif cmd.target is not None:
            qdot = w.controller.velocities_to_pose(q, cmd.target, arrive=not cmd.pushing)
        else:
            qdot = w.controller.velocities_for_tcp_velocity(q, cmd.velocity)
        # Running mean of joint velocities around a module switch (paper §IV-E).
        window = self.scenario.control.smoothing_window
        self._qdot_hist.append(qdot)
        del self._qdot_hist[:-window]
        if self._last_mode is None:
            self._last_mode = action.mode
        if action.mode != self._last_mode:
            self._last_mode = action.mode
            self._switch_tick = self.tick
        if self.tick - self._switch_tick < window:
            qdot = np.mean(self._qdot_hist, axis=0)
        if cmd.guided:
            arbiter.rates(Claim.GUIDED, np.zeros(6))  # until the admittance's first step sets the rates
        else:
            # The set points ramp toward qdot over the tick inside mj_step (the actuators integrate
            # their rates), as URScript's movel and speedl ramp: at their default tool acceleration,
            # the joints within the servo's set-point rate (the TCP Jacobian: the monitor's, of this
            # tick's state). A push's motion is the push's claim.
            arbiter.rates(Claim.PUSH if cmd.pushing else Claim.IK,
                          ramp_rates(qdot, arbiter.set_points(d), self._jac_tcp[:, w.arm.qvel], self.dt_tick,
                                     joint_accel=C.CARTESIAN_JOINT_ACCEL))
        if law and st.stopped:
            arbiter.stop(Claim.SSM_STOP)  # the separation monitor's protective stop
        # (written with the first physics step's command: a contact's protective stop that holds then
        # replaces either)
        self.timer.lap("control")
        self.timer.move(ssm_elapsed, "control", "ssm")

    def _monitor(self, in_charge: bool) -> MonitorState:
        """The separation monitor at the tick's state: the closest pair of the robot's geoms and the
        person as perception tracks it (:class:`hit_sim.safety.ssm.TrackedBody`, posed from the tracked
        keypoints), the velocity of the robot's closest point and of the TCP. Beside it, the ground
        truth for the metrics: the simulated person's own separation and whether it is below S_p."""
        w = self.world
        m, d, idx = w.model, w.data, w.index
        mujoco.mj_jacSite(m, d, self._jac_tcp, None, idx.tcp_site)
        tcp_speed = norm(self._jac_tcp @ d.qvel)
        est = self._est
        keypoints = self._keypoints = keypoints_from_estimate(est.keypoints)
        true = closest_points(m, d, idx.human_geoms, idx.robot_geoms, idx.human_rbound, idx.robot_rbound)
        v_true = self._point_velocity(true)
        violated, sp = self.ssm.violated(true, keypoints, v_true, tcp_speed)
        self._true_separation, self._true_sp, self._true_violation = true.distance, sp, violated
        if not self.ssm_active:  # nothing to decide: the tracked person is not needed
            return MonitorState(np.nan, np.nan, 0.0, False, violated, tcp_speed)
        self.tracked_body.pose(d, keypoints)
        tb = self.tracked_body
        seen = closest_points(m, d, tb.geoms, idx.robot_geoms, tb.rbound, idx.robot_rbound)
        return self.ssm.update(seen, keypoints, self._point_velocity(seen), tcp_speed, in_charge=in_charge)

    def _point_velocity(self, query: SeparationQuery) -> np.ndarray:
        """(3,) [m/s] the velocity of the robot's point of ``query`` (zero where none was close)."""
        w = self.world
        m, d = w.model, w.data
        if query.robot_geom < 0:
            return np.zeros(3)
        mujoco.mj_jac(m, d, self._jac_point, None, query.robot_point, int(m.geom_bodyid[query.robot_geom]))
        return self._jac_point @ d.qvel

    # -- record ----------------------------------------------------------------------
    def _record_tick(self, action: RobotAction) -> None:
        """The tick's row (the state at the tick's time, before stepping) and the safety monitors."""
        w = self.world
        m, d = w.model, w.data
        self.recorder.record(
            t=self.tick * self.dt_tick, wrist_true=d.xpos[w.human.hand_body].copy(), wrist_tracked=self._wrist,
            tcp=self._tcp, gt_low=w.human.gt_low, gt_high=w.human.gt_high, p_low=w.tracker.low_posterior,
            p_high=self._p_high, mode=action.mode, ft_force=self._f_ext, qpos=d.qpos.copy(),
            mocap_pos=d.mocap_pos.copy(), mocap_quat=d.mocap_quat.copy(), separation=self._true_separation,
            ssm_sp=self._true_sp, separation_tracked=self._ssm_state.separation,
            ssm_sp_tracked=self._ssm_state.sp, tcp_speed=self._ssm_state.tcp_speed)
        # Separation and unintended contacts count while the human means to coexist: reaching
        # for and holding the gripper is contact by design.
        acc = self.metrics_acc
        coexisting = w.human.gt_high != C.COOPERATION_MODE  # (an unknown intention counts as coexisting)
        if coexisting:  # (the monitor's ground-truth query of this tick's state)
            acc.add_separation(self._true_separation)
        acc.add_contact_state(human_robot_contact(m, d, w.index), coexisting)
        self.separation_violated = bool(self._true_violation and coexisting)  # (the environments' cost)
        acc.add_ssm(self.separation_violated, self._ssm_state.tcp_speed, self.dt_tick,
                    automated=action.mode != C.COOPERATION_MODE and w.system_cls.has_coexistence)
        self.timer.lap("logging")

    def _record_after(self, action: RobotAction) -> None:
        """What the tick did: the human's force, the TCP path, the assemblies."""
        w = self.world
        d = w.data
        human = w.human
        contact = self.contact
        self.recorder.record(human_force=self.person.coupling.force.copy() if human.guiding else np.zeros(3),
                             part_force=contact.part_force, human_contact_force=contact.human_force)
        self.metrics_acc.add_contact_forces(contact.part_force, contact.human_force, contact.human_share)
        elapsed = self.timer.lap("physics")
        # "physics" is MuJoCo's time alone; the Python around the steps (the contact loop's
        # per-step work, the insertion rules) is the contact loop's.
        self.timer.move(elapsed - self._step_time, "physics", "contact_loop")
        new_tcp = d.site_xpos[w.index.tcp_site].copy()
        step_len = norm(new_tcp - self._prev_tcp)
        self._prev_tcp = new_tcp
        self.metrics_acc.add_path(step_len, guided=human.guiding,
                                  automated=action.mode != C.COOPERATION_MODE and w.system_cls.has_coexistence)
        self.metrics_acc.add_assemblies(sum(w.insertion.assembled), d.time)

    # -- advance ---------------------------------------------------------------------
    def _advance(self, cmd: TcpCommand) -> PushOutcome | None:
        """Physics to the next tick: single 2 ms steps with the hooks while any asks for them."""
        w = self.world
        m, d = w.model, w.data
        t0 = self.tick * self.dt_tick
        t_next = (self.tick + 1) * self.dt_tick
        fine = any(h.wants_fine_steps(m, d, self._tcp) for h in self.hooks)
        step_time = 0.0
        commit = self.arbiter.commit
        # The same number of physics steps either way (the tick's end rounded to the nearest step).
        nstep = int(round((t_next - d.time) / m.opt.timestep))
        if fine:
            for h in self.hooks:
                h.begin_advance(t0, t_next)
            before, after = self._per_step_calls()
            for _ in range(nstep):
                for f in before:
                    f(m, d)
                commit(m, d)
                t_step = time.perf_counter()
                mujoco.mj_step(m, d)
                step_time += time.perf_counter() - t_step
                for f in after:
                    f(m, d)
        else:
            commit(m, d)
            t_step = time.perf_counter()
            mujoco.mj_step(m, d, nstep=nstep)
            step_time = time.perf_counter() - t_step
            for h in self.hooks:
                h.after_coarse_advance(m, d)
        self._step_time = step_time
        return self.push.take_outcome()

    def _per_step_calls(self) -> tuple[list, list]:
        """The hooks' ``before_substep`` and ``after_substep`` methods that do something (a hook's
        own, not the base's), for the hooks as they are now (a caller may add its own)."""
        calls = self._substep_calls
        if calls is None or calls[0] is not self.hooks:
            hooks = self.hooks
            calls = self._substep_calls = (
                hooks,
                [h.before_substep for h in hooks if getattr(type(h), "before_substep", None)
                 is not SubstepHook.before_substep],
                [h.after_substep for h in hooks if getattr(type(h), "after_substep", None)
                 is not SubstepHook.after_substep])
        return calls[1], calls[2]

    # -- the records ---------------------------------------------------------------------
    def trace(self) -> dict[str, np.ndarray]:
        """The ``trace.npz`` arrays of the ticks played so far."""
        return self.recorder.arrays()

    def running_metrics(self) -> dict[str, Any]:
        """The metrics accumulated so far, without building the trace (cheap: for every step)."""
        acc, ins = self.metrics_acc, self.world.insertion
        return {"assembled": acc.n_assembled, "automated_path": acc.automated_path, "guided_path": acc.guided_path,
                "human_impulse": acc.force_integral, "human_energy": acc.energy,
                "min_separation": float(acc.min_separation), "unintended_contacts": acc.unintended_contacts,
                "push_attempts": len(ins.events), "failed_pushes": sum(1 for e in ins.events if not e.success)}

    def metrics(self, trace: dict[str, np.ndarray] | None = None) -> dict[str, Any]:
        """The ``metrics.json`` record of the episode so far (``termination`` None while it runs)."""
        w, sc = self.world, self.scenario
        events = w.insertion.events
        return self.metrics_acc.finish(
            system=w.system_cls.name, subject=sc.human.subject, seed=sc.seed, task_sequence=w.task_sequence,
            time_limit=sc.time_limit, termination=self.termination or "running", duration=float(w.data.time),
            ticks=self.tick + 1, n_assembled=sum(w.insertion.assembled), push_attempts=len(events),
            failed_pushes=sum(1 for e in events if not e.success), adjustments=int(sum(w.human.adjustments)),
            ik_failures=w.controller.ik_failures, protective_stops=self.contact.protective_stops,
            force_limit_stops=self.contact.force_limit_stops, ssm_stops=self.ssm.stops,
            trace=self.trace() if trace is None else trace)

    def _check_end(self, action: RobotAction) -> bool:
        w = self.world
        d = w.data
        self._busy = action.busy
        self.timer.lap("logging")
        # One finite sum stands for every entry finite (a NaN or inf anywhere makes it non-finite).
        if not math.isfinite(float(d.qpos.sum()) + float(d.qvel.sum())) or \
                d.warning.number[_INSTABILITY_WARNINGS].any():
            self.termination = "diverged"
        elif self.metrics_acc.n_assembled == C.NUM_PARTS:
            self.termination = "completed"
        elif w.human.state.done and not action.busy:
            self.termination = "gave_up"
        return self.termination is not None


class Step(NamedTuple):
    """One :meth:`CellEnv.step`: the next observation, and whether the episode ended."""

    observation: Observation
    terminated: bool  # completed, gave up or diverged
    truncated: bool  # the time limit


__all__ = ["CellEnv", "RobotAction", "Step", "Timer"]
