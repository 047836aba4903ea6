"""One trial end to end: scene, human, perception, trackers, a system, physics; metrics and trace.

The loop (DESIGN.md): physics at 500 Hz; every 30 Hz tick the human's script
advances, the cameras and the Kalman filter produce the tracked wrist, the
two-level tracker updates (its high level every sixth tick, 5 Hz), the system
turns what the robot perceives into a TCP command and mink's IK into joint
velocities. Between ticks the physics runs in one ``mj_step`` call, except
while the robot may touch a part or the human holds the gripper: then the
loop steps 2 ms at a time, so that the push's force loop reads the wrist F/T
sensor at 500 Hz, the insertion rules see every contact and the human's
hand moves smoothly.

Every random number derives from ``scenario.seed`` through
``np.random.SeedSequence.spawn``: human, perception, trackers and control each
get an independent stream, so e.g. rendering or an extra F/T read never
shifts the human's draws.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

from hit_sim import __version__
from hit_sim import constants as C
from hit_sim._kernels import min_sphere_gap
from hit_sim.config import Scenario
from hit_sim.control.modules import Observation, TcpCommand
from hit_sim.human.agent import HumanAgent, RobotView
from hit_sim.human.subjects import draw_task_sequence, get_subject, sample_trial_subject
from hit_sim.insertion import InsertionModel, InsertionParams, PartState
from hit_sim.intention.two_level import HIGH_LABELS, LOW_LABELS, TwoLevelTracker, low_tracker_params
from hit_sim.perception import Perception
from hit_sim.registry import LOW_TRACKERS, SUBJECTS, SYSTEMS
from hit_sim.robot.controller import ArmController, ArmIndices
from hit_sim.robot.ur5e_model import TCP_TO_FINGERTIP
from hit_sim.scene import Layout, build_model
from hit_sim.systems import COOPERATION_MODE, System, SystemContext
from hit_sim.vec import norm

# MuJoCo flags an unstable state with these warnings (and resets the data); the trial ends "diverged".
_INSTABILITY_WARNINGS = np.array([mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL,
                                  mujoco.mjtWarning.mjWARN_BADQACC], dtype=int)


@dataclass(frozen=True)
class TrialResult:
    """``metrics`` (JSON-serialisable, DESIGN.md metrics.json) and ``trace`` (trace.npz arrays)."""

    metrics: dict[str, Any]
    trace: dict[str, np.ndarray]
    timings: dict[str, float] = field(default_factory=dict)


class _Timer:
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

    def move(self, seconds: float, src: str, dst: str) -> None:
        self.totals[src] -= seconds
        self.totals[dst] += seconds


def _resolve_subject(name: str):  # noqa: ANN202 - SubjectProfile or user's object
    if ":" in name:
        return SUBJECTS.get(name)
    return get_subject(name)


def _resolve_system(name: str) -> type[System]:
    return SYSTEMS.get(name)


class Trial:
    """A trial's state; ``run()`` plays it out. Built from a validated :class:`Scenario`."""

    def __init__(self, scenario: Scenario) -> None:
        self.scenario = scenario
        ss = np.random.SeedSequence(scenario.seed)
        human_ss, perc_ss, track_ss, ctrl_ss = ss.spawn(4)
        human_rng = np.random.default_rng(human_ss)
        self.model = build_model(scenario.scene)
        self.data = mujoco.MjData(self.model)
        mujoco.mj_resetDataKeyframe(self.model, self.data, self.model.key(C.HOME_KEY).id)
        mujoco.mj_forward(self.model, self.data)
        self.layout = Layout.from_config(scenario.scene)
        self.insertion = InsertionModel(self.model, InsertionParams())
        profile = _resolve_subject(scenario.human.subject)
        self.subject = sample_trial_subject(profile, scenario.human.variation, human_rng)
        seq = scenario.human.task_sequence
        self.task_sequence = tuple(seq) if seq is not None else draw_task_sequence(human_rng)
        system_cls = _resolve_system(scenario.system)
        part_tops = np.array([self.insertion.aligned_pose(self.data, i) + [0, 0, self.insertion.geometry.male_height]
                              for i in range(C.NUM_PARTS)])
        # TCP heights when the fingertips rest on a part's top (aligned / seated).
        part_tops[:, 2] += TCP_TO_FINGERTIP
        seated_z = np.array([self.insertion.seated_top_z(self.data, i) for i in range(C.NUM_PARTS)]) + TCP_TO_FINGERTIP
        self.arm = ArmIndices.from_model(self.model)
        # Coexistence speed (paper §IV-B, "30 %"): the teach pendant's speed slider scales the
        # program's speeds; the program's tool speed is URScript's movel default, 0.25 m/s, so the
        # arm moves at most 0.075 m/s, a share of the UR5e's 1 m/s that the controller takes.
        ctl = scenario.control
        self.coexistence_share = ctl.speed_scale * ctl.nominal_tcp_speed / C.UR5E_MAX_TCP_SPEED
        self.controller = ArmController(self.layout.base_pos, speed_scale=self.coexistence_share)
        home_tcp = self.data.site(C.TCP_SITE).xpos.copy()
        self.system: System = system_cls(SystemContext(scenario.control, part_tops, seated_z, home_tcp,
                                                       np.random.default_rng(ctrl_ss)))
        self.human = HumanAgent(self.model, self.insertion, self.subject, self.task_sequence, human_rng,
                                guidance=self.system.guidance, react_to_robot=scenario.human.react_to_robot,
                                max_adjustments=(scenario.human.max_adjustments if self.system.guidance == "none"
                                                 else scenario.human.max_guided_adjustments),
                                shoulder=scenario.scene.human_shoulder)
        self.human.reset(self.data)
        self.perception = Perception(self.model, scenario.perception, np.random.default_rng(perc_ss))
        goals = np.vstack([self.layout.region_centers, self.layout.prep_center])
        goals[:, 2] += 0.05  # the hand works a few cm above the table
        halfs = np.array([[self.layout.region_half_size] * 2 + [0.05]] * C.NUM_PARTS
                         + [[*self.layout.prep_half_size, 0.05]])
        low_cfg = scenario.tracking.low
        track_rng = np.random.default_rng(track_ss)
        self.tracker = TwoLevelTracker.from_config(dataclasses.replace(low_cfg, kind="mif"),
                                                   scenario.tracking.high, goals, halfs, track_rng)
        if low_cfg.kind != "mif":
            # A user's low-level tracker (registered name or import path) takes the MIF's place
            # inside the hierarchy; it gets the same goals, generator and parameters.
            cls = LOW_TRACKERS.get(low_cfg.kind)
            self.tracker.mif = cls(goals, halfs, rng=track_rng, **low_tracker_params(low_cfg))
        self.hande_body = self.model.body(C.GRIPPER_BODY).id
        self.hande_mass = float(self.model.body_subtreemass[self.hande_body])
        self._acc = np.zeros(6)
        self.tcp_site = self.model.site(C.TCP_SITE).id
        self.grasp_site = self.model.site(C.GRASP_SITE).id
        self.flange_site = self.model.site(C.FLANGE_SITE).id
        self.human_geoms = [self.model.geom(g).id for g in C.HUMAN_GEOMS]
        robot_bodies = {self.model.body(b).id for b in
                        ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link",
                         "wrist_3_link", C.GRIPPER_BODY, "left_finger", "right_finger")}
        self.robot_geoms = [g for g in range(self.model.ngeom)
                            if self.model.geom_bodyid[g] in robot_bodies and self.model.geom_contype[g]]
        self._human_idx = np.array(self.human_geoms)
        self._robot_idx = np.array(self.robot_geoms)
        self._rbound_h = self.model.geom_rbound[self._human_idx]  # bounding-sphere radii [m]
        self._rbound_r = self.model.geom_rbound[self._robot_idx]
        self._is_human = np.zeros(self.model.ngeom, bool)
        self._is_human[self.human_geoms] = True
        self._is_robot = np.zeros(self.model.ngeom, bool)
        self._is_robot[self.robot_geoms] = True
        self._fromto = np.zeros(6)
        self._qdot_hist: list[np.ndarray] = []
        self._last_mode = self.system.mode
        self._switch_tick = -10**9
        self.timer = _Timer()

    # -- sensing -----------------------------------------------------------------
    def external_force(self, force_flange: np.ndarray) -> np.ndarray:
        """External force on the gripper, world frame [N], from an F/T reading in the flange frame.

        The sensor reads the force the flange exerts on the gripper, ``m (a - g) - F_ext``
        (world frame, ``R`` the flange rotation). The gripper's weight and inertia are
        compensated, as the UR controller's payload model does: ``F_ext = m (a - g) - R f``,
        with ``a`` the gripper's acceleration from the robot's own state (MuJoCo's
        ``mj_objectAcceleration`` reports ``a - g`` directly: its accelerations include gravity).
        """
        R = self.data.site_xmat[self.flange_site].reshape(3, 3)
        mujoco.mj_objectAcceleration(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, self.hande_body,
                                     self._acc, 0)
        return self.hande_mass * self._acc[3:] - R @ force_flange

    def _external_force_z(self, force_flange: np.ndarray) -> float:
        """The vertical component of :meth:`external_force` [N] (the push loop's test, every
        physics step), in floats."""
        R = self.data.site_xmat[self.flange_site]
        mujoco.mj_objectAcceleration(self.model, self.data, mujoco.mjtObj.mjOBJ_BODY, self.hande_body,
                                     self._acc, 0)
        f0, f1, f2 = force_flange.tolist()
        return self.hande_mass * float(self._acc[5]) - (float(R[6]) * f0 + float(R[7]) * f1 + float(R[8]) * f2)

    def _human_robot_contact(self) -> bool:
        n = self.data.ncon
        if n == 0:
            return False
        g = self.data.contact.geom[:n]
        return bool(np.any((self._is_human[g[:, 0]] & self._is_robot[g[:, 1]])
                           | (self._is_human[g[:, 1]] & self._is_robot[g[:, 0]])))

    def _separation(self, cap: float = 1.0) -> float:
        """Smallest distance [m] between the human's hand/forearm and the robot, or ``cap`` [m]
        if none is closer (the trial passes the smallest so far: only a new minimum matters).

        Pairs whose bounding spheres are farther apart than the best distance so far are skipped.
        """
        d = self.data
        best = cap
        if min_sphere_gap(d.geom_xpos, self._human_idx, self._robot_idx, self._rbound_h,
                          self._rbound_r) >= best:
            return best  # (the usual case: one compiled pass, no pair can set a new minimum)
        hx = d.geom_xpos[self._human_idx]
        rx = d.geom_xpos[self._robot_idx]
        lower = np.linalg.norm(hx[:, None, :] - rx[None, :, :], axis=2)
        lower -= self._rbound_h[:, None]
        lower -= self._rbound_r[None, :]
        for flat in np.argsort(lower, axis=None):
            i, j = divmod(int(flat), len(self.robot_geoms))
            if lower[i, j] >= best:
                break
            dist = mujoco.mj_geomDistance(self.model, d, self.human_geoms[i], self.robot_geoms[j], best,
                                          self._fromto)
            best = min(best, dist)
        return best

    def _near_part(self, tcp: np.ndarray) -> bool:
        for i, s in enumerate(self.insertion.state):
            if s in (PartState.PLACED, PartState.INSERTING):
                top = self.insertion.part_top(self.data, i)
                if norm(tcp[:2] - top[:2]) < 0.04 and tcp[2] - top[2] < 0.03:
                    return True
        return False

    # -- control -----------------------------------------------------------------
    def _joint_velocities(self, cmd: TcpCommand, tick: int) -> np.ndarray:
        q = self.data.qpos[self.arm.qpos]
        scale = cmd.speed_scale or self.coexistence_share
        if scale != self.controller.speed_scale:
            self.controller.set_speed_scale(scale)
        if cmd.target is not None:
            qdot = self.controller.velocities_to_pose(q, cmd.target)
        else:
            qdot = self.controller.velocities_for_tcp_velocity(q, cmd.velocity)
        # Running mean of joint velocities around a module switch (paper §IV-E).
        window = self.scenario.control.smoothing_window
        self._qdot_hist.append(qdot)
        del self._qdot_hist[:-window]
        if self.system.mode != self._last_mode:
            self._last_mode = self.system.mode
            self._switch_tick = tick
        if tick - self._switch_tick < window:
            qdot = np.mean(self._qdot_hist, axis=0)
        return qdot

    # -- the loop ------------------------------------------------------------------
    def run(self, progress: Callable[[float], None] | None = None) -> TrialResult:
        sc = self.scenario
        m, d = self.model, self.data
        dt_tick = 1.0 / C.TRACKING_HZ
        n_ticks = int(np.floor(sc.time_limit * C.TRACKING_HZ + 1e-9))
        rows: dict[str, list[Any]] = defaultdict(list)
        path = {"automated": 0.0, "guided": 0.0}
        force_int = 0.0
        energy = 0.0
        min_sep = np.inf
        contacts = 0
        in_contact = False
        termination = "time_limit"
        t_last_assembly = None
        prev_done = 0
        prev_tcp = d.site_xpos[self.tcp_site].copy()
        pushing = False
        wall0 = time.perf_counter()
        timer = self.timer
        timer.lap("setup")
        tick = 0
        for tick in range(n_ticks):
            t = tick * dt_tick
            tcp = d.site_xpos[self.tcp_site].copy()
            view = RobotView(tcp=tcp, grasp=d.site_xpos[self.grasp_site].copy(), busy=self.system.busy)
            self.human.tick(t, d, view)
            self.human.apply(d, t)
            mujoco.mj_kinematics(m, d)
            timer.lap("human")
            est = self.perception.observe(d, t)
            ft = self.perception.read_ft(d)
            f_ext = self.external_force(ft.force_filtered)
            timer.lap("perception")
            wrist = est.position if est.valid else np.full(3, np.nan)
            if est.valid:
                # The failure-recovery goal is a neighbourhood of the end effector (paper §IV-D): the
                # Hand-E body, which the hand takes hold of, is its centre.
                self.tracker.step(wrist, d.site_xpos[self.grasp_site])
            timer.lap("tracking")
            p_mif = self.tracker.mif_probabilities
            p_high = self.tracker.high_posterior
            obs = Observation(t, tcp, wrist, p_mif, float(p_high[1]), f_ext)
            cmd = self.system.step(obs, dt_tick)
            pushing = cmd.pushing
            qdot = self._joint_velocities(cmd, tick)
            d.ctrl[self.arm.actuators] = qdot
            timer.lap("control")
            # Log this tick (state at t, before stepping).
            rows["t"].append(t)
            rows["wrist_true"].append(d.xpos[self.human.hand_body].copy())
            rows["wrist_tracked"].append(wrist)
            rows["tcp"].append(tcp)
            rows["gt_low"].append(self.human.gt_low)
            rows["gt_high"].append(self.human.gt_high)
            rows["p_low"].append(self.tracker.low_posterior)
            rows["p_high"].append(p_high)  # high_posterior is a fresh copy
            rows["mode"].append(self.system.mode)
            rows["ft_force"].append(f_ext)
            rows["qpos"].append(d.qpos.copy())
            rows["mocap_pos"].append(d.mocap_pos.copy())
            rows["mocap_quat"].append(d.mocap_quat.copy())
            # Separation and unintended contacts count while the human means to coexist: reaching
            # for and holding the gripper is contact by design.
            coexisting = self.human.gt_high == 0
            if coexisting:
                min_sep = self._separation(cap=min(min_sep, 1.0))
            touching = self._human_robot_contact()
            if touching and not in_contact and coexisting:
                contacts += 1
            in_contact = touching
            timer.lap("logging")
            # Physics until the next tick.
            t_next = (tick + 1) * dt_tick
            fine = pushing or self.human.guiding or self._near_part(tcp)
            coupling = self.human.coupling
            step_time = 0.0
            if fine:
                while d.time < t_next - 1e-9:
                    guiding = self.human.guiding
                    if guiding:
                        self.human.apply_between(d, d.time, t, t_next)
                        f = coupling.apply(d)
                    t_step = time.perf_counter()
                    mujoco.mj_step(m, d)
                    step_time += time.perf_counter() - t_step
                    if guiding:
                        force_int += norm(f) * m.opt.timestep
                        energy += abs(float(f @ coupling.hold_velocity(d))) * m.opt.timestep
                    self.insertion.step(d)
                    if pushing:
                        ft = self.perception.read_ft(d)
                        tcp_z = float(d.site_xpos[self.tcp_site][2])
                        reached = self._external_force_z(ft.force_filtered) > sc.control.push_force
                        coex = self.system.coex
                        if reached or (coex is not None and coex.push_overrun(d.time, tcp_z)):
                            d.ctrl[self.arm.actuators] = 0.0
                            self.system.end_push(d.time, tcp_z, reached)
                            pushing = False
            else:
                nstep = int(round((t_next - d.time) / m.opt.timestep))
                t_step = time.perf_counter()
                mujoco.mj_step(m, d, nstep=nstep)
                step_time = time.perf_counter() - t_step
                self.insertion.step(d)
            f_h = coupling.force.copy() if self.human.guiding else np.zeros(3)
            rows["human_force"].append(f_h)
            elapsed = timer.lap("physics")
            # "physics" is MuJoCo's time alone; the Python around the steps (the contact loop's
            # per-step work, the insertion rules) is the contact loop's.
            timer.move(elapsed - step_time, "physics", "contact_loop")
            # Bookkeeping after the step.
            new_tcp = d.site_xpos[self.tcp_site].copy()
            step_len = norm(new_tcp - prev_tcp)
            prev_tcp = new_tcp
            if self.human.guiding:
                path["guided"] += step_len
            elif self.system.mode != COOPERATION_MODE and self.system.has_coexistence:
                path["automated"] += step_len
            n_done = sum(self.insertion.assembled)
            if n_done > prev_done:  # a pair latched this tick: tell the robot, note the time
                for i, done in enumerate(self.insertion.assembled):
                    if done:
                        self.system.mark_assembled(i)
                t_last_assembly = d.time
                prev_done = n_done
            if progress is not None:
                progress(d.time)
            # One finite sum stands for every entry finite (a NaN or inf anywhere makes it non-finite).
            if not math.isfinite(float(d.qpos.sum()) + float(d.qvel.sum())) or \
                    d.warning.number[_INSTABILITY_WARNINGS].any():
                termination = "diverged"
                break
            if n_done == C.NUM_PARTS:
                termination = "completed"
                break
            if self.human.state.done and not self.system.busy:
                termination = "gave_up"
                break
            timer.lap("logging")
        wall = time.perf_counter() - wall0
        n_done_final = sum(self.insertion.assembled)
        return self._results(rows, path, force_int, energy, min_sep, contacts, termination,
                             t_last_assembly, n_done_final, wall, tick + 1)

    def _results(self, rows: dict[str, list[Any]], path: dict[str, float], force_int: float, energy: float,
                 min_sep: float, contacts: int, termination: str, t_last: float | None, n_done: int,
                 wall: float, ticks: int) -> TrialResult:
        sc = self.scenario
        trace: dict[str, np.ndarray] = {k: np.asarray(v) for k, v in rows.items()}
        trace["gt_low"] = trace["gt_low"].astype(np.int64)
        trace["gt_high"] = trace["gt_high"].astype(np.int64)
        trace["mode"] = trace["mode"].astype(np.int64)
        trace["low_labels"] = np.array(LOW_LABELS)
        trace["high_labels"] = np.array(HIGH_LABELS)
        duration = float(self.data.time)
        completed = termination == "completed"
        sysm = self.system
        guided_exists = sysm.has_cooperation
        events = self.insertion.events
        acc_low = float(np.mean(np.argmax(trace["p_low"], axis=1) == trace["gt_low"]))
        acc_high = float(np.mean(np.argmax(trace["p_high"], axis=1) == trace["gt_high"]))
        metrics: dict[str, Any] = {
            "system": sysm.name,
            "subject": sc.human.subject,
            "seed": sc.seed,
            "task_sequence": list(self.task_sequence),
            "completed": completed,
            "completion_time": float(t_last) if completed and t_last is not None else float(sc.time_limit),
            "automated_path": path["automated"] if sysm.has_coexistence else None,
            "guided_path": path["guided"] if guided_exists else None,
            "human_force": force_int / max(duration, 1e-9) if guided_exists else None,
            "human_energy": energy if guided_exists else None,
            "failures": C.NUM_PARTS - n_done,
            "push_attempts": len(events),
            "failed_pushes": sum(1 for e in events if not e.success),
            "adjustments": int(sum(self.human.adjustments)),
            "tracking_accuracy_low": acc_low,
            "tracking_accuracy_high": acc_high,
            "min_separation": float(min_sep),
            "unintended_contacts": int(contacts),
            "ik_failures": int(self.controller.ik_failures),
            "termination": termination,
            "sim_time": duration,
            "ticks": ticks,
            "version": __version__,
        }
        timings = dict(self.timer.totals)
        timings["wall"] = wall
        return TrialResult(metrics, trace, timings)


def run_trial(scenario: Scenario, progress: Callable[[float], None] | None = None) -> TrialResult:
    """Run one trial of ``scenario`` and return its metrics and trace."""
    return Trial(scenario).run(progress)


__all__ = ["Trial", "TrialResult", "run_trial"]
