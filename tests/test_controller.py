"""Tests for hit_sim.robot.controller: mink joint-velocity IK driving the dynamic arm in the work cell."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from hit_sim import constants as C
from hit_sim.cell import scene
from hit_sim.errors import ConfigError
from hit_sim.robot.controller import (
    TOOL_DOWN_QUAT,
    ArmController,
    ArmIndices,
    apply_joint_velocities,
)

PHYSICS_STEPS_PER_TICK = 17  # 30 Hz control ticks of 2 ms physics steps (34 ms)
SPEED_TOLERANCE = 1.05  # TCP speed may exceed the cap by 5 % through actuator lag


@pytest.fixture(scope="module")
def cell() -> tuple[mujoco.MjModel, ArmIndices, np.ndarray]:
    model = scene.build_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    mujoco.mj_forward(model, data)
    return model, ArmIndices.from_model(model), data.body(C.ROBOT_BASE_BODY).xpos.copy()


def _home(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    mujoco.mj_forward(model, data)
    return data


def _targets(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, np.ndarray]:
    """8 cm above each region centre and the prep area centre [m], world frame."""
    return {n: data.site(n).xpos + np.array([0.0, 0.0, 0.08]) for n in C.REGION_SITES + (C.PREP_SITE,)}


def _drive(model: mujoco.MjModel, data: mujoco.MjData, idx: ArmIndices, ctl: ArmController,
           target: np.ndarray, max_ticks: int = 150, arrive: bool = True) -> tuple[float, int]:
    """Run 30 Hz ticks until the TCP rests at ``target``; returns (peak TCP speed [m/s], ticks).

    The speed is the arm's own TCP, the joints' kinematics (``ArmController.tcp_pose``), as a UR5e's
    controller computes the speed it limits: the Hand-E on its wrist spring (``scene.wrist_stiffness``)
    may swing a little faster for a moment, which no speed limit sees."""
    tcp = model.site(C.TCP_SITE).id
    prev = ctl.tcp_pose(data.qpos[idx.qpos])[0]
    peak = 0.0
    for tick in range(max_ticks):
        apply_joint_velocities(data, idx, ctl.velocities_to_pose(data.qpos[idx.qpos], target, arrive=arrive))
        for _ in range(PHYSICS_STEPS_PER_TICK):
            mujoco.mj_step(model, data)
            pos = ctl.tcp_pose(data.qpos[idx.qpos])[0]
            peak = max(peak, float(np.linalg.norm(pos - prev)) / model.opt.timestep)
            prev = pos
        if np.linalg.norm(data.site_xpos[tcp] - target) < 0.002 and np.abs(data.qvel[idx.qvel]).max() < 1e-3:
            return peak, tick
    return peak, max_ticks


@pytest.mark.parametrize("name", C.REGION_SITES + (C.PREP_SITE,))
def test_ik_reaches_above_each_region_tool_down_at_bounded_speed(cell, name: str) -> None:
    model, idx, base = cell
    data = _home(model)
    target = _targets(model, data)[name]
    ctl = ArmController(base, speed_scale=0.3)
    peak, ticks = _drive(model, data, idx, ctl, target)
    assert ticks < 150, f"did not settle at {name}"
    assert np.linalg.norm(data.site(C.TCP_SITE).xpos - target) < 0.002
    assert np.abs(data.qvel[idx.qvel]).max() < 1e-3
    z_tool = data.site(C.TCP_SITE).xmat.reshape(3, 3)[:, 2]
    assert z_tool @ np.array([0.0, 0.0, -1.0]) > math.cos(math.radians(1.0))
    assert peak <= 0.3 * C.UR5E_MAX_TCP_SPEED * SPEED_TOLERANCE
    assert peak > 0.25  # the move was long enough to hit the cap
    # Holding: keep commanding the same target for 0.5 s; the TCP stays put.
    for _ in range(15):
        apply_joint_velocities(data, idx, ctl.velocities_to_pose(data.qpos[idx.qpos], target))
        mujoco.mj_step(model, data, nstep=PHYSICS_STEPS_PER_TICK)
    assert np.linalg.norm(data.site(C.TCP_SITE).xpos - target) < 0.002
    assert [w.number for w in data.warning] == [0] * len(data.warning)


def test_speed_scale_sets_the_tcp_speed_cap(cell) -> None:
    model, idx, base = cell
    data = _home(model)
    target = _targets(model, data)[C.REGION_SITES[0]]
    ctl = ArmController(base, speed_scale=0.6)
    assert ctl.max_tcp_speed == pytest.approx(0.6)
    # The cap itself, on a move that does not slow into its target (a moving target's lead) ...
    peak, ticks = _drive(model, data, idx, ctl, target, arrive=False)
    assert ticks < 150
    assert 0.45 < peak <= 0.6 * SPEED_TOLERANCE
    # ... and a move that arrives keeps to it too, and brakes into its target on the braking curve
    # (about sqrt(2 a d)): it takes longer.
    data = _home(model)
    peak_arriving, ticks_arriving = _drive(model, data, idx, ctl, target)
    assert peak_arriving <= peak and ticks_arriving > ticks
    ctl.set_speed_scale(0.1)
    assert ctl.max_tcp_speed == pytest.approx(0.1)


def test_tcp_pose_matches_the_scene_model(cell) -> None:
    model, idx, base = cell
    data = _home(model)
    ctl = ArmController(base)
    pos, rot = ctl.tcp_pose(data.qpos[idx.qpos])
    np.testing.assert_allclose(pos, data.site(C.TCP_SITE).xpos, atol=1e-9)
    np.testing.assert_allclose(rot, data.site(C.TCP_SITE).xmat.reshape(3, 3), atol=1e-9)
    np.testing.assert_allclose(ctl.home_q, data.qpos[idx.qpos], atol=1e-4)
    # Tool-down quaternion is a rotation of pi about x: tool z = world -z.
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, TOOL_DOWN_QUAT)
    np.testing.assert_allclose(R.reshape(3, 3)[:, 2], [0.0, 0.0, -1.0], atol=1e-12)


def test_tcp_velocity_command_moves_in_that_direction(cell) -> None:
    model, idx, base = cell
    data = _home(model)
    ctl = ArmController(base, speed_scale=0.3)
    start = data.site(C.TCP_SITE).xpos.copy()
    v_cmd = np.array([0.0, 0.5, 0.0])  # above the cap: clipped to 0.3 m/s
    for _ in range(15):
        apply_joint_velocities(data, idx, ctl.velocities_for_tcp_velocity(data.qpos[idx.qpos], v_cmd))
        mujoco.mj_step(model, data, nstep=PHYSICS_STEPS_PER_TICK)
    moved = data.site(C.TCP_SITE).xpos - start
    assert moved[1] > 0.05
    assert abs(moved[0]) < 0.01 and abs(moved[2]) < 0.01
    assert moved[1] / (15 * PHYSICS_STEPS_PER_TICK * model.opt.timestep) <= 0.3 * SPEED_TOLERANCE


def test_joint_velocities_respect_the_scaled_limit(cell) -> None:
    model, idx, base = cell
    data = _home(model)
    ctl = ArmController(base, speed_scale=0.3)
    far = data.site(C.TCP_SITE).xpos + np.array([0.3, 0.2, -0.1])
    qdot = ctl.velocities_to_pose(data.qpos[idx.qpos], far)
    assert qdot.shape == (6,)
    assert np.abs(qdot).max() <= 0.3 * C.UR5E_MAX_JOINT_SPEED + 1e-6


@pytest.mark.parametrize("bad", [0.0, -0.1, 1.5, float("nan")])
def test_bad_speed_scale_is_rejected_with_the_value(bad: float) -> None:
    with pytest.raises(ConfigError, match=r"speed_scale must be in \(0, 1\], got " + str(bad)):
        ArmController(speed_scale=bad)
    ctl = ArmController()
    with pytest.raises(ConfigError, match="speed_scale must be in"):
        ctl.set_speed_scale(bad)


@pytest.mark.parametrize("bad", [0.0, -0.01])
def test_bad_dt_is_rejected_with_the_value(bad: float) -> None:
    with pytest.raises(ConfigError, match=f"dt must be positive, got {bad}"):
        ArmController(dt=bad)


def test_arm_indices_name_the_missing_element() -> None:
    empty = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
    with pytest.raises(ConfigError, match="model lacks a UR5e element"):
        ArmIndices.from_model(empty)


def test_direct_daqp_solve_equals_mink_solve_ik() -> None:
    """The controller hands mink's QP to DAQP itself; the joint velocities are mink.solve_ik's."""
    import mink

    ctl = ArmController(speed_scale=0.3)
    q = ctl.home_q + np.array([0.1, -0.2, 0.15, 0.05, -0.1, 0.2])
    pos, _ = ctl.tcp_pose(q)
    qdot = ctl.velocities_to_pose(q, pos + np.array([0.05, -0.03, -0.02]))
    # The same task target and configuration, solved by mink's own front end with mink's limits.
    limits = [mink.ConfigurationLimit(ctl.ik_model),
              mink.VelocityLimit(ctl.ik_model, dict.fromkeys(C.ARM_JOINTS, 0.3 * C.UR5E_MAX_JOINT_SPEED))]
    v = mink.solve_ik(ctl.configuration, [ctl.tcp_task, ctl.posture_task], ctl.dt, solver="daqp",
                      damping=1e-3, limits=limits)
    np.testing.assert_array_equal(qdot, v[ctl._arm_v])
    assert np.abs(qdot).max() > 0.0


def test_arm_limits_are_minks_limits_to_the_bit() -> None:
    """ArmLimits (built once, bounds refreshed per call) gives the constraint of mink's
    ConfigurationLimit + VelocityLimit, near the joint ranges and far from them."""
    import mink
    from mink.solve_ik import _compute_qp_inequalities

    ctl = ArmController(speed_scale=0.5)
    model = ctl.ik_model
    reference = [mink.ConfigurationLimit(model),
                 mink.VelocityLimit(model, dict.fromkeys(C.ARM_JOINTS, 0.5 * C.UR5E_MAX_JOINT_SPEED))]
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = np.concatenate([rng.uniform(model.jnt_range[:6, 0], model.jnt_range[:6, 1]),
                            rng.uniform(0.0, 0.025, model.nq - 6)])
        ctl.configuration.update(q)
        G_ref, h_ref = _compute_qp_inequalities(ctl.configuration, reference, ctl.dt)
        G, h = _compute_qp_inequalities(ctl.configuration, ctl.limits, ctl.dt)
        np.testing.assert_array_equal(G, G_ref)
        np.testing.assert_array_equal(h, h_ref)
