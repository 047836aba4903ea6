"""Physical fidelity (docs/models.md, "Forces, sensing and commands"): what the F/T filter, the
forces, the hand, the parts and the arm do in the running loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hit_sim.config import HumanConfig, PerceptionConfig, Scenario
from hit_sim.control.modules import RobotAction, TcpCommand
from hit_sim.env.cell import CellEnv
from hit_sim.env.substeps import SubstepHook
from hit_sim.perception.ft import DEFAULT_CUTOFF_HZ
from hit_sim.systems import SystemPolicy


def _play_with(env: CellEnv, recorder):  # noqa: ANN001, ANN202 - a hook factory -> the hook
    """Reset ``env``, add the substep hook ``recorder(env)`` and play the scenario's system to the
    episode's end; returns the hook."""
    obs = env.reset()
    rec = recorder(env)
    env.hooks = (*env.hooks, rec)
    policy = SystemPolicy(env.world.make_system(), env.dt_tick)
    while True:
        step = env.step(policy(obs))
        obs = step.observation
        if step.terminated or step.truncated:
            return rec


FT_STEP = 20.0  # [N] step added to the true wrist force (inside the 50 N range)


def _ft_step_time_constant(pushing: bool) -> float:
    """Run the cell with the arm held still, add a force step to the F/T sensor's true reading right
    after a tick's read, and fit the time constant [s] of the low-passed force it then reads."""
    sc = Scenario(system="coexistence", seed=0, time_limit=2.0, perception=PerceptionConfig(ft_noise=False))
    env = CellEnv(sc)
    env.reset()
    w = env.world
    ft = w.perception.ft
    adr = ft._force_adr + 2
    t_step = 0.5  # [s] a tick time: the read at this tick sees no step yet
    samples: list[tuple[float, float]] = []
    read = ft.read

    def stepped_read(data):  # noqa: ANN001, ANN202 - MjData -> FTReading
        on = data.time > t_step + 1e-9
        if on:
            data.sensordata[adr] += FT_STEP
        try:
            r = read(data)
        finally:
            if on:
                data.sensordata[adr] -= FT_STEP
        samples.append((float(data.time), float(r.force_filtered[2])))
        return r

    ft.read = stepped_read
    hold = w.data.site_xpos[w.index.tcp_site].copy()
    for _ in range(int(0.8 * 30)):
        env.step(RobotAction(TcpCommand(target=hold, pushing=pushing and w.data.time > t_step - 1e-9)))
    t = np.array([s[0] for s in samples])
    f = np.array([s[1] for s in samples])
    base = f[np.flatnonzero(t <= t_step + 1e-9)[-1]]
    after = t > t_step + 1e-9
    share = (f[after] - base) / FT_STEP
    keep = (share > 0.05) & (share < 0.95)
    assert keep.sum() >= 1, share
    taus = -(t[after][keep] - t_step) / np.log(1.0 - share[keep])
    return float(np.median(taus))


@pytest.mark.parametrize("pushing", [False, True], ids=["30 Hz reads", "500 Hz reads"])
def test_ft_low_pass_has_its_time_constant_in_the_running_loop(pushing: bool) -> None:
    tau = 1.0 / (2.0 * math.pi * DEFAULT_CUTOFF_HZ)
    assert _ft_step_time_constant(pushing) == pytest.approx(tau, rel=0.10)


def _cooperation_run(force_fine: bool, monkeypatch: pytest.MonkeyPatch) -> dict[str, np.ndarray]:
    from hit_sim.env.substeps import ContactForceHook
    from hit_sim.trial import run_trial

    if force_fine:
        monkeypatch.setattr(ContactForceHook, "wants_fine_steps", lambda self, model, data, tcp: True)
    r = run_trial(Scenario(system="cooperation", seed=0, time_limit=25.0))
    monkeypatch.undo()
    return {"trace": r.trace, "metrics": r.metrics}


@pytest.mark.slow
def test_contact_forces_are_measured_on_every_physics_step(monkeypatch: pytest.MonkeyPatch) -> None:
    """The advance runs single steps whenever contact is possible: stepping every physics step singly
    finds the same per-tick maxima, and the trial has robot-part contact to find."""
    gated = _cooperation_run(False, monkeypatch)
    every = _cooperation_run(True, monkeypatch)
    n = len(gated["trace"]["t"])
    for key in ("part_force", "human_contact_force"):
        assert gated["trace"][key].shape == (n,)
        # (a fine advance and a coarse one run the same physics steps: equal to the bit)
        np.testing.assert_array_equal(gated["trace"][key], every["trace"][key])
    m = gated["metrics"]
    assert m["max_part_force"] == pytest.approx(float(gated["trace"]["part_force"].max()))
    assert m["max_human_contact_force"] == pytest.approx(float(gated["trace"]["human_contact_force"].max()))
    assert m["max_part_force"] > 1.0  # the guided push pressed a part


