"""The simulated human on its own, beside a robot that holds still, and the perception watching it."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import mujoco
import numpy as np
import pytest

from hit_sim import constants as C
from hit_sim.config import PerceptionConfig
from hit_sim.human.agent import COEXISTENCE, PREP, HumanAgent, RobotView
from hit_sim.human.body import HumanBody
from hit_sim.human.subjects import draw_task_sequence, get_subject, sample_trial_subject
from hit_sim.insertion import InsertionModel, PartState
from hit_sim.perception import Perception
from hit_sim.scene import build_model

DT_TICK = 1.0 / C.TRACKING_HZ


@dataclass
class Episode:
    agent: HumanAgent
    insertion: InsertionModel
    data: mujoco.MjData
    t: np.ndarray  # (n,) ticks
    wrist: np.ndarray  # (n, 3) true wrist at each tick
    wrist_steps: np.ndarray  # (m, 3) wrist at every physics step
    low: np.ndarray
    high: np.ndarray
    tracked: np.ndarray  # (n, 3) Kalman-filtered wrist
    raw: np.ndarray  # (n, 3) fused raw detections (NaN without one)


@cache
def episode(seed: int, duration: float = 40.0, subject: str = "s1") -> Episode:
    """The human works alone for ``duration`` seconds; the robot holds its home pose."""
    model = build_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    mujoco.mj_forward(model, data)
    rng = np.random.default_rng(seed)
    insertion = InsertionModel(model)
    profile = sample_trial_subject(get_subject(subject), 0.1, rng)
    agent = HumanAgent(model, insertion, profile, draw_task_sequence(rng), rng, guidance="none")
    agent.reset(data)
    perception = Perception(model, PerceptionConfig(), np.random.default_rng(seed + 1000))
    tcp = data.site(C.TCP_SITE).xpos.copy()
    view = RobotView(tcp=tcp, grasp=data.site(C.GRASP_SITE).xpos.copy(), busy=False)
    rows: dict[str, list] = {k: [] for k in ("t", "wrist", "low", "high", "tracked", "raw")}
    steps = []
    n_sub = round(DT_TICK / model.opt.timestep)
    for k in range(int(duration * C.TRACKING_HZ)):
        t = k * DT_TICK
        agent.tick(t, data, view)
        for j in range(n_sub):
            agent.apply(data, t + j * model.opt.timestep)
            mujoco.mj_step(model, data)
            insertion.step(data)
            steps.append(data.mocap_pos[agent.mocap].copy())
        est = perception.observe(data, data.time)
        rows["t"].append(t)
        rows["wrist"].append(data.xpos[agent.hand_body].copy())
        rows["low"].append(agent.gt_low)
        rows["high"].append(agent.gt_high)
        rows["tracked"].append(est.position.copy())
        rows["raw"].append(est.measurement.copy())
    return Episode(agent, insertion, data, *(np.asarray(rows[k]) for k in ("t", "wrist")), np.asarray(steps),
                   *(np.asarray(rows[k]) for k in ("low", "high", "tracked", "raw")))


def test_same_seed_same_human_different_seed_differs() -> None:
    a, b, c = episode(0, 12.0), episode(0, 12.0), episode(1, 12.0)
    np.testing.assert_array_equal(a.wrist_steps, b.wrist_steps)
    np.testing.assert_array_equal(a.low, b.low)
    assert a.agent.sequence == b.agent.sequence
    first_pick = [next(e.t for e in ep.agent.events if e.kind == "pick") for ep in (a, c)]
    assert a.agent.sequence != c.agent.sequence or first_pick[0] != first_pick[1]
    assert not np.array_equal(a.wrist_steps, c.wrist_steps)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_sequence_is_a_permutation_and_every_part_lands_within_its_drawn_error(seed: int) -> None:
    ep = episode(seed)
    assert sorted(ep.agent.sequence) == [1, 2, 3, 4]
    placed = [e for e in ep.agent.events if e.kind == "place"]
    assert [e.part + 1 for e in placed] == list(ep.agent.sequence)  # in the hidden order
    # The robot never comes, so the human may re-align a part: the last placement counts.
    last = {e.part: e for e in ep.agent.events if e.kind in ("place", "realign")}
    resting = [e for e in last.values() if ep.insertion.state[e.part] == PartState.PLACED]
    assert len(resting) >= 3  # (one may be in the hand again, being re-aligned)
    for e in resting:
        offset = ep.insertion.male_pos(ep.data, e.part)[:2] - ep.insertion.aligned_pose(ep.data, e.part)[:2]
        # The part rests where the human let go of it: the drawn error, to the guide weld's 0.2 mm
        # (insertion.GUIDE_REACHED) and what the 0.5 mm drop onto the seal adds.
        np.testing.assert_allclose(offset, e.error, atol=5e-4)
        assert ep.insertion.misalignment(ep.data, e.part)[1] < np.deg2rad(5.0)


def test_wrist_speeds_are_human() -> None:
    ep = episode(0)
    speed = np.linalg.norm(np.diff(ep.wrist_steps, axis=0), axis=1) / C.PHYSICS_DT
    assert speed.max() <= 2.0  # no jump beyond what a hand does in 2 ms
    assert 0.3 <= speed.max() <= 1.5
    # Reaches are bell-shaped: the fastest moment of each fetch reach lies mid-reach, with the
    # speed falling off toward both ends.
    tick_speed = np.linalg.norm(np.diff(ep.wrist, axis=0), axis=1) / DT_TICK
    picks = [e.t for e in ep.agent.events if e.kind == "pick"]
    assert len(picks) >= 3
    for t_pick in picks:
        window = (ep.t[1:] > t_pick - 1.6) & (ep.t[1:] < t_pick - 0.3)  # the reach to the part
        v = tick_speed[window]
        k = int(np.argmax(v))
        assert 0.3 <= v[k] <= 1.5
        assert v[0] < 0.6 * v[k] or v[-1] < 0.6 * v[k]


def test_labels_line_up_with_the_motion() -> None:
    ep = episode(0)
    t = ep.t
    for e in (e for e in ep.agent.events if e.kind == "place"):
        # The second before a release is the end of that part's alignment dwell.
        dwell = (t > e.t - 1.0) & (t < e.t - 2 * DT_TICK)
        assert np.all(ep.low[dwell] == e.part)
        near = np.linalg.norm(ep.wrist[dwell][:, :2] - ep.insertion.aligned_pose(ep.data, e.part)[:2], axis=1)
        assert near.max() < 0.1
    for e in (e for e in ep.agent.events if e.kind == "pick"):
        before = (t > e.t - 0.3) & (t < e.t - DT_TICK)
        assert np.all(ep.low[before] == PREP)
    assert np.all(ep.high == COEXISTENCE)  # no guidance without a system that allows it


def test_filtered_track_beats_the_raw_detections() -> None:
    ep = episode(0)
    ok = np.all(np.isfinite(ep.raw), axis=1) & np.all(np.isfinite(ep.tracked), axis=1)
    raw_err = np.linalg.norm(ep.raw[ok] - ep.wrist[ok], axis=1).mean()
    kf_err = np.linalg.norm(ep.tracked[ok] - ep.wrist[ok], axis=1).mean()
    assert kf_err < raw_err


def test_robot_between_side_camera_and_wrist_drops_that_view() -> None:
    model = build_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    mujoco.mj_forward(model, data)
    perception = Perception(model, PerceptionConfig(dropout_top=0.0, dropout_side=0.0), np.random.default_rng(0))
    hand = model.body(C.HUMAN_WRIST_BODY).mocapid[0]
    body = HumanBody(model)
    side = data.cam(C.SIDE_CAMERA).xpos.copy()
    gripper = data.body(C.GRIPPER_BODY).xpos.copy()
    # Put the wrist on the far side of the gripper, on the side camera's line of sight through it.
    direction = (gripper - side) / np.linalg.norm(gripper - side)
    data.mocap_pos[hand] = gripper + 0.25 * direction
    body.place_arm(data)  # the dynamic arm the cameras see, at the target
    mujoco.mj_forward(model, data)
    blocked = perception.detector.detect(data)
    assert not blocked.visible[1] and not blocked.detected[1]
    # Move the wrist well clear of the robot: both views see it.
    data.mocap_pos[hand] = np.array([0.2, 0.75, 0.95])
    body.place_arm(data)
    mujoco.mj_forward(model, data)
    clear = perception.detector.detect(data)
    assert clear.visible.all() and clear.detected.all()
