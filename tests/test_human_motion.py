"""Tests for hit_sim.human.motion: minimum-jerk reaches, bows, dwells, tremor, trajectories."""

from __future__ import annotations

import numpy as np
import pytest

from hit_sim.constants import PHYSICS_DT
from hit_sim.errors import ConfigError
from hit_sim.human.motion import (
    MIN_JERK_PEAK_FACTOR,
    Dwell,
    Hold,
    Reach,
    Segment,
    Trajectory,
    Tremor,
    bow_vector,
    bump,
    make_dwell,
    min_jerk,
    reach_duration,
)
from hit_sim.human.subjects import SUBJECTS

DT = PHYSICS_DT


def _speeds(seg: Reach, dt: float = DT) -> np.ndarray:
    ts = np.linspace(seg.t0, seg.t_end, round(seg.duration / dt) + 1)
    return np.array([np.linalg.norm(seg.velocity(float(t))) for t in ts])


def test_min_jerk_profile_exact_values() -> None:
    assert min_jerk(0.0) == (0.0, 0.0, 0.0)
    s, ds, dds = min_jerk(1.0)
    assert s == pytest.approx(1.0) and ds == pytest.approx(0.0) and dds == pytest.approx(0.0)
    s, ds, dds = min_jerk(0.5)
    assert s == pytest.approx(0.5)
    assert ds == pytest.approx(MIN_JERK_PEAK_FACTOR)
    assert dds == pytest.approx(0.0)
    b = bump(0.5)
    assert b[0] == pytest.approx(1.0) and b[1] == pytest.approx(0.0)
    for u in (0.0, 1.0):
        assert bump(u) == pytest.approx((0.0, 0.0, 0.0))


