"""Tests for hit_sim.safety.ssm: S_p, the speed law, the protective stop, the arm's measured stop, the metrics."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hit_sim import constants as C
from hit_sim.config import SSMConfig
from hit_sim.errors import ConfigError
from hit_sim.safety.ssm import (
    ISO_HUMAN_SPEED,
    RAMP_STOP,
    STOP_SPEEDS,
    SeparationQuery,
    SpeedSeparationMonitor,
    StoppingModel,
    allowed_speed,
    fit_stopping,
    intrusion_distance,
    joint_stop,
    keypoints_from_wrist,
    protective_separation,
    speed_share,
    stopping_table,
    tcp_stop,
)
from hit_sim.scenario import load_scenario, scenario_from_dict
from hit_sim.trial import SystemPolicy, run_trial

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
STOP = StoppingModel(decel=1.0, time_offset=0.01, distance_offset_s=0.02)


def test_protective_separation_by_hand() -> None:
    # T_s = 0.01 + 0.5 / 1 = 0.51 s; S_h = 1.6 (0.1 + 0.51) = 0.976; S_r = 0.5 * 0.1 = 0.05;
    # S_s = 0.02 * 0.5 + 0.25 / 2 = 0.135; C = 8 (0.020 - 0.014) = 0.048; Z_d = 0.03; Z_r = 3e-5.
    b = protective_separation(1.6, 0.5, 0.5, 0.1, STOP, intrusion_distance(0.020), 0.03, 3e-5)
    assert b.s_h == pytest.approx(0.976) and b.s_r == pytest.approx(0.05) and b.s_s == pytest.approx(0.135)
    assert b.c == pytest.approx(0.048)
    assert b.total == pytest.approx(1.23903)


def test_z_d_is_k_sigma_of_the_largest_std() -> None:
    from hit_sim.safety.ssm import position_uncertainty

    kp = keypoints_from_wrist(np.zeros(3), np.zeros(3), np.diag([1e-4, 4e-4, 1e-4]), True)
    assert position_uncertainty(kp, 3.0) == pytest.approx(0.06)
    assert position_uncertainty(kp._replace(valid=np.array([False])), 3.0) == 0.0


def test_human_terms_equal_their_readable_forms_to_the_bit() -> None:
    """The monitor's compiled v_h and Z_d against human_approach_speed and position_uncertainty."""
    from hit_sim.safety.ssm import (
        Keypoints,
        human_approach_speed,
        human_terms,
        keypoint_std,
        position_uncertainty,
    )

    rng = np.random.default_rng(7)
    cases = 0
    for _ in range(300):
        k = int(rng.integers(1, 9))
        a = rng.standard_normal((k, 3, 3)) * rng.uniform(0.002, 0.04)
        kp = Keypoints(rng.uniform(-1, 1, (k, 3)), rng.standard_normal((k, 3)), a @ a.transpose(0, 2, 1),
                       rng.random(k) < 0.8)
        kp = kp._replace(std=keypoint_std(kp))
        point = rng.uniform(-1, 1, 3) if rng.random() < 0.9 else np.array([np.nan, 0.0, 0.0])
        for mode in ("tracked", "iso13855"):
            v_h, z_d = human_terms(kp, point, mode, 3.0)
            assert v_h == human_approach_speed(kp, point, mode)
            assert z_d == position_uncertainty(kp, 3.0)
            cases += v_h not in (0.0, ISO_HUMAN_SPEED)
    assert cases > 100  # most cases have a tracked speed toward the point
    with pytest.raises(ConfigError, match="iso13855 or tracked"):
        human_terms(kp, point, "fast", 3.0)


@pytest.mark.parametrize("separation", [0.25, 0.4, 0.8, 1.5])
def test_allowed_speed_keeps_sp_and_just_above_violates(separation: float) -> None:
    c, z_d, z_r, t_r, v_h = 0.048, 0.03, 3e-5, 2 / 30, ISO_HUMAN_SPEED
    v = allowed_speed(separation, v_h, t_r, RAMP_STOP, c, z_d, z_r, v_max=10.0)
    assert v > 0.0

    def sp(u: float) -> float:
        return protective_separation(v_h, u, u, t_r, RAMP_STOP, c, z_d, z_r).total

    assert sp(v) <= separation + 1e-12
    assert sp(v + 1e-4) > separation
    assert allowed_speed(separation, v_h, t_r, RAMP_STOP, c, z_d, z_r, v_max=0.05) == min(v, 0.05)
    assert allowed_speed(0.1, v_h, t_r, RAMP_STOP, c, z_d, z_r, v_max=1.0) == -1.0  # even v = 0 violates


def _query(distance: float) -> SeparationQuery:
    return SeparationQuery(distance, np.array([0.0, distance, 0.0]), np.zeros(3), 0)


