"""Tests for the UR5e + Hand-E model (hit_sim.robot.ur5e_model and assets/ur5e_handE).

Kinematics against UR's DH table, inertial data, the velocity actuators with
gravity compensation, the gripper, and the wrist F/T sensor's frame and rate.
"""

from __future__ import annotations

import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hit_sim import constants as C
from hit_sim.robot import ur5e_model

# UR5e DH table, written out from Universal Robots' "DH parameters for
# calculations of kinematics and dynamics" (docs/models.md, "Robot"), independently of constants.py.
DH_A = (0.0, -0.425, -0.3922, 0.0, 0.0, 0.0)  # [m]
DH_D = (0.1625, 0.0, 0.0, 0.1333, 0.0997, 0.0996)  # [m]
DH_ALPHA = (math.pi / 2, 0.0, 0.0, math.pi / 2, -math.pi / 2, 0.0)  # [rad]
LINK_MASS = (3.761, 8.058, 2.846, 1.37, 1.3, 0.365)  # [kg]

ASSET_XMLS = sorted(C.ASSETS_DIR.rglob("*.xml"))


def _load_robot() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_path(str(C.ROBOT_XML))
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    mujoco.mj_forward(model, data)
    return model, data


def _dh_chain(q: np.ndarray, upto: int = 6) -> np.ndarray:
    """Pose (4, 4) of DH frame ``upto`` in the base frame, T_i = Rz(q) Tz(d) Tx(a) Rx(alpha)."""
    T = np.eye(4)
    for i in range(upto):
        cq, sq = math.cos(q[i]), math.sin(q[i])
        rz = np.array([[cq, -sq, 0, 0], [sq, cq, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]], dtype=float)
        ca, sa = math.cos(DH_ALPHA[i]), math.sin(DH_ALPHA[i])
        rest = np.array([[1, 0, 0, DH_A[i]], [0, ca, -sa, 0], [0, sa, ca, DH_D[i]], [0, 0, 0, 1]], dtype=float)
        T = T @ rz @ rest
    return T


def _no_warnings(data: mujoco.MjData) -> list[int]:
    return [int(w.number) for w in data.warning]


def _step_random_velocities(model: mujoco.MjModel, data: mujoco.MjData, rng: np.random.Generator,
                            seconds: float = 2.0, speed: float = 0.3) -> None:
    """Step ``seconds`` with small random joint-velocity commands [rad/s], new every 0.1 s.

    Models without the arm's actuators get random controls inside their ctrlrange.
    """
    names = {model.actuator(i).name for i in range(model.nu)}
    has_arm = set(C.ARM_ACTUATORS + (C.GRIPPER_ACTUATOR,)) <= names
    per_hold = round(0.1 / model.opt.timestep)
    for _ in range(round(seconds / 0.1)):
        if has_arm:
            arm = [model.actuator(a).id for a in C.ARM_ACTUATORS]
            data.act[model.actuator_actadr[arm]] = rng.uniform(-speed, speed, size=6)  # the set points
            data.ctrl[model.actuator(C.GRIPPER_ACTUATOR).id] = rng.uniform(0.0, C.HANDE_FINGER_TRAVEL)
        elif model.nu:
            lo, hi = model.actuator_ctrlrange.T
            data.ctrl[:] = np.where(model.actuator_ctrllimited, rng.uniform(lo, hi), 0.0)
        mujoco.mj_step(model, data, nstep=per_hold)
        assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))


# --- 1. every asset XML compiles and steps cleanly ---------------------------------


def test_both_asset_xmls_are_found() -> None:
    names = {p.name for p in ASSET_XMLS}
    assert {"ur5e_handE.xml", "scene.xml"} <= names


@pytest.mark.parametrize("xml", ASSET_XMLS, ids=lambda p: str(p.relative_to(C.ASSETS_DIR)))
def test_asset_xml_steps_2s_under_random_velocities_without_warnings(xml: Path) -> None:
    model = mujoco.MjModel.from_xml_path(str(xml))
    assert model.opt.timestep == pytest.approx(C.PHYSICS_DT)
    data = mujoco.MjData(model)
    keys = {model.key(i).name for i in range(model.nkey)}
    if C.HOME_KEY in keys:
        mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    _step_random_velocities(model, data, np.random.default_rng(7))
    assert data.time == pytest.approx(2.0)
    assert _no_warnings(data) == [0] * len(data.warning)
    assert np.all(np.isfinite(data.sensordata))


# --- 2. committed assets equal the generator's output ------------------------------


