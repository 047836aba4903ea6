"""Compiled inner loop of the guided admittance (numba; ``cache=True``: compiled once per installation).

:class:`hit_sim.env.substeps.AdmittanceHook` runs it every 2 ms physics step while the person guides
the arm: the admittance law, the reference pose, the damped-least-squares joint mapping, the set-point
ramp and the elbow's safety limit, on a handful of 3-vectors and one 6x6 system, for which numpy's
per-call cost far exceeds the arithmetic. :func:`guided_rates_reference` is the same in numpy (the
readable form: :meth:`hit_sim.control.admittance.Admittance.step` itself, LAPACK's solve and
:func:`hit_sim.robot.controller.ramp_rates`); ``tests/test_kernels.py`` checks that the two agree.
"""

from __future__ import annotations

import math

import numba
import numpy as np

# The order of ``params`` (floats), as :func:`guided_params` builds it.
GUIDED_PARAMS = ("mass", "damping", "deadband", "press_force", "lateral_gain", "max_accel", "max_speed", "dt",
                 "min_vz", "descent_lead", "leash", "pose_gain", "rot_gain", "dls_damping", "vmax", "joint_accel",
                 "tool_accel", "elbow_min", "limit_return")


def guided_params(**values: float) -> np.ndarray:
    """``params`` for :func:`guided_rates` from keyword values named as in ``GUIDED_PARAMS``."""
    missing = set(GUIDED_PARAMS) - set(values)
    extra = set(values) - set(GUIDED_PARAMS)
    if missing or extra:
        raise ValueError(f"guided_params: missing {sorted(missing)}, unknown {sorted(extra)}")
    return np.array([float(values[k]) for k in GUIDED_PARAMS])


@numba.njit(cache=True, error_model="numpy")
def guided_rates(force: np.ndarray, v: np.ndarray, x_ref: np.ndarray, tcp: np.ndarray, tcp_xmat: np.ndarray,
                 jac: np.ndarray, act: np.ndarray, q_elbow: float, elbow: int, params: np.ndarray,
                 rates: np.ndarray) -> None:
    """One physics step of the guided admittance.

    ``force`` (3,) [N] the external force at the TCP (world frame); ``v`` (3,) [m/s] the admittance's
    velocity and ``x_ref`` (3,) [m] its reference (both updated in place); ``tcp`` (3,) [m] and
    ``tcp_xmat`` (9,) the TCP's pose; ``jac`` (6, 6) the TCP's Jacobian over the arm's joints
    (translation rows, then rotation); ``act`` (6,) [rad/s] the joints' velocity set points;
    ``q_elbow`` [rad] the elbow's angle, ``elbow`` its index among the joints; ``params`` as
    ``GUIDED_PARAMS``. Writes the set-point rates (6,) [rad/s^2] into ``rates``.
    """
    (mass, damping, deadband, press_force, lateral_gain, max_accel, max_speed, dt, min_vz, descent_lead, leash,
     pose_gain, rot_gain, dls_damping, vmax, joint_accel, tool_accel, elbow_min, limit_return) = (
        params[0], params[1], params[2], params[3], params[4], params[5], params[6], params[7], params[8],
        params[9], params[10], params[11], params[12], params[13], params[14], params[15], params[16], params[17],
        params[18])
    # The admittance law M dv/dt + D v = F_eff, F_eff the force less the dead band, sideways scaled
    # while the hand presses mostly down; |dv/dt| and |v| capped.
    f0, f1, f2 = force[0], force[1], force[2]
    fmag = math.sqrt(f0 * f0 + f1 * f1 + f2 * f2)
    keep = max(0.0, 1.0 - deadband / max(fmag, 1e-9))
    f0, f1, f2 = f0 * keep, f1 * keep, f2 * keep
    if f2 < -press_force and abs(f2) > math.hypot(f0, f1):
        f0, f1 = f0 * lateral_gain, f1 * lateral_gain
    a0, a1, a2 = (f0 - damping * v[0]) / mass, (f1 - damping * v[1]) / mass, (f2 - damping * v[2]) / mass
    a = math.sqrt(a0 * a0 + a1 * a1 + a2 * a2)
    if a > max_accel:
        s = max_accel / a
        a0, a1, a2 = a0 * s, a1 * s, a2 * s
    v0, v1, v2 = v[0] + dt * a0, v[1] + dt * a1, v[2] + dt * a2
    if v2 < min_vz:
        v2 = min_vz
    speed = math.sqrt(v0 * v0 + v1 * v1 + v2 * v2)
    if speed > max_speed:
        s = max_speed / speed
        v0, v1, v2 = v0 * s, v1 * s, v2 * s
    v[0], v[1], v[2] = v0, v1, v2
    # The reference moves with v, held within the leash of the TCP (and over a part no lower than
    # the descent's lead).
    l0, l1, l2 = x_ref[0] + v0 * dt - tcp[0], x_ref[1] + v1 * dt - tcp[1], x_ref[2] + v2 * dt - tcp[2]
    dist = math.sqrt(l0 * l0 + l1 * l1 + l2 * l2)
    if dist > leash:
        s = leash / dist
        l0, l1, l2 = l0 * s, l1 * s, l2 * s
    l2 = max(l2, descent_lead)
    x_ref[0], x_ref[1], x_ref[2] = tcp[0] + l0, tcp[1] + l1, tcp[2] + l2
    # The TCP twist: the admittance's velocity, the pose servo, and the tool held pointing down
    # (small-angle: half the sum over the axes of TCP axis x down axis; down = diag(1, -1, -1)).
    twist = np.empty(6)
    twist[0], twist[1], twist[2] = v0 + pose_gain * l0, v1 + pose_gain * l1, v2 + pose_gain * l2
    r0 = r1 = r2 = 0.0
    for i in range(3):
        c0, c1, c2 = tcp_xmat[i], tcp_xmat[3 + i], tcp_xmat[6 + i]  # column i of R
        d0 = 1.0 if i == 0 else 0.0
        d1 = -1.0 if i == 1 else 0.0
        d2 = -1.0 if i == 2 else 0.0
        r0 += c1 * d2 - c2 * d1
        r1 += c2 * d0 - c0 * d2
        r2 += c0 * d1 - c1 * d0
    twist[3], twist[4], twist[5] = rot_gain * 0.5 * r0, rot_gain * 0.5 * r1, rot_gain * 0.5 * r2
    # Damped least squares: qdot = J^T (J J^T + lambda^2 I)^-1 twist, by Cholesky.
    A = jac @ jac.T
    for i in range(6):
        A[i, i] += dls_damping * dls_damping
    L = np.zeros((6, 6))
    for i in range(6):
        for j in range(i + 1):
            s = A[i, j]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = math.sqrt(s) if i == j else s / L[j, j]
    y = np.empty(6)
    for i in range(6):
        s = twist[i]
        for k in range(i):
            s -= L[i, k] * y[k]
        y[i] = s / L[i, i]
    for i in range(5, -1, -1):
        s = y[i]
        for k in range(i + 1, 6):
            s -= L[k, i] * y[k]
        y[i] = s / L[i, i]
    qdot = jac.T @ y
    peak = 0.0
    for i in range(6):
        peak = max(peak, abs(qdot[i]))
    if peak > vmax:
        qdot *= vmax / peak
    # The set points ramp toward qdot (one scale for all joints: the joint and tool accelerations).
    peak = 0.0
    for i in range(6):
        rates[i] = (qdot[i] - act[i]) / dt
        peak = max(peak, abs(rates[i]))
    t0 = t1 = t2 = 0.0
    for i in range(6):
        t0 += jac[0, i] * rates[i]
        t1 += jac[1, i] * rates[i]
        t2 += jac[2, i] * rates[i]
    tool = math.sqrt(t0 * t0 + t1 * t1 + t2 * t2)
    scale = min(1.0, joint_accel / peak if peak > 0.0 else 1.0, tool_accel / tool if tool > 0.0 else 1.0)
    for i in range(6):
        rates[i] *= scale
    # The elbow's safety limit: its set point on the braking curve that stops it at elbow_min, and
    # back from past it.
    gap = q_elbow - elbow_min
    v_floor = -math.sqrt(2.0 * joint_accel * gap) if gap > 0.0 else -gap / limit_return
    if act[elbow] + dt * rates[elbow] < v_floor:
        rates[elbow] = min((v_floor - act[elbow]) / dt, joint_accel)