def test_stop_and_resume_with_hysteresis() -> None:
    """The monitor stops once even the crawl speed would violate S_p, and resumes only once the
    speed law allows the resume speed again (not at the crawl's boundary: no chatter)."""
    cfg = SSMConfig(human_speed="iso13855", crawl_speed=0.01, resume_speed=0.05)
    mon = SpeedSeparationMonitor(cfg)
    kp = keypoints_from_wrist(np.zeros(3), np.zeros(3), np.eye(3) * 1e-6, True)
    still = np.zeros(3)
    z_d = 3.0 * 1e-3
    stop_at = mon.sp_at(cfg.crawl_speed, ISO_HUMAN_SPEED, z_d)  # S_p at the crawl
    resume_at = mon.sp_at(cfg.resume_speed, ISO_HUMAN_SPEED, z_d)  # ... at the resume speed
    distances = (0.6, stop_at - 1e-3, stop_at + 1e-3, resume_at - 1e-4, resume_at + 1e-4)
    states = [mon.update(_query(d), kp, still, 0.0) for d in distances]
    assert [s.stopped for s in states] == [False, True, True, True, False]
    assert states[0].allowed > cfg.crawl_speed and states[1].allowed == 0.0
    assert cfg.resume_speed <= states[-1].allowed < cfg.resume_speed + 0.01
    assert mon.stops == 1
    mon.update(_query(0.01), kp, still, 0.0, in_charge=False)  # not in charge: no stop counted
    assert mon.stops == 1 and not mon.stopped


def test_a_violation_at_the_present_speed_stops_the_arm() -> None:
    """Below S_p at the robot's present speed and approach, the monitor stops the arm at once, even
    where a slower speed would be allowed (the speed law slows the arm through the ramp; the
    protective stop is what S_p's stopping time assumes)."""
    mon = SpeedSeparationMonitor(SSMConfig(human_speed="iso13855"))
    kp = keypoints_from_wrist(np.zeros(3), np.zeros(3), np.eye(3) * 1e-6, True)
    sep = mon.sp_at(0.3, ISO_HUMAN_SPEED, 3e-3) - 0.01  # fine at rest, violated at 0.3 m/s toward
    st = mon.update(_query(sep), kp, np.array([0.0, 0.3, 0.0]), 0.3)
    assert st.violation and st.stopped and mon.stops == 1


def test_between_ticks_the_check_stops_once_and_the_tick_releases() -> None:
    """At the controller's rate (:meth:`check`) the robot's own approach on the person as last
    tracked begins the stop, counted once; a stop that holds is the next update's to release."""
    cfg = SSMConfig(human_speed="iso13855")
    mon = SpeedSeparationMonitor(cfg)
    kp = keypoints_from_wrist(np.zeros(3), np.zeros(3), np.eye(3) * 1e-6, True)
    toward = np.array([0.0, 0.2, 0.0])
    sp = mon.sp_at(0.2, ISO_HUMAN_SPEED, 3e-3)
    assert not mon.update(_query(sp + 0.005), kp, toward, 0.2).stopped  # the tick: just clear of S_p
    assert not mon.check(_query(sp + 0.001), kp, toward, 0.2) and mon.stops == 0
    assert mon.check(_query(sp - 0.001), kp, toward, 0.2)  # 2 ms later the arm has closed on it
    assert mon.stopped and mon.stops == 1
    assert not mon.check(_query(sp - 0.002), kp, toward, 0.2) and mon.stops == 1  # holds: not again
    far = mon.sp_at(cfg.resume_speed, ISO_HUMAN_SPEED, 3e-3) + 0.05
    assert not mon.update(_query(far), kp, np.zeros(3), 0.0).stopped  # the tick releases it


def test_may_stop_within_is_s_p_at_the_ceiling() -> None:
    """The 500 Hz check is needed exactly where S_p at the law's ceiling exceeds the tracked
    separation less what the arm can close before the next tick."""
    cfg = SSMConfig(human_speed="iso13855")
    mon = SpeedSeparationMonitor(cfg)
    kp = keypoints_from_wrist(np.zeros(3), np.zeros(3), np.eye(3) * 1e-6, True)
    ceiling = mon.sp_at(cfg.max_tcp_speed, ISO_HUMAN_SPEED, 3e-3)
    closing = cfg.max_tcp_speed / C.TRACKING_HZ
    mon.update(_query(ceiling + closing + 1e-3), kp, np.zeros(3), 0.0)
    assert not mon.may_stop_within(closing)
    mon.update(_query(ceiling + closing - 1e-3), kp, np.zeros(3), 0.0)
    assert mon.may_stop_within(closing) and not mon.may_stop_within(0.0)


