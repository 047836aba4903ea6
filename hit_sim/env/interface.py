"""The action and observation of the Gymnasium and dm_env faces, defined once.

Both faces take the same action and return the same observation: a mapping of
named arrays. :data:`ACTION_FIELDS` and :data:`OBSERVATION_FIELDS` list them
(name, shape, bounds, unit); each face turns the table into its own spaces or
specs. The conversions here are exact: a built-in system run through
:func:`action_to_dict` / :func:`observation_from_dict` gives the same trial,
to the bit, as :func:`hit_sim.trial.run_trial`.

Action (one 30 Hz tick):

==================  =======  ==========================================================
``use_target``      {0, 1}   1: move the TCP toward ``target``; 0: at ``velocity``
``target``          (3,)     TCP position target, world frame [m]
``velocity``        (3,)     linear TCP velocity, world frame [m/s]
``speed``           (1,)     TCP speed limit, a share of the UR5e's 1 m/s; 0 = the
                             scenario's coexistence speed (``control.speed_scale`` x
                             ``control.nominal_tcp_speed``)
``push``            {0, 1}   run the force-controlled push: the wrist F/T is read every
                             2 ms and the arm stops once the vertical external force
                             exceeds ``control.push_force``
``push_floor_z``    (1,)     a push that sinks the TCP below this height ends [m]
                             (0: no floor); a push also ends after ``PUSH_TIMEOUT`` s
``guided``          {0, 1}   1: the arm follows the wrist force through the controller's
                             admittance (``control.admittance_*``, every 2 ms; target
                             and velocity are ignored)
``guided_descent``  (1,)     guided, the TCP comes down no faster than this [m/s]
                             (0: no bound)
``mode``            {0, 1}   the active module (0 coexistence, 1 cooperation): logged,
                             and a change smooths the joint velocities (paper §IV-E)
``busy``            {0, 1}   the robot works on a part on its own (the simulated human
                             waits for it; the episode does not end as "gave up")
==================  =======  ==========================================================

Every target or velocity command goes through the same mink IK, joint limits and speed
limits as the built-in systems' commands, a guided one through the same admittance.

Observation (what the robot perceives at the tick):

=======================  ======  ====================================================
``time``                 (1,)    tick time [s]
``wrist_tracked``        (3,)    Kalman-filtered wrist from the two cameras [m]; zeros
                                 until ``wrist_valid``
``wrist_valid``          {0, 1}  the track has been initialised by a detection
``p_parts``              (5,)    low-level (MIF) probabilities: parts 1-4, preparation
``p_low``                (6,)    combined low-level posterior (Eq. 8), with failure recovery
``p_high``               (2,)    high-level posterior: coexistence, cooperation
``tcp_pos``              (3,)    TCP position [m]
``tcp_quat``             (4,)    TCP orientation (w, x, y, z)
``joint_pos``            (6,)    arm joint positions [rad]
``joint_vel``            (6,)    arm joint velocities [rad/s]
``ft_force``             (3,)    external force on the gripper from the filtered F/T,
                                 world frame [N]
``part_tops``            (4, 3)  TCP positions with the fingertips on each aligned part [m]
``part_seated_z``        (4,)    TCP heights with the fingertips on each seated part [m]
``part_assembled``       (4,)    1 where the pair latched home (the robot is told)
``push_ended``           {0, 1}  a push ended during the last tick ...
``push_force_reached``   {0, 1}  ... with the push force reached
``push_tcp_z``           (1,)    ... with the TCP at this height [m]
``push_time``            (1,)    ... at this time [s]
=======================  ======  ====================================================
"""

from __future__ import annotations

from typing import Any, NamedTuple

import mujoco
import numpy as np

from hit_sim import constants as C
from hit_sim.control.modules import Observation, PushOutcome, RobotAction, TcpCommand


class Field(NamedTuple):
    """One named array of the action or observation."""

    name: str
    shape: tuple[int, ...]
    low: float
    high: float
    discrete: bool = False  # one integer in {0, ..., high}
    doc: str = ""
    binary: bool = False  # an array of 0/1 flags (int8)