@pytest.mark.parametrize("system", ["hit", "coexistence"])
def test_a_push_presses_the_part_with_at_most_150_n(system: str) -> None:
    """Over the first pushes of a trial (the robot's force-controlled push at control.push_speed),
    measured on every physics step where a robot-part contact can occur: the robot-part force stays
    within the push's bound."""
    from hit_sim import constants as C
    from hit_sim.trial import run_trial

    r = run_trial(Scenario(system=system, seed=0, time_limit=25.0))
    m = r.metrics
    assert m["push_attempts"] >= 1
    assert 8.0 < m["max_part_force"] <= C.MAX_PART_FORCE  # pressed (the 8 N insertion force), no impact


def test_a_guided_press_is_an_impact_and_no_servo_presses_a_latched_part() -> None:
    """Cooperation's first presses (25 s), nothing between the hand and the part but the admittance:
    the part's largest force is an impact of a few milliseconds (above the robot's tool force limit
    for less than its detection time: no force-limit stop), the press seats the parts, and once a
    part has latched the robot does not go on pressing it: within half a second of each latch the
    robot-part force is back below the hand's strongest push."""
    from hit_sim.trial import run_trial

    sc = Scenario(system="cooperation", seed=0, time_limit=25.0)
    r = run_trial(sc)
    m, tr = r.metrics, r.trace
    assert m["push_attempts"] >= 1 and m["failures"] < 4
    assert m["max_part_force"] > sc.safety.tool_force_limit  # the impact
    assert m["force_limit_stops"] == 0
    over = tr["part_force"] > sc.safety.tool_force_limit
    run = longest = 0
    for o in over:
        run = run + 1 if o else 0
        longest = max(longest, run)
    assert longest / 30.0 < sc.safety.force_limit_time  # an impact, not a clamp
    latched = np.flatnonzero(np.diff((tr["part_force"] > 0).astype(int)) < 0)
    assert latched.size  # the gripper let go of the parts it pressed
    assert tr["part_force"][-15:].max() < 25.0  # (the trial's last half second: no press)


def test_joint_velocity_commands_ramp_at_the_urscript_acceleration() -> None:
    """A step in the commanded joint velocities reaches the set points as a ramp at 1.4 rad/s^2 (the
    joint that changes most) inside mj_step, and the arm follows without a torque at its limit."""
    import mujoco

    from hit_sim import constants as C

    sc = Scenario(system="coexistence", seed=0, time_limit=3.0)
    env = CellEnv(sc)
    env.reset()
    w = env.world
    m, d = w.model, w.data
    target = np.array([0.3, -0.2, 0.25, 0.0, 0.0, 0.1])  # [rad/s]: a step no servo could follow
    jac = np.zeros((3, m.nv))
    from hit_sim.robot.controller import ramp_rates

    peak_acc, sat = 0.0, 0
    qd_prev = d.act[w.arm.act].copy()
    for _ in range(15):  # 0.5 s of 30 Hz ticks
        mujoco.mj_jacSite(m, d, jac, None, w.index.tcp_site)
        d.ctrl[w.arm.actuators] = ramp_rates(target, d.act[w.arm.act], jac[:, w.arm.qvel], env.dt_tick)
        for _ in range(17):
            mujoco.mj_step(m, d)
            qd = d.act[w.arm.act].copy()
            peak_acc = max(peak_acc, float(np.max(np.abs(qd - qd_prev))) / m.opt.timestep)
            qd_prev = qd
            sat += int(np.any(np.abs(d.actuator_force[w.arm.actuators])
                              >= m.actuator_forcerange[w.arm.actuators, 1] - 1e-9))
    assert peak_acc == pytest.approx(C.URSCRIPT_JOINT_ACCEL, rel=0.02)  # ramps at the limit, not beyond
    np.testing.assert_allclose(d.act[w.arm.act], target, atol=1e-9)  # and arrives (0.3 / 1.4 = 0.21 s)
    assert sat == 0


