"""Tests for the whole person (docs/models.md, "The person"): posture, collisions, contact sensors, keypoints."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from hit_sim import constants as C
from hit_sim.cell.scene import build_model
from hit_sim.config import PerceptionConfig, Scenario
from hit_sim.human import anthropometry as A
from hit_sim.human.body import HumanBody
from hit_sim.human.posture import Skeleton, elbow_ik, mat_to_quat, swivel_direction
from hit_sim.perception import Perception, SkeletonDetector
from hit_sim.world import CellIndex

SHOULDER = np.array([0.0, 1.0, 1.30])
# Wrists over the four regions, the prep area and at rest (the scene's default layout) [m].
WRISTS = np.array([[-0.24, 0.53, 0.83], [-0.08, 0.5, 0.83], [0.08, 0.5, 0.83], [0.24, 0.53, 0.83],
                   [0.0, 0.8, 0.86], [0.0, 0.84, 1.0]])


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return build_model()


def _home(model: mujoco.MjModel, wrist: np.ndarray | None = None) -> tuple[mujoco.MjData, HumanBody]:
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    body = HumanBody(model)
    if wrist is not None:
        body.set_wrist(data, wrist)
        body.place_arm(data)
    mujoco.mj_forward(model, data)
    return data, body


def test_elbow_ik_keeps_the_segment_lengths_and_hangs_below_the_line() -> None:
    rng = np.random.default_rng(0)
    l1, l2 = A.UPPER_ARM_LENGTH, A.FOREARM_LENGTH
    for _ in range(200):
        wrist = SHOULDER + rng.uniform([-0.4, -0.5, -0.5], [0.2, 0.0, 0.1])
        d = np.linalg.norm(wrist - SHOULDER)
        if not abs(l1 - l2) + 0.01 < d < l1 + l2 - 0.01:
            continue
        elbow, normal = elbow_ik(SHOULDER, wrist, l1, l2, swivel_direction(-1.0))
        assert np.linalg.norm(elbow - SHOULDER) == pytest.approx(l1, abs=1e-9)
        assert np.linalg.norm(wrist - elbow) == pytest.approx(l2, abs=1e-9)  # the wrist reached
        u = (wrist - SHOULDER) / d
        off_line = (elbow - SHOULDER) - ((elbow - SHOULDER) @ u) * u
        if np.hypot(u[0], u[1]) > 0.5:  # a line within 60 degrees of horizontal (a steeper one has no "below")
            assert off_line[2] < 0.0  # below the shoulder-wrist line
        assert abs(normal @ u) < 1e-9 and abs(normal @ (elbow - SHOULDER)) < 1e-9
    # Out of reach: the arm straight toward the wrist.
    far = SHOULDER + np.array([0.0, -1.0, 0.0])
    elbow, _ = elbow_ik(SHOULDER, far, l1, l2, swivel_direction(-1.0))
    np.testing.assert_allclose(elbow, SHOULDER + [0.0, -l1, 0.0], atol=1e-9)


def test_posture_reaches_every_work_wrist_and_its_float_form_agrees() -> None:
    sk = Skeleton(SHOULDER)
    reach = A.UPPER_ARM_LENGTH + A.FOREARM_LENGTH
    for wrist in WRISTS:
        pose = sk.pose(wrist)
        assert A.REST_LEAN <= pose.lean <= A.MAX_LEAN
        assert np.linalg.norm(wrist - pose.right_shoulder) <= A.REACH_SHARE * reach + 1e-9
        assert np.linalg.norm(pose.right_elbow - pose.right_shoulder) == pytest.approx(A.UPPER_ARM_LENGTH)
        assert np.linalg.norm(wrist - pose.right_elbow) == pytest.approx(A.FOREARM_LENGTH)
        # The forearm's +x points from the elbow to the wrist; its target sits at the wrist.
        (p_f, R_f), _, _ = pose.segments
        np.testing.assert_allclose(p_f, wrist)
        np.testing.assert_allclose(R_f[:, 0], (wrist - pose.right_elbow) / A.FOREARM_LENGTH, atol=1e-12)
        for (p, R), (p_fast, q_fast) in zip(pose.segments, sk.targets(wrist), strict=True):
            np.testing.assert_allclose(p_fast, p, atol=1e-12)
            q = mat_to_quat(R)
            assert min(np.abs(q - q_fast).max(), np.abs(q + q_fast).max()) < 1e-9
    assert sk.pose(WRISTS[-1]).lean == pytest.approx(A.REST_LEAN)  # at rest: no lean
    assert sk.pose(WRISTS[0]).lean > A.REST_LEAN + 0.2  # the far region: the trunk leans in


def test_every_person_geom_collides_with_the_robot_and_the_table_but_not_with_the_person(model) -> None:
    idx = CellIndex.from_model(model)
    assert sorted(idx.human_geoms.tolist()) == sorted(model.geom(g).id for g in C.HUMAN_GEOMS)
    # Every colliding geom of the person's bodies is in HUMAN_GEOMS (separation is over all of them).
    bodies = {model.body(b).id for b in C.HUMAN_BODIES}
    assert {g for g in range(model.ngeom) if model.geom_bodyid[g] in bodies and model.geom_contype[g]} \
        == set(idx.human_geoms.tolist())
    ct, ca = model.geom_contype, model.geom_conaffinity

    def pair(a: int, b: int) -> bool:
        return bool((ct[a] & ca[b]) or (ct[b] & ca[a]))

    table = model.geom(C.TABLE_TOP_GEOM).id
    for g in idx.human_geoms:
        assert all(pair(g, r) for r in idx.robot_geoms), model.geom(g).name
        assert pair(g, table), model.geom(g).name
        assert not any(pair(g, h) for h in idx.human_geoms)
    assert len(C.HUMAN_CONTACT_SENSORS) == len(C.HUMAN_GEOMS) == len(C.HUMAN_CONTACT_LIMITS)
    assert idx.human_force_adr.shape == (len(C.HUMAN_GEOMS), 3)


@pytest.mark.parametrize("geom", C.HUMAN_GEOMS)
def test_each_region_has_its_own_contact_sensor(model, geom: str) -> None:
    """A person body placed so that one geom overlaps the gripper: that region's sensor reads the
    robot's contact force, and no other region's geoms are near."""
    data, _ = _home(model)
    idx = CellIndex.from_model(model)
    g = model.geom(geom).id
    b = int(model.geom_bodyid[g])
    qa = int(model.jnt_qposadr[model.body_jntadr[b]])
    target = data.xpos[model.body(C.GRIPPER_BODY).id] + np.array([0.0, 0.0, 0.02])
    # Shift the body (its initial condition) so the geom's centre sits at the target.
    data.qpos[qa:qa + 3] += target - data.geom_xpos[g]
    mujoco.mj_forward(model, data)
    forces = np.linalg.norm(data.sensordata[idx.human_force_adr], axis=1)
    k = C.HUMAN_GEOMS.index(geom)
    assert forces[k] > 0.0
    touching = {int(gg) for c in data.contact[:data.ncon] for gg in c.geom if idx.is_human[gg]
                and (idx.is_robot[c.geom[0]] or idx.is_robot[c.geom[1]])}
    for j, other in enumerate(C.HUMAN_GEOMS):
        if model.geom(other).id not in touching:
            assert forces[j] == 0.0


def test_the_table_and_the_robot_hold_the_person_off_physically(model) -> None:
    """The right wrist's target 3 cm under the table top: the hand stops on the table; the trunk's
    target lowered into the gripper: the robot's contact stops it with under 10 mm of penetration."""
    data, body = _home(model, WRISTS[1])
    table_z = 0.75
    below = WRISTS[1].copy()
    below[2] = table_z - 0.03
    body.set_wrist(data, below)
    hand = model.geom("human_hand").id
    for _ in range(300):
        mujoco.mj_step(model, data)
    table = model.geom(C.TABLE_TOP_GEOM).id
    assert any(hand in c.geom and table in c.geom for c in data.contact[:data.ncon])
    assert min(c.dist for c in data.contact[:data.ncon] if hand in c.geom) > -0.01
    # The upper arm pushed into the robot: its target moved 10 cm through the gripper.
    idx = CellIndex.from_model(model)
    upper = model.body(C.HUMAN_UPPER_ARM_BODY).id
    mocap = int(model.body_mocapid[model.body(C.HUMAN_UPPER_ARM_TARGET).id])
    grip = data.xpos[model.body(C.GRIPPER_BODY).id].copy()
    qa = int(model.jnt_qposadr[model.body_jntadr[upper]])
    start = grip + np.array([0.0, 0.25, 0.0])
    data.qpos[qa:qa + 3] = data.mocap_pos[mocap] = start
    data.qvel[:] = 0.0
    worst = 0.0
    for i in range(300):
        data.mocap_pos[mocap] = start + min(i / 100, 1.0) * np.array([0.0, -0.3, 0.0])
        mujoco.mj_step(model, data)
        for c in data.contact[:data.ncon]:
            if idx.is_human[c.geom[0]] ^ idx.is_human[c.geom[1]] and (idx.is_robot[c.geom[0]] or idx.is_robot[c.geom[1]]):
                worst = max(worst, -c.dist)
    assert worst > 0.0  # it touched the robot
    assert worst < 0.01


