"""The simulated human on its own, beside a robot that holds still, and the perception watching it."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import mujoco
import numpy as np
import pytest

from hit_sim import constants as C
from hit_sim.cell.coupling import hold_point
from hit_sim.cell.insertion import InsertionModel, PartState
from hit_sim.cell.scene import build_model
from hit_sim.config import PerceptionConfig
from hit_sim.env.substeps import HumanHook
from hit_sim.human.agent import (
    COEXISTENCE,
    COOPERATION,
    FAILURE_RECOVERY,
    PREP,
    CarryPart,
    GripPart,
    HoldGripper,
    HumanAgent,
    LetGo,
    PlacePart,
    RobotView,
)
from hit_sim.human.body import HumanBody
from hit_sim.human.subjects import draw_task_sequence, get_subject, sample_trial_subject
from hit_sim.perception import Perception
from hit_sim.study.metrics import MetricsAccumulator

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
    body = HumanBody(model)
    start = data.mocap_pos[body.mocap].copy()
    agent = HumanAgent(model, insertion, profile, draw_task_sequence(rng), rng, start=start, guidance="none")
    body.set_wrist(data, start)
    body.place_arm(data)
    # The cell's person hook applies what the person does; the wrist's target is set every step.
    hook = HumanHook(model, agent, insertion, MetricsAccumulator(has_coexistence=True, has_cooperation=False,
                                                                 dt_physics=model.opt.timestep),
                     shoulder=tuple(body.shoulder), stiffness=profile.guide_stiffness,
                     damping=profile.guide_damping, force_limit=profile.guide_force_limit)
    perception = Perception(model, PerceptionConfig(), np.random.default_rng(seed + 1000))
    tcp = data.site(C.TCP_SITE).xpos.copy()
    view = RobotView(tcp=tcp, grasp=data.site(C.GRASP_SITE).xpos.copy(), busy=False)
    rows: dict[str, list] = {k: [] for k in ("t", "wrist", "low", "high", "tracked", "raw")}
    steps = []
    n_sub = round(DT_TICK / model.opt.timestep)
    for k in range(int(duration * C.TRACKING_HZ)):
        t = k * DT_TICK
        hook.apply(model, data, t, agent.tick(t, data, view))
        for j in range(n_sub):
            body.set_wrist(data, agent.wrist_position(t + j * model.opt.timestep))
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
        # The last 0.4 s before a release are the end of that part's alignment dwell (the shortest
        # dwells the profiles draw last about half a second).
        dwell = (t > e.t - 0.4) & (t < e.t - 2 * DT_TICK)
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


# -- the script on synthetic states: no physics steps, the state set by hand -----------------------

@cache
def _cell() -> tuple[mujoco.MjModel, mujoco.MjData]:
    model = build_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, model.key(C.HOME_KEY).id)
    mujoco.mj_forward(model, data)
    return model, data


def _agent(guidance: str, seed: int = 0) -> tuple[HumanAgent, InsertionModel, mujoco.MjData]:
    model, home = _cell()
    data = mujoco.MjData(model)
    mujoco.mj_copyData(data, model, home)
    insertion = InsertionModel(model)
    rng = np.random.default_rng(seed)
    profile = sample_trial_subject(get_subject("s1"), 0.1, rng)
    start = data.mocap_pos[model.body(C.HUMAN_WRIST_BODY).mocapid[0]].copy()
    agent = HumanAgent(model, insertion, profile, (2, 4, 1, 3), rng, start=start, guidance=guidance)
    return agent, insertion, data


def _view(data: mujoco.MjData, *, busy: bool = False) -> RobotView:
    return RobotView(tcp=data.site(C.TCP_SITE).xpos.copy(), grasp=data.site(C.GRASP_SITE).xpos.copy(), busy=busy)


def _play(agent: HumanAgent, data: mujoco.MjData, t0: float, t1: float, until=None):  # noqa: ANN001, ANN202
    """Tick the agent from ``t0`` to ``t1`` [s] on ``data`` as it stands; returns [(t, action)] and the
    time it stopped (at the first action ``until`` accepts, if given)."""
    done = []
    k = round(t0 * C.TRACKING_HZ)
    while k * DT_TICK < t1:
        t = k * DT_TICK
        for a in agent.tick(t, data, _view(data)):
            done.append((t, a))
            if until is not None and until(a):
                return done, t
        k += 1
    return done, t1


def test_the_script_fetches_and_places_the_parts_in_its_order_and_writes_nothing() -> None:
    """On a state that never changes (the person's actions not applied), the script still says what
    it does, in the hidden order: grip a part, carry it every tick, place it with the error it drew."""
    agent, insertion, data = _agent("none")
    model = insertion.model
    before = {k: getattr(data, k).copy() for k in ("qpos", "qvel", "mocap_pos", "mocap_quat", "eq_active",
                                                  "xfrc_applied", "ctrl", "act")}
    eq_data = model.eq_data.copy()
    done, _ = _play(agent, data, 0.0, 40.0)
    for k, v in before.items():
        np.testing.assert_array_equal(getattr(data, k), v, err_msg=k)  # the agent only reads the physics
    np.testing.assert_array_equal(model.eq_data, eq_data)
    firsts = [a for _, a in done if isinstance(a, (GripPart, PlacePart))][:8]
    assert [(type(a).__name__, a.part + 1) for a in firsts] == [
        (kind, part) for part in (2, 4, 1, 3) for kind in ("GripPart", "PlacePart")]
    for (t_grip, grip), (t_place, place) in zip(
            [(t, a) for t, a in done if isinstance(a, GripPart)], [(t, a) for t, a in done if isinstance(a, PlacePart)],
            strict=False):
        carried = [a for t, a in done if isinstance(a, CarryPart) and t_grip <= t < t_place]
        assert len(carried) == round((t_place - t_grip) * C.TRACKING_HZ)  # every tick in between
        assert all(a.part == grip.part for a in carried)
        assert np.linalg.norm(place.error) < 0.02 and abs(place.yaw) < np.deg2rad(5.0)
    placed = [e for e in agent.events if e.kind == "place"]
    for e, (_, a) in zip(placed, [(t, a) for t, a in done if isinstance(a, PlacePart)], strict=False):
        np.testing.assert_array_equal(e.error, a.error)  # the record says what the person did
    assert not any(isinstance(a, (HoldGripper, LetGo)) for _, a in done)  # guidance "none"


def test_the_script_waits_for_the_robot_where_it_works() -> None:
    """A busy robot whose TCP sits where the hand must go holds the person back (react_to_robot)."""
    agent, insertion, data = _agent("none")
    first = agent.sequence[0] - 1
    free, t_free = _play(agent, data, 0.0, 30.0, until=lambda a: isinstance(a, PlacePart))
    agent2, _, data2 = _agent("none")
    region = insertion.aligned_pose(data2, first)

    def busy_view(d: mujoco.MjData) -> RobotView:
        return RobotView(tcp=region + [0.0, 0.0, 0.05], grasp=region + [0.0, 0.0, 0.1], busy=True)

    k, t_busy = 0, None
    while k * DT_TICK < 30.0 + agent2.subject.patience and t_busy is None:
        for a in agent2.tick(k * DT_TICK, data2, busy_view(data2)):
            if isinstance(a, PlacePart):
                t_busy = k * DT_TICK
        k += 1
    # It waited for the robot as long as its patience lasts, then went on.
    assert t_busy is not None and t_free + 0.9 * agent2.subject.patience < t_busy < t_free + 1.5 * agent2.subject.patience


def test_guidance_always_takes_hold_of_the_gripper_within_reach_and_guides_the_robot() -> None:
    """After placing a part, guidance "always" reaches for the gripper: it takes hold (HoldGripper)
    on the tick its palm is within reach of the hold point, labelled failure recovery / cooperation."""
    agent, insertion, data = _agent("always")
    done, t_place = _play(agent, data, 0.0, 30.0, until=lambda a: isinstance(a, PlacePart))
    part = done[-1][1].part
    later, _ = _play(agent, data, t_place + DT_TICK, t_place + 3.0)
    assert not any(isinstance(a, HoldGripper) for _, a in later)  # the palm never came near the gripper
    assert agent.gt_low == FAILURE_RECOVERY and agent.gt_high == COOPERATION
    # Put the palm at the hold point (as if the hand had got there) and tick once more.
    palm = agent.palm_site
    data.site_xpos[palm] = hold_point(data, agent.grasp_site)
    t = round((t_place + 3.0) * C.TRACKING_HZ) * DT_TICK
    actions = agent.tick(t, data, _view(data))
    assert HoldGripper(part) in actions and agent.guiding
    assert agent.events[-1].kind == "grip"


def test_a_person_who_never_comes_near_the_gripper_gives_up_guiding() -> None:
    """guidance "always" gives up the reach for a gripper that never comes within reach after
    GRIP_PATIENCE times the subject's patience, and goes on with the next part."""
    from hit_sim.human.routine.guide import GRIP_PATIENCE

    agent, _, data = _agent("always")
    done, t_place = _play(agent, data, 0.0, 30.0, until=lambda a: isinstance(a, PlacePart))
    nxt = agent.sequence[1] - 1
    rest, _ = _play(agent, data, t_place + DT_TICK, t_place + GRIP_PATIENCE * agent.subject.patience + 6.0,
                    until=lambda a: isinstance(a, GripPart) and a.part == nxt)
    assert not any(isinstance(a, HoldGripper) for _, a in rest)
    assert isinstance(rest[-1][1], GripPart) and rest[-1][1].part == nxt  # it went on with the next part
    assert agent.gt_high == COEXISTENCE


def test_guidance_recovery_does_not_reach_for_the_robot_after_a_placement() -> None:
    """guidance "recovery" guides the robot only to a part that a push left unassembled: after placing
    a part the person goes for the next one, coexisting, with no hand on the gripper."""
    agent, _, data = _agent("recovery")
    done, t_place = _play(agent, data, 0.0, 30.0, until=lambda a: isinstance(a, PlacePart))
    high = []
    k = round(t_place * C.TRACKING_HZ) + 1
    nxt = agent.sequence[1] - 1
    grips: list[GripPart] = []
    while k * DT_TICK < t_place + 15.0 and not grips:
        actions = agent.tick(k * DT_TICK, data, _view(data))
        assert not any(isinstance(a, HoldGripper) for a in actions)
        grips = [a for a in actions if isinstance(a, GripPart)]
        high.append(agent.gt_high)
        k += 1
    assert grips == [GripPart(nxt)]  # straight to the next part
    assert set(high) == {COEXISTENCE}


def test_a_hand_held_back_by_the_robot_gives_way() -> None:
    """When the person presses on the robot with more than YIELD_FORCE while the wrist lags its plan by
    more than YIELD_LAG, the plan is dropped: the wrist holds where the body is for YIELD_PAUSE, then
    reaches again for where it was going (a forearm pressed against a stopped robot no longer runs
    its target on and strikes the robot when it slips free)."""
    from hit_sim.human.agent import YIELD_FORCE, YIELD_LAG, YIELD_PAUSE

    agent, _, data = _agent("none")
    _, t = _play(agent, data, 0.0, 30.0, until=lambda a: isinstance(a, GripPart))  # at the first part
    t += 10 * DT_TICK  # lifting it, on the way to its region
    _play(agent, data, t - 9 * DT_TICK, t)
    goal = agent.traj.end_position.copy()
    body = agent.hand_body
    data.xpos[body] = agent.wrist_position(t) - [0.0, 2 * YIELD_LAG, 0.0]  # held back behind its plan
    view = _view(data)
    pressed = RobotView(tcp=view.tcp, grasp=view.grasp, busy=False, touch=YIELD_FORCE + 5.0)
    agent.tick(t, data, pressed)
    assert agent.yields == 1
    np.testing.assert_allclose(agent.traj.nominal_position(t + 0.5 * YIELD_PAUSE), data.xpos[body], atol=1e-9)
    from hit_sim.human.motion import Hold

    segs = agent.traj.segments
    k = next(j for j, seg in enumerate(segs) if isinstance(seg, Hold) and abs(seg.t0 - t) < 1e-9)
    assert segs[k].duration == pytest.approx(YIELD_PAUSE)
    np.testing.assert_allclose(segs[k + 1].end_position, goal, atol=1e-9)  # then on to where it was going
    agent.tick(t + DT_TICK, data, RobotView(tcp=view.tcp, grasp=view.grasp, busy=False, touch=YIELD_FORCE - 5.0))
    assert agent.yields == 1  # a light touch: no giving way