class _RampRecorder(SubstepHook):
    """A substep hook, last in the cell's order, that asks for every physics step singly and records
    the arm's saturated steps (a joint torque at its forcerange) and, over the steps the guided
    admittance drives the set points, their largest joint and TCP accelerations."""

    def __init__(self, env: CellEnv) -> None:
        self.env = env
        self.saturated = 0
        self.guided_steps = 0
        self.joint_acc = 0.0  # [rad/s^2]
        self.tool_acc = 0.0  # [m/s^2]
        self._jac = np.zeros((3, env.world.model.nv))
        self._act = np.zeros(6)
        self._driven = False

    def wants_fine_steps(self, m, d, tcp: np.ndarray) -> bool:  # noqa: ANN001 - MjModel, MjData
        return True

    def begin_advance(self, t0: float, t1: float) -> None:
        pass

    def before_substep(self, m, d) -> None:  # noqa: ANN001 - MjModel, MjData
        import mujoco

        from hit_sim.env.arbiter import Claim

        env, w = self.env, self.env.world
        self._driven = env.admittance.active and not env.arbiter.waits(Claim.GUIDED, d.time)
        if self._driven:
            self._act = d.act[w.arm.act].copy()
            mujoco.mj_jacSite(m, d, self._jac, None, w.index.tcp_site)

    def after_substep(self, m, d) -> None:  # noqa: ANN001 - MjModel, MjData
        w = self.env.world
        a = w.arm.actuators
        self.saturated += int(np.any(np.abs(d.actuator_force[a]) >= m.actuator_forcerange[a, 1] - 1e-9))
        if self._driven and not self.env.contact.stopped(d.time):
            rate = (d.act[w.arm.act] - self._act) / m.opt.timestep
            self.guided_steps += 1
            self.joint_acc = max(self.joint_acc, float(np.max(np.abs(rate))))
            self.tool_acc = max(self.tool_acc, float(np.linalg.norm(self._jac[:, w.arm.qvel] @ rate)))

    def after_coarse_advance(self, m, d) -> None:  # noqa: ANN001 - MjModel, MjData
        pass


def test_guided_set_points_ramp_and_no_joint_saturates_in_a_cooperation_trial() -> None:
    """Cooperation's first guided reach and press (20 s): the admittance, run every physics step,
    ramps the set points at most at the guided ramp's accelerations (5 m/s^2 at the TCP, 8 rad/s^2
    on a joint), and a joint's torque reaches its limit only in the few 2 ms steps of a press's
    impact (docs/models.md, "Joint-velocity commands that ramp")."""
    from hit_sim import constants as C

    env = CellEnv(Scenario(system="cooperation", seed=0, time_limit=20.0))
    rec = _play_with(env, _RampRecorder)
    assert env.world.insertion.events  # the hand pressed a part through the robot
    assert rec.guided_steps > 2000  # guided for seconds
    assert rec.joint_acc <= C.GUIDED_JOINT_ACCEL * (1 + 1e-9)
    assert rec.tool_acc <= C.GUIDED_TOOL_ACCEL * 1.02  # (the Jacobian of the step's start)
    assert rec.tool_acc > 0.2 * C.GUIDED_TOOL_ACCEL  # guided for real
    assert rec.saturated <= 10 * len(env.world.insertion.events)  # an impact's few steps, no more


# -- the hand: a dynamic body held to the script's mocap target -------------------------------------
# (docs/models.md, "A hand that moves like a hand")
HUMAN_STEP_BOUND = 0.005  # [m] no human body moves more than this in one 2 ms step
PENETRATION_BOUND = 0.010  # [m] the hand and forearm sink at most this far into the robot