def _scenario(**kw: object) -> Scenario:
    return Scenario(system="hit", seed=3, time_limit=6.0, **kw)  # type: ignore[arg-type]


def test_no_person_body_moves_more_than_5_mm_per_step(monkeypatch: pytest.MonkeyPatch) -> None:
    from hit_sim.trial import run_trial

    step = mujoco.mj_step
    state: dict[str, object] = {}
    worst = [0.0]

    def stepped(m: mujoco.MjModel, d: mujoco.MjData, nstep: int = 1) -> None:
        if "geoms" not in state:
            state["geoms"] = np.array([m.geom(g).id for g in C.HUMAN_GEOMS])
        geoms = state["geoms"]
        for _ in range(nstep):
            before = d.geom_xpos[geoms].copy(), d.geom_xmat[geoms].copy()
            step(m, d)
            mujoco.mj_kinematics(m, d)
            move = np.linalg.norm(d.geom_xpos[geoms] - before[0], axis=1)
            # A point at the geom's bounding radius moves at most this much more by the rotation
            # (the angle of the step's relative rotation, from its trace, times the radius).
            R0 = before[1].reshape(-1, 3, 3)
            R1 = d.geom_xmat[geoms].reshape(-1, 3, 3)
            cos = (np.einsum("nij,nij->n", R1, R0) - 1.0) / 2.0
            angle = np.arccos(np.clip(cos, -1.0, 1.0))
            worst[0] = max(worst[0], float((move + angle * m.geom_rbound[geoms]).max()))

    monkeypatch.setattr(mujoco, "mj_step", stepped)
    run_trial(_scenario())
    assert 0.0 < worst[0] < 0.005