INF = float("inf")
ACTION_FIELDS: tuple[Field, ...] = (
    Field("use_target", (), 0, 1, True, "1: move toward target, 0: at velocity"),
    Field("target", (3,), -2.0, 2.0, doc="TCP position target [m]"),
    Field("velocity", (3,), -C.UR5E_MAX_TCP_SPEED, C.UR5E_MAX_TCP_SPEED, doc="TCP velocity [m/s]"),
    Field("speed", (1,), 0.0, 1.0, doc="TCP speed limit, share of 1 m/s (0: coexistence speed)"),
    Field("push", (), 0, 1, True, "run the force-controlled push"),
    Field("push_floor_z", (1,), 0.0, 2.0, doc="a push ends below this TCP height [m]"),
    Field("guided", (), 0, 1, True, "1: the admittance on the wrist force moves the arm"),
    Field("guided_descent", (1,), 0.0, C.UR5E_MAX_TCP_SPEED, doc="guided, the TCP's fastest descent [m/s] (0: none)"),
    Field("mode", (), 0, 1, True, "0 coexistence, 1 cooperation"),
    Field("busy", (), 0, 1, True, "the robot works on a part on its own"),
)
OBSERVATION_FIELDS: tuple[Field, ...] = (
    Field("time", (1,), 0.0, INF, doc="[s]"),
    Field("wrist_tracked", (3,), -INF, INF, doc="[m]"),
    Field("wrist_valid", (), 0, 1, True),
    Field("p_parts", (5,), 0.0, 1.0),
    Field("p_low", (6,), 0.0, 1.0),
    Field("p_high", (2,), 0.0, 1.0),
    Field("tcp_pos", (3,), -INF, INF, doc="[m]"),
    Field("tcp_quat", (4,), -1.0, 1.0),
    Field("joint_pos", (6,), -INF, INF, doc="[rad]"),
    Field("joint_vel", (6,), -INF, INF, doc="[rad/s]"),
    Field("ft_force", (3,), -INF, INF, doc="[N]"),
    Field("part_tops", (C.NUM_PARTS, 3), -INF, INF, doc="[m]"),
    Field("part_seated_z", (C.NUM_PARTS,), -INF, INF, doc="[m]"),
    Field("part_assembled", (C.NUM_PARTS,), 0, 1, doc="0/1", binary=True),
    Field("push_ended", (), 0, 1, True),
    Field("push_force_reached", (), 0, 1, True),
    Field("push_tcp_z", (1,), -INF, INF, doc="[m]"),
    Field("push_time", (1,), 0.0, INF, doc="[s]"),
    Field("arm_stopped", (), 0, 1, True, "a protective stop holds the arm (its commands wait)"),
)


_ACTION_NAMES = frozenset(f.name for f in ACTION_FIELDS)
_BOUNDS = {f.name: (f.low, f.high) for f in ACTION_FIELDS}


def action_to_dict(action: RobotAction) -> dict[str, Any]:
    """A native action as the faces' mapping (exact: :func:`action_from_dict` gives it back)."""
    cmd = action.command
    use_target = cmd.target is not None
    zeros = np.zeros(3)
    velocity = zeros.copy() if use_target or cmd.velocity is None else np.array(cmd.velocity, dtype=np.float64)
    return {
        "use_target": int(use_target),
        "target": np.array(cmd.target, dtype=np.float64) if use_target else zeros,
        "velocity": velocity,
        "speed": np.array([cmd.speed_scale or 0.0]),
        "push": int(cmd.pushing),
        "push_floor_z": np.array([0.0 if cmd.push_floor_z is None else cmd.push_floor_z]),
        "guided": int(cmd.guided),
        "guided_descent": np.array([0.0 if cmd.guided_max_descent is None else cmd.guided_max_descent]),
        "mode": int(action.mode),
        "busy": int(action.busy),
    }