def test_violation_needs_motion_toward_the_person() -> None:
    mon = SpeedSeparationMonitor(SSMConfig(human_speed="iso13855"))  # S_h > 0 with the person still
    kp = keypoints_from_wrist(np.zeros(3), np.zeros(3), np.eye(3) * 1e-6, True)
    toward, away = np.array([0.0, 0.2, 0.0]), np.array([0.0, -0.2, 0.0])
    sep = mon.sp_at(0.2, ISO_HUMAN_SPEED, 3e-3) - 0.01
    assert mon.update(_query(sep), kp, toward, 0.2, in_charge=False).violation
    assert not mon.update(_query(sep), kp, away, 0.2, in_charge=False).violation
    assert not mon.update(_query(2.0), kp, toward, 0.2, in_charge=False).violation


def test_speed_share_rounds_down_to_the_step() -> None:
    assert speed_share(0.237) == pytest.approx(0.23)
    assert speed_share(0.0) == pytest.approx(0.01) and speed_share(5.0) == 1.0


def test_ramp_stop_of_one_joint_matches_the_analytic_ramp() -> None:
    # wrist_3 spins the tool about its axis: the TCP barely moves, so URScript's 1.4 rad/s^2 binds.
    w = C.UR5E_MAX_JOINT_SPEED
    m = joint_stop(5, w, kind="ramp")
    a = C.URSCRIPT_JOINT_ACCEL
    assert m.time == pytest.approx(w / a, abs=2 / C.TRACKING_HZ)
    assert m.joint_distance[5] == pytest.approx(w * w / (2 * a), rel=0.05)


def test_tcp_stops_no_faster_than_the_tool_accel_and_the_fit_holds() -> None:
    table = stopping_table()
    for m in table:
        assert m.time >= m.speed / C.URSCRIPT_TOOL_ACCEL - 1e-9  # the ramp bounds the deceleration
    fit = fit_stopping(table)
    assert fit.decel == pytest.approx(RAMP_STOP.decel, rel=0.02)
    for m in table:  # the constants in hit_sim.safety.ssm describe the measurement within a band
        assert RAMP_STOP.time(m.speed) == pytest.approx(m.time, rel=0.05, abs=0.01)
        # S_s errs on the long side, short of the measurement by at most 5 % (at 1 m/s), long by < 25 mm.
        assert 0.95 * m.tcp_distance <= RAMP_STOP.distance(m.speed) <= m.tcp_distance + 0.025
    assert [m.speed for m in table] == list(STOP_SPEEDS)


def test_step_stop_is_faster_than_the_ramp() -> None:
    ramp, step = tcp_stop(0.5, kind="ramp"), tcp_stop(0.5, kind="step")
    assert step.time < 0.2 * ramp.time and step.tcp_distance < 0.1 * ramp.tcp_distance
    with pytest.raises(ConfigError, match="kind must be ramp or step"):
        tcp_stop(0.5, kind="brake")


def test_ssm_keys_and_violations_off_and_on() -> None:
    """The same person (seed 0, s1) beside the coexistence baseline and beside it with monitoring,
    S_p with ISO 13855's 1.6 m/s and a monitor that reacts in two ticks (T_r = 2/30 s: with the
    tracked speed or the 500 Hz loop's T_r the baseline's 30 s stay above S_p but for a few ticks)."""
    results = {}
    for system in ("coexistence", "coexistence_ssm"):
        sc = load_scenario(SCENARIOS / f"{system}.yaml", {"seed": 0, "human.subject": "s1", "time_limit": 30.0,
                                                           "ssm.human_speed": "iso13855",
                                                           "ssm.reaction_time": 2.0 / 30.0})
        results[system] = run_trial(sc)
    for r in results.values():
        for key in ("ssm_violation_time", "ssm_stops", "automated_tcp_speed", "min_separation"):
            assert key in r.metrics
        n = len(r.trace["t"])
        assert {k: r.trace[k].shape for k in ("separation", "ssm_sp", "tcp_speed")} == dict.fromkeys(
            ("separation", "ssm_sp", "tcp_speed"), (n,))
    off, on = results["coexistence"].metrics, results["coexistence_ssm"].metrics
    assert off["ssm_violation_time"] > 1.0 and off["ssm_stops"] == 0
    # On: short of zero only by the ramp's lag and the servo (docs/ssm.md), a tick or two.
    assert on["ssm_violation_time"] <= 0.1


@pytest.mark.parametrize(("key", "value", "message"), [
    ("human_speed", "fast", "ssm.human_speed: not an allowed value"),
    ("reaktion_time", 0.1, "ssm.reaktion_time: unknown key; did you mean 'reaction_time'?"),
    ("reaction_time", -1.0, "ssm.reaction_time: out of range"),
])
def test_bad_ssm_keys_are_one_line_errors(key: str, value: object, message: str) -> None:
    with pytest.raises(ConfigError) as exc:
        scenario_from_dict({"ssm": {key: value}}, "s.yaml")
    text = str(exc.value)
    assert "\n" not in text and text.startswith("s.yaml: ") and message in text