class _HumanRecorder(SubstepHook):
    """A substep hook that asks for every physics step singly and records, after each, how far the
    hand and forearm moved, how deep they sink into the robot, and how far the arm is from its
    mocap target."""

    def __init__(self, world) -> None:  # noqa: ANN001 - World
        from hit_sim import constants as C

        self.world = world
        self.arm = world.model.body(C.HUMAN_ARM_BODY).id
        self.target = int(world.model.body(C.HUMAN_WRIST_BODY).mocapid[0])
        self.prev: np.ndarray | None = None
        self.max_step = 0.0
        self.max_penetration = 0.0
        self.max_lag = 0.0
        self.steps = 0
        self.robot_contact_steps = 0

    def wants_fine_steps(self, m, d, tcp: np.ndarray) -> bool:  # noqa: ANN001 - MjModel, MjData
        return True

    def begin_advance(self, t0: float, t1: float) -> None:
        pass

    def before_substep(self, m, d) -> None:  # noqa: ANN001 - MjModel, MjData
        pass

    def after_coarse_advance(self, m, d) -> None:  # noqa: ANN001 - MjModel, MjData
        raise AssertionError("every advance must be fine")

    def after_substep(self, m, d) -> None:  # noqa: ANN001 - MjModel, MjData
        idx = self.world.index
        self.steps += 1
        pos = d.geom_xpos[idx.human_geoms].copy()  # hand and forearm centres, after mj_step's kinematics
        corners = d.geom_xmat[idx.human_geoms].reshape(-1, 3, 3) @ np.array([0.1, 0.05, 0.0])
        pos = np.concatenate([pos, pos + corners])  # a point 10 cm off each centre catches rotation too
        if self.prev is not None:
            self.max_step = max(self.max_step, float(np.linalg.norm(pos - self.prev, axis=1).max()))
        self.prev = pos
        self.max_lag = max(self.max_lag, float(np.linalg.norm(d.xpos[self.arm] - d.mocap_pos[self.target])))
        touching = False
        for k in range(d.ncon):
            g1, g2 = d.contact.geom[k]
            if (idx.is_human[g1] and idx.is_robot[g2]) or (idx.is_human[g2] and idx.is_robot[g1]):
                touching = True
                self.max_penetration = max(self.max_penetration, -float(d.contact.dist[k]))
        self.robot_contact_steps += touching


def _record_human(system: str, time_limit: float) -> tuple[_HumanRecorder, CellEnv]:
    env = CellEnv(Scenario(system=system, seed=0, time_limit=time_limit))
    return _play_with(env, lambda e: _HumanRecorder(e.world)), env


@pytest.mark.parametrize("system", ["coexistence", "hit", "cooperation"])
def test_the_human_moves_smoothly_and_does_not_sink_into_the_robot(system: str) -> None:
    """Over a short trial, recorded on every 2 ms physics step: no point of the hand or forearm moves
    more than 5 mm in a step (the mocap target jumps up to ~37 mm per 30 Hz tick; the weld smooths
    it), and the hand never sinks 10 mm into the robot. In cooperation the hand takes hold of the
    gripper within the trial (the coupling, not overlap)."""
    rec, env = _record_human(system, 12.0)
    assert rec.steps == round(env.world.data.time / env.world.model.opt.timestep)
    assert 0.0 < rec.max_step < HUMAN_STEP_BOUND
    assert rec.max_penetration < PENETRATION_BOUND
    assert rec.max_lag > 0.005  # the arm is dynamic: it trails its target in a reach (not a mocap)
    if system == "cooperation":
        assert any(e.kind == "grip" for e in env.world.human.events)


def test_the_hand_collides_with_the_table_and_the_parts_and_the_weld_holds_it_to_its_target() -> None:
    """The dynamic arm follows its mocap target, but a target inside the table or a part leaves the
    hand on top of it, held there by contact; the contact types are the compiled ones."""
    import mujoco

    from hit_sim import constants as C
    from hit_sim.world import build_world

    w = build_world(Scenario(system="hit", seed=0, time_limit=5.0))
    m, d = w.model, w.data
    body = w.human.body
    hand = m.geom(C.HUMAN_GEOMS[0]).id
    contype = m.geom_contype.copy(), m.geom_conaffinity.copy()

    def settle(target: np.ndarray) -> set[str]:
        body.set_wrist(d, target)
        touched: set[str] = set()
        for _ in range(400):
            mujoco.mj_step(m, d)
            for k in range(d.ncon):
                g1, g2 = d.contact.geom[k]
                if hand in (g1, g2):
                    other = g2 if g1 == hand else g1
                    touched.add(mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, m.geom_bodyid[other]))
        mujoco.mj_kinematics(m, d)
        return touched

    free = w.layout.prep_center + np.array([0.0, 0.2, 0.15])
    settle(free)
    np.testing.assert_allclose(d.xpos[body.hand_body], free, atol=1e-3)  # at its target in free space
    table_z = w.layout.table_z
    below = np.array([free[0], free[1], table_z - 0.03])  # the wrist 3 cm under the table top
    assert C.TABLE_BODY in settle(below)
    hand_bottom = d.geom_xpos[hand][2] - m.geom_size[hand][2]
    assert hand_bottom > table_z - PENETRATION_BOUND  # the table holds the hand up (soft skin: it sinks a little)
    part_top = w.insertion.part_top(d, 0)
    into_part = body.wrist_for_palm(part_top + [0.0, 0.0, -0.01])  # the palm 1 cm into male 1's top
    assert C.MALE_BODIES[0] in settle(into_part)
    np.testing.assert_array_equal(m.geom_contype, contype[0])
    np.testing.assert_array_equal(m.geom_conaffinity, contype[1])


