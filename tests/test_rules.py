"""The paper's decision rules (§IV-E), fed synthetic observation streams: no physics, no seeds."""

from __future__ import annotations

import numpy as np
import pytest

from hit_sim import constants as C
from hit_sim.config import ControlConfig, Scenario
from hit_sim.control.modules import (
    SEATED_DEPTH_TOL,
    CoexistenceModule,
    CoexState,
    CooperationModule,
    CoopState,
    Observation,
    PushOutcome,
)
from hit_sim.env import CellEnv
from hit_sim.env.arbiter import Claim
from hit_sim.env.substeps import PUSH_TIMEOUT
from hit_sim.systems import (
    COEXISTENCE_MODE,
    COOPERATION_MODE,
    HitSystem,
    SystemContext,
    SystemPolicy,
)

DT = 1.0 / C.TRACKING_HZ
CFG = ControlConfig()
TOPS = np.array([[-0.24, 0.45, 0.9], [-0.08, 0.45, 0.9], [0.08, 0.45, 0.9], [0.24, 0.45, 0.9]])
SEATED = TOPS[:, 2] - 0.008
HOME = np.array([0.0, 0.3, 1.1])


def _ctx() -> SystemContext:
    return SystemContext(CFG, TOPS, SEATED, HOME, np.random.default_rng(0))


def _obs(t: float, p_parts=(0.0, 0.0, 0.0, 0.0, 1.0), p_co: float = 0.0, force=(0.0, 0.0, 0.0),
         tcp=HOME, wrist=(0.0, 0.9, 0.85), **kw) -> Observation:
    return Observation(t, np.asarray(tcp, float), np.asarray(wrist, float), np.asarray(p_parts, float), p_co,
                       np.asarray(force, float), **kw)


def _part(i: int, p: float) -> tuple[float, ...]:
    out = [(1.0 - p) / 4] * 5
    out[i] = p
    return tuple(out)


def _coex() -> CoexistenceModule:
    return CoexistenceModule(CFG, TOPS, SEATED, HOME, np.random.default_rng(0))


def test_detected_only_after_p_above_08_held_for_15_s() -> None:
    mod = _coex()
    ticks = int(round(CFG.detect_hold / DT))
    for k in range(ticks):  # 0 .. 1.5 s - one tick: held for less than 1.5 s
        mod.update_queues(k * DT, _part(1, 0.85))
        assert mod.ongoing == []
    mod.update_queues(ticks * DT, _part(1, 0.85))
    assert mod.ongoing == [1] and 1 not in mod.task_set


def test_a_dip_restarts_the_hold_and_08_itself_is_not_above() -> None:
    mod = _coex()
    t = 0.0
    for _ in range(30):
        mod.update_queues(t, _part(2, 0.9))
        t += DT
    mod.update_queues(t, _part(2, 0.8))  # not above 0.8: the hold restarts
    t += DT
    for _ in range(int(round(CFG.detect_hold / DT))):
        mod.update_queues(t, _part(2, 0.9))
        t += DT
        assert mod.ongoing == []
    mod.update_queues(t, _part(2, 0.9))
    assert mod.ongoing == [2]


def test_the_prep_area_is_never_a_task() -> None:
    mod = _coex()
    for k in range(120):
        mod.update_queues(k * DT, (0.0, 0.0, 0.0, 0.0, 1.0))
    assert mod.ongoing == [] and mod.task_set == set(range(4))


def test_alignment_finished_below_025_moves_the_part_to_ready() -> None:
    mod = _coex()
    for k in range(50):
        mod.update_queues(k * DT, _part(0, 0.95))
    assert mod.ongoing == [0]
    mod.update_queues(50 * DT, _part(0, 0.25))  # not below 0.25 yet
    assert mod.ongoing == [0] and list(mod.ready) == []
    mod.update_queues(51 * DT, _part(0, 0.24))
    assert mod.ongoing == [] and list(mod.ready) == [0]


