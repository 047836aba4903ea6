"""Physical fidelity (issue 15): what the F/T filter, the forces, the hand, the parts and the arm do
in the running loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hit_sim.config import PerceptionConfig, Scenario
from hit_sim.control.modules import RobotAction, TcpCommand
from hit_sim.env.cell import CellEnv
from hit_sim.perception.ft import DEFAULT_CUTOFF_HZ

FT_STEP = 20.0  # [N] step added to the true wrist force (inside the 50 N range)


def _ft_step_time_constant(pushing: bool) -> float:
    """Run the cell with the arm held still, add a force step to the F/T sensor's true reading right
    after a tick's read, and fit the time constant [s] of the low-passed force it then reads."""
    sc = Scenario(system="coexistence", seed=0, time_limit=2.0, perception=PerceptionConfig(ft_noise=False))
    env = CellEnv(sc)
    env.reset()
    w = env.world
    ft = w.perception.ft
    adr = ft._force_adr + 2
    t_step = 0.5  # [s] a tick time: the read at this tick sees no step yet
    samples: list[tuple[float, float]] = []
    read = ft.read

    def stepped_read(data):  # noqa: ANN001, ANN202 - MjData -> FTReading
        on = data.time > t_step + 1e-9
        if on:
            data.sensordata[adr] += FT_STEP
        try:
            r = read(data)
        finally:
            if on:
                data.sensordata[adr] -= FT_STEP
        samples.append((float(data.time), float(r.force_filtered[2])))
        return r

    ft.read = stepped_read
    hold = w.data.site_xpos[w.index.tcp_site].copy()
    for _ in range(int(0.8 * 30)):
        env.step(RobotAction(TcpCommand(target=hold, pushing=pushing and w.data.time > t_step - 1e-9)))
    t = np.array([s[0] for s in samples])
    f = np.array([s[1] for s in samples])
    base = f[np.flatnonzero(t <= t_step + 1e-9)[-1]]
    after = t > t_step + 1e-9
    share = (f[after] - base) / FT_STEP
    keep = (share > 0.05) & (share < 0.95)
    assert keep.sum() >= 1, share
    taus = -(t[after][keep] - t_step) / np.log(1.0 - share[keep])
    return float(np.median(taus))


@pytest.mark.parametrize("pushing", [False, True], ids=["30 Hz reads", "500 Hz reads"])
def test_ft_low_pass_has_its_time_constant_in_the_running_loop(pushing: bool) -> None:
    tau = 1.0 / (2.0 * math.pi * DEFAULT_CUTOFF_HZ)
    assert _ft_step_time_constant(pushing) == pytest.approx(tau, rel=0.10)


def _cooperation_run(force_fine: bool, monkeypatch: pytest.MonkeyPatch) -> dict[str, np.ndarray]:
    from hit_sim.env.substeps import ContactForceHook
    from hit_sim.trial import run_trial

    if force_fine:
        monkeypatch.setattr(ContactForceHook, "wants_fine_steps", lambda self, tcp: True)
    r = run_trial(Scenario(system="cooperation", seed=0, time_limit=25.0))
    monkeypatch.undo()
    return {"trace": r.trace, "metrics": r.metrics}


def test_contact_forces_are_measured_on_every_physics_step(monkeypatch: pytest.MonkeyPatch) -> None:
    """The advance runs single steps whenever contact is possible: stepping every physics step singly
    finds the same per-tick maxima, and the trial has robot-part contact to find."""
    gated = _cooperation_run(False, monkeypatch)
    every = _cooperation_run(True, monkeypatch)
    n = len(gated["trace"]["t"])
    for key in ("part_force", "human_contact_force"):
        assert gated["trace"][key].shape == (n,)
        # (equal but for rounding: one multi-step mj_step call and single calls round alike but for ~1e-10)
        np.testing.assert_allclose(gated["trace"][key], every["trace"][key], rtol=1e-6, atol=1e-6)
    m = gated["metrics"]
    assert m["max_part_force"] == pytest.approx(float(gated["trace"]["part_force"].max()))
    assert m["max_human_contact_force"] == pytest.approx(float(gated["trace"]["human_contact_force"].max()))
    assert m["max_part_force"] > 1.0  # the guided push pressed a part


def test_joint_velocity_commands_ramp_at_the_urscript_acceleration() -> None:
    """A step in the commanded joint velocities reaches the set points as a ramp at 1.4 rad/s^2 (the
    joint that changes most) inside mj_step, and the arm follows without a torque at its limit."""
    import mujoco

    from hit_sim import constants as C

    sc = Scenario(system="coexistence", seed=0, time_limit=3.0)
    env = CellEnv(sc)
    env.reset()
    w = env.world
    m, d = w.model, w.data
    target = np.array([0.3, -0.2, 0.25, 0.0, 0.0, 0.1])  # [rad/s]: a step no servo could follow
    jac = np.zeros((3, m.nv))
    from hit_sim.robot.controller import ramp_rates

    peak_acc, sat = 0.0, 0
    qd_prev = d.act[w.arm.act].copy()
    for _ in range(15):  # 0.5 s of 30 Hz ticks
        mujoco.mj_jacSite(m, d, jac, None, w.index.tcp_site)
        d.ctrl[w.arm.actuators] = ramp_rates(target, d.act[w.arm.act], jac[:, w.arm.qvel], env.dt_tick)
        for _ in range(17):
            mujoco.mj_step(m, d)
            qd = d.act[w.arm.act].copy()
            peak_acc = max(peak_acc, float(np.max(np.abs(qd - qd_prev))) / m.opt.timestep)
            qd_prev = qd
            sat += int(np.any(np.abs(d.actuator_force[w.arm.actuators])
                              >= m.actuator_forcerange[w.arm.actuators, 1] - 1e-9))
    assert peak_acc == pytest.approx(C.URSCRIPT_JOINT_ACCEL, rel=0.02)  # ramps at the limit, not beyond
    np.testing.assert_allclose(d.act[w.arm.act], target, atol=1e-9)  # and arrives (0.3 / 1.4 = 0.21 s)
    assert sat == 0