def test_enabled_key_puts_the_law_in_charge_of_any_system() -> None:
    from hit_sim.env.cell import CellEnv

    for system, enabled, active in (("coexistence", False, False), ("coexistence", True, True),
                                    ("coexistence_ssm", False, True)):
        env = CellEnv(scenario_from_dict({"system": system, "ssm": {"enabled": enabled}}))
        env.reset()
        assert env.ssm_active is active
    assert math.isclose(intrusion_distance(0.014), 0.0)


def test_the_tracked_body_is_posed_in_floats_as_in_numpy_to_the_bit() -> None:
    """TrackedBody.pose (Python floats, every monitored tick) against pose_reference (numpy) on random
    keypoint sets, some lost or never tracked: the same mocap poses and geom poses, bit for bit."""
    import mujoco

    from hit_sim.config import Scenario
    from hit_sim.env.cell import CellEnv
    from hit_sim.safety.ssm import Keypoints

    env = CellEnv(Scenario(system="hit_ssm", seed=0, time_limit=1.0))
    env.reset()
    w, tb = env.world, env.tracked_body
    d = w.data
    rng = np.random.default_rng(5)
    k = len(C.HUMAN_KEYPOINTS)
    for case in range(200):
        pos = np.array([0.0, 0.3, 1.2]) + rng.normal(0.0, 0.25, (k, 3))
        std = rng.choice([0.005, 0.02, 0.2], k)  # in view, in view, lost
        cov = std[:, None, None] ** 2 * np.eye(3)
        valid = rng.random(k) > (0.1 if case % 2 else 0.4)
        if case % 3 == 0:
            pos[~valid] = np.nan  # never tracked: the filter has no position yet
        kp = Keypoints(pos, rng.normal(0.0, 0.2, (k, 3)), cov, valid)
        out = []
        for pose in (tb.pose, tb.pose_reference):
            pose(d, kp)
            out.append([d.mocap_pos[tb.mocap].copy(), d.mocap_quat[tb.mocap].copy(), d.geom_xpos[tb.geoms].copy(),
                        d.geom_xmat[tb.geoms].copy()])
        for a, b in zip(*out, strict=True):
            np.testing.assert_array_equal(a, b)
    mujoco.mj_forward(w.model, d)  # the posed capsules sit where their mocap bodies put them
    np.testing.assert_allclose(d.geom_xpos[tb.geoms], d.mocap_pos[tb.mocap], atol=1e-12)


def test_a_stop_begun_between_ticks_is_written_with_the_next_step_and_holds() -> None:
    """The 500 Hz check's wiring in a monitored trial: once the monitor's check begins a stop after
    a physics step, the next step's command is the SSM stop, the set points stay zero for the rest
    of the tick, and the stop is counted once (in the hook and in ``ssm_stops``). The check's own
    decision is the monitor's (tested above); here it is made to begin a stop at its third call."""
    from hit_sim.env.arbiter import Claim
    from hit_sim.trial import Trial

    trial = Trial(scenario_from_dict({"system": "coexistence_ssm", "seed": 0, "human": {"subject": "s1"},
                                      "time_limit": 20.0, "output": {"figures": False}}))
    env, hook = trial.env, trial.env.separation_stop
    policy = SystemPolicy(trial.system, env.dt_tick)
    obs = trial._obs
    for _ in range(int(15 * C.TRACKING_HZ)):  # until the check runs between ticks
        obs = env.step(policy(obs)).observation
        if hook._near and not env.ssm.stopped:
            break
    else:
        pytest.fail("the person never came near enough for the 500 Hz check in 15 s")
    mon, calls, writes = env.ssm, [], []
    real_check, real_commit = mon.check, env.arbiter.commit

    def check(*args: object) -> bool:
        calls.append(env.world.data.time)
        if len(calls) == 3:
            mon.stopped, mon.stops = True, mon.stops + 1
            return True
        return real_check(*args)

    def commit(model: object, data: object) -> None:
        real_commit(model, data)
        writes.append((float(data.time), env.arbiter.last, data.act[env.world.arm.act].copy()))

    mon.check, env.arbiter.commit = check, commit
    stops = mon.stops
    env.step(policy(obs))
    assert len(calls) == 3 and hook.stops == 1 and mon.stops == stops + 1
    t_stop = calls[2]
    after = [(t, claim, act) for t, claim, act in writes if t >= t_stop - 1e-12]
    assert after and after[0][1] is Claim.SSM_STOP and abs(after[0][0] - t_stop) < 1e-9  # the next step's command
    assert not np.any(env.world.data.act[env.world.arm.act])  # zero set points to the tick's end