# -- parts moved by contact and guide welds, never by assignment ------------------------------------
# (docs/models.md, "Connectors and insertion")
PART_STEP_BOUND = 0.005  # [m] no part moves more than this in one 2 ms step


def _cell_with_part_placed(error_xy: tuple[float, float]):  # noqa: ANN202 - (World, part index)
    """A work cell with male 1 carried to its female and let go with ``error_xy`` [m]; settled."""
    import mujoco

    from hit_sim.world import build_world

    w = build_world(Scenario(system="hit", seed=0, time_limit=5.0))
    m, d, ins = w.model, w.data, w.insertion
    # The initial condition: the part in the hand, 3 mm over its pose (where the script's hand brings it).
    qa = ins.male_qpos[0]
    d.qpos[qa:qa + 3] = ins.aligned_pose(d, 0) + [error_xy[0], error_xy[1], 0.003]
    d.qpos[qa + 3:qa + 7] = (1.0, 0.0, 0.0, 0.0)
    mujoco.mj_forward(m, d)
    ins.pick(d, 0, w.human.hand_body)
    ins.place(d, 0, np.asarray(error_xy, float), 0.0)
    return w, _step_recording(w, 0, 300)[0], mujoco


def _step_recording(w, i: int, n: int, force_z: float = 0.0) -> tuple[float, int]:  # noqa: ANN001
    """Step ``n`` physics steps (male ``i`` pressed down by ``force_z`` [N]), the insertion rules after
    each; returns the largest per-step move of the part [m] and the steps with a wall contact."""
    import mujoco

    from hit_sim import constants as C

    m, d, ins = w.model, w.data, w.insertion
    walls = set(ins.cavity_geoms[i].tolist())
    male = set(np.flatnonzero(m.geom_bodyid == ins.male_body[i]).tolist())
    prev = d.xpos[ins.male_body[i]].copy()
    biggest, wall_steps = 0.0, 0
    del C
    for _ in range(n):
        d.xfrc_applied[ins.male_body[i], 2] = -force_z
        mujoco.mj_step(m, d)
        ins.step(d)
        now = d.xpos[ins.male_body[i]].copy()
        biggest = max(biggest, float(np.linalg.norm(now - prev)))
        prev = now
        pairs = d.contact.geom[:d.ncon]
        wall_steps += any((a in walls and b in male) or (b in walls and a in male) for a, b in pairs.tolist())
    d.xfrc_applied[ins.male_body[i]] = 0.0
    return biggest, wall_steps


def test_a_part_is_let_go_over_its_female_and_seated_through_the_walls_at_a_bounded_speed() -> None:
    """Placing moves the part from the hand onto the seal (no assignment); a push's opened seal lets the
    chamfer centre a plug 1 mm off the axis and the walls take it home, latched; never 5 mm a step."""
    from hit_sim.cell.insertion import GuidePhase, PartState

    w, moved, _ = _cell_with_part_placed((0.001, 0.0))
    ins, d = w.insertion, w.data
    assert 0.0 < moved < PART_STEP_BOUND
    assert ins.guide[0] == GuidePhase.NONE  # let go
    lateral, _, dz = ins.misalignment(d, 0)
    assert lateral == pytest.approx(0.001, abs=3e-4) and abs(dz) < 5e-4  # resting on the seal
    assert ins.is_seated(d, 0)
    ins._open_seal(d, 0)  # what a push on the axis does once it reaches the insertion force
    moved, _ = _step_recording(w, 0, 400, force_z=10.0)
    assert moved < PART_STEP_BOUND
    assert ins.state[0] == PartState.ASSEMBLED
    assert ins.misalignment(d, 0)[0] < ins.geometry.clearance + 1e-4  # on the axis, between the walls


