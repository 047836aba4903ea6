"""Tests for hit_sim.perception: detection, occlusion, fusion, Kalman filter, F/T noise."""

from __future__ import annotations

import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest

from hit_sim.config import PerceptionConfig
from hit_sim.errors import ConfigError, ModelError
from hit_sim.human.motion import Trajectory
from hit_sim.perception import (
    FORCE_NOISE_STD,
    TORQUE_NOISE_STD,
    ConstantVelocityKF,
    FTNoiseModel,
    FTSensor,
    Perception,
    SkeletonDetector,
    fuse_detections,
)
from hit_sim.perception._kernels import fuse_into
from hit_sim.perception.ft import low_pass_time_constant
from hit_sim.perception.kalman import FilterBank

# Two cameras looking at a wrist (body ``human_arm``, the body the cameras see) at (0, 0, 0.5): "top" from 1.5 m above
# (MuJoCo cameras look along -z), "side" from 2 m along +x. The forearm sticks
# out towards the side camera, so the side ray passes through it; the blocker
# box can be moved onto the side camera's line of sight.
XML = """
<mujoco>
  <worldbody>
    <camera name="top" pos="0 0 2"/>
    <camera name="side" pos="2 0 0.5" xyaxes="0 1 0 0 0 1"/>
    <body name="human_arm" mocap="true" pos="0 0 0.5">
      <geom name="human_hand" type="sphere" size="0.04" contype="0" conaffinity="0"/>
    </body>
    <body name="forearm_holder" mocap="true" pos="0 0 0.5">
      <geom name="human_forearm" type="capsule" fromto="0.05 0 0 0.3 0 0" size="0.03"
            contype="0" conaffinity="0"/>
    </body>
    <body name="blocker" mocap="true" pos="1 2 0.5">
      <geom name="blocker" type="box" size="0.1 0.1 0.1" contype="0" conaffinity="0"/>
    </body>
  </worldbody>
</mujoco>
"""
WRIST, ARM, BLOCKER = 0, 1, 2  # mocap indices

FT_XML = """
<mujoco>
  <worldbody>
    <body name="holder" pos="0 0 1">
      <site name="flange"/>
      <body name="load">
        <geom type="sphere" size="0.05" mass="1.5"/>
      </body>
    </body>
  </worldbody>
  <sensor>
    <force name="wrist_force" site="flange"/>
    <torque name="wrist_torque" site="flange"/>
  </sensor>
</mujoco>
"""