def test_a_ready_part_is_reached_then_pushed_with_a_floor_below_its_seat() -> None:
    mod = _coex()
    mod.ready.append(3)
    cmd = mod.command(_obs(0.0, wrist=(np.nan,) * 3))
    assert mod.state == CoexState.REACH and mod.target_part == 3 and not cmd.pushing
    goal = mod._goal
    assert abs(goal[0] - TOPS[3, 0]) <= CFG.push_goal_noise and abs(goal[1] - TOPS[3, 1]) <= CFG.push_goal_noise
    assert goal[2] == pytest.approx(TOPS[3, 2] + CFG.approach_height)
    cmd = mod.command(_obs(0.1, tcp=goal, wrist=(np.nan,) * 3))
    assert mod.state == CoexState.PUSH and cmd.pushing
    assert cmd.push_floor_z == pytest.approx(SEATED[3] - 2 * SEATED_DEPTH_TOL)


@pytest.mark.parametrize(("tcp_z", "reached", "seated"), [
    (SEATED[1], True, True),  # the force fired at the seated height: home
    (SEATED[1] + 0.004, True, False),  # fired higher: jammed
    (SEATED[1] - 0.002, False, False),  # sank without force: the part was not there
])
def test_the_push_end_is_judged_by_the_tcp_height(tcp_z: float, reached: bool, seated: bool) -> None:
    policy = SystemPolicy(HitSystem(_ctx()))
    coex = policy.system.coex
    coex.task_set.discard(1)
    coex.start_push_at(0.0, 1, TOPS[1, :2])
    action = policy(_obs(1.0, tcp=(*TOPS[1, :2], tcp_z), push=PushOutcome(0.98, tcp_z, reached)))
    assert bool(coex.pushes[-1].depth_reached) is seated and coex.pushes[-1].t_end == 0.98
    assert (1 in coex.done) is seated and (1 in coex.task_set) is not seated
    assert coex.state == CoexState.RETRACT and action.busy and not action.command.pushing


def test_cooperation_after_p_co_above_09_held_for_05_s() -> None:
    system = HitSystem(_ctx())
    ticks = int(round(CFG.coop_hold / DT))
    for k in range(ticks):
        system.step(_obs(k * DT, p_co=0.95), DT)
        assert system.mode == COEXISTENCE_MODE
    system.step(_obs(ticks * DT, p_co=0.95), DT)
    assert system.mode == COOPERATION_MODE and system.coop.state == CoopState.APPROACH


def test_p_co_at_09_or_a_dip_does_not_switch() -> None:
    system = HitSystem(_ctx())
    for k in range(60):
        system.step(_obs(k * DT, p_co=0.9 if k % 10 == 9 else 0.95), DT)  # a dip every third of a second
        assert system.mode == COEXISTENCE_MODE


def test_the_human_leaving_before_touching_switches_back() -> None:
    system = HitSystem(_ctx())
    t = 0.0
    while system.mode == COEXISTENCE_MODE:
        system.step(_obs(t, p_co=0.95), DT)
        t += DT
    system.step(_obs(t, p_co=1.0 - CFG.coop_prob - 0.01), DT)
    assert system.mode == COEXISTENCE_MODE


def test_release_detected_once_the_slow_force_stays_below_the_threshold() -> None:
    coop = CooperationModule(CFG, approach=False)
    coop.reset()
    t = 0.0
    for _ in range(30):  # the hand holds and pulls
        coop.command(_obs(t, force=(0.0, 6.0, 0.0)), DT)
        t += DT
    assert coop.state == CoopState.GUIDED and coop.touched
    t_let_go = t
    while coop.state != CoopState.RELEASED:
        coop.command(_obs(t, force=(0.0, 0.0, 0.0), tcp=(0.1, 0.4, 1.0)), DT)
        t += DT
        assert t - t_let_go < 2.0, "never released"
    # Not before release_time of quiet force; within a few filter time constants after it.
    assert CFG.release_time <= t - t_let_go <= CFG.release_time + 0.5
    assert coop.release_pos is not None


def test_a_hand_that_keeps_pressing_is_never_released() -> None:
    coop = CooperationModule(CFG, approach=False)
    coop.reset()
    for k in range(150):
        coop.command(_obs(k * DT, force=(0.0, 0.0, -(CFG.contact_force + 1.0))), DT)
    assert coop.state == CoopState.GUIDED


def _push_env(**overrides) -> tuple[CellEnv, object]:
    from dataclasses import replace

    sc = Scenario(system="coexistence", seed=0, time_limit=12.0)
    sc = replace(sc, control=replace(sc.control, **overrides)) if overrides else sc
    env = CellEnv(sc)
    return env, env.reset()