def test_a_plug_pushed_2_mm_off_its_axis_meets_the_walls_and_jams() -> None:
    """With the seal open, a plug 2 mm off the socket's axis (beyond the chamfer) pressed down by 10 N
    lands on the socket walls, by contact, and stays out; one 0.1 mm off slides home past them."""
    w, _, _ = _cell_with_part_placed((0.002, 0.0))
    ins, d = w.insertion, w.data
    d.eq_active[ins.seal_lock[0]] = 0  # the seal open, no guide: only contacts act
    moved, wall_steps = _step_recording(w, 0, 300, force_z=10.0)
    assert wall_steps > 100  # the walls carry it
    assert moved < PART_STEP_BOUND
    _, _, dz = ins.misalignment(d, 0)
    assert dz > -0.6 * ins.geometry.insertion_travel  # wedged in the mouth (it tilts): not home

    w, _, _ = _cell_with_part_placed((0.0001, 0.0))
    ins, d = w.insertion, w.data
    d.eq_active[ins.seal_lock[0]] = 0
    _step_recording(w, 0, 300, force_z=10.0)
    _, _, dz = ins.misalignment(d, 0)
    assert dz < -0.9 * ins.geometry.insertion_travel  # down the socket onto the seat


def test_a_jam_moves_the_part_aside_at_a_bounded_speed() -> None:
    from hit_sim.cell.insertion import GuidePhase

    w, _, _ = _cell_with_part_placed((0.0, 0.0))
    ins, d = w.insertion, w.data
    ins._knock(d, 0, np.array([-0.004, 0.0]))  # a push 4 mm off the axis at -x: the part goes to +x
    moved, _ = _step_recording(w, 0, 400)
    assert moved < PART_STEP_BOUND
    assert ins.guide[0] == GuidePhase.NONE
    lateral, _, dz = ins.misalignment(d, 0)
    assert lateral == pytest.approx(ins.params.knock_distance, abs=5e-4) and abs(dz) < 1e-3
    assert not ins.is_seated(d, 0)


def test_a_hand_driven_into_the_still_robot_presses_it_with_at_most_the_drive_bound() -> None:
    """The arm's drive is force-bounded like a person's: a reach whose target ends 10 cm past the
    gripper leaves the hand against it, pressing with the drive's bound (under ISO/TS 15066's 140 N for the hand), not
    with a stiffness times the overlap (the old weld pressed ~370 N for 5 cm)."""
    import mujoco

    from hit_sim import constants as C
    from hit_sim.cell.scene import ARM_DRIVE_FORCE
    from hit_sim.robot.controller import apply_joint_velocities
    from hit_sim.safety.monitors import contact_forces
    from hit_sim.world import build_world

    w = build_world(Scenario(system="hit", seed=0, time_limit=5.0))
    m, d = w.model, w.data
    body = w.human.body
    grasp = d.site_xpos[w.index.grasp_site].copy()
    toward = body.toward_human(grasp)
    outside = grasp + np.array([toward[0], toward[1], 0.0]) * 0.15
    body.set_wrist(d, outside)
    for _ in range(300):  # the hand settles beside the gripper, not touching
        apply_joint_velocities(d, w.arm, np.zeros(6))
        mujoco.mj_step(m, d)
    assert max(contact_forces(d, w.index)[1:]) == 0.0
    inside = grasp - np.array([toward[0], toward[1], 0.0]) * 0.10  # the wrist target 10 cm past the gripper
    forces = []
    for k in range(500):  # the target moves there at a reach's 0.5 m/s, then stays
        body.set_wrist(d, outside + (inside - outside) * min(1.0, k * C.PHYSICS_DT * 0.5 / 0.25))
        apply_joint_velocities(d, w.arm, np.zeros(6))
        mujoco.mj_step(m, d)
        forces.append(max(contact_forces(d, w.index)[1:]))
    late = np.array(forces[250:])  # quasi-static: after the first half second
    assert late.max() > 0.3 * ARM_DRIVE_FORCE  # it does press on the gripper ...
    assert late.max() <= math.sqrt(3.0) * ARM_DRIVE_FORCE + 5.0  # ... with at most the drive's bound
    assert max(forces) < C.ISO_TS_15066_HAND_FORCE