def test_a_keypoint_behind_the_head_is_not_seen_from_above(model) -> None:
    data, _ = _home(model, WRISTS[0])
    det = SkeletonDetector(model, np.random.default_rng(0), noise_std=(0.0, 0.0), dropout=(0.0, 0.0))
    blind = SkeletonDetector(model, np.random.default_rng(0), noise_std=(0.0, 0.0), dropout=(0.0, 0.0),
                             keypoint_own_geoms=[C.HUMAN_GEOMS] * len(C.HUMAN_KEYPOINTS))
    neck = C.HUMAN_KEYPOINTS.index("neck")
    top, side = 0, 1
    seen = det.detect_keypoints(data, det.detect(data))
    without_self = blind.detect_keypoints(data, blind.detect(data))
    assert without_self.visible[top, neck] and not seen.visible[top, neck]  # the head hides it from above
    assert np.isnan(seen.positions[top, neck]).all()
    assert seen.visible[side, neck]  # the side camera sees it
    np.testing.assert_allclose(seen.positions[side, neck], data.site(C.HUMAN_KEYPOINT_SITES[neck]).xpos, atol=1e-9)


def test_detect_keypoints_agrees_with_its_numpy_twin_to_the_bit(model) -> None:
    """The compiled detect_keypoints and detect_keypoints_reference draw the same numbers and agree
    bit for bit, over poses where keypoints are seen, dropped and hidden (and with a site missing)."""
    rng = np.random.default_rng(4)
    sites = list(C.HUMAN_KEYPOINT_SITES)
    sites[0] = "no_such_site"
    for keypoint_sites in (C.HUMAN_KEYPOINT_SITES, tuple(sites)):
        fast, ref = (SkeletonDetector(model, np.random.default_rng(8), dropout=(0.2, 0.3),
                                      keypoint_sites=keypoint_sites) for _ in range(2))
        seen = set()
        for i in range(40):
            data, _ = _home(model, WRISTS[i % len(WRISTS)] + rng.uniform(-0.08, 0.08, 3))
            a = fast.detect_keypoints(data, fast.detect(data))
            b = ref.detect_keypoints_reference(data, ref.detect_reference(data))
            for field in ("positions", "covariances", "visible", "detected"):
                np.testing.assert_array_equal(getattr(a, field), getattr(b, field))
            seen.update(zip(a.visible.ravel().tolist(), a.detected.ravel().tolist(), strict=True))
        assert seen == {(True, True), (True, False), (False, False)}  # seen, dropped, hidden


def test_keypoint_tracks_are_deterministic_and_keep_the_wrist(model) -> None:
    data, body = _home(model, WRISTS[2])
    cfg = PerceptionConfig()

    def run(seed: int) -> list[np.ndarray]:
        p = Perception(model, cfg, np.random.default_rng(seed))
        out = []
        for i in range(15):
            body.set_wrist(data, WRISTS[2] + [0.0, 0.003 * i, 0.0])
            mujoco.mj_step(model, data, nstep=16)
            est = p.observe(data, i / 30)
            kp = est.keypoints
            assert kp is not None and kp.positions.shape == (8, 3) and kp.position_covs.shape == (8, 3, 3)
            assert kp.measurements.shape == (8, 3) and kp.detections.positions.shape == (2, 8, 3)
            w = C.RIGHT_WRIST_KEYPOINT
            np.testing.assert_array_equal(kp.positions[w], est.position)
            np.testing.assert_array_equal(kp.detections.positions[:, w], est.detections.positions)
            out.append(np.concatenate([kp.measurements.ravel(), kp.positions.ravel()]))
        assert kp.valid.sum() >= 4  # most keypoints tracked
        return out

    start = data.qpos.copy(), data.qvel.copy()
    a = run(7)
    data.qpos[:], data.qvel[:] = start
    b = run(7)
    np.testing.assert_array_equal(np.array(a), np.array(b))