@pytest.fixture()
def scene() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = mujoco.MjModel.from_xml_string(XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def _place(model: mujoco.MjModel, data: mujoco.MjData, wrist: np.ndarray,
           blocker: tuple[float, float, float] = (1.0, 2.0, 0.5)) -> None:
    data.mocap_pos[WRIST] = wrist
    data.mocap_pos[ARM] = wrist
    data.mocap_pos[BLOCKER] = blocker
    mujoco.mj_kinematics(model, data)


def _noiseless(model: mujoco.MjModel, **kwargs: object) -> SkeletonDetector:
    return SkeletonDetector(model, np.random.default_rng(0), noise_std=(0.0, 0.0),
                            dropout=(0.0, 0.0), **kwargs)  # type: ignore[arg-type]


def test_blocker_occludes_only_the_side_view(scene) -> None:
    model, data = scene
    det = _noiseless(model)
    wrist = np.array([0.0, 0.0, 0.5])
    _place(model, data, wrist)
    out = det.detect(data)
    assert out.visible.tolist() == [True, True] and out.detected.tolist() == [True, True]
    np.testing.assert_allclose(out.positions, [wrist, wrist], atol=1e-5)
    _place(model, data, wrist, blocker=(1.0, 0.0, 0.5))  # between side camera and wrist
    out = det.detect(data)
    assert out.visible.tolist() == [True, False] and out.detected.tolist() == [True, False]
    assert np.all(np.isnan(out.positions[1])) and out.n_detected == 1
    _place(model, data, wrist, blocker=(0.0, 0.0, 1.2))  # between top camera and wrist
    assert det.detect(data).visible.tolist() == [False, True]
    _place(model, data, wrist, blocker=(-1.0, 0.0, 0.5))  # behind the wrist: no occlusion
    assert det.detect(data).visible.tolist() == [True, True]


def test_human_geoms_do_not_occlude_unless_told(scene) -> None:
    model, data = scene
    _place(model, data, np.array([0.0, 0.0, 0.5]))
    assert _noiseless(model).detect(data).visible.tolist() == [True, True]
    # Without ignoring the forearm, it blocks the side camera's ray.
    assert _noiseless(model, ignore_geoms=()).detect(data).visible.tolist() == [True, False]
    assert _noiseless(model, occlusion=False).detect(data).visible.tolist() == [True, True]


def test_field_of_view(scene) -> None:
    model, data = scene
    _place(model, data, np.array([0.0, 1.2, 0.5]))  # 1.2 m sideways: outside both frusta
    assert _noiseless(model).detect(data).visible.tolist() == [False, False]
    assert _noiseless(model, check_fov=False).detect(data).visible.tolist() == [True, True]


def test_detection_noise_is_larger_along_the_viewing_axis(scene) -> None:
    model, data = scene
    _place(model, data, np.array([0.0, 0.0, 0.5]))
    det = SkeletonDetector(model, np.random.default_rng(1), noise_std=(0.01, 0.01), dropout=(0.0, 0.0))
    errs = np.array([det.detect(data).positions - data.mocap_pos[WRIST] for _ in range(4000)])
    std_top, std_side = errs[:, 0].std(axis=0), errs[:, 1].std(axis=0)
    # top looks along z, side along x: depth std 2 cm, lateral 1 cm.
    np.testing.assert_allclose(std_top, [0.01, 0.01, 0.02], rtol=0.06)
    np.testing.assert_allclose(std_side, [0.02, 0.01, 0.01], rtol=0.06)
    cov = det.detect(data).covariances
    np.testing.assert_allclose(np.diag(cov[0]), [1e-4, 1e-4, 4e-4], rtol=1e-9)


def test_detect_agrees_with_its_numpy_twin(scene) -> None:
    """The compiled detect and detect_reference draw the same numbers and agree to the bit."""
    model, data = scene
    rng = np.random.default_rng(11)
    fast = SkeletonDetector(model, np.random.default_rng(5), dropout=(0.2, 0.3))
    ref = SkeletonDetector(model, np.random.default_rng(5), dropout=(0.2, 0.3))
    seen = set()
    for _ in range(300):
        blocker = tuple(rng.uniform([-1.2, -1.2, 0.2], [1.2, 1.2, 1.3]))
        _place(model, data, rng.uniform([-0.6, -1.4, 0.1], [0.6, 1.4, 1.0]), blocker=blocker)
        a, b = fast.detect(data), ref.detect_reference(data)
        np.testing.assert_array_equal(a.visible, b.visible)
        np.testing.assert_array_equal(a.detected, b.detected)
        np.testing.assert_array_equal(a.positions, b.positions)
        np.testing.assert_array_equal(a.covariances, b.covariances)
        seen.update(map(tuple, np.stack([a.visible, a.detected], axis=1).tolist()))
    assert seen >= {(True, True), (True, False), (False, False)}  # seen, dropped, hidden


def test_dropout_rate_and_determinism(scene) -> None:
    model, data = scene
    _place(model, data, np.array([0.0, 0.0, 0.5]))

    def run(seed: int) -> tuple[np.ndarray, np.ndarray]:
        det = SkeletonDetector(model, np.random.default_rng(seed), dropout=(0.1, 0.5))
        outs = [det.detect(data) for _ in range(3000)]
        return np.array([o.detected for o in outs]), np.array([o.positions for o in outs])

    mask, pos = run(3)
    np.testing.assert_allclose(mask.mean(axis=0), [0.9, 0.5], atol=0.03)
    mask2, pos2 = run(3)
    np.testing.assert_array_equal(mask, mask2)
    np.testing.assert_array_equal(pos, pos2)
    mask3, _ = run(4)
    assert not np.array_equal(mask, mask3)


def test_fusion_weights_each_view_by_its_information() -> None:
    # View A is sharp in x, view B sharp in y: the fusion takes x from A, y from B.
    za, zb = np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0])
    Ra, Rb = np.diag([1e-6, 1.0, 1.0]), np.diag([1.0, 1e-6, 1.0])
    z, R = fuse_detections(np.stack([za, zb]), np.stack([Ra, Rb]))
    np.testing.assert_allclose(z, [1.0, 1.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(R, np.diag([1e-6, 1e-6, 0.5]), rtol=1e-5)
    z1, R1 = fuse_detections(za[None], Ra[None])
    np.testing.assert_array_equal(z1, za)
    with pytest.raises(ValueError, match="at least one"):
        fuse_detections(np.zeros((0, 3)), np.zeros((0, 3, 3)))


def test_kalman_matches_the_textbook_equations() -> None:
    q, dt = 2.0, 1.0 / 30.0
    kf = ConstantVelocityKF(q, init_vel_std=0.5)
    rng = np.random.default_rng(0)
    F = np.block([[np.eye(3), dt * np.eye(3)], [np.zeros((3, 3)), np.eye(3)]])
    G = np.concatenate([0.5 * dt**2 * np.eye(3), dt * np.eye(3)])
    Q = q**2 * G @ G.T
    H = np.hstack([np.eye(3), np.zeros((3, 3))])
    z0, R0 = rng.normal(size=3), np.diag([1e-4, 2e-4, 3e-4])
    kf.update(z0, R0)
    x = np.concatenate([z0, np.zeros(3)])
    P = np.block([[R0, np.zeros((3, 3))], [np.zeros((3, 3)), 0.25 * np.eye(3)]])
    for _ in range(5):
        A = rng.normal(size=(3, 3)) * 0.01
        R = A @ A.T + 1e-4 * np.eye(3)
        z = rng.normal(size=3)
        kf.predict(dt)
        kf.update(z, R)
        x, P = F @ x, F @ P @ F.T + Q
        K = P @ H.T @ np.linalg.inv(H @ P @ H.T + R)
        x, P = x + K @ (z - H @ x), (np.eye(6) - K @ H) @ P
        np.testing.assert_allclose(kf.state, x, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(kf.covariance, P, rtol=1e-7, atol=1e-14)


def test_filter_bank_agrees_with_its_filters_one_by_one_to_the_bit() -> None:
    """FilterBank's stacked predict and fuse-and-update against ConstantVelocityKF's per filter
    (fuse_into, then update): the same numbers bit for bit, a skipped filter left alone."""
    rng = np.random.default_rng(3)
    n, k, skip = 2, 5, 3
    bank = FilterBank(k, 2.0)
    alone = [ConstantVelocityKF(2.0) for _ in range(k)]
    for _ in range(60):
        dt = float(rng.choice([0.0, 1 / 30, 0.05]))
        bank.predict(dt)
        for kf in alone:
            kf.predict(dt)
        truth = rng.normal(0.0, 0.5, (k, 3))
        positions = truth + rng.normal(0.0, 0.01, (n, k, 3))
        a = rng.normal(size=(n, k, 3, 3))
        covariances = 1e-4 * (np.eye(3) + 0.3 * a @ a.transpose(0, 1, 3, 2))
        detected = rng.random((n, k)) < 0.6
        z, R = bank.fuse_update(positions, covariances, detected, skip=skip)
        for j, kf in enumerate(alone):
            zj, Rj = np.full(3, np.nan), np.full((3, 3), np.nan)
            if fuse_into(positions[:, j].copy(), covariances[:, j].copy(), detected[:, j].copy(), zj, Rj) \
                    and j != skip:
                kf.update(zj, Rj)
            np.testing.assert_array_equal(z[j], zj)
            np.testing.assert_array_equal(R[j], Rj)
        for j, (f, kf) in enumerate(zip(bank.filters, alone, strict=True)):
            assert f.initialized == kf.initialized == (j != skip and bool(bank.initialized[j]))
            np.testing.assert_array_equal(f.state, kf.state)
            np.testing.assert_array_equal(f.covariance, kf.covariance)
    pos, vel, cov, valid = bank.snapshot()
    np.testing.assert_array_equal(pos, np.array([kf.position for kf in alone]))
    assert valid.sum() == k - 1
    bank.reset()
    assert not bank.initialized.any() and np.isnan(bank.p).all() and not bank.filters[0].initialized


def test_kalman_coasts_without_detections() -> None:
    kf = ConstantVelocityKF(1.0)
    kf.predict(0.1)  # before the first measurement: nothing to do
    assert not kf.initialized and np.all(np.isnan(kf.position))
    R = 1e-6 * np.eye(3)
    for k in range(30):  # a point moving at 0.3 m/s along x
        kf.predict(0.05)
        kf.update([0.3 * 0.05 * k, 0.0, 0.0], R)
    np.testing.assert_allclose(kf.velocity, [0.3, 0.0, 0.0], atol=1e-3)
    p, var = kf.position, kf.position_covariance[0, 0]
    kf.predict(0.2)
    np.testing.assert_allclose(kf.position, p + 0.2 * kf.velocity, atol=1e-12)
    assert kf.position_covariance[0, 0] > var
    with pytest.raises(ValueError, match="dt must be"):
        kf.predict(-0.1)
    with pytest.raises(ValueError, match="accel_std"):
        ConstantVelocityKF(0.0)


def _synthetic_trial(model, data, seed: int, cfg: PerceptionConfig | None = None):
    """A min-jerk wrist path watched by Perception at 30 Hz; returns (truth, filtered, raw views, fused)."""
    perception = Perception(model, cfg or PerceptionConfig(), np.random.default_rng(seed))
    rng = np.random.default_rng(100)
    tr = Trajectory([0.0, 0.0, 0.5])
    for _ in range(10):
        tr.reach(rng.uniform([-0.3, -0.3, 0.4], [0.3, 0.3, 0.6]), float(rng.uniform(0.6, 1.2)))
        tr.hold(float(rng.uniform(0.2, 1.0)))
    truth, filt, views, fused = [], [], [], []
    for t in np.arange(0.0, tr.end_time, 1.0 / 30.0):
        wrist = tr.position(float(t))
        _place(model, data, wrist)
        est = perception.observe(data, float(t))
        truth.append(wrist)
        filt.append(est.position)
        views.append(est.detections.positions)
        fused.append(est.measurement)
    return np.array(truth), np.array(filt), np.array(views), np.array(fused)


def test_filtered_track_beats_raw_detections(scene) -> None:
    model, data = scene
    truth, filt, views, fused = _synthetic_trial(model, data, seed=0)
    skip = 5
    rms = lambda e: float(np.sqrt(np.nanmean(np.sum(e**2, axis=-1))))  # noqa: E731
    err_filt = rms(filt[skip:] - truth[skip:])
    err_fused = rms(fused[skip:] - truth[skip:])
    err_views = [rms(views[skip:, k] - truth[skip:]) for k in range(2)]
    assert err_filt < 0.8 * err_fused < 0.8 * min(err_views)
    assert np.all(np.isfinite(filt))


def test_perception_is_deterministic(scene) -> None:
    model, data = scene
    a = _synthetic_trial(model, data, seed=5)
    b = _synthetic_trial(model, data, seed=5)
    c = _synthetic_trial(model, data, seed=6)
    np.testing.assert_array_equal(a[1], b[1])
    assert not np.allclose(a[1], c[1])


def test_perception_coasts_through_occlusion_and_reports_counts(scene) -> None:
    model, data = scene
    cfg = replace(PerceptionConfig(), dropout_top=0.0, dropout_side=0.0)
    perception = Perception(model, cfg, np.random.default_rng(0))
    assert perception.ft is None and perception.period == pytest.approx(1.0 / 30.0)
    _place(model, data, np.array([0.0, 0.0, 0.5]))
    est = perception.observe(data, 0.0)
    assert est.valid and est.n_views_detected == 2 and est.n_views_visible == 2
    _place(model, data, np.array([0.0, 0.0, 0.5]), blocker=(1.0, 0.0, 0.5))
    est = perception.observe(data, 1.0 / 30.0)
    assert est.n_views_visible == 1 and est.n_views_detected == 1
    with pytest.raises(ValueError, match="must not decrease"):
        perception.observe(data, 0.0)
    with pytest.raises(ModelError, match="no sensors"):
        perception.read_ft(data)
    perception.reset()
    assert not perception.kf.initialized


def test_missing_camera_lists_available_cameras(scene) -> None:
    model, _ = scene
    with pytest.raises(ModelError, match=r"camera 'front' does not exist in the model; available cameras: \['top', 'side'\]"):
        SkeletonDetector(model, np.random.default_rng(0), cameras=("top", "front"))
    with pytest.raises(ValueError, match="dropout of camera 'side' must be in"):
        SkeletonDetector(model, np.random.default_rng(0), dropout=(0.0, 1.5))


def test_ft_noise_matches_the_datasheet() -> None:
    assert FORCE_NOISE_STD == pytest.approx(3.5 / 2) and TORQUE_NOISE_STD == pytest.approx(0.2 / 2)
    noise = FTNoiseModel(np.random.default_rng(0))
    samples = np.array([noise.apply([0.0, 5.0, -10.0, 0.0, 1.0, -2.0]) for _ in range(20000)])
    f, tau = samples[:, :3], samples[:, 3:]
    np.testing.assert_allclose(f.std(axis=0), FORCE_NOISE_STD, rtol=0.03)
    np.testing.assert_allclose(tau.std(axis=0), TORQUE_NOISE_STD, rtol=0.03)
    np.testing.assert_allclose(f.mean(axis=0), [0.0, 5.0, -10.0], atol=0.05)
    # Saturation at the range: 50 N, 10 N m.
    saturated = FTNoiseModel(np.random.default_rng(0), noise=False).apply([80.0, -60.0, 3.0, 0.0, 20.0, -11.0])
    assert saturated == [50.0, -50.0, 3.0, 0.0, 10.0, -10.0]
    a = FTNoiseModel(np.random.default_rng(7)).apply([0.0] * 6)
    b = FTNoiseModel(np.random.default_rng(7)).apply([0.0] * 6)
    assert a == b


def test_ft_sensor_reads_the_model_and_low_passes() -> None:
    model = mujoco.MjModel.from_xml_string(FT_XML)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    exact = FTSensor(model, np.random.default_rng(0), noise=False).read(data)
    assert abs(exact.force[2]) == pytest.approx(1.5 * 9.81, rel=1e-6)
    sensor = FTSensor(model, np.random.default_rng(0))
    readings = []
    for _ in range(5000):  # a read every 2 ms of simulated time
        data.time += 0.002
        readings.append(sensor.read(data))
    raw = np.array([r.force for r in readings])[500:]
    low = np.array([r.force_filtered for r in readings])[500:]
    np.testing.assert_allclose(low.mean(axis=0), exact.force, atol=0.1)
    assert np.all(low.std(axis=0) < 0.3 * raw.std(axis=0))
    # The first sample starts the filter; one 2 ms later moves it by the exact gain toward the input.
    step = FTSensor(model, np.random.default_rng(0), noise=False)
    first = step.read(data).force_filtered.copy()
    data.sensordata[:] = 0.0
    data.time += 0.002
    second = step.read(data).force_filtered
    gain = math.exp(-0.002 / low_pass_time_constant(10.0))
    np.testing.assert_allclose(second, gain * first, rtol=1e-12)  # (the 2 ms as a difference of times)
    with pytest.raises(ModelError, match="sensor 'nope' does not exist"):
        FTSensor(model, np.random.default_rng(0), force_sensor="nope")


def test_inv3_matches_numpy_on_covariances() -> None:
    from hit_sim.perception._kernels import inv3_into

    rng = np.random.default_rng(7)
    a = rng.normal(size=(50, 3, 3))
    cov = a @ a.transpose(0, 2, 1) + 1e-4 * np.eye(3)
    out = np.empty((3, 3))
    for c in cov:
        inv3_into(c, out)
        np.testing.assert_allclose(out, np.linalg.inv(c), rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(out @ c, np.eye(3), atol=1e-9)


def test_fusion_checks_shapes_and_survives_a_singular_view() -> None:
    with pytest.raises(ValueError, match=r"positions \(n, 3\) and covariances \(n, 3, 3\), got \(2, 3\) and \(1, 3, 3\)"):
        fuse_detections(np.zeros((2, 3)), np.eye(3)[None])
    with pytest.raises(ValueError, match=r"^fuse_detections needs at least one detection, got positions of shape \(0, 3\)$"):
        fuse_detections(np.zeros((0, 3)), np.zeros((0, 3, 3)))
    # A singular covariance gives numpy's inf/NaN, not an exception.
    z, R = fuse_detections(np.zeros((2, 3)), np.zeros((2, 3, 3)))
    assert not np.isfinite(R).all()


def test_a_bad_cutoff_is_a_config_error() -> None:
    with pytest.raises(ConfigError, match=r"^cutoff_hz must be a positive finite frequency \[Hz\], got 0.0$"):
        low_pass_time_constant(0.0)
