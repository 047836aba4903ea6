"""hit_sim.cell.coupling: the hand-gripper spring-damper, its float path against its numpy twin."""

from __future__ import annotations

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.cell.coupling import HandCoupling
from hit_sim.cell.scene import build_model


def test_apply_agrees_with_its_numpy_twin_and_respects_the_limit() -> None:
    model = build_model()
    data = mujoco.MjData(model)
    rng = np.random.default_rng(0)
    coupling = HandCoupling(model, stiffness=400.0, damping=8.0, force_limit=25.0)
    coupling.engage(data)
    arm_q = int(model.jnt_qposadr[model.joint(C.HUMAN_ARM_JOINT).id])  # the dynamic arm's position
    key = model.key(C.HOME_KEY).id
    saturated = 0
    for _ in range(200):
        mujoco.mj_resetDataKeyframe(model, data, key)
        data.qpos[:6] += rng.normal(0.0, 0.4, 6)
        data.qvel[:6] = rng.normal(0.0, 0.2, 6)
        mujoco.mj_forward(model, data)
        palm_to_wrist = data.qpos[arm_q:arm_q + 3] - data.site_xpos[coupling.palm_site]
        stretch = rng.normal(0.0, rng.choice([0.005, 0.1]), 3)  # palm from the handle [m]
        data.qpos[arm_q:arm_q + 3] = data.site_xpos[coupling.grasp_site] + palm_to_wrist + stretch
        mujoco.mj_forward(model, data)
        force = coupling.apply(data).copy()
        ref_force, ref_torque = coupling.wrench_reference(data)
        np.testing.assert_allclose(force, ref_force, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(data.xfrc_applied[coupling.body, :3], ref_force, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(data.xfrc_applied[coupling.body, 3:], ref_torque, rtol=1e-12, atol=1e-12)
        assert np.linalg.norm(force) <= coupling.force_limit * (1.0 + 1e-12)
        saturated += np.linalg.norm(force) > 0.999 * coupling.force_limit
    assert 0 < saturated < 200  # both branches ran
    coupling.disengage(data)
    assert not data.xfrc_applied[coupling.body].any()
    assert not coupling.apply(data).any()