def test_push_loop_stops_the_arm_at_the_floor_within_one_physics_step() -> None:
    from hit_sim.control.modules import RobotAction, TcpCommand

    env, obs = _push_env()
    floor = float(obs.tcp[2]) - 0.01  # 1 cm below: the descent crosses it within a tick or two
    outcome = None
    for _ in range(30):
        target = obs.tcp + np.array([0.0, 0.0, -0.02])
        step = env.step(RobotAction(TcpCommand(target=target, pushing=True, push_floor_z=floor)))
        obs = step.observation
        if obs.push is not None:
            outcome = obs.push
            break
    assert outcome is not None and not outcome.force_reached
    assert floor - 0.002 < outcome.tcp_z < floor  # stopped at the first physics step past the floor
    assert np.all(env.world.data.ctrl[env.world.arm.actuators] == 0.0)


def test_push_loop_gives_up_after_the_timeout() -> None:
    from hit_sim.control.modules import RobotAction, TcpCommand

    env, obs = _push_env()
    hold = obs.tcp.copy()
    t_start = obs.t
    while obs.push is None:
        obs = env.step(RobotAction(TcpCommand(target=hold, pushing=True))).observation
        assert obs.t < PUSH_TIMEOUT + 1.0
    assert not obs.push.force_reached
    assert PUSH_TIMEOUT < obs.push.t - t_start <= PUSH_TIMEOUT + 2 * C.PHYSICS_DT


def test_the_admittance_waits_while_a_protective_stop_holds_the_arm() -> None:
    """While the controller holds the arm, the guided admittance does not integrate the force it
    cannot follow: the module stops asking for it, and the controller's admittance (run every physics
    step) keeps its velocity at zero and its reference at the TCP, so the stop's end is no jump (on
    the weld-held hand, a held 32 N push became a 180 N bump when the stop ended)."""
    from hit_sim.config import ControlConfig, Scenario
    from hit_sim.control.modules import (
        CooperationModule,
        CoopState,
        Observation,
        RobotAction,
        TcpCommand,
    )
    from hit_sim.env.cell import CellEnv

    module = CooperationModule(ControlConfig(), approach=False)
    module.reset()
    tcp = np.array([0.1, 0.4, 1.0])
    push = np.array([0.0, 20.0, 0.0])  # the hand pulls along +y

    def obs(t: float, stopped: bool) -> Observation:
        return Observation(t, tcp, np.full(3, np.nan), np.full(5, 0.2), 0.0, push, arm_stopped=stopped)

    assert module.command(obs(0.0, False), 1 / 30).guided  # takes hold
    assert module.state == CoopState.GUIDED
    for k in range(30):  # a second of protective stop
        cmd = module.command(obs((k + 1) / 30, True), 1 / 30)
        assert not cmd.guided
        np.testing.assert_array_equal(cmd.velocity, np.zeros(3))
    assert module.command(obs(31 / 30, False), 1 / 30).guided  # and again after it

    env = CellEnv(Scenario(system="cooperation", seed=0, time_limit=1.0))
    env.reset()
    w = env.world
    adm = env.admittance
    adm.begin_tick(w.model, w.data, RobotAction(TcpCommand(guided=True), mode=C.COOPERATION_MODE), 0.0,
                   w.data.site_xpos[w.index.tcp_site].copy())
    adm.v = np.array([0.1, 0.0, 0.0])  # moving when the stop comes
    env.arbiter.hold(Claim.PROTECTIVE_STOP, w.data.time + 0.5)
    ctrl = w.data.ctrl[w.arm.actuators].copy()
    writes = env.arbiter.writes
    for _ in range(5):
        adm.before_substep(w.model, w.data)
        env.arbiter.commit(w.model, w.data)
        assert env.arbiter.writes == writes  # the admittance proposed nothing: it waits
        np.testing.assert_array_equal(adm.v, np.zeros(3))
        np.testing.assert_array_equal(adm.x_ref, w.data.site_xpos[w.index.tcp_site])
        np.testing.assert_array_equal(w.data.ctrl[w.arm.actuators], ctrl)  # the stop's set points stand