def test_reach_boundary_conditions_with_moving_start() -> None:
    v0, a0 = np.array([0.3, -0.2, 0.1]), np.array([1.0, 2.0, -3.0])
    r = Reach(1.0, 0.8, [0, 0, 0], [0.4, 0.1, 0.0], [0, 0, 0.03], v0, a0)
    np.testing.assert_allclose(r.position(1.0), [0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(r.velocity(1.0), v0, atol=1e-12)
    np.testing.assert_allclose(r.acceleration(1.0), a0, atol=1e-10)
    np.testing.assert_allclose(r.position(1.8), [0.4, 0.1, 0.0], atol=1e-12)
    np.testing.assert_allclose(r.velocity(1.8), 0.0, atol=1e-12)
    np.testing.assert_allclose(r.acceleration(1.8 - 1e-9), 0.0, atol=1e-6)
    assert r.done(1.8) and not r.done(1.79)


def test_reach_derivatives_match_finite_differences() -> None:
    r = Reach(0.0, 1.0, [0.1, 0.2, 0.8], [0.5, -0.1, 0.9],
              bow_vector([0.1, 0.2, 0.8], [0.5, -0.1, 0.9], 0.15), [0.2, 0.0, 0.1], [0.5, 0.5, 0.0])
    h = 1e-6
    for t in (0.1, 0.37, 0.5, 0.81):
        fd_v = (r.position(t + h) - r.position(t - h)) / (2 * h)
        fd_a = (r.velocity(t + h) - r.velocity(t - h)) / (2 * h)
        np.testing.assert_allclose(r.velocity(t), fd_v, atol=1e-6)
        np.testing.assert_allclose(r.acceleration(t), fd_a, atol=1e-4)


def test_straight_reach_speed_is_bell_shaped() -> None:
    d, T = 0.4, 0.9
    r = Reach(0.0, T, [0, 0, 0], [d, 0, 0])
    v = _speeds(r)
    assert v[0] == pytest.approx(0.0, abs=1e-12) and v[-1] == pytest.approx(0.0, abs=1e-9)
    i = int(np.argmax(v))
    assert abs(i * DT - T / 2) <= DT
    assert v.max() == pytest.approx(MIN_JERK_PEAK_FACTOR * d / T, rel=1e-4)
    assert np.all(np.diff(v[: i + 1]) >= 0) and np.all(np.diff(v[i:]) <= 0)


def test_bowed_reach_bows_perpendicular_and_keeps_a_single_peak() -> None:
    start, goal = np.array([0.0, 0.7, 0.8]), np.array([0.2, 0.45, 0.76])
    bow = bow_vector(start, goal, 0.15, up_share=0.5, side_sign=-1.0)
    d = np.linalg.norm(goal - start)
    assert np.linalg.norm(bow) == pytest.approx(0.15 * d)
    assert float(bow @ (goal - start)) == pytest.approx(0.0, abs=1e-12)
    assert bow[2] > 0.0  # lifts the hand
    r = Reach(0.0, 0.8, start, goal, bow)
    mid_line = 0.5 * (start + goal)
    np.testing.assert_allclose(r.position(0.4), mid_line + bow, atol=1e-12)
    v = _speeds(r)
    i = int(np.argmax(v))
    assert np.all(np.diff(v[: i + 1]) >= -1e-12) and np.all(np.diff(v[i:]) <= 1e-12)
    assert 0.4 <= i * DT / 0.8 <= 0.6


def test_reach_duration_model_ranges() -> None:
    assert reach_duration(0.4) == pytest.approx(0.5 + 1.1 * 0.4)
    # Never faster than 1.5 m/s at the peak, whatever the speed factor.
    assert MIN_JERK_PEAK_FACTOR * 0.6 / reach_duration(0.6, 100.0) == pytest.approx(1.5)
    with pytest.raises(ValueError, match="distance_m"):
        reach_duration(-0.1)
    with pytest.raises(ConfigError, match=r"^speed_factor must be positive, got 0.0$"):
        reach_duration(0.3, 0.0)


@pytest.mark.parametrize("name", sorted(SUBJECTS))
def test_subject_reaches_take_half_to_one_and_a_half_seconds(name: str) -> None:
    subject = SUBJECTS[name]
    rng = np.random.default_rng(3)
    for d in np.linspace(0.2, 0.6, 5):
        T = subject.reach_time(float(d))
        assert 0.5 <= T <= 1.5, (name, d, T)
        peak = MIN_JERK_PEAK_FACTOR * d / T
        assert 0.3 <= peak <= 1.5, (name, d, peak)
        r = subject.plan_reach(0.0, [0, 0.7, 0.8], [0, 0.7 - d, 0.8], rng)
        v = _speeds(r)
        assert 0.3 <= v.max() <= 1.5, (name, d, v.max())
        i = int(np.argmax(v))
        assert 0.35 <= i * DT / r.duration <= 0.65
        assert v[0] < 1e-9 and v[-1] < 1e-6


def _busy_trajectory(seed: int) -> Trajectory:
    subject = SUBJECTS["s4"]  # the fastest subject, most curved paths
    rng = np.random.default_rng(seed)
    tr = Trajectory([0.0, 0.72, 0.80], tremor=subject.make_tremor(rng))
    for k, goal in enumerate(([-0.24, 0.45, 0.78], [0.0, 0.72, 0.80], [0.24, 0.45, 0.78])):
        reach = tr.append(subject.plan_reach(tr.end_time, tr.end_position, goal, rng))
        if k == 2:  # change of mind at the peak of the reach: go to region 2 instead
            goal = [-0.08, 0.45, 0.78]
            tr.retarget(reach.t0 + 0.5 * reach.duration, goal, speed_factor=subject.speed_factor)
        tr.hold(0.3)
        tr.append(subject.plan_alignment(tr.end_time, tr.end_position,
                                         np.add(goal, [0.003, -0.002, 0.0]), rng, duration=2.0))
    tr.append(subject.plan_reach(tr.end_time, tr.end_position, [0.15, 1.0, 1.2], rng))  # 0.6 m return
    return tr


def test_no_step_exceeds_what_a_hand_can_do() -> None:
    tr = _busy_trajectory(0)
    ts = np.arange(0.0, tr.end_time + 0.1, DT)
    p = tr.sample(ts)
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    assert steps.max() <= 2.0 * DT
    assert np.all(np.isfinite(p))


def test_retarget_is_continuous_in_position_velocity_and_acceleration() -> None:
    tr = Trajectory([0.0, 0.7, 0.8])
    first = tr.reach([0.3, 0.45, 0.78], 1.0, bow_vector([0.0, 0.7, 0.8], [0.3, 0.45, 0.78], 0.1))
    tr.hold(0.5)
    t_switch = 0.45
    before = tr.state(t_switch)
    seg = tr.retarget(t_switch, [-0.2, 0.45, 0.78])
    assert seg.t0 == t_switch and len(tr.segments) == 2 and tr.segments[0] is first
    h = 1e-7
    left, right = tr.state(t_switch - h), tr.state(t_switch + h)
    np.testing.assert_allclose(left.position, right.position, atol=1e-6)
    np.testing.assert_allclose(left.velocity, right.velocity, atol=1e-5)
    np.testing.assert_allclose(left.acceleration, right.acceleration, atol=1e-3)
    np.testing.assert_allclose(tr.state(t_switch).velocity, before.velocity, atol=1e-12)
    assert np.linalg.norm(before.velocity) > 0.3  # really switched mid-reach
    np.testing.assert_allclose(tr.end_position, [-0.2, 0.45, 0.78], atol=1e-12)
    np.testing.assert_allclose(tr.velocity(tr.end_time + 1.0), 0.0)
    assert seg.peak_speed() <= 1.5 + 1e-9
    assert tr.done(tr.end_time) and not tr.done(tr.end_time - 0.01)


def test_rebase_holds_where_the_body_is_then_reaches_for_the_old_goal() -> None:
    traj = Trajectory([0.0, 0.0, 0.0])
    traj.reach([0.4, 0.0, 0.0], 1.0)
    traj.hold(0.5)
    body = np.array([0.1, 0.02, 0.0])  # held back behind the plan
    traj.rebase(0.6, body, 0.3, 0.8)
    np.testing.assert_allclose(traj.nominal_position(0.6), body)
    np.testing.assert_allclose(traj.nominal_position(0.9), body)  # the pause
    assert traj.end_time == pytest.approx(0.6 + 0.3 + 0.8)
    np.testing.assert_allclose(traj.end_position, [0.4, 0.0, 0.0], atol=1e-12)  # where the plan was going
    np.testing.assert_allclose(traj.nominal_position(0.6 + 0.3 + 0.4), (body + [0.4, 0.0, 0.0]) / 2, atol=1e-12)
    traj.hold(0.2)  # the plan goes on from its new end


def test_dwell_corrects_towards_final_position() -> None:
    rng = np.random.default_rng(5)
    start, final = np.array([0.1, 0.45, 0.8]), np.array([0.105, 0.447, 0.8])
    dwell = make_dwell(2.0, 3.0, start, final, rng, n_corrections=4, jitter_m=0.001)
    assert isinstance(dwell, Segment)
    assert dwell.n_corrections == 4 and dwell.t0 == 2.0 and dwell.t_end == pytest.approx(5.0)
    np.testing.assert_allclose(dwell.end_position, final, atol=1e-15)
    np.testing.assert_allclose(dwell.position(4.99), final, atol=1e-15)  # holds still at the end
    ts = np.arange(2.0, 5.0, 0.01)
    err = np.array([np.linalg.norm(dwell.position(float(t)) - final) for t in ts])
    assert err.max() < np.linalg.norm(start - final) + 0.004
    assert err[-50:].max() < 1e-12
    with pytest.raises(ValueError, match="must start at its final position"):
        make_dwell(0.0, 1.0, start, final, rng, n_corrections=0)


def test_tremor_is_sub_millimetre_in_band_and_seeded() -> None:
    tremor = Tremor.sample(np.random.default_rng(11), 0.0009)
    ts = np.arange(0.0, 10.0, DT)
    x = np.array([tremor.offset(float(t)) for t in ts])
    assert np.linalg.norm(x, axis=1).max() <= tremor.bound_m <= 0.0009 + 1e-15
    assert np.linalg.norm(x, axis=1).max() > 0.0002  # not vanishing
    freqs = np.fft.rfftfreq(len(ts), DT)
    for axis in range(3):
        power = np.abs(np.fft.rfft(x[:, axis])) ** 2
        assert 8.0 <= freqs[np.argmax(power)] <= 12.0
        in_band = power[(freqs >= 7.5) & (freqs <= 12.5)].sum()
        assert in_band / power.sum() > 0.95
    again = Tremor.sample(np.random.default_rng(11), 0.0009)
    np.testing.assert_array_equal(again.offset(1.234), tremor.offset(1.234))
    other = Tremor.sample(np.random.default_rng(12), 0.0009)
    assert not np.allclose(other.offset(1.234), tremor.offset(1.234))
    np.testing.assert_array_equal(Tremor.none().offset(0.3), 0.0)


def test_trajectory_is_deterministic_with_a_seed() -> None:
    ts = np.arange(0.0, 8.0, 0.05)
    np.testing.assert_array_equal(_busy_trajectory(7).sample(ts), _busy_trajectory(7).sample(ts))
    assert not np.allclose(_busy_trajectory(7).sample(ts), _busy_trajectory(8).sample(ts))


def test_trajectory_rests_outside_the_plan_and_rejects_gaps() -> None:
    tr = Trajectory([0.0, 0.0, 1.0], t0=1.0)
    np.testing.assert_array_equal(tr.position(0.0), [0.0, 0.0, 1.0])
    tr.reach([0.2, 0.0, 1.0], 0.5)
    tr.hold(0.25)
    assert tr.end_time == pytest.approx(1.75)
    assert isinstance(tr.segment_at(1.6), Hold) and tr.segment_at(5.0) is None
    np.testing.assert_array_equal(tr.position(0.5), [0.0, 0.0, 1.0])
    np.testing.assert_allclose(tr.position(9.0), [0.2, 0.0, 1.0])
    np.testing.assert_array_equal(tr.velocity(9.0), 0.0)
    with pytest.raises(ValueError, match=r"segment starts at t=2.0 but the plan ends at t=1.75"):
        tr.append(Hold(2.0, 1.0, [0.2, 0.0, 1.0]))
    with pytest.raises(ValueError, match="but the plan ends at"):
        tr.append(Hold(1.75, 1.0, [0.3, 0.0, 1.0]))
    with pytest.raises(ConfigError, match=r"^duration must be a positive finite number of seconds, got 0.0$"):
        Reach(0.0, 0.0, [0, 0, 0], [1, 0, 0])
    with pytest.raises(ValueError, match="goal must have 3 elements"):
        Reach(0.0, 1.0, [0, 0, 0], [1, 0])
    with pytest.raises(ValueError, match="Dwell pieces must join"):
        Dwell((Hold(0.0, 1.0, [0, 0, 0]), Hold(1.5, 1.0, [0, 0, 0])))


def test_prune_keeps_the_future() -> None:
    tr = _busy_trajectory(2)
    ts = np.arange(6.0, tr.end_time, 0.1)
    expected = tr.sample(ts)
    n = len(tr.segments)
    tr.prune(6.0)
    assert len(tr.segments) < n
    np.testing.assert_array_equal(tr.sample(ts), expected)


def test_bad_parameters_are_config_errors_and_bad_states_stay_value_errors() -> None:
    """Settings (durations, speeds, counts, amplitudes) raise ConfigError; positions, times and
    segments that do not join are run-time data and raise a plain ValueError."""
    rng = np.random.default_rng(0)
    with pytest.raises(ConfigError, match=r"^n_components must be >= 1, got 0$"):
        Tremor.sample(rng, 0.001, n_components=0)
    with pytest.raises(ConfigError, match=r"^max_speed must be positive, got -1.0$"):
        Trajectory([0.0, 0.0, 1.0], max_speed=-1.0)
    with pytest.raises(ConfigError, match=r"^up_share must be in \[0, 1\], got 1.5$"):
        bow_vector([0, 0, 0], [1, 0, 0], 0.1, up_share=1.5)
    with pytest.raises(ConfigError, match=r"^tremor amplitudes must be >= 0 \[m\], got \[\[-1.0\], \[0.0\], \[0.0\]\]$"):
        Tremor(np.full((3, 1), 10.0), np.array([[-1.0], [0.0], [0.0]]), np.zeros((3, 1)))
    with pytest.raises(ValueError, match=r"^goal must have 3 elements, got shape \(2,\)$") as info:
        Reach(0.0, 1.0, [0, 0, 0], [1, 0])
    assert type(info.value) is ValueError
    with pytest.raises(ValueError, match=r"^a dwell without corrections must start at its final position "
                                         r"\[0.0, 0.0, 0.0\], got start \[0.1, 0.0, 0.0\]$") as info:
        make_dwell(0.0, 1.0, [0.1, 0, 0], [0, 0, 0], rng, n_corrections=0)
    assert type(info.value) is ValueError