def action_from_dict(action: Any) -> RobotAction:
    """The faces' action mapping as a native :class:`RobotAction`.

    Values are taken as given (exactly): the controller limits the TCP speed and the IK the
    joints, as for the built-in systems' commands. A field the space does not have, a flag that is
    not 0 or 1 (0.7 is not truncated to 0), a pose target or push floor outside the space's
    bounds are ValueErrors; a velocity above the field's 1 m/s is capped by the controller's speed
    limit, as a built-in command's is.
    """
    names = ", ".join(f.name for f in ACTION_FIELDS)
    if not hasattr(action, "keys"):
        raise ValueError(f"action must be a mapping of {names} (got {type(action).__name__})")
    extra = sorted(str(k) for k in action.keys() if k not in _ACTION_NAMES)
    if extra:
        raise ValueError(f"action has an unknown field {extra[0]!r} (expected the fields {names})")
    try:
        raw = {name: np.asarray(action[name]).reshape(()) for name in ("use_target", "push", "guided", "busy", "mode")}
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"action must map {names} to arrays of their shapes ({exc})") from None
    for name, v in raw.items():
        if v.dtype.kind not in "biuf" or not np.isfinite(v) or float(v) != int(v):
            raise ValueError(f"action {name} must be a whole number, got {v.item()!r}")
    flags = {name: int(v) for name, v in raw.items() if name != "mode"}
    odd = {name: v for name, v in flags.items() if v not in (0, 1)}
    if odd:
        name, v = next(iter(odd.items()))
        raise ValueError(f"action {name} must be 0 or 1, got {v}")
    try:
        use_target = bool(flags["use_target"])
        target = np.array(action["target"], dtype=np.float64).reshape(3)
        velocity = np.array(action["velocity"], dtype=np.float64).reshape(3)
        speed = float(np.asarray(action["speed"], dtype=np.float64).reshape(1)[0])
        push = bool(flags["push"])
        floor = float(np.asarray(action["push_floor_z"], dtype=np.float64).reshape(1)[0])
        guided = bool(flags["guided"])
        descent = float(np.asarray(action["guided_descent"], dtype=np.float64).reshape(1)[0])
        mode = int(raw["mode"])
        busy = bool(flags["busy"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"action must map {names} to arrays of their shapes ({exc})") from None
    for f, value in (("target", target), ("push_floor_z", floor)):
        lo, hi = _BOUNDS[f]
        if np.any(np.asarray(value) < lo) or np.any(np.asarray(value) > hi):
            raise ValueError(f"action {f} must lie in [{lo}, {hi}] (got {np.asarray(value).tolist()})")
    if mode not in (C.COEXISTENCE_MODE, C.COOPERATION_MODE):
        raise ValueError(f"action mode must be 0 or 1, got {mode}")
    if not (np.isfinite(descent) and descent >= 0.0):
        raise ValueError(f"action guided_descent must be finite and at least 0, got {descent}")
    if not (np.all(np.isfinite(target)) and np.all(np.isfinite(velocity)) and 0.0 <= speed <= 1.0):
        raise ValueError(f"action target and velocity must be finite and speed in [0, 1], got target={target}, "
                         f"velocity={velocity}, speed={speed}")
    if guided:
        cmd = TcpCommand(guided=True, guided_max_descent=descent if descent > 0.0 else None, pushing=push,
                         speed_scale=speed if speed > 0.0 else None, push_floor_z=floor if floor > 0.0 else None)
    else:
        cmd = TcpCommand(target=target if use_target else None, velocity=None if use_target else velocity,
                         pushing=push, speed_scale=speed if speed > 0.0 else None,
                         push_floor_z=floor if floor > 0.0 else None)
    return RobotAction(cmd, mode, busy)


def observation_to_dict(obs: Observation, env: Any) -> dict[str, Any]:
    """The faces' observation mapping for ``obs`` of ``env`` (a :class:`~hit_sim.env.CellEnv`)."""
    w = env.world
    d, idx = w.data, w.index
    valid = bool(np.all(np.isfinite(obs.wrist)))
    quat = np.empty(4)
    mujoco.mju_mat2Quat(quat, d.site_xmat[idx.tcp_site])
    push = obs.push
    return {
        "time": np.array([obs.t]),
        "wrist_tracked": obs.wrist.copy() if valid else np.zeros(3),
        "wrist_valid": int(valid),
        "p_parts": np.asarray(obs.p_parts, dtype=np.float64).copy(),
        "p_low": w.tracker.low_posterior,
        "p_high": np.asarray(env.p_high, dtype=np.float64).copy(),
        "tcp_pos": np.asarray(obs.tcp, dtype=np.float64).copy(),
        "tcp_quat": quat,
        "joint_pos": d.qpos[w.arm.qpos].copy(),
        "joint_vel": d.qvel[w.arm.qvel].copy(),
        "ft_force": np.asarray(obs.force_ext, dtype=np.float64).copy(),
        "part_tops": w.part_tops.copy(),
        "part_seated_z": w.seated_tops_z.copy(),
        "part_assembled": np.array(obs.assembled, dtype=np.int8),
        "push_ended": int(push is not None),
        "push_force_reached": int(push is not None and push.force_reached),
        "push_tcp_z": np.array([push.tcp_z if push is not None else 0.0]),
        "push_time": np.array([push.t if push is not None else 0.0]),
        "arm_stopped": int(obs.arm_stopped),
    }


def observation_from_dict(obs: Any) -> Observation:
    """The faces' observation mapping as the native :class:`Observation` a system reads (exact)."""
    valid = bool(int(np.asarray(obs["wrist_valid"]).reshape(())))
    wrist = np.asarray(obs["wrist_tracked"], dtype=np.float64).copy() if valid else np.full(3, np.nan)
    push = None
    if int(np.asarray(obs["push_ended"]).reshape(())):
        push = PushOutcome(t=float(np.asarray(obs["push_time"]).reshape(1)[0]),
                           tcp_z=float(np.asarray(obs["push_tcp_z"]).reshape(1)[0]),
                           force_reached=bool(int(np.asarray(obs["push_force_reached"]).reshape(()))))
    return Observation(
        t=float(np.asarray(obs["time"]).reshape(1)[0]), tcp=np.asarray(obs["tcp_pos"], dtype=np.float64).copy(),
        wrist=wrist, p_parts=np.asarray(obs["p_parts"], dtype=np.float64).copy(),
        p_cooperation=float(np.asarray(obs["p_high"]).reshape(2)[1]),
        force_ext=np.asarray(obs["ft_force"], dtype=np.float64).copy(), push=push,
        assembled=tuple(bool(x) for x in np.asarray(obs["part_assembled"]).reshape(C.NUM_PARTS)),
        arm_stopped=bool(int(np.asarray(obs["arm_stopped"]).reshape(()))))


__all__ = ["ACTION_FIELDS", "OBSERVATION_FIELDS", "Field", "action_from_dict", "action_to_dict",
           "observation_from_dict", "observation_to_dict"]