def test_the_protective_stop_holds_while_the_person_still_presses() -> None:
    """A contact over half the region's limit stops the arm; it stays stopped past the minimum hold
    while the person still presses with more than the release share, and resumes once the contact
    has stayed below it for the release time."""
    from hit_sim import constants as C
    from hit_sim.env.arbiter import ArmArbiter, Claim
    from hit_sim.env.substeps import (
        PROTECTIVE_RELEASE_CLEAR,
        PROTECTIVE_RELEASE_SHARE,
        PROTECTIVE_STOP_HOLD,
        PROTECTIVE_STOP_SHARE,
        ContactForceHook,
    )
    from hit_sim.world import build_world

    w = build_world(Scenario(system="hit", seed=0, time_limit=5.0))
    arbiter = ArmArbiter(w.model, w.arm, w.index.tcp_site)
    hook = ContactForceHook(arbiter, w.index)
    m, d = w.model, w.data
    limit = C.ISO_TS_15066_HAND_FORCE
    adr = w.index.human_force_adr[0]

    def step(force: float) -> bool:
        hook.before_substep(m, d)
        d.time += C.PHYSICS_DT
        d.sensordata[adr] = (force, 0.0, 0.0)
        hook.after_substep(m, d)
        assert arbiter.holds(Claim.PROTECTIVE_STOP, d.time) == hook.stopped(d.time)  # the arm is held as told
        return hook.stopped(d.time)

    assert not step(0.0)
    assert step(PROTECTIVE_STOP_SHARE * limit + 1.0)
    assert hook.protective_stops == 1
    pressed = (PROTECTIVE_RELEASE_SHARE + 0.1) * limit
    n_hold = round(2 * PROTECTIVE_STOP_HOLD / C.PHYSICS_DT)
    assert all(step(pressed) for _ in range(n_hold))  # twice the minimum hold, still pressed: held
    eased = (PROTECTIVE_RELEASE_SHARE - 0.1) * limit
    n_clear = round(PROTECTIVE_RELEASE_CLEAR / C.PHYSICS_DT)
    held = [step(eased) for _ in range(n_clear + 2)]
    assert all(held[:n_clear - 1]) and not held[-1]  # released once eased for the release time
    assert hook.protective_stops == 1  # one stop, not one per step


@pytest.mark.slow
def test_robot_human_contact_forces_stay_within_iso_ts_15066_in_a_cooperation_trial() -> None:
    """The trial whose robot met the reaching hand hardest on the weld-held hand (620 N in the study;
    seed 2, subject s5 bumped with 500 N): every robot-hand and robot-forearm contact, measured on
    every physics step, stays within ISO/TS 15066's quasi-static limits."""
    from hit_sim.trial import run_trial

    r = run_trial(Scenario(system="cooperation", seed=2, time_limit=90.0, human=HumanConfig(subject="s5")))
    m = r.metrics
    assert m["protective_stops"] >= 1  # the robot did meet the person
    assert m["max_human_contact_force"] > 0.0
    assert 0.0 < m["max_human_contact_share"] < 1.0  # every region within its own limit


def _pull_out_of_reach(env: CellEnv, seconds: float) -> float:
    """Guide the arm for ``seconds`` with a steady 30 N pull straight away from its base, as a hand
    that drags the TCP out of reach; returns the smallest elbow angle [rad] over the physics steps."""
    from hit_sim import constants as C

    env.reset()
    w = env.world
    d = w.data
    base = d.xpos[w.model.body("shoulder_link").id].copy()
    away = d.site_xpos[w.index.tcp_site] - base
    away[2] = 0.0
    pull = 30.0 * away / np.linalg.norm(away)
    env.admittance.wrist_force = lambda m, d: pull.copy()
    elbow = int(w.arm.qpos[2])
    lowest = math.inf
    for _ in range(int(seconds * C.TRACKING_HZ)):
        env.step(RobotAction(TcpCommand(guided=True), mode=C.COOPERATION_MODE))
        lowest = min(lowest, float(d.qpos[elbow]))
    return lowest


