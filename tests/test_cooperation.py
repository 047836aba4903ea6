"""Closed-loop guidance: the cooperation baseline's guide-and-push, and HIT's failure recovery."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from hit_sim.config import ControlConfig, Scenario
from hit_sim.trial import Trial

pytestmark = pytest.mark.slow  # whole trials


@pytest.fixture(scope="module")
def coop_trial() -> tuple[Trial, dict, dict]:
    # A whole cooperation-baseline trial (about 50 s simulated with seed 0).
    trial = Trial(Scenario(system="cooperation", seed=0, time_limit=120.0))
    result = trial.run()
    return trial, result.metrics, result.trace


def test_cooperation_guides_and_pushes_every_part_home(coop_trial: tuple[Trial, dict, dict]) -> None:
    trial, metrics, trace = coop_trial
    assert metrics["completed"] and metrics["failures"] == 0, metrics
    assert all(trial.insertion.assembled)
    for part in range(4):  # each pair went in through a push the human made through the robot
        assert any(e.part == part and e.success for e in trial.insertion.events)
    assert metrics["human_force"] > 0.5
    assert metrics["human_energy"] > 0.5
    assert metrics["guided_path"] > 0.2
    assert np.all(trace["mode"] == 1)  # the cooperation baseline is always in cooperation


def test_guide_force_is_bounded_by_the_subject_limit(coop_trial: tuple[Trial, dict, dict]) -> None:
    trial, _, trace = coop_trial
    magnitude = np.linalg.norm(trace["human_force"], axis=1)
    limit = trial.subject.guide_force_limit
    assert magnitude.max() <= limit + 1e-6
    assert magnitude.max() > 0.9 * limit  # the human pushes as hard as it can when pressing the part


def test_the_hand_stays_with_the_gripper_it_holds(coop_trial: tuple[Trial, dict, dict]) -> None:
    # A hand cannot run ahead of what it holds: while guiding, the script's target for the palm stays
    # within the stretch at which the coupling reaches the subject's force limit (the plan may be
    # faster than the robot), and the dynamic palm follows it within the weld's lag.
    trial, _, trace = coop_trial
    model, data = trial.model, mujoco.MjData(trial.model)
    coupling, palm_site, body = trial.env.person.coupling, trial.human.palm_site, trial.human.body
    limit = coupling.force_limit / coupling.stiffness
    holding = np.flatnonzero(np.linalg.norm(trace["human_force"], axis=1) > 0.0)
    assert holding.size > 100
    stretch, target_stretch = [], []
    R = np.zeros(9)
    for k in holding:
        data.qpos[:] = trace["qpos"][k]
        data.mocap_pos[:] = trace["mocap_pos"][k]
        data.mocap_quat[:] = trace["mocap_quat"][k]
        mujoco.mj_kinematics(model, data)
        hold = np.array(coupling.hold_point(data))
        stretch.append(np.linalg.norm(data.site_xpos[palm_site] - hold))
        mujoco.mju_quat2Mat(R, data.mocap_quat[body.mocap])
        target_palm = data.mocap_pos[body.mocap] + R.reshape(3, 3) @ body.palm_offset
        target_stretch.append(np.linalg.norm(target_palm - hold))
    # (the clamp takes the palm's offset from the dynamic wrist, which trails the target's yaw a little;
    # and the hold point moves on within the step)
    assert max(target_stretch) <= limit + 0.015
    assert max(stretch) <= limit + 0.02  # ... and the dynamic hand's lag behind its target


def test_ft_sensor_sees_the_guiding_force(coop_trial: tuple[Trial, dict, dict]) -> None:
    _, _, trace = coop_trial
    hf, ft = trace["human_force"], trace["ft_force"]
    # Guiding in free space (TCP well above the parts): the F/T force points along the human's pull.
    free = (np.linalg.norm(hf, axis=1) > 3.0) & (trace["tcp"][:, 2] > 0.83)
    assert free.sum() > 30
    cos = np.sum(hf[free] * ft[free], axis=1) / (np.linalg.norm(hf[free], axis=1)
                                                  * np.maximum(np.linalg.norm(ft[free], axis=1), 1e-9))
    assert np.median(cos) > 0.6
    not_guiding = np.linalg.norm(hf, axis=1) == 0.0
    assert np.median(np.linalg.norm(ft[not_guiding], axis=1)) < 2.0  # sensor noise only


def test_hit_recovers_failed_pushes_by_guidance() -> None:
    # High goal noise makes pushes land off the part's axis; the human re-aligns, guides, the robot pushes
    # (seed 3: four failed pushes, the last pair in at ~92 s).
    sc = Scenario(system="hit", seed=3, time_limit=100.0, control=ControlConfig(push_goal_noise=0.012))
    trial = Trial(sc)
    result = trial.run()
    trace = result.trace
    assert np.any(trace["mode"] == 1)
    assert any(not e.success for e in trial.insertion.events)
    assert result.metrics["completed"]
    assert all(trial.insertion.assembled)
    assert result.metrics["guided_path"] > 0.0


def test_hit_human_does_not_pull_out_a_part_the_robot_pushed_home_meanwhile() -> None:
    # Seed 2 of s1: the human sets off to re-align part 3 while the robot, after the human's
    # guidance, pushes it home; arriving, the human finds it assembled and leaves it (it used to
    # take the assembled pair apart, then gave up on it).
    trial = Trial(Scenario(system="hit", seed=2, time_limit=150.0))
    m = trial.run().metrics
    assert m["completed"] and m["failures"] == 0, m
    assert all(trial.insertion.assembled)