def guided_rates_reference(force: np.ndarray, v: np.ndarray, x_ref: np.ndarray, tcp: np.ndarray,
                           tcp_xmat: np.ndarray, jac: np.ndarray, act: np.ndarray, q_elbow: float, elbow: int,
                           params: np.ndarray, rates: np.ndarray) -> None:
    """:func:`guided_rates` written with numpy arrays and the modules' own functions (the readable form)."""
    from hit_sim.config import ControlConfig
    from hit_sim.control import admittance
    from hit_sim.robot.controller import ramp_rates

    p = dict(zip(GUIDED_PARAMS, params.tolist(), strict=True))
    if p["lateral_gain"] != admittance.PRESS_LATERAL_GAIN:
        raise ValueError(f"the twin's law is Admittance's: lateral_gain must be {admittance.PRESS_LATERAL_GAIN}")
    law = admittance.Admittance(ControlConfig(admittance_mass=p["mass"], admittance_damping=p["damping"],
                                              admittance_deadband=p["deadband"], contact_force=p["press_force"]),
                                max_accel=p["max_accel"], max_speed=p["max_speed"])
    v_new = law.step(v, np.asarray(force, float), p["dt"], p["min_vz"])
    v[:] = v_new
    lead = x_ref + v_new * p["dt"] - tcp
    dist = float(np.linalg.norm(lead))
    if dist > p["leash"]:
        lead = lead * (p["leash"] / dist)
    lead[2] = max(lead[2], p["descent_lead"])
    x_ref[:] = tcp + lead
    R = np.asarray(tcp_xmat, float).reshape(3, 3)
    rot_err = 0.5 * np.cross(R.T, np.diag([1.0, -1.0, -1.0]).T).sum(axis=0)
    twist = np.concatenate([v_new + p["pose_gain"] * lead, p["rot_gain"] * rot_err])
    qdot = jac.T @ np.linalg.solve(jac @ jac.T + p["dls_damping"] ** 2 * np.eye(6), twist)
    peak = float(np.max(np.abs(qdot)))
    if peak > p["vmax"]:
        qdot = qdot * (p["vmax"] / peak)
    out = ramp_rates(qdot, act, jac[:3], p["dt"], p["joint_accel"], p["tool_accel"])
    gap = q_elbow - p["elbow_min"]
    v_floor = -math.sqrt(2.0 * p["joint_accel"] * gap) if gap > 0.0 else -gap / p["limit_return"]
    if act[elbow] + p["dt"] * out[elbow] < v_floor:
        out[elbow] = min((v_floor - act[elbow]) / p["dt"], p["joint_accel"])
    rates[:] = out


__all__ = ["GUIDED_PARAMS", "guided_params", "guided_rates", "guided_rates_reference"]