def test_committed_assets_equal_generator_output(tmp_path: Path) -> None:
    written = ur5e_model.generate(tmp_path)
    assert written, "generate() wrote nothing"
    for path in written:
        rel = path.relative_to(tmp_path)
        committed = C.ROBOT_DIR / rel
        assert committed.is_file(), f"{committed} missing: run python -m hit_sim.robot.ur5e_model"
        assert path.read_bytes() == committed.read_bytes(), \
            f"{committed} is stale: run python -m hit_sim.robot.ur5e_model"
    # No stale generated files left behind (README.md is written by hand).
    generated = {p.relative_to(tmp_path) for p in written}
    committed_files = {p.relative_to(C.ROBOT_DIR) for p in C.ROBOT_DIR.rglob("*")
                       if p.is_file() and p.suffix in (".xml", ".obj")}
    assert committed_files == generated


def test_generator_is_deterministic(tmp_path: Path) -> None:
    a = ur5e_model.generate(tmp_path / "a")
    b = ur5e_model.generate(tmp_path / "b")
    for pa, pb in zip(a, b, strict=True):
        assert pa.read_bytes() == pb.read_bytes(), pa.name


# --- 3. kinematics, names, limits, masses, gripper ---------------------------------


def test_constants_hold_urs_dh_table() -> None:
    np.testing.assert_array_equal(C.UR5E_DH_A, DH_A)
    np.testing.assert_array_equal(C.UR5E_DH_D, DH_D)
    np.testing.assert_allclose(C.UR5E_DH_ALPHA, DH_ALPHA, rtol=0, atol=0)


def test_flange_at_zero_is_urs_zero_pose() -> None:
    # At q = 0 the UR5e lies stretched along -x: x = a2 + a3, y = -(d4 + d6), z = d1 - d5.
    model, data = _load_robot()
    data.qpos[:6] = 0.0
    mujoco.mj_kinematics(model, data)
    np.testing.assert_allclose(data.site(C.FLANGE_SITE).xpos, [-0.8172, -0.2329, 0.0628], atol=1e-12)
    np.testing.assert_allclose(ur5e_model.dh_forward(np.zeros(6))[:3, 3], [-0.8172, -0.2329, 0.0628], atol=1e-12)


def test_flange_forward_kinematics_matches_dh_table() -> None:
    model, data = _load_robot()
    rng = np.random.default_rng(0)
    site = model.site(C.FLANGE_SITE).id
    for _ in range(50):
        q = rng.uniform(-math.pi, math.pi, size=6)
        data.qpos[:6] = q
        mujoco.mj_kinematics(model, data)
        T = ur5e_model.dh_forward(q)
        np.testing.assert_allclose(T, _dh_chain(q), atol=1e-12)
        np.testing.assert_allclose(data.site_xpos[site], T[:3, 3], atol=1e-9)
        np.testing.assert_allclose(data.site_xmat[site].reshape(3, 3), T[:3, :3], atol=1e-9)


def test_link_masses_and_centres_of_mass_match_urs_table() -> None:
    model, data = _load_robot()
    links = ur5e_model.LINK_NAMES[1:]
    np.testing.assert_allclose([model.body(n).mass[0] for n in links], LINK_MASS, rtol=1e-12)
    rng = np.random.default_rng(3)
    q = rng.uniform(-math.pi, math.pi, size=6)
    data.qpos[:6] = q
    mujoco.mj_kinematics(model, data)
    for i, name in enumerate(links, start=1):
        com_dh = np.append(C.UR5E_LINK_COM[i - 1], 1.0)  # in DH frame i
        np.testing.assert_allclose(data.body(name).xipos, (_dh_chain(q, i) @ com_dh)[:3], atol=1e-9)


def test_hande_mass_is_about_one_kilogram() -> None:
    model, _ = _load_robot()
    assert model.body_subtreemass[model.body(C.GRIPPER_BODY).id] == pytest.approx(C.HANDE_MASS, abs=0.05)


def test_contract_names_exist() -> None:
    model, _ = _load_robot()
    for j in C.ARM_JOINTS + C.FINGER_JOINTS:
        model.joint(j)
    for s in (C.FLANGE_SITE, C.TCP_SITE):
        model.site(s)
    assert model.key(C.HOME_KEY).qpos.shape == (model.nq,)
    force, torque = model.sensor(C.WRIST_FORCE_SENSOR), model.sensor(C.WRIST_TORQUE_SENSOR)
    assert force.type[0] == mujoco.mjtSensor.mjSENS_FORCE
    assert torque.type[0] == mujoco.mjtSensor.mjSENS_TORQUE
    flange = model.site(C.FLANGE_SITE).id
    for s in (force, torque):
        assert s.objtype[0] == mujoco.mjtObj.mjOBJ_SITE and s.objid[0] == flange
    # Flange site is DH frame 6 (on the gripper body, at its origin).
    assert model.site_bodyid[flange] == model.body(C.GRIPPER_BODY).id
    np.testing.assert_array_equal(model.site_pos[flange], 0.0)
    for j in C.ARM_JOINTS:
        assert model.joint(j).type[0] == mujoco.mjtJoint.mjJNT_HINGE