def test_a_hand_that_drags_the_guided_arm_out_of_reach_leaves_the_elbow_bent(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The guided safety joint limit: damped least squares alone carries the arm through the stretched
    singularity (the elbow passes GUIDED_ELBOW_MIN on its way to the elbow-down branch); with the limit
    the elbow stays bent however far the hand pulls."""
    from hit_sim.env import substeps

    sc = Scenario(system="cooperation", seed=0, time_limit=10.0)
    limit = substeps.GUIDED_ELBOW_MIN
    assert _pull_out_of_reach(CellEnv(sc), 3.0) >= limit - 0.05  # (the servo yields a little to a steady load)
    monkeypatch.setattr(substeps, "GUIDED_ELBOW_MIN", -math.inf)
    assert _pull_out_of_reach(CellEnv(sc), 3.0) < limit - 0.3


def _overrun_of_a_fast_move(monkeypatch: pytest.MonkeyPatch | None = None) -> float:
    """Move the TCP 25 cm down to a pose target at the UR5e's full speed (speed_scale 1, as a
    monitored robot may) with the cell's ramp; returns how far [m] it went past the target."""
    from hit_sim import constants as C

    env = CellEnv(Scenario(system="coexistence", seed=0, time_limit=10.0))
    env.reset()
    d, tcp = env.world.data, env.world.index.tcp_site
    start = d.site_xpos[tcp].copy()
    goal = start - np.array([0.0, 0.0, 0.25])
    lowest = math.inf
    for _ in range(int(2.0 * C.TRACKING_HZ)):
        env.step(RobotAction(TcpCommand(target=goal, speed_scale=1.0)))
        lowest = min(lowest, float(d.site_xpos[tcp][2]))
    return goal[2] - lowest


def test_a_fast_move_decelerates_into_its_target(monkeypatch: pytest.MonkeyPatch) -> None:
    """A pose target is where a move ends (URScript's movel): its speed follows the braking curve
    at movel's 1.2 m/s^2, and its braking allows for the 1.5 ticks a command takes to act, so at
    full speed the TCP stops within 5 mm of the target. Braking as if a command acted at once
    overruns it by centimetres, and commanding the full speed up to the target by more (the ramp
    cannot stop the arm in time; a monitored robot struck the part below its approach pose with
    1-3 kN)."""
    from hit_sim.robot import controller

    assert _overrun_of_a_fast_move() < 0.005
    monkeypatch.setattr(controller, "APPROACH_LAG", 0.0)  # braking as if a command acted at once
    assert _overrun_of_a_fast_move() > 0.02
    monkeypatch.setattr(controller, "APPROACH_DECEL", math.inf)
    assert _overrun_of_a_fast_move() > 0.05


def test_the_wrist_spring_is_absent_by_default_and_holds_a_force_with_its_stiffness() -> None:
    """``scene.wrist_stiffness``: 0 keeps the generated rigid tool (no joint added); k puts the Hand-E on
    three slide joints of stiffness k, so a steady 50 N on the gripper deflects it by 50 N / k and the
    wrist F/T, at the flange, reads the 50 N the spring carries."""
    import mujoco

    from hit_sim import constants as C
    from hit_sim.cell.scene import build_model
    from hit_sim.config import SceneConfig

    rigid = build_model()
    assert all(mujoco.mj_name2id(rigid, mujoco.mjtObj.mjOBJ_JOINT, n) == -1 for n in C.WRIST_COMPLIANCE_JOINTS)
    k, b = 1.0e5, 600.0
    model = build_model(SceneConfig(wrist_stiffness=k, wrist_damping=b))
    assert model.nq == rigid.nq + 3
    joints = [model.joint(n) for n in C.WRIST_COMPLIANCE_JOINTS]
    assert [float(model.jnt_stiffness[j.id]) for j in joints] == [k] * 3
    assert [float(model.dof_damping[j.dofadr[0]]) for j in joints] == [b] * 3
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    gripper = model.body(C.GRIPPER_BODY).id
    data.xfrc_applied[gripper, :3] = [0.0, 0.0, -50.0]  # pressing the tool down, world frame
    for _ in range(250):  # 0.5 s: the spring settles (the servos hold the arm, creeping a little)
        mujoco.mj_step(model, data)
    deflection = np.array([data.qpos[j.qposadr[0]] for j in joints])
    assert np.linalg.norm(deflection) == pytest.approx(50.0 / k, rel=0.05)
    # The F/T reads what the rigid tool's reads: the push plus the Hand-E's weight (which the payload
    # compensation removes).
    rigid_data = mujoco.MjData(rigid)
    mujoco.mj_resetDataKeyframe(rigid, rigid_data, rigid.key(C.HOME_KEY).id)
    rigid_data.xfrc_applied[gripper, :3] = [0.0, 0.0, -50.0]
    for _ in range(250):
        mujoco.mj_step(rigid, rigid_data)
    read, rigid_read = data.sensor(C.WRIST_FORCE_SENSOR).data, rigid_data.sensor(C.WRIST_FORCE_SENSOR).data
    assert np.linalg.norm(read) == pytest.approx(50.0 + C.HANDE_MASS * C.GRAVITY, rel=0.02)
    np.testing.assert_allclose(read, rigid_read, atol=0.5)
