"""Tests for hit_sim.cell.scene: the composed work cell's contracts, stability, reachability and XML export."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from hit_sim import constants as C
from hit_sim.cell import scene
from hit_sim.config import SceneConfig
from hit_sim.errors import ModelError
from hit_sim.robot.controller import ArmController

HUMAN_REACH = 0.85  # [m] shoulder to hand, adult arm (chosen bound for the layout)
REACH_CASES = C.REGION_SITES + (C.PREP_SITE,)


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return scene.build_model()


def _home(model: mujoco.MjModel) -> mujoco.MjData:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    mujoco.mj_forward(model, data)
    return data


def test_contract_names_and_timestep(model: mujoco.MjModel) -> None:
    assert model.opt.timestep == pytest.approx(0.002)
    for cam in C.CAMERAS:
        model.camera(cam)
    assert {C.TOP_CAMERA, C.SIDE_CAMERA} == {"top", "side"}
    assert model.body(C.HUMAN_WRIST_BODY).mocapid[0] >= 0
    for site in C.REGION_SITES + (C.PREP_SITE,):
        model.site(site)
    assert C.REGION_SITES == ("region_1", "region_2", "region_3", "region_4")
    for body in C.MALE_BODIES + C.FEMALE_BODIES:
        model.body(body)
    assert C.MALE_BODIES == ("male_1", "male_2", "male_3", "male_4")
    assert C.FEMALE_BODIES == ("female_1", "female_2", "female_3", "female_4")
    # Male parts are free bodies; female parts are fixed to the world.
    for i in range(C.NUM_PARTS):
        male = model.body(C.MALE_BODIES[i])
        assert model.jnt_type[male.jntadr[0]] == mujoco.mjtJoint.mjJNT_FREE
        assert model.body(C.FEMALE_BODIES[i]).jntnum[0] == 0
    # The robot's contract elements survive composition.
    for j in C.ARM_JOINTS + C.FINGER_JOINTS:
        model.joint(j)
    for s in (C.FLANGE_SITE, C.TCP_SITE):
        model.site(s)
    model.sensor(C.WRIST_FORCE_SENSOR)
    model.sensor(C.WRIST_TORQUE_SENSOR)
    model.key(C.HOME_KEY)


def test_layout_follows_the_config(model: mujoco.MjModel) -> None:
    cfg = SceneConfig()
    data = _home(model)
    for site, (x, y) in zip(C.REGION_SITES, cfg.region_centers, strict=True):
        np.testing.assert_allclose(data.site(site).xpos[:2], [x, y], atol=1e-9)
        assert data.site(site).xpos[2] == pytest.approx(cfg.table_height, abs=1e-3)
    for female, (x, y) in zip(C.FEMALE_BODIES, cfg.region_centers, strict=True):
        np.testing.assert_allclose(data.body(female).xpos, [x, y, cfg.table_height], atol=1e-9)
    np.testing.assert_allclose(data.site(C.PREP_SITE).xpos[:2], cfg.prep_center, atol=1e-9)
    np.testing.assert_allclose(data.body(C.ROBOT_BASE_BODY).xpos, [0.0, 0.0, cfg.table_height], atol=1e-12)

    moved = dataclasses.replace(cfg, table_height=0.8,
                                region_centers=((-0.2, 0.5), (-0.1, 0.5), (0.1, 0.5), (0.2, 0.5)))
    other = scene.build_model(moved)
    d2 = _home(other)
    np.testing.assert_allclose(d2.site(C.REGION_SITES[0]).xpos[:2], [-0.2, 0.5], atol=1e-9)
    assert d2.body(C.ROBOT_BASE_BODY).xpos[2] == pytest.approx(0.8)


def test_wrong_number_of_regions_is_a_model_error() -> None:
    cfg = dataclasses.replace(SceneConfig(), region_centers=((0.0, 0.45), (0.1, 0.45)))
    with pytest.raises(ModelError, match="must list 4 regions, got 2"):
        scene.build_model(cfg)


def test_scene_steps_2s_under_random_velocities_without_warnings(model: mujoco.MjModel) -> None:
    data = _home(model)
    rng = np.random.default_rng(11)
    arm = np.array([model.actuator(a).id for a in C.ARM_ACTUATORS])
    for _ in range(20):
        data.ctrl[arm] = rng.uniform(-0.2, 0.2, size=6)
        mujoco.mj_step(model, data, nstep=50)
        assert np.all(np.isfinite(data.qpos)) and np.all(np.isfinite(data.qvel))
    assert data.time == pytest.approx(2.0)
    assert [w.number for w in data.warning] == [0] * len(data.warning)


def test_male_parts_rest_still_in_the_prep_area(model: mujoco.MjModel) -> None:
    data = _home(model)
    mujoco.mj_step(model, data, nstep=200)  # 0.4 s: the parts settle from their 0.5 mm drop
    ids = [model.body(b).id for b in C.MALE_BODIES]
    rest = data.xpos[ids].copy()
    worst = 0.0
    for _ in range(100):
        mujoco.mj_step(model, data, nstep=10)  # 2 s in all
        worst = max(worst, float(np.abs(data.xpos[ids] - rest).max()))
    assert worst < 0.0005
    prep = data.site(C.PREP_SITE)
    half = model.site_size[prep.id][:2]
    for pos in data.xpos[ids]:
        assert np.all(np.abs(pos[:2] - prep.xpos[:2]) < half)
        assert pos[2] == pytest.approx(SceneConfig().table_height, abs=5e-4)
    assert [w.number for w in data.warning] == [0] * len(data.warning)


@pytest.mark.parametrize("site", REACH_CASES)
def test_every_region_is_within_human_reach(model: mujoco.MjModel, site: str) -> None:
    data = _home(model)
    shoulder = np.asarray(SceneConfig().human_shoulder)
    assert np.linalg.norm(data.site(site).xpos - shoulder) < HUMAN_REACH


@pytest.mark.parametrize("site", C.REGION_SITES + (C.PREP_SITE,))
def test_every_region_is_reachable_by_the_tcp(model: mujoco.MjModel, site: str) -> None:
    # Kinematic IK (no physics): integrate the controller's joint velocities to a
    # pushing pose 3 cm above the site, tool down.
    data = _home(model)
    base = data.body(C.ROBOT_BASE_BODY).xpos.copy()
    target = data.site(site).xpos + np.array([0.0, 0.0, 0.03])
    ctl = ArmController(base, speed_scale=1.0)
    q = ctl.home_q.copy()
    for _ in range(120):
        q = q + ctl.velocities_to_pose(q, target) * ctl.dt
    pos, rot = ctl.tcp_pose(q)
    assert np.linalg.norm(pos - target) < 0.002
    assert rot[:, 2] @ np.array([0.0, 0.0, -1.0]) > math.cos(math.radians(1.0))
    for j, (lo, hi) in zip(q, C.UR5E_JOINT_RANGE, strict=True):
        assert lo <= j <= hi


def test_write_xml_loads_with_the_same_counts(model: mujoco.MjModel, tmp_path: Path) -> None:
    path = scene.write_xml(tmp_path / "cell")
    assert path == tmp_path / "cell" / "workcell.xml"
    loaded = mujoco.MjModel.from_xml_path(str(path))
    for field in ("nbody", "ngeom", "njnt", "nsensor", "ncam", "nsite", "nu", "neq", "nmesh", "nkey"):
        assert getattr(loaded, field) == getattr(model, field), field
    assert loaded.opt.timestep == pytest.approx(model.opt.timestep)
    # MjSpec.to_xml prints the male parts' density to ~7 digits: masses agree to 1e-5.
    np.testing.assert_allclose(loaded.body_mass, model.body_mass, rtol=1e-5)
    # Meshes were copied beside the XML, so the folder stands on its own.
    assert 'meshdir="assets' in path.read_text()
    assert (tmp_path / "cell" / "assets" / "hande.obj").is_file()
    assert (tmp_path / "cell" / "assets" / "male.obj").is_file()
    data = mujoco.MjData(loaded)
    mujoco.mj_resetDataKeyframe(loaded, data, loaded.key(C.HOME_KEY).id)
    mujoco.mj_step(loaded, data, nstep=50)
    assert [w.number for w in data.warning] == [0] * len(data.warning)