def test_home_key_points_the_tool_down() -> None:
    _, data = _load_robot()
    z_tool = data.site(C.TCP_SITE).xmat.reshape(3, 3)[:, 2]
    assert z_tool @ np.array([0.0, 0.0, -1.0]) > math.cos(math.radians(1.0))


def test_joint_ranges_and_velocity_limits() -> None:
    model, _ = _load_robot()
    for j, (lo, hi) in zip(C.ARM_JOINTS, C.UR5E_JOINT_RANGE, strict=True):
        np.testing.assert_allclose(model.joint(j).range, [lo, hi], atol=1e-6)
    np.testing.assert_allclose(model.joint("elbow_joint").range, [-math.pi, math.pi], atol=1e-6)
    vmax = math.radians(180.0)
    for a in C.ARM_ACTUATORS:
        act = model.actuator(a)
        assert act.trntype[0] == mujoco.mjtTrn.mjTRN_JOINT
        assert model.joint(act.trnid[0]).name == a + "_joint"
        # The velocity set point is the activation (limited to 180 deg/s); the control is its rate,
        # limited to the faster of the two ramps (the guided one; the modules ramp at URScript's
        # default 1.4 rad/s^2 through ramp_rates).
        assert act.dyntype[0] == mujoco.mjtDyn.mjDYN_INTEGRATOR
        np.testing.assert_allclose(act.actrange, [-vmax, vmax], atol=1e-6)
        amax = max(C.GUIDED_JOINT_ACCEL, C.URSCRIPT_JOINT_ACCEL)
        np.testing.assert_allclose(act.ctrlrange, [-amax, amax], atol=1e-6)
        assert act.ctrllimited[0] and act.actlimited[0]
    torques = [model.actuator(a).forcerange[1] for a in C.ARM_ACTUATORS]
    np.testing.assert_allclose(torques, [150, 150, 150, 28, 28, 28])


def test_finger_travel_is_25mm_and_position_actuated() -> None:
    model, data = _load_robot()
    for j in C.FINGER_JOINTS:
        assert model.joint(j).type[0] == mujoco.mjtJoint.mjJNT_SLIDE
        np.testing.assert_allclose(model.joint(j).range, [0.0, 0.025], atol=1e-12)
    grip = model.actuator(C.GRIPPER_ACTUATOR)
    assert grip.biastype[0] == mujoco.mjtBias.mjBIAS_AFFINE  # position servo: kp (ctrl - q)
    assert grip.biasprm[1] == pytest.approx(-grip.gainprm[0])
    qadr = [model.joint(j).qposadr[0] for j in C.FINGER_JOINTS]
    left, right = model.body("left_finger").id, model.body("right_finger").id
    for command in (C.HANDE_FINGER_TRAVEL, 0.0, 0.6 * C.HANDE_FINGER_TRAVEL):
        data.ctrl[grip.id] = command
        mujoco.mj_step(model, data, nstep=500)
        np.testing.assert_allclose(data.qpos[qadr], command, atol=1e-3)
        gap = np.linalg.norm(data.xpos[left] - data.xpos[right])
        closed_gap = 2 * ur5e_model.FINGER_OPEN_X
        assert gap == pytest.approx(closed_gap + 2 * command, abs=2e-3)
    assert _no_warnings(data) == [0] * len(data.warning)


# --- 4. wrist F/T sensor -----------------------------------------------------------


def _ft(model: mujoco.MjModel, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
    fa = model.sensor_adr[model.sensor(C.WRIST_FORCE_SENSOR).id]
    ta = model.sensor_adr[model.sensor(C.WRIST_TORQUE_SENSOR).id]
    return data.sensordata[fa:fa + 3].copy(), data.sensordata[ta:ta + 3].copy()


def _push_tcp(model: mujoco.MjModel, data: mujoco.MjData, force_world: np.ndarray) -> None:
    """Apply ``force_world`` (3,) [N] at the tcp site through xfrc_applied on the gripper body."""
    body = model.body(C.GRIPPER_BODY).id
    lever = data.site(C.TCP_SITE).xpos - data.xipos[body]
    data.xfrc_applied[body, :3] = force_world
    data.xfrc_applied[body, 3:] = np.cross(lever, force_world)


@pytest.mark.parametrize("force_world", [(10.0, 0.0, 0.0), (0.0, -15.0, 0.0), (0.0, 0.0, 20.0),
                                         (5.0, 8.0, -12.0), (-20.0, 0.0, 0.0)])
def test_ft_reads_force_and_torque_at_tcp_in_flange_frame(force_world: tuple[float, float, float]) -> None:
    model, data = _load_robot()
    f0, t0 = _ft(model, data)
    F = np.asarray(force_world)
    for _ in range(100):  # 0.2 s: the load's transient has settled, the arm has barely moved
        _push_tcp(model, data, F)
        mujoco.mj_step(model, data)
    mujoco.mj_forward(model, data)
    f, t = _ft(model, data)
    R = data.site(C.FLANGE_SITE).xmat.reshape(3, 3)
    lever = data.site(C.TCP_SITE).xpos - data.site(C.FLANGE_SITE).xpos
    # The sensors read what the flange exerts on the gripper, in the flange frame.
    f_expected = -R.T @ F
    t_expected = -R.T @ np.cross(lever, F)
    assert np.linalg.norm(f - f0 - f_expected) < 0.03 * np.linalg.norm(F)
    assert np.linalg.norm(t - t0 - t_expected) < 0.03 * np.linalg.norm(lever) * np.linalg.norm(F)


def test_ft_unloaded_reads_the_gripper_weight() -> None:
    model, data = _load_robot()
    f0, _ = _ft(model, data)
    R = data.site(C.FLANGE_SITE).xmat.reshape(3, 3)
    weight = model.body_subtreemass[model.body(C.GRIPPER_BODY).id] * model.opt.gravity
    np.testing.assert_allclose(f0, -R.T @ weight, atol=0.01)


def test_ft_updates_every_physics_step() -> None:
    model, data = _load_robot()
    readings = []
    for _ in range(100):
        load = 10.0 * math.sin(2 * math.pi * 5.0 * data.time)  # 5 Hz load
        _push_tcp(model, data, np.array([load, 0.5 * load, 0.0]))
        mujoco.mj_step(model, data)
        readings.append(np.concatenate(_ft(model, data)))
    steps = np.abs(np.diff(np.array(readings), axis=0)).max(axis=1)
    assert np.all(steps > 1e-3), f"F/T reading unchanged between steps {np.flatnonzero(steps <= 1e-3)}"


# --- 5. velocity actuation and gravity compensation ---------------------------------


@pytest.mark.parametrize("command", [(0.3, 0.3, 0.3, 0.3, 0.3, 0.3),
                                     (0.5, -0.4, 0.6, -0.8, 0.9, -1.0),
                                     (-0.9, 0.9, -0.9, 0.9, -0.9, 0.9)])
def test_commanded_joint_velocities_are_tracked(command: tuple[float, ...]) -> None:
    model, data = _load_robot()
    cmd = np.asarray(command)
    data.act[:6] = cmd  # the set points at once
    worst = 0.0
    while data.time < 0.5 - 1e-9:
        mujoco.mj_step(model, data)
        if data.time >= 0.1 - 1e-9:
            worst = max(worst, float(np.max(np.abs(data.qvel[:6] - cmd) / np.abs(cmd))))
    assert worst < 0.02


@pytest.mark.parametrize("q", [ur5e_model.HOME_QPOS, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
                               (0.3, -0.5, 0.8, -1.2, -1.5708, 0.4)])
def test_arm_holds_its_weight_with_zero_command(q: tuple[float, ...]) -> None:
    model, data = _load_robot()
    data.qpos[:6] = q
    data.ctrl[:6] = 0.0
    q0 = data.qpos[:6].copy()
    mujoco.mj_step(model, data, nstep=1000)
    assert np.abs(data.qpos[:6] - q0).max() < 1e-6


def test_external_force_deflects_the_arm() -> None:
    model, data = _load_robot()
    data.ctrl[:6] = 0.0
    q0 = data.qpos[:6].copy()
    for _ in range(50):
        _push_tcp(model, data, np.array([0.0, 0.0, -20.0]))
        mujoco.mj_step(model, data)
    assert np.abs(data.qvel[:6]).max() > 1e-3
    assert 1e-5 < np.abs(data.qpos[:6] - q0).max() < 1e-2  # slightly, not collapsing
